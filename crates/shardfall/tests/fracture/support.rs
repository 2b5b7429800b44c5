//! The checks every fracture test runs, re-derived from the raw output buffers.
//!
//! [`check_set`] is the whole contract of [`Fracturer::fracture`] on a valid input:
//! closed, outward, 2-manifold fragments (testkit's independent checker), volume
//! conserved, each fragment's mass, centre of mass and inertia those of its mesh
//! ([`mass_moments`]), every vertex inside its cell, caps on the cell's planes and marked
//! [`SurfaceId::INTERIOR`], the exterior surface areas kept per source surface, bonds
//! that account for every cap, and neighbours that conform bit for bit
//! ([`check_conforming`]).
//!
//! Containment is judged against the planes the cutter documents it cuts by: bisectors of
//! the sites snapped to the grid of 2^-24 blast radii (split planes: the stored plane
//! through its snapped point). The cutter decides sides on the mesh snapped to the same
//! grid but emits the unsnapped positions, so a vertex may stand up to half a grid
//! diagonal (0.87 grid units, 5.2e-8 blast radii) outside; [`INSIDE_TOL`] is one unit.

use glam::{DQuat, DVec3};
use shardfall::mesh::{Mesh, SurfaceId};
use shardfall::pattern::Pattern;
use shardfall::prelude::*;
use shardfall_testkit as tk;
use std::collections::{HashMap, HashSet};

/// Grid units per blast radius (the cutter's documented grid, 2^-24 of the radius).
pub const GRID: f64 = (1u64 << 24) as f64;
/// Quantisation of split-plane normals in the cutter (exact for the `±Z` of wood).
const NORMAL_GRID: f64 = (1u64 << 26) as f64;
/// How far (grid units) a fragment vertex may lie outside its cell or off its cap plane.
pub const INSIDE_TOL: f64 = 1.0;
/// Relative tolerance of volume and area sums: far above `f64` rounding (~1e-15 seen),
/// far below any missing piece.
pub const SUM_TOL: f64 = 1e-9;

/// A position as a hashable key (`-0.0` read as `0.0`).
pub fn key(p: DVec3) -> [u64; 3] {
    [
        (p.x + 0.0).to_bits(),
        (p.y + 0.0).to_bits(),
        (p.z + 0.0).to_bits(),
    ]
}

/// Cases of a property test: `default`, or `$PROPTEST_CASES` when set (for long runs).
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

pub fn options() -> FractureOptions {
    FractureOptions::default()
}

/// The mesh with its triangles spread over three exterior surfaces, so that surface
/// bookkeeping is visible in the output.
pub fn with_surfaces(mut mesh: Mesh) -> Mesh {
    for (t, s) in mesh.surfaces.iter_mut().enumerate() {
        *s = SurfaceId::exterior((t % 3) as u32);
    }
    mesh
}

/// The mesh with every position (and normal) rotated by `r` about the origin.
pub fn rotated(mesh: &Mesh, r: DQuat) -> Mesh {
    let mut m = mesh.clone();
    for p in &mut m.positions {
        *p = r * *p;
    }
    if let Some(normals) = &mut m.normals {
        let rf = r.as_quat();
        for n in normals.iter_mut() {
            *n = rf * *n;
        }
    }
    m
}

/// A uniformly distributed rotation from three numbers in `[0, 1)` (Shoemake).
pub fn rotation_from(u: [f64; 3]) -> DQuat {
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u[0]).sqrt(), u[0].sqrt());
    DQuat::from_xyzw(
        a * (tau * u[1]).sin(),
        a * (tau * u[1]).cos(),
        b * (tau * u[2]).sin(),
        b * (tau * u[2]).cos(),
    )
    .normalize()
}

/// Centre and diagonal length of the mesh's bounds.
pub fn centre_and_diagonal(mesh: &Mesh) -> (DVec3, f64) {
    let (lo, hi) = mesh.bounds().expect("mesh has vertices");
    ((lo + hi) * 0.5, (hi - lo).length())
}

fn snap(v: f64) -> f64 {
    (v * GRID).round()
}

