//! The tree stage's error type.

use crate::mesh::MeshError;

/// Why a tree could not be split. Every variant is about the input (the object or the
/// options): nothing in [`tree`](super) panics on caller data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TreeError {
    /// The object has no levels of detail at all. A scene loader always gives at least one
    /// level; build the object with [`SceneObject::new`](crate::scene::SceneObject::new).
    #[error("the tree object has no levels of detail")]
    NoLods,
    /// The kept level of detail (index `lod`) has no triangles in any of its parts, so
    /// there is nothing to split. Check that the right node was classified as a tree.
    #[error("level of detail {lod} of the tree has no triangles")]
    NoTriangles {
        /// Index of the kept level in `object.lods`.
        lod: usize,
    },
    /// Part `part` of the kept level has unusable buffers (NaN or infinite positions,
    /// indices out of range, attribute lengths that do not match).
    #[error("part {part} ({name}) of the tree is invalid: {source}")]
    InvalidMesh {
        /// Index of the part in the kept level.
        part: usize,
        /// The part's name.
        name: String,
        /// What [`Mesh::validate`](crate::mesh::Mesh::validate) found.
        #[source]
        source: MeshError,
    },
    /// Part `part`'s [`SourceMesh::to_world`](crate::scene::SourceMesh::to_world) is not
    /// finite or not invertible, so the cached split cannot be placed with it.
    #[error("part {part} of the tree has a non-finite or singular source transform")]
    InvalidTransform {
        /// Index of the part in the kept level.
        part: usize,
    },
    /// An option is out of its documented range; `name` says which one.
    #[error("invalid tree option {name} = {value}: {expected}")]
    InvalidOption {
        /// The option's field name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range.
        expected: &'static str,
    },
}
