//! Fuzz target `obj`: see `shardfall_testkit::fuzz::obj`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::obj(data));