/// One plane of a cell as the cutter uses it, in grid units: the signed distance of a
/// grid-frame point `q` is `n̂ · (q − point)`, positive outside.
#[derive(Clone, Copy, Debug)]
pub struct GridPlane {
    pub unit: DVec3,
    pub point: DVec3,
}

impl GridPlane {
    pub fn distance(&self, q: DVec3) -> f64 {
        self.unit.dot(q - self.point)
    }
}

/// The planes of `cell` of `pattern` as the cutter uses them (see the module docs).
pub fn grid_planes(pattern: &Pattern, cell: usize) -> Vec<GridPlane> {
    let c = &pattern.cells[cell];
    let project = |s: DVec3| match pattern.grain {
        Some(_) => DVec3::new(snap(s.x), snap(s.y), 0.0),
        None => DVec3::new(snap(s.x), snap(s.y), snap(s.z)),
    };
    c.planes
        .iter()
        .map(|pl| {
            if pl.neighbor >= 0 {
                let (si, sj) = (
                    project(c.site),
                    project(pattern.cells[pl.neighbor as usize].site),
                );
                GridPlane {
                    unit: (sj - si).normalize(),
                    point: (si + sj) * 0.5,
                }
            } else {
                let n = DVec3::new(
                    (pl.normal.x * NORMAL_GRID).round(),
                    (pl.normal.y * NORMAL_GRID).round(),
                    (pl.normal.z * NORMAL_GRID).round(),
                );
                GridPlane {
                    unit: n.normalize(),
                    point: DVec3::new(snap(pl.point.x), snap(pl.point.y), snap(pl.point.z)),
                }
            }
        })
        .collect()
}

/// The world point in grid units of the pattern frame.
pub fn to_grid(placement: &Placement, p: DVec3) -> DVec3 {
    placement.to_pattern(p) * GRID
}

/// The mesh with every vertex moved (by at most 0.87 grid units) onto the cutter's grid
/// for `placement`. Inputs that differ only by `f64` rounding (a rotated or translated copy
/// of this mesh, with the placement moved the same way) then snap to the same grid points,
/// so the cutter sees bit-identical exact input and only output rounding can differ. On
/// an off-grid mesh such rounding can move a vertex to the neighbouring grid point, which
/// moves the cuts by a grid unit (6e-8 radii), far above a 1e-9 comparison.
pub fn snapped_to_grid(mesh: &Mesh, placement: &Placement) -> Mesh {
    let mut m = mesh.clone();
    for p in &mut m.positions {
        let g = (placement.to_pattern(*p) * GRID).round();
        *p = placement.to_world(g / GRID);
    }
    m
}

/// Area of a world triangle.
pub fn tri_area(m: &Mesh, t: usize) -> f64 {
    let [a, b, c] = m.triangle(t);
    (b - a).cross(c - a).length() * 0.5
}

/// What [`check_set`] measured, for reports.
#[derive(Debug, Default, Clone, Copy)]
pub struct Measured {
    /// Largest distance (grid units) of a fragment vertex outside its cell.
    pub worst_outside: f64,
    /// |Σ fragment volumes − input volume| / input volume.
    pub volume_error: f64,
}

/// Area per exterior surface id.
fn exterior_areas(m: &Mesh) -> HashMap<u32, f64> {
    let mut out = HashMap::new();
    for t in 0..m.triangle_count() {
        let s = m.surfaces[t];
        if !s.is_interior() {
            *out.entry(s.0).or_insert(0.0) += tri_area(m, t);
        }
    }
    out
}

