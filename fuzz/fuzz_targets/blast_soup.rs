//! Fuzz target `blast_soup`: see `shardfall_testkit::fuzz::blast_soup`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::blast_soup(data));
