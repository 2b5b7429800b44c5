//! Fragments and what the rest of the runtime needs of them: mass properties and bonds.

pub(crate) mod mass;

pub use mass::MassProperties;

use crate::mesh::Mesh;
use glam::DVec3;

/// One connected piece of the mesh inside one cell.
#[derive(Clone, Debug)]
pub struct Fragment {
    /// Index of the pattern cell this piece lies in.
    pub cell: u32,
    /// The closed, outward-oriented surface of the piece, in world coordinates. Cap
    /// triangles carry [`SurfaceId::INTERIOR`](crate::mesh::SurfaceId::INTERIOR).
    pub mesh: Mesh,
    /// Volume, centroid, inertia (for density 1; see [`MassProperties::with_density`]).
    pub mass: MassProperties,
    /// Axis-aligned bounds `(min, max)` in world coordinates.
    pub bounds: (DVec3, DVec3),
    /// True when every triangle of the piece is on the original exterior (no cut touched it).
    pub uncut: bool,
}

/// Two fragments that share cap area: the edge of the support graph.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bond {
    /// Index of the first fragment (the smaller index).
    pub a: u32,
    /// Index of the second fragment.
    pub b: u32,
    /// Area of the cap they share, in square metres.
    pub area: f64,
}

/// The outcome of one fracture.
#[derive(Clone, Debug, Default)]
pub struct FragmentSet {
    /// The pieces, ordered by cell, then by their first triangle.
    pub fragments: Vec<Fragment>,
    /// Pairs of fragments sharing cap area, ordered by `(a, b)`.
    pub bonds: Vec<Bond>,
}

impl FragmentSet {
    /// Sum of fragment volumes.
    #[must_use]
    pub fn total_volume(&self) -> f64 {
        self.fragments.iter().map(|f| f.mass.volume).sum()
    }
}
