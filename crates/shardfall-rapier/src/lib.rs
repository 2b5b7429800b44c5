//! # shardfall-rapier
//!
//! The physics backend of Shardfall on [Rapier](https://rapier.rs) (`rapier3d-f64`):
//! [`RapierBackend`] implements [`shardfall::backend::PhysicsBackend`], so the blast runtime
//! can drive real contacts between pieces. This is the only Shardfall crate that depends on
//! Rapier.
//!
//! ```
//! use glam::DVec3;
//! use shardfall::backend::{DynamicBody, PhysicsBackend, Pose};
//! use shardfall::fragment::MassProperties;
//! use shardfall::mesh::primitives::{box_at, cuboid};
//! use shardfall_rapier::{RapierBackend, RapierOptions};
//!
//! let mut physics = RapierBackend::new(RapierOptions::default());
//! // Ground: a large flat box whose top is at y = 0.
//! let ground = box_at(DVec3::new(-10.0, -1.0, -10.0), DVec3::new(10.0, 0.0, 10.0));
//! physics.add_static(0, &ground, Pose::IDENTITY);
//!
//! // A 1 m concrete cube, made 3 m up (its rest frame), dropped from there.
//! let cube = cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 3.0, 0.0));
//! let mass = MassProperties::of_mesh(&cube, 2400.0);
//! physics.add_dynamic(DynamicBody {
//!     id: 1,
//!     mesh: &cube,
//!     mass: mass.mass,
//!     centre_of_mass: mass.centroid,
//!     inertia: mass.inertia,
//!     pose: Pose::IDENTITY,
//!     linear_velocity: DVec3::ZERO,
//!     angular_velocity: DVec3::ZERO,
//!     debris: false,
//! });
//! for _ in 0..120 {
//!     physics.step(1.0 / 60.0);
//! }
//! // It fell about 2.5 m and rests on the ground.
//! let pose = physics.pose(1).unwrap();
//! assert!((pose.apply(mass.centroid).y - 0.5).abs() < 0.05);
//! ```
//!
//! See [`RapierBackend`] for the pose convention (Rapier bodies sit at their centre of
//! mass) and [`RapierOptions`] for the settings and their defaults.

mod backend;
mod options;
mod overlap;
mod shape;

pub use backend::{RapierBackend, RapierCounters, FALLBACK_DENSITY};
pub use options::RapierOptions;
/// The Rapier crate this backend is built on, for [`RapierBackend::world`] queries.
pub use rapier3d_f64 as rapier;
