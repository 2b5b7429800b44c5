//! Caps: the parts of cell faces inside the solid, one per face and mesh component,
//! computed once and given to both cells of the face.
//!
//! A cap's boundary is made of the cut segments (reversed: the front cell's surface runs
//! along them the other way) and of the pieces of the face boundary that lie inside the
//! solid. Along a complex edge the winding number changes by ±1 at each crossing of the
//! mesh; with no crossing it is the winding number of the edge's ends, found by walking
//! complex edges to the bounding box (which is outside) and counting crossings on the way.

use super::cut::{Crossing, Cut, FxMap, Seg};
use super::triangulate::{triangulate_with, EarScratch};
use super::FractureError;
use crate::mesh::plane_axes;
use glam::{DVec2, DVec3};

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

/// Items grouped by a dense key: a stable counting sort, so each key keeps insertion order.
struct Grouped<T> {
    start: Vec<u32>,
    items: Vec<T>,
}

impl<T: Copy> Grouped<T> {
    fn new(keys: usize, list: &[(u32, T)]) -> Self {
        let mut start = vec![0u32; keys + 1];
        for &(k, _) in list {
            start[k as usize + 1] += 1;
        }
        for k in 0..keys {
            start[k + 1] += start[k];
        }
        let mut items = Vec::with_capacity(list.len());
        if let Some(&(_, first)) = list.first() {
            items.resize(list.len(), first);
            let mut fill = start.clone();
            for &(k, x) in list {
                items[fill[k as usize] as usize] = x;
                fill[k as usize] += 1;
            }
        }
        Grouped { start, items }
    }

    fn get(&self, k: u32) -> &[T] {
        &self.items[self.start[k as usize] as usize..self.start[k as usize + 1] as usize]
    }
}

/// The cut's segments and crossings, grouped by face and by complex edge (read by every
/// cap).
struct CapData {
    segs: Grouped<Seg>,
    crossings: Grouped<Crossing>,
}

/// The cap stage's buffers, kept by the [`Fracturer`](super::Fracturer) between calls
/// (a context's stamp array has an entry per pool vertex: made afresh each call it would
/// cost more than the caps of a small cut).
#[derive(Default)]
pub(crate) struct CapScratch {
    main: CapCtx,
    /// One per thread of the crew, for the parallel cut.
    spare: Vec<std::sync::Mutex<CapCtx>>,
}

/// Buffers and caches of one thread's caps. Everything but the stamps is cleared before
/// use; the winding numbers at the start of every fracture ([`CapCtx::begin`]).
#[derive(Default)]
struct CapCtx {
    /// Winding number of `(comp, complex vertex)`, filled on demand.
    winding: FxMap<(u32, u32), i32>,
    path: Vec<(u32, i32)>,
    directed: Vec<(u32, u32)>,
    on: Vec<(f64, u32, i32)>,
    /// `[stamp, local index]` per pool vertex: a cap's vertices numbered by first use
    /// (one stamp per cap; the pool grows while caps are made, so this does too).
    local: Vec<[u32; 2]>,
    serial: u32,
    verts: Vec<u32>,
    pts: Vec<DVec2>,
    /// A cap's loops in local indices (the first ones; their storage is kept).
    idx_loops: Vec<Vec<u32>>,
    chain: ChainScratch,
    /// The ear clipping's buffers.
    ear: EarScratch,
}

impl CapCtx {
    /// Ready for a new fracture: the winding numbers are the last one's.
    fn begin(&mut self) -> &mut Self {
        self.winding.clear();
        self
    }
}

