//! One fracture: classify vertices by cell, copy whole triangles, clip the crossing ones.
//!
//! A clipped triangle is a convex polygon whose vertices are symbolic: a corner, a mesh
//! edge × plane, or the triangle × two planes (a point on a cell edge). Signs of these
//! points against further planes come from [`crate::math::exact`]; positions are computed
//! once per symbolic key in the [`Pool`] so every fragment that uses a point gets the same
//! bits.

use super::complex::{Complex, GRID};
use super::crew::Crew;
use super::FractureError;
use super::FractureOptions;
use crate::math::exact::{
    f3, sign_det_pq1, sign_edge_point_approx, sign_edge_point_f, sign_tri_point_f, sign_vertex,
    tri_point_barycentric_f, Coord, IPlane,
};
use crate::mesh::{Mesh, Topology};
use crate::placement::Placement;
use glam::DVec3;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A small, fixed (so deterministic) hasher for integer keys.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u8(&mut self, i: u8) {
        self.write_u64(u64::from(i));
    }
    fn write_u32(&mut self, i: u32) {
        self.write_u64(u64::from(i));
    }
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
    fn write_isize(&mut self, i: isize) {
        self.write_u64(i as u64);
    }
    fn write_i32(&mut self, i: i32) {
        self.write_u64(i as u64);
    }
    fn write_i64(&mut self, i: i64) {
        self.write_u64(i as u64);
    }
    fn write_u16(&mut self, i: u16) {
        self.write_u64(u64::from(i));
    }
}

pub(crate) type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// The symbolic origin of a new vertex (a welded mesh vertex `w` is pool vertex `w`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Key {
    /// Welded mesh edge `(a < b)` × plane.
    Edge(u32, u32, u32),
    /// Triangle (its welded corners, ascending) × complex edge. Keyed by the corners
    /// rather than the triangle, so coincident triangles (a face and its reverse, as in
    /// double-sided walls) share the point bit for bit.
    Tri([u32; 3], u32),
}

/// Canonical vertices and their world positions.
#[derive(Default)]
pub(crate) struct Pool {
    /// New vertices, after the welded ones.
    map: FxMap<Key, u32>,
    /// Positions of vertices `base..`: the cut's own pool holds the welded vertices too
    /// (`base` 0); a worker's pool (parallel cut) only its new ones, numbered from the
    /// welded count as if they followed them.
    pub pos: Vec<DVec3>,
    base: usize,
    /// A worker's pool: records `keys`.
    worker: bool,
    /// A worker's new vertices' keys, in order of creation (for the merge).
    keys: Vec<Key>,
}

impl Pool {
    /// A pool whose first vertices are the welded mesh vertices: welded vertex `w` is pool
    /// vertex `w`, so whole triangles need no lookup. Reuses the storage of `map` and `pos`.
    fn with_vertices(welded: &[DVec3], mut map: FxMap<Key, u32>, mut pos: Vec<DVec3>) -> Self {
        let n = welded.len();
        map.clear();
        map.reserve(n / 8);
        pos.clear();
        pos.reserve(n + n / 4);
        pos.extend_from_slice(welded);
        Pool {
            map,
            pos,
            base: 0,
            worker: false,
            keys: Vec::new(),
        }
    }

    /// An empty worker pool whose vertices are numbered from `base` (the welded count).
    fn worker(base: usize, mut reuse: Pool) -> Self {
        reuse.map.clear();
        reuse.pos.clear();
        reuse.keys.clear();
        reuse.base = base;
        reuse.worker = true;
        reuse
    }

    /// The position of vertex `id`; `welded` is the welded vertices' (which a worker
    /// pool does not hold).
    #[inline(always)]
    fn position(&self, id: u32, welded: &[DVec3]) -> DVec3 {
        let i = id as usize;
        if i < self.base {
            welded[i]
        } else {
            self.pos[i - self.base]
        }
    }
    pub fn get(&self, key: Key) -> Option<u32> {
        self.map.get(&key).copied()
    }
    pub fn insert(&mut self, key: Key, pos: DVec3) -> u32 {
        let id = (self.base + self.pos.len()) as u32;
        self.map.insert(key, id);
        self.pos.push(pos);
        if self.worker {
            self.keys.push(key);
        }
        id
    }
}

/// Where a surface vertex takes its normal and UV from (indices into the input mesh):
/// a corner, a point of an edge, or a point inside the piece's source triangle (whose
/// corners the piece's [`SurfTri::source`] names, so they are not repeated here). The
/// weights are kept as the `f32` the attributes are interpolated in (rounded once, where
/// they are made), which keeps a clipped piece's three at 48 bytes.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Attr {
    Orig(u32),
    Lerp(u32, u32, f32),
    Bary([f32; 3]),
}

/// A piece of a clipped triangle of the original surface, inside one cell (triangles
/// wholly inside one cell are not listed: [`Cut::tri_cell`] holds their cell).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SurfTri {
    pub cell: u32,
    pub comp: u32,
    pub source: u32,
    pub v: [u32; 3],
    /// Index into [`Cut::surf_attrs`] (kept out of line so this stays small).
    pub attr: u32,
}

/// Lower bounds on the distances (grid units) from a located point to the planes of its
/// cell: `near` to every plane, `far` to every plane but the cell's `plane`-th (the
/// nearest). Zero when a plane is too close to tell in `f64`.
#[derive(Clone, Copy, Debug)]
struct Room {
    near: f64,
    far: f64,
    plane: usize,
}

impl Room {
    const NONE: Room = Room {
        near: 0.0,
        far: 0.0,
        plane: 0,
    };
}

/// Relative margins of the distance bounds in [`Cut::locate`]: distances are multiplied by
/// `GROW` and rooms by `SHRINK`, far more than the few ulps their `f64` evaluation errs by.
const GROW: f64 = 1.0 + 1e-9;
const SHRINK: f64 = 1.0 - 1e-9;

/// Runs of work per thread in the parallel cut's shared stages.
pub(crate) const RUNS_PER_THREAD: usize = 4;

/// Component of an input triangle left out of the cut (one of a reversed pair).
pub(crate) const DROPPED: u32 = u32::MAX;

/// [`Cut::tri_cell`] of a triangle left out: degenerate on the weld (a repeated corner).
pub(crate) const DEGENERATE: u32 = u32::MAX;

/// [`Cut::tri_cell`] of a triangle left out: one of a reversed pair ([`DROPPED`] component).
pub(crate) const LEFT_OUT: u32 = u32::MAX - 1;

/// [`Cut::tri_cell`] of a triangle whose corners lie in different cells (clipped).
pub(crate) const CLIPPED: u32 = u32::MAX - 2;

/// Triangles one cut handles: [`Cut::finish`] numbers whole triangles and clipped pieces
/// together in `u32`, telling them apart by the top bit.
pub(crate) const MAX_TRIANGLES: usize = 1 << 31;

/// The top bit of an entry of [`Cut::finish`]'s surface order: a whole input triangle (the
/// rest of the entry is its index) rather than a piece in [`Cut::surf`].
pub(crate) const WHOLE_BIT: u32 = 1 << 31;

/// A cut segment on a face, in the front cell's polygon direction.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Seg {
    pub from: u32,
    pub to: u32,
    pub comp: u32,
}

/// A mesh crossing of a complex edge.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Crossing {
    pub pool: u32,
    /// Change of winding number when walking the edge from `a` to `b` through this point.
    pub delta: i8,
    pub comp: u32,
}

/// A vertex of a clipped polygon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PV {
    Corner(u8),
    Edge { k: u8, plane: u32 },
    Tri { p: u32, q: u32 },
}

/// What a polygon edge lies on: a triangle edge, or a plane of the cell being clipped
/// (the plane, and its index in the cell's planes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sup {
    Edge(u8),
    Plane(u32, u32),
}

