//! Pinch points: vertices where the surface touches itself at a single point (its
//! triangles form several fans, e.g. two closed parts sharing a corner, or what is left
//! of a non-manifold edge once its sides were paired). Such a vertex is not 2-manifold,
//! and any fragment through it would not be either. Every fan but the first gets its own
//! vertex, moved a small distance into its fan, so the surface is manifold by position.

use std::collections::HashMap;

use glam::DVec3;

use crate::math::union_find::{find, singletons};
use crate::mesh::Mesh;

/// Separates the fans of every pinched vertex of `out` (`out_w`: the same triangles on
/// welded ids below `nw`, updated with new ids from `nw` on). Moves each new vertex by
/// `distance` towards the centroid of its fan's other corners. Returns the number of
/// vertex copies made.
pub(crate) fn separate(out: &mut Mesh, out_w: &mut [[u32; 3]], nw: usize, distance: f64) -> usize {
    let n = out_w.len();
    let mut parent = singletons(3 * n);
    let mut seen: HashMap<(u32, u32), u32> = HashMap::with_capacity(6 * n);
    for (t, w) in out_w.iter().enumerate() {
        for k in 0..3 {
            let corner = (3 * t + k) as u32;
            let v = w[k];
            for u in [w[(k + 1) % 3], w[(k + 2) % 3]] {
                match seen.get(&(v, u)) {
                    Some(&other) => {
                        let (a, b) = (find(&mut parent, corner), find(&mut parent, other));
                        if a != b {
                            parent[a.max(b) as usize] = a.min(b);
                        }
                    }
                    None => {
                        seen.insert((v, u), corner);
                    }
                }
            }
        }
    }
    // Corners grouped by welded vertex, then by fan (root).
    let mut by_vertex: Vec<(u32, u32, u32)> = (0..3 * n as u32)
        .map(|c| {
            let (t, k) = (c as usize / 3, c as usize % 3);
            (out_w[t][k], find(&mut parent, c), c)
        })
        .collect();
    by_vertex.sort_unstable();
    let mut made = 0usize;
    let mut next_w = nw as u32;
    let mut i = 0;
    while i < by_vertex.len() {
        let v = by_vertex[i].0;
        let mut j = i;
        while j < by_vertex.len() && by_vertex[j].0 == v {
            j += 1;
        }
        let corners = &by_vertex[i..j];
        // The fan of the lowest corner keeps the vertex.
        let keep = corners
            .iter()
            .map(|c| c.2)
            .min()
            .map(|c| find(&mut parent, c));
        let mut fans: Vec<u32> = corners.iter().map(|c| c.1).collect();
        fans.dedup();
        if fans.len() > 1 {
            for &fan in fans.iter().filter(|&&f| Some(f) != keep) {
                let members: Vec<u32> =
                    corners.iter().filter(|c| c.1 == fan).map(|c| c.2).collect();
                let p = {
                    let (t, k) = (members[0] as usize / 3, members[0] as usize % 3);
                    out.positions[out.indices[t][k] as usize]
                };
                let mut centroid = DVec3::ZERO;
                for &c in &members {
                    let (t, k) = (c as usize / 3, c as usize % 3);
                    for o in [(k + 1) % 3, (k + 2) % 3] {
                        centroid += out.positions[out.indices[t][o] as usize];
                    }
                }
                centroid /= (2 * members.len()) as f64;
                let dir = (centroid - p).normalize_or_zero();
                let q = p + dir * distance;
                let w = next_w;
                next_w += 1;
                // One copy per distinct output vertex of the fan (UV seams keep theirs).
                let mut copies: Vec<(u32, u32)> = Vec::new();
                for &c in &members {
                    let (t, k) = (c as usize / 3, c as usize % 3);
                    let old = out.indices[t][k];
                    let new = match copies.iter().find(|x| x.0 == old) {
                        Some(x) => x.1,
                        None => {
                            let new = out.positions.len() as u32;
                            out.positions.push(q);
                            if let Some(nm) = out.normals.as_mut() {
                                let v = nm[old as usize];
                                nm.push(v);
                            }
                            if let Some(uv) = out.uvs.as_mut() {
                                let v = uv[old as usize];
                                uv.push(v);
                            }
                            copies.push((old, new));
                            made += 1;
                            new
                        }
                    };
                    out.indices[t][k] = new;
                    out_w[t][k] = w;
                }
            }
        }
        i = j;
    }
    made
}
