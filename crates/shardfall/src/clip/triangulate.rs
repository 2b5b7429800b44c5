//! Cap triangulation: a fan for strictly convex caps; exact ear clipping for caps without
//! holes; spade's constrained Delaunay triangulation for the rest and for whatever the ear
//! clipping gives up on; and an ear-clipping fallback that adds no vertex.
//!
//! Whatever path is taken, the triangles use exactly the loop vertices and every loop edge
//! once in its own direction, so the fragment stays closed even when rounding to 2D made
//! the geometry ambiguous (the fallback is then only geometrically imperfect).

use glam::DVec2;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// Triangulates the region bounded by `loops` (counter-clockwise outer loops, clockwise
/// holes; indices into `pts`). Returns true when the fallback was needed.
pub(crate) fn triangulate(pts: &[DVec2], loops: &[Vec<u32>], out: &mut Vec<[u32; 3]>) -> bool {
    triangulate_with(pts, loops, out, &mut EarScratch::default())
}

/// The ear clipping's buffers, kept by a caller that triangulates many caps (they would
/// otherwise be allocated and freed for every cap).
#[derive(Default)]
pub(crate) struct EarScratch {
    p: Vec<DVec2>,
    prev: Vec<u32>,
    next: Vec<u32>,
    reflex: Vec<(u32, u32)>,
    alive: Vec<bool>,
}

/// [`triangulate`] with the ear clipping's buffers in `scratch`.
pub(crate) fn triangulate_with(
    pts: &[DVec2],
    loops: &[Vec<u32>],
    out: &mut Vec<[u32; 3]>,
    scratch: &mut EarScratch,
) -> bool {
    if loops.len() == 1 && strictly_convex(pts, &loops[0]) {
        let l = &loops[0];
        for k in 1..l.len() - 1 {
            out.push([l[0], l[k], l[k + 1]]);
        }
        return false;
    }
    if ear_clip_exact(pts, loops, out, scratch) {
        return false;
    }
    if let Some(tris) = cdt(pts, loops) {
        out.extend(tris);
        return false;
    }
    fallback(pts, loops, out);
    true
}