/// Every invariant of a fracture of `mesh` (a valid closed input) into `set`.
pub fn check_set(
    mesh: &Mesh,
    pattern: &Pattern,
    placement: &Placement,
    set: &FragmentSet,
) -> Result<Measured, String> {
    let mut measured = Measured::default();
    if set.fragments.is_empty() {
        return Err("no fragment".into());
    }
    let planes: Vec<Vec<GridPlane>> = (0..pattern.len())
        .map(|c| grid_planes(pattern, c))
        .collect();
    let source_surfaces: HashSet<u32> = mesh.surfaces.iter().map(|s| s.0).collect();
    for (i, f) in set.fragments.iter().enumerate() {
        let m = &f.mesh;
        let at = |what: String| format!("fragment {i} (cell {}): {what}", f.cell);
        let cell = f.cell as usize;
        if cell >= pattern.len() {
            return Err(at(format!("cell out of range ({})", pattern.len())));
        }
        m.validate()
            .map_err(|e| at(format!("invalid buffers: {e}")))?;
        tk::check_closed_manifold(m).map_err(&at)?;
        tk::check_oriented_outward(m).map_err(&at)?;
        let (lo, hi) = m.bounds().expect("validated");
        if f.bounds != (lo, hi) {
            return Err(at(format!(
                "bounds {:?} but vertices span {:?}",
                f.bounds,
                (lo, hi)
            )));
        }
        let v = tk::volume(m);
        let size = (hi - lo).length();
        if f.mass.volume.is_nan()
            || f.mass.volume <= 0.0
            || (f.mass.volume - v).abs() > SUM_TOL * v.max(size.powi(3))
        {
            return Err(at(format!(
                "mass volume {} but the mesh encloses {v}",
                f.mass.volume
            )));
        }
        // Centre of mass and inertia, against this file's own integration of the mesh.
        let density = options().density;
        let (mv, centroid, inertia) = mass_moments(m, density);
        let scale = v.max(size.powi(3));
        if (f.mass.mass - f.mass.volume * density).abs() > SUM_TOL * density * scale {
            return Err(at(format!(
                "mass {} for volume {} at density {density}",
                f.mass.mass, f.mass.volume
            )));
        }
        // The centre is a first moment over the volume: looser for slivers.
        let thin = scale / mv.abs().max(1e-3 * scale);
        if (f.mass.centroid - centroid).length() > SUM_TOL * size * thin {
            return Err(at(format!(
                "centroid {} but the mesh's is {centroid}",
                f.mass.centroid
            )));
        }
        let di = f.mass.inertia - inertia;
        let di = (0..3)
            .map(|k| di.col(k).length_squared())
            .sum::<f64>()
            .sqrt();
        if di > SUM_TOL * density * scale * size * size {
            return Err(at(format!(
                "inertia {:?} but the mesh's is {inertia:?}",
                f.mass.inertia
            )));
        }
        let has_caps = m.surfaces.iter().any(|s| s.is_interior());
        if f.uncut == has_caps {
            return Err(at(format!("uncut = {} with caps = {has_caps}", f.uncut)));
        }
        // Every vertex inside the cell.
        for &p in &m.positions {
            let q = to_grid(placement, p);
            for pl in &planes[cell] {
                let d = pl.distance(q);
                measured.worst_outside = measured.worst_outside.max(d);
                if d > INSIDE_TOL {
                    return Err(at(format!(
                        "vertex {p} lies {d:.3} grid units ({:.2e} radii) outside its cell",
                        d / GRID
                    )));
                }
            }
        }
        // Caps lie on a plane of the cell; exterior triangles keep a source surface.
        for t in 0..m.triangle_count() {
            let s = m.surfaces[t];
            if s.is_interior() {
                let q = m.triangle(t).map(|p| to_grid(placement, p));
                let on = planes[cell]
                    .iter()
                    .any(|pl| q.iter().all(|&x| pl.distance(x).abs() <= INSIDE_TOL));
                if !on {
                    return Err(at(format!("cap triangle {t} lies on no plane of its cell")));
                }
            } else if !source_surfaces.contains(&s.0) {
                return Err(at(format!(
                    "triangle {t} has surface {s:?}, not in the input"
                )));
            }
        }
    }
    // Volume and exterior area conserved.
    let input = mesh.signed_volume();
    let total: f64 = set.fragments.iter().map(|f| tk::volume(&f.mesh)).sum();
    measured.volume_error = ((total - input) / input).abs();
    if measured.volume_error > SUM_TOL {
        return Err(format!("fragments hold volume {total}, the input {input}"));
    }
    let want = exterior_areas(mesh);
    let mut got: HashMap<u32, f64> = HashMap::new();
    for f in &set.fragments {
        for (s, a) in exterior_areas(&f.mesh) {
            *got.entry(s).or_insert(0.0) += a;
        }
    }
    let area = mesh.area();
    for (s, &a) in &want {
        let g = got.get(s).copied().unwrap_or(0.0);
        if (g - a).abs() > SUM_TOL * area {
            return Err(format!(
                "surface {s}: area {a} in the input, {g} in the fragments"
            ));
        }
    }
    // Bonds: well formed, between neighbouring cells, accounting for every cap.
    tk::check_shared_vertices(set)?;
    tk::check_bond_areas(set, SUM_TOL)?;
    for b in &set.bonds {
        let (ca, cb) = (
            set.fragments[b.a as usize].cell as usize,
            set.fragments[b.b as usize].cell as usize,
        );
        if !cells_adjacent(pattern, ca, cb) {
            return Err(format!(
                "bond ({}, {}) joins cells {ca} and {cb}, which share no face",
                b.a, b.b
            ));
        }
    }
    check_conforming(set)?;
    Ok(measured)
}