pub(crate) struct Cut<'a> {
    pub cx: &'a Complex,
    pub mesh: &'a Mesh,
    pub topo: &'a Topology,
    pub placement: &'a Placement,
    pub options: &'a FractureOptions,
    /// The threads the stages are shared with (the caller alone when not parallel).
    pub crew: &'a Crew<'a>,
    pub grid: Vec<Coord>,
    pub vertex_cell: Vec<u32>,
    /// Per welded vertex, from its location: a lower bound (grid units) on its distance to
    /// every plane of its cell but one, and the index of that one among the cell's planes.
    vertex_room: Vec<(f64, u32)>,
    pub comp_of_tri: &'a [u32],
    /// The mesh's triangles over the input vertices whose attributes they take: its own
    /// corners, or each vertex replaced by the first welded to it with the same attributes
    /// (so that fragments share one output vertex there).
    pub corners: &'a [[u32; 3]],
    pub comps: usize,
    pub pool: Pool,
    /// Per input triangle: its cell when all three corners lie in one (it lies wholly
    /// inside: cells are convex), else [`CLIPPED`], [`DEGENERATE`] or [`LEFT_OUT`].
    pub tri_cell: Vec<u32>,
    /// The [`CLIPPED`] triangles, ascending.
    clip_list: Vec<u32>,
    /// The pieces of the clipped triangles, in triangle order.
    pub surf: Vec<SurfTri>,
    /// Corner attributes of the clipped pieces in `surf`.
    pub surf_attrs: Vec<[Attr; 3]>,
    /// Cut segments by face, in order of creation.
    pub segs: Vec<(u32, Seg)>,
    /// Crossings by complex edge, in order of creation.
    pub crossings: Vec<(u32, Crossing)>,
    pub clipped: usize,
    pub whole: usize,
    pub degenerate: usize,
    pub reversed_dropped: usize,
    /// Every cell's planes (`cx.cells[c].planes[k]` at `cell_off[c] + k`) as `f64`
    /// `[n, d, err]`, oriented out of the cell, where `err` bounds the rounding error of
    /// `n·x + d` in `f64` at any mesh vertex: a value beyond `±err` has the exact sign.
    ///
    /// Each entry also holds, sixth, `|n|` rounded up by a margin (for bounding a plane's
    /// values over a ball).
    cell_f64: Vec<[f64; 6]>,
    /// Per entry of `cell_f64`: `1 / |n|`, rounded down by a margin, to turn plane values
    /// into distances that are never overestimated.
    cell_inv_norm: Vec<f64>,
    /// Per plane of the complex: the bound `err` of `cell_f64` (the same for both
    /// orientations), for values computed from `cx.planes_f64`.
    plane_err: Vec<f64>,
    cell_off: Vec<u32>,
    /// Taken out (a pointer move) while a triangle is clipped.
    scratch: Option<Box<ClipScratch>>,
    /// The parallel cut's worker sinks, kept for the next call.
    spare: Vec<Sink>,
    /// Per complex vertex: its pool vertex once a cap needs it, else `u32::MAX`.
    corner_ids: Vec<u32>,
    /// `SHARDFALL_PROFILE` is set: stage times go to stderr.
    pub profile: bool,
}

/// What cutting triangles produces: the new vertices, the surface pieces, the cut
/// segments and crossings, counters. The cut's own (taken out of [`Cut`] while triangles
/// are cut), or a worker's over one run of triangles in the parallel cut, merged into the
/// cut's afterwards in triangle order.
#[derive(Default)]
pub(crate) struct Sink {
    pool: Pool,
    surf: Vec<SurfTri>,
    surf_attrs: Vec<[Attr; 3]>,
    segs: Vec<(u32, Seg)>,
    crossings: Vec<(u32, Crossing)>,
    clipped: usize,
    scratch: Option<Box<ClipScratch>>,
}

impl Sink {
    /// Adds a piece of source triangle `source` in `cell` (of component `comp`) on pool
    /// vertices `v`, with its corners' attributes.
    #[inline(always)]
    fn piece(&mut self, (cell, comp, source): (u32, u32, u32), v: [u32; 3], attrs: [Attr; 3]) {
        self.surf.push(SurfTri {
            cell,
            comp,
            source,
            v,
            attr: self.surf_attrs.len() as u32,
        });
        self.surf_attrs.push(attrs);
    }

    /// Clears a (reused) sink for a worker whose new vertices are numbered from `base`.
    fn reset_worker(&mut self, base: usize) {
        self.pool = Pool::worker(base, std::mem::take(&mut self.pool));
        self.surf.clear();
        self.surf_attrs.clear();
        self.segs.clear();
        self.crossings.clear();
        self.clipped = 0;
    }
}

/// Storage a [`Fracturer`](super::Fracturer) keeps between calls, so that a fracture
/// does not regrow (and rehash) it from nothing: only capacity is kept, every buffer is
/// cleared before use.
#[derive(Default)]
pub(crate) struct Buffers {
    map: FxMap<Key, u32>,
    pos: Vec<DVec3>,
    tri_cell: Vec<u32>,
    clip_list: Vec<u32>,
    surf: Vec<SurfTri>,
    surf_attrs: Vec<[Attr; 3]>,
    segs: Vec<(u32, Seg)>,
    crossings: Vec<(u32, Crossing)>,
    scratch: Box<ClipScratch>,
    /// The parallel cut's worker sinks.
    spare: Vec<Sink>,
    corner_ids: Vec<u32>,
}

/// Buffers reused across triangles.
#[derive(Default)]
struct ClipScratch {
    pv: Vec<PV>,
    sup: Vec<Sup>,
    npv: Vec<PV>,
    nsup: Vec<Sup>,
    inside: Vec<bool>,
    ids: Vec<u32>,
    attrs: Vec<Attr>,
    points: Vec<DVec3>,
    queue: Vec<u32>,
    visited: Vec<u32>,
    ears: Vec<[usize; 3]>,
    ear_idx: Vec<usize>,
    vals: Vec<PlaneVals>,
    /// Per plane of the complex: `[stamp, index into vals]`, valid for the triangle whose
    /// stamp it holds.
    plane_slot: Vec<[u32; 2]>,
    serial: u32,
    tri_points: Vec<(u32, u32)>,
    edge_points: Vec<(u8, u32, u32, Attr)>,
}

/// A plane's exact values at a triangle's three corners, and the same as `f64` (by
/// [`crate::math::exact::to_f64`], converted once for every predicate that filters with them).
#[derive(Clone, Copy)]
struct PlaneVals {
    v: [i128; 3],
    f: [f64; 3],
}

/// Per-triangle scratch: plane values at the three corners.
struct TriCtx {
    t: u32,
    w: [u32; 3],
    x: [Coord; 3],
    /// `x` as `f64` (exact: grid coordinates are below 2^53).
    xf: [[f64; 3]; 3],
    /// A ball holding the three corners: centre (their mean in `f64`) and radius (the
    /// largest distance to a corner, rounded up by a margin).
    ball: [f64; 3],
    ball_r: f64,
    vals: Vec<PlaneVals>,
    /// `[stamp, index into vals]` per plane (see [`ClipScratch::plane_slot`]).
    plane_slot: Vec<[u32; 2]>,
    stamp: u32,
    /// Triangle × complex edge points this triangle has made, `(edge, pool id)` (each
    /// cell around the edge names the point by its own pair of the edge's planes, so
    /// the edge is the key).
    tri_points: Vec<(u32, u32)>,
    /// Triangle edge × plane points this triangle has used, `(edge, plane, pool id,
    /// attr)` (each is on the polygons of both cells the plane divides: the second finds
    /// it here rather than through the pool's map).
    edge_points: Vec<(u8, u32, u32, Attr)>,
}

impl TriCtx {
    /// The index in `vals` of `plane`'s values, computed on first use.
    #[inline(always)]
    fn slot(&mut self, cx: &Complex, plane: u32) -> usize {
        let [seen, i] = self.plane_slot[plane as usize];
        if seen == self.stamp {
            return i as usize;
        }
        self.add_vals(cx, plane)
    }

    #[inline(never)]
    fn add_vals(&mut self, cx: &Complex, plane: u32) -> usize {
        let pl = &cx.planes[plane as usize];
        let v = [
            pl.eval(&self.x[0]),
            pl.eval(&self.x[1]),
            pl.eval(&self.x[2]),
        ];
        let i = self.vals.len();
        self.plane_slot[plane as usize] = [self.stamp, i as u32];
        self.vals.push(PlaneVals { v, f: f3(&v) });
        i
    }

    /// Whether the triangle's ball is not wholly inside a row of [`Cut::cell_f64`] beyond
    /// its error bound: only such a plane can change the polygon (see [`Cut::clip_into`]).
    #[inline(always)]
    fn ball_reaches(&self, &[a, b, c, d, err, norm]: &[f64; 6]) -> bool {
        let [c0, c1, c2] = self.ball;
        let ball_inside = a * c0 + b * c1 + c * c2 + d + (norm * self.ball_r + 3.0 * err) < 0.0;
        !ball_inside
    }

    /// A row of [`Cut::cell_f64`] evaluated at the three corners in `f64`.
    #[inline(always)]
    fn corner_values(&self, &[a, b, c, d, _, _]: &[f64; 6]) -> [f64; 3] {
        self.xf.map(|x| a * x[0] + b * x[1] + c * x[2] + d)
    }

    fn vals(&mut self, cx: &Complex, plane: u32) -> PlaneVals {
        let i = self.slot(cx, plane);
        self.vals[i]
    }
}

