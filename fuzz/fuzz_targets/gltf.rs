//! Fuzz target `gltf`: see `shardfall_testkit::fuzz::gltf`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| shardfall_testkit::fuzz::gltf(data));
