//! Caps: the parts of cell faces inside the solid, one per face and mesh component,
//! computed once and given to both cells of the face.
//!
//! A cap's boundary is made of the cut segments (reversed: the front cell's surface runs
//! along them the other way) and of the pieces of the face boundary that lie inside the
//! solid. Along a complex edge the winding number changes by ±1 at each crossing of the
//! mesh; with no crossing it is the winding number of the edge's ends, found by walking
//! complex edges to the bounding box (which is outside) and counting crossings on the way.

use super::cut::{Cut, FxMap};
use super::triangulate::triangulate;
use super::FractureError;
use crate::mesh::plane_axes;
use glam::{DVec2, DVec3};
use std::collections::BTreeSet;

/// A cap: triangles over pool vertices, oriented by the front cell's outward normal.
#[derive(Clone, Debug)]
pub(crate) struct Cap {
    pub face: u32,
    pub comp: u32,
    pub tris: Vec<[u32; 3]>,
    /// The front cell's outward normal, world frame.
    pub normal: DVec3,
}

/// What the cap stage produced.
pub(crate) struct Caps {
    pub caps: Vec<Cap>,
    /// `(cell, comp)` pairs that no triangle touches but lie wholly inside the solid.
    pub full_cells: Vec<(u32, u32)>,
    pub fallbacks: usize,
    pub failures: usize,
}

impl Cut<'_> {
    /// Winding number of component `comp` at complex vertex `v`.
    fn winding_at(&self, mut v: u32, comp: u32) -> i32 {
        let mut w = 0;
        while let Some((e, next)) = self.cx.to_box[v as usize] {
            if let Some(list) = self.crossings.get(&e) {
                let edge = &self.cx.edges[e as usize];
                // Walking from `next` (box side) to `v`.
                let dir = if edge.a == next { 1 } else { -1 };
                w += list.iter().filter(|c| c.comp == comp).map(|c| i32::from(c.delta) * dir).sum::<i32>();
            }
            v = next;
        }
        w
    }

    /// Builds every cap the fragments need.
    pub(crate) fn build_caps(&mut self) -> Result<Caps, FractureError> {
        let mut touched: BTreeSet<(u32, u32)> = BTreeSet::new();
        for t in &self.surf {
            touched.insert((t.cell, t.comp));
        }
        let mut needed: BTreeSet<(u32, u32)> = BTreeSet::new();
        for &(c, k) in &touched {
            for &f in &self.cx.cells[c as usize].faces {
                needed.insert((f, k));
            }
        }
        // Cells no triangle of a component reaches but that lie inside it.
        let mut lo = vec![[f64::INFINITY; 3]; self.comps];
        let mut hi = vec![[f64::NEG_INFINITY; 3]; self.comps];
        for (t, tri) in self.topo.triangles.iter().enumerate() {
            let k = self.comp_of_tri[t] as usize;
            for &v in tri {
                let g = self.grid[v as usize];
                for i in 0..3 {
                    lo[k][i] = lo[k][i].min(g[i] as f64);
                    hi[k][i] = hi[k][i].max(g[i] as f64);
                }
            }
        }
        let mut full_cells = Vec::new();
        for k in 0..self.comps {
            for (c, cell) in self.cx.cells.iter().enumerate() {
                if !cell.bounded || touched.contains(&(c as u32, k as u32)) {
                    continue;
                }
                let overlaps = (0..3).all(|i| cell.lo[i] <= hi[k][i] && cell.hi[i] >= lo[k][i]);
                if !overlaps {
                    continue;
                }
                let Some(&v) = cell.vertices.first() else { continue };
                if self.winding_at(v, k as u32) > 0 {
                    full_cells.push((c as u32, k as u32));
                    for &f in &cell.faces {
                        needed.insert((f, k as u32));
                    }
                }
            }
        }
        let mut caps = Vec::with_capacity(needed.len());
        let (mut fallbacks, mut failures) = (0, 0);
        let segs = std::mem::take(&mut self.segs);
        for (f, k) in needed {
            match self.cap(f, k, segs.get(&f).map_or(&[][..], |v| &v[..]))? {
                CapOutcome::Cap(cap, fell_back) => {
                    fallbacks += usize::from(fell_back);
                    caps.push(cap);
                }
                CapOutcome::Empty => {}
                CapOutcome::Inconsistent => failures += 1,
            }
        }
        self.segs = segs;
        Ok(Caps { caps, full_cells, fallbacks, failures })
    }

    fn cap(&mut self, f: u32, comp: u32, segs: &[super::cut::Seg]) -> Result<CapOutcome, FractureError> {
        let face = self.cx.faces[f as usize].clone();
        let mut directed: Vec<(u32, u32)> = Vec::new();
        for s in segs.iter().filter(|s| s.comp == comp) {
            directed.push((s.to, s.from));
        }
        let n = face.cycle.len();
        for i in 0..n {
            let (u, v, e) = (face.cycle[i], face.cycle[(i + 1) % n], face.edges[i]);
            let edge = &self.cx.edges[e as usize];
            let dir: i32 = if edge.a == u { 1 } else { -1 };
            let pu = self.corner_vertex(u);
            let pv = self.corner_vertex(v);
            let (a, b) = (self.pool.pos[pu as usize], self.pool.pos[pv as usize]);
            let mut on: Vec<(f64, u32, i32)> = self
                .crossings
                .get(&e)
                .map(|list| {
                    list.iter()
                        .filter(|c| c.comp == comp)
                        .map(|c| {
                            let t = (self.pool.pos[c.pool as usize] - a).dot(b - a);
                            (t, c.pool, i32::from(c.delta) * dir)
                        })
                        .collect()
                })
                .unwrap_or_default();
            let mut w = if on.is_empty() {
                self.winding_at(u, comp)
            } else {
                on.sort_by(|x, y| x.0.total_cmp(&y.0));
                let mut s = 0;
                let mut min = 0;
                for &(_, _, d) in &on {
                    s += d;
                    min = min.min(s);
                }
                -min
            };
            let mut prev = pu;
            for &(_, p, d) in &on {
                if w > 0 {
                    directed.push((prev, p));
                }
                w += d;
                prev = p;
            }
            if w > 0 {
                directed.push((prev, pv));
            }
        }
        if directed.is_empty() {
            return Ok(CapOutcome::Empty);
        }
        let Some(loops) = chain_loops(&directed) else { return Ok(CapOutcome::Inconsistent) };
        // Project on the front's outward plane.
        let plane = &self.cx.planes[face.plane as usize];
        let nf = plane.normal_f64();
        let mut normal = self.placement.direction_to_world(DVec3::new(nf[0], nf[1], nf[2])).normalize();
        if face.front_flip {
            normal = -normal;
        }
        let (ax, ay) = plane_axes(normal);
        let mut verts: Vec<u32> = Vec::new();
        let mut local: FxMap<u32, u32> = FxMap::default();
        let mut idx_loops = Vec::with_capacity(loops.len());
        for lp in &loops {
            let mut il = Vec::with_capacity(lp.len());
            for &p in lp {
                let i = *local.entry(p).or_insert_with(|| {
                    verts.push(p);
                    (verts.len() - 1) as u32
                });
                il.push(i);
            }
            idx_loops.push(il);
        }
        let origin = verts.iter().map(|&p| self.pool.pos[p as usize]).sum::<DVec3>() / verts.len() as f64;
        let pts: Vec<DVec2> = verts
            .iter()
            .map(|&p| {
                let d = self.pool.pos[p as usize] - origin;
                DVec2::new(d.dot(ax), d.dot(ay))
            })
            .collect();
        let mut tris = Vec::new();
        let fell_back = triangulate(&pts, &idx_loops, &mut tris);
        let tris = tris.into_iter().map(|t| t.map(|i| verts[i as usize])).collect();
        Ok(CapOutcome::Cap(Cap { face: f, comp, tris, normal }, fell_back))
    }
}

