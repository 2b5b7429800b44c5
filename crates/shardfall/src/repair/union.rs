//! Union of closed components that cross each other.
//!
//! A repaired scan or model often consists of closed parts that pass through each other
//! (a teapot's spout and handle entering its body, interpenetrating boxes of a CAD
//! export). Fractured as they are, the overlap counts once per part: fragments overlap
//! and the mass is too large. [`union_crossing_components`] replaces the parts by the
//! boundary of their union, the solid where the winding number is at least 1:
//!
//! 1. Every pair of triangles of different positive components whose boxes meet is
//!    tested with exact orientation predicates (`robust::orient3d`); a crossing gives a
//!    segment between two points, each an edge of one triangle through the other. A
//!    point is keyed by that edge and that triangle, so the two triangles of the edge and
//!    the triangle it pierces all use one computed position, bit for bit.
//! 2. Every crossed triangle is re-triangulated with its points and segments as
//!    constraints (spade's constrained Delaunay triangulation in the triangle's
//!    projection on its dominant plane), adding no other vertex.
//! 3. The surface is split into regions bounded by the intersection curves; a region is
//!    kept when the winding number of the other components at it is 0 (outside them) and
//!    dropped when it is 1 or more (inside another part).
//!
//! Three parts meeting give a point where three triangles' planes meet, shared by the
//! three. Exact coincidences (a vertex on another part's face plane, an edge through
//! another edge, coplanar faces: common in real models, whose parts often share a
//! symmetry plane) are not resolved symbolically: the whole construction is retried with
//! every part moved by its own tiny offset (10⁻⁶, 10⁻⁵, 10⁻⁴ of the size; reported as
//! [`UnionReport::perturbation`]) until the contacts are in general position, else
//! [`UnionError`] and the caller keeps the parts as they are. Components of negative
//! volume (cavities) are left alone, and one that meets the crossing parts stops the
//! union. The result is checked closed before it is returned.

use std::collections::HashMap;
use std::hash::BuildHasherDefault;

use crate::clip::FxHasher;

/// Hash map and set with the cutter's fast deterministic hasher.
type Map<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;
type Set<K> = std::collections::HashSet<K, BuildHasherDefault<FxHasher>>;

use glam::{DVec2, DVec3};
use robust::{orient3d, Coord3D};
use serde::Serialize;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use crate::math::union_find;
use crate::mesh::Mesh;
use crate::mesh::Topology;
use crate::winding::WindingNumber;

/// What [`union_crossing_components`] did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct UnionReport {
    /// Closed components of positive volume whose boxes meet another's.
    pub components: usize,
    /// Pairs of triangles (of different components) that cross.
    pub crossing_pairs: usize,
    /// Triangles re-triangulated along intersection curves.
    pub triangles_split: usize,
    /// Output triangles dropped as inside another component.
    pub triangles_dropped: usize,
    /// Components wholly inside another (no crossing), dropped whole.
    pub components_inside: usize,
    /// How far (metres) each part was moved to put degenerate contacts in general
    /// position; 0 when none was needed.
    pub perturbation: f64,
}

/// The union of the crossing components: the mesh and what was done.
#[derive(Clone, Debug, PartialEq)]
pub struct United {
    /// The mesh with every crossing component replaced by its share of the union's
    /// boundary; other components unchanged.
    pub mesh: Mesh,
    /// What was done.
    pub report: UnionReport,
}

/// Why the union could not be formed (the parts are then used as they are).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnionError {
    /// `triangle_components` does not give one component per triangle.
    #[error("triangle_components has {got} entries for {triangles} triangles")]
    ComponentCount {
        /// Entries given.
        got: usize,
        /// Triangles of the mesh.
        triangles: usize,
    },
    /// The components touch in a degenerate way (a vertex on another's face plane, an
    /// edge through another edge, coplanar faces, several parts crossing in one
    /// triangle), which this construction does not resolve.
    #[error("components touch degenerately: {0}")]
    Degenerate(&'static str),
    /// A crossed triangle could not be re-triangulated with its segments.
    #[error("a crossed triangle could not be re-triangulated: {0}")]
    Triangulation(&'static str),
    /// Inside or outside of a region could not be decided (its winding number is not
    /// near an integer: a component is not closed).
    #[error("a region's winding number ({0}) is not near an integer")]
    Ambiguous(f64),
    /// The result is not closed (a check of the construction, not of the input).
    #[error("the union is not closed")]
    NotClosed,
}

/// A new vertex: edge `(a, b)` (mesh vertices, `a < b`) through triangle `tri`, or the
/// point where three triangles of three components meet (ids ascending).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum P {
    Edge { a: u32, b: u32, tri: u32 },
    Triple([u32; 3]),
}

/// The crossing of two triangles (ids ascending) and its end points.
struct Seg {
    tris: [u32; 2],
    ends: [P; 2],
}

