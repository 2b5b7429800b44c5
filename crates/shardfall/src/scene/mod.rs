//! Scenes of classified objects: what each object is ([`TerrainInfo`]) and its geometry.
//!
//! Shardfall does not read engine tags. An object's [`TerrainType`] and destruction
//! [`Material`] come from glTF node extras (`{"shardfall": {"terrain": "building",
//! "material": "concrete", "density": 2400}}`, inherited by child nodes), from a
//! classification file that maps node or material name patterns to a [`TerrainInfo`]
//! ([`Classification`]), or from code. Objects without one are static scenery: written
//! back, never destroyed.
//!
//! # How [`load`] turns nodes into objects
//!
//! - **Tags.** A node is tagged by its `extras.shardfall` (`material` and `density`
//!   optional, defaults from the terrain type), else — only when it is not inside an
//!   object already — by the first matching [`Classification`] rule. Extras win over rules.
//! - **Objects and inheritance.** A node tagged `ground`, `building` or `lod_tree` starts
//!   an object named after it; its untagged descendants are the object's parts and inherit
//!   its info (`part.info == None`). Rules are not applied inside an object, except to
//!   classify the primitives of a tree (below).
//! - **Tagged descendants.** A descendant whose extras say `tree_wood` or `tree_leaf` is a
//!   part with `info: Some(..)`, and its untagged descendants inherit that. A descendant
//!   whose extras say `ground`, `building` or `lod_tree` starts an object of its own (with
//!   its own subtree): a building inside a building breaks on its own, with its own
//!   material and mass.
//! - **Trees by material.** In a `lod_tree` object, the primitives of every part not
//!   tagged as a tree part by its extras are classified by the rules: the first
//!   `tree_wood` or `tree_leaf` rule matching the node name and the primitive's material. When
//!   one node's primitives fall into different classes, each material becomes its own
//!   part, `<node>/<material>`.
//! - **Loose tree parts.** `tree_wood`/`tree_leaf` nodes outside any object (a tree
//!   exported as `branches` and `leaves` at the file's root) are grouped per parent into
//!   one `lod_tree` object named after the parent, or at the root after the scene (else
//!   the file stem).
//! - **LODs.** Children of an object's root named `<x>_LOD<n>` (also `-LOD<n>`, `LOD<n>`,
//!   any case) are its levels, sorted by `n`; the root's own mesh and its other children
//!   are in every level. A node with `MSFT_lod` starts an object (inheriting the info
//!   around it, or scenery) whose first level is the node with its subtree and whose
//!   coarser levels are the nodes its `ids` name. Sibling objects `<x>_LOD0`, `<x>_LOD1`, …
//!   with the same parent and info become one object `<x>`. Levels without geometry and
//!   objects without geometry are dropped.
//! - **Scenery.** An untagged mesh node outside every object is a scenery object
//!   (`info: None`) of that node alone; its children are considered on their own.
//! - **Sources.** Every part has `source: Some(..)`: the key hashes the file content with
//!   the glTF mesh index (nodes instancing one mesh share it; a part split by material
//!   also hashes the material name), `to_world` is the node's world transform. An
//!   object's `extras` are its node's, as read.
//!
//! Objects come in the order of their first node in a depth-first walk of the file.

use glam::{DAffine3, DVec3};
use serde::{Deserialize, Serialize};

use crate::mesh::Mesh;
use crate::pattern::Material;

mod classify;
pub mod default;
mod error;
#[cfg(feature = "io")]
mod load;

pub use classify::{glob_match, tag_from_extras, ClassRule, Classification, MAX_DENSITY};
pub use error::SceneError;
#[cfg(feature = "io")]
pub use load::{from_bytes, from_hierarchy, load};

/// What an object is, for destruction (the paper's `TerrainInformation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TerrainType {
    /// The ground: craters.
    Ground,
    /// A building: fractured with a pattern of its material.
    Building,
    /// A whole tree, possibly with several LODs: one LOD is kept and split into wood and leaves.
    LodTree,
    /// Trunk and branches: fractured with a wood pattern along the grain.
    TreeWood,
    /// Leaves: released whole, never cut, short-lived.
    TreeLeaf,
}

impl TerrainType {
    /// Every terrain type, in declaration order.
    pub const ALL: [TerrainType; 5] = [
        TerrainType::Ground,
        TerrainType::Building,
        TerrainType::LodTree,
        TerrainType::TreeWood,
        TerrainType::TreeLeaf,
    ];

