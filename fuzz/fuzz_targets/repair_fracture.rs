//! Fuzz target `repair_fracture`: see `shardfall_testkit::fuzz::repair_fracture`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::repair_fracture(data));
