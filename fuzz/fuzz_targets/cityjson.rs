//! Fuzz target `cityjson`: see `shardfall_testkit::fuzz::cityjson`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::cityjson(data));
