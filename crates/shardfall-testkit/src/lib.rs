//! Dev-only fixtures and invariant checkers for Shardfall.
//!
//! The checkers re-derive every property from the raw buffers (their own vertex
//! welding, edge counting and volume), so a test that uses them checks the library
//! rather than trusting it.
//!
//! ```
//! use shardfall_testkit::{check_closed_manifold, check_oriented_outward, fixtures, volume};
//!
//! let torus = fixtures::torus(0.25, 1.0, 12, 24);
//! check_closed_manifold(&torus).unwrap();
//! check_oriented_outward(&torus).unwrap();
//! assert!(volume(&torus) > 0.0);
//!
//! let mut open = fixtures::unit_cube();
//! open.indices.pop();
//! open.surfaces.pop();
//! assert!(check_closed_manifold(&open).is_err());
//! ```

mod cells;
mod check;
mod data;
pub mod fixtures;
pub mod fuzz;
mod solids;
mod temp;

pub use cells::{check_bond_areas, check_inside_cell, check_shared_vertices, point_in_cell};
pub use check::{check_closed_manifold, check_oriented_outward, volume};
pub use data::{data_dir, digest, require_data};
pub use solids::signed_difference;
pub use temp::TempDir;