/// Ear clipping with exact orientation tests, for caps whose loops all run
/// counter-clockwise (no hole; each loop is then a region of its own and is clipped alone).
///
/// An ear is a strictly convex corner whose triangle holds no other vertex of the loop, on
/// its boundary included. Only the corners that were not strictly convex when the loop was
/// entered are checked: in a simple polygon a vertex in a convex corner's triangle implies
/// a non-convex one there (the one farthest from the diagonal has both neighbours on the
/// diagonal's side and the polygon's inside beyond it), and clipping an ear only narrows
/// its neighbours' corners, so no corner turns reflex later. The next ear is sought two
/// corners on, as in earcut, which avoids long fans of slivers. The corners to check are
/// kept sorted by their z-order (Morton) key in the loop's box, as earcut does: the corners
/// in an ear's bounding box have keys between those of the box's corners, so an ear looks
/// only at that range (any corner in its triangle blocks it: the order they are looked at
/// in decides nothing).
///
/// Returns false, with `out` as it was, when a loop has no ear left (it is not simple once
/// rounded to 2D, or degenerate), when some loop is a hole or too short, or when the
/// corners looked at pass a budget linear in the loop's size (many reflex corners near
/// many ears; a fraction of what the constrained Delaunay path would cost): that path then
/// decides.
fn ear_clip_exact(
    pts: &[DVec2],
    loops: &[Vec<u32>],
    out: &mut Vec<[u32; 3]>,
    scratch: &mut EarScratch,
) -> bool {
    // Every loop a region of its own, checked before any is clipped.
    if loops.iter().any(|l| {
        l.len() < 3 || l.iter().any(|&i| !pts[i as usize].is_finite()) || signed_area(pts, l) <= 0.0
    }) {
        return false;
    }
    let start = out.len();
    let orient_exact = |a: DVec2, b: DVec2, c: DVec2| {
        robust::orient2d(
            robust::Coord { x: a.x, y: a.y },
            robust::Coord { x: b.x, y: b.y },
            robust::Coord { x: c.x, y: c.y },
        )
    };
    let EarScratch {
        p,
        prev,
        next,
        reflex,
        alive,
    } = scratch;
    for l in loops {
        let n = l.len();
        p.clear();
        p.extend(l.iter().map(|&i| pts[i as usize]));
        prev.clear();
        next.clear();
        prev.extend((0..n as u32).map(|i| if i == 0 { n as u32 - 1 } else { i - 1 }));
        next.extend((0..n as u32).map(|i| if i + 1 == n as u32 { 0 } else { i + 1 }));
        alive.clear();
        alive.resize(n, true);
        // Small loops (most caps) scan their few reflex corners whole, as earcut does.
        let zkey = (n >= ZOrder::MIN_CORNERS).then(|| ZOrder::new(p));
        let key = |q: DVec2| zkey.as_ref().map_or(0, |z| z.key(q));
        reflex.clear();
        reflex.extend(
            (0..n)
                .filter(|&i| orient_exact(p[prev[i] as usize], p[i], p[next[i] as usize]) <= 0.0)
                .map(|i| (key(p[i]), i as u32)),
        );
        reflex.sort_unstable();
        let mut budget = 64 * n + 1024;
        let mut remaining = n;
        let mut ear = 0u32;
        let mut stop = ear;
        while remaining > 3 {
            let (a, b, c) = (prev[ear as usize], ear, next[ear as usize]);
            let (pa, pb, pc) = (p[a as usize], p[b as usize], p[c as usize]);
            let mut is_ear = orient_exact(pa, pb, pc) > 0.0;
            if is_ear {
                let (lo, hi) = (pa.min(pb).min(pc), pa.max(pb).max(pc));
                let (zlo, zhi) = match &zkey {
                    Some(z) => (z.key(lo), z.key(hi)),
                    None => (0, 0),
                };
                let from = reflex.partition_point(|&(z, _)| z < zlo);
                let mut looked = 1;
                for &(z, r) in &reflex[from..] {
                    if z > zhi {
                        break;
                    }
                    looked += 1;
                    let q = p[r as usize];
                    if q.x < lo.x || q.x > hi.x || q.y < lo.y || q.y > hi.y {
                        continue;
                    }
                    if r == a || r == b || r == c || !alive[r as usize] {
                        continue;
                    }
                    if orient_exact(pa, pb, q) >= 0.0
                        && orient_exact(pb, pc, q) >= 0.0
                        && orient_exact(pc, pa, q) >= 0.0
                    {
                        is_ear = false;
                        break;
                    }
                }
                budget = budget.saturating_sub(looked);
            }
            if budget == 0 {
                out.truncate(start);
                return false;
            }
            if is_ear {
                out.push([l[a as usize], l[b as usize], l[c as usize]]);
                alive[b as usize] = false;
                next[a as usize] = c;
                prev[c as usize] = a;
                remaining -= 1;
                if remaining < reflex.len() * 2 {
                    reflex.retain(|&(_, r)| alive[r as usize]);
                }
                ear = next[c as usize];
                stop = ear;
                continue;
            }
            ear = next[ear as usize];
            if ear == stop {
                out.truncate(start);
                return false;
            }
        }
        let (a, b, c) = (prev[ear as usize], ear, next[ear as usize]);
        if orient_exact(p[a as usize], p[b as usize], p[c as usize]) <= 0.0 {
            out.truncate(start);
            return false;
        }
        out.push([l[a as usize], l[b as usize], l[c as usize]]);
    }
    true
}

/// Z-order (Morton) keys of points in a box: 16 bits per axis, interleaved. Monotonic in
/// each coordinate (the quantisation floors and clamps), so a point in an axis-aligned box
/// has a key between the keys of the box's lowest and highest corners.
struct ZOrder {
    min: DVec2,
    scale: f64,
}

impl ZOrder {
    /// Corners of the smallest loop worth the keys.
    const MIN_CORNERS: usize = 80;

    fn new(p: &[DVec2]) -> Self {
        let (mut min, mut max) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for &q in p {
            min = min.min(q);
            max = max.max(q);
        }
        let extent = (max - min).max_element();
        let scale = if extent > 0.0 { 65535.0 / extent } else { 0.0 };
        ZOrder { min, scale }
    }

    fn key(&self, q: DVec2) -> u32 {
        let cell = |v: f64| ((v * self.scale).floor().clamp(0.0, 65535.0)) as u32;
        spread(cell(q.x - self.min.x)) | (spread(cell(q.y - self.min.y)) << 1)
    }
}

