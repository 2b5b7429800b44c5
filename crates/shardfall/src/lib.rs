//! # Shardfall
//!
//! Run-time destruction of environment meshes: buildings crumble into rock-like pieces,
//! trees splinter, the ground craters ([`terrain`]). This crate is the engine-agnostic core: mesh I/O, seeded fracture
//! patterns, and an exact, watertight Voronoi cutter.
//!
//! ```
//! use shardfall::prelude::*;
//!
//! // A closed mesh (here a box), a concrete pattern of 16 cells, placed at the impact.
//! let mesh = shardfall::mesh::primitives::cuboid(glam::DVec3::splat(0.5));
//! let pattern = Pattern::concrete(16, 7, SitePacking::Uniform).unwrap();
//! let placement = Placement::random(7, glam::DVec3::new(0.1, 0.0, -0.2), 0.8);
//!
//! let mut fracturer = Fracturer::new();
//! let set = fracturer.fracture(&mesh, &pattern, &placement, &FractureOptions::default()).unwrap();
//! let total: f64 = set.fragments.iter().map(|f| f.mass.volume).sum();
//! assert!((total - 1.0).abs() < 1e-9);
//!
//! // An object blasted many times is validated, laid out and analysed once; the same
//! // fragments (their triangles in the prepared copy's spatial order).
//! let prepared = PreparedMesh::new(&mesh).unwrap();
//! let again = fracturer
//!     .fracture_prepared(&prepared, &pattern, &placement, &FractureOptions::default())
//!     .unwrap();
//! assert_eq!(again.fragments.len(), set.fragments.len());
//! ```
//!
//! Modules follow the pipeline: [`mesh`] → [`pattern`] → [`placement`] → [`clip`] →
//! [`fragment`]. For input that is not closed, [`winding`] tells inside from outside by
//! generalized winding numbers and [`shell`] thickens surfaces into closed plates. See
//! `ARCHITECTURE.md` for the invariants each stage keeps.

pub mod backend;
pub mod blast;
pub mod clip;
pub mod fragment;
pub mod graph;
pub mod lifecycle;
pub mod math;
pub mod mesh;
pub mod object;
pub mod pattern;
pub mod placement;
pub mod repair;
pub mod scene;
pub mod shell;
pub mod terrain;
pub mod tree;
pub mod winding;

/// The types most programs need.
pub mod prelude {
    pub use crate::clip::{FractureError, FractureOptions, Fracturer, PreparedMesh};
    pub use crate::fragment::{Bond, Fragment, FragmentSet, MassProperties};
    pub use crate::mesh::{Mesh, SurfaceId};
    pub use crate::pattern::{Material, Pattern, PatternLibrary, SitePacking};
    pub use crate::placement::Placement;
    pub use crate::terrain::{
        CraterError, CraterOptions, CraterProfile, Ground, GroundOptions, GroundTile, UpAxis,
    };
}
