//! Trees: keep one level of detail, split it into wood and leaves, and cache the split
//! per kind of tree (the paper's `LODTree` → `TreeWood` + `TreeLeaf`).
//!
//! ```
//! use glam::{DAffine3, DVec3};
//! use shardfall::mesh::{primitives, Mesh};
//! use shardfall::scene::{Lod, SceneObject, ScenePart, SourceMesh, TerrainInfo, TerrainType};
//! use shardfall::tree::{TreeCache, TreeOptions};
//!
//! // A trunk (a tall box) and one leaf card, as two glTF nodes named "trunk" and "leaves".
//! let trunk = primitives::box_at(DVec3::new(-0.2, 0.0, -0.2), DVec3::new(0.2, 4.0, 0.2));
//! let card = Mesh::new(
//!     vec![DVec3::new(0.0, 3.0, 0.0), DVec3::new(1.0, 3.0, 0.0), DVec3::new(1.0, 4.0, 0.0), DVec3::new(0.0, 4.0, 0.0)],
//!     vec![[0, 1, 2], [0, 2, 3]],
//! );
//! let part = |name: &str, mesh: Mesh, key: u64, at: DVec3| ScenePart {
//!     name: name.to_string(),
//!     mesh: mesh.translated(at),
//!     info: None,
//!     source: Some(SourceMesh { key, to_world: DAffine3::from_translation(at) }),
//! };
//! let tree_at = |at: DVec3| SceneObject {
//!     name: "oak".to_string(),
//!     info: Some(TerrainInfo::new(TerrainType::LodTree)),
//!     lods: vec![Lod { name: "Oak_LOD0".to_string(), parts: vec![
//!         part("trunk", trunk.clone(), 1, at),
//!         part("leaves", card.clone(), 2, at),
//!     ] }],
//!     extras: None,
//! };
//!
//! let mut cache = TreeCache::new();
//! let first = cache.split(&tree_at(DVec3::ZERO), &TreeOptions::default()).unwrap();
//! assert!(!first.hit);
//! assert_eq!((first.split.wood_triangles, first.split.leaf_triangles), (12, 2));
//! assert!(first.split.wood[0].axis.dot(DVec3::Y) > 0.99); // the grain runs up the trunk
//!
//! // The second tree of the kind is a lookup, placed by its own transform.
//! let second = cache.split(&tree_at(DVec3::new(30.0, 0.0, 5.0)), &TreeOptions::default()).unwrap();
//! assert!(second.hit);
//! let placed = second.split.placed(second.to_world);
//! assert_eq!(placed.leaves[0].mesh.positions[0], DVec3::new(30.0, 3.0, 5.0));
//! ```
//!
//! - [`select_lod`] picks the most detailed level ([`lod_suffix`] reads `Oak_LOD1`).
//! - [`split_tree`] classifies every triangle of that level as wood or leaf, in this order:
//!   1. the part's own [`TerrainInfo`](crate::scene::TerrainInfo) (`TreeWood`, `TreeLeaf`);
//!   2. its material's name, else its part's name: words beginning with `leaf`, `leaves`,
//!      `foliage`, `needle`, `frond`, `card`, `canopy` mark leaves; `bark`, `trunk`,
//!      `branch`, `wood`, `stem` mark wood (case-insensitive; a name with both says nothing);
//!   3. the shape of its connected component (triangles sharing a welded vertex), from
//!      the area-weighted principal spreads λ1 ≥ λ2 ≥ λ3 of its surface: a *flat sheet*
//!      (√(λ3/λ2) ≤ 0.02: leaf cards), a *bent sheet* (normals adding up to ≥ 0.5 of the
//!      area: fronds) or a *closed round volume* (boundary ≤ 0.25 √area and
//!      √(λ1/λ2) ≤ 2.5: low-poly canopies) is a leaf; anything else — tubes, open or
//!      closed — is wood. Components without area are leaves (there is nothing to fracture).
//!      Size is not used: in low-poly trees the canopy is the biggest component and the
//!      trunk a small one.
//!
//!   Wood components become [`WoodPart`]s with a [`grain_axis`]; those under 2 % of the
//!   largest one's area (twigs) are merged into the nearest larger part. Leaf components
//!   are grouped whole into at most 32 [`LeafCluster`]s by repeated median splits of their
//!   centroids. Meshes are cut apart along triangle boundaries only: every triangle of the
//!   kept level ends up, unchanged, in exactly one piece.
//! - [`TreeCache`] remembers splits by source mesh (or, without one, by a
//!   translation-invariant hash of the geometry) and hands back a [`TreeLookup`]: the split
//!   in the source frame and the transform that places it for this instance.
//!
//! Limits: a component that is half trunk, half canopy (one welded mesh) is classified as
//! a whole; a closed, squat wood component (a stump) looks like a canopy volume to the
//! shape rule; name it, or tag its part `tree_wood`.

mod cache;
mod classify;
mod cluster;
mod error;
mod grain;
mod lod;
mod options;
mod place;
mod split;

pub use cache::{TreeCache, TreeLookup};
pub use error::TreeError;
pub use grain::{grain_axis, grain_axis_near};
pub use lod::{lod_suffix, select_lod};
pub use options::TreeOptions;
pub use split::{split_tree, Classified, LeafCluster, TreeSplit, WoodPart};
