//! The usual anchor test: does a piece's bottom lie on its object's original base?

use glam::DVec3;

/// Least `-normal · up` for a triangle to count as facing down (about 25° from straight
/// down): the base of a scanned or modelled object is rarely exactly flat.
const FACING_DOWN: f64 = 0.9;

/// True when `mesh` has a triangle facing down (unit normal · `up` < −0.9) whose three
/// corners all lie within `tolerance` (metres) of the height `base_height` along `up`,
/// the height being `position · up` with `up` normalized.
///
/// Use it on the fragments of a fracture with the object's lowest height: a fragment that
/// kept part of the original bottom face rests on the ground and anchors the support
/// graph. Degenerate triangles, a zero or non-finite `up` and out-of-range indices count
/// as no contact; a negative tolerance is taken as zero.
///
/// ```
/// use glam::DVec3;
/// use shardfall::graph::rests_on_base;
/// use shardfall::mesh::primitives::box_at;
///
/// let block = box_at(DVec3::ZERO, DVec3::ONE);
/// assert!(rests_on_base(&block, 0.0, DVec3::Y, 1e-9));
/// assert!(!rests_on_base(&block.translated(DVec3::Y), 0.0, DVec3::Y, 1e-9));
/// ```
#[must_use]
pub fn rests_on_base(
    mesh: &crate::mesh::Mesh,
    base_height: f64,
    up: DVec3,
    tolerance: f64,
) -> bool {
    let up = up.normalize_or_zero();
    if up == DVec3::ZERO {
        return false;
    }
    let tolerance = tolerance.max(0.0);
    mesh.indices.iter().any(|tri| {
        let mut p = [DVec3::ZERO; 3];
        for (k, &i) in tri.iter().enumerate() {
            match mesh.positions.get(i as usize) {
                Some(&q) => p[k] = q,
                None => return false,
            }
        }
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        n.dot(up) < -FACING_DOWN
            && p.iter()
                .all(|q| (q.dot(up) - base_height).abs() <= tolerance)
    })
}
