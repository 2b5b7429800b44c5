//! The surface [`thicken`](super::thicken) offsets: triangles welded, deduplicated and
//! consistently oriented, edges paired where exactly two triangles meet, and vertices
//! split into fans (the local repair listed in the module docs).

use glam::DVec3;

use super::ShellStats;
use crate::math::union_find::{find, singletons, union};
use crate::mesh::{Mesh, Topology};

/// The oriented surface.
pub(super) struct Surface {
    /// Source triangle of each kept triangle.
    pub(super) source: Vec<u32>,
    /// Source vertex indices of each kept triangle, in the output orientation.
    pub(super) corners: Vec<[u32; 3]>,
    /// Welded vertex ids, same order as `corners`.
    pub(super) welded: Vec<[u32; 3]>,
    /// Welded positions.
    pub(super) positions: Vec<DVec3>,
    /// Fan of every corner `3k + i`.
    pub(super) fan: Vec<u32>,
    /// Number of fans.
    pub(super) fans: usize,
    /// Whether side `3k + i` (corner `i` to corner `i + 1`) is an open border.
    pub(super) open: Vec<bool>,
}

/// One side of an undirected edge `(lo, hi)`: kept triangle `k`, corner `i`.
#[derive(Clone, Copy)]
struct Side {
    lo: u32,
    hi: u32,
    k: u32,
    corner: u8,
    forward: bool,
}

/// All sides, sorted by edge then triangle, so that equal edges are adjacent.
fn sides(welded: &[[u32; 3]]) -> Vec<Side> {
    let mut out = Vec::with_capacity(welded.len() * 3);
    for (k, tri) in welded.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (tri[i], tri[(i + 1) % 3]);
            out.push(Side {
                lo: a.min(b),
                hi: a.max(b),
                k: k as u32,
                corner: i as u8,
                forward: a < b,
            });
        }
    }
    out.sort_unstable_by_key(|s| (s.lo, s.hi, s.k, s.corner));
    out
}

const NONE: u32 = u32::MAX;

