//! Fuzz target `scenario_json`: see `shardfall_testkit::fuzz::scenario_json`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::scenario_json(data));