/// The low 16 bits of `v`, spread to the even bits.
fn spread(v: u32) -> u32 {
    let mut v = v & 0xffff;
    v = (v | (v << 8)) & 0x00ff_00ff;
    v = (v | (v << 4)) & 0x0f0f_0f0f;
    v = (v | (v << 2)) & 0x3333_3333;
    (v | (v << 1)) & 0x5555_5555
}

fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

fn strictly_convex(pts: &[DVec2], l: &[u32]) -> bool {
    let n = l.len();
    if n < 3 {
        return false;
    }
    let mut scale: f64 = 0.0;
    for &i in l {
        scale = scale.max(pts[i as usize].abs().max_element());
    }
    let eps = scale * scale * 1e-12;
    (0..n).all(|k| {
        let (a, b, c) = (
            pts[l[k] as usize],
            pts[l[(k + 1) % n] as usize],
            pts[l[(k + 2) % n] as usize],
        );
        orient(a, b, c) > eps
    }) && signed_area(pts, l) > 0.0
}

fn signed_area(pts: &[DVec2], l: &[u32]) -> f64 {
    let n = l.len();
    (0..n)
        .map(|k| pts[l[k] as usize].perp_dot(pts[l[(k + 1) % n] as usize]))
        .sum::<f64>()
        * 0.5
}

fn winding(pts: &[DVec2], loops: &[Vec<u32>], p: DVec2) -> i32 {
    let mut w = 0;
    for l in loops {
        let n = l.len();
        for k in 0..n {
            let (a, b) = (pts[l[k] as usize], pts[l[(k + 1) % n] as usize]);
            if a.y <= p.y {
                if b.y > p.y && orient(a, b, p) > 0.0 {
                    w += 1;
                }
            } else if b.y <= p.y && orient(a, b, p) < 0.0 {
                w -= 1;
            }
        }
    }
    w
}

fn cdt(pts: &[DVec2], loops: &[Vec<u32>]) -> Option<Vec<[u32; 3]>> {
    // Room for every vertex, edge (at most 3n) and face (at most 2n, and the outer one):
    // no regrowth.
    let n = pts.len();
    let mut t: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::with_capacity(n, 3 * n, 2 * n + 1);
    let mut handles = Vec::with_capacity(pts.len());
    for (i, p) in pts.iter().enumerate() {
        if !p.is_finite() {
            return None;
        }
        let h = t.insert(Point2::new(p.x, p.y)).ok()?;
        if h.index() != i {
            return None; // two loop vertices rounded to one point
        }
        handles.push(h);
    }
    for l in loops {
        let n = l.len();
        for k in 0..n {
            let (a, b) = (handles[l[k] as usize], handles[l[(k + 1) % n] as usize]);
            if a == b {
                return None;
            }
            match t.get_edge_from_neighbors(a, b) {
                Some(e) if e.is_constraint_edge() => continue,
                // An edge of the triangulation: no edge crosses it, so neither does a
                // constraint (`can_add_constraint` would walk it to find that out).
                Some(_) => {}
                None => {
                    if !t.can_add_constraint(a, b) {
                        return None;
                    }
                }
            }
            t.add_constraint(a, b);
            // A constraint through another vertex would be split there: not allowed.
            t.get_edge_from_neighbors(a, b)?;
        }
    }
    // Faces inside the loops: flooded from the left of every loop edge without crossing a
    // constraint (linear), or when that leaks out, by the winding number of each face's
    // centroid (quadratic). The boundary check decides either way; a set of faces of a
    // triangulated disk is determined by its boundary, so whenever both rules pass it they
    // pick the same triangles.
    let ids_of = |face: spade::handles::FaceHandle<'_, spade::handles::InnerTag, _, _, _, _>| {
        face.vertices().map(|v| v.fix().index() as u32)
    };
    if let Some(inside) = flood_inside(&t, &handles, loops) {
        let tris: Vec<[u32; 3]> = t
            .inner_faces()
            .filter(|f| inside[f.fix().index()])
            .map(ids_of)
            .collect();
        debug_assert!(exact_boundary(loops, &tris));
        return Some(tris);
    }
    let mut tris = Vec::new();
    for face in t.inner_faces() {
        let ids = ids_of(face);
        let c = (pts[ids[0] as usize] + pts[ids[1] as usize] + pts[ids[2] as usize]) / 3.0;
        if winding(pts, loops, c) > 0 {
            tris.push(ids);
        }
    }
    let exact = exact_boundary(loops, &tris);
    if exact {
        Some(tris)
    } else {
        None
    }
}

