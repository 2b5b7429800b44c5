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