fn coord(p: DVec3) -> Coord3D<f64> {
    Coord3D {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

fn sign(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

/// Replaces closed components of `mesh` that cross each other by the boundary of their
/// union; `triangle_components` gives every triangle's component (as
/// [`Repaired::triangle_components`](super::Repaired::triangle_components)). `Ok(None)`
/// when no two positive components' boxes meet (nothing to do); the returned mesh keeps
/// vertex attributes, interpolated at the new vertices, and triangle surfaces.
///
/// # Errors
/// [`UnionError`]: a degenerate contact, a failed re-triangulation, an undecidable region
/// or an open result; the mesh is then best used as it is.
pub fn union_crossing_components(
    mesh: &Mesh,
    triangle_components: &[u32],
) -> Result<Option<United>, UnionError> {
    let n = mesh.triangle_count();
    if triangle_components.len() != n {
        return Err(UnionError::ComponentCount {
            got: triangle_components.len(),
            triangles: n,
        });
    }
    let retry =
        |e: &UnionError| matches!(e, UnionError::Degenerate(_) | UnionError::Triangulation(_));
    let mut last = match unite(mesh, triangle_components) {
        Err(e) if retry(&e) => e,
        other => return other,
    };
    // Real models are full of exact coincidences (parts sharing a symmetry plane, seams
    // on one axis) and near ones (a crossing within rounding of a corner). Each part is
    // moved by its own tiny offset, in a direction drawn per part, until the contacts
    // are in general position.
    let size = mesh
        .bounds()
        .map_or(0.0, |(lo, hi): (DVec3, DVec3)| (hi - lo).length());
    for (attempt, scale) in [1e-6, 1e-5, 1e-4].into_iter().enumerate() {
        let moved = perturbed(mesh, triangle_components, attempt as u64, scale * size);
        match unite(&moved, triangle_components) {
            Ok(Some(mut u)) => {
                u.report.perturbation = scale * size;
                return Ok(Some(u));
            }
            Err(e) if retry(&e) => last = e,
            other => return other,
        }
    }
    Err(last)
}

/// `mesh` with every component moved by an offset of length `dist` in a direction drawn
/// for that component; a vertex that components share is split, one copy each.
fn perturbed(mesh: &Mesh, comps: &[u32], attempt: u64, dist: f64) -> Mesh {
    let mut out = Mesh {
        positions: Vec::with_capacity(mesh.positions.len()),
        normals: mesh.normals.as_ref().map(|_| Vec::new()),
        uvs: mesh.uvs.as_ref().map(|_| Vec::new()),
        indices: Vec::with_capacity(mesh.indices.len()),
        surfaces: mesh.surfaces.clone(),
        materials: mesh.materials.clone(),
    };
    let mut copy: Map<(u32, u32), u32> = Map::default();
    let mut offsets: Map<u32, DVec3> = Map::default();
    for (t, tri) in mesh.indices.iter().enumerate() {
        let c = comps[t];
        let d = *offsets.entry(c).or_insert_with(|| {
            let seed = 0x756e_696f_6e00 ^ (attempt << 32) ^ u64::from(c);
            crate::math::rng::Rng::new(seed)
                .in_unit_ball()
                .normalize_or(DVec3::X)
                * dist
        });
        let ids = tri.map(|v| {
            *copy.entry((v, c)).or_insert_with(|| {
                out.positions.push(mesh.positions[v as usize] + d);
                if let (Some(dst), Some(src)) = (out.normals.as_mut(), mesh.normals.as_ref()) {
                    dst.push(src[v as usize]);
                }
                if let (Some(dst), Some(src)) = (out.uvs.as_mut(), mesh.uvs.as_ref()) {
                    dst.push(src[v as usize]);
                }
                (out.positions.len() - 1) as u32
            })
        });
        out.indices.push(ids);
    }
    out
}

fn unite(mesh: &Mesh, triangle_components: &[u32]) -> Result<Option<United>, UnionError> {
    let n = mesh.triangle_count();
    let ncomp = triangle_components
        .iter()
        .map(|&c| c as usize + 1)
        .max()
        .unwrap_or(0);
    if ncomp < 2 {
        return Ok(None);
    }
    // Per component: bounds and signed volume (about its first vertex).
    let mut lo = vec![DVec3::INFINITY; ncomp];
    let mut hi = vec![DVec3::NEG_INFINITY; ncomp];
    let mut origin: Vec<Option<DVec3>> = vec![None; ncomp];
    let mut vol = vec![0.0; ncomp];
    for (t, &c) in triangle_components.iter().enumerate() {
        let c = c as usize;
        let [p, q, r] = mesh.triangle(t);
        lo[c] = lo[c].min(p).min(q).min(r);
        hi[c] = hi[c].max(p).max(q).max(r);
        let o = *origin[c].get_or_insert(p);
        vol[c] += (p - o).dot((q - o).cross(r - o)) / 6.0;
    }
    let meets = |a: usize, b: usize| lo[a].cmple(hi[b]).all() && lo[b].cmple(hi[a]).all() && a != b;
    let positive: Vec<bool> = vol.iter().map(|&v| v > 0.0).collect();
    let taking: Vec<bool> = (0..ncomp)
        .map(|a| positive[a] && (0..ncomp).any(|b| positive[b] && meets(a, b)))
        .collect();
    if !taking.iter().any(|&x| x) {
        return Ok(None);
    }
    for (c, &pos) in positive.iter().enumerate() {
        if !pos && (0..ncomp).any(|b| taking[b] && meets(c, b)) {
            return Err(UnionError::Degenerate(
                "a cavity (negative component) meets crossing parts",
            ));
        }
    }
    // Vertices by position: a key names an edge by its end positions, so the two sides
    // of an attribute seam (two vertices at one position) share their crossing points.
    let canon: Vec<u32> = {
        let mut first: Map<[u64; 3], u32> = Map::default();
        mesh.positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                *first
                    .entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                    .or_insert(i as u32)
            })
            .collect()
    };
    let mut report = UnionReport {
        components: taking.iter().filter(|&&x| x).count(),
        ..UnionReport::default()
    };

    // 1. Crossing pairs, by a sweep over x of the triangles of taking components that
    // meet another taking component's box.
    let tri_box = |t: usize| {
        let [p, q, r] = mesh.triangle(t);
        (p.min(q).min(r), p.max(q).max(r))
    };
    let mut cand: Vec<(f64, u32)> = Vec::new();
    let mut boxes: Vec<(DVec3, DVec3)> = vec![(DVec3::ZERO, DVec3::ZERO); n];
    for t in 0..n {
        let c = triangle_components[t] as usize;
        if !taking[c] {
            continue;
        }
        let b = tri_box(t);
        let near = (0..ncomp)
            .any(|o| o != c && taking[o] && b.0.cmple(hi[o]).all() && lo[o].cmple(b.1).all());
        if near {
            boxes[t] = b;
            cand.push((b.0.x, t as u32));
        }
    }
    cand.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    // Crossings: segments, and the segments of every crossed triangle.
    let mut segments: Vec<Seg> = Vec::new();
    let mut per_tri: Map<u32, Vec<u32>> = Map::default();
    for i in 0..cand.len() {
        let t1 = cand[i].1 as usize;
        let b1 = boxes[t1];
        for &(x, t2) in &cand[i + 1..] {
            if x > b1.1.x {
                break;
            }
            let t2 = t2 as usize;
            if triangle_components[t1] == triangle_components[t2] {
                continue;
            }
            let b2 = boxes[t2];
            if !(b1.0.cmple(b2.1).all() && b2.0.cmple(b1.1).all()) {
                continue;
            }
            if let Some(ends) = crossing(mesh, &canon, t1, t2)? {
                let id = segments.len() as u32;
                let tris = [t1.min(t2) as u32, t1.max(t2) as u32];
                segments.push(Seg { tris, ends });
                per_tri.entry(t1 as u32).or_default().push(id);
                per_tri.entry(t2 as u32).or_default().push(id);
            }
        }
    }
    report.crossing_pairs = segments.len();
    let mut points: Map<P, DVec3> = Map::default();
    for seg in &segments {
        for k in seg.ends {
            points.entry(k).or_insert_with(|| pierce(mesh, k));
        }
    }
    // Triple points: two segments of one triangle, from two other components, crossing
    // inside it. Found from any of the three triangles, used by all three.
    let pair_seg: Map<[u32; 2], u32> = segments
        .iter()
        .enumerate()
        .map(|(i, s)| (s.tris, i as u32))
        .collect();
    let mut crossed: Vec<u32> = per_tri.keys().copied().collect();
    crossed.sort_unstable();
    let mut triples: std::collections::BTreeSet<[u32; 3]> = std::collections::BTreeSet::new();
    for &t in &crossed {
        let list = &per_tri[&t];
        if list.len() < 2 {
            continue;
        }
        let other = |s: u32| {
            let tr = segments[s as usize].tris;
            if tr[0] == t {
                tr[1]
            } else {
                tr[0]
            }
        };
        let project = projection(mesh, t as usize);
        let ends: Vec<[DVec2; 2]> = list
            .iter()
            .map(|&s| segments[s as usize].ends.map(|k| project(points[&k])))
            .collect();
        // A sweep over the projection's first axis: only segments whose boxes meet.
        let boxes: Vec<(DVec2, DVec2)> = ends
            .iter()
            .map(|e| (e[0].min(e[1]), e[0].max(e[1])))
            .collect();
        let mut by_x: Vec<usize> = (0..list.len()).collect();
        by_x.sort_by(|&a, &b| boxes[a].0.x.total_cmp(&boxes[b].0.x).then(a.cmp(&b)));
        for (i, &x) in by_x.iter().enumerate() {
            for &y in &by_x[i + 1..] {
                if boxes[y].0.x > boxes[x].1.x {
                    break;
                }
                if boxes[y].0.y > boxes[x].1.y || boxes[x].0.y > boxes[y].1.y {
                    continue;
                }
                let (oi, oj) = (other(list[x]), other(list[y]));
                if triangle_components[oi as usize] == triangle_components[oj as usize] {
                    continue;
                }
                if segments_cross(ends[x], ends[y])? {
                    let mut ids = [t, oi, oj];
                    ids.sort_unstable();
                    triples.insert(ids);
                }
            }
        }
    }
    // Each segment as a chain: its ends with the triple points on it between, in order.
    let mut inner: Vec<Vec<P>> = vec![Vec::new(); segments.len()];
    for &ids in &triples {
        let p = triple_point(mesh, ids)
            .ok_or(UnionError::Degenerate("three faces meet without a point"))?;
        points.insert(P::Triple(ids), p);
        for pair in [[ids[0], ids[1]], [ids[0], ids[2]], [ids[1], ids[2]]] {
            let s = pair_seg
                .get(&pair)
                .ok_or(UnionError::Degenerate("a triple point off a crossing"))?;
            inner[*s as usize].push(P::Triple(ids));
        }
    }
    let chains: Vec<Vec<P>> = segments
        .iter()
        .zip(inner)
        .map(|(seg, mut mid)| {
            let (a, b) = (points[&seg.ends[0]], points[&seg.ends[1]]);
            let along = |k: &P| (points[k] - a).dot(b - a);
            mid.sort_by(|x, y| along(x).total_cmp(&along(y)).then(x.cmp(y)));
            let mut chain = vec![seg.ends[0]];
            chain.extend(mid);
            chain.push(seg.ends[1]);
            chain
        })
        .collect();
    for chain in &chains {
        let (a, b) = (points[&chain[0]], points[&chain[chain.len() - 1]]);
        let along: Vec<f64> = chain.iter().map(|k| (points[k] - a).dot(b - a)).collect();
        if along.windows(2).any(|w| w[0] >= w[1]) {
            return Err(UnionError::Degenerate(
                "triple points out of order on a crossing",
            ));
        }
    }

    // 2. Output: unsplit triangles as they are; split ones re-triangulated. New vertices
    // are per key and component (attributes differ on the two sides).
    let mut out = Mesh {
        positions: mesh.positions.clone(),
        normals: mesh.normals.clone(),
        uvs: mesh.uvs.clone(),
        indices: Vec::with_capacity(n),
        surfaces: Vec::with_capacity(n),
        materials: mesh.materials.clone(),
    };
    let mut face_comp: Vec<u32> = Vec::with_capacity(n);
    let mut new_vertex: Map<(P, u32), u32> = Map::default();
    // Intersection edges (output vertex pairs, lower first): regions do not cross them.
    let mut curve: Set<(u32, u32)> = Set::default();
    let split = crossed;
    let is_split = {
        let mut v = vec![false; n];
        for &t in &split {
            v[t as usize] = true;
        }
        v
    };
    for t in 0..n {
        if is_split[t] {
            continue;
        }
        out.indices.push(mesh.indices[t]);
        out.surfaces.push(mesh.surfaces[t]);
        face_comp.push(triangle_components[t]);
    }
    for &t in &split {
        let t = t as usize;
        let comp = triangle_components[t];
        let list = &per_tri[&(t as u32)];
        let pieces: Vec<[P; 2]> = list
            .iter()
            .flat_map(|&s| chains[s as usize].windows(2).map(|w| [w[0], w[1]]))
            .collect();
        let faces = retriangulate(mesh, &canon, t, &pieces, &points)?;
        report.triangles_split += 1;
        let mut vid = |v: Vertex, out: &mut Mesh| -> u32 {
            match v {
                Vertex::Corner(i) => i,
                Vertex::New(k) => *new_vertex.entry((k, comp)).or_insert_with(|| {
                    let id = out.positions.len() as u32;
                    add_vertex(mesh, k, points[&k], triangle_components, comp, out);
                    id
                }),
            }
        };
        for f in &faces.tris {
            let ids = [
                vid(faces.vertices[f[0] as usize], &mut out),
                vid(faces.vertices[f[1] as usize], &mut out),
                vid(faces.vertices[f[2] as usize], &mut out),
            ];
            out.indices.push(ids);
            out.surfaces.push(mesh.surfaces[t]);
            face_comp.push(comp);
        }
        for s in &pieces {
            let a = vid(Vertex::New(s[0]), &mut out);
            let b = vid(Vertex::New(s[1]), &mut out);
            curve.insert((a.min(b), a.max(b)));
        }
    }

    // 3. Regions of taking components: faces joined across edges that are not on an
    // intersection curve.
    let nf = out.indices.len();
    let mut parent = union_find::singletons(nf);
    let mut first_of_edge: Map<(u32, u32), u32> = Map::default();
    for (f, tri) in out.indices.iter().enumerate() {
        if !taking[face_comp[f] as usize] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let e = (a.min(b), a.max(b));
            if curve.contains(&e) {
                continue;
            }
            match first_of_edge.get(&e) {
                Some(&g) => {
                    union_find::union(&mut parent, f as u32, g);
                }
                None => {
                    first_of_edge.insert(e, f as u32);
                }
            }
        }
    }
    // Per region, faces by decreasing area (a large face's centroid is far from other
    // surfaces); the first whose winding number is clearly an integer decides.
    let area = |f: usize| {
        let [a, b, c] = out.indices[f].map(|i| out.positions[i as usize]);
        (b - a).cross(c - a).length()
    };
    let mut region_faces: Map<u32, Vec<u32>> = Map::default();
    for f in 0..nf {
        if taking[face_comp[f] as usize] {
            let r = union_find::find(&mut parent, f as u32);
            region_faces.entry(r).or_default().push(f as u32);
        }
    }
    let mut regions: Vec<(u32, Vec<u32>)> = region_faces.into_iter().collect();
    regions.sort_unstable_by_key(|r| r.0);
    let parts = super::split_by_group(mesh, triangle_components);
    let mut windings: Vec<Option<WindingNumber>> = (0..ncomp).map(|_| None).collect();
    let mut keep = vec![true; nf];
    let mut comp_regions = vec![0usize; ncomp];
    let mut comp_dropped = vec![0usize; ncomp];
    for (_, faces) in &regions {
        let comp = face_comp[faces[0] as usize] as usize;
        comp_regions[comp] += 1;
        let mut order: Vec<(f64, u32)> = faces.iter().map(|&f| (area(f as usize), f)).collect();
        order.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        let mut decided = None;
        let mut last = 0.0;
        for &(_, f) in order.iter().take(8) {
            let [a, b, c] = out.indices[f as usize].map(|i| out.positions[i as usize]);
            let p = (a + b + c) / 3.0;
            let mut w = 0.0;
            for o in 0..ncomp {
                if o == comp || !taking[o] || !(lo[o].cmple(p).all() && p.cmple(hi[o]).all()) {
                    continue;
                }
                let wn = match &windings[o] {
                    Some(wn) => wn,
                    None => {
                        let wn =
                            WindingNumber::new(&parts[o]).map_err(|_| UnionError::NotClosed)?;
                        windings[o].insert(wn)
                    }
                };
                w += wn.at(p);
            }
            last = w;
            if (w - w.round()).abs() < 0.25 {
                decided = Some(w.round() < 0.5);
                break;
            }
        }
        let inside = !decided.ok_or(UnionError::Ambiguous(last))?;
        if inside {
            comp_dropped[comp] += 1;
            for &f in faces {
                keep[f as usize] = false;
            }
        }
    }
    report.components_inside = (0..ncomp)
        .filter(|&c| taking[c] && comp_regions[c] > 0 && comp_dropped[c] == comp_regions[c])
        .count();
    if keep.iter().all(|&k| k) && report.crossing_pairs == 0 {
        return Ok(None);
    }
    report.triangles_dropped = keep.iter().filter(|&&k| !k).count();
    let mut kept = out;
    let mut k = keep.iter();
    kept.indices.retain(|_| *k.next().unwrap_or(&false));
    let mut k = keep.iter();
    kept.surfaces.retain(|_| *k.next().unwrap_or(&false));
    kept.compact();
    if kept.indices.is_empty() || Topology::new(&kept).closed_analysis().is_none() {
        return Err(UnionError::NotClosed);
    }
    Ok(Some(United { mesh: kept, report }))
}

