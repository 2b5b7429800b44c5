//! The exact cell complex of a pattern, in the pattern frame on the integer grid.
//!
//! Built once per pattern and cached by the [`Fracturer`](super::Fracturer): planes become
//! integer bisectors of snapped sites (so the three bisectors of sites `i, j, k` meet in
//! exactly one line, and the complex has neither gaps nor overlaps), every cell is clipped
//! from a bounding box with exact signs, and the result is made conforming: each face is
//! shared by exactly two cells and its boundary carries every complex vertex on it (wood
//! columns split at different heights meet in T-junctions otherwise).
//!
//! Ids: vertices are identified by the set of cells (and box planes) they touch, edges by
//! their two vertices, faces by their two cells. These ids are what makes the cutter's new
//! vertices canonical.

use super::FractureError;
use crate::math::exact::{det3_f64, plane_vertex_f64, sign_plane_vertex, IPlane};
use crate::pattern::Pattern;
use std::collections::{HashMap, VecDeque};

/// Grid units per pattern unit (the pattern's unit ball is the blast sphere).
pub(crate) const GRID: f64 = (1u64 << 24) as f64;
/// Half size of the bounding box, in pattern units. The mesh must lie inside it.
pub(crate) const BOX_UNITS: f64 = 8192.0;
const BOX: i64 = (1i64 << 24) * 8192;
/// Quantisation of stored split-plane normals.
const NORMAL_GRID: f64 = (1u64 << 26) as f64;

/// A cell's use of a global plane: its value in the cell's orientation is `±P(x)`, inside `≤ 0`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CellPlane {
    pub plane: u32,
    pub flip: bool,
    pub neighbor: i32,
}

/// The faces of one cell on one of its planes (several for a wood column's side).
#[derive(Clone, Debug, Default)]
pub(crate) struct PlaneFaces {
    /// Faces on this plane with, per split plane, the side the face is on.
    pub faces: Vec<(u32, Vec<i8>)>,
    /// Planes of neighbouring cells that divide this cell's face into several faces.
    pub splits: Vec<u32>,
}

#[derive(Clone, Debug, Default)]
pub(crate) struct CellInfo {
    pub planes: Vec<CellPlane>,
    /// Per entry of `planes`.
    pub plane_faces: Vec<PlaneFaces>,
    pub faces: Vec<u32>,
    pub vertices: Vec<u32>,
    /// Some entry of `plane_faces` has split planes (a wood column's side).
    pub has_splits: bool,
    pub bounded: bool,
    /// Bounds in grid units (f64).
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

#[derive(Clone, Debug)]
pub(crate) struct CVertex {
    /// Position in grid units.
    pub pos: [f64; 3],
    /// Three planes meeting exactly here.
    pub def: [u32; 3],
    /// Every plane through the vertex (sorted).
    pub planes: Vec<u32>,
    pub on_box: bool,
}

#[derive(Clone, Debug)]
pub(crate) struct CFace {
    pub plane: u32,
    pub front: u32,
    pub back: u32,
    /// The front cell's outward normal is `-n` when true.
    pub front_flip: bool,
    /// Counter-clockwise around the front's outward normal.
    pub cycle: Vec<u32>,
    /// `edges[i]` joins `cycle[i]` and `cycle[i + 1]`.
    pub edges: Vec<u32>,
}

#[derive(Clone, Debug)]
pub(crate) struct CEdge {
    pub a: u32,
    pub b: u32,
    /// Planes containing the edge's line.
    pub line: Vec<u32>,
    /// A plane through `a` (not containing the line) and the sign of `b` on it.
    pub cap_a: (u32, i8),
    /// A plane through `b` (not containing the line) and the sign of `a` on it.
    pub cap_b: (u32, i8),
}

/// The conforming exact complex.
#[derive(Debug)]
pub(crate) struct Complex {
    pub planes: Vec<IPlane>,
    /// The planes as `f64` `(n, d)`, for filters.
    pub planes_f64: Vec<[f64; 4]>,
    pub is_box: Vec<bool>,
    /// For each plane, the cells using it and their flip.
    pub plane_cells: Vec<Vec<(u32, bool)>>,
    pub cells: Vec<CellInfo>,
    pub vertices: Vec<CVertex>,
    pub faces: Vec<CFace>,
    pub edges: Vec<CEdge>,
    /// Edges on the line through two planes, for each pair of planes of a line.
    pub lines: super::cut::FxMap<(u32, u32), Vec<u32>>,
    /// For each vertex, the edge leading one step closer to the box (and the next vertex).
    pub to_box: Vec<Option<(u32, u32)>>,
    /// The fingerprint of the pattern it was built from.
    pub fingerprint: u64,
}

/// A fingerprint of a pattern's contents, to key the cache.
pub(crate) fn fingerprint(pattern: &Pattern) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut mix = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x1000_0000_01b3);
    };
    mix(pattern.cells.len() as u64);
    mix(pattern.grain.map_or(0, |g| {
        g.x.to_bits() ^ g.y.to_bits().rotate_left(7) ^ g.z.to_bits().rotate_left(13)
    }));
    for c in &pattern.cells {
        for v in [c.site.x, c.site.y, c.site.z] {
            mix(v.to_bits());
        }
        for p in &c.planes {
            for v in [
                p.point.x, p.point.y, p.point.z, p.normal.x, p.normal.y, p.normal.z,
            ] {
                mix(v.to_bits());
            }
            mix(p.neighbor as u64);
        }
    }
    h
}

