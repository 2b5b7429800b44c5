//! Shared test data (large meshes kept outside the repository) and output digests.

use sha2::{Digest, Sha256};
use std::path::PathBuf;

/// The shared data folder: `$SHARDFALL_DATA` when set, else `shared/data` beside the
/// clone (`<workspace root>/../shared/data`) when it exists; `None` otherwise.
#[must_use]
pub fn data_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("SHARDFALL_DATA") {
        let dir = PathBuf::from(dir);
        return dir.is_dir().then_some(dir);
    }
    // This crate lives at <workspace root>/crates/shardfall-testkit.
    let beside = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    beside
        .is_dir()
        .then(|| beside.canonicalize().unwrap_or(beside))
}

/// The path of `name` (e.g. `"meshes/building.ply"`) inside [`data_dir`], or `None` after
/// printing a skip notice to stderr when the data or the file is absent.
#[must_use]
pub fn require_data(name: &str) -> Option<PathBuf> {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: shared data not found (set SHARDFALL_DATA or place shared/ beside the clone)");
        return None;
    };
    let path = dir.join(name);
    if path.exists() {
        Some(path)
    } else {
        eprintln!("skipping: shared data file {} not found", path.display());
        None
    }
}

/// SHA-256 of `bytes` as lower-case hex: pins output buffers in determinism tests.
#[must_use]
pub fn digest(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digest_matches_the_known_value() {
        assert_eq!(
            digest(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
