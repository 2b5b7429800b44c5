//! The welded view of a mesh: vertices merged by exact position, and the edge structure
//! (boundary, non-manifold and inconsistently wound edges, neighbours, components) on it.
//!
//! Welding is by bit-identical `f64` position (after turning `-0.0` into `0.0`), never by
//! a tolerance: file formats split vertices at UV and normal seams but copy the position
//! exactly, while a tolerance would merge points that are genuinely distinct and make the
//! result depend on scale.
//!
//! Triangles with a repeated welded corner (two corners at the same position) are ignored
//! by every edge query: they have no area and no well-defined edges. They count as their
//! own component in [`Topology::components`] and have no neighbours.

use glam::DVec3;

use super::Mesh;
use crate::math::union_find::{find, singletons, union};

/// Sentinel for "no neighbour" in [`Topology::edge_neighbors`].
pub const NO_NEIGHBOR: u32 = u32::MAX;

/// A mesh's vertices welded by exact position, with its triangles on the welded vertices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Topology {
    /// Welded vertex id of every mesh vertex (same length as `mesh.positions`).
    pub weld: Vec<u32>,
    /// The distinct positions, indexed by welded id (in order of first appearance).
    pub welded_positions: Vec<DVec3>,
    /// The welded corners of every triangle (same length as `mesh.indices`).
    pub triangles: Vec<[u32; 3]>,
}

/// Edge counts of a welded mesh; all zero for a closed, consistently oriented surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EdgeReport {
    /// Undirected edges used by exactly one triangle (holes, open borders).
    pub boundary_edges: usize,
    /// Undirected edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges used by exactly two triangles that traverse them in the same direction
    /// (one of the two is flipped, or the face is duplicated).
    pub inconsistent_edges: usize,
}

impl EdgeReport {
    /// True when every edge is shared by exactly two oppositely wound triangles.
    #[must_use]
    pub fn is_closed(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.inconsistent_edges == 0
    }
}

/// Bits of a position with `-0.0` turned into `0.0` (adding `0.0` does exactly that and
/// leaves every other value unchanged), so equal coordinates give equal keys.
fn pos_key(p: DVec3) -> [u64; 3] {
    [
        (p.x + 0.0).to_bits(),
        (p.y + 0.0).to_bits(),
        (p.z + 0.0).to_bits(),
    ]
}

/// Table slot of a key: multiply-xor mixing, top bits taken. `f64` bits of round numbers
/// have all-zero low bits, which is why the high bits of a product are used.
fn slot(key: &[u64; 3], shift: u32) -> usize {
    let h = key[0].wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ key[1].rotate_left(21).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
        ^ key[2].rotate_left(42).wrapping_mul(0x1656_67b1_9e37_79f9);
    ((h ^ (h >> 29)).wrapping_mul(0xbf58_476d_1ce4_e5b9) >> shift) as usize
}

/// One side of an undirected welded edge `(lo, hi)`: the triangle, its corner `i` (the
/// edge runs from corner `i` to `i + 1`) and whether it runs from `lo` to `hi`.
#[derive(Clone, Copy, Default)]
struct Side {
    hi: u32,
    triangle: u32,
    corner: u8,
    forward: bool,
}

/// What [`Topology::closed_analysis`] finds in a closed mesh.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClosedAnalysis {
    /// Number of connected components.
    pub count: usize,
    /// Component of each triangle, numbered by lowest triangle.
    pub component: Vec<u32>,
    /// Triangles (ascending) that are the exact reverse of another triangle, both of the
    /// pair listed.
    pub reversed_pairs: Vec<u32>,
}