    /// The name used in files: `ground`, `building`, `lod_tree`, `tree_wood`, `tree_leaf`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            TerrainType::Ground => "ground",
            TerrainType::Building => "building",
            TerrainType::LodTree => "lod_tree",
            TerrainType::TreeWood => "tree_wood",
            TerrainType::TreeLeaf => "tree_leaf",
        }
    }

    /// Parses a file name of a terrain type (case-insensitive).
    #[must_use]
    pub fn parse(s: &str) -> Option<TerrainType> {
        let s = s.to_ascii_lowercase();
        TerrainType::ALL.into_iter().find(|t| t.name() == s)
    }

    /// The destruction material an object of this type has when none is given.
    #[must_use]
    pub fn default_material(self) -> Material {
        match self {
            TerrainType::Ground | TerrainType::Building => Material::Concrete,
            TerrainType::LodTree | TerrainType::TreeWood | TerrainType::TreeLeaf => Material::Wood,
        }
    }

    /// The density an object of this type has when none is given, kg/m³: 2400 for
    /// concrete and ground, 700 for wood, 300 for leaves (cards have almost no volume;
    /// leaf mass is nominal).
    #[must_use]
    pub fn default_density(self) -> f64 {
        match self {
            TerrainType::Ground | TerrainType::Building => 2400.0,
            TerrainType::LodTree | TerrainType::TreeWood => 700.0,
            TerrainType::TreeLeaf => 300.0,
        }
    }
}

/// How an object is destroyed: its terrain type, destruction material and density.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TerrainInfo {
    /// What the object is.
    pub terrain: TerrainType,
    /// Which pattern family breaks it.
    pub material: Material,
    /// Density in kg/m³ (mass = density × volume).
    pub density: f64,
}

impl TerrainInfo {
    /// The type with its default material and density.
    #[must_use]
    pub fn new(terrain: TerrainType) -> Self {
        TerrainInfo {
            terrain,
            material: terrain.default_material(),
            density: terrain.default_density(),
        }
    }

    /// The same with another material.
    #[must_use]
    pub fn with_material(mut self, material: Material) -> Self {
        self.material = material;
        self
    }

    /// The same with another density.
    #[must_use]
    pub fn with_density(mut self, density: f64) -> Self {
        self.density = density;
        self
    }
}

/// One part of an object's geometry: a named mesh (a glTF node, or a primitive).
#[derive(Clone, Debug, PartialEq)]
pub struct ScenePart {
    /// The node name.
    pub name: String,
    /// Geometry in world coordinates.
    pub mesh: Mesh,
    /// Set on a part whose own node (or the classification) says what it is, e.g. the
    /// `tree_leaf` node of a tree; `None` inherits the object's.
    pub info: Option<TerrainInfo>,
    /// Where the geometry came from, when it is an instance of shared source geometry (a
    /// glTF mesh used by several nodes): caches (the tree split) key on it.
    pub source: Option<SourceMesh>,
}

/// The identity of shared source geometry and the transform that placed this instance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SourceMesh {
    /// Identifies the source geometry: equal keys mean equal geometry before `to_world`
    /// (the loader hashes the file's content with the glTF mesh index).
    pub key: u64,
    /// Source frame → world: `part.mesh` is the source geometry transformed by this.
    pub to_world: DAffine3,
}

/// One level of detail of an object: its parts, most detailed level first.
#[derive(Clone, Debug, PartialEq)]
pub struct Lod {
    /// The level's name (`"LOD0"`, or the node name it came from).
    pub name: String,
    /// The level's geometry.
    pub parts: Vec<ScenePart>,
}

/// An object of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneObject {
    /// The original node name (fragments report it as their `source`).
    pub name: String,
    /// What it is; `None` is static scenery.
    pub info: Option<TerrainInfo>,
    /// Levels of detail, the most detailed first; an object without LODs has one.
    pub lods: Vec<Lod>,
    /// The node's extras as read (for writing the object back unchanged).
    pub extras: Option<serde_json::Value>,
}

impl SceneObject {
    /// A single-mesh object.
    #[must_use]
    pub fn new(name: impl Into<String>, mesh: Mesh, info: Option<TerrainInfo>) -> Self {
        let name = name.into();
        SceneObject {
            lods: vec![Lod {
                name: "LOD0".to_string(),
                parts: vec![ScenePart {
                    name: name.clone(),
                    mesh,
                    info: None,
                    source: None,
                }],
            }],
            name,
            info,
            extras: None,
        }
    }

    /// The most detailed level's parts merged into one mesh (materials merged by name).
    #[must_use]
    pub fn mesh(&self) -> Mesh {
        let mut mesh = Mesh::default();
        if let Some(lod) = self.lods.first() {
            for part in &lod.parts {
                mesh.append(&part.mesh);
            }
        }
        mesh
    }

    /// Bounds of every level, `None` when there are no vertices.
    #[must_use]
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let mut out: Option<(DVec3, DVec3)> = None;
        for part in self.lods.iter().flat_map(|l| &l.parts) {
            if let Some((lo, hi)) = part.mesh.bounds() {
                out = Some(match out {
                    Some((a, b)) => (a.min(lo), b.max(hi)),
                    None => (lo, hi),
                });
            }
        }
        out
    }
}

/// Objects in world coordinates, in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// The objects.
    pub objects: Vec<SceneObject>,
}