/// True when cells `a` and `b` can share a face: named neighbours, or for wood pieces of
/// one column (split plane) or of neighbouring columns (a side face borders all three
/// pieces of the column across it).
fn cells_adjacent(pattern: &Pattern, a: usize, b: usize) -> bool {
    if a == b {
        return false;
    }
    if pattern.grain.is_some() {
        let (ca, cb) = (a / 3, b / 3);
        ca == cb
            || pattern.cells[a]
                .planes
                .iter()
                .any(|p| p.neighbor >= 0 && p.neighbor as usize / 3 == cb)
    } else {
        pattern.cells[a]
            .planes
            .iter()
            .any(|p| p.neighbor == b as i32)
    }
}

type Key = [u64; 3];

/// Cap triangles of a fragment as position keys, with their areas.
fn caps(m: &Mesh) -> Vec<([Key; 3], f64)> {
    (0..m.triangle_count())
        .filter(|&t| m.surfaces[t].is_interior())
        .map(|t| (m.triangle(t).map(key), tri_area(m, t)))
        .collect()
}

/// Directed boundary edges of a set of triangles (each edge whose reverse is not in the
/// set, as a sorted multiset).
fn boundary(tris: &[[Key; 3]]) -> Vec<(Key, Key)> {
    let mut count: HashMap<(Key, Key), i32> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            *count.entry((u, v)).or_insert(0) += 1;
            *count.entry((v, u)).or_insert(0) -= 1;
        }
    }
    let mut out = Vec::new();
    for (&e, &n) in &count {
        for _ in 0..n.max(0) {
            out.push(e);
        }
    }
    out.sort_unstable();
    out
}

