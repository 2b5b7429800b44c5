//! Volume, centroid and inertia tensor of a closed triangle mesh (divergence theorem).

use crate::mesh::Mesh;
use glam::{DMat3, DVec3};

/// Mass properties of a closed solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    /// Volume in cubic metres.
    pub volume: f64,
    /// Centre of mass (uniform density), world coordinates.
    pub centroid: DVec3,
    /// Mass in kilograms for the density it was computed with.
    pub mass: f64,
    /// Inertia tensor about the centroid, world axes, kg·m².
    pub inertia: DMat3,
}

/// Whether `volume`, computed as [`MassProperties::of_triangles`] does over these
/// triangles about `origin`, is smaller than the rounding error of its own sum: then
/// neither its size nor its sign means anything (a sliver whose two sides coincide to
/// rounding, left by a cut through self-overlapping input).
pub(crate) fn volume_is_rounding(
    positions: &[DVec3],
    indices: &[[u32; 3]],
    origin: DVec3,
    volume: f64,
) -> bool {
    let mut abs = 0.0;
    for &[a, b, c] in indices {
        let p0 = positions[a as usize] - origin;
        let p1 = positions[b as usize] - origin;
        let p2 = positions[c as usize] - origin;
        abs += p0.dot(p1.cross(p2)).abs();
    }
    // Each triple product is good to a few ulps of its magnitude and the sum loses at
    // most one ulp of the running total per term.
    (6.0 * volume).abs() <= (indices.len() as f64 + 8.0) * f64::EPSILON * abs
}

impl MassProperties {
    /// Mass properties of a closed, outward-oriented mesh of the given density.
    ///
    /// Computed about a local origin (the bounds centre) so large world coordinates lose no
    /// precision.
    #[must_use]
    pub fn of_mesh(mesh: &Mesh, density: f64) -> Self {
        let origin = mesh
            .bounds()
            .map_or(DVec3::ZERO, |(lo, hi)| (lo + hi) * 0.5);
        Self::of_triangles(&mesh.positions, &mesh.indices, origin, density)
    }

    /// [`MassProperties::of_mesh`] of the triangles `indices` over `positions`, integrated
    /// about `origin` (for callers that already know the bounds centre).
    pub(crate) fn of_triangles(
        positions: &[DVec3],
        indices: &[[u32; 3]],
        origin: DVec3,
        density: f64,
    ) -> Self {
        Self::of_triangles_in(positions, indices, origin, density, &mut Vec::new())
    }

    /// [`MassProperties::of_triangles`] with the per-vertex buffer in `local` (reused by
    /// callers that integrate many pieces, so big ones do not fault in fresh pages).
    pub(crate) fn of_triangles_in(
        positions: &[DVec3],
        indices: &[[u32; 3]],
        origin: DVec3,
        density: f64,
        local: &mut Vec<MassTerms>,
    ) -> Self {
        // Positions relative to the origin once per vertex (the same values as per
        // corner), with their six products (the same products as per corner).
        local.clear();
        local.extend(positions.iter().map(|&p| MassSums::terms(p, origin)));
        let local = &local[..];
        let mut sums = MassSums::default();
        for &[a, b, c] in indices {
            sums.add(local[a as usize], local[b as usize], local[c as usize]);
        }
        sums.finish(origin, density)
    }

    /// The same properties for another density.
    #[must_use]
    pub fn with_density(&self, density: f64) -> Self {
        let ratio = if self.mass != 0.0 {
            density * self.volume / self.mass
        } else {
            0.0
        };
        MassProperties {
            volume: self.volume,
            centroid: self.centroid,
            mass: self.volume * density,
            inertia: self.inertia * ratio,
        }
    }
}

/// A vertex's terms in the mass integral: its position relative to the integral's origin
/// and that position's six products (x², y², z², xy, yz, zx).
pub(crate) type MassTerms = (DVec3, [f64; 6]);

/// Running sums of the mass integral over a closed mesh's triangles, about an origin the
/// caller fixes (Tonon / Eberly: the integrals of 1, x, y, z, x², y², z², xy, yz, zx over
/// the solid, as sums over its triangles). The fracture adds each fragment's triangles as
/// it builds them, about the fragment's first vertex; [`MassProperties::of_triangles`]
/// about the bounds centre.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct MassSums {
    v: f64,
    m1: DVec3,
    m2: [f64; 6],
}

impl MassSums {
    /// The terms of the vertex at `p` (see [`MassTerms`]).
    #[inline(always)]
    pub(crate) fn terms(p: DVec3, origin: DVec3) -> MassTerms {
        let l = p - origin;
        (l, products(l))
    }

    /// Adds the triangle whose corners have these terms.
    #[inline(always)]
    pub(crate) fn add(&mut self, (p0, e0): MassTerms, (p1, e1): MassTerms, (p2, e2): MassTerms) {
        let d = p0.dot(p1.cross(p2));
        self.v += d;
        let s = p0 + p1 + p2;
        self.m1 += d * s;
        let es = products(s);
        // Per lane `a·a' + b·b' + c·c' + s·s'`, summed left to right (six independent
        // lanes, so the compiler may pair them).
        for i in 0..6 {
            self.m2[i] += d * (e0[i] + e1[i] + e2[i] + es[i]);
        }
    }

    /// The mass properties of the sums, about `origin` (the one the terms were taken
    /// about), for `density`.
    pub(crate) fn finish(&self, origin: DVec3, density: f64) -> MassProperties {
        let (m2, mx) = (
            DVec3::new(self.m2[0], self.m2[1], self.m2[2]),
            DVec3::new(self.m2[3], self.m2[4], self.m2[5]),
        );
        let volume = self.v / 6.0;
        if volume.abs() < f64::MIN_POSITIVE {
            return MassProperties {
                volume,
                centroid: origin,
                mass: 0.0,
                inertia: DMat3::ZERO,
            };
        }
        let local_c = self.m1 / (24.0 * volume);
        // Second moments about the local origin.
        let sxx = m2.x / 120.0;
        let syy = m2.y / 120.0;
        let szz = m2.z / 120.0;
        let sxy = mx.x / 120.0;
        let syz = mx.y / 120.0;
        let szx = mx.z / 120.0;
        // Shift to the centroid (parallel axis), per unit density.
        let c = local_c;
        let cxx = sxx - volume * c.x * c.x;
        let cyy = syy - volume * c.y * c.y;
        let czz = szz - volume * c.z * c.z;
        let cxy = sxy - volume * c.x * c.y;
        let cyz = syz - volume * c.y * c.z;
        let czx = szx - volume * c.z * c.x;
        let inertia = DMat3::from_cols(
            DVec3::new(cyy + czz, -cxy, -czx),
            DVec3::new(-cxy, cxx + czz, -cyz),
            DVec3::new(-czx, -cyz, cxx + cyy),
        ) * density;
        MassProperties {
            volume,
            centroid: origin + c,
            mass: volume * density,
            inertia,
        }
    }
}

/// x², y², z², xy, yz, zx.
#[inline(always)]
fn products(p: DVec3) -> [f64; 6] {
    [
        p.x * p.x,
        p.y * p.y,
        p.z * p.z,
        p.x * p.y,
        p.y * p.z,
        p.z * p.x,
    ]
}
