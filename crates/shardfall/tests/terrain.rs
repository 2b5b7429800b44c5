//! Terrain craters: every test guards one invariant of `shardfall::terrain`.
//!
//! - `profile`: the surface after a crater matches the analytic bowl and lip, sampled
//!   inside triangles, within the bound the edge target gives.
//! - `topology`: refinement opens no edge (no T-junction) and respects the vertex budget.
//! - `seams`: tiles sharing a border are split and moved identically; no crack opens.
//! - `lips`: overlapping lips never lift ground above the largest clamp.
//! - `properties`: all of the above over random terrains and crater positions.
//! - `real`: the shared DEM, Mars photogrammetry tiles and heightfield.
//! - `errors`: bad input gets a typed error, never a panic; state survives a glb round trip.

#[path = "terrain/support.rs"]
mod support;

#[path = "terrain/errors.rs"]
mod errors;
#[path = "terrain/lips.rs"]
mod lips;
#[path = "terrain/profile.rs"]
mod profile;
#[path = "terrain/properties.rs"]
mod properties;
#[path = "terrain/real.rs"]
mod real;
#[path = "terrain/seams.rs"]
mod seams;
#[path = "terrain/topology.rs"]
mod topology;
