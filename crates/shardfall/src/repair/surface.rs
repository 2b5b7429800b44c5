//! The combinatorial surface on welded triangles: duplicates, manifold gluing, orientation,
//! split vertices, boundary loops.
//!
//! A *side* is a triangle's edge `e` (corner `e` to corner `e + 1` in input order), id
//! `3t + e`; a *corner* is `3t + k`. Gluing pairs sides; flipping a triangle reverses the
//! direction of its sides but not their ids.

use glam::DVec3;

use crate::math::union_find::{find, singletons, union};
use crate::mesh::plane_axes;

const NONE: u32 = u32::MAX;

/// Edges with more sides than this are left unglued (all boundary) rather than paired by
/// an O(k²) search: no real surface has them.
const MAX_PAIRED_SIDES: usize = 64;

/// What [`drop_duplicates`] removed.
pub(crate) struct Duplicates {
    pub same: usize,
    pub opposite_pairs: usize,
}

/// Sides of triangles bucketed by their lower welded vertex, each bucket sorted by the
/// higher vertex then side id: `(hi, side)` in `sides[start[lo]..start[lo + 1]]`.
pub(crate) struct EdgeBuckets {
    start: Vec<u32>,
    sides: Vec<(u32, u32)>,
}

impl EdgeBuckets {
    fn new(tris: &[[u32; 3]], alive: impl Fn(usize) -> bool, nv: usize) -> EdgeBuckets {
        let mut start = vec![0u32; nv + 1];
        for (t, tri) in tris.iter().enumerate() {
            if alive(t) {
                for e in 0..3 {
                    start[tri[e].min(tri[(e + 1) % 3]) as usize + 1] += 1;
                }
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut sides = vec![(0u32, 0u32); start[nv] as usize];
        for (t, tri) in tris.iter().enumerate() {
            if alive(t) {
                for e in 0..3 {
                    let (a, b) = (tri[e], tri[(e + 1) % 3]);
                    let lo = a.min(b) as usize;
                    sides[fill[lo] as usize] = (a.max(b), 3 * t as u32 + e as u32);
                    fill[lo] += 1;
                }
            }
        }
        for v in 0..nv {
            sides[start[v] as usize..start[v + 1] as usize].sort_unstable();
        }
        EdgeBuckets { start, sides }
    }

    /// Calls `f(lo, hi, sides)` for every undirected edge.
    fn for_each(&self, mut f: impl FnMut(u32, u32, &[(u32, u32)])) {
        for lo in 0..self.start.len() - 1 {
            let bucket = &self.sides[self.start[lo] as usize..self.start[lo + 1] as usize];
            for group in bucket.chunk_by(|a, b| a.0 == b.0) {
                f(lo as u32, group[0].0, group);
            }
        }
    }

    /// Edges with exactly one side (boundary edges).
    pub fn single_sided(&self) -> usize {
        let mut count = 0;
        self.for_each(|_, _, sides| count += usize::from(sides.len() == 1));
        count
    }

    /// True when some triangle has the edge `a`–`b`.
    pub fn exists(&self, a: u32, b: u32) -> bool {
        let (lo, hi) = (a.min(b) as usize, a.max(b));
        let Some(range) = self.start.get(lo..lo + 2) else {
            return false;
        };
        let bucket = &self.sides[range[0] as usize..range[1] as usize];
        let i = bucket.partition_point(|s| s.0 < hi);
        bucket.get(i).is_some_and(|s| s.0 == hi)
    }
}

/// Marks duplicate triangles (same welded corners) as not kept: one copy per orientation
/// class survives, and oppositely oriented copies cancel in pairs.
pub(crate) fn drop_duplicates(tris: &[[u32; 3]], keep: &mut [bool], nv: usize) -> Duplicates {
    // Canonical form: rotated so the lowest corner is first; `odd` when the other two
    // are in descending order (the opposite orientation of the sorted triple).
    let canon = |[a, b, c]: [u32; 3]| {
        let r = if a < b && a < c {
            [a, b, c]
        } else if b < c {
            [b, c, a]
        } else {
            [c, a, b]
        };
        (r[0], r[1].min(r[2]), r[1].max(r[2]), r[1] > r[2])
    };
    let mut start = vec![0u32; nv + 1];
    for (t, tri) in tris.iter().enumerate() {
        if keep[t] {
            start[canon(*tri).0 as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut items = vec![(0u32, 0u32, false, 0u32); start[nv] as usize];
    for (t, tri) in tris.iter().enumerate() {
        if keep[t] {
            let (lo, mid, hi, odd) = canon(*tri);
            items[fill[lo as usize] as usize] = (mid, hi, odd, t as u32);
            fill[lo as usize] += 1;
        }
    }
    let mut out = Duplicates {
        same: 0,
        opposite_pairs: 0,
    };
    for v in 0..nv {
        let bucket = &mut items[start[v] as usize..start[v + 1] as usize];
        if bucket.len() < 2 {
            continue;
        }
        bucket.sort_unstable_by_key(|&(m, h, _, t)| (m, h, t));
        for group in bucket.chunk_by(|a, b| (a.0, a.1) == (b.0, b.1)) {
            if group.len() < 2 {
                continue;
            }
            let odd = group.iter().filter(|g| g.2).count();
            let even = group.len() - odd;
            let pairs = odd.min(even);
            out.opposite_pairs += pairs;
            // Survivor: the first copy of the majority orientation, if there is one.
            let survivor = match even.cmp(&odd) {
                std::cmp::Ordering::Greater => group.iter().find(|g| !g.2).map(|g| g.3),
                std::cmp::Ordering::Less => group.iter().find(|g| g.2).map(|g| g.3),
                std::cmp::Ordering::Equal => None,
            };
            for g in group {
                if Some(g.3) != survivor {
                    keep[g.3 as usize] = false;
                }
            }
            out.same += group.len() - 2 * pairs - usize::from(survivor.is_some());
        }
    }
    out
}

/// The glued, oriented surface of the kept triangles.
pub(crate) struct Surface {
    /// Welded corners of every triangle, input orientation.
    pub tris: Vec<[u32; 3]>,
    /// Triangles reversed to agree with their component.
    pub flip: Vec<bool>,
    /// Partner of every side, or `NONE` on a boundary.
    glue: Vec<u32>,
    /// Split vertex of every corner.
    split: Vec<u32>,
    /// Welded vertex of every split vertex.
    pub split_w: Vec<u32>,
    /// First corner of every split vertex.
    split_corner: Vec<u32>,
    /// Component of every triangle.
    pub component: Vec<u32>,
    /// Number of components.
    pub component_count: usize,
    /// Edges that had more than two sides.
    pub non_manifold_edges: usize,
    /// Glued pairs cut because their orientations could not agree.
    pub non_orientable: usize,
    /// Split vertices minus welded vertices in use.
    pub split_count: usize,
    /// The edges of the kept triangles (to keep fill diagonals off existing edges).
    pub edges: EdgeBuckets,
}

/// Boundary loops of a [`Surface`].
pub(crate) struct Loops {
    /// Simple loops of three or more edges: `(split vertex, side)` per edge, the side's
    /// oriented half-edge running from this vertex to the next.
    pub holes: Vec<Vec<(u32, u32)>>,
    /// Boundary pieces that could not be followed around.
    pub broken: usize,
}

impl Surface {
    /// Glues, orients and splits `tris` (welded corners, no degenerate or duplicate
    /// triangle) with welded positions `pos`.
    pub fn build(tris: &[[u32; 3]], pos: &[DVec3]) -> Surface {
        let n = tris.len();
        let edges = EdgeBuckets::new(tris, |_| true, pos.len());
        let forward = |s: u32| {
            let (t, e) = ((s / 3) as usize, (s % 3) as usize);
            tris[t][e] < tris[t][(e + 1) % 3]
        };
        let mut glue = vec![NONE; 3 * n];
        let mut non_manifold_edges = 0;
        edges.for_each(|lo, hi, group| match group {
            [_] => {}
            [a, b] => {
                glue[a.1 as usize] = b.1;
                glue[b.1 as usize] = a.1;
            }
            _ => {
                non_manifold_edges += 1;
                for (a, b) in pair_around_edge(lo, hi, group, tris, pos, forward) {
                    glue[a as usize] = b;
                    glue[b as usize] = a;
                }
            }
        });

        // Orientation: breadth-first over glued sides, the majority keeps its input
        // orientation; sides that disagree after the walk are cut.
        let mut flip = vec![false; n];
        let mut component = vec![NONE; n];
        let mut component_count = 0u32;
        let mut queue = Vec::new();
        let mut members = Vec::new();
        for seed in 0..n {
            if component[seed] != NONE {
                continue;
            }
            component[seed] = component_count;
            queue.clear();
            members.clear();
            queue.push(seed as u32);
            let mut head = 0;
            while head < queue.len() {
                let u = queue[head] as usize;
                head += 1;
                members.push(u);
                for e in 0..3 {
                    let s = 3 * u as u32 + e;
                    let p = glue[s as usize];
                    if p == NONE {
                        continue;
                    }
                    let v = (p / 3) as usize;
                    if component[v] == NONE {
                        component[v] = component_count;
                        flip[v] = flip[u] ^ (forward(s) == forward(p));
                        queue.push(v as u32);
                    }
                }
            }
            let flipped = members.iter().filter(|&&t| flip[t]).count();
            if 2 * flipped > members.len() {
                for &t in &members {
                    flip[t] = !flip[t];
                }
            }
            component_count += 1;
        }
        let mut non_orientable = 0;
        for s in 0..3 * n as u32 {
            let p = glue[s as usize];
            if p == NONE || p < s {
                continue;
            }
            let (t, u) = ((s / 3) as usize, (p / 3) as usize);
            // Consistent when the two sides run in opposite directions after flipping.
            if (forward(s) ^ flip[t]) == (forward(p) ^ flip[u]) {
                glue[s as usize] = NONE;
                glue[p as usize] = NONE;
                non_orientable += 1;
            }
        }

        // Split vertices: corners joined across glued sides.
        let mut parent = singletons(3 * n);
        for s in 0..3 * n as u32 {
            let p = glue[s as usize];
            if p == NONE || p < s {
                continue;
            }
            let (t, e) = (s / 3, s % 3);
            let (u, f) = (p / 3, p % 3);
            let (s0, s1) = (3 * t + e, 3 * t + (e + 1) % 3);
            let (p0, p1) = (3 * u + f, 3 * u + (f + 1) % 3);
            if tris[t as usize][e as usize] == tris[u as usize][f as usize] {
                union(&mut parent, s0, p0);
                union(&mut parent, s1, p1);
            } else {
                union(&mut parent, s0, p1);
                union(&mut parent, s1, p0);
            }
        }
        let mut split = vec![NONE; 3 * n];
        let mut split_w = Vec::new();
        let mut split_corner = Vec::new();
        for c in 0..3 * n as u32 {
            let r = find(&mut parent, c);
            if split[r as usize] == NONE {
                split[r as usize] = split_w.len() as u32;
                split_w.push(tris[(r / 3) as usize][(r % 3) as usize]);
                split_corner.push(r);
            }
            split[c as usize] = split[r as usize];
        }
        let mut used = vec![false; pos.len()];
        for tri in tris {
            for &w in tri {
                used[w as usize] = true;
            }
        }
        let split_count = split_w.len() - used.iter().filter(|u| **u).count();
        Surface {
            tris: tris.to_vec(),
            flip,
            glue,
            split,
            split_w,
            split_corner,
            component,
            component_count: component_count as usize,
            non_manifold_edges,
            non_orientable,
            split_count,
            edges,
        }
    }

    /// Welded corners of triangle `t` in its repaired orientation.
    pub fn oriented(&self, t: usize) -> [u32; 3] {
        let [a, b, c] = self.tris[t];
        if self.flip[t] {
            [a, c, b]
        } else {
            [a, b, c]
        }
    }

    /// A corner `(triangle, k)` at split vertex `s`.
    pub fn corner_of_split(&self, s: u32) -> (u32, u32) {
        let c = self.split_corner[s as usize];
        (c / 3, c % 3)
    }

    /// The oriented half-edge of side `s` as `(from, to)` split vertices.
    fn half_edge(&self, s: u32) -> (u32, u32) {
        let (t, e) = (s / 3, s % 3);
        let (a, b) = (3 * t + e, 3 * t + (e + 1) % 3);
        let (a, b) = if self.flip[t as usize] {
            (b, a)
        } else {
            (a, b)
        };
        (self.split[a as usize], self.split[b as usize])
    }

    /// The boundary as loops, figure-eights split at repeated positions. Two-edge loops
    /// (`a→b→a`) are already closed by position and are not holes.
    pub fn boundary_loops(&self) -> Loops {
        let ns = self.split_w.len();
        let boundary: Vec<u32> = (0..self.glue.len() as u32)
            .filter(|&s| self.glue[s as usize] == NONE)
            .collect();
        // Outgoing boundary half-edges per split vertex.
        let mut start = vec![0u32; ns + 1];
        for &s in &boundary {
            start[self.half_edge(s).0 as usize + 1] += 1;
        }
        for v in 0..ns {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut out = vec![0u32; boundary.len()];
        for &s in &boundary {
            let from = self.half_edge(s).0 as usize;
            out[fill[from] as usize] = s;
            fill[from] += 1;
        }
        let mut used = vec![false; self.glue.len()];
        let mut at_w = vec![
            NONE;
            self.split_w
                .iter()
                .map(|&w| w as usize + 1)
                .max()
                .unwrap_or(0)
        ];
        let mut loops = Loops {
            holes: Vec::new(),
            broken: 0,
        };
        let mut walk: Vec<(u32, u32)> = Vec::new();
        let mut stack: Vec<(u32, u32)> = Vec::new();
        for &first in &boundary {
            if used[first as usize] {
                continue;
            }
            walk.clear();
            let origin = self.half_edge(first).0;
            let mut s = first;
            let closed = loop {
                used[s as usize] = true;
                let (from, to) = self.half_edge(s);
                walk.push((from, s));
                if to == origin {
                    break true;
                }
                let next = out[start[to as usize] as usize..start[to as usize + 1] as usize]
                    .iter()
                    .copied()
                    .find(|&h| !used[h as usize]);
                match next {
                    Some(h) => s = h,
                    None => break false,
                }
            };
            if !closed {
                loops.broken += 1;
                continue;
            }
            // Split at repeated positions: a position seen before closes a sub-loop.
            stack.clear();
            for &(v, side) in &walk {
                let w = self.split_w[v as usize] as usize;
                let seen = at_w[w];
                if seen != NONE {
                    let sub: Vec<(u32, u32)> = stack[seen as usize..].to_vec();
                    for &(u, _) in &sub {
                        at_w[self.split_w[u as usize] as usize] = NONE;
                    }
                    stack.truncate(seen as usize);
                    if sub.len() >= 3 {
                        loops.holes.push(sub);
                    }
                }
                at_w[w] = stack.len() as u32;
                stack.push((v, side));
            }
            for &(u, _) in &stack {
                at_w[self.split_w[u as usize] as usize] = NONE;
            }
            if stack.len() >= 3 {
                loops.holes.push(stack.clone());
            }
        }
        loops
    }
}

/// Pairs the sides of a non-manifold edge `lo`–`hi`: sorted by the angle of their third
/// corner around the edge, neighbours are glued, choosing the cyclic offset that makes
/// the most pairs enclose a solid (a side running `hi→lo` followed by one running
/// `lo→hi`, counter-clockwise about `lo→hi`), then the most oppositely oriented pairs.
fn pair_around_edge(
    lo: u32,
    hi: u32,
    group: &[(u32, u32)],
    tris: &[[u32; 3]],
    pos: &[DVec3],
    forward: impl Fn(u32) -> bool,
) -> Vec<(u32, u32)> {
    let k = group.len();
    let (a, b) = (pos[lo as usize], pos[hi as usize]);
    let axis = b - a;
    if k > MAX_PAIRED_SIDES || axis.length_squared() == 0.0 || !axis.is_finite() {
        return Vec::new();
    }
    let (u, v) = plane_axes(axis);
    let mut around: Vec<(f64, u32, bool)> = group
        .iter()
        .map(|&(_, s)| {
            let t = (s / 3) as usize;
            let e = (s % 3) as usize;
            let third = tris[t][(e + 2) % 3];
            let w = pos[third as usize] - a;
            (w.dot(v).atan2(w.dot(u)), s, forward(s))
        })
        .collect();
    around.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut best = (0usize, 0usize);
    let mut best_score = None;
    for offset in 0..k {
        let mut score = 0;
        for j in 0..k / 2 {
            let (x, y) = (
                around[(offset + 2 * j) % k],
                around[(offset + 2 * j + 1) % k],
            );
            score += if !x.2 && y.2 {
                3
            } else if x.2 != y.2 {
                1
            } else {
                0
            };
        }
        if best_score.is_none_or(|b| score > b) {
            best_score = Some(score);
            best = (offset, score);
        }
    }
    (0..k / 2)
        .map(|j| {
            (
                around[(best.0 + 2 * j) % k].1,
                around[(best.0 + 2 * j + 1) % k].1,
            )
        })
        .collect()
}