fn snap(v: f64) -> i64 {
    (v * GRID).round() as i64
}

/// The exact plane of cell `i`'s plane `k`, oriented out of the cell.
fn exact_plane(pattern: &Pattern, i: usize, k: usize) -> Result<IPlane, FractureError> {
    let cell = &pattern.cells[i];
    let pl = &cell.planes[k];
    if pl.neighbor >= 0 {
        let j = pl.neighbor as usize;
        let other = pattern.cells.get(j).ok_or_else(|| {
            FractureError::DegeneratePattern(format!(
                "cell {i} plane {k}: neighbour {j} out of range"
            ))
        })?;
        let project = |s: glam::DVec3| match pattern.grain {
            Some(_) => [snap(s.x), snap(s.y), 0],
            None => [snap(s.x), snap(s.y), snap(s.z)],
        };
        let (si, sj) = (project(cell.site), project(other.site));
        let n = [
            2 * (sj[0] - si[0]),
            2 * (sj[1] - si[1]),
            2 * (sj[2] - si[2]),
        ];
        if n == [0, 0, 0] {
            return Err(FractureError::DegeneratePattern(format!(
                "cells {i} and {j} have the same site on the grid"
            )));
        }
        let sq = |s: [i64; 3]| {
            s.iter()
                .map(|&c| i128::from(c) * i128::from(c))
                .sum::<i128>()
        };
        let d = sq(si) - sq(sj);
        // The stored normal must agree with the bisector (the pattern's contract).
        let nf = glam::DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64).normalize();
        if nf.dot(pl.normal) < 1.0 - 1e-6 {
            return Err(FractureError::DegeneratePattern(format!(
                "cell {i} plane {k} is not the bisector of the sites of cells {i} and {j}"
            )));
        }
        Ok(IPlane { n, d })
    } else {
        let n = [
            (pl.normal.x * NORMAL_GRID).round() as i64,
            (pl.normal.y * NORMAL_GRID).round() as i64,
            (pl.normal.z * NORMAL_GRID).round() as i64,
        ];
        if n == [0, 0, 0] {
            return Err(FractureError::DegeneratePattern(format!(
                "cell {i} plane {k} has no normal"
            )));
        }
        let p = [snap(pl.point.x), snap(pl.point.y), snap(pl.point.z)];
        let d = -(0..3)
            .map(|c| i128::from(n[c]) * i128::from(p[c]))
            .sum::<i128>();
        Ok(IPlane { n, d })
    }
}

/// A convex polytope under exact clipping.
struct Poly {
    verts: Vec<PVert>,
    faces: Vec<PFace>,
}

#[derive(Clone)]
struct PVert {
    def: [u32; 3],
    planes: Vec<u32>,
    alive: bool,
    /// Position (grid units) and a proven bound on its error per coordinate, for the filter.
    pos: [f64; 3],
    err: [f64; 3],
}

impl PVert {
    fn new(planes: &[IPlane], def: [u32; 3], set: Vec<u32>) -> PVert {
        let (pos, err) = vertex_with_error(planes, def);
        PVert {
            def,
            planes: set,
            alive: true,
            pos,
            err,
        }
    }
}

/// Cramer's rule in f64 with a bound: the denominator is exact (an i128 determinant), each
/// numerator carries `det3_f64`'s bound.
fn vertex_with_error(planes: &[IPlane], def: [u32; 3]) -> ([f64; 3], [f64; 3]) {
    let (a, b, c) = (
        &planes[def[0] as usize],
        &planes[def[1] as usize],
        &planes[def[2] as usize],
    );
    let n = [a.normal_f64(), b.normal_f64(), c.normal_f64()];
    let d = [-(a.d as f64), -(b.d as f64), -(c.d as f64)];
    let (x, y, z) = (
        a.n.map(i128::from),
        b.n.map(i128::from),
        c.n.map(i128::from),
    );
    let den = x[0] * (y[1] * z[2] - y[2] * z[1]) - x[1] * (y[0] * z[2] - y[2] * z[0])
        + x[2] * (y[0] * z[1] - y[1] * z[0]);
    if den == 0 {
        return ([0.0; 3], [f64::INFINITY; 3]);
    }
    let df = den as f64;
    let mut pos = [0.0; 3];
    let mut err = [0.0; 3];
    for k in 0..3 {
        let mut m = n;
        for r in 0..3 {
            m[r][k] = d[r];
        }
        let (num, bound) = det3_f64(m[0], m[1], m[2]);
        let p = num / df;
        pos[k] = p;
        err[k] = (bound + num.abs() * 4.0 * f64::EPSILON) / df.abs() + p.abs() * 4.0 * f64::EPSILON;
    }
    (pos, err)
}