/// Triangle `t2` pierced by edge `(a, b)` of another triangle: `None` when the triangles
/// do not cross, else the segment of their crossing.
fn crossing(
    mesh: &Mesh,
    canon: &[u32],
    t1: usize,
    t2: usize,
) -> Result<Option<[P; 2]>, UnionError> {
    let (i1, i2) = (mesh.indices[t1], mesh.indices[t2]);
    let p1 = i1.map(|i| mesh.positions[i as usize]);
    let p2 = i2.map(|i| mesh.positions[i as usize]);
    let side = |tri: &[DVec3; 3], p: DVec3| {
        sign(orient3d(
            coord(tri[0]),
            coord(tri[1]),
            coord(tri[2]),
            coord(p),
        ))
    };
    // Each triangle against the other's plane: `Some(sides)` when it straddles it.
    let straddle = |p: &[DVec3; 3], q: &[DVec3; 3]| -> Result<Option<[i8; 3]>, UnionError> {
        let s = p.map(|x| side(q, x));
        if s.iter().all(|&x| x == 0) {
            return Err(UnionError::Degenerate("coplanar faces"));
        }
        if s.contains(&0) {
            // A corner on the other's plane: harmless when the triangle stays on one side
            // and that corner is clear of the other triangle.
            if (s.iter().all(|&x| x >= 0) || s.iter().all(|&x| x <= 0))
                && disjoint_in_plane(p, &s, q)
            {
                return Ok(None);
            }
            return Err(UnionError::Degenerate(
                "a vertex on another part's face plane",
            ));
        }
        Ok((s[0] != s[1] || s[1] != s[2]).then_some(s))
    };
    let Some(s1) = straddle(&p1, &p2)? else {
        return Ok(None);
    };
    let Some(s2) = straddle(&p2, &p1)? else {
        return Ok(None);
    };
    let mut found: Vec<P> = Vec::with_capacity(2);
    for (pi, ii, si, pj, tj) in [(&p1, &i1, &s1, &p2, t2), (&p2, &i2, &s2, &p1, t1)] {
        for k in 0..3 {
            let l = (k + 1) % 3;
            if si[k] == si[l] {
                continue;
            }
            let (p, q) = (pi[k], pi[l]);
            let o = [0, 1, 2].map(|m| {
                sign(orient3d(
                    coord(p),
                    coord(q),
                    coord(pj[m]),
                    coord(pj[(m + 1) % 3]),
                ))
            });
            // The edge's line against the planes through it and each edge of the other
            // triangle: all one sign, it passes inside; mixed, outside. A zero is the
            // line coplanar with an edge, degenerate only if the line meets that edge
            // (the other two signs agree) or a corner (two zeros).
            let zeros = o.iter().filter(|&&x| x == 0).count();
            if zeros > 0 {
                let rest: Vec<i8> = o.iter().copied().filter(|&x| x != 0).collect();
                if zeros > 1 || rest[0] == rest[1] {
                    return Err(UnionError::Degenerate(
                        "an edge through another part's edge",
                    ));
                }
                continue;
            }
            if o[0] == o[1] && o[1] == o[2] {
                let (a, b) = (canon[ii[k] as usize], canon[ii[l] as usize]);
                let (a, b) = (a.min(b), a.max(b));
                found.push(P::Edge {
                    a,
                    b,
                    tri: tj as u32,
                });
            }
        }
    }
    match found.len() {
        0 => Ok(None),
        2 => Ok(Some([found[0], found[1]])),
        _ => Err(UnionError::Degenerate("an unexpected crossing")),
    }
}