impl<'a> Cut<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cx: &'a Complex,
        mesh: &'a Mesh,
        topo: &'a Topology,
        (comps, comp_of_tri, corners): (usize, &'a [u32], &'a [[u32; 3]]),
        grid: Vec<Coord>,
        placement: &'a Placement,
        options: &'a FractureOptions,
        crew: &'a Crew<'a>,
        buffers: &mut Buffers,
    ) -> Result<Self, FractureError> {
        // Largest mesh coordinate, for the filters' error bounds.
        let reach = grid
            .iter()
            .flatten()
            .map(|c| c.unsigned_abs())
            .max()
            .unwrap_or(0) as f64;
        // 16 ε of the largest term sum, per plane of the complex: twice the per-point bound
        // the exact fallback is otherwise guarded by (evaluation of four terms errs by
        // < 3 ε of it).
        let plane_err: Vec<f64> = cx
            .planes_f64
            .iter()
            .map(|&[a, b, c, d]| {
                ((a.abs() + b.abs() + c.abs()) * reach + d.abs()) * 16.0 * f64::EPSILON
            })
            .collect();
        let entries = cx.cells.iter().map(|c| c.planes.len()).sum();
        let mut cell_f64 = Vec::with_capacity(entries);
        let mut cell_inv_norm = Vec::with_capacity(entries);
        let mut cell_off = Vec::with_capacity(cx.cells.len());
        for cell in &cx.cells {
            cell_off.push(cell_f64.len() as u32);
            for cp in &cell.planes {
                let [a, b, c, d] = cx.planes_f64[cp.plane as usize];
                let s = if cp.flip { -1.0 } else { 1.0 };
                let err = plane_err[cp.plane as usize];
                let norm = (a * a + b * b + c * c).sqrt();
                cell_f64.push([s * a, s * b, s * c, s * d, err, norm * GROW]);
                cell_inv_norm.push(SHRINK / (a * a + b * b + c * c).sqrt());
            }
        }
        if topo.triangles.len() >= MAX_TRIANGLES {
            return Err(FractureError::TooLarge {
                triangles: topo.triangles.len(),
                limit: MAX_TRIANGLES,
            });
        }
        let Buffers {
            map,
            pos,
            tri_cell,
            clip_list,
            mut surf,
            mut surf_attrs,
            mut segs,
            mut crossings,
            scratch,
            spare,
            mut corner_ids,
        } = std::mem::take(buffers);
        corner_ids.clear();
        corner_ids.resize(cx.vertices.len(), u32::MAX);
        surf.clear();
        surf_attrs.clear();
        segs.clear();
        crossings.clear();
        Ok(Cut {
            cx,
            mesh,
            topo,
            placement,
            options,
            crew,
            grid,
            vertex_cell: Vec::new(),
            vertex_room: Vec::new(),
            comp_of_tri,
            corners,
            comps,
            pool: Pool::with_vertices(&topo.welded_positions, map, pos),
            tri_cell,
            clip_list,
            surf,
            surf_attrs,
            segs,
            crossings,
            clipped: 0,
            whole: 0,
            degenerate: 0,
            reversed_dropped: 0,
            cell_f64,
            cell_inv_norm,
            plane_err,
            cell_off,
            scratch: Some(scratch),
            spare,
            corner_ids,
            profile: std::env::var_os("SHARDFALL_PROFILE").is_some(),
        })
    }

    /// Hands the reusable storage back (at the end of a fracture).
    pub fn give_back(&mut self, buffers: &mut Buffers) {
        *buffers = Buffers {
            map: std::mem::take(&mut self.pool.map),
            pos: std::mem::take(&mut self.pool.pos),
            tri_cell: std::mem::take(&mut self.tri_cell),
            clip_list: std::mem::take(&mut self.clip_list),
            surf: std::mem::take(&mut self.surf),
            surf_attrs: std::mem::take(&mut self.surf_attrs),
            segs: std::mem::take(&mut self.segs),
            crossings: std::mem::take(&mut self.crossings),
            scratch: self.scratch.take().unwrap_or_default(),
            spare: std::mem::take(&mut self.spare),
            corner_ids: std::mem::take(&mut self.corner_ids),
        };
    }

    /// Classifies every welded vertex, then every triangle, then clips the triangles
    /// that cross cells.
    pub fn run(&mut self) -> Result<(), FractureError> {
        let t0 = std::time::Instant::now();
        self.locate_all()?;
        let t1 = std::time::Instant::now();
        self.classify();
        if self.profile {
            let ms = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f64() * 1e3;
            eprintln!(
                "  locate {:.3} classify {:.3}",
                ms(t0, t1),
                ms(t1, std::time::Instant::now())
            );
        }
        let mut out = Sink {
            pool: std::mem::take(&mut self.pool),
            surf: std::mem::take(&mut self.surf),
            surf_attrs: std::mem::take(&mut self.surf_attrs),
            segs: std::mem::take(&mut self.segs),
            crossings: std::mem::take(&mut self.crossings),
            clipped: 0,
            scratch: self.scratch.take(),
        };
        let result = self.run_into(&mut out);
        self.pool = out.pool;
        self.surf = out.surf;
        self.surf_attrs = out.surf_attrs;
        self.segs = out.segs;
        self.crossings = out.crossings;
        self.clipped += out.clipped;
        self.scratch = out.scratch;
        result
    }

    /// Fills [`Cut::tri_cell`] and [`Cut::clip_list`] and counts the whole and degenerate
    /// triangles, in one pass (a few nanoseconds a triangle: sharing it out costs more
    /// than it saves at the sizes measured).
    fn classify(&mut self) {
        let mut tri_cell = std::mem::take(&mut self.tri_cell);
        let mut clip_list = std::mem::take(&mut self.clip_list);
        tri_cell.clear();
        tri_cell.resize(self.topo.triangles.len(), 0);
        clip_list.clear();
        let (whole, degenerate) = self.classify_into(&mut tri_cell, &mut clip_list);
        self.whole += whole;
        self.degenerate += degenerate;
        self.tri_cell = tri_cell;
        self.clip_list = clip_list;
    }

    /// Classifies every triangle into `out` (as long), pushing the clipped ones to
    /// `list`; returns the counts of whole and degenerate triangles.
    fn classify_into(&self, out: &mut [u32], list: &mut Vec<u32>) -> (usize, usize) {
        let (mut whole, mut degenerate) = (0, 0);
        for (t, (slot, &w)) in out.iter_mut().zip(&self.topo.triangles).enumerate() {
            *slot = if w[0] == w[1] || w[1] == w[2] || w[0] == w[2] {
                degenerate += 1;
                DEGENERATE
            } else if self.comp_of_tri[t] == DROPPED {
                LEFT_OUT
            } else {
                let cells = w.map(|v| self.vertex_cell[v as usize]);
                if cells[0] == cells[1] && cells[1] == cells[2] {
                    // Convex cells: a triangle with all corners in one cell lies inside it.
                    whole += 1;
                    cells[0]
                } else {
                    list.push(t as u32);
                    CLIPPED
                }
            };
        }
        (whole, degenerate)
    }

    /// Clips every listed triangle into `out`: in one run, or with
    /// [`FractureOptions::parallel`](super::FractureOptions::parallel) in contiguous
    /// runs of the list on rayon's threads, merged in order.
    fn run_into(&mut self, out: &mut Sink) -> Result<(), FractureError> {
        let runs = self.parallel_runs();
        if runs.len() > 1 {
            return self.run_parallel(out, &runs);
        }
        self.triangles(out, 0..self.clip_list.len())
    }

    /// Contiguous runs of the clip list: a first run of one thread's share, then a few
    /// runs per thread of equal length (clipped triangles cost about the same) for the
    /// rest; a single run when there are too few to share. The thread that shares the
    /// stage out takes the first run, which goes straight into the cut's own output; the
    /// others are merged into it afterwards, so a large first run leaves less to merge.
    fn parallel_runs(&self) -> Vec<std::ops::Range<usize>> {
        /// Fewest clipped triangles worth a second thread (a few hundred microseconds).
        const MIN_CLIPPED: usize = 160;
        let threads = self.crew.members();
        let n = self.clip_list.len();
        if threads < 2 || n < MIN_CLIPPED {
            return std::iter::once(0..n).collect();
        }
        let first = n / threads;
        let k = threads * RUNS_PER_THREAD;
        std::iter::once(0..first)
            .chain((0..k).map(|i| first + i * (n - first) / k..first + (i + 1) * (n - first) / k))
            .collect()
    }

    /// The parallel cut: the first run into `out`, the others into worker sinks, merged
    /// into `out` in run order. A worker's new vertices are numbered on their own; the
    /// merge gives each its id in `out` (an existing one for a key seen in an earlier
    /// run), which reproduces the sequential numbering by first appearance. Positions
    /// depend on the key alone, so they agree bit for bit.
    fn run_parallel(
        &mut self,
        out: &mut Sink,
        runs: &[std::ops::Range<usize>],
    ) -> Result<(), FractureError> {
        let base = self.topo.welded_positions.len();
        let mut workers = std::mem::take(&mut self.spare);
        workers.resize_with(runs.len() - 1, Sink::default);
        for w in &mut workers {
            w.reset_worker(base);
        }
        let this = &*self;
        let jobs: Vec<(&mut Sink, std::ops::Range<usize>)> = std::iter::once(&mut *out)
            .chain(workers.iter_mut())
            .zip(runs.iter().cloned())
            .collect();
        let results = self
            .crew
            .map(jobs, |_, (sink, run)| this.triangles(sink, run));
        // Every run's error (the first in run order) before anything is merged.
        results.into_iter().collect::<Result<Vec<()>, _>>()?;
        let mut remap =
            Vec::with_capacity(workers.iter().map(|w| w.pool.pos.len()).max().unwrap_or(0));
        for w in &mut workers {
            merge(out, w, base, &mut remap);
        }
        self.spare = workers;
        Ok(())
    }

    /// Clips the triangles of `run` (a range of the clip list) into `out`.
    fn triangles(&self, out: &mut Sink, run: std::ops::Range<usize>) -> Result<(), FractureError> {
        let topo = self.topo;
        for &t in &self.clip_list[run] {
            let w = topo.triangles[t as usize];
            let cells = w.map(|v| self.vertex_cell[v as usize]);
            self.clip_triangle(out, t, w, self.comp_of_tri[t as usize], cells)?;
        }
        Ok(())
    }

    /// The cell of every welded vertex into [`Cut::vertex_cell`]: in one run, or with
    /// [`FractureOptions::parallel`](super::FractureOptions::parallel) in contiguous
    /// runs on rayon's threads (a point's cell is unique, so the runs agree with one).
    fn locate_all(&mut self) -> Result<(), FractureError> {
        let n = self.grid.len();
        let mut cells = std::mem::take(&mut self.vertex_cell);
        let mut rooms = std::mem::take(&mut self.vertex_room);
        cells.clear();
        cells.resize(n, 0);
        rooms.clear();
        rooms.resize(n, (0.0, 0));
        let this = &*self;
        let run = |start: usize, out: &mut [u32], rooms: &mut [(f64, u32)]| {
            this.locate_run(start, out, rooms)
        };
        let threads = self.crew.members();
        let result = if n >= 4096 && threads > 1 {
            let chunk = n.div_ceil(threads * RUNS_PER_THREAD).max(1);
            let jobs: Vec<_> = cells
                .chunks_mut(chunk)
                .zip(rooms.chunks_mut(chunk))
                .enumerate()
                .collect();
            let results = self
                .crew
                .map(jobs, |_, (k, (out, rooms))| run(k * chunk, out, rooms));
            results
                .into_iter()
                .collect::<Result<Vec<()>, _>>()
                .map(|_| ())
        } else {
            run(0, &mut cells, &mut rooms)
        };
        self.vertex_cell = cells;
        self.vertex_room = rooms;
        result
    }

    /// The cells of welded vertices `start..start + out.len()` into `out`. Ids follow the
    /// mesh's vertex order (a prepared mesh's is by first use in its Morton-ordered
    /// triangles), so consecutive vertices are mostly neighbours in space. Each full walk (from the
    /// previous vertex's cell) also gives the [`Room`] around that vertex, the anchor: a
    /// vertex closer to the anchor than every plane of its cell is in that cell without a
    /// plane test; one closer than every plane but the nearest needs that plane's test
    /// alone. Each vertex's own room to every plane but the anchor's nearest (the
    /// anchor's, less the distance between them) goes to `rooms`.
    fn locate_run(
        &self,
        start: usize,
        out: &mut [u32],
        rooms: &mut [(f64, u32)],
    ) -> Result<(), FractureError> {
        let (mut anchor, mut cell, mut room) = ([0f64; 3], 0u32, Room::NONE);
        for ((slot, own), x) in out.iter_mut().zip(rooms).zip(&self.grid[start..]) {
            let xf = x.map(|c| c as f64);
            let d = [0, 1, 2].map(|i| xf[i] - anchor[i]);
            let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * GROW;
            if dist < room.near {
                *slot = cell;
                *own = (room.far - dist, room.plane as u32);
                continue;
            }
            if dist < room.far {
                let [a, b, c, d, err, _] =
                    self.cell_f64[self.cell_off[cell as usize] as usize + room.plane];
                if a * xf[0] + b * xf[1] + c * xf[2] + d < -err {
                    *slot = cell;
                    *own = (room.far - dist, room.plane as u32);
                    continue;
                }
            }
            let (c, r) = self.locate(x, cell)?;
            (anchor, cell, room) = (xf, c, r);
            *slot = c;
            *own = (r.far, r.plane as u32);
        }
        Ok(())
    }

    /// The cell containing grid point `x` (perturbed), walking from `start`, and the
    /// [`Room`] around `x` in it.
    fn locate(&self, x: &Coord, start: u32) -> Result<(u32, Room), FractureError> {
        let cx = self.cx;
        let mut c = start;
        let limit = 4 * cx.cells.len() + 16;
        let xf = [x[0] as f64, x[1] as f64, x[2] as f64];
        'walk: for _ in 0..limit {
            let cell_planes = &cx.cells[c as usize].planes;
            let base = self.cell_off[c as usize] as usize;
            let planes = &self.cell_f64[base..base + cell_planes.len()];
            let inv_norm = &self.cell_inv_norm[base..base + cell_planes.len()];
            // The two least distance bounds, and the plane of the least.
            let (mut near, mut far, mut nearest) = (f64::INFINITY, f64::INFINITY, 0usize);
            let mut next = 0;
            loop {
                // Planes with `x` clearly inside (most), in a tight loop.
                while let (Some(&[a, b, cc, d, err, _]), Some(&inv)) =
                    (planes.get(next), inv_norm.get(next))
                {
                    let v = a * xf[0] + b * xf[1] + cc * xf[2] + d;
                    if v < -err {
                        // The exact value is below `v + err` < 0: at least this far away.
                        let r = (-v - err) * inv;
                        // Without branches (the order of distances is data).
                        far = far.min(near.max(r));
                        nearest = if r < near { next } else { nearest };
                        near = near.min(r);
                        next += 1;
                    } else {
                        break;
                    }
                }
                let k = next;
                let Some(cp) = cell_planes.get(k) else {
                    break;
                };
                next += 1;
                let [a, b, cc, d, err, _] = planes[k];
                let v = a * xf[0] + b * xf[1] + cc * xf[2] + d;
                let s = if v > err {
                    1
                } else if v < -err {
                    // The exact value is below `v + err` < 0: at least this far away.
                    let r = (-v - err) * self.cell_inv_norm[base + k];
                    far = far.min(near.max(r));
                    nearest = if r < near { k } else { nearest };
                    near = near.min(r);
                    -1
                } else {
                    // Too close to tell in `f64`: no room at all.
                    (near, far) = (0.0, 0.0);
                    let pl = &cx.planes[cp.plane as usize];
                    let s = sign_vertex(pl.eval(x), pl);
                    if cp.flip {
                        -s
                    } else {
                        s
                    }
                };
                if s > 0 {
                    c = if cp.neighbor >= 0 {
                        cp.neighbor as u32
                    } else {
                        match cx.plane_cells[cp.plane as usize]
                            .iter()
                            .find(|&&(d, fl)| fl != cp.flip && d != c)
                        {
                            Some(&(d, _)) => d,
                            None => break 'walk,
                        }
                    };
                    continue 'walk;
                }
            }
            return Ok((
                c,
                Room {
                    near: near * SHRINK,
                    far: far * SHRINK,
                    plane: nearest,
                },
            ));
        }
        // A pattern whose walk does not converge: search every cell.
        for (i, cell) in cx.cells.iter().enumerate() {
            let inside = cell.planes.iter().all(|cp| {
                let pl = &cx.planes[cp.plane as usize];
                let s = sign_vertex(pl.eval(x), pl);
                (if cp.flip { -s } else { s }) < 0
            });
            if inside {
                return Ok((i as u32, Room::NONE));
            }
        }
        Err(FractureError::Internal(
            "a point lies in no cell: the pattern does not tile space".into(),
        ))
    }

    /// Clips triangle `t` (welded corners `w`, in `cells`, not all one cell) by every
    /// cell it meets.
    #[inline(never)]
    fn clip_triangle(
        &self,
        out: &mut Sink,
        t: u32,
        w: [u32; 3],
        comp: u32,
        cells: [u32; 3],
    ) -> Result<(), FractureError> {
        let orig = self.corners[t as usize];
        out.clipped += 1;
        let mut sc = out.scratch.take().unwrap_or_default();
        let x = w.map(|v| self.grid[v as usize]);
        let mut vals = std::mem::take(&mut sc.vals);
        vals.clear();
        let xf = x.map(|x| [x[0] as f64, x[1] as f64, x[2] as f64]);
        let mut tri_points = std::mem::take(&mut sc.tri_points);
        tri_points.clear();
        let mut edge_points = std::mem::take(&mut sc.edge_points);
        edge_points.clear();
        let mut plane_slot = std::mem::take(&mut sc.plane_slot);
        if plane_slot.len() < self.cx.planes.len() {
            plane_slot.resize(self.cx.planes.len(), [0, 0]);
        }
        // Stamp 0 is never handed out: new entries are never valid.
        sc.serial = sc.serial.wrapping_add(1);
        if sc.serial == 0 {
            plane_slot.fill([0, 0]);
            sc.serial = 1;
        }
        let ball = [0, 1, 2].map(|k| (xf[0][k] + xf[1][k] + xf[2][k]) / 3.0);
        // One root of the largest square: the root is correctly rounded and monotonic,
        // so this is the largest of the three roots, bit for bit.
        let ball_r = xf
            .iter()
            .map(|p| {
                let d = [0, 1, 2].map(|k| p[k] - ball[k]);
                d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
            })
            .fold(0.0f64, f64::max)
            .sqrt()
            * GROW;
        let mut ctx = TriCtx {
            t,
            w,
            x,
            xf,
            ball,
            ball_r,
            vals,
            plane_slot,
            stamp: sc.serial,
            tri_points,
            edge_points,
        };
        if let Some(two) = self.two_cells(&ctx, cells).filter(|_| !walk_only()) {
            // The usual crossing: one plane splits the triangle between two cells. The
            // same polygons, in the same order, as the walk below makes of it.
            let result = self.emit_two(out, &mut ctx, two, comp, orig);
            sc.vals = ctx.vals;
            sc.plane_slot = ctx.plane_slot;
            sc.tri_points = ctx.tri_points;
            sc.edge_points = ctx.edge_points;
            out.scratch = Some(sc);
            return result;
        }
        let (mut queue, mut visited) = (
            std::mem::take(&mut sc.queue),
            std::mem::take(&mut sc.visited),
        );
        queue.clear();
        visited.clear();
        for c in cells {
            if !queue.contains(&c) {
                queue.push(c);
                visited.push(c);
            }
        }
        while let Some(c) = queue.pop() {
            if !self.clip_in_cell(&mut ctx, c, &mut sc)? {
                continue;
            }
            let (pv, sup) = (std::mem::take(&mut sc.pv), std::mem::take(&mut sc.sup));
            for s in &sup {
                if let Sup::Plane(p, k) = *s {
                    let flip = self.cx.cells[c as usize].planes[k as usize].flip;
                    for &(d, fl) in &self.cx.plane_cells[p as usize] {
                        if fl != flip && !visited.contains(&d) {
                            visited.push(d);
                            queue.push(d);
                        }
                    }
                }
            }
            self.emit(out, &mut ctx, c, comp, orig, &pv, &sup, &mut sc)?;
            sc.pv = pv;
            sc.sup = sup;
        }
        sc.queue = queue;
        sc.visited = visited;
        sc.vals = ctx.vals;
        sc.plane_slot = ctx.plane_slot;
        sc.tri_points = ctx.tri_points;
        sc.edge_points = ctx.edge_points;
        out.scratch = Some(sc);
        Ok(())
    }

    /// The cells and split of a triangle that one plane divides between two cells,
    /// in the order the walk of [`Cut::clip_triangle`] visits them: per cell, the index of
    /// that plane among its planes and which corners lie inside. `None` for any other
    /// triangle (three cells, further planes crossing it, a corner too near the plane to
    /// tell in `f64`, split faces), which the walk handles.
    #[inline(always)]
    fn two_cells(&self, ctx: &TriCtx, cells: [u32; 3]) -> Option<[(u32, u32, [bool; 3]); 2]> {
        // The walk starts with `cells[0]` queued first, so it clips the other cell first.
        let y = cells[0];
        let x = if cells[1] != y { cells[1] } else { cells[2] };
        if x == y || (cells[2] != x && cells[2] != y) {
            return None;
        }
        let (kx, ix) = self.single_cut(ctx, x)?;
        let (ky, iy) = self.single_cut(ctx, y)?;
        let cx = self.cx;
        let (px, py) = (
            cx.cells[x as usize].planes[kx],
            cx.cells[y as usize].planes[ky],
        );
        if px.plane != py.plane
            || (0..3).any(|i| ix[i] == iy[i])
            || cx.cells[x as usize].plane_faces[kx].faces.len() != 1
            || cx.cells[y as usize].plane_faces[ky].faces.len() != 1
        {
            return None;
        }
        // Cells beyond the plane that the walk would try too.
        for &(d, fl) in &cx.plane_cells[px.plane as usize] {
            if (fl != px.flip && d != y) || (fl != py.flip && d != x) {
                return None;
            }
        }
        Some([(x, kx as u32, ix), (y, ky as u32, iy)])
    }

    /// The one plane of cell `c` that crosses the triangle (its index, and which corners
    /// are inside), decided from `f64` values beyond their error bounds as
    /// [`Cut::clip_into`] decides them; `None` when there is not exactly one, or a corner
    /// is too near it, or the cell's faces are split.
    #[inline(always)]
    fn single_cut(&self, ctx: &TriCtx, c: u32) -> Option<(usize, [bool; 3])> {
        let cell = &self.cx.cells[c as usize];
        if cell.has_splits {
            return None;
        }
        let base = self.cell_off[c as usize] as usize;
        let planes = &self.cell_f64[base..base + cell.planes.len()];
        // A corner in the cell farther from every plane but one than the ball is across
        // (each point of the ball is within twice its radius of the corner): that one
        // plane alone can cross the triangle.
        let reach = 2.0 * ctx.ball_r * GROW;
        for &v in &ctx.w {
            let (room, k) = self.vertex_room[v as usize];
            if self.vertex_cell[v as usize] == c && reach < room {
                let err = planes[k as usize][4];
                let v = ctx.corner_values(&planes[k as usize]);
                let inside = v.map(|x| x < 0.0);
                if v.iter().any(|x| x.abs() <= err) || inside == [true; 3] || inside == [false; 3] {
                    return None;
                }
                return Some((k as usize, inside));
            }
        }
        let mut found = None;
        let mut next = 0;
        while let Some(skipped) = planes[next..].iter().position(|p| ctx.ball_reaches(p)) {
            let k = next + skipped;
            next = k + 1;
            let err = planes[k][4];
            let v = ctx.corner_values(&planes[k]);
            if v[0] < -err && v[1] < -err && v[2] < -err {
                continue;
            }
            if found.is_some() || v.iter().any(|x| x.abs() <= err) {
                return None;
            }
            let inside = v.map(|x| x < 0.0);
            if !inside.iter().any(|&i| i) {
                return None;
            }
            found = Some((k, inside));
        }
        found
    }

    /// Sign of plane `s` (global orientation) at a polygon vertex.
    fn sign(&self, ctx: &mut TriCtx, v: PV, s: u32) -> Result<i8, FractureError> {
        let cx = self.cx;
        let si = ctx.slot(cx, s);
        let ps = &cx.planes[s as usize];
        Ok(match v {
            PV::Corner(i) => sign_vertex(ctx.vals[si].v[i as usize], ps),
            PV::Edge { k, plane } => {
                let pi = ctx.slot(cx, plane);
                let (pv, sv) = (&ctx.vals[pi], &ctx.vals[si]);
                let (i, j) = (k as usize, (k as usize + 1) % 3);
                sign_edge_point_f(
                    pv.v[i],
                    pv.v[j],
                    sv.v[i],
                    sv.v[j],
                    [pv.f[i], pv.f[j], sv.f[i], sv.f[j]],
                    &cx.planes[plane as usize].n,
                    &ps.n,
                )
            }
            PV::Tri { p, q } => {
                let (pi, qi) = (ctx.slot(cx, p), ctx.slot(cx, q));
                let (pv, qv, sv) = (&ctx.vals[pi], &ctx.vals[qi], &ctx.vals[si]);
                let den = sign_det_pq1(&pv.v, &qv.v);
                if den == 0 {
                    return Ok(1);
                }
                sign_tri_point_f(
                    &pv.v,
                    &qv.v,
                    &sv.v,
                    [pv.f, qv.f, sv.f],
                    &cx.planes[p as usize].n,
                    &cx.planes[q as usize].n,
                    &ps.n,
                    den,
                )
                .map_err(|_| {
                    FractureError::DegeneratePattern(
                        "three planes of one cell share a line (co-circular sites)".into(),
                    )
                })?
            }
        })
    }

    /// The triangle clipped by cell `c` (Sutherland–Hodgman with exact signs).
    /// Leaves the polygon in `sc.pv`/`sc.sup`; false when the cell does not meet the triangle.
    fn clip_in_cell(
        &self,
        ctx: &mut TriCtx,
        c: u32,
        sc: &mut ClipScratch,
    ) -> Result<bool, FractureError> {
        let (mut pv, mut sup) = (std::mem::take(&mut sc.pv), std::mem::take(&mut sc.sup));
        let (mut npv, mut nsup) = (std::mem::take(&mut sc.npv), std::mem::take(&mut sc.nsup));
        let mut inside = std::mem::take(&mut sc.inside);
        pv.clear();
        sup.clear();
        pv.extend_from_slice(&[PV::Corner(0), PV::Corner(1), PV::Corner(2)]);
        sup.extend_from_slice(&[Sup::Edge(0), Sup::Edge(1), Sup::Edge(2)]);
        let result = self.clip_into(ctx, c, &mut pv, &mut sup, &mut npv, &mut nsup, &mut inside);
        sc.pv = pv;
        sc.sup = sup;
        sc.npv = npv;
        sc.nsup = nsup;
        sc.inside = inside;
        result
    }

    #[allow(clippy::too_many_arguments)]
    fn clip_into(
        &self,
        ctx: &mut TriCtx,
        c: u32,
        pv: &mut Vec<PV>,
        sup: &mut Vec<Sup>,
        npv: &mut Vec<PV>,
        nsup: &mut Vec<Sup>,
        inside: &mut Vec<bool>,
    ) -> Result<bool, FractureError> {
        let cell = &self.cx.cells[c as usize];
        let base = self.cell_off[c as usize] as usize;
        let planes = &self.cell_f64[base..base + cell.planes.len()];
        // Whole-triangle test in f64 first: the polygon lies in the triangle, so a plane
        // that has the triangle strictly on one side either changes nothing or empties it.
        //
        // The same decision for most planes from the triangle's ball (centre `ball`,
        // radius `ball_r`) alone: each corner value `v[i]` below differs from the
        // centre's by at most `norm · ball_r`, and either evaluation errs by less than
        // `err / 4`; `3 err` also covers the rounding of this sum. So a ball wholly beyond
        // `±err` means all three `v[i]` are. Planes with the ball wholly inside (most)
        // change nothing: they are passed over in a tight loop.
        let [c0, c1, c2] = ctx.ball;
        let r = ctx.ball_r;
        let mut next = 0;
        while let Some(skipped) = planes[next..].iter().position(|p| ctx.ball_reaches(p)) {
            let k = next + skipped;
            next = k + 1;
            let cp = &cell.planes[k];
            let [a, b, cc, d, err, norm] = planes[k];
            let vc = a * c0 + b * c1 + cc * c2 + d;
            let reach = norm * r + 3.0 * err;
            if vc - reach > 0.0 {
                return Ok(false);
            }
            let v = ctx.corner_values(&planes[k]);
            if v[0] < -err && v[1] < -err && v[2] < -err {
                continue;
            }
            if v[0] > err && v[1] > err && v[2] > err {
                return Ok(false);
            }
            inside.clear();
            let (mut any_in, mut any_out) = (false, false);
            for &pt in pv.iter() {
                // A corner beyond the filter's bound has the sign of its `f64` value
                // (already oriented out of the cell), and so has a point of a mesh edge
                // whose two ends are beyond it on the same side (the exact value there is
                // between the ends' exact values, both of that sign).
                let s = match pt {
                    PV::Corner(i) if v[i as usize].abs() > err => {
                        if v[i as usize] > 0.0 {
                            1
                        } else {
                            -1
                        }
                    }
                    PV::Edge { k, .. }
                        if (v[k as usize] > err && v[(k as usize + 1) % 3] > err)
                            || (v[k as usize] < -err && v[(k as usize + 1) % 3] < -err) =>
                    {
                        if v[k as usize] > 0.0 {
                            1
                        } else {
                            -1
                        }
                    }
                    // A point of a mesh edge whose ends this plane separates: from the
                    // `f64` values of both planes at the ends when they decide (the
                    // sign, like `v`, oriented out of the cell); anything else exactly.
                    _ => {
                        let approx = match pt {
                            PV::Edge { k: e, plane: p } => {
                                let (i, j) = (e as usize, (e as usize + 1) % 3);
                                let [pa, pb, pc, pd] = self.cx.planes_f64[p as usize];
                                let at = |x: &[f64; 3]| pa * x[0] + pb * x[1] + pc * x[2] + pd;
                                sign_edge_point_approx(
                                    at(&ctx.xf[i]),
                                    at(&ctx.xf[j]),
                                    v[i],
                                    v[j],
                                    self.plane_err[p as usize],
                                    err,
                                )
                            }
                            _ => None,
                        };
                        match approx {
                            Some(s) => s,
                            None => {
                                let s = self.sign(ctx, pt, cp.plane)?;
                                if cp.flip {
                                    -s
                                } else {
                                    s
                                }
                            }
                        }
                    }
                };
                inside.push(s < 0);
                any_in |= s < 0;
                any_out |= s > 0;
            }
            if !any_in {
                return Ok(false);
            }
            if !any_out {
                continue;
            }
            keep_inside(pv, sup, inside, cp.plane, k as u32, npv, nsup);
        }
        if pv.len() < 3 {
            return Ok(false);
        }
        // Split edges on faces that neighbouring cells divide (wood columns).
        if !cell.has_splits {
            return Ok(true);
        }
        for (k, pf) in cell.plane_faces.iter().enumerate() {
            if pf.splits.is_empty() {
                continue;
            }
            let plane = cell.planes[k].plane;
            for &r in &pf.splits {
                let mut i = 0;
                while i < pv.len() {
                    if sup[i] == Sup::Plane(plane, k as u32) {
                        let j = next_corner(i, pv.len());
                        let (a, b) = (pv[i], pv[j]);
                        if !on_plane(a, r) && !on_plane(b, r) {
                            let (sa, sb) = (self.sign(ctx, a, r)?, self.sign(ctx, b, r)?);
                            if sa != sb {
                                pv.insert(
                                    i + 1,
                                    PV::Tri {
                                        p: plane.min(r),
                                        q: plane.max(r),
                                    },
                                );
                                sup.insert(i + 1, Sup::Plane(plane, k as u32));
                                i += 1;
                            }
                        }
                    }
                    i += 1;
                }
            }
        }
        Ok(true)
    }

    /// Turns a clipped polygon into pool vertices, surface triangles and cut segments.
    #[allow(clippy::too_many_arguments)]
    fn emit(
        &self,
        out: &mut Sink,
        ctx: &mut TriCtx,
        c: u32,
        comp: u32,
        orig: [u32; 3],
        pv: &[PV],
        sup: &[Sup],
        sc: &mut ClipScratch,
    ) -> Result<(), FractureError> {
        let (mut ids, mut attrs, mut points) = (
            std::mem::take(&mut sc.ids),
            std::mem::take(&mut sc.attrs),
            std::mem::take(&mut sc.points),
        );
        ids.clear();
        attrs.clear();
        points.clear();
        for &v in pv {
            let (id, attr) = self.vertex(out, ctx, v, orig, comp)?;
            ids.push(id);
            attrs.push(attr);
        }
        // Fan-free triangulation of the convex polygon (it may hold collinear split points).
        let tri_normal = {
            let [a, b, cc] = ctx.w.map(|v| self.topo.welded_positions[v as usize]);
            (b - a).cross(cc - a)
        };
        let welded = &self.topo.welded_positions;
        points.extend(ids.iter().map(|&i| out.pool.position(i, welded)));
        let mut ears = std::mem::take(&mut sc.ears);
        convex_ears(&points, tri_normal, &mut ears, &mut sc.ear_idx);
        for &[i, j, k] in &ears {
            out.piece(
                (c, comp, ctx.t),
                [ids[i], ids[j], ids[k]],
                [attrs[i], attrs[j], attrs[k]],
            );
        }
        sc.ears = ears;
        // Cut segments, recorded by the face's front cell.
        let cell = &self.cx.cells[c as usize];
        for i in 0..pv.len() {
            let Sup::Plane(_, k) = sup[i] else { continue };
            let pf = &cell.plane_faces[k as usize];
            let face = if pf.faces.len() == 1 {
                pf.faces[0].0
            } else {
                let j = next_corner(i, pv.len());
                let mut signs = Vec::with_capacity(pf.splits.len());
                for &r in &pf.splits {
                    let v = if on_plane(pv[i], r) { pv[j] } else { pv[i] };
                    signs.push(self.sign(ctx, v, r)?);
                }
                match pf.faces.iter().find(|(_, s)| *s == signs) {
                    Some((f, _)) => *f,
                    None => {
                        return Err(FractureError::Internal(
                            "a cut segment lies on no face".into(),
                        ));
                    }
                }
            };
            if self.cx.faces[face as usize].front == c {
                let j = next_corner(i, pv.len());
                out.segs.push((
                    face,
                    Seg {
                        from: ids[i],
                        to: ids[j],
                        comp,
                    },
                ));
            }
        }
        sc.ids = ids;
        sc.attrs = attrs;
        sc.points = points;
        Ok(())
    }

    /// [`Cut::emit`] for a triangle that one plane divides between two cells (see
    /// [`Cut::two_cells`]): the same vertices, pieces and cut segment, in the same order,
    /// with the polygons (a triangle and a quadrilateral) kept in registers.
    fn emit_two(
        &self,
        out: &mut Sink,
        ctx: &mut TriCtx,
        two: [(u32, u32, [bool; 3]); 2],
        comp: u32,
        orig: [u32; 3],
    ) -> Result<(), FractureError> {
        let welded = &self.topo.welded_positions;
        let tri_normal = {
            let [a, b, cc] = ctx.w.map(|v| welded[v as usize]);
            (b - a).cross(cc - a)
        };
        // The two points where the plane crosses triangle edges, by edge: made for the
        // first cell, the same for the second.
        let mut crossing: [Option<(u32, Attr)>; 3] = [None; 3];
        for (c, k, inside) in two {
            let cell = &self.cx.cells[c as usize];
            let plane = cell.planes[k as usize].plane;
            // The triangle's Sutherland–Hodgman step against `plane`, as `keep_inside`.
            let (mut ids, mut attrs, mut n, mut seg) = ([0u32; 4], [Attr::Orig(0); 4], 0, 0);
            for i in 0..3 {
                let j = if i == 2 { 0 } else { i + 1 };
                if inside[i] {
                    (ids[n], attrs[n]) = (ctx.w[i], Attr::Orig(orig[i]));
                    n += 1;
                }
                if inside[i] != inside[j] {
                    if inside[i] {
                        seg = n;
                    }
                    (ids[n], attrs[n]) = match crossing[i] {
                        Some(made) => made,
                        None => {
                            let v = PV::Edge { k: i as u8, plane };
                            let made = self.vertex(out, ctx, v, orig, comp)?;
                            crossing[i] = Some(made);
                            made
                        }
                    };
                    n += 1;
                }
            }
            let ears = if n == 3 {
                [[0, 1, 2], [0; 3]]
            } else {
                let points = ids.map(|i| out.pool.position(i, welded));
                let (ear, rest) = quad_ears(&points, tri_normal);
                [ear, rest]
            };
            for &[i, j, k] in &ears[..n - 2] {
                out.piece(
                    (c, comp, ctx.t),
                    [ids[i], ids[j], ids[k]],
                    [attrs[i], attrs[j], attrs[k]],
                );
            }
            let face = cell.plane_faces[k as usize].faces[0].0;
            if self.cx.faces[face as usize].front == c {
                out.segs.push((
                    face,
                    Seg {
                        from: ids[seg],
                        to: ids[next_corner(seg, n)],
                        comp,
                    },
                ));
            }
        }
        Ok(())
    }

    /// The pool vertex of a polygon vertex, created (with its crossing record) on first use.
    fn vertex(
        &self,
        out: &mut Sink,
        ctx: &mut TriCtx,
        v: PV,
        orig: [u32; 3],
        comp: u32,
    ) -> Result<(u32, Attr), FractureError> {
        let cx = self.cx;
        match v {
            PV::Corner(i) => Ok((ctx.w[i as usize], Attr::Orig(orig[i as usize]))),
            PV::Edge { k, plane } => {
                if let Some(&(_, _, id, attr)) = ctx
                    .edge_points
                    .iter()
                    .find(|&&(e, p, _, _)| e == k && p == plane)
                {
                    return Ok((id, attr));
                }
                let (i, j) = (k as usize, (k as usize + 1) % 3);
                let pf = ctx.vals(cx, plane).f;
                let t_local = pf[i] / (pf[i] - pf[j]);
                let attr = Attr::Lerp(orig[i], orig[j], t_local.clamp(0.0, 1.0) as f32);
                let (a, b) = (ctx.w[i], ctx.w[j]);
                let key = Key::Edge(a.min(b), a.max(b), plane);
                if let Some(id) = out.pool.get(key) {
                    ctx.edge_points.push((k, plane, id, attr));
                    return Ok((id, attr));
                }
                let (lo, hi, plo, phi) = if a < b {
                    (a, b, pf[i], pf[j])
                } else {
                    (b, a, pf[j], pf[i])
                };
                let t = (plo / (plo - phi)).clamp(0.0, 1.0);
                let (pa, pb) = (
                    self.topo.welded_positions[lo as usize],
                    self.topo.welded_positions[hi as usize],
                );
                let id = out.pool.insert(key, pa + (pb - pa) * t);
                ctx.edge_points.push((k, plane, id, attr));
                Ok((id, attr))
            }
            PV::Tri { p, q } => {
                let (pv, qv) = (ctx.vals(cx, p), ctx.vals(cx, q));
                let edge = self.find_edge(ctx, p, q)?;
                let bary = tri_point_barycentric_f(pv.f, qv.f);
                let attr = Attr::Bary(bary.map(|w| w as f32));
                if let Some(&(_, id)) = ctx.tri_points.iter().find(|(e, _)| *e == edge) {
                    return Ok((id, attr));
                }
                // The position from the corners in ascending welded order, so every
                // triangle on the same three vertices computes the same bits.
                let mut order = [0usize, 1, 2];
                order.sort_unstable_by_key(|&k| ctx.w[k]);
                let key = Key::Tri(order.map(|k| ctx.w[k]), edge);
                let id = match out.pool.get(key) {
                    Some(id) => id,
                    None => {
                        let (sp, sq) = (order.map(|k| pv.f[k]), order.map(|k| qv.f[k]));
                        let b = tri_point_barycentric_f(sp, sq);
                        let [a, bb, c] =
                            order.map(|k| self.topo.welded_positions[ctx.w[k] as usize]);
                        out.pool.insert(key, a * b[0] + bb * b[1] + c * b[2])
                    }
                };
                ctx.tri_points.push((edge, id));
                // Which way the surface crosses the edge a→b: n_t·(n_P × n_Q) has the sign of
                // det(P, Q, 1); the edge runs along ±(n_P × n_Q).
                let den = sign_det_pq1(&pv.v, &qv.v);
                let e = &cx.edges[edge as usize];
                let (va, vb) = (cx.vertices[e.a as usize].pos, cx.vertices[e.b as usize].pos);
                let line = cross_f(&cx.planes[p as usize], &cx.planes[q as usize]);
                let along = (0..3).map(|k| line[k] * (vb[k] - va[k])).sum::<f64>();
                let s_line: i8 = if along > 0.0 { 1 } else { -1 };
                let delta = -(s_line * den);
                out.crossings.push((
                    edge,
                    Crossing {
                        pool: id,
                        delta,
                        comp,
                    },
                ));
                Ok((id, attr))
            }
        }
    }

    /// The complex edge on line `p ∩ q` that holds this triangle's crossing point.
    fn find_edge(&self, ctx: &mut TriCtx, p: u32, q: u32) -> Result<u32, FractureError> {
        let cands = self.cx.lines.get(&(p, q)).ok_or_else(|| {
            FractureError::Internal("a cell-edge point on no complex edge".into())
        })?;
        if cands.len() == 1 {
            return Ok(cands[0]);
        }
        let v = PV::Tri { p, q };
        for &e in cands {
            let edge = &self.cx.edges[e as usize];
            if self.sign(ctx, v, edge.cap_a.0)? == edge.cap_a.1
                && self.sign(ctx, v, edge.cap_b.0)? == edge.cap_b.1
            {
                return Ok(e);
            }
        }
        Err(FractureError::Internal(
            "a cell-edge point outside every edge of its line".into(),
        ))
    }

    /// The pool vertex of complex vertex `v`, made by [`Cut::corner_vertex`] before.
    pub(crate) fn corner_id(&self, v: u32) -> Result<u32, FractureError> {
        match self.corner_ids.get(v as usize) {
            Some(&id) if id != u32::MAX => Ok(id),
            _ => Err(FractureError::Internal(
                "a cap corner was not made a pool vertex".into(),
            )),
        }
    }

    /// The world position of a complex vertex, through the pool.
    pub fn corner_vertex(&mut self, v: u32) -> u32 {
        let id = self.corner_ids[v as usize];
        if id != u32::MAX {
            return id;
        }
        let g = self.cx.vertices[v as usize].pos;
        let p = DVec3::new(g[0] / GRID, g[1] / GRID, g[2] / GRID);
        let w = self.placement.to_world(p);
        // The cut's own pool (numbered from 0): a corner is only looked up here.
        let id = self.pool.pos.len() as u32;
        self.pool.pos.push(w);
        self.corner_ids[v as usize] = id;
        id
    }
}