impl Cut<'_> {
    /// Winding number of component `comp` at complex vertex `v`: the crossings met walking
    /// complex edges from the bounding box (outside, 0) to `v`. Memoised for every vertex
    /// on the way, since the walks of neighbouring vertices share their ends.
    fn winding_at(&self, data: &CapData, ctx: &mut CapCtx, mut v: u32, comp: u32) -> i32 {
        ctx.path.clear();
        let mut w = 0;
        while let Some((e, next)) = self.cx.to_box[v as usize] {
            if let Some(&known) = ctx.winding.get(&(comp, v)) {
                w = known;
                break;
            }
            let edge = &self.cx.edges[e as usize];
            // Walking from `next` (box side) to `v`.
            let dir = if edge.a == next { 1 } else { -1 };
            let step = data
                .crossings
                .get(e)
                .iter()
                .filter(|c| c.comp == comp)
                .map(|c| i32::from(c.delta) * dir)
                .sum::<i32>();
            ctx.path.push((v, step));
            v = next;
        }
        for &(u, step) in ctx.path.iter().rev() {
            w += step;
            ctx.winding.insert((comp, u), w);
        }
        w
    }

    /// Builds every cap the fragments need. `touched`: the `(cell, comp)` pairs with a
    /// surface triangle, ascending.
    // Out of line (one call per piece / per fracture): no cost, and profiles see it.
    #[inline(never)]
    pub(crate) fn build_caps(
        &mut self,
        touched: &[(u32, u32)],
        scratch: &mut CapScratch,
    ) -> Result<Caps, FractureError> {
        let data = CapData {
            segs: Grouped::new(self.cx.faces.len(), &self.segs),
            crossings: Grouped::new(self.cx.edges.len(), &self.crossings),
        };
        let ctx = scratch.main.begin();
        // (face, comp) pairs, sorted and deduplicated below.
        let mut needed: Vec<(u32, u32)> = Vec::with_capacity(
            touched
                .iter()
                .map(|&(c, _)| self.cx.cells[c as usize].faces.len())
                .sum(),
        );
        for &(c, k) in touched {
            for &f in &self.cx.cells[c as usize].faces {
                needed.push((f, k));
            }
        }
        // Cells no triangle of a component reaches but that lie inside it.
        let mut lo = vec![[f64::INFINITY; 3]; self.comps];
        let mut hi = vec![[f64::NEG_INFINITY; 3]; self.comps];
        let mut extend = |k: usize, g: &[i64; 3]| {
            for i in 0..3 {
                lo[k][i] = lo[k][i].min(g[i] as f64);
                hi[k][i] = hi[k][i].max(g[i] as f64);
            }
        };
        if self.comps == 1 {
            // All welded vertices: an unused one can only widen this prefilter.
            self.grid.iter().for_each(|g| extend(0, g));
        } else {
            for (t, tri) in self.topo.triangles.iter().enumerate() {
                let k = self.comp_of_tri[t];
                if k == super::cut::DROPPED {
                    continue;
                }
                for &v in tri {
                    extend(k as usize, &self.grid[v as usize]);
                }
            }
        }
        let mut full_cells = Vec::new();
        for k in 0..self.comps {
            for (c, cell) in self.cx.cells.iter().enumerate() {
                if !cell.bounded || touched.binary_search(&(c as u32, k as u32)).is_ok() {
                    continue;
                }
                let overlaps = (0..3).all(|i| cell.lo[i] <= hi[k][i] && cell.hi[i] >= lo[k][i]);
                if !overlaps {
                    continue;
                }
                let Some(&v) = cell.vertices.first() else {
                    continue;
                };
                if self.winding_at(&data, ctx, v, k as u32) > 0 {
                    full_cells.push((c as u32, k as u32));
                    for &f in &cell.faces {
                        needed.push((f, k as u32));
                    }
                }
            }
        }
        needed.sort_unstable();
        needed.dedup();
        // The face corners, made pool vertices here in the order the caps would meet them
        // (so the numbering does not depend on how the caps are shared out); a cap then
        // only reads the pool.
        for &(f, _) in &needed {
            for &u in &self.cx.faces[f as usize].cycle {
                self.corner_vertex(u);
            }
        }
        let this = &*self;
        let shared = this.caps_shared(&data, &needed, scratch);
        let outcomes = match shared {
            Some(outcomes) => outcomes?,
            None => {
                let ctx = &mut scratch.main;
                let mut outcomes = Vec::with_capacity(needed.len());
                for &(f, k) in &needed {
                    outcomes.push(this.cap(&data, ctx, f, k)?);
                }
                outcomes
            }
        };
        let mut caps = Vec::with_capacity(needed.len());
        let (mut fallbacks, mut failures) = (0, 0);
        for outcome in outcomes {
            match outcome {
                CapOutcome::Cap(cap, fell_back) => {
                    fallbacks += usize::from(fell_back);
                    caps.push(cap);
                }
                CapOutcome::Empty => {}
                CapOutcome::Inconsistent => failures += 1,
            }
        }
        Ok(Caps {
            caps,
            full_cells,
            fallbacks,
            failures,
        })
    }

    /// The caps of `needed`, in order, computed in runs shared with the crew (one context
    /// per thread of the crew, taken by the runs that thread executes, so its stamp array
    /// stays warm in that thread's cache); `None` when the cut is not parallel or too
    /// small to share.
    fn caps_shared(
        &self,
        data: &CapData,
        needed: &[(u32, u32)],
        scratch: &mut CapScratch,
    ) -> Option<Result<Vec<CapOutcome>, FractureError>> {
        let members = self.crew.members();
        if members < 2 {
            return None;
        }
        let runs = self.cap_runs(data, needed, members);
        if runs.len() < 2 {
            return None;
        }
        let spare = &mut scratch.spare;
        spare.resize_with(members, Default::default);
        for c in spare.iter_mut() {
            c.get_mut().unwrap_or_else(|e| e.into_inner()).begin();
        }
        let spare = &*spare;
        let done: Vec<Result<Vec<CapOutcome>, FractureError>> =
            self.crew.map(runs, |member, run| {
                let mut ctx = spare[member].lock().unwrap_or_else(|e| e.into_inner());
                let mut out = Vec::with_capacity(run.len());
                for &(f, k) in &needed[run] {
                    out.push(self.cap(data, &mut ctx, f, k)?);
                }
                Ok(out)
            });
        let mut outcomes = Vec::with_capacity(needed.len());
        for run in done {
            match run {
                Ok(run) => outcomes.extend(run),
                Err(e) => return Some(Err(e)),
            }
        }
        Some(Ok(outcomes))
    }

    /// Contiguous runs of `needed` of about equal work (a face's cut segments and
    /// corners), a few per thread of the crew's `members`; a single run when there is
    /// too little to share.
    fn cap_runs(
        &self,
        data: &CapData,
        needed: &[(u32, u32)],
        members: usize,
    ) -> Vec<std::ops::Range<usize>> {
        /// Least work worth a second thread, in loop edges (some tens of microseconds).
        const MIN_WORK: u64 = 200;
        let work: Vec<u64> = needed
            .iter()
            .map(|&(f, _)| {
                (data.segs.get(f).len() + self.cx.faces[f as usize].cycle.len()) as u64 + 8
            })
            .collect();
        let total: u64 = work.iter().sum();
        if needed.len() < 2 || total < MIN_WORK {
            return std::iter::once(0..needed.len()).collect();
        }
        super::cut::balanced_runs(&work, members * super::cut::RUNS_PER_THREAD)
    }

    /// The cap of face `f` for component `comp` (its corners already in the pool).
    fn cap(
        &self,
        data: &CapData,
        ctx: &mut CapCtx,
        f: u32,
        comp: u32,
    ) -> Result<CapOutcome, FractureError> {
        let cx = self.cx;
        let face = &cx.faces[f as usize];
        let mut directed = std::mem::take(&mut ctx.directed);
        let mut on = std::mem::take(&mut ctx.on);
        directed.clear();
        for s in data.segs.get(f).iter().filter(|s| s.comp == comp) {
            directed.push((s.to, s.from));
        }
        let n = face.cycle.len();
        for i in 0..n {
            let (u, v, e) = (face.cycle[i], face.cycle[(i + 1) % n], face.edges[i]);
            let edge = &cx.edges[e as usize];
            let dir: i32 = if edge.a == u { 1 } else { -1 };
            let (pu, pv) = (self.corner_id(u)?, self.corner_id(v)?);
            let (a, b) = (self.pool.pos[pu as usize], self.pool.pos[pv as usize]);
            on.clear();
            on.extend(
                data.crossings
                    .get(e)
                    .iter()
                    .filter(|c| c.comp == comp)
                    .map(|c| {
                        let t = (self.pool.pos[c.pool as usize] - a).dot(b - a);
                        (t, c.pool, i32::from(c.delta) * dir)
                    }),
            );
            let mut w = if on.is_empty() {
                self.winding_at(data, ctx, u, comp)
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
        let loops = if directed.is_empty() {
            None
        } else {
            Some(chain_loops(&directed, &mut ctx.chain))
        };
        ctx.directed = directed;
        ctx.on = on;
        let Some(loops) = loops else {
            return Ok(CapOutcome::Empty);
        };
        let Some(n_loops) = loops else {
            return Ok(CapOutcome::Inconsistent);
        };
        let loops = &ctx.chain.loops[..n_loops];
        // Project on the front's outward plane.
        let plane = &cx.planes[face.plane as usize];
        let nf = plane.normal_f64();
        let mut normal = self
            .placement
            .direction_to_world(DVec3::new(nf[0], nf[1], nf[2]))
            .normalize();
        if face.front_flip {
            normal = -normal;
        }
        let (ax, ay) = plane_axes(normal);
        let n_edges = ctx.directed.len();
        let verts = &mut ctx.verts;
        verts.clear();
        let local = &mut ctx.local;
        if local.len() < self.pool.pos.len() {
            local.resize(self.pool.pos.len(), [0, 0]);
        }
        // Stamp 0 is never handed out: new entries are never valid.
        ctx.serial = ctx.serial.wrapping_add(1);
        if ctx.serial == 0 {
            local.fill([0, 0]);
            ctx.serial = 1;
        }
        let stamp = ctx.serial;
        if ctx.idx_loops.len() < loops.len() {
            ctx.idx_loops.resize_with(loops.len(), Vec::new);
        }
        for (lp, il) in loops.iter().zip(ctx.idx_loops.iter_mut()) {
            il.clear();
            for &p in lp {
                let [seen, i] = local[p as usize];
                let i = if seen == stamp {
                    i
                } else {
                    let i = verts.len() as u32;
                    local[p as usize] = [stamp, i];
                    verts.push(p);
                    i
                };
                il.push(i);
            }
        }
        let idx_loops = &ctx.idx_loops[..loops.len()];
        let origin = verts
            .iter()
            .map(|&p| self.pool.pos[p as usize])
            .sum::<DVec3>()
            / verts.len() as f64;
        let pts = &mut ctx.pts;
        pts.clear();
        pts.extend(verts.iter().map(|&p| {
            let d = self.pool.pos[p as usize] - origin;
            DVec2::new(d.dot(ax), d.dot(ay))
        }));
        // A polygon of n corners has n − 2 triangles, each hole bridged two more.
        let mut tris = Vec::with_capacity(n_edges + 2 * idx_loops.len());
        let fell_back = triangulate_with(pts, idx_loops, &mut tris, &mut ctx.ear);
        for t in &mut tris {
            *t = t.map(|i| verts[i as usize]);
        }
        Ok(CapOutcome::Cap(
            Cap {
                face: f,
                comp,
                tris,
                normal,
            },
            fell_back,
        ))
    }
}

enum CapOutcome {
    Cap(Cap, bool),
    Empty,
    Inconsistent,
}

/// Edges up to which [`chain_loops`] scans for the next edge rather than sorting.
const SMALL_CHAIN: usize = 24;

/// [`chain_loops`] for a few edges: the same loops, each next edge found by a scan. A
/// walk can only stop at its start when the edges are balanced (each vertex reached has
/// an unused edge out), and every walk stopping there makes them balanced, so that is
/// the test.
fn chain_small(edges: &[(u32, u32)], sc: &mut ChainScratch) -> Option<usize> {
    let n = edges.len();
    walk_loops(
        edges,
        &mut sc.used,
        &mut sc.loops,
        |used, step| match step {
            Step::Start(_) => None,
            Step::From(v) => (0..n).find(|&i| !used[i] && edges[i].0 == v),
        },
    )
}

/// What [`walk_loops`] asks of its next-edge rule.
enum Step {
    /// Edge `e` starts a loop (the lowest unused edge); the rule's answer is not used.
    Start(usize),
    /// The lowest unused edge out of this vertex, if any.
    From(u32),
}

/// The loops of `edges` into `loops`, each from the lowest unused edge, each step along
/// the edge `next` gives (see [`Step`]); `None` when a walk stops anywhere but at its start.
fn walk_loops(
    edges: &[(u32, u32)],
    used: &mut Vec<bool>,
    loops: &mut Vec<Vec<u32>>,
    mut next: impl FnMut(&[bool], Step) -> Option<usize>,
) -> Option<usize> {
    let n = edges.len();
    used.clear();
    used.resize(n, false);
    let mut count = 0;
    for start in 0..n {
        if used[start] {
            continue;
        }
        next(used, Step::Start(start));
        if loops.len() == count {
            loops.push(Vec::new());
        }
        let lp = &mut loops[count];
        lp.clear();
        let mut e = start;
        loop {
            used[e] = true;
            lp.push(edges[e].0);
            let to = edges[e].1;
            match next(used, Step::From(to)) {
                Some(i) => e = i,
                None if to == edges[start].0 => break,
                None => return None,
            }
        }
        // A back-and-forth pair encloses nothing.
        if lp.len() >= 3 {
            count += 1;
        }
    }
    Some(count)
}

/// Buffers of [`chain_loops`], kept between caps.
#[derive(Default)]
struct ChainScratch {
    by_from: Vec<u64>,
    to: Vec<u32>,
    cursor: Vec<u32>,
    used: Vec<bool>,
    /// The loops found: the first ones (their storage is kept).
    loops: Vec<Vec<u32>>,
}

/// Splits a balanced set of directed edges into closed loops, left in the first entries
/// of `sc.loops`; returns how many. `None` when some vertex has more edges out than in
/// (the boundary is not a cycle).
///
/// Each step takes the lowest-numbered unused edge out of the current vertex. Edges are
/// found through a list sorted by `(origin, number)`; since loops start at the lowest
/// unused edge and every step takes the lowest unused edge of its origin, each origin's
/// edges are used in that order, so a cursor per origin finds the next one.
fn chain_loops(edges: &[(u32, u32)], sc: &mut ChainScratch) -> Option<usize> {
    if edges.len() <= SMALL_CHAIN {
        chain_small(edges, sc)
    } else {
        chain_sorted(edges, sc)
    }
}

/// [`chain_loops`] through the sorted list of edges by origin.
fn chain_sorted(edges: &[(u32, u32)], sc: &mut ChainScratch) -> Option<usize> {
    let n = edges.len();
    let ChainScratch {
        by_from,
        to,
        cursor,
        used,
        loops,
    } = sc;
    by_from.clear();
    by_from.extend(
        edges
            .iter()
            .enumerate()
            .map(|(i, e)| (u64::from(e.0) << 32) | i as u64),
    );
    by_from.sort_unstable();
    let by_from = &by_from[..];
    let origin = |k: u64| (k >> 32) as u32;
    // Balanced: the origins and the ends are the same multiset.
    to.clear();
    to.extend(edges.iter().map(|e| e.1));
    to.sort_unstable();
    if by_from.iter().map(|&k| origin(k)).ne(to.iter().copied()) {
        return None;
    }
    // `cursor[r]`, for `r` the first position of an origin's run: its first unused edge.
    cursor.clear();
    cursor.extend(0..n as u32);
    let run_of = |v: u32| by_from.partition_point(|&k| origin(k) < v);
    walk_loops(edges, used, loops, |_, step| match step {
        // The lowest unused edge: first unused of its origin's run.
        Step::Start(e) => {
            cursor[run_of(edges[e].0)] += 1;
            None
        }
        Step::From(v) => {
            let r = run_of(v);
            let c = *cursor.get(r)?;
            match by_from.get(c as usize) {
                Some(&k) if origin(k) == v => {
                    cursor[r] = c + 1;
                    Some((k & 0xffff_ffff) as usize)
                }
                _ => None,
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::{chain_small, chain_sorted, ChainScratch};

    proptest::proptest! {
        /// Closed walks over a few vertices (with back-and-forth pairs and repeated
        /// vertices), shuffled, with or without one stray edge: the scan finds the same
        /// loops as the sorted list, or refuses the same unbalanced sets.
        #[test]
        fn small_chains_match_sorted_chains(
            walks in proptest::collection::vec(proptest::collection::vec(0u32..12, 2..24), 1..4),
            stray in proptest::option::of((0u32..12, 0u32..12)),
            keys in proptest::collection::vec(0u32..1000, 80),
        ) {
            let mut edges: Vec<(u32, u32)> = Vec::new();
            for w in &walks {
                for k in 0..w.len() {
                    edges.push((w[k], w[(k + 1) % w.len()]));
                }
            }
            edges.extend(stray);
            let mut order: Vec<usize> = (0..edges.len()).collect();
            order.sort_by_key(|&i| keys[i % keys.len()] ^ i as u32);
            let edges: Vec<(u32, u32)> = order.iter().map(|&i| edges[i]).collect();
            let (mut a, mut b) = (ChainScratch::default(), ChainScratch::default());
            let (na, nb) = (chain_small(&edges, &mut a), chain_sorted(&edges, &mut b));
            proptest::prop_assert_eq!(na, nb);
            if let Some(n) = na {
                proptest::prop_assert_eq!(&a.loops[..n], &b.loops[..n]);
            }
        }
    }
}
