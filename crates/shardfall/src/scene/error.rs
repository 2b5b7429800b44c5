//! Why a scene or a classification file could not be read.

use std::path::PathBuf;

/// Why [`load`](super::load), [`from_bytes`](super::from_bytes) or
/// [`Classification::from_json`](super::Classification::from_json) failed. Every variant
/// is about the caller's data; none is an internal bug.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The scene file could not be read or parsed (missing file, unknown format, invalid
    /// glTF, unusable geometry): the mesh reader's error, unchanged.
    #[cfg(feature = "io")]
    #[error(transparent)]
    Io(#[from] crate::mesh::io::IoError),
    /// A node's `extras.shardfall` is unusable: not an object, `terrain` missing or not
    /// one of the [`TerrainType`](super::TerrainType) names, `material` not a
    /// [`Material`](crate::pattern::Material) name, `density` not a number in
    /// (0, [`MAX_DENSITY`](super::MAX_DENSITY)], or a key Shardfall does not know (a
    /// typo would otherwise be ignored silently). Fix the node's extras.
    #[error("node {node:?}: bad extras.shardfall: {problem}")]
    BadExtras {
        /// The node's name.
        node: String,
        /// What was wrong.
        problem: String,
    },
    /// The classification file could not be read from disk.
    #[error("cannot read classification file {}: {source}", path.display())]
    ClassificationIo {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The classification document as a whole is unusable: not JSON, `format` is not
    /// `"shardfall-classes"`, `version` is not one this crate reads, `rules` is missing or
    /// not an array, or a top-level key is unknown.
    #[error("classification: {problem}")]
    BadClassification {
        /// What was wrong.
        problem: String,
    },
    /// One rule of a classification is unusable: not an object, no `node` and no
    /// `mesh_material` pattern, an unknown `terrain` or `material` name, a bad `density`,
    /// or an unknown key. `rule` is the 0-based index in `rules`.
    #[error("classification rule {rule}: {problem}")]
    BadRule {
        /// 0-based index of the rule in `rules`.
        rule: usize,
        /// What was wrong.
        problem: String,
    },
}
