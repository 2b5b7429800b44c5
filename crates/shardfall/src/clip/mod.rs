//! The cutter: a mesh and a placed pattern in, closed fragments out, in one pass.
//!
//! Every inside/outside decision is exact: the mesh is brought into the pattern frame and
//! snapped to an integer grid (2^-24 of the blast radius), cell planes become integer
//! bisectors of snapped sites, and signs are evaluated in 256-bit integers behind an `f64`
//! filter. Exact zeros are broken by a symbolic perturbation (the mesh moved by
//! `(ε, ε², ε³)`), so no point ever lies on a plane. New vertices are keyed by their
//! symbolic origin (mesh edge × plane, triangle × cell edge, cell vertex), which makes
//! neighbouring fragments share them bit for bit.

mod assemble;
mod caps;
mod complex;
mod crew;
mod cut;
mod cutter;
pub(crate) mod triangulate;

pub(crate) use cut::{FxHasher, FxMap};
pub use cutter::{FractureError, FractureOptions, FractureStats, Fracturer, PreparedMesh};

/// Tests only: the pattern (concrete with uniform sites, or wood) and placement of a
/// random fracture case, as the cutter's proptests draw them.
#[cfg(test)]
pub(crate) fn random_case(
    seed: u64,
    cells: usize,
    wood: bool,
    at: [f64; 3],
    radius: f64,
) -> (crate::pattern::Pattern, crate::placement::Placement) {
    use crate::pattern::{Pattern, SitePacking};
    let pattern = if wood {
        Pattern::wood(cells, seed)
    } else {
        Pattern::concrete(cells, seed, SitePacking::Uniform)
    }
    .unwrap();
    let placement = crate::placement::Placement::random(seed, glam::DVec3::from(at), radius);
    (pattern, placement)
}
