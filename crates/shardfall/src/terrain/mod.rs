//! Craters in ground meshes and heightfields: the paper's bowl-and-lip profile, applied
//! after a local, conforming refinement that stays within a per-mesh vertex budget.
//!
//! ```
//! use glam::DVec3;
//! use shardfall::terrain::{CraterOptions, Ground, GroundOptions, GroundTile};
//!
//! // A flat 100 m × 100 m tile of two triangles, y up.
//! let mesh = shardfall::mesh::Mesh::new(
//!     vec![DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 100.0),
//!          DVec3::new(100.0, 0.0, 100.0), DVec3::new(100.0, 0.0, 0.0)],
//!     vec![[0, 1, 2], [0, 2, 3]],
//! );
//! let mut ground = Ground::new(vec![GroundTile::new(mesh)], &GroundOptions::default()).unwrap();
//! let outcome = ground.crater(DVec3::new(50.0, 0.0, 50.0), 8.0, &CraterOptions::default()).unwrap();
//! assert!(outcome.tiles[0].vertices_in_radius >= 80); // 8 m × the default multiplier 10
//! let lowest = ground.tiles()[0].mesh.positions.iter().map(|p| p.y).fold(0.0, f64::min);
//! assert!((lowest + 8.0).abs() < 1e-9); // depth = radius, at the centre
//! ```
//!
//! - [`Ground`] is the prepared object: the tiles, a uniform grid over their triangles in
//!   the horizontal plane and the per-vertex [`displacement`](GroundTile::displacement)
//!   (height above the undisturbed ground). Repeated craters touch only the triangles near
//!   them.
//! - [`CraterProfile`] is the shape, [`CraterOptions`] the refinement and budget.
//! - [`Heightfield`] is a regular height grid (16-bit PNG + JSON sidecar), deformed at grid
//!   resolution.
//!
//! Distances are horizontal (perpendicular to the [`UpAxis`]); vertices move along the up
//! axis only, so the horizontal footprint of every triangle is fixed for life, which is
//! what lets the spatial grid stay valid without rebuilding.

mod error;
mod grid;
mod ground;
mod heightfield;
mod profile;
mod refine;
mod stamp;
mod weld;

pub use error::CraterError;
pub use ground::{CraterOutcome, Ground, GroundOptions, GroundTile, TileOutcome};
pub use heightfield::{sidecar_path, Heightfield, HeightfieldOutcome};
pub use profile::CraterProfile;

use glam::{DVec2, DVec3};

/// Largest accepted crater radius, in metres (100 km).
pub const MAX_RADIUS: f64 = 1.0e5;

/// Name of the glTF vertex attribute (`SCALAR`, float) that carries
/// [`GroundTile::displacement`] from one run to the next: the vertex's height above the
/// undisturbed ground along the up axis, in metres. Absent means undisturbed (all zero).
pub const DISPLACEMENT_ATTRIBUTE: &str = "_SHARDFALL_DISPLACEMENT";

/// Refinement and budget of one crater.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct CraterOptions {
    /// The shape. Default: the paper's.
    pub profile: CraterProfile,
    /// Triangles within the lip radius are refined until no edge is longer than
    /// `max_edge_fraction × radius`, in `(0, 1]`. Default 1/8 (the bowl is then
    /// interpolated within 1.2 % of the depth).
    pub max_edge_fraction: f64,
    /// The paper's `radius × multiplier` rule: refinement continues (halving the edge
    /// target) until at least `ceil(radius × vertex_multiplier)` distinct vertices lie
    /// within the radius. Default 10 per metre of radius; 0 disables it.
    pub vertex_multiplier: f64,
    /// No mesh grows past this many vertices (Unity's 65,534 by default). When it binds,
    /// the longest edges nearest the centre are split first and the outcome says so.
    pub max_vertices: usize,
}

impl Default for CraterOptions {
    fn default() -> Self {
        CraterOptions {
            profile: CraterProfile::default(),
            max_edge_fraction: 0.125,
            vertex_multiplier: 10.0,
            max_vertices: 65_534,
        }
    }
}

