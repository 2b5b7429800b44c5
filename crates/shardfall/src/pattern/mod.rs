//! Fracture patterns: convex cells stored as planes in point-normal form.
//!
//! A [`Pattern`] is generated offline ([`Pattern::concrete`], [`Pattern::wood`]), saved as
//! JSON ([`Pattern::to_json`], [`Pattern::from_json`]) and placed at run time by a
//! [`Placement`](crate::placement::Placement). Cells live in the pattern frame, where the
//! unit ball is the blast; outer cells are unbounded, so a placed pattern covers all space.
//!
//! Naming: a *plane* of a cell has its normal pointing out of the cell. `neighbor` is the
//! cell on the other side, or `-1` for a split plane (wood splits a column into pieces at
//! random heights along the grain). The plane shared by cells `i` and `j` is stored
//! bit-identically in both, negated in one of them.

pub mod file;
pub mod generate;
mod json;
pub mod library;
mod polytope;
mod validate;
pub mod wood;

pub use file::{PATTERN_FORMAT, PATTERN_VERSION};
pub use generate::{MAX_CELLS, MIN_SITE_DISTANCE, VORONOI_BOX_HALF};
pub use library::{PatternLibrary, LIBRARY_FORMAT};
pub use validate::{PatternError, PatternReport};
pub use wood::MIN_SPLIT_GAP;

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Destruction material: decides which pattern family breaks an object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Material {
    /// Rock-like polyhedra from a 3D Voronoi diagram.
    Concrete,
    /// Splinters: a 2D Voronoi diagram extruded along the grain, columns split in three.
    Wood,
}

impl Material {
    /// The lower-case name used in files and on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Material::Concrete => "concrete",
            Material::Wood => "wood",
        }
    }
}

impl std::str::FromStr for Material {
    type Err = PatternError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "concrete" => Ok(Material::Concrete),
            "wood" => Ok(Material::Wood),
            other => Err(PatternError::UnknownMaterial(other.to_string())),
        }
    }
}

/// One bounding plane of a cell, normal pointing out of the cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatternPlane {
    /// A point on the plane.
    pub point: DVec3,
    /// Unit normal, pointing out of the cell.
    pub normal: DVec3,
    /// The cell across this plane, or `-1` for a split plane.
    pub neighbor: i32,
}

/// A convex cell: the intersection of the inner half-spaces of its planes.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// The Voronoi site that generated the cell (pattern frame).
    pub site: DVec3,
    /// Bounding planes; unbounded cells simply have no plane in some directions.
    pub planes: Vec<PatternPlane>,
}

/// How sites are spread in the unit ball for a concrete pattern.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[non_exhaustive]
pub enum SitePacking {
    /// Uniform density in the unit ball.
    #[default]
    Uniform,
    /// Denser towards the centre: radius drawn as `u^(1/3 · (1 + strength))`, so
    /// `strength = 0` is uniform and larger values pack sites towards the blast centre
    /// (smaller pieces near the impact, as real blasts do).
    Centered {
        /// 0 = uniform; 1–3 are useful.
        strength: f64,
    },
}

/// A set of cells in the pattern frame, tiling all of space.
#[derive(Clone, Debug, PartialEq)]
pub struct Pattern {
    /// Which material this pattern breaks.
    pub material: Material,
    /// The seed it was generated from (informational).
    pub seed: u64,
    /// Wood only: the grain axis in the pattern frame (always `+Z` for generated patterns).
    /// Side planes are bisectors of the sites projected across the grain.
    pub grain: Option<DVec3>,
    /// The cells.
    pub cells: Vec<Cell>,
}

impl Pattern {
    /// Number of cells.
    #[must_use]
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True when the pattern has no cell.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
}