impl Surface {
    /// `None` when no proper triangle is left.
    pub(super) fn build(mesh: &Mesh, stats: &mut ShellStats) -> Option<Surface> {
        let topo = Topology::new(mesh);
        // 1. Proper triangles, first of each welded vertex set.
        let proper: Vec<u32> = (0..mesh.indices.len() as u32)
            .filter(|&t| {
                let [a, b, c] = topo.triangles[t as usize];
                a != b && b != c && a != c
            })
            .collect();
        stats.degenerate_dropped = mesh.indices.len() - proper.len();
        let mut keyed: Vec<([u32; 3], u32)> = proper
            .iter()
            .map(|&t| {
                let mut key = topo.triangles[t as usize];
                key.sort_unstable();
                (key, t)
            })
            .collect();
        keyed.sort_unstable();
        let mut keep: Vec<u32> = keyed
            .chunk_by(|a, b| a.0 == b.0)
            .map(|group| group[0].1)
            .collect();
        keep.sort_unstable();
        stats.duplicates_dropped = proper.len() - keep.len();
        if keep.is_empty() {
            return None;
        }
        let mut welded: Vec<[u32; 3]> = keep.iter().map(|&t| topo.triangles[t as usize]).collect();
        let mut corners: Vec<[u32; 3]> = keep.iter().map(|&t| mesh.indices[t as usize]).collect();
        stats.slivers_resolved =
            resolve_slivers(&topo.welded_positions, &mut welded, &mut corners, &mut keep);
        let n = keep.len();

        // 2. Pairs: edges of exactly two triangles.
        let mut partner = vec![(NONE, false); 3 * n]; // (other side, same direction)
        for group in sides(&welded).chunk_by(|a, b| (a.lo, a.hi) == (b.lo, b.hi)) {
            match group {
                [a, b] => {
                    let (sa, sb) = (3 * a.k + a.corner as u32, 3 * b.k + b.corner as u32);
                    let same = a.forward == b.forward;
                    partner[sa as usize] = (sb, same);
                    partner[sb as usize] = (sa, same);
                }
                [_] => {}
                _ => stats.non_manifold_edges += 1,
            }
        }

        // 3. Orientation: flood fill over pairs, flipping to agree with the seed.
        let mut flip: Vec<Option<bool>> = vec![None; n];
        let mut component = vec![0u32; n];
        let mut pieces: Vec<Vec<u32>> = Vec::new();
        let mut stack = Vec::new();
        for seed in 0..n {
            if flip[seed].is_some() {
                continue;
            }
            let id = pieces.len() as u32;
            let mut members = vec![seed as u32];
            flip[seed] = Some(false);
            component[seed] = id;
            stack.push(seed as u32);
            while let Some(k) = stack.pop() {
                let fk = flip[k as usize].unwrap_or(false);
                for i in 0..3 {
                    let (other, same) = partner[3 * k as usize + i];
                    if other == NONE {
                        continue;
                    }
                    let u = (other / 3) as usize;
                    let want = fk ^ same;
                    match flip[u] {
                        None => {
                            flip[u] = Some(want);
                            component[u] = id;
                            members.push(u as u32);
                            stack.push(u as u32);
                        }
                        Some(f) if f != want => {
                            // Counted once per edge: from the lower side.
                            if 3 * k + (i as u32) < other {
                                stats.orientation_conflicts += 1;
                            }
                        }
                        Some(_) => {}
                    }
                }
            }
            pieces.push(members);
        }
        let positions = topo.welded_positions.clone();
        let mut flip: Vec<bool> = flip.into_iter().map(|f| f.unwrap_or(false)).collect();
        for members in &pieces {
            let closed = members.iter().all(|&k| {
                (0..3).all(|i| {
                    let (other, same) = partner[3 * k as usize + i];
                    other != NONE && flip[k as usize] ^ same == flip[(other / 3) as usize]
                })
            });
            if closed {
                stats.closed_pieces += 1;
            }
            let invert = if closed {
                let origin = positions[welded[members[0] as usize][0] as usize];
                let volume: f64 = members
                    .iter()
                    .map(|&k| {
                        let [a, b, c] = welded[k as usize].map(|v| positions[v as usize] - origin);
                        let v = a.dot(b.cross(c));
                        if flip[k as usize] {
                            -v
                        } else {
                            v
                        }
                    })
                    .sum();
                volume < 0.0
            } else {
                let (mut kept, mut flipped) = (0.0, 0.0);
                for &k in members {
                    let [a, b, c] = welded[k as usize].map(|v| positions[v as usize]);
                    let area = (b - a).cross(c - a).length();
                    if flip[k as usize] {
                        flipped += area;
                    } else {
                        kept += area;
                    }
                }
                flipped > kept
            };
            if invert {
                for &k in members {
                    flip[k as usize] = !flip[k as usize];
                }
            }
        }
        for k in 0..n {
            if flip[k] {
                welded[k].swap(1, 2);
                corners[k].swap(1, 2);
                stats.flipped += 1;
            }
        }

        // 4. Fans: corners joined across the pairs that are consistent after flipping.
        // A flipped triangle [c0, c2, c1] has its side i where side 2 − i was.
        let side_now = |side: u32| {
            let (k, i) = (side / 3, side % 3);
            if flip[k as usize] {
                3 * k + 2 - i
            } else {
                side
            }
        };
        let mut parent = singletons(3 * n);
        let mut open = vec![true; 3 * n];
        let sorted = sides(&welded);
        let mut by_side = vec![0u32; 3 * n];
        for (i, s) in sorted.iter().enumerate() {
            by_side[(3 * s.k + s.corner as u32) as usize] = i as u32;
        }
        for (x, &(y, _)) in partner.iter().enumerate() {
            if y == NONE || (x as u32) > y {
                continue;
            }
            let (a, b) = (
                &sorted[by_side[side_now(x as u32) as usize] as usize],
                &sorted[by_side[side_now(y) as usize] as usize],
            );
            if a.forward != b.forward {
                join(&mut parent, &mut open, a, b);
            }
        }
        // Sides of a non-manifold (or conflicting) edge whose ends are already in the same
        // fans would give two coincident bands: join them instead.
        join_coincident(&sorted, &mut open, &mut parent);
        let mut fan = vec![NONE; 3 * n];
        let mut ids = vec![NONE; 3 * n];
        let mut fans = 0u32;
        for (c, slot) in fan.iter_mut().enumerate() {
            let r = find(&mut parent, c as u32) as usize;
            if ids[r] == NONE {
                ids[r] = fans;
                fans += 1;
            }
            *slot = ids[r];
        }
        let mut seen = vec![false; positions.len()];
        let mut distinct = 0;
        for (k, tri) in welded.iter().enumerate() {
            for i in 0..3 {
                if !seen[tri[i] as usize] {
                    seen[tri[i] as usize] = true;
                    distinct += 1;
                }
                let _ = k;
            }
        }
        stats.split_vertices = fans as usize - distinct;
        stats.band_sides = open.iter().filter(|&&o| o).count();
        Some(Surface {
            source: keep,
            corners,
            welded,
            positions,
            fan,
            fans: fans as usize,
            open,
        })
    }
}

