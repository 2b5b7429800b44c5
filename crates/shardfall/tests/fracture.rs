//! Fracture: what [`Fracturer::fracture`](shardfall::clip::Fracturer::fracture) promises.
//!
//! The invariant: on a closed, consistently oriented input the output is a set of
//! closed, outward 2-manifold fragments, each inside its (placed) cell, whose volumes add
//! up to the input's, whose caps lie on cell faces and are marked interior while the
//! exterior keeps its source surfaces, and whose neighbours share their cut faces bit
//! for bit (no crack, no T-junction), with bonds exactly where cap area is shared. Cells
//! hold exactly the volume of `mesh ∩ cell`. The output is deterministic. Bad input is a
//! typed error, never a panic.
//!
//! Index (one module per concern, under `tests/fracture/`):
//! - `support`: the checks every test runs (`check_set`, the crack check, digests);
//! - `real_meshes`: every closed mesh of `../shared/data` (skipped when absent);
//! - `oracle`: per-cell volumes against an independent half-space polytope clipper;
//! - `properties`: property tests over solids, patterns and placements, and the
//!   metamorphic rotation/translation test;
//! - `wood`: wood patterns along any grain, T-junctions between columns;
//! - `determinism`: identical buffers across instances, calls and threads; a pinned digest;
//! - `errors`: every documented error, and the shared problem meshes;
//! - `degenerate`: blasts that cut nothing, meshes lying exactly on cell planes.
//!
//! Tests named `bug_*` pin library bugs found by this suite (each documents its minimal
//! reproduction and the expected result); they fail until the cutter is fixed.
//! Property tests draw new cases on every run; `PROPTEST_CASES=n` runs `n` of each.

#[path = "fracture/degenerate.rs"]
mod degenerate;
#[path = "fracture/determinism.rs"]
mod determinism;
#[path = "fracture/errors.rs"]
mod errors;
#[path = "fracture/oracle.rs"]
mod oracle;
#[path = "fracture/properties.rs"]
mod properties;
#[path = "fracture/real_meshes.rs"]
mod real_meshes;
#[path = "fracture/support.rs"]
mod support;
#[path = "fracture/wood.rs"]
mod wood;
