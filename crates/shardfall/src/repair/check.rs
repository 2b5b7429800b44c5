//! Closedness by position, for the report: edges and vertex fans counted on welded ids,
//! for the whole mesh or per component.

use crate::math::union_find::find;

/// Edge and vertex problems of a set of triangles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Counts {
    /// Edges with one triangle.
    pub boundary: usize,
    /// Edges with more than two triangles.
    pub non_manifold: usize,
    /// Edges with two triangles running the same way.
    pub inconsistent: usize,
    /// Vertices whose triangles form more than one fan.
    pub fans: usize,
    /// Triangles with a repeated corner.
    pub degenerate: usize,
}

impl Counts {
    pub fn is_closed(&self) -> bool {
        *self == Counts::default()
    }
}

/// Counts summed over the groups, and the number of groups without any problem.
pub(crate) struct Checked {
    pub global: Counts,
    pub closed_components: usize,
    /// Triangles on an edge that is non-manifold or inconsistent within its group,
    /// ascending.
    pub conflicts: Vec<u32>,
}

/// Checks `tris` (welded ids below `nv`), grouped by `comps` (component per triangle and
/// their count) or as one group.
pub(crate) fn check(tris: &[[u32; 3]], comps: Option<(&[u32], usize)>, nv: usize) -> Checked {
    // One group that is closed (the usual answer) is recognised in one linear pass; a
    // vertex with two corners (a reversed pair of triangles) sends it down the general
    // count too, which accepts it.
    if comps.is_none() && is_closed_manifold(tris, nv) {
        return Checked {
            global: Counts::default(),
            closed_components: usize::from(!tris.is_empty()),
            conflicts: Vec::new(),
        };
    }
    let comp = |t: usize| comps.map_or(0, |c| c.0[t]);
    let ncomp = comps.map_or(1, |c| c.1);
    let mut bad = vec![false; ncomp];
    let mut present = vec![false; ncomp];
    let mut g = Counts::default();
    let proper = |t: usize| {
        let [a, b, c] = tris[t];
        a != b && b != c && a != c
    };
    for t in 0..tris.len() {
        present[comp(t) as usize] = true;
        if !proper(t) {
            g.degenerate += 1;
            bad[comp(t) as usize] = true;
        }
    }
    // Sides by lower vertex: (comp, hi, forward, side).
    let mut start = vec![0u32; nv + 1];
    for (t, tri) in tris.iter().enumerate() {
        if proper(t) {
            for e in 0..3 {
                start[tri[e].min(tri[(e + 1) % 3]) as usize + 1] += 1;
            }
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut sides = vec![(0u32, 0u32, false, 0u32); start[nv] as usize];
    for (t, tri) in tris.iter().enumerate() {
        if proper(t) {
            for e in 0..3 {
                let (a, b) = (tri[e], tri[(e + 1) % 3]);
                let lo = a.min(b) as usize;
                sides[fill[lo] as usize] = (comp(t), a.max(b), a < b, 3 * t as u32 + e as u32);
                fill[lo] += 1;
            }
        }
    }
    let mut parent: Vec<u32> = (0..3 * tris.len() as u32).collect();
    let mut conflicts = Vec::new();
    for v in 0..nv {
        let bucket = &mut sides[start[v] as usize..start[v + 1] as usize];
        bucket.sort_unstable_by_key(|s| (s.0, s.1, s.3));
        for group in bucket.chunk_by(|a, b| (a.0, a.1) == (b.0, b.1)) {
            let c = group[0].0 as usize;
            match group {
                [_] => {
                    g.boundary += 1;
                    bad[c] = true;
                }
                [x, y] if x.2 == y.2 => {
                    g.inconsistent += 1;
                    bad[c] = true;
                    conflicts.extend([x.3 / 3, y.3 / 3]);
                }
                [x, y] => {
                    // Join the corners at both ends of the edge into one fan.
                    let ends = |s: u32| {
                        let (t, e) = (s / 3, s % 3);
                        [(tris[t as usize][e as usize], 3 * t + e), {
                            let f = (e + 1) % 3;
                            (tris[t as usize][f as usize], 3 * t + f)
                        }]
                    };
                    for (wa, ca) in ends(x.3) {
                        for (wb, cb) in ends(y.3) {
                            if wa == wb {
                                let (ra, rb) = (find(&mut parent, ca), find(&mut parent, cb));
                                parent[ra.max(rb) as usize] = ra.min(rb);
                            }
                        }
                    }
                }
                _ => {
                    g.non_manifold += 1;
                    bad[c] = true;
                    conflicts.extend(group.iter().map(|s| s.3 / 3));
                }
            }
        }
    }
    // Fans per (component, vertex): corners bucketed by vertex.
    let mut vstart = vec![0u32; nv + 1];
    for (t, tri) in tris.iter().enumerate() {
        if proper(t) {
            for &w in tri {
                vstart[w as usize + 1] += 1;
            }
        }
    }
    for v in 0..nv {
        vstart[v + 1] += vstart[v];
    }
    let mut vfill = vstart.clone();
    let mut corners = vec![(0u32, 0u32); vstart[nv] as usize];
    for (t, tri) in tris.iter().enumerate() {
        if proper(t) {
            for (k, &w) in tri.iter().enumerate() {
                let root = find(&mut parent, 3 * t as u32 + k as u32);
                corners[vfill[w as usize] as usize] = (comp(t), root);
                vfill[w as usize] += 1;
            }
        }
    }
    for v in 0..nv {
        let bucket = &mut corners[vstart[v] as usize..vstart[v + 1] as usize];
        bucket.sort_unstable();
        for group in bucket.chunk_by(|a, b| a.0 == b.0) {
            if group.windows(2).any(|w| w[0].1 != w[1].1) {
                g.fans += 1;
                bad[group[0].0 as usize] = true;
            }
        }
    }
    let closed_components = (0..ncomp).filter(|&c| present[c] && !bad[c]).count();
    conflicts.sort_unstable();
    conflicts.dedup();
    Checked {
        global: g,
        closed_components,
        conflicts,
    }
}

/// Whether `tris` (welded ids below `nv`) form a closed, consistently oriented 2-manifold
/// in the strict sense: no repeated corner, every edge used by exactly two triangles
/// running opposite ways, the corners at every vertex one fan of at least three
/// triangles. A vertex of two corners only occurs on two triangles over the same three
/// corners (a reversed pair, which the edge counts of [`check`] let through), so `true`
/// also means that no two triangles share their corners. Linear, and local: sides
/// bucketed by their lower vertex (both sides of an edge land in one small bucket), then
/// the fans walked through the pairs.
pub(crate) fn is_closed_manifold(tris: &[[u32; 3]], nv: usize) -> bool {
    let n = tris.len();
    if n == 0 || 3 * n >= u32::MAX as usize || nv >= 1 << 31 {
        return false;
    }
    let mut start = vec![0u32; nv + 1];
    let mut corners = vec![0u32; nv];
    for tri in tris {
        let [a, b, c] = *tri;
        if a == b || b == c || a == c || a.max(b).max(c) as usize >= nv {
            return false;
        }
        start[a.min(b) as usize + 1] += 1;
        start[b.min(c) as usize + 1] += 1;
        start[c.min(a) as usize + 1] += 1;
        corners[a as usize] += 1;
        corners[b as usize] += 1;
        corners[c as usize] += 1;
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    // Side `3t + k` runs from corner k of triangle t to corner k + 1; its bucket entry
    // is `upper vertex << 33 | runs upwards << 32 | side`.
    let mut fill = start.clone();
    let mut sides = vec![0u64; 3 * n];
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let slot = &mut fill[a.min(b) as usize];
            sides[*slot as usize] =
                u64::from(a.max(b)) << 33 | u64::from(a < b) << 32 | (3 * t + k) as u64;
            *slot += 1;
        }
    }
    drop(fill);
    let mut twin = vec![0u32; 3 * n];
    for v in 0..nv {
        let bucket = &mut sides[start[v] as usize..start[v + 1] as usize];
        // Pairs of sides on one edge: an even bucket, sorted by upper vertex, each pair
        // one side each way (the downward one first) and no third side on its edge.
        if bucket.len() % 2 == 1 {
            return false;
        }
        bucket.sort_unstable();
        let mut previous = u64::MAX;
        for pair in bucket.chunks_exact(2) {
            let (x, y) = (pair[0], pair[1]);
            if x >> 33 != y >> 33 || x >> 32 & 1 != 0 || y >> 32 & 1 != 1 || x >> 33 == previous {
                return false;
            }
            previous = x >> 33;
            let (sx, sy) = (x as u32, y as u32);
            twin[sx as usize] = sy;
            twin[sy as usize] = sx;
        }
    }
    drop(sides);
    // Around each vertex: from a corner's side (leaving the vertex), the triangle's side
    // into the vertex, then its twin, leaves the vertex in the next triangle of the fan.
    // Every corner is walked once; a fan shorter than the vertex's corner count means two.
    let mut seen = vec![false; 3 * n];
    let next = |h: u32| twin[(h - h % 3 + (h + 2) % 3) as usize];
    for (t, tri) in tris.iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            let first = (3 * t + k) as u32;
            if seen[first as usize] {
                continue;
            }
            let (mut h, mut len) = (first, 0u32);
            loop {
                seen[h as usize] = true;
                len += 1;
                h = next(h);
                if h == first {
                    break;
                }
                if seen[h as usize] {
                    return false;
                }
            }
            if len != corners[v as usize] || len < 3 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Octahedron: 6 vertices, 8 faces, outward.
    fn octahedron() -> Vec<[u32; 3]> {
        vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ]
    }

    fn general_closed(tris: &[[u32; 3]], nv: usize) -> bool {
        // The general count alone (the fast path bypassed by grouping).
        let comps = vec![0u32; tris.len()];
        check(tris, Some((&comps, 1)), nv).global.is_closed()
    }

    #[test]
    fn fast_path_agrees_with_the_general_count() {
        let closed = octahedron();
        assert!(is_closed_manifold(&closed, 6));
        assert!(general_closed(&closed, 6));
        // One face missing: boundary.
        assert!(!is_closed_manifold(&closed[1..], 6));
        assert!(!general_closed(&closed[1..], 6));
        // One face flipped: inconsistent edges.
        let mut flipped = closed.clone();
        flipped[0].swap(1, 2);
        assert!(!is_closed_manifold(&flipped, 6));
        assert!(!general_closed(&flipped, 6));
        // Two octahedra sharing vertex 4 (a pinch): two fans there.
        let mut pinched = closed.clone();
        let map = [6u32, 7, 8, 9, 4, 10];
        pinched.extend(closed.iter().map(|t| t.map(|v| map[v as usize])));
        assert!(!is_closed_manifold(&pinched, 11));
        assert!(!general_closed(&pinched, 11));
        assert!(check(&pinched, None, 11).global.fans == 1);
        // A degenerate triangle, an index out of range.
        assert!(!is_closed_manifold(&[[0, 0, 1]], 2));
        assert!(!is_closed_manifold(&closed, 5));
        // A reversed pair: the edge counts accept it, the strict test does not, and
        // `check` falls back to the counts.
        let pair = [[0, 1, 2], [0, 2, 1]];
        assert!(general_closed(&pair, 3));
        assert!(!is_closed_manifold(&pair, 3));
        assert!(check(&pair, None, 3).global.is_closed());
        // The same edge twice in one direction.
        let mut doubled = closed.clone();
        doubled.push(closed[0]);
        assert!(!is_closed_manifold(&doubled, 6));
        assert!(!check(&doubled, None, 6).global.is_closed());
        assert!(!is_closed_manifold(&[], 0));
    }

    /// The general count's verdict plus its "no two triangles on the same corners".
    fn closed_without_pairs(tris: &[[u32; 3]], nv: usize) -> bool {
        let mut sets: Vec<[u32; 3]> = tris
            .iter()
            .map(|t| {
                let mut s = *t;
                s.sort_unstable();
                s
            })
            .collect();
        sets.sort_unstable();
        general_closed(tris, nv) && sets.windows(2).all(|w| w[0] != w[1])
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]
        /// Icospheres (several, sharing vertices when asked) under random damage —
        /// triangles dropped, flipped, doubled, reversed, vertices merged — judged the
        /// same by the one-pass test and by the general count.
        #[test]
        fn prop_one_pass_test_agrees_with_the_counts(
            subdivisions in 0u32..3,
            spheres in 1usize..3,
            share in proptest::bool::ANY,
            edits in proptest::collection::vec((0u8..5, 0usize..1000, 0usize..1000), 0..4),
        ) {
            let one = crate::mesh::primitives::icosphere(subdivisions, 1.0);
            let nv1 = one.positions.len() as u32;
            let mut tris: Vec<[u32; 3]> = Vec::new();
            for k in 0..spheres as u32 {
                // A second sphere on fresh vertices, or pinched to the first at vertex 0.
                tris.extend(one.indices.iter().map(|t| {
                    t.map(|v| if share && v == 0 { 0 } else { v + k * nv1 })
                }));
            }
            let mut nv = spheres * nv1 as usize;
            for (kind, i, j) in edits {
                let n = tris.len();
                if n == 0 {
                    break;
                }
                let t = i % n;
                match kind {
                    0 => { tris.remove(t); }
                    1 => tris[t].swap(1, 2),
                    2 => tris.push(tris[t]),
                    3 => { let r = [tris[t][0], tris[t][2], tris[t][1]]; tris.push(r); }
                    _ => {
                        // Merge two vertices (may make degenerate or non-manifold edges).
                        let (a, b) = ((i % nv) as u32, (j % nv) as u32);
                        for tri in &mut tris {
                            for v in tri.iter_mut() {
                                if *v == b {
                                    *v = a;
                                }
                            }
                        }
                    }
                }
                nv = nv.max(1);
            }
            proptest::prop_assert_eq!(
                is_closed_manifold(&tris, nv),
                closed_without_pairs(&tris, nv) && !tris.is_empty()
            );
            // `check` itself: the same counts whichever way it goes.
            let fast = check(&tris, None, nv);
            let comps = vec![0u32; tris.len()];
            let slow = check(&tris, Some((&comps, 1)), nv);
            proptest::prop_assert_eq!(fast.global, slow.global);
        }
    }
}