/// Faces (by index) reached from the left side of every loop edge without crossing a
/// constraint edge, when their directed boundary is exactly the loops ([`exact_boundary`]);
/// `None` when the flood reaches the outer face or the boundary differs.
///
/// The boundary check is made on the edges of `t`, which hold every loop edge (a vertex pair
/// has at most one edge): per undirected edge, the signed count of the loops' uses must
/// equal the flooded faces'. A face's edge that is not a constraint has a flooded face on
/// both sides (the flood crossed it), so it cancels and only constraint edges are counted.
fn flood_inside(
    t: &ConstrainedDelaunayTriangulation<Point2<f64>>,
    handles: &[spade::handles::FixedVertexHandle],
    loops: &[Vec<u32>],
) -> Option<Vec<bool>> {
    // Directed edge `2u` counts +1 on undirected edge `u`, its reverse `2u + 1` counts −1.
    let sign = |e: usize| 1 - 2 * (e & 1) as i32;
    let mut net = vec![0i32; t.num_undirected_edges()];
    let mut inside = vec![false; t.num_all_faces()];
    let mut stack = Vec::new();
    let mut loop_edges = Vec::with_capacity(loops.iter().map(Vec::len).sum());
    for l in loops {
        let n = l.len();
        for k in 0..n {
            let (a, b) = (handles[l[k] as usize], handles[l[(k + 1) % n] as usize]);
            let edge = t.get_edge_from_neighbors(a, b)?;
            let e = edge.fix().index();
            net[e >> 1] += sign(e);
            loop_edges.push(e >> 1);
            let face = edge.face().as_inner()?;
            let i = face.fix().index();
            if !inside[i] {
                inside[i] = true;
                stack.push(face);
            }
        }
    }
    while let Some(face) = stack.pop() {
        for e in face.adjacent_edges() {
            if e.is_constraint_edge() {
                let e = e.fix().index();
                net[e >> 1] -= sign(e);
                continue;
            }
            let next = e.rev().face().as_inner()?;
            let i = next.fix().index();
            if !inside[i] {
                inside[i] = true;
                stack.push(next);
            }
        }
    }
    // Every constraint edge is a loop edge, so only those can be off.
    loop_edges.iter().all(|&u| net[u] == 0).then_some(inside)
}