/// Whether triangle `p` (touching the plane of `q` at the corners where `s` is 0, on one
/// side elsewhere) stays clear of triangle `q` in that plane. Conservative: `false`
/// means it may touch.
fn disjoint_in_plane(p: &[DVec3; 3], s: &[i8; 3], q: &[DVec3; 3]) -> bool {
    // Each touching corner must be strictly outside q: on the outer side of one of q's
    // edges within the plane (orient3d with a point off the plane, q's normal direction).
    let n = (q[1] - q[0]).cross(q[2] - q[0]);
    if n.length_squared() == 0.0 || !n.is_finite() {
        return false;
    }
    let touching: Vec<DVec3> = (0..3).filter(|&k| s[k] == 0).map(|k| p[k]).collect();
    // Two touching corners: an edge in the plane; decide by the edge against q's edges
    // conservatively (both ends outside the same edge of q).
    for m in 0..3 {
        let (a, b) = (q[m], q[(m + 1) % 3]);
        let apex = a + n;
        if touching.iter().all(|&t| {
            // Outside edge (a, b): t on the other side of the plane (a, b, a + n) from q's
            // third corner.
            let st = sign(orient3d(coord(a), coord(b), coord(apex), coord(t)));
            let sc = sign(orient3d(
                coord(a),
                coord(b),
                coord(apex),
                coord(q[(m + 2) % 3]),
            ));
            st != 0 && st == -sc
        }) {
            return true;
        }
    }
    false
}