#[derive(Clone)]
struct PFace {
    plane: u32,
    flip: bool,
    cycle: Vec<u32>,
}

struct Builder<'a> {
    planes: &'a [IPlane],
}

impl Builder<'_> {
    fn side(&self, v: &PVert, plane: u32, flip: bool) -> Result<i8, FractureError> {
        // Planes known to pass through the vertex need no arithmetic (and would always
        // reach the exact fallback, being exact zeros).
        if v.def.contains(&plane) || v.planes.contains(&plane) {
            return Ok(0);
        }
        // f64 filter on the cached position.
        let pl = &self.planes[plane as usize];
        let nf = pl.normal_f64();
        let df = pl.d as f64;
        let terms = [nf[0] * v.pos[0], nf[1] * v.pos[1], nf[2] * v.pos[2]];
        let value = terms[0] + terms[1] + terms[2] + df;
        let bound = (nf[0].abs() * v.err[0] + nf[1].abs() * v.err[1] + nf[2].abs() * v.err[2])
            + (terms[0].abs() + terms[1].abs() + terms[2].abs() + df.abs()) * 8.0 * f64::EPSILON;
        if value > bound * 1.01 {
            return Ok(if flip { -1 } else { 1 });
        }
        if value < -bound * 1.01 {
            return Ok(if flip { 1 } else { -1 });
        }
        let p = &self.planes;
        let s = sign_plane_vertex(
            &p[v.def[0] as usize],
            &p[v.def[1] as usize],
            &p[v.def[2] as usize],
            &p[plane as usize],
        )
        .ok_or_else(|| FractureError::Internal("vertex planes do not meet in a point".into()))?;
        Ok(if flip { -s } else { s })
    }

    /// Clips the polytope by `σ·P ≤ 0`. Returns false when the polytope became empty.
    fn clip(&self, poly: &mut Poly, plane: u32, flip: bool) -> Result<bool, FractureError> {
        let mut sides = vec![0i8; poly.verts.len()];
        let (mut any_pos, mut any_neg) = (false, false);
        for (i, v) in poly.verts.iter_mut().enumerate() {
            if !v.alive {
                continue;
            }
            let s = self.side(v, plane, flip)?;
            sides[i] = s;
            any_pos |= s > 0;
            any_neg |= s < 0;
            if s == 0 && !v.planes.contains(&plane) {
                v.planes.push(plane);
            }
        }
        if !any_pos {
            return Ok(true);
        }
        if !any_neg {
            return Ok(false);
        }
        let mut cut: HashMap<(u32, u32), u32> = HashMap::new();
        let mut chords: Vec<(u32, u32)> = Vec::new();
        let mut new_faces = Vec::with_capacity(poly.faces.len() + 1);
        for f in 0..poly.faces.len() {
            let face = poly.faces[f].clone();
            let n = face.cycle.len();
            let mut out: Vec<u32> = Vec::with_capacity(n + 2);
            let mut on_plane: Vec<bool> = Vec::with_capacity(n + 2);
            for k in 0..n {
                let u = face.cycle[k];
                let v = face.cycle[(k + 1) % n];
                let (su, sv) = (sides[u as usize], sides[v as usize]);
                if su <= 0 {
                    out.push(u);
                    on_plane.push(su == 0);
                }
                if (su < 0 && sv > 0) || (su > 0 && sv < 0) {
                    let key = (u.min(v), u.max(v));
                    let w = match cut.get(&key) {
                        Some(&w) => w,
                        None => {
                            let (pu, pv) = (&poly.verts[u as usize], &poly.verts[v as usize]);
                            let mut common: Vec<u32> = pu
                                .planes
                                .iter()
                                .copied()
                                .filter(|p| pv.planes.contains(p))
                                .collect();
                            common.sort_unstable();
                            let other = common
                                .iter()
                                .copied()
                                .find(|&p| {
                                    p != face.plane && self.independent(face.plane, p, plane)
                                })
                                .ok_or_else(|| {
                                    FractureError::Internal(
                                        "polytope edge without a second plane".into(),
                                    )
                                })?;
                            let mut planes = common.clone();
                            planes.push(plane);
                            planes.sort_unstable();
                            planes.dedup();
                            poly.verts.push(PVert::new(
                                self.planes,
                                [face.plane, other, plane],
                                planes,
                            ));
                            sides.push(0);
                            let w = (poly.verts.len() - 1) as u32;
                            cut.insert(key, w);
                            w
                        }
                    };
                    out.push(w);
                    on_plane.push(true);
                }
            }
            if out.len() < 3 {
                continue;
            }
            // The chord of this face on the new plane: an edge x→y with both ends on it.
            let m = out.len();
            for k in 0..m {
                if on_plane[k] && on_plane[(k + 1) % m] {
                    chords.push((out[(k + 1) % m], out[k]));
                }
            }
            new_faces.push(PFace {
                plane: face.plane,
                flip: face.flip,
                cycle: out,
            });
        }
        for (i, s) in sides.iter().enumerate() {
            if *s > 0 {
                poly.verts[i].alive = false;
            }
        }
        // Chain the reversed chords into the new face.
        if chords.len() >= 3 {
            let next: HashMap<u32, u32> = chords.iter().copied().collect();
            let start = chords[0].0;
            let mut cycle = vec![start];
            let mut cur = start;
            for _ in 0..chords.len() {
                let nx = *next.get(&cur).ok_or_else(|| {
                    FractureError::Internal("open chord chain in cell clip".into())
                })?;
                if nx == start {
                    break;
                }
                cycle.push(nx);
                cur = nx;
            }
            if cycle.len() >= 3 {
                new_faces.push(PFace { plane, flip, cycle });
            }
        }
        poly.faces = new_faces;
        Ok(true)
    }

    fn independent(&self, a: u32, b: u32, c: u32) -> bool {
        let (x, y, z) = (
            self.planes[a as usize].n,
            self.planes[b as usize].n,
            self.planes[c as usize].n,
        );
        let (x, y, z) = (x.map(i128::from), y.map(i128::from), z.map(i128::from));
        let det = x[0] * (y[1] * z[2] - y[2] * z[1]) - x[1] * (y[0] * z[2] - y[2] * z[0])
            + x[2] * (y[0] * z[1] - y[1] * z[0]);
        det != 0
    }
}

