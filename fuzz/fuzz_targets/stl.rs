//! Fuzz target `stl`: see `shardfall_testkit::fuzz::stl`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::stl(data));
