//! Fuzz target `fracture_soup`: see `shardfall_testkit::fuzz::fracture_soup`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::fracture_soup(data));