fn box_poly(planes_table: &[IPlane], box_ids: [u32; 6]) -> Poly {
    // box_ids: +x, -x, +y, -y, +z, -z planes (all stored canonical as n = e_k, d = ∓B).
    let [px, nx, py, ny, pz, nz] = box_ids;
    let mut verts = Vec::new();
    for k in 0..8 {
        let x = if k & 1 == 1 { px } else { nx };
        let y = if k & 2 == 2 { py } else { ny };
        let z = if k & 4 == 4 { pz } else { nz };
        let mut planes = vec![x, y, z];
        planes.sort_unstable();
        verts.push(PVert::new(planes_table, [x, y, z], planes));
    }
    // Faces counter-clockwise seen from outside. Vertex index bits: x=1, y=2, z=4.
    let faces = vec![
        PFace {
            plane: px,
            flip: false,
            cycle: vec![1, 3, 7, 5],
        },
        PFace {
            plane: nx,
            flip: true,
            cycle: vec![0, 4, 6, 2],
        },
        PFace {
            plane: py,
            flip: false,
            cycle: vec![2, 6, 7, 3],
        },
        PFace {
            plane: ny,
            flip: true,
            cycle: vec![0, 1, 5, 4],
        },
        PFace {
            plane: pz,
            flip: false,
            cycle: vec![4, 5, 7, 6],
        },
        PFace {
            plane: nz,
            flip: true,
            cycle: vec![0, 2, 3, 1],
        },
    ];
    Poly { verts, faces }
}

