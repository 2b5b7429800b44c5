//! The crater stage's error type.

use crate::mesh::MeshError;

/// Why a crater (or a heightfield) could not be made. Every variant is about the input:
/// nothing here is a bug in the library, and nothing in this module panics on caller data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CraterError {
    /// The crater centre has a NaN or infinite coordinate.
    #[error("the crater centre {0:?} is not finite")]
    NonFiniteCentre([f64; 3]),
    /// The radius is NaN, infinite, zero, negative, or above [`MAX_RADIUS`](super::MAX_RADIUS)
    /// (a crater of more than 100 km is a unit mistake, not a blast).
    #[error("crater radius {0} is not usable (it must be finite, positive and at most 100 km)")]
    InvalidRadius(f64),
    /// An option is out of its documented range; `name` says which one.
    #[error("invalid crater option {name} = {value}: {expected}")]
    InvalidOption {
        /// The option's field name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        expected: &'static str,
    },
    /// No ground tiles were given, or tile `tile` has no vertices or no triangles.
    #[error("ground tile {tile} is empty (no vertices or no triangles)")]
    EmptyMesh {
        /// Index of the empty tile (0 when no tiles at all were given).
        tile: usize,
    },
    /// Tile `tile`'s buffers are unusable (NaN positions, indices out of range, ...).
    #[error("ground tile {tile} is invalid: {source}")]
    InvalidMesh {
        /// Index of the tile.
        tile: usize,
        /// What [`Mesh::validate`](crate::mesh::Mesh::validate) found.
        #[source]
        source: MeshError,
    },
    /// The per-vertex displacement state of tile `tile` does not match its vertices
    /// (wrong length, or a non-finite value). It is read back from the
    /// [`DISPLACEMENT_ATTRIBUTE`](super::DISPLACEMENT_ATTRIBUTE) of a previous output.
    #[error("ground tile {tile}: displacement state is invalid ({problem})")]
    InvalidDisplacement {
        /// Index of the tile.
        tile: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// A heightfield file or its JSON sidecar is missing, unreadable or malformed.
    #[error("heightfield {path}: {problem}")]
    Heightfield {
        /// The file involved.
        path: String,
        /// What is wrong and what was expected.
        problem: String,
    },
}