/// Index of the corner strictly between the other two when the triangle is a sliver
/// (collinear corners to rounding), else `None`.
fn sliver_middle(p: [DVec3; 3]) -> Option<usize> {
    let cross = (p[1] - p[0]).cross(p[2] - p[0]).length();
    let scale = (p[1] - p[0]).length() * (p[2] - p[0]).length();
    if cross > scale * SLIVER {
        return None;
    }
    // The middle corner sees the other two in opposite directions.
    (0..3).find(|&i| (p[(i + 1) % 3] - p[i]).dot(p[(i + 2) % 3] - p[i]) < 0.0)
}

/// Relative area below which a triangle counts as a sliver (collinear corners).
const SLIVER: f64 = 1e-12;

/// Removes sliver triangles `(a, m, b)` (`m` between `a` and `b`, zero area: how
/// exporters close T-junctions) by splitting the triangle on the other side of their long
/// edge `ab` at `m`. Left alone, a sliver's corners move along different normals when
/// offset and it gains area, folded over its neighbours. A sliver is resolved only when
/// exactly one proper triangle is across its long edge; chains of slivers along one line
/// resolve one per pass. Returns how many were removed.
fn resolve_slivers(
    positions: &[DVec3],
    welded: &mut Vec<[u32; 3]>,
    corners: &mut Vec<[u32; 3]>,
    source: &mut Vec<u32>,
) -> usize {
    let pos = |tri: &[u32; 3]| tri.map(|v| positions[v as usize]);
    let mut resolved = 0;
    for _ in 0..64 {
        let middles: Vec<Option<usize>> = welded.iter().map(|t| sliver_middle(pos(t))).collect();
        if middles.iter().all(Option::is_none) {
            break;
        }
        // Edge → triangles, for the long edges only.
        let mut on_edge: std::collections::HashMap<(u32, u32), Vec<u32>> =
            std::collections::HashMap::new();
        for (k, tri) in welded.iter().enumerate() {
            for i in 0..3 {
                let (a, b) = (tri[i], tri[(i + 1) % 3]);
                on_edge
                    .entry((a.min(b), a.max(b)))
                    .or_default()
                    .push(k as u32);
            }
        }
        let mut touched = vec![false; welded.len()];
        let mut removed = vec![false; welded.len()];
        let mut added: Vec<([u32; 3], [u32; 3], u32)> = Vec::new();
        for k in 0..welded.len() {
            let Some(m) = middles[k] else { continue };
            if touched[k] {
                continue;
            }
            let (a, b) = (welded[k][(m + 1) % 3], welded[k][(m + 2) % 3]);
            let others: Vec<u32> = on_edge[&(a.min(b), a.max(b))]
                .iter()
                .copied()
                .filter(|&u| u as usize != k)
                .collect();
            let [u] = others[..] else { continue };
            let u = u as usize;
            if touched[u] || middles[u].is_some() {
                continue;
            }
            // Neighbour (x, y, c) with edge x→y = {a, b}: becomes (x, m, c), (m, y, c).
            let Some(i) = (0..3).find(|&i| {
                let (x, y) = (welded[u][i], welded[u][(i + 1) % 3]);
                (x, y) == (a, b) || (x, y) == (b, a)
            }) else {
                continue;
            };
            let (j, c) = ((i + 1) % 3, (i + 2) % 3);
            let (wm, cm) = (welded[k][m], corners[k][m]);
            let (wu, cu) = (welded[u], corners[u]);
            added.push(([wu[i], wm, wu[c]], [cu[i], cm, cu[c]], source[u]));
            added.push(([wm, wu[j], wu[c]], [cm, cu[j], cu[c]], source[u]));
            touched[k] = true;
            touched[u] = true;
            removed[k] = true;
            removed[u] = true;
            resolved += 1;
        }
        if added.is_empty() {
            break;
        }
        let mut k = 0;
        welded.retain(|_| {
            k += 1;
            !removed[k - 1]
        });
        let mut k = 0;
        corners.retain(|_| {
            k += 1;
            !removed[k - 1]
        });
        let mut k = 0;
        source.retain(|_| {
            k += 1;
            !removed[k - 1]
        });
        for (w, c, s) in added {
            welded.push(w);
            corners.push(c);
            source.push(s);
        }
    }
    resolved
}