/// The position of an edge point: where the edge meets the triangle's plane.
fn pierce(mesh: &Mesh, k: P) -> DVec3 {
    let P::Edge { a: ia, b: ib, tri } = k else {
        return DVec3::NAN;
    };
    let [a, b, c] = mesh.triangle(tri as usize);
    let n = (b - a).cross(c - a);
    let p = mesh.positions[ia as usize];
    let q = mesh.positions[ib as usize];
    let dp = (p - a).dot(n);
    let dq = (q - a).dot(n);
    let t = (dp / (dp - dq)).clamp(0.0, 1.0);
    p + (q - p) * t
}

/// The point common to the planes of three triangles, about the first one's corner.
fn triple_point(mesh: &Mesh, ids: [u32; 3]) -> Option<DVec3> {
    let o = mesh.triangle(ids[0] as usize)[0];
    let plane = |t: u32| {
        let [a, b, c] = mesh.triangle(t as usize);
        let n = (b - a).cross(c - a);
        (n, n.dot(a - o))
    };
    let ((n1, d1), (n2, d2), (n3, d3)) = (plane(ids[0]), plane(ids[1]), plane(ids[2]));
    let det = n1.dot(n2.cross(n3));
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let x = o + (d1 * n2.cross(n3) + d2 * n3.cross(n1) + d3 * n1.cross(n2)) / det;
    x.is_finite().then_some(x)
}

