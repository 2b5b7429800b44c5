//! Replays the fuzz seeds (`fuzz/seeds/<target>/`) and every input the fuzzers found
//! (`assets/tests/fuzz/<target>/`) through the same harnesses the cargo-fuzz targets run,
//! on stable Rust, so a fixed crash stays fixed.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn inputs(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.is_file());
    files.sort();
    files
}

#[test]
fn every_seed_and_regression_input_passes_its_harness() {
    let mut ran = 0;
    for (name, harness) in shardfall_testkit::fuzz::TARGETS {
        let seeds = inputs(&root().join("fuzz/seeds").join(name));
        assert!(!seeds.is_empty(), "fuzz/seeds/{name} has no seed inputs");
        for path in seeds
            .iter()
            .chain(&inputs(&root().join("assets/tests/fuzz").join(name)))
        {
            let bytes = std::fs::read(path).unwrap();
            let outcome = std::panic::catch_unwind(|| harness(&bytes));
            assert!(
                outcome.is_ok(),
                "{name} harness fails on {}",
                path.display()
            );
            ran += 1;
        }
    }
    assert!(ran >= shardfall_testkit::fuzz::TARGETS.len());
}

#[test]
fn closed_soup_seeds_fracture() {
    // The fracture harness only checks fragments when the soup is closed: make sure the
    // seeds are, so the check is exercised on every run.
    for path in inputs(&root().join("fuzz/seeds/fracture_soup")) {
        let bytes = std::fs::read(&path).unwrap();
        let mesh = shardfall_testkit::fuzz::decode_soup(&bytes).expect("seed decodes");
        shardfall_testkit::check_closed_manifold(&mesh)
            .unwrap_or_else(|e| panic!("{} is not a closed soup: {e}", path.display()));
        assert!(mesh.signed_volume() > 0.0);
    }
}