/// The ends of a side as fan roots, ordered `(lo, hi)`.
fn ends(s: &Side, parent: &mut [u32]) -> (u32, u32) {
    let (i, j) = (s.corner as u32, (s.corner as u32 + 1) % 3);
    let (ra, rb) = (find(parent, 3 * s.k + i), find(parent, 3 * s.k + j));
    if s.forward {
        (ra, rb)
    } else {
        (rb, ra)
    }
}

/// Joins open sides of one edge that run between the same two fans (in opposite
/// directions, as they then must): their bands would coincide.
fn join_coincident(sorted: &[Side], open: &mut [bool], parent: &mut [u32]) {
    for group in sorted.chunk_by(|a, b| (a.lo, a.hi) == (b.lo, b.hi)) {
        let left: Vec<Side> = group
            .iter()
            .filter(|s| open[(3 * s.k + s.corner as u32) as usize])
            .copied()
            .collect();
        if left.len() < 2 {
            continue;
        }
        let mut used = vec![false; left.len()];
        for x in 0..left.len() {
            if used[x] {
                continue;
            }
            let ex = ends(&left[x], parent);
            for y in x + 1..left.len() {
                if !used[y] && left[y].forward != left[x].forward && ends(&left[y], parent) == ex {
                    used[x] = true;
                    used[y] = true;
                    join(parent, open, &left[x], &left[y]);
                    break;
                }
            }
        }
    }
}

/// Joins two opposite sides of one edge: both are closed and their corners at each end
/// are in one fan.
fn join(parent: &mut [u32], open: &mut [bool], a: &Side, b: &Side) {
    let (sa, sb) = (3 * a.k + a.corner as u32, 3 * b.k + b.corner as u32);
    open[sa as usize] = false;
    open[sb as usize] = false;
    // Side a runs corner i → i+1; side b runs the other way, so a's start is b's end.
    let next = |s: u32| 3 * (s / 3) + (s % 3 + 1) % 3;
    union(parent, sa, next(sb));
    union(parent, next(sa), sb);
}
