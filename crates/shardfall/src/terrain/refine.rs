//! Geometry of refinement: which triangles a crater touches, their longest edges, and the
//! split of a triangle by the subset of its edges marked for bisection.
//!
//! Splitting by marked edges (1 → 2, 2 → 3, 3 → 4 triangles) is conforming whatever the
//! subset: an edge is split at its midpoint on every triangle that has it, so no
//! T-junction can appear. Which edges are marked is decided per edge (keyed by the welded
//! endpoint positions), so triangles in different tiles agree.

use glam::{DVec2, DVec3};

/// Squared distance from `p` to the segment `a b`.
fn segment_distance_sq(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let len = ab.length_squared();
    let t = if len > 0.0 {
        ((p - a).dot(ab) / len).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).length_squared()
}

/// Whether the triangle (in the horizontal plane) meets the disc of radius `r` at `c`.
pub(super) fn meets_disc(t: [DVec2; 3], c: DVec2, r: f64) -> bool {
    let r2 = r * r;
    // Fast paths, with the answer of the full test: a corner in the disc (the segment
    // test below finds it exactly, as the start of its segment), or a bounding box
    // clearly out of it (the margin covers the rounding of the segment test's points).
    if t.iter().any(|&p| (p - c).length_squared() <= r2) {
        return true;
    }
    let (lo, hi) = bounds2(t);
    let dx = (lo.x - c.x).max(c.x - hi.x).max(0.0);
    let dy = (lo.y - c.y).max(c.y - hi.y).max(0.0);
    let gap = dx * dx + dy * dy;
    if gap > r2 * (1.0 + 1e-9) && gap.sqrt() > r + 1e-9 * (hi - lo).max_element() {
        return false;
    }
    let cross = |a: DVec2, b: DVec2| (b - a).perp_dot(c - a);
    let (s0, s1, s2) = (cross(t[0], t[1]), cross(t[1], t[2]), cross(t[2], t[0]));
    let inside = (s0 >= 0.0 && s1 >= 0.0 && s2 >= 0.0) || (s0 <= 0.0 && s1 <= 0.0 && s2 <= 0.0);
    if inside && (s0 != 0.0 || s1 != 0.0 || s2 != 0.0) {
        return true;
    }
    (0..3).any(|i| segment_distance_sq(c, t[i], t[(i + 1) % 3]) <= r2)
}

/// Horizontal bounds of a triangle.
pub(super) fn bounds2(t: [DVec2; 3]) -> (DVec2, DVec2) {
    (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

/// The longest edge `i` (from corner `i` to `i + 1`) and its length; ties go to the
/// lowest edge key so the choice does not depend on how the triangle is rotated.
pub(super) fn longest_edge(p: [DVec3; 3], keys: [u64; 3]) -> (usize, f64) {
    let mut best = (0, -1.0, u64::MAX);
    for i in 0..3 {
        let l = (p[(i + 1) % 3] - p[i]).length_squared();
        if l > best.1 || (l == best.1 && keys[i] < best.2) {
            best = (i, l, keys[i]);
        }
    }
    (best.0, best.1.sqrt())
}

/// The children of triangle `v` whose edges `i` with `mid[i] = Some(m)` are split at
/// vertex `m`, in the parent's winding. `pos` gives vertex positions (to pick the shorter
/// diagonal when two edges are split).
pub(super) fn split(
    v: [u32; 3],
    mid: [Option<u32>; 3],
    pos: impl Fn(u32) -> DVec3,
    out: &mut Vec<[u32; 3]>,
) {
    out.clear();
    match mid {
        [Some(m0), Some(m1), Some(m2)] => {
            out.extend([[v[0], m0, m2], [m0, v[1], m1], [m2, m1, v[2]], [m0, m1, m2]]);
        }
        _ => {
            let count = mid.iter().filter(|m| m.is_some()).count();
            if count == 1 {
                let i = mid.iter().position(Option::is_some).unwrap_or(0);
                let m = mid[i].unwrap_or(v[i]);
                let (a, b, c) = (v[i], v[(i + 1) % 3], v[(i + 2) % 3]);
                out.extend([[a, m, c], [m, b, c]]);
            } else if count == 2 {
                let k = mid.iter().position(Option::is_none).unwrap_or(0);
                let (a, b, c) = (v[k], v[(k + 1) % 3], v[(k + 2) % 3]);
                let p = mid[(k + 1) % 3].unwrap_or(b); // on b–c
                let q = mid[(k + 2) % 3].unwrap_or(c); // on c–a
                out.push([p, c, q]);
                if pos(a).distance_squared(pos(p)) <= pos(b).distance_squared(pos(q)) {
                    out.extend([[a, b, p], [a, p, q]]);
                } else {
                    out.extend([[a, b, q], [b, p, q]]);
                }
            } else {
                out.push(v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(t: [u32; 3], p: &[DVec3]) -> f64 {
        let [a, b, c] = t.map(|i| p[i as usize]);
        (b - a).cross(c - a).y * 0.5
    }

    #[test]
    fn every_split_pattern_keeps_area_and_winding() {
        // Corners then the midpoints of edges 0, 1, 2.
        let mut p = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 4.0),
            DVec3::new(3.0, 0.0, 1.0),
        ];
        for i in 0..3 {
            p.push((p[i] + p[(i + 1) % 3]) * 0.5);
        }
        let whole = area([0, 1, 2], &p);
        let mut out = Vec::new();
        for mask in 0u8..8 {
            let mid = [0, 1, 2].map(|i| (mask >> i & 1 == 1).then_some(3 + i as u32));
            split([0, 1, 2], mid, |i| p[i as usize], &mut out);
            assert_eq!(out.len(), 1 + mask.count_ones() as usize);
            let sum: f64 = out.iter().map(|&t| area(t, &p)).sum();
            assert!((sum - whole).abs() < 1e-12, "mask {mask}");
            assert!(
                out.iter().all(|&t| area(t, &p) * whole > 0.0),
                "mask {mask}"
            );
        }
    }

    #[test]
    fn disc_test_sees_inside_edges_and_misses() {
        let t = [DVec2::ZERO, DVec2::new(10.0, 0.0), DVec2::new(0.0, 10.0)];
        assert!(meets_disc(t, DVec2::new(1.0, 1.0), 0.1));
        assert!(meets_disc(t, DVec2::new(5.0, -0.5), 0.6));
        assert!(!meets_disc(t, DVec2::new(5.0, -0.5), 0.4));
        assert!(!meets_disc(t, DVec2::new(8.0, 8.0), 1.0));
    }
}
