//! Flat indexed triangle meshes, their validation and (with the `io` feature) file I/O.
//!
//! A [`Mesh`] is the interchange type of the whole crate: positions in `f64` (so large
//! terrain coordinates keep their precision), optional per-vertex normals and UVs, and one
//! [`SurfaceId`] per triangle that tells the original exterior (with its source material)
//! from the interior caps that fracture creates.
//!
//! Topology is always judged on positions, never on vertex indices: two vertices with
//! bit-identical positions are the same point (vertices are routinely split at UV and
//! normal seams by every file format). [`Topology`] holds that welded view.

pub mod isosurface;
pub mod primitives;
mod topology;
mod validate;

#[cfg(feature = "io")]
pub mod io;

pub use topology::NO_NEIGHBOR;
pub use topology::{ClosedAnalysis, EdgeReport, Topology};
pub use validate::{MeshError, ValidationReport};

use glam::{DVec2, DVec3, Vec2, Vec3};

/// What a triangle is a piece of: the original exterior (with its material index into the
/// source's materials) or an interior cap made by fracture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SurfaceId(pub u32);

impl SurfaceId {
    /// The surface of every cap (cut face) fracture creates. Written with the material `interior`.
    pub const INTERIOR: SurfaceId = SurfaceId(u32::MAX);

    /// An exterior surface with the given source material index.
    #[must_use]
    pub const fn exterior(material: u32) -> Self {
        SurfaceId(material)
    }

    /// True for caps made by fracture.
    #[must_use]
    pub const fn is_interior(self) -> bool {
        self.0 == u32::MAX
    }
}

/// A flat indexed triangle mesh.
///
/// Invariants kept by [`Mesh::validate`]: `indices` in range, `normals`/`uvs` (when present)
/// as long as `positions`, `surfaces` as long as `indices`, all values finite.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, in metres.
    pub positions: Vec<DVec3>,
    /// Optional per-vertex normals (unit length), same length as `positions`.
    pub normals: Option<Vec<Vec3>>,
    /// Optional per-vertex texture coordinates, same length as `positions`.
    pub uvs: Option<Vec<Vec2>>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub indices: Vec<[u32; 3]>,
    /// One surface id per triangle.
    pub surfaces: Vec<SurfaceId>,
    /// Names of the exterior materials, indexed by [`SurfaceId`]; may be empty.
    pub materials: Vec<String>,
}

impl Mesh {
    /// A mesh from positions and triangles, every triangle on exterior surface 0.
    #[must_use]
    pub fn new(positions: Vec<DVec3>, indices: Vec<[u32; 3]>) -> Self {
        let surfaces = vec![SurfaceId::exterior(0); indices.len()];
        Mesh {
            positions,
            normals: None,
            uvs: None,
            indices,
            surfaces,
            materials: Vec::new(),
        }
    }

    /// Number of triangles.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// The three corner positions of triangle `t`.
    #[must_use]
    pub fn triangle(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.indices[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Axis-aligned bounds `(min, max)`; `None` for a mesh without vertices.
    #[must_use]
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))),
        )
    }

    /// Signed volume by the divergence theorem (positive for a closed, outward-oriented mesh).
    #[must_use]
    pub fn signed_volume(&self) -> f64 {
        let origin = self
            .bounds()
            .map_or(DVec3::ZERO, |(lo, hi)| (lo + hi) * 0.5);
        self.indices
            .iter()
            .map(|&[a, b, c]| {
                let pa = self.positions[a as usize] - origin;
                let pb = self.positions[b as usize] - origin;
                let pc = self.positions[c as usize] - origin;
                pa.dot(pb.cross(pc))
            })
            .sum::<f64>()
            / 6.0
    }

    /// Total surface area.
    #[must_use]
    pub fn area(&self) -> f64 {
        (0..self.indices.len())
            .map(|t| {
                let [a, b, c] = self.triangle(t);
                (b - a).cross(c - a).length() * 0.5
            })
            .sum()
    }

    /// The same mesh with every position moved by `offset`.
    #[must_use]
    pub fn translated(mut self, offset: DVec3) -> Self {
        for p in &mut self.positions {
            *p += offset;
        }
        self
    }

    /// Appends `other`, keeping its surfaces (material indices are remapped by name).
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        let had = !self.positions.is_empty();
        self.positions.extend_from_slice(&other.positions);
        merge_attr(
            &mut self.normals,
            &other.normals,
            base as usize,
            other.positions.len(),
            had,
            Vec3::Y,
        );
        merge_attr(
            &mut self.uvs,
            &other.uvs,
            base as usize,
            other.positions.len(),
            had,
            Vec2::ZERO,
        );
        self.indices.extend(
            other
                .indices
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        for s in &other.surfaces {
            let mapped = if s.is_interior() {
                *s
            } else {
                match other.materials.get(s.0 as usize) {
                    Some(name) => {
                        let idx = self
                            .materials
                            .iter()
                            .position(|m| m == name)
                            .unwrap_or_else(|| {
                                self.materials.push(name.clone());
                                self.materials.len() - 1
                            });
                        SurfaceId::exterior(idx as u32)
                    }
                    None => *s,
                }
            };
            self.surfaces.push(mapped);
        }
    }
}

fn merge_attr<T: Copy>(
    mine: &mut Option<Vec<T>>,
    theirs: &Option<Vec<T>>,
    base: usize,
    count: usize,
    had: bool,
    fill: T,
) {
    match (mine.as_mut(), theirs) {
        (Some(m), Some(t)) => m.extend_from_slice(t),
        (Some(m), None) => m.extend(std::iter::repeat_n(fill, count)),
        (None, Some(t)) => {
            let mut v = if had { vec![fill; base] } else { Vec::new() };
            v.extend_from_slice(t);
            *mine = Some(v);
        }
        (None, None) => {}
    }
}

/// Planar UVs for cap faces: the point projected on two axes of the cap plane, in metres.
#[must_use]
pub fn planar_uv(p: DVec3, normal: DVec3) -> DVec2 {
    let (u, v) = plane_axes(normal);
    DVec2::new(p.dot(u), p.dot(v))
}

/// Two unit axes spanning the plane with the given normal, chosen deterministically.
#[must_use]
pub fn plane_axes(normal: DVec3) -> (DVec3, DVec3) {
    let n = normal.normalize_or(DVec3::Z);
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let u = helper.cross(n).normalize();
    let v = n.cross(u);
    (u, v)
}
