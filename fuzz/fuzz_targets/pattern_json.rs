//! Fuzz target `pattern_json`: see `shardfall_testkit::fuzz::pattern_json`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::pattern_json(data));