/// `work` (per item) cut into at most `k` contiguous runs of about equal total, in order.
/// Several runs per thread: a thread the machine stalls holds up only a small one while
/// the others take the rest.
pub(crate) fn balanced_runs(work: &[u64], k: usize) -> Vec<std::ops::Range<usize>> {
    let total: u64 = work.iter().sum();
    let k = k.clamp(1, work.len().max(1)) as u64;
    let mut runs = Vec::with_capacity(k as usize);
    let (mut start, mut acc, mut part) = (0usize, 0u64, 1u64);
    for (i, &w) in work.iter().enumerate() {
        acc += w;
        if part < k && acc * k >= total * part {
            runs.push(start..i + 1);
            start = i + 1;
            part += 1;
        }
    }
    if start < work.len() {
        runs.push(start..work.len());
    }
    runs
}

/// Appends worker `w`'s output to `out` (see [`Cut::run_parallel`]); `base` is the welded
/// vertex count, `remap` scratch.
fn merge(out: &mut Sink, w: &mut Sink, base: usize, remap: &mut Vec<u32>) {
    remap.clear();
    for (&key, &pos) in w.pool.keys.iter().zip(&w.pool.pos) {
        let id = match out.pool.get(key) {
            Some(id) => id,
            None => out.pool.insert(key, pos),
        };
        remap.push(id);
    }
    let map = |id: u32| {
        if (id as usize) < base {
            id
        } else {
            remap[id as usize - base]
        }
    };
    let attr_base = out.surf_attrs.len() as u32;
    out.surf.extend(w.surf.iter().map(|t| SurfTri {
        v: t.v.map(map),
        attr: t.attr + attr_base,
        ..*t
    }));
    out.surf_attrs.extend_from_slice(&w.surf_attrs);
    out.segs.extend(w.segs.iter().map(|&(f, s)| {
        (
            f,
            Seg {
                from: map(s.from),
                to: map(s.to),
                comp: s.comp,
            },
        )
    }));
    out.crossings.extend(w.crossings.iter().map(|&(e, c)| {
        (
            e,
            Crossing {
                pool: map(c.pool),
                ..c
            },
        )
    }));
    out.clipped += w.clipped;
}