/// No cracks between neighbours, bit for bit.
///
/// For a bond `(a, b)`, let `T_ab` be the cap triangles of `a` whose three corners are
/// (bit-identical) cap vertices of `b`: the caps of `a` on the face it shares with `b`
/// (a cap of `a` on another face meets `b`'s caps only along a line, which holds no
/// non-degenerate triangle). Then:
/// - `T_ab` and `T_ba` are not empty, and their areas equal the bond's area;
/// - the directed boundary of `T_ab` is the boundary of `T_ba` reversed, edge for edge
///   (the two sides may triangulate the shared region differently, but its outline must
///   be the same polygon, with no T-junction: a vertex on one side's outline that the
///   other side lacks breaks an edge in two and fails the comparison);
/// - every cap triangle of every fragment is in some `T_ab` (each cap faces a neighbour).
pub fn check_conforming(set: &FragmentSet) -> Result<(), String> {
    let caps: Vec<Vec<([Key; 3], f64)>> = set.fragments.iter().map(|f| caps(&f.mesh)).collect();
    let sets: Vec<HashSet<Key>> = caps
        .iter()
        .map(|c| c.iter().flat_map(|(t, _)| t.iter().copied()).collect())
        .collect();
    let mut covered: Vec<Vec<bool>> = caps.iter().map(|c| vec![false; c.len()]).collect();
    for bond in &set.bonds {
        let (a, b) = (bond.a as usize, bond.b as usize);
        let facing = |x: usize, y: usize, covered: &mut Vec<Vec<bool>>| {
            let mut tris = Vec::new();
            let mut area = 0.0;
            for (k, (t, ar)) in caps[x].iter().enumerate() {
                if t.iter().all(|v| sets[y].contains(v)) {
                    tris.push(*t);
                    area += ar;
                    covered[x][k] = true;
                }
            }
            (tris, area)
        };
        let (tab, area_ab) = facing(a, b, &mut covered);
        let (tba, area_ba) = facing(b, a, &mut covered);
        if tab.is_empty() || tba.is_empty() {
            return Err(format!(
                "bond ({a}, {b}): {} and {} cap triangles on the shared face",
                tab.len(),
                tba.len()
            ));
        }
        let tol = SUM_TOL * bond.area.max(area_ab);
        if (area_ab - bond.area).abs() > tol || (area_ba - bond.area).abs() > tol {
            return Err(format!(
                "bond ({a}, {b}) of area {}: the shared caps have areas {area_ab} and {area_ba}",
                bond.area
            ));
        }
        let ba = boundary(&tab);
        let mut bb: Vec<(Key, Key)> = boundary(&tba).into_iter().map(|(u, v)| (v, u)).collect();
        bb.sort_unstable();
        if ba != bb {
            let only_a = ba.iter().filter(|e| !bb.contains(e)).count();
            let only_b = bb.iter().filter(|e| !ba.contains(e)).count();
            return Err(format!(
                "bond ({a}, {b}): the outlines of the shared cap differ ({} edges on {a}'s side, \
                 {} on {b}'s; {only_a} only on {a}'s, {only_b} only on {b}'s): a crack or a \
                 T-junction",
                ba.len(),
                bb.len()
            ));
        }
    }
    for (i, c) in covered.iter().enumerate() {
        if let Some(t) = c.iter().position(|&x| !x) {
            return Err(format!(
                "fragment {i}: cap triangle {t} of {} faces no bonded neighbour",
                c.len()
            ));
        }
    }
    Ok(())
}

/// A digest of every output buffer of a fragment set (bits of every number).
pub fn set_digest(set: &FragmentSet) -> String {
    let mut bytes: Vec<u8> = Vec::new();
    let mut put = |x: u64| bytes.extend_from_slice(&x.to_le_bytes());
    put(set.fragments.len() as u64);
    for f in &set.fragments {
        let m = &f.mesh;
        put(u64::from(f.cell));
        put(u64::from(f.uncut));
        put(m.positions.len() as u64);
        for p in &m.positions {
            p.to_array().iter().for_each(|v| put(v.to_bits()));
        }
        for t in &m.indices {
            t.iter().for_each(|&i| put(u64::from(i)));
        }
        for s in &m.surfaces {
            put(u64::from(s.0));
        }
        for n in m.normals.iter().flatten() {
            n.to_array()
                .iter()
                .for_each(|v| put(u64::from(v.to_bits())));
        }
        for uv in m.uvs.iter().flatten() {
            uv.to_array()
                .iter()
                .for_each(|v| put(u64::from(v.to_bits())));
        }
        put(f.mass.volume.to_bits());
        f.mass
            .centroid
            .to_array()
            .iter()
            .for_each(|v| put(v.to_bits()));
        f.mass
            .inertia
            .to_cols_array()
            .iter()
            .for_each(|v| put(v.to_bits()));
    }
    for b in &set.bonds {
        put(u64::from(b.a));
        put(u64::from(b.b));
        put(b.area.to_bits());
    }
    tk::digest(&bytes)
}

/// Fractures with a new [`Fracturer`], naming the case on error.
pub fn fracture(
    name: &str,
    mesh: &Mesh,
    pattern: &Pattern,
    placement: &Placement,
) -> Result<FragmentSet, String> {
    Fracturer::new()
        .fracture(mesh, pattern, placement, &options())
        .map_err(|e| format!("{name}: fracture failed: {e}"))
}