/// Projection of triangle `t`'s plane on its dominant axis plane, mirrored when needed
/// so the triangle is counter-clockwise.
fn projection(mesh: &Mesh, t: usize) -> impl Fn(DVec3) -> DVec2 {
    let [a, b, c] = mesh.triangle(t);
    let normal = (b - a).cross(c - a);
    let axis = normal.abs().max_position();
    let (u, v) = match axis {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let flip = normal[axis] < 0.0;
    move |p: DVec3| {
        if flip {
            DVec2::new(p[v], p[u])
        } else {
            DVec2::new(p[u], p[v])
        }
    }
}

/// Whether two segments cross properly (exact orientation of their end points).
fn segments_cross(s: [DVec2; 2], t: [DVec2; 2]) -> Result<bool, UnionError> {
    let o = |a: DVec2, b: DVec2, c: DVec2| {
        sign(robust::orient2d(
            robust::Coord { x: a.x, y: a.y },
            robust::Coord { x: b.x, y: b.y },
            robust::Coord { x: c.x, y: c.y },
        ))
    };
    let (o1, o2) = (o(s[0], s[1], t[0]), o(s[0], s[1], t[1]));
    let (o3, o4) = (o(t[0], t[1], s[0]), o(t[0], t[1], s[1]));
    if o1 == o2 || o3 == o4 {
        // Apart (a shared sign), unless a zero makes them touch.
        let touch = (o1 == 0 && o2 == 0)
            || ((o1 == 0 || o2 == 0) && o3 != o4)
            || ((o3 == 0 || o4 == 0) && o1 != o2);
        if touch {
            return Err(UnionError::Degenerate("crossings touch inside a triangle"));
        }
        return Ok(false);
    }
    if o1 == 0 || o2 == 0 || o3 == 0 || o4 == 0 {
        return Err(UnionError::Degenerate("crossings touch inside a triangle"));
    }
    Ok(true)
}

/// Adds the vertex of `k` for component `comp`: on one of its edges (attributes
/// interpolated along the edge) or inside one of its triangles (interpolated in it).
fn add_vertex(mesh: &Mesh, k: P, pos: DVec3, comps: &[u32], comp: u32, out: &mut Mesh) {
    out.positions.push(pos);
    // The triangle of `comp` the point lies inside, if any.
    let inside_tri = match k {
        P::Edge { tri, .. } => (comps[tri as usize] == comp).then_some(tri),
        P::Triple(ids) => ids.into_iter().find(|&t| comps[t as usize] == comp),
    };
    match (inside_tri, k) {
        (Some(t), _) => {
            let tri = mesh.indices[t as usize];
            let w = barycentric(tri.map(|i| mesh.positions[i as usize]), pos).map(|x| x as f32);
            if let (Some(dst), Some(src)) = (out.normals.as_mut(), mesh.normals.as_ref()) {
                let n = src[tri[0] as usize] * w[0]
                    + src[tri[1] as usize] * w[1]
                    + src[tri[2] as usize] * w[2];
                dst.push(n.normalize_or_zero());
            }
            if let (Some(dst), Some(src)) = (out.uvs.as_mut(), mesh.uvs.as_ref()) {
                dst.push(
                    src[tri[0] as usize] * w[0]
                        + src[tri[1] as usize] * w[1]
                        + src[tri[2] as usize] * w[2],
                );
            }
        }
        (None, P::Edge { a, b, .. }) => {
            let (pa, pb) = (mesh.positions[a as usize], mesh.positions[b as usize]);
            let d = pb - pa;
            let l = d.length_squared();
            let s = if l > 0.0 {
                ((pos - pa).dot(d) / l).clamp(0.0, 1.0) as f32
            } else {
                0.0
            };
            if let (Some(dst), Some(src)) = (out.normals.as_mut(), mesh.normals.as_ref()) {
                dst.push(src[a as usize].lerp(src[b as usize], s).normalize_or_zero());
            }
            if let (Some(dst), Some(src)) = (out.uvs.as_mut(), mesh.uvs.as_ref()) {
                dst.push(src[a as usize].lerp(src[b as usize], s));
            }
        }
        (None, P::Triple(_)) => {
            // Not reached: a triple point is used only by its three triangles.
            if let Some(dst) = out.normals.as_mut() {
                dst.push(glam::Vec3::ZERO);
            }
            if let Some(dst) = out.uvs.as_mut() {
                dst.push(glam::Vec2::ZERO);
            }
        }
    }
}

fn barycentric(t: [DVec3; 3], p: DVec3) -> [f64; 3] {
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    let nn = n.length_squared();
    if nn == 0.0 {
        return [1.0 / 3.0; 3];
    }
    let u = (t[2] - t[1]).cross(p - t[1]).dot(n) / nn;
    let v = (t[0] - t[2]).cross(p - t[2]).dot(n) / nn;
    [u, v, 1.0 - u - v]
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Vertex {
    Corner(u32),
    New(P),
}

struct Faces {
    vertices: Vec<Vertex>,
    tris: Vec<[u32; 3]>,
}

/// Triangle `t` split along its segments: the vertices (its corners and the segment
/// points) and triangles over them, oriented as `t`.
fn retriangulate(
    mesh: &Mesh,
    canon: &[u32],
    t: usize,
    segs: &[[P; 2]],
    points: &Map<P, DVec3>,
) -> Result<Faces, UnionError> {
    let tri = mesh.indices[t];
    let corners = tri.map(|i| mesh.positions[i as usize]);
    let project = projection(mesh, t);
    let mut vertices: Vec<Vertex> = tri.iter().map(|&i| Vertex::Corner(i)).collect();
    let mut pos: Vec<DVec3> = corners.to_vec();
    let mut index_of: Map<P, u32> = Map::default();
    let mut keys: Vec<P> = segs.iter().flatten().copied().collect();
    keys.sort_unstable();
    keys.dedup();
    for k in keys {
        index_of.insert(k, vertices.len() as u32);
        vertices.push(Vertex::New(k));
        pos.push(points[&k]);
    }
    // Boundary chain: each edge with the points on it, by position along the edge.
    let mut chain: Vec<u32> = Vec::new();
    for e in 0..3 {
        let (a, b) = (canon[tri[e] as usize], canon[tri[(e + 1) % 3] as usize]);
        let (lo_v, hi_v) = (a.min(b), a.max(b));
        let mut on: Vec<(f64, u32)> = index_of
            .iter()
            .filter(|(k, _)| {
                matches!(k, P::Edge { a, b, tri } if *a == lo_v && *b == hi_v && *tri != t as u32)
            })
            .map(|(_, &i)| {
                let d = corners[(e + 1) % 3] - corners[e];
                ((pos[i as usize] - corners[e]).dot(d), i)
            })
            .collect();
        on.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        if on.windows(2).any(|w| w[0].0 == w[1].0) {
            return Err(UnionError::Degenerate(
                "two crossings at one point of an edge",
            ));
        }
        chain.push(e as u32);
        chain.extend(on.iter().map(|&(_, i)| i));
    }
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    let mut handles = Vec::with_capacity(pos.len());
    for (i, &p) in pos.iter().enumerate() {
        let q = project(p);
        let h = cdt
            .insert(Point2::new(q.x, q.y))
            .map_err(|_| UnionError::Triangulation("a point spade refuses"))?;
        if h.index() != i {
            return Err(UnionError::Triangulation("two points project to one"));
        }
        handles.push(h);
    }
    let mut boundary: Set<(usize, usize)> = Set::default();
    let constrain = |cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>,
                     a: u32,
                     b: u32|
     -> Result<(), UnionError> {
        let (ha, hb) = (handles[a as usize], handles[b as usize]);
        if ha == hb {
            return Err(UnionError::Triangulation("a segment of one point"));
        }
        if cdt
            .get_edge_from_neighbors(ha, hb)
            .is_some_and(|e| e.is_constraint_edge())
        {
            return Ok(());
        }
        if !cdt.can_add_constraint(ha, hb) {
            return Err(UnionError::Degenerate("segments cross inside a triangle"));
        }
        cdt.add_constraint(ha, hb);
        if cdt.get_edge_from_neighbors(ha, hb).is_none() {
            return Err(UnionError::Triangulation("a segment through another point"));
        }
        Ok(())
    };
    let m = chain.len();
    for k in 0..m {
        let (a, b) = (chain[k], chain[(k + 1) % m]);
        constrain(&mut cdt, a, b)?;
        boundary.insert((a as usize, b as usize));
    }
    for s in segs {
        constrain(&mut cdt, index_of[&s[0]], index_of[&s[1]])?;
    }
    // Faces inside the chain: flooded from the left of every chain edge, crossing any
    // edge but the chain's.
    let mut inside = vec![false; cdt.num_all_faces()];
    let mut stack = Vec::new();
    for &(a, b) in &boundary {
        let e = cdt
            .get_edge_from_neighbors(handles[a], handles[b])
            .ok_or(UnionError::Triangulation("a boundary edge missing"))?;
        let f = e
            .face()
            .as_inner()
            .ok_or(UnionError::Triangulation("the boundary turns inside out"))?;
        if !inside[f.fix().index()] {
            inside[f.fix().index()] = true;
            stack.push(f);
        }
    }
    while let Some(f) = stack.pop() {
        for e in f.adjacent_edges() {
            let (a, b) = (e.from().fix().index(), e.to().fix().index());
            if boundary.contains(&(a, b)) || boundary.contains(&(b, a)) {
                continue;
            }
            let g = e
                .rev()
                .face()
                .as_inner()
                .ok_or(UnionError::Triangulation("the inside leaks out"))?;
            if !inside[g.fix().index()] {
                inside[g.fix().index()] = true;
                stack.push(g);
            }
        }
    }
    let mut tris: Vec<[u32; 3]> = cdt
        .inner_faces()
        .filter(|f| inside[f.fix().index()])
        .map(|f| f.vertices().map(|v| v.fix().index() as u32))
        .collect();
    tris.sort_unstable();
    Ok(Faces { vertices, tris })
}