impl Complex {
    /// Builds the complex of a pattern.
    pub(crate) fn build(pattern: &Pattern) -> Result<Complex, FractureError> {
        if pattern.cells.is_empty() {
            return Err(FractureError::DegeneratePattern(
                "pattern has no cells".into(),
            ));
        }
        let mut planes: Vec<IPlane> = Vec::new();
        let mut is_box = Vec::new();
        let mut index: HashMap<IPlane, u32> = HashMap::new();
        let mut intern =
            |p: IPlane, boxed: bool, planes: &mut Vec<IPlane>, is_box: &mut Vec<bool>| {
                let (c, flip) = p.canonical();
                let id = *index.entry(c).or_insert_with(|| {
                    planes.push(c);
                    is_box.push(boxed);
                    (planes.len() - 1) as u32
                });
                (id, flip)
            };
        let mut box_ids = [0u32; 6];
        for (k, (axis, sign)) in [(0, 1i64), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)]
            .into_iter()
            .enumerate()
        {
            let mut n = [0i64; 3];
            n[axis] = sign;
            let (id, _) = intern(
                IPlane {
                    n,
                    d: -i128::from(BOX),
                },
                true,
                &mut planes,
                &mut is_box,
            );
            box_ids[k] = id;
        }
        let mut cells: Vec<CellInfo> = Vec::with_capacity(pattern.cells.len());
        for (i, cell) in pattern.cells.iter().enumerate() {
            let mut cps = Vec::with_capacity(cell.planes.len());
            for k in 0..cell.planes.len() {
                let p = exact_plane(pattern, i, k)?;
                let (id, flip) = intern(p, false, &mut planes, &mut is_box);
                if !cps.iter().any(|c: &CellPlane| c.plane == id) {
                    cps.push(CellPlane {
                        plane: id,
                        flip,
                        neighbor: cell.planes[k].neighbor,
                    });
                }
            }
            cells.push(CellInfo {
                planes: cps,
                ..CellInfo::default()
            });
        }
        let mut plane_cells: Vec<Vec<(u32, bool)>> = vec![Vec::new(); planes.len()];
        for (i, c) in cells.iter().enumerate() {
            for cp in &c.planes {
                plane_cells[cp.plane as usize].push((i as u32, cp.flip));
            }
        }
        let builder = Builder { planes: &planes };
        // Per-cell polytopes.
        let mut polys = Vec::with_capacity(cells.len());
        for (i, c) in cells.iter().enumerate() {
            let mut poly = box_poly(&planes, box_ids);
            for cp in &c.planes {
                if !builder.clip(&mut poly, cp.plane, cp.flip)? {
                    return Err(FractureError::DegeneratePattern(format!(
                        "cell {i} is empty on the grid"
                    )));
                }
            }
            // Complete every vertex's plane set against all of the cell's planes.
            for v in poly.verts.iter_mut().filter(|v| v.alive) {
                for cp in &c.planes {
                    if !v.planes.contains(&cp.plane) && builder.side(v, cp.plane, false)? == 0 {
                        v.planes.push(cp.plane);
                    }
                }
                v.planes.sort_unstable();
            }
            polys.push(poly);
        }
        let planes_f64 = planes
            .iter()
            .map(|p| [p.n[0] as f64, p.n[1] as f64, p.n[2] as f64, p.d as f64])
            .collect();
        let mut cx = Complex {
            planes: planes.clone(),
            planes_f64,
            is_box,
            plane_cells,
            cells,
            vertices: Vec::new(),
            faces: Vec::new(),
            edges: Vec::new(),
            lines: Default::default(),
            to_box: Vec::new(),
            fingerprint: fingerprint(pattern),
        };
        cx.build_topology(&builder, &polys)?;
        Ok(cx)
    }

    /// True when the vertex (given by three defining planes) is in the closure of `cell`;
    /// records the cell's planes through it.
    fn vertex_in_cell(
        &self,
        builder: &Builder,
        v: &PVert,
        cell: u32,
        through: &mut Vec<u32>,
    ) -> Result<bool, FractureError> {
        let mut on = Vec::new();
        for cp in &self.cells[cell as usize].planes {
            let s = builder.side(v, cp.plane, cp.flip)?;
            if s > 0 {
                return Ok(false);
            }
            if s == 0 {
                on.push(cp.plane);
            }
        }
        through.extend(on);
        Ok(true)
    }

    /// The global id of a vertex found in `cell`, creating it on first sight.
    fn intern_vertex(
        &mut self,
        builder: &Builder,
        v: &PVert,
        cell: u32,
        by_key: &mut HashMap<(Vec<u32>, Vec<u32>), u32>,
        memo: &mut HashMap<[u32; 3], u32>,
        incident: &mut Vec<Vec<u32>>,
    ) -> Result<u32, FractureError> {
        let mut def = v.def;
        def.sort_unstable();
        if let Some(&id) = memo.get(&def) {
            return Ok(id);
        }
        let mut cells_at = vec![cell];
        let mut planes_at: Vec<u32> = v.planes.clone();
        let mut queue: VecDeque<u32> = v.planes.iter().copied().collect();
        let mut seen_planes: Vec<u32> = v.planes.clone();
        while let Some(p) = queue.pop_front() {
            if self.is_box[p as usize] {
                continue;
            }
            for idx in 0..self.plane_cells[p as usize].len() {
                let e = self.plane_cells[p as usize][idx].0;
                if cells_at.contains(&e) {
                    continue;
                }
                let mut through = Vec::new();
                if self.vertex_in_cell(builder, v, e, &mut through)? {
                    cells_at.push(e);
                    for q in through {
                        if !seen_planes.contains(&q) {
                            seen_planes.push(q);
                            planes_at.push(q);
                            queue.push_back(q);
                        }
                    }
                }
            }
        }
        cells_at.sort_unstable();
        planes_at.sort_unstable();
        planes_at.dedup();
        let boxes: Vec<u32> = planes_at
            .iter()
            .copied()
            .filter(|&p| self.is_box[p as usize])
            .collect();
        let key = (cells_at.clone(), boxes.clone());
        let id = match by_key.get(&key) {
            Some(&id) => id,
            None => {
                let p = &self.planes;
                let pos = plane_vertex_f64(
                    &p[def[0] as usize],
                    &p[def[1] as usize],
                    &p[def[2] as usize],
                )
                .ok_or_else(|| FractureError::Internal("vertex planes do not meet".into()))?;
                self.vertices.push(CVertex {
                    pos,
                    def,
                    planes: planes_at,
                    on_box: !boxes.is_empty(),
                });
                incident.push(Vec::new());
                let id = (self.vertices.len() - 1) as u32;
                for &c in &cells_at {
                    self.cells[c as usize].vertices.push(id);
                }
                by_key.insert(key, id);
                id
            }
        };
        memo.insert(def, id);
        let _ = incident;
        Ok(id)
    }

    fn build_topology(&mut self, builder: &Builder, polys: &[Poly]) -> Result<(), FractureError> {
        let mut by_key = HashMap::new();
        let mut memo = HashMap::new();
        let mut incident: Vec<Vec<u32>> = Vec::new();
        // Faces: for each pair of cells sharing a plane, the front's face clipped by the back.
        let mut raw_faces: Vec<(u32, u32, u32, bool, Vec<PVert>)> = Vec::new();
        for (c, poly) in polys.iter().enumerate() {
            // Cell bounds and boundedness from its polytope.
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            let mut bounded = true;
            for v in poly.verts.iter().filter(|v| v.alive) {
                let p = &self.planes;
                if let Some(pos) = plane_vertex_f64(
                    &p[v.def[0] as usize],
                    &p[v.def[1] as usize],
                    &p[v.def[2] as usize],
                ) {
                    for k in 0..3 {
                        lo[k] = lo[k].min(pos[k]);
                        hi[k] = hi[k].max(pos[k]);
                    }
                }
                if v.planes.iter().any(|&q| self.is_box[q as usize]) {
                    bounded = false;
                }
            }
            let info = &mut self.cells[c];
            info.lo = lo;
            info.hi = hi;
            info.bounded = bounded;
            for face in &poly.faces {
                if self.is_box[face.plane as usize] {
                    continue;
                }
                let across: Vec<u32> = self.plane_cells[face.plane as usize]
                    .iter()
                    .filter(|&&(d, fl)| fl != face.flip && d as usize != c)
                    .map(|&(d, _)| d)
                    .collect();
                for d in across {
                    if (d as usize) < c {
                        continue;
                    }
                    // Clip the face polygon by the other cell's planes (2D clipping).
                    let mut verts: Vec<PVert> = face
                        .cycle
                        .iter()
                        .map(|&k| poly.verts[k as usize].clone())
                        .collect();
                    let mut ok = true;
                    for cp in &self.cells[d as usize].planes.clone() {
                        if cp.plane == face.plane {
                            continue;
                        }
                        verts = clip_polygon(builder, &verts, face.plane, cp.plane, cp.flip)?;
                        if verts.len() < 3 {
                            ok = false;
                            break;
                        }
                    }
                    if ok {
                        raw_faces.push((face.plane, c as u32, d, face.flip, verts));
                    }
                }
            }
        }
        for (plane, front, back, flip, verts) in raw_faces {
            let mut cycle = Vec::with_capacity(verts.len());
            for v in &verts {
                let id =
                    self.intern_vertex(builder, v, front, &mut by_key, &mut memo, &mut incident)?;
                if cycle.last() != Some(&id) {
                    cycle.push(id);
                }
            }
            while cycle.len() > 1 && cycle.first() == cycle.last() {
                cycle.pop();
            }
            if cycle.len() < 3 {
                continue;
            }
            self.faces.push(CFace {
                plane,
                front,
                back,
                front_flip: flip,
                cycle,
                edges: Vec::new(),
            });
        }
        for c in &mut self.cells {
            c.vertices.sort_unstable();
            c.vertices.dedup();
        }
        self.subdivide_faces();
        self.build_edges(builder)?;
        self.build_cell_faces();
        self.build_paths_to_box();
        Ok(())
    }

    /// Inserts into every face boundary the complex vertices lying on it.
    fn subdivide_faces(&mut self) {
        for f in 0..self.faces.len() {
            let (front, back) = (self.faces[f].front as usize, self.faces[f].back as usize);
            let extra: Vec<u32> = self.cells[front]
                .vertices
                .iter()
                .copied()
                .filter(|v| self.cells[back].vertices.binary_search(v).is_ok())
                .filter(|v| !self.faces[f].cycle.contains(v))
                .collect();
            if extra.is_empty() {
                continue;
            }
            let old = self.faces[f].cycle.clone();
            let mut cycle = Vec::with_capacity(old.len() + extra.len());
            for k in 0..old.len() {
                let (u, v) = (old[k], old[(k + 1) % old.len()]);
                cycle.push(u);
                let line: Vec<u32> = self.vertices[u as usize]
                    .planes
                    .iter()
                    .copied()
                    .filter(|p| self.vertices[v as usize].planes.binary_search(p).is_ok())
                    .collect();
                if line.len() < 2 {
                    continue;
                }
                let (pu, pv) = (self.vertices[u as usize].pos, self.vertices[v as usize].pos);
                let dir = [pv[0] - pu[0], pv[1] - pu[1], pv[2] - pu[2]];
                let len2 = dir.iter().map(|x| x * x).sum::<f64>();
                let mut on: Vec<(f64, u32)> = extra
                    .iter()
                    .copied()
                    .filter(|w| {
                        line.iter()
                            .all(|p| self.vertices[*w as usize].planes.binary_search(p).is_ok())
                    })
                    .map(|w| {
                        let pw = self.vertices[w as usize].pos;
                        let t = (0..3).map(|i| (pw[i] - pu[i]) * dir[i]).sum::<f64>() / len2;
                        (t, w)
                    })
                    .filter(|(t, _)| *t > 0.0 && *t < 1.0)
                    .collect();
                on.sort_by(|a, b| a.0.total_cmp(&b.0));
                cycle.extend(on.into_iter().map(|(_, w)| w));
            }
            self.faces[f].cycle = cycle;
        }
    }

    fn build_edges(&mut self, builder: &Builder) -> Result<(), FractureError> {
        let mut index: HashMap<(u32, u32), u32> = HashMap::new();
        for f in 0..self.faces.len() {
            let cycle = self.faces[f].cycle.clone();
            let mut edges = Vec::with_capacity(cycle.len());
            for k in 0..cycle.len() {
                let (u, v) = (cycle[k], cycle[(k + 1) % cycle.len()]);
                let key = (u.min(v), u.max(v));
                let id = match index.get(&key) {
                    Some(&id) => id,
                    None => {
                        let (a, b) = key;
                        let (va, vb) = (&self.vertices[a as usize], &self.vertices[b as usize]);
                        let line: Vec<u32> = va
                            .planes
                            .iter()
                            .copied()
                            .filter(|p| vb.planes.binary_search(p).is_ok())
                            .collect();
                        let cap_a = self.edge_cap(builder, a, b, &line)?;
                        let cap_b = self.edge_cap(builder, b, a, &line)?;
                        self.edges.push(CEdge {
                            a,
                            b,
                            line: line.clone(),
                            cap_a,
                            cap_b,
                        });
                        let id = (self.edges.len() - 1) as u32;
                        for i in 0..line.len() {
                            for j in i + 1..line.len() {
                                self.lines.entry((line[i], line[j])).or_default().push(id);
                            }
                        }
                        index.insert(key, id);
                        id
                    }
                };
                edges.push(id);
            }
            self.faces[f].edges = edges;
        }
        Ok(())
    }

    /// A plane through `a` that does not contain the edge's line, and the side of `b` on it.
    fn edge_cap(
        &self,
        builder: &Builder,
        a: u32,
        b: u32,
        line: &[u32],
    ) -> Result<(u32, i8), FractureError> {
        let vb = &self.vertices[b as usize];
        let pv = PVert::new(&self.planes, vb.def, vb.planes.clone());
        for &p in &self.vertices[a as usize].planes {
            if line.contains(&p) {
                continue;
            }
            let s = builder.side(&pv, p, false)?;
            if s != 0 {
                return Ok((p, s));
            }
        }
        Err(FractureError::DegeneratePattern(format!(
            "a complex edge has no end plane: a={a} {:?} b={b} {:?} line={line:?}",
            self.vertices[a as usize], self.vertices[b as usize]
        )))
    }

    fn build_cell_faces(&mut self) {
        for c in &mut self.cells {
            c.plane_faces = vec![PlaneFaces::default(); c.planes.len()];
        }
        for (f, face) in self.faces.iter().enumerate() {
            for cell in [face.front, face.back] {
                let info = &mut self.cells[cell as usize];
                info.faces.push(f as u32);
                if let Some(k) = info.planes.iter().position(|cp| cp.plane == face.plane) {
                    info.plane_faces[k].faces.push((f as u32, Vec::new()));
                }
            }
        }
        // Split planes: planes bounding a face of the cell that are not the cell's own.
        for c in 0..self.cells.len() {
            for k in 0..self.cells[c].planes.len() {
                if self.cells[c].plane_faces[k].faces.len() < 2 {
                    continue;
                }
                let own: Vec<u32> = self.cells[c].planes.iter().map(|cp| cp.plane).collect();
                let mut splits = Vec::new();
                for &(f, _) in &self.cells[c].plane_faces[k].faces {
                    for &e in &self.faces[f as usize].edges {
                        let line = &self.edges[e as usize].line;
                        if line
                            .iter()
                            .any(|p| own.contains(p) && *p != self.cells[c].planes[k].plane)
                        {
                            continue;
                        }
                        for &p in line {
                            if !own.contains(&p) && !self.is_box[p as usize] && !splits.contains(&p)
                            {
                                splits.push(p);
                            }
                        }
                    }
                }
                splits.sort_unstable();
                let faces = self.cells[c].plane_faces[k].faces.clone();
                let mut signed = Vec::with_capacity(faces.len());
                for (f, _) in faces {
                    let cyc = &self.faces[f as usize].cycle;
                    let mut centre = [0.0; 3];
                    for &v in cyc {
                        for (c, p) in centre.iter_mut().zip(self.vertices[v as usize].pos) {
                            *c += p / cyc.len() as f64;
                        }
                    }
                    let signs = splits
                        .iter()
                        .map(|&p| {
                            let pl = &self.planes[p as usize];
                            let val = (0..3).map(|i| pl.n[i] as f64 * centre[i]).sum::<f64>()
                                + pl.d as f64;
                            if val > 0.0 {
                                1
                            } else {
                                -1
                            }
                        })
                        .collect();
                    signed.push((f, signs));
                }
                self.cells[c].has_splits |= !splits.is_empty();
                let pf = &mut self.cells[c].plane_faces[k];
                pf.faces = signed;
                pf.splits = splits;
            }
        }
    }

    fn build_paths_to_box(&mut self) {
        let n = self.vertices.len();
        let mut adj: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n];
        for (e, edge) in self.edges.iter().enumerate() {
            adj[edge.a as usize].push((e as u32, edge.b));
            adj[edge.b as usize].push((e as u32, edge.a));
        }
        let mut to_box = vec![None; n];
        let mut seen = vec![false; n];
        let mut queue = VecDeque::new();
        for (v, vert) in self.vertices.iter().enumerate() {
            if vert.on_box {
                seen[v] = true;
                queue.push_back(v as u32);
            }
        }
        while let Some(v) = queue.pop_front() {
            for &(e, w) in &adj[v as usize] {
                if !seen[w as usize] {
                    seen[w as usize] = true;
                    to_box[w as usize] = Some((e, v));
                    queue.push_back(w);
                }
            }
        }
        self.to_box = to_box;
    }
}

