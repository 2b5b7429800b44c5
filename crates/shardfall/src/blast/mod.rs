//! The blast runtime: a [`World`] of classified objects, and what a [`Blast`] does to it.
//!
//! ```text
//! Blast{at, radius, power}
//!   └─ overlap query (BVH over object and piece bounds)
//!        ├─ ground      → crater (terrain)
//!        ├─ building    → fracture with a pattern of its material (object)
//!        ├─ lod_tree    → keep one LOD, split wood / leaves (tree cache)
//!        │    ├─ wood parts the blast meets → fracture, grain along the part
//!        │    └─ leaves → released whole, short-lived
//!        ├─ tree_wood   → fracture with a wood pattern along the grain
//!        ├─ tree_leaf   → released whole
//!        └─ a piece     → fractured again (leaves: pushed, never cut)
//!   └─ response: pieces whose centre is inside the radius become dynamic with an impulse
//!      ([`ImpulseLaw`]); the rest stay static in the support graph ([`crate::graph`])
//!   └─ support: pieces with no path to an anchor are released
//!   └─ lifecycle budget ([`crate::lifecycle`])
//! ```
//!
//! Everything that changes is reported as an [`Event`], so an engine can mirror the
//! world without polling. Same scene, options, blasts and seed: same result.

mod bvh;
mod dispatch;
mod record;
mod scenario;
mod step;
mod world;

pub use bvh::Bvh;
pub use record::Recorder;
pub use scenario::{
    run_scenario, BlastFailure, BlastReport, BlastTimings, RunReport, Scenario, ScenarioBlast,
    ScenarioError, StepStats,
};
pub use step::StepOutcome;
pub use world::{Piece, PieceKind, PieceState, World, WorldObject};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::lifecycle::{LifecycleError, LifecycleOptions};
use crate::object::ObjectOptions;
use crate::pattern::PatternLibrary;
use crate::terrain::{CraterError, CraterOptions, UpAxis};
use crate::tree::TreeOptions;

/// Largest accepted blast radius, metres.
pub const MAX_RADIUS: f64 = 10_000.0;
/// Largest accepted blast power.
pub const MAX_POWER: f64 = 1_000.0;

/// One explosion: where, how far it reaches, how hard it pushes (the paper's two sliders).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Blast {
    /// The centre, world coordinates.
    pub at: DVec3,
    /// Radius in metres: the pattern's unit ball and the crater radius.
    pub radius: f64,
    /// Dimensionless strength; 1 is the nominal blast. Scales the impulse.
    pub power: f64,
}

impl Blast {
    /// A blast of power 1.
    #[must_use]
    pub fn new(at: DVec3, radius: f64) -> Self {
        Blast {
            at,
            radius,
            power: 1.0,
        }
    }

    /// With this power.
    #[must_use]
    pub fn with_power(mut self, power: f64) -> Self {
        self.power = power;
        self
    }

    /// Checks the centre is finite, `0 < radius ≤` [`MAX_RADIUS`], `0 ≤ power ≤` [`MAX_POWER`].
    ///
    /// # Errors
    /// [`BlastError::InvalidBlast`] naming the bad field.
    pub fn validate(&self) -> Result<(), BlastError> {
        let bad =
            |field: &'static str, value: String| Err(BlastError::InvalidBlast { field, value });
        if !self.at.is_finite() {
            return bad("at", format!("{:?}", self.at.to_array()));
        }
        if !(self.radius.is_finite() && self.radius > 0.0 && self.radius <= MAX_RADIUS) {
            return bad("radius", self.radius.to_string());
        }
        if !(self.power.is_finite() && (0.0..=MAX_POWER).contains(&self.power)) {
            return bad("power", self.power.to_string());
        }
        Ok(())
    }
}

/// The push a blast gives a piece it releases.
///
/// The impulse is `J = power · impulse_per_area · A · (1 − d/R)²` N·s, where `A` is the
/// piece's cross-section (`V^(2/3)` for a solid of volume `V`, half the area of a leaf
/// cluster), `d` the distance from the blast centre to the piece's centre of mass and `R`
/// the radius: it grows linearly with power and falls to zero at the radius. Its
/// direction is from the centre to the piece, tilted up by `lift` (`dir + lift · up`,
/// normalised; straight up for a piece at the centre). Small pieces fly faster than
/// large ones of the same material (`Δv = J / m ∝ V^(-1/3)`), as debris does. With the
/// defaults a 0.1 m³ concrete piece at the centre leaves at about 13 m/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct ImpulseLaw {
    /// Impulse per square metre of cross-section at the centre for power 1, N·s/m²
    /// (default 15,000).
    pub impulse_per_area: f64,
    /// Upward tilt of the direction (default 0.3).
    pub lift: f64,
}

impl Default for ImpulseLaw {
    fn default() -> Self {
        ImpulseLaw {
            impulse_per_area: 15_000.0,
            lift: 0.3,
        }
    }
}

impl ImpulseLaw {
    /// The impulse for a piece of cross-section `area` whose centre is at `centre`.
    #[must_use]
    pub fn impulse(&self, blast: &Blast, centre: DVec3, area: f64, up: DVec3) -> DVec3 {
        let offset = centre - blast.at;
        let d = offset.length();
        let falloff = (1.0 - d / blast.radius).clamp(0.0, 1.0);
        let magnitude = blast.power * self.impulse_per_area * area * falloff * falloff;
        let dir = (offset.normalize_or_zero() + up * self.lift).normalize_or(up);
        dir * magnitude
    }
}

