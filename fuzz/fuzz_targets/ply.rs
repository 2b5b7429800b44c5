//! Fuzz target `ply`: see `shardfall_testkit::fuzz::ply`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::ply(data));