/// The directed boundary of `tris` equals the loops exactly.
///
/// Per undirected edge `{a, b}` (`a < b`), the triangles' uses of `a→b` less their uses of
/// `b→a` must equal the loops' (a use of `a→a` counts for neither): the edge keys with a
/// `+1` (a triangle's `a→b`, a loop's `b→a`) and with a `−1` must be the same multiset.
fn exact_boundary(loops: &[Vec<u32>], tris: &[[u32; 3]]) -> bool {
    let key = |a: u32, b: u32| (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
    let edges = 3 * tris.len() + loops.iter().map(Vec::len).sum::<usize>();
    let mut plus: Vec<u64> = Vec::with_capacity(edges);
    let mut minus: Vec<u64> = Vec::with_capacity(edges);
    let mut count = |a: u32, b: u32, forward: bool| {
        if a == b {
            return;
        }
        if (a < b) == forward {
            plus.push(key(a, b));
        } else {
            minus.push(key(a, b));
        }
    };
    for t in tris {
        for k in 0..3 {
            count(t[k], t[(k + 1) % 3], true);
        }
    }
    for l in loops {
        let n = l.len();
        for k in 0..n {
            count(l[k], l[(k + 1) % n], false);
        }
    }
    if plus.len() != minus.len() {
        return false;
    }
    plus.sort_unstable();
    minus.sort_unstable();
    plus == minus
}

/// Ear clipping with holes bridged into their outer loop; adds no vertex.
fn fallback(pts: &[DVec2], loops: &[Vec<u32>], out: &mut Vec<[u32; 3]>) {
    let areas: Vec<f64> = loops.iter().map(|l| signed_area(pts, l)).collect();
    let mut outers: Vec<(usize, Vec<u32>)> = Vec::new();
    let mut holes: Vec<usize> = Vec::new();
    for (i, &a) in areas.iter().enumerate() {
        if a > 0.0 {
            outers.push((i, loops[i].clone()));
        } else {
            holes.push(i);
        }
    }
    let mut orphans = Vec::new();
    let mut assigned: Vec<Vec<usize>> = vec![Vec::new(); outers.len()];
    for &h in &holes {
        let p = pts[loops[h][0] as usize];
        let best = outers
            .iter()
            .enumerate()
            .filter(|(_, (i, _))| winding(pts, &loops[*i..*i + 1], p) > 0)
            .min_by(|a, b| areas[a.1 .0].total_cmp(&areas[b.1 .0]))
            .map(|(k, _)| k);
        match best {
            Some(k) => assigned[k].push(h),
            None => orphans.push(h),
        }
    }
    for (k, (_, outer)) in outers.iter().enumerate() {
        let mut poly = outer.clone();
        let mut hs = assigned[k].clone();
        hs.sort_by(|&a, &b| max_x(pts, &loops[b]).total_cmp(&max_x(pts, &loops[a])));
        for h in hs {
            poly = bridge(pts, &poly, &loops[h]);
        }
        ear_clip(pts, &poly, out);
    }
    for h in orphans {
        ear_clip(pts, &loops[h], out);
    }
}

fn max_x(pts: &[DVec2], l: &[u32]) -> f64 {
    l.iter()
        .map(|&i| pts[i as usize].x)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn segments_cross(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

/// Joins a hole into a polygon by a doubled edge from the hole's rightmost vertex.
fn bridge(pts: &[DVec2], poly: &[u32], hole: &[u32]) -> Vec<u32> {
    let j = (0..hole.len())
        .max_by(|&a, &b| pts[hole[a] as usize].x.total_cmp(&pts[hole[b] as usize].x))
        .unwrap_or(0);
    let hv = pts[hole[j] as usize];
    let mut order: Vec<usize> = (0..poly.len()).collect();
    order.sort_by(|&a, &b| {
        (pts[poly[a] as usize] - hv)
            .length_squared()
            .total_cmp(&(pts[poly[b] as usize] - hv).length_squared())
    });
    let visible = |i: usize| {
        let ov = pts[poly[i] as usize];
        let n = poly.len();
        let m = hole.len();
        (0..n).all(|k| {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            a == poly[i]
                || b == poly[i]
                || !segments_cross(hv, ov, pts[a as usize], pts[b as usize])
        }) && (0..m).all(|k| {
            let (a, b) = (hole[k], hole[(k + 1) % m]);
            a == hole[j]
                || b == hole[j]
                || !segments_cross(hv, ov, pts[a as usize], pts[b as usize])
        })
    };
    let i = order
        .iter()
        .copied()
        .find(|&i| visible(i))
        .unwrap_or(order[0]);
    let mut merged = Vec::with_capacity(poly.len() + hole.len() + 2);
    merged.extend_from_slice(&poly[..=i]);
    for k in 0..=hole.len() {
        merged.push(hole[(j + k) % hole.len()]);
    }
    merged.extend_from_slice(&poly[i..]);
    merged
}

/// Ear clipping that always terminates: when no clean ear exists (rounding, or a
/// self-touching loop) it cuts the least bad corner, so the result stays combinatorially a
/// disk with the loop as its boundary.
fn ear_clip(pts: &[DVec2], poly: &[u32], out: &mut Vec<[u32; 3]>) {
    let mut idx: Vec<u32> = poly.to_vec();
    let sign = if signed_area(pts, poly) >= 0.0 {
        1.0
    } else {
        -1.0
    };
    while idx.len() > 3 {
        let m = idx.len();
        let mut chosen = None;
        let mut best = (f64::NEG_INFINITY, 0usize);
        for k in 0..m {
            let (a, b, c) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (pa, pb, pc) = (pts[a as usize], pts[b as usize], pts[c as usize]);
            let o = orient(pa, pb, pc) * sign;
            if o > best.0 {
                best = (o, k);
            }
            if o <= 0.0 {
                continue;
            }
            let blocked = idx.iter().any(|&q| {
                if q == a || q == b || q == c {
                    return false;
                }
                let p = pts[q as usize];
                if p == pa || p == pb || p == pc {
                    return false;
                }
                orient(pa, pb, p) * sign > 0.0
                    && orient(pb, pc, p) * sign > 0.0
                    && orient(pc, pa, p) * sign > 0.0
            });
            if !blocked {
                chosen = Some(k);
                break;
            }
        }
        let k = chosen.unwrap_or(best.1);
        out.push([idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]]);
        idx.remove(k);
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ear clipping with buffers of its own.
    fn ear_clip_exact(pts: &[DVec2], loops: &[Vec<u32>], out: &mut Vec<[u32; 3]>) -> bool {
        super::ear_clip_exact(pts, loops, out, &mut EarScratch::default())
    }

    fn square_with_hole() -> (Vec<DVec2>, Vec<Vec<u32>>) {
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(4.0, 0.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(0.0, 4.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 3.0),
            DVec2::new(3.0, 3.0),
            DVec2::new(3.0, 1.0),
        ];
        (pts, vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7]])
    }

    fn area(pts: &[DVec2], tris: &[[u32; 3]]) -> f64 {
        tris.iter()
            .map(|t| orient(pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize]) * 0.5)
            .sum()
    }

    #[test]
    fn cdt_handles_holes() {
        let (pts, loops) = square_with_hole();
        let mut out = Vec::new();
        let fell = triangulate(&pts, &loops, &mut out);
        assert!(!fell);
        assert!((area(&pts, &out) - 12.0).abs() < 1e-12);
        assert!(exact_boundary(&loops, &out));
    }

    #[test]
    fn fallback_keeps_the_boundary() {
        let (pts, loops) = square_with_hole();
        let mut out = Vec::new();
        fallback(&pts, &loops, &mut out);
        assert!(exact_boundary(&loops, &out));
        assert!((area(&pts, &out) - 12.0).abs() < 1e-12);
    }

    #[test]
    fn convex_fan() {
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        let mut out = Vec::new();
        triangulate(&pts, &[vec![0, 1, 2, 3]], &mut out);
        assert_eq!(out.len(), 2);
    }

    fn regular(n: usize, r: f64, cw: bool) -> Vec<DVec2> {
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                let a = if cw { -a } else { a };
                DVec2::new(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    /// Triangulates, checks the boundary and the area, and returns whether it fell back.
    fn check(pts: &[DVec2], loops: &[Vec<u32>], area_expected: f64) -> bool {
        let mut out = Vec::new();
        let fell = triangulate(pts, loops, &mut out);
        assert!(exact_boundary(loops, &out), "boundary differs");
        let a = area(pts, &out);
        assert!(
            (a - area_expected).abs() < 1e-9 * area_expected.abs().max(1.0),
            "{a}"
        );
        fell
    }

    #[test]
    fn co_circular_polygon() {
        let pts = regular(64, 1.0, false);
        let l: Vec<u32> = (0..64).collect();
        let expected = signed_area(&pts, &l);
        assert!(!check(&pts, std::slice::from_ref(&l), expected));
        // The constrained Delaunay path too, not only the convex fan.
        let tris = cdt(&pts, std::slice::from_ref(&l)).unwrap();
        assert_eq!(tris.len(), 62);
        assert!(exact_boundary(std::slice::from_ref(&l), &tris));
        assert!((area(&pts, &tris) - expected).abs() < 1e-12);
    }

    #[test]
    fn co_circular_polygon_with_co_circular_hole() {
        let mut pts = regular(64, 2.0, false);
        pts.extend(regular(16, 1.0, true));
        let loops = vec![(0..64).collect::<Vec<u32>>(), (64..80).collect()];
        let expected = signed_area(&pts, &loops[0]) + signed_area(&pts, &loops[1]);
        assert!(!check(&pts, &loops, expected));
        // 64 + 16 vertices, no vertex added: 64 + 16 triangles around one hole.
        let tris = cdt(&pts, &loops).unwrap();
        assert_eq!(tris.len(), 80);
    }

    #[test]
    fn edge_through_another_loop_vertex_falls_back() {
        // The hole touches the outer edge 0→1 at vertex 4: that constraint would be split.
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(4.0, 0.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(0.0, 4.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(3.0, 1.0),
        ];
        let loops = vec![vec![0, 1, 2, 3], vec![4, 5, 6]];
        assert!(cdt(&pts, &loops).is_none());
        assert!(check(&pts, &loops, 15.0));
    }

    #[test]
    fn duplicate_points_fall_back() {
        // Two squares pinched at one corner, given twice (indices 2 and 6).
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(4.0, 2.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(2.0, 4.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        let loops = vec![(0..8).collect::<Vec<u32>>()];
        assert!(cdt(&pts, &loops).is_none());
        assert!(check(&pts, &loops, 8.0));
    }

    #[test]
    fn doubled_loop_is_not_triangulated_once() {
        // Both loops' edges are constraints and the flood stays inside, but the boundary
        // counts every edge twice: the CDT must not return the square once.
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(1.0, 0.5),
        ];
        let loops = vec![vec![0, 1, 2, 3], vec![0, 1, 2, 3]];
        assert!(cdt(&pts, &loops).is_none());
        // Two hole-free loops are clipped one by one: each edge used twice, area twice.
        let expected = 2.0 * signed_area(&pts, &loops[0]);
        assert!(!check(&pts, &loops, expected));
    }

    /// A comb: `teeth` thin teeth on a bar, every notch a reflex corner.
    fn comb(teeth: usize) -> Vec<DVec2> {
        let mut pts = vec![DVec2::new(teeth as f64, -1.0)];
        for k in (0..teeth).rev() {
            let x = k as f64;
            pts.push(DVec2::new(x + 0.9, 0.0));
            pts.push(DVec2::new(x + 0.5, 5.0));
            pts.push(DVec2::new(x + 0.1, 0.0));
        }
        // Counter-clockwise: back over the teeth from the right, then along the bottom.
        pts.push(DVec2::new(0.0, -1.0));
        pts
    }

    #[test]
    fn ear_clipping_takes_a_comb() {
        let pts = comb(40);
        let l: Vec<u32> = (0..pts.len() as u32).collect();
        let expected = signed_area(&pts, &l);
        assert!(expected > 0.0);
        let mut out = Vec::new();
        assert!(ear_clip_exact(&pts, std::slice::from_ref(&l), &mut out));
        assert_eq!(out.len(), pts.len() - 2);
        assert!(exact_boundary(std::slice::from_ref(&l), &out));
        assert!((area(&pts, &out) - expected).abs() < 1e-9);
        // Every triangle counter-clockwise, none degenerate.
        for t in &out {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            assert!(orient(a, b, c) > 0.0);
        }
    }

    /// `n` corners around the unit circle at pseudo-random radii in `[1 − depth, 1]`.
    fn jagged(n: usize, depth: f64) -> Vec<DVec2> {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        (0..n)
            .map(|k| {
                seed = seed
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let r = 1.0 - depth * (seed >> 11) as f64 / (1u64 << 53) as f64;
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                DVec2::new(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn ear_clipping_takes_a_big_rough_loop_and_gives_up_on_spikes() {
        // 5,000 corners, about half of them reflex, a few per cent of the radius deep (a
        // rough cut through a scan): each ear looks only at the reflex corners of its
        // z-order range, within the budget.
        let n = 5000;
        let l: Vec<u32> = (0..n as u32).collect();
        let pts = jagged(n, 0.02);
        let mut out = Vec::new();
        assert!(ear_clip_exact(&pts, std::slice::from_ref(&l), &mut out));
        assert_eq!(out.len(), n - 2);
        assert!(exact_boundary(std::slice::from_ref(&l), &out));
        assert!((area(&pts, &out) - signed_area(&pts, &l)).abs() < 1e-9);
        // Spikes half the radius deep: the ears grow long and look at most reflex
        // corners, so the clipping gives up within its budget and the CDT takes the cap.
        let pts = jagged(n, 0.5);
        let mut out = Vec::new();
        assert!(!ear_clip_exact(&pts, std::slice::from_ref(&l), &mut out));
        assert!(out.is_empty());
        assert!(!check(
            &pts,
            std::slice::from_ref(&l),
            signed_area(&pts, &l)
        ));
    }

    #[test]
    fn ear_clipping_keeps_collinear_points_and_leaves_holes_to_the_cdt() {
        // A square with points along its edges (split points, cell-edge points).
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(0.0, 1.0),
        ];
        let l: Vec<u32> = (0..7).collect();
        let mut out = Vec::new();
        assert!(ear_clip_exact(&pts, std::slice::from_ref(&l), &mut out));
        assert_eq!(out.len(), 5);
        assert!(exact_boundary(std::slice::from_ref(&l), &out));
        assert!((area(&pts, &out) - 4.0).abs() < 1e-12);
        for t in &out {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            assert!(orient(a, b, c) > 0.0, "degenerate ear");
        }
        // A hole: not this path's.
        let (pts, loops) = square_with_hole();
        let mut out = vec![[9, 9, 9]];
        assert!(!ear_clip_exact(&pts, &loops, &mut out));
        assert_eq!(out, vec![[9, 9, 9]], "output left as it was");
    }

    #[test]
    fn ear_clipping_refuses_a_self_crossing_loop() {
        // A bow tie: no ear's triangle is clean, and the signed area is zero.
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(0.0, 2.0),
        ];
        let mut out = Vec::new();
        assert!(!ear_clip_exact(&pts, &[vec![0, 1, 2, 3]], &mut out));
        assert!(out.is_empty());
        // A loop that winds twice around (a pentagram): refused too, and the cap path
        // still returns a closed set of triangles.
        let star: Vec<DVec2> = (0..5)
            .map(|k| {
                let a = std::f64::consts::TAU * (2 * k) as f64 / 5.0;
                DVec2::new(a.cos(), a.sin())
            })
            .collect();
        let l: Vec<u32> = (0..5).collect();
        assert!(!ear_clip_exact(&star, std::slice::from_ref(&l), &mut out));
        let mut out = Vec::new();
        triangulate(&star, std::slice::from_ref(&l), &mut out);
        assert!(exact_boundary(std::slice::from_ref(&l), &out));
    }

    proptest::proptest! {
        /// Random star-shaped loops (simple, counter-clockwise, many reflex corners): the
        /// exact ear clipping takes them, with n − 2 counter-clockwise triangles whose
        /// boundary is the loop and whose area is the loop's.
        #[test]
        fn ear_clipping_takes_star_shaped_loops(
            radii in proptest::collection::vec(0.05f64..1.0, 3..200),
            jitter in proptest::collection::vec(-0.4f64..0.4, 200),
        ) {
            let n = radii.len();
            let pts: Vec<DVec2> = (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * (k as f64 + jitter[k]) / n as f64;
                    DVec2::new(radii[k] * a.cos(), radii[k] * a.sin())
                })
                .collect();
            let l: Vec<u32> = (0..n as u32).collect();
            let expected = signed_area(&pts, &l);
            let mut out = Vec::new();
            let fell = triangulate(&pts, std::slice::from_ref(&l), &mut out);
            proptest::prop_assert!(!fell);
            proptest::prop_assert!(exact_boundary(std::slice::from_ref(&l), &out));
            proptest::prop_assert!((area(&pts, &out) - expected).abs() < 1e-9);
            let mut direct = Vec::new();
            proptest::prop_assert!(ear_clip_exact(&pts, std::slice::from_ref(&l), &mut direct));
            proptest::prop_assert_eq!(direct.len(), n - 2);
            for t in &direct {
                let [a, b, c] = t.map(|i| pts[i as usize]);
                proptest::prop_assert!(orient(a, b, c) > 0.0);
            }
        }
    }

    #[test]
    fn degenerate_input_does_not_panic() {
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(1.0, 1.0),
        ];
        let mut out = Vec::new();
        // Collinear, repeated index, too short, empty.
        for loops in [
            vec![vec![0, 1, 2]],
            vec![vec![0, 1, 1, 3]],
            vec![vec![0, 3]],
            vec![vec![0]],
            vec![vec![]],
        ] {
            out.clear();
            triangulate(&pts, &loops, &mut out);
        }
        // Not finite: the fallback, never a panic.
        let bad = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(f64::NAN, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.5, 0.2),
        ];
        assert!(cdt(&bad, &[vec![0, 1, 2, 3]]).is_none());
        out.clear();
        assert!(triangulate(&bad, &[vec![0, 1, 2, 3]], &mut out));
    }
}
