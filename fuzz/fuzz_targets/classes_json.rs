//! Fuzz target `classes_json`: see `shardfall_testkit::fuzz::classes_json`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::classes_json(data));