enum CapOutcome {
    Cap(Cap, bool),
    Empty,
    Inconsistent,
}

/// Splits a balanced set of directed edges into closed loops. `None` when some vertex has
/// more edges out than in (the boundary is not a cycle).
fn chain_loops(edges: &[(u32, u32)]) -> Option<Vec<Vec<u32>>> {
    let mut out: FxMap<u32, Vec<usize>> = FxMap::default();
    let mut balance: FxMap<u32, i32> = FxMap::default();
    for (i, &(a, b)) in edges.iter().enumerate() {
        out.entry(a).or_default().push(i);
        *balance.entry(a).or_default() += 1;
        *balance.entry(b).or_default() -= 1;
    }
    if balance.values().any(|&b| b != 0) {
        return None;
    }
    let mut used = vec![false; edges.len()];
    let mut loops = Vec::new();
    for start in 0..edges.len() {
        if used[start] {
            continue;
        }
        let mut lp = Vec::new();
        let mut e = start;
        loop {
            used[e] = true;
            lp.push(edges[e].0);
            let next = edges[e].1;
            let cand = out.get(&next)?.iter().copied().find(|&i| !used[i]);
            match cand {
                Some(i) => e = i,
                None => break,
            }
        }
        if lp.len() >= 3 {
            loops.push(lp);
        } else if lp.len() == 2 {
            // A back-and-forth pair encloses nothing.
            continue;
        }
    }
    Some(loops)
}