/// Options of a [`World`].
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct WorldOptions {
    /// The up axis (default `+Y`, glTF).
    pub up: UpAxis,
    /// Seed of every random choice (pattern pick, rotation); default 0.
    pub seed: u64,
    /// Patterns to pick from; `None`: the built-in libraries.
    pub patterns: Option<PatternLibrary>,
    /// How objects are made closed and cut (repair, solid or shell).
    pub object: ObjectOptions,
    /// Crater profile and refinement.
    pub crater: CraterOptions,
    /// The wood/leaf split.
    pub tree: TreeOptions,
    /// The push of released pieces.
    pub impulse: ImpulseLaw,
    /// Debris rules.
    pub lifecycle: LifecycleOptions,
    /// A static piece is anchored when its bottom lies within this distance (metres) of
    /// its object's original base (default 0.05).
    pub anchor_tolerance: f64,
    /// Two faces closer than this (metres) touch, for bonds between pieces of different
    /// fractures (default 1e-6).
    pub contact_tolerance: f64,
}

impl Default for WorldOptions {
    fn default() -> Self {
        WorldOptions {
            up: UpAxis::PosY,
            seed: 0,
            patterns: None,
            object: ObjectOptions::default(),
            crater: CraterOptions::default(),
            tree: TreeOptions::default(),
            impulse: ImpulseLaw::default(),
            lifecycle: LifecycleOptions::default(),
            anchor_tolerance: 0.05,
            contact_tolerance: 1e-6,
        }
    }
}

impl WorldOptions {
    /// With this seed.
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// With this up axis.
    #[must_use]
    pub fn with_up(mut self, up: UpAxis) -> Self {
        self.up = up;
        self
    }

    /// With these lifecycle options.
    #[must_use]
    pub fn with_lifecycle(mut self, lifecycle: LifecycleOptions) -> Self {
        self.lifecycle = lifecycle;
        self
    }

    /// With this pattern library.
    #[must_use]
    pub fn with_patterns(mut self, patterns: PatternLibrary) -> Self {
        self.patterns = Some(patterns);
        self
    }

    /// With these object options.
    #[must_use]
    pub fn with_object(mut self, object: ObjectOptions) -> Self {
        self.object = object;
        self
    }

    /// With this impulse law.
    #[must_use]
    pub fn with_impulse(mut self, impulse: ImpulseLaw) -> Self {
        self.impulse = impulse;
        self
    }
}

/// Why a piece left the support graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Release {
    /// Its centre was inside a blast's radius (leaves: their tree was hit).
    Blast,
    /// It lost every path to an anchor.
    Support,
}

impl Release {
    /// `"blast"` or `"support"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Release::Blast => "blast",
            Release::Support => "support",
        }
    }
}

/// What changed, for a host engine that mirrors the world. Ids are [`Piece`] ids (objects
/// have ids too: `0..objects`), never reused.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// An object or piece was cut (or a tree split): `id` is gone, `pieces` replace it.
    Fractured {
        /// The object or piece that was replaced.
        id: u32,
        /// Its original node name.
        source: String,
        /// The pieces that replace it, ascending.
        pieces: Vec<u32>,
        /// World time, s.
        time: f64,
    },
    /// A ground object was cratered: its mesh changed in place.
    Cratered {
        /// The ground object.
        id: u32,
        /// Its node name.
        source: String,
        /// World time, s.
        time: f64,
    },
    /// A piece became dynamic.
    Released {
        /// The piece.
        id: u32,
        /// Why.
        cause: Release,
        /// World time, s.
        time: f64,
    },
    /// A large piece over the budget broke into small ones (it is gone).
    Broken {
        /// The piece that broke.
        id: u32,
        /// Its small pieces, ascending.
        pieces: Vec<u32>,
        /// World time, s.
        time: f64,
    },
    /// A piece reached the end of its life and was removed.
    Expired {
        /// The piece.
        id: u32,
        /// World time, s.
        time: f64,
    },
}

/// Why the runtime refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum BlastError {
    /// A blast field is out of range.
    #[error("invalid blast: `{field}` = {value}")]
    InvalidBlast {
        /// The field.
        field: &'static str,
        /// Its value as given.
        value: String,
    },
    /// A world option is out of range.
    #[error("invalid world option `{field}`: {message}")]
    InvalidOption {
        /// The option.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The lifecycle options are out of range.
    #[error(transparent)]
    Lifecycle(#[from] LifecycleError),
    /// An object's geometry is unusable (NaN, out-of-range indices).
    #[error("object `{object}`: {message}")]
    InvalidObject {
        /// The object.
        object: String,
        /// What is wrong.
        message: String,
    },
    /// The ground objects cannot be prepared for craters, or a crater failed.
    #[error("ground: {0}")]
    Ground(#[from] CraterError),
    /// The pattern library has no pattern of a material an object needs.
    #[error("no {material} pattern in the library")]
    NoPattern {
        /// The material's name.
        material: &'static str,
    },
}
