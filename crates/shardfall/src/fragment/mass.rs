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
        local: &mut Vec<(DVec3, [f64; 6])>,
    ) -> Self {
        // Integrals of 1, x, y, z, x², y², z², xy, yz, zx over the solid (Tonon / Eberly).
        // Positions relative to the origin once per vertex (the same values as per
        // corner), with their six products (the same products as per corner).
        // x², y², z², xy, yz, zx: per lane `a·a' + b·b' + c·c' + s·s'`, summed left to
        // right (six independent lanes, so the compiler may pair them).
        let products = |p: DVec3| {
            [
                p.x * p.x,
                p.y * p.y,
                p.z * p.z,
                p.x * p.y,
                p.y * p.z,
                p.z * p.x,
            ]
        };
        local.clear();
        local.extend(positions.iter().map(|&p| {
            let l = p - origin;
            (l, products(l))
        }));
        let local = &local[..];
        let mut v = 0.0;
        let mut m1 = DVec3::ZERO;
        let mut m2 = [0.0f64; 6];
        for &[a, b, c] in indices {
            let (p0, e0) = local[a as usize];
            let (p1, e1) = local[b as usize];
            let (p2, e2) = local[c as usize];
            let d = p0.dot(p1.cross(p2));
            v += d;
            let s = p0 + p1 + p2;
            m1 += d * s;
            let es = products(s);
            for i in 0..6 {
                m2[i] += d * (e0[i] + e1[i] + e2[i] + es[i]);
            }
        }
        let (m2, mx) = (
            DVec3::new(m2[0], m2[1], m2[2]),
            DVec3::new(m2[3], m2[4], m2[5]),
        );
        let volume = v / 6.0;
        if volume.abs() < f64::MIN_POSITIVE {
            return MassProperties {
                volume,
                centroid: origin,
                mass: 0.0,
                inertia: DMat3::ZERO,
            };
        }
        let local_c = m1 / (24.0 * volume);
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
