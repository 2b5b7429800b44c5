//! The surface [`thicken`](super::thicken) offsets: triangles welded, deduplicated and
//! consistently oriented, edges paired where exactly two triangles meet, and vertices
//! split into fans (the local repair listed in the module docs).

use glam::DVec3;

use super::ShellStats;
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

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    parent[ra.max(rb) as usize] = ra.min(rb);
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
        let n = keep.len();
        let mut welded: Vec<[u32; 3]> = keep.iter().map(|&t| topo.triangles[t as usize]).collect();
        let mut corners: Vec<[u32; 3]> = keep.iter().map(|&t| mesh.indices[t as usize]).collect();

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

        // 4. Fans: corners joined across consistently oriented pairs.
        let mut parent: Vec<u32> = (0..3 * n as u32).collect();
        let mut open = vec![true; 3 * n];
        let sorted = sides(&welded);
        let mut unpaired_groups: Vec<&[Side]> = Vec::new();
        for group in sorted.chunk_by(|a, b| (a.lo, a.hi) == (b.lo, b.hi)) {
            match group {
                [a, b] if a.forward != b.forward => {
                    join(&mut parent, &mut open, a, b);
                }
                [_] => {}
                _ => unpaired_groups.push(group),
            }
        }
        // Sides of a non-manifold (or conflicting) edge whose ends are already in the same
        // fans would give two coincident bands: join them instead.
        for group in unpaired_groups {
            let mut used = vec![false; group.len()];
            for x in 0..group.len() {
                if used[x] {
                    continue;
                }
                let ends = |s: &Side, parent: &mut [u32]| {
                    let (i, j) = (s.corner as u32, (s.corner as u32 + 1) % 3);
                    let (ra, rb) = (find(parent, 3 * s.k + i), find(parent, 3 * s.k + j));
                    if s.forward {
                        (ra, rb)
                    } else {
                        (rb, ra)
                    }
                };
                let ex = ends(&group[x], &mut parent);
                for y in x + 1..group.len() {
                    if !used[y]
                        && group[y].forward != group[x].forward
                        && ends(&group[y], &mut parent) == ex
                    {
                        used[x] = true;
                        used[y] = true;
                        join(&mut parent, &mut open, &group[x], &group[y]);
                        break;
                    }
                }
            }
        }
        let mut fan = vec![NONE; 3 * n];
        let mut ids = vec![NONE; 3 * n];
        let mut fans = 0u32;
        for c in 0..3 * n {
            let r = find(&mut parent, c as u32) as usize;
            if ids[r] == NONE {
                ids[r] = fans;
                fans += 1;
            }
            fan[c] = ids[r];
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