/// Volume, centre of mass and inertia tensor about it (world axes, for `density`) of a
/// closed mesh: the signed tetrahedra from its bounds centre to each triangle, each with
/// its own centroid and covariance (`V/20 · (Σ pᵢpᵢᵀ + s sᵀ)` over its corners relative
/// to the apex, `s` their sum), the covariance moved to the centre of mass at the end.
pub fn mass_moments(mesh: &Mesh, density: f64) -> (f64, DVec3, glam::DMat3) {
    let Some((lo, hi)) = mesh.bounds() else {
        return (0.0, DVec3::ZERO, glam::DMat3::ZERO);
    };
    let o = (lo + hi) * 0.5;
    let outer = |p: DVec3| glam::DMat3::from_cols(p * p.x, p * p.y, p * p.z);
    let (mut vol, mut first) = (0.0, DVec3::ZERO);
    let mut cov = glam::DMat3::ZERO;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle(t).map(|p| p - o);
        let v = a.dot(b.cross(c)) / 6.0;
        let s = a + b + c;
        vol += v;
        first += v * s / 4.0;
        cov += (outer(a) + outer(b) + outer(c) + outer(s)) * (v / 20.0);
    }
    if vol == 0.0 {
        return (0.0, o, glam::DMat3::ZERO);
    }
    let c = first / vol;
    // About the centre of mass (parallel axis), then I = tr(C)·1 − C.
    let cov = cov - outer(c) * vol;
    let trace = cov.x_axis.x + cov.y_axis.y + cov.z_axis.z;
    let inertia = (glam::DMat3::from_diagonal(DVec3::splat(trace)) - cov) * density;
    (vol, o + c, inertia)
}

/// The checks must reject broken output (else a passing suite proves nothing).
#[test]
fn checks_reject_cracks_holes_and_misplaced_fragments() {
    let mesh = with_surfaces(shardfall::mesh::primitives::cuboid(DVec3::splat(0.5)));
    let pattern = Pattern::concrete(12, 5, SitePacking::Uniform).unwrap();
    let placement = Placement::random(5, DVec3::new(0.1, 0.0, 0.05), 0.6);
    let set = fracture("cube", &mesh, &pattern, &placement).unwrap();
    check_set(&mesh, &pattern, &placement, &set).unwrap();

    // A crack: every copy of one cap vertex of fragment 0 moved by 1e-12.
    let mut cracked = set.clone();
    let m = &mut cracked.fragments[0].mesh;
    let t = m.surfaces.iter().position(|s| s.is_interior()).unwrap();
    let target = key(m.positions[m.indices[t][0] as usize]);
    for p in &mut m.positions {
        if key(*p) == target {
            p.y += 1e-12;
        }
    }
    tk::check_closed_manifold(&cracked.fragments[0].mesh).unwrap();
    assert!(check_conforming(&cracked).is_err());
    assert!(check_set(&mesh, &pattern, &placement, &cracked).is_err());

    // A hole, a missing bond, a fragment in the wrong cell, a lost surface.
    let mut holed = set.clone();
    holed.fragments[1].mesh.indices.pop();
    holed.fragments[1].mesh.surfaces.pop();
    assert!(check_set(&mesh, &pattern, &placement, &holed).is_err());
    let mut unbonded = set.clone();
    unbonded.bonds.pop();
    assert!(check_set(&mesh, &pattern, &placement, &unbonded).is_err());
    let mut moved = set.clone();
    let f = &mut moved.fragments[0];
    f.cell = (f.cell + 1) % pattern.len() as u32;
    assert!(check_set(&mesh, &pattern, &placement, &moved).is_err());
    let mut relabelled = set.clone();
    for s in &mut relabelled.fragments[0].mesh.surfaces {
        if !s.is_interior() {
            *s = SurfaceId::exterior(0);
        }
    }
    assert!(check_set(&mesh, &pattern, &placement, &relabelled).is_err());

    // Mass properties that are not the fragment's: a centre moved by a millionth of the
    // blast radius, an inertia scaled by a millionth, another fragment's inertia.
    let mut off_centre = set.clone();
    off_centre.fragments[0].mass.centroid.x += 0.6e-6;
    assert!(check_set(&mesh, &pattern, &placement, &off_centre).is_err());
    let mut heavier = set.clone();
    heavier.fragments[0].mass.inertia *= 1.0 + 1e-6;
    assert!(check_set(&mesh, &pattern, &placement, &heavier).is_err());
    let mut swapped = set.clone();
    swapped.fragments[0].mass.inertia = set.fragments[1].mass.inertia;
    assert!(check_set(&mesh, &pattern, &placement, &swapped).is_err());
}