#[cfg(test)]
thread_local! {
    /// Tests only: every clipped triangle on this thread takes the cell walk, so that the
    /// two-cell clip can be compared with it.
    static WALK_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[cfg(test)]
fn walk_only() -> bool {
    WALK_ONLY.with(std::cell::Cell::get)
}

#[cfg(not(test))]
#[inline(always)]
fn walk_only() -> bool {
    false
}

/// One Sutherland–Hodgman step: polygon `pv` (edges on `sup`) keeps its vertices marked
/// `inside`, with a new vertex where an edge crosses `plane` (the `k`-th of the cell).
#[inline(always)]
fn keep_inside(
    pv: &mut Vec<PV>,
    sup: &mut Vec<Sup>,
    inside: &[bool],
    plane: u32,
    k: u32,
    npv: &mut Vec<PV>,
    nsup: &mut Vec<Sup>,
) {
    let n = pv.len();
    npv.clear();
    nsup.clear();
    for i in 0..n {
        let j = next_corner(i, n);
        let x = || match sup[i] {
            Sup::Edge(k) => PV::Edge { k, plane },
            Sup::Plane(p, _) => PV::Tri {
                p: p.min(plane),
                q: p.max(plane),
            },
        };
        if inside[i] {
            npv.push(pv[i]);
            nsup.push(sup[i]);
            if !inside[j] {
                npv.push(x());
                nsup.push(Sup::Plane(plane, k));
            }
        } else if inside[j] {
            npv.push(x());
            nsup.push(sup[i]);
        }
    }
    std::mem::swap(pv, npv);
    std::mem::swap(sup, nsup);
}

/// The index after `i` around a polygon of `n` corners (a compare, not a division).
#[inline(always)]
fn next_corner(i: usize, n: usize) -> usize {
    if i + 1 == n {
        0
    } else {
        i + 1
    }
}

fn on_plane(v: PV, r: u32) -> bool {
    matches!(v, PV::Tri { p, q } if p == r || q == r)
}

fn cross_f(a: &IPlane, b: &IPlane) -> [f64; 3] {
    let (x, y) = (a.normal_f64(), b.normal_f64());
    [
        x[1] * y[2] - x[2] * y[1],
        x[2] * y[0] - x[0] * y[2],
        x[0] * y[1] - x[1] * y[0],
    ]
}

/// [`convex_ears`] of a quadrilateral: the ear at its first corner of largest positive
/// area (the first corner when none is positive), and the triangle left.
#[inline(always)]
fn quad_ears(p: &[DVec3; 4], normal: DVec3) -> ([usize; 3], [usize; 3]) {
    let (mut best, mut best_area) = (0, 0.0);
    for k in 0..4 {
        let (a, b, c) = ((k + 3) % 4, k, (k + 1) % 4);
        let area = (p[b] - p[a]).cross(p[c] - p[a]).dot(normal);
        if area > best_area {
            best_area = area;
            best = k;
        }
    }
    match best {
        0 => ([3, 0, 1], [1, 2, 3]),
        1 => ([0, 1, 2], [0, 2, 3]),
        2 => ([1, 2, 3], [0, 1, 3]),
        _ => ([2, 3, 0], [0, 1, 2]),
    }
}

/// Triangulates a convex polygon by cutting ears at strictly convex corners, so collinear
/// points on its edges never make zero-area triangles. Replaces `out`; `idx` is scratch.
fn convex_ears(points: &[DVec3], normal: DVec3, out: &mut Vec<[usize; 3]>, idx: &mut Vec<usize>) {
    out.clear();
    let n = points.len();
    if n == 3 {
        out.push([0, 1, 2]);
        return;
    }
    if n == 4 {
        let (ear, rest) = quad_ears(&[points[0], points[1], points[2], points[3]], normal);
        out.extend_from_slice(&[ear, rest]);
        return;
    }
    idx.clear();
    idx.extend(0..n);
    while idx.len() > 3 {
        let m = idx.len();
        let mut best = None;
        let mut best_area = 0.0;
        // Corner `k` with its neighbours (no division for the wrap-around).
        let ear = |k: usize| {
            let prev = if k == 0 { m - 1 } else { k - 1 };
            (idx[prev], idx[k], idx[next_corner(k, m)])
        };
        for k in 0..m {
            let (a, b, c) = ear(k);
            let area = (points[b] - points[a])
                .cross(points[c] - points[a])
                .dot(normal);
            if area > best_area {
                best_area = area;
                best = Some(k);
            }
        }
        let (a, b, c) = ear(best.unwrap_or(0));
        out.push([a, b, c]);
        idx.remove(best.unwrap_or(0));
    }
    out.push([idx[0], idx[1], idx[2]]);
}

#[cfg(test)]
mod tests {
    use super::balanced_runs;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// The two-cell clip gives the cell walk's fragments bit for bit (positions,
        /// attributes, triangles, mass properties, bonds), on spheres and boxes cut by
        /// random concrete and wood patterns at random impacts and radii.
        #[test]
        fn two_cell_clip_gives_the_walks_bytes(
            seed in 0u64..1_000_000,
            cells in 2usize..120,
            wood in proptest::bool::ANY,
            sphere in proptest::bool::ANY,
            at in proptest::array::uniform3(-0.6f64..0.6),
            radius in 0.2f64..2.0,
        ) {
            use crate::clip::{FractureOptions, Fracturer};
            use glam::DVec3;
            let mesh = if sphere {
                crate::mesh::primitives::icosphere(3, 1.0)
            } else {
                crate::mesh::primitives::cuboid(DVec3::new(0.9, 0.5, 0.7))
            };
            let (pattern, placement) = crate::clip::random_case(seed, cells, wood, at, radius);
            let cut = |walk: bool| {
                super::WALK_ONLY.with(|w| w.set(walk));
                let set = Fracturer::new()
                    .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
                    .unwrap();
                super::WALK_ONLY.with(|w| w.set(false));
                // `f64`'s `Debug` is its shortest round trip: equal text, equal bits.
                format!("{set:?}")
            };
            proptest::prop_assert!(cut(false) == cut(true));
        }
    }

    /// Runs cover every item once, in order, none empty, at most `k`, and no run
    /// holds more than its share plus one item.
    #[test]
    fn balanced_runs_tile_the_items() {
        let mut rng = crate::math::rng::Rng::new(9);
        for case in 0..200 {
            let n = case % 37;
            let work: Vec<u64> = (0..n).map(|_| 1 + (rng.next_f64() * 30.0) as u64).collect();
            let k = 1 + case % 9;
            let runs = balanced_runs(&work, k);
            assert!(runs.len() <= k.max(1), "case {case}");
            let mut next = 0;
            for r in &runs {
                assert_eq!(r.start, next, "case {case}");
                assert!(r.end > r.start, "case {case}: empty run");
                next = r.end;
            }
            assert_eq!(next, n, "case {case}");
            let total: u64 = work.iter().sum();
            let biggest = work.iter().copied().max().unwrap_or(0);
            for r in &runs {
                let w: u64 = work[r.clone()].iter().sum();
                assert!(
                    w * k as u64 <= total + 2 * biggest * k as u64,
                    "case {case}"
                );
            }
        }
    }
}