impl Topology {
    /// Welds `mesh` by exact position. Linear time: one probe sequence in an
    /// open-addressing table per vertex (a general hash map with its wide entries is
    /// several times slower, and this runs on every fracture input).
    ///
    /// Out-of-range indices (which [`Mesh::validate`] rejects) become the welded id
    /// `u32::MAX` so this never panics; such triangles are then ignored as degenerate.
    #[must_use]
    pub fn new(mesh: &Mesh) -> Topology {
        let n = mesh.positions.len();
        // At most half full, so probe sequences stay short.
        let bits = (2 * n).max(16).next_power_of_two().trailing_zeros();
        let shift = 64 - bits;
        let mask = (1usize << bits) - 1;
        let mut table = vec![u32::MAX; 1 << bits];
        let mut keys: Vec<[u64; 3]> = Vec::with_capacity(n);
        let mut welded_positions = Vec::with_capacity(n);
        let mut weld = Vec::with_capacity(n);
        for &p in &mesh.positions {
            let key = pos_key(p);
            let mut i = slot(&key, shift);
            let id = loop {
                match table[i] {
                    u32::MAX => {
                        let id = keys.len() as u32;
                        table[i] = id;
                        keys.push(key);
                        welded_positions.push(p + DVec3::ZERO);
                        break id;
                    }
                    id if keys[id as usize] == key => break id,
                    _ => i = (i + 1) & mask,
                }
            };
            weld.push(id);
        }
        let triangles = mesh
            .indices
            .iter()
            .map(|tri| tri.map(|i| weld.get(i as usize).copied().unwrap_or(u32::MAX)))
            .collect();
        Topology {
            weld,
            welded_positions,
            triangles,
        }
    }

    /// True when triangle `t` has three distinct, valid welded corners.
    fn is_proper(&self, t: usize) -> bool {
        let [a, b, c] = self.triangles[t];
        a != b && b != c && a != c && a != u32::MAX && b != u32::MAX && c != u32::MAX
    }