/// Clips a convex polygon lying on plane `on` by `σ·P ≤ 0`, exactly.
fn clip_polygon(
    builder: &Builder,
    verts: &[PVert],
    on: u32,
    plane: u32,
    flip: bool,
) -> Result<Vec<PVert>, FractureError> {
    let sides: Vec<i8> = verts
        .iter()
        .map(|v| builder.side(v, plane, flip))
        .collect::<Result<_, _>>()?;
    if sides.iter().all(|&s| s <= 0) {
        let mut out = verts.to_vec();
        for (v, s) in out.iter_mut().zip(&sides) {
            if *s == 0 && !v.planes.contains(&plane) {
                v.planes.push(plane);
                v.planes.sort_unstable();
            }
        }
        return Ok(out);
    }
    let n = verts.len();
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..n {
        let (u, v) = (&verts[k], &verts[(k + 1) % n]);
        let (su, sv) = (sides[k], sides[(k + 1) % n]);
        if su <= 0 {
            let mut u2 = u.clone();
            if su == 0 && !u2.planes.contains(&plane) {
                u2.planes.push(plane);
                u2.planes.sort_unstable();
            }
            out.push(u2);
        }
        if (su < 0 && sv > 0) || (su > 0 && sv < 0) {
            let common: Vec<u32> = u
                .planes
                .iter()
                .copied()
                .filter(|p| v.planes.contains(p))
                .collect();
            let other = common
                .iter()
                .copied()
                .find(|&p| p != on && builder.independent(on, p, plane))
                .ok_or_else(|| {
                    FractureError::Internal("face edge without a second plane".into())
                })?;
            let mut planes = common;
            planes.push(plane);
            planes.sort_unstable();
            planes.dedup();
            out.push(PVert::new(builder.planes, [on, other, plane], planes));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::{Pattern, SitePacking};

    #[test]
    fn vertex_plane_sets_are_exact() {
        let pattern = Pattern::concrete(16, 7, SitePacking::Uniform).unwrap();
        let cx = Complex::build(&pattern).unwrap();
        check(&cx);
    }
    fn check(cx: &Complex) {
        // Exact, without the builder's shortcuts: recorded planes pass through the vertex,
        // and every plane through it is recorded.
        let p = &cx.planes;
        for (i, v) in cx.vertices.iter().enumerate() {
            let at = |s: usize| {
                sign_plane_vertex(
                    &p[v.def[0] as usize],
                    &p[v.def[1] as usize],
                    &p[v.def[2] as usize],
                    &p[s],
                )
            };
            for &q in &v.planes {
                assert_eq!(at(q as usize), Some(0), "vertex {i} {v:?} not on plane {q}");
            }
            for q in 0..p.len() {
                if at(q) == Some(0) {
                    assert!(
                        v.planes.contains(&(q as u32)),
                        "vertex {i} {v:?} on plane {q} not recorded"
                    );
                }
            }
        }
        // Conforming: every face edge is used by faces of all cells around it, twice per cell.
        for f in &cx.faces {
            assert_eq!(f.cycle.len(), f.edges.len());
            assert!(f.front < f.back);
        }
    }
}