impl CraterOptions {
    /// The options with another profile.
    #[must_use]
    pub fn with_profile(mut self, profile: CraterProfile) -> Self {
        self.profile = profile;
        self
    }

    /// The options with another edge fraction.
    #[must_use]
    pub fn with_max_edge_fraction(mut self, v: f64) -> Self {
        self.max_edge_fraction = v;
        self
    }

    /// The options with another vertex multiplier.
    #[must_use]
    pub fn with_vertex_multiplier(mut self, v: f64) -> Self {
        self.vertex_multiplier = v;
        self
    }

    /// The options with another per-mesh vertex budget.
    #[must_use]
    pub fn with_max_vertices(mut self, v: usize) -> Self {
        self.max_vertices = v;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`CraterError::InvalidOption`] naming the first bad field.
    pub fn validate(&self) -> Result<(), CraterError> {
        self.profile.validate()?;
        let f = self.max_edge_fraction;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(CraterError::InvalidOption {
                name: "max_edge_fraction",
                value: f,
                expected: "in (0, 1]",
            });
        }
        let m = self.vertex_multiplier;
        if !(m.is_finite() && (0.0..=1.0e4).contains(&m)) {
            return Err(CraterError::InvalidOption {
                name: "vertex_multiplier",
                value: m,
                expected: "between 0 and 10000",
            });
        }
        if self.max_vertices < 3 || self.max_vertices > u32::MAX as usize / 2 {
            return Err(CraterError::InvalidOption {
                name: "max_vertices",
                value: self.max_vertices as f64,
                expected: "between 3 and 2^31",
            });
        }
        Ok(())
    }
}

/// The up axis: craters lower ground against it and measure distances across it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum UpAxis {
    /// +X.
    PosX,
    /// −X.
    NegX,
    /// +Y, glTF's convention (the default).
    #[default]
    PosY,
    /// −Y.
    NegY,
    /// +Z, common in GIS and CAD.
    PosZ,
    /// −Z.
    NegZ,
}

impl UpAxis {
    /// Parses `x`, `+x`, `-x` (and the same for `y`, `z`), case-insensitive.
    #[must_use]
    pub fn parse(s: &str) -> Option<UpAxis> {
        Some(match s.trim().to_ascii_lowercase().as_str() {
            "x" | "+x" => UpAxis::PosX,
            "-x" => UpAxis::NegX,
            "y" | "+y" => UpAxis::PosY,
            "-y" => UpAxis::NegY,
            "z" | "+z" => UpAxis::PosZ,
            "-z" => UpAxis::NegZ,
            _ => return None,
        })
    }

    /// `"+x"`, `"-x"`, ... as [`parse`](Self::parse) reads it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            UpAxis::PosX => "+x",
            UpAxis::NegX => "-x",
            UpAxis::PosY => "+y",
            UpAxis::NegY => "-y",
            UpAxis::PosZ => "+z",
            UpAxis::NegZ => "-z",
        }
    }

    /// The unit up vector.
    #[must_use]
    pub fn vector(self) -> DVec3 {
        match self {
            UpAxis::PosX => DVec3::X,
            UpAxis::NegX => DVec3::NEG_X,
            UpAxis::PosY => DVec3::Y,
            UpAxis::NegY => DVec3::NEG_Y,
            UpAxis::PosZ => DVec3::Z,
            UpAxis::NegZ => DVec3::NEG_Z,
        }
    }

    /// Height of `p` along the axis.
    #[must_use]
    pub fn height(self, p: DVec3) -> f64 {
        p.dot(self.vector())
    }

    /// Coordinates of `p` in the horizontal plane (the two other axes, in x, y, z order).
    #[must_use]
    pub fn horizontal(self, p: DVec3) -> DVec2 {
        match self {
            UpAxis::PosX | UpAxis::NegX => DVec2::new(p.y, p.z),
            UpAxis::PosY | UpAxis::NegY => DVec2::new(p.x, p.z),
            UpAxis::PosZ | UpAxis::NegZ => DVec2::new(p.x, p.y),
        }
    }
}