    /// Calls `f` once per undirected welded edge of the proper triangles with all the
    /// triangle sides on it, in a deterministic order. Buckets the sides by their lower
    /// vertex (counting sort), then sorts each small bucket by the higher vertex.
    fn for_each_edge(&self, mut f: impl FnMut(&[Side])) {
        let nv = self.welded_positions.len();
        let mut start = vec![0u32; nv + 1];
        for (t, tri) in self.triangles.iter().enumerate() {
            if self.is_proper(t) {
                for c in 0..3 {
                    start[tri[c].min(tri[(c + 1) % 3]) as usize + 1] += 1;
                }
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut sides = vec![Side::default(); start[nv] as usize];
        for (t, tri) in self.triangles.iter().enumerate() {
            if self.is_proper(t) {
                for c in 0..3 {
                    let (a, b) = (tri[c], tri[(c + 1) % 3]);
                    let lo = a.min(b) as usize;
                    sides[fill[lo] as usize] = Side {
                        hi: a.max(b),
                        triangle: t as u32,
                        corner: c as u8,
                        forward: a < b,
                    };
                    fill[lo] += 1;
                }
            }
        }
        for v in 0..nv {
            let bucket = &mut sides[start[v] as usize..start[v + 1] as usize];
            bucket.sort_unstable_by_key(|s| (s.hi, s.triangle, s.corner));
            for edge in bucket.chunk_by(|a, b| a.hi == b.hi) {
                f(edge);
            }
        }
    }

    /// Counts boundary, non-manifold and inconsistently wound edges.
    #[must_use]
    pub fn edge_report(&self) -> EdgeReport {
        let mut report = EdgeReport::default();
        self.for_each_edge(|sides| match sides {
            [_] => report.boundary_edges += 1,
            [a, b] if a.forward == b.forward => report.inconsistent_edges += 1,
            [_, _] => {}
            _ => report.non_manifold_edges += 1,
        });
        report
    }

    /// True when every edge is shared by exactly two oppositely wound triangles (a closed,
    /// consistently oriented surface, possibly of several components).
    #[must_use]
    pub fn is_closed(&self) -> bool {
        self.edge_report().is_closed()
    }

    /// For every triangle and every edge (corner `i` to corner `i + 1`), the other triangle
    /// on that welded edge, or [`NO_NEIGHBOR`] on a boundary or non-manifold edge.
    /// Orientation is not checked: an inconsistently wound neighbour is still a neighbour.
    #[must_use]
    pub fn edge_neighbors(&self) -> Vec<[u32; 3]> {
        let mut out = vec![[NO_NEIGHBOR; 3]; self.triangles.len()];
        self.for_each_edge(|sides| {
            if let [a, b] = sides {
                out[a.triangle as usize][a.corner as usize] = b.triangle;
                out[b.triangle as usize][b.corner as usize] = a.triangle;
            }
        });
        out
    }

    /// [`Topology::components`] of a closed mesh, or `None` when the mesh is not closed
    /// (exactly when [`Topology::is_closed`] is false).
    ///
    /// One pass instead of the two that `is_closed` and `components` take, and no sorting:
    /// half-edges are bucketed by their origin, and a surface is closed and consistently
    /// oriented exactly when every directed edge `a→b` occurs once and its reverse `b→a`
    /// occurs once, i.e. when half-edges pair up with their reverses. The reverse is then
    /// the neighbour across the edge, which gives the
    /// components by a flood fill in triangle order (so they are numbered by lowest
    /// triangle, as `components` numbers them).
    #[must_use]
    pub fn closed_components(&self) -> Option<(usize, Vec<u32>)> {
        self.closed_analysis().map(|c| (c.count, c.component))
    }

    /// [`Topology::closed_components`], plus the triangles that come in exactly reversed
    /// pairs (a face and its reverse on the same three vertices: a zero-thickness sheet
    /// or a doubled wall), which bound no volume and cancel.
    #[must_use]
    pub fn closed_analysis(&self) -> Option<ClosedAnalysis> {
        let nv = self.welded_positions.len();
        let n = self.triangles.len();
        let proper = |[a, b, c]: [u32; 3]| {
            a != b && b != c && a != c && a != u32::MAX && b != u32::MAX && c != u32::MAX
        };
        // Half-edges by origin: `(to, 3 * triangle + corner)`. A counting sort that fills
        // each bucket from its end, so the counts become the bucket starts in place: bucket
        // `a` is `start[a]..start[a + 1]` afterwards. (The order inside a bucket does not
        // matter below: every match is unique or the mesh is rejected.)
        let mut start = vec![0u32; nv + 1];
        let mut half_edges = 0usize;
        for &tri in &self.triangles {
            if proper(tri) {
                for a in tri {
                    start[a as usize] += 1;
                }
                half_edges += 3;
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut out = vec![(0u32, 0u32); half_edges];
        let mut fill = |t: usize, [a, b, c]: [u32; 3]| {
            let h = 3 * t as u32;
            for (k, (from, to)) in [(a, b), (b, c), (c, a)].into_iter().enumerate() {
                let s = &mut start[from as usize];
                *s -= 1;
                out[*s as usize] = (to, h + k as u32);
            }
        };
        if half_edges == 3 * n {
            // Every triangle proper (the usual case): no test per triangle.
            for (t, &tri) in self.triangles.iter().enumerate() {
                fill(t, tri);
            }
        } else {
            for (t, &tri) in self.triangles.iter().enumerate() {
                if proper(tri) {
                    fill(t, tri);
                }
            }
        }
        // Pair every half-edge `a→b` with `a < b` with the one `b→a`; the pairing must use
        // every half-edge once (a second `a→b` finds its reverse taken, a lone `b→a` stays
        // unpaired). Each pairing sets two twins no other pairing sets, so every half-edge
        // is paired exactly when there are half as many pairings as half-edges.
        let mut twin = vec![u32::MAX; 3 * n];
        let mut pairs = 0usize;
        for a in 0..nv {
            for i in start[a] as usize..start[a + 1] as usize {
                let (b, h) = out[i];
                if (b as usize) < a {
                    continue;
                }
                let mut found = u32::MAX;
                for &(x, g) in &out[start[b as usize] as usize..start[b as usize + 1] as usize] {
                    if x as usize == a {
                        if found != u32::MAX {
                            return None; // b→a twice
                        }
                        found = g;
                    }
                }
                if found == u32::MAX || twin[found as usize] != u32::MAX {
                    return None; // boundary, or a→b twice
                }
                twin[h as usize] = found;
                twin[found as usize] = h;
                pairs += 1;
            }
        }
        if 2 * pairs != half_edges {
            return None;
        }
        let mut ids = vec![u32::MAX; n];
        let mut count = 0u32;
        let mut stack = Vec::new();
        for t in 0..n {
            if ids[t] != u32::MAX {
                continue;
            }
            ids[t] = count;
            stack.push(t as u32);
            while let Some(u) = stack.pop() {
                for &h in &twin[3 * u as usize..3 * u as usize + 3] {
                    let v = h / 3;
                    if h != u32::MAX && ids[v as usize] == u32::MAX {
                        ids[v as usize] = count;
                        stack.push(v);
                    }
                }
            }
            count += 1;
        }
        // A triangle whose twins across two edges are the same triangle is the reverse of
        // it (that triangle holds b→a and c→b, so it is (a, c, b)). The mesh is closed, so
        // exactly the proper triangles have twins.
        let mut reversed_pairs = Vec::new();
        for t in 0..n {
            let (h0, h1) = (twin[3 * t], twin[3 * t + 1]);
            if h0 != u32::MAX && h0 / 3 == h1 / 3 {
                reversed_pairs.push(t as u32);
            }
        }
        Some(ClosedAnalysis {
            count: count as usize,
            component: ids,
            reversed_pairs,
        })
    }

    /// Edge-connected components of the triangles (non-manifold edges connect too): the
    /// number of components and the component of each triangle, numbered in order of
    /// their lowest triangle index.
    #[must_use]
    pub fn components(&self) -> (usize, Vec<u32>) {
        let n = self.triangles.len();
        let mut parent = singletons(n);
        // The lower root wins, so the numbering below goes by lowest triangle.
        self.for_each_edge(|sides| {
            for s in &sides[1..] {
                union(&mut parent, sides[0].triangle, s.triangle);
            }
        });
        let mut ids = vec![u32::MAX; n];
        let mut count = 0u32;
        for t in 0..n {
            let root = find(&mut parent, t as u32) as usize;
            if ids[root] == u32::MAX {
                ids[root] = count;
                count += 1;
            }
            ids[t] = ids[root];
        }
        (count as usize, ids)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::{box_at, icosphere, union_of_disjoint};

    fn check(mesh: &Mesh) {
        let topo = Topology::new(mesh);
        let fast = topo.closed_components();
        assert_eq!(fast.is_some(), topo.is_closed());
        if let Some(fast) = fast {
            assert_eq!(fast, topo.components());
        }
    }

    #[test]
    fn closed_components_agrees_with_the_edge_queries() {
        let a = box_at(DVec3::ZERO, DVec3::ONE);
        let b = icosphere(2, 0.5);
        let two = union_of_disjoint(&[a.clone(), {
            let mut m = b.clone();
            m.positions.iter_mut().for_each(|p| *p += DVec3::splat(3.0));
            m
        }]);
        check(&a);
        check(&b);
        check(&two);
        assert_eq!(
            Topology::new(&two).closed_components().map(|c| c.0),
            Some(2)
        );
        // Open: one triangle removed.
        let mut open = b.clone();
        open.indices.pop();
        open.surfaces.pop();
        check(&open);
        // Inconsistent: one triangle flipped.
        let mut flipped = b.clone();
        flipped.indices[3].swap(0, 1);
        check(&flipped);
        // Non-manifold: a face doubled.
        let mut doubled = b;
        let t = doubled.indices[0];
        doubled.indices.push([t[0], t[2], t[1]]);
        doubled.surfaces.push(doubled.surfaces[0]);
        check(&doubled);
        // A degenerate triangle is ignored by the edge test and is its own component.
        let mut degenerate = a;
        degenerate.indices.push([0, 0, 1]);
        degenerate.surfaces.push(degenerate.surfaces[0]);
        check(&degenerate);
    }
}
