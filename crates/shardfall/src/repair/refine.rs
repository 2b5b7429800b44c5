//! Large hole patches: refined with interior vertices, then moved onto the ½ level of
//! the open surface's winding number.
//!
//! A patch on a loop's own vertices is flat-ish (a minimal-area triangulation). On a
//! planar loop that is exactly right: on the flat disc spanning a planar loop the
//! winding number of the open surface is ½ (the disc's own one-sided limits are ±½, and
//! the closed surface's are 1 and 0). On a curved loop, the solid that the winding
//! number defines (`w ≥ ½`) ends on a curved surface spanning the loop, and a flat
//! patch over a large curved hole counts too much or too little volume.
//!
//! - [`refine`]: interior vertices as in Liepa 2003 ("Filling holes in meshes"): a
//!   triangle whose centroid is farther than `σ/√2` from each of its corners (σ
//!   interpolated from the loop's edge lengths, but at least the given minimum: the level
//!   curves on the scale of the hole, not of the mesh's edges) is split at its centroid,
//!   and edges are swapped until the patch is Delaunay (opposite angles summing to at
//!   most π), in rounds until nothing splits. Loop edges and edges of the mesh are never
//!   created or swapped.
//! - [`estimate`]: the patch's volume against the level to first order, so that patches
//!   already close to it are left alone ([`Level`]: from the tree, or, when the patches
//!   close the surface up, from the patch triangles alone).
//! - [`fit`]: in rounds, each interior vertex steps down the winding number's gradient
//!   towards `w = ½` (regula falsi once the level is within reach), the patch is relaxed
//!   tangentially while it still moves, and steps that would flip a triangle are undone.

use glam::DVec3;

use crate::winding::WindingNumber;

/// Stands for "new vertex `k`" in patch ids: `NEW | k`.
pub(crate) const NEW: u32 = 1 << 31;

/// Interior vertices added to one patch at most.
pub(crate) const MAX_NEW: usize = 1 << 16;

/// Rounds of centroid splits at most (each round can triple the triangles).
const MAX_ROUNDS: usize = 40;

/// A new patch vertex and where its attributes come from.
#[derive(Clone, Debug)]
pub(crate) struct NewVertex {
    /// Position on the patch before fitting.
    pub position: DVec3,
    /// Normals and UVs are the mean of these vertices' (patch ids: split ids, or
    /// `NEW | k` for earlier new vertices).
    pub parents: Vec<u32>,
    /// Target edge length here (interpolated from the loop's, at least the minimum
    /// given to [`refine`]); [`fit`] steps at most twice this per round.
    pub sigma: f64,
}

/// A refined patch in local ids: `0..n` the loop's vertices, `n..` the new ones.
pub(crate) struct Refined {
    pub triangles: Vec<[u32; 3]>,
    /// Positions of the new vertices (local id `n + k`).
    pub positions: Vec<DVec3>,
    /// Their parents, in local ids.
    pub parents: Vec<Vec<u32>>,
    pub sigma: Vec<f64>,
}

/// Refines the triangulation `tris` (local ids, loop vertices `0..n` at `loop_pts`) of a
/// loop with edge lengths `loop_sigma` per loop vertex; `start` holds vertices already
/// added (a fan's centre) with their parents. `exists(i, k)` says whether loop vertices
/// `i` and `k` are already joined by a mesh edge.
pub(crate) fn refine(
    loop_pts: &[DVec3],
    loop_sigma: &[f64],
    min_sigma: f64,
    tris: Vec<[u32; 3]>,
    start: Vec<(DVec3, Vec<u32>, f64)>,
    exists: &impl Fn(usize, usize) -> bool,
) -> Refined {
    let n = loop_pts.len();
    let mut pos: Vec<DVec3> = loop_pts.to_vec();
    let mut sigma: Vec<f64> = loop_sigma.iter().map(|s| s.max(min_sigma)).collect();
    let mut parents: Vec<Vec<u32>> = Vec::new();
    for (p, par, s) in start {
        pos.push(p);
        sigma.push(s);
        parents.push(par);
    }
    let mut mesh = Patch::new(tris);
    let alpha = std::f64::consts::SQRT_2;
    for _ in 0..MAX_ROUNDS {
        let mut split = false;
        let count = mesh.tris.len();
        for t in 0..count {
            if pos.len() - n >= MAX_NEW {
                break;
            }
            let [a, b, c] = mesh.tris[t];
            let (pa, pb, pc) = (pos[a as usize], pos[b as usize], pos[c as usize]);
            let centre = (pa + pb + pc) / 3.0;
            let sc = (sigma[a as usize] + sigma[b as usize] + sigma[c as usize]) / 3.0;
            let big = [a, b, c].iter().all(|&m| {
                let d = alpha * (centre - pos[m as usize]).length();
                d > sc && d > sigma[m as usize]
            });
            if !big {
                continue;
            }
            let v = pos.len() as u32;
            pos.push(centre);
            sigma.push(sc);
            parents.push(vec![a, b, c]);
            mesh.split(t, v);
            split = true;
        }
        mesh.relax(&pos, n, exists);
        if !split {
            break;
        }
    }
    Refined {
        triangles: mesh.tris,
        positions: pos[n..].to_vec(),
        parents,
        sigma: sigma[n..].to_vec(),
    }
}

/// A patch with its half-edges (directed edge → triangle).
struct Patch {
    tris: Vec<[u32; 3]>,
    half: crate::clip::FxMap<(u32, u32), u32>,
}

impl Patch {
    fn new(tris: Vec<[u32; 3]>) -> Patch {
        let mut half = crate::clip::FxMap::default();
        for (t, tri) in tris.iter().enumerate() {
            for e in 0..3 {
                half.insert((tri[e], tri[(e + 1) % 3]), t as u32);
            }
        }
        Patch { tris, half }
    }

    fn set(&mut self, t: usize, tri: [u32; 3]) {
        for e in 0..3 {
            self.half.insert((tri[e], tri[(e + 1) % 3]), t as u32);
        }
        self.tris[t] = tri;
    }

    /// Splits triangle `t` at the new vertex `v` into three.
    fn split(&mut self, t: usize, v: u32) {
        let [a, b, c] = self.tris[t];
        self.set(t, [a, b, v]);
        let t1 = self.tris.len();
        self.tris.push([b, c, v]);
        self.set(t1, [b, c, v]);
        let t2 = self.tris.len();
        self.tris.push([c, a, v]);
        self.set(t2, [c, a, v]);
    }

    /// Swaps interior edges until every one is Delaunay (opposite angles ≤ π), the
    /// swap would fold the quad, or it would create an existing edge.
    fn relax(&mut self, pos: &[DVec3], n: usize, exists: &impl Fn(usize, usize) -> bool) {
        let limit = 20 * self.tris.len() + 100;
        let mut swaps = 0usize;
        loop {
            let mut any = false;
            for t in 0..self.tris.len() {
                for e in 0..3 {
                    let tri = self.tris[t];
                    let (a, b) = (tri[e], tri[(e + 1) % 3]);
                    // Each interior edge once: from its lower-numbered triangle.
                    let Some(&u) = self.half.get(&(b, a)) else {
                        continue;
                    };
                    if (u as usize) < t {
                        continue;
                    }
                    if self.try_swap(t, e, u as usize, pos, n, exists) {
                        any = true;
                        swaps += 1;
                        if swaps >= limit {
                            return;
                        }
                        break;
                    }
                }
            }
            if !any {
                return;
            }
        }
    }

    fn try_swap(
        &mut self,
        t: usize,
        e: usize,
        u: usize,
        pos: &[DVec3],
        n: usize,
        exists: &impl Fn(usize, usize) -> bool,
    ) -> bool {
        let tri = self.tris[t];
        let (a, b, c) = (tri[e], tri[(e + 1) % 3], tri[(e + 2) % 3]);
        let other = self.tris[u];
        let k = (0..3).find(|&k| other[k] == b && other[(k + 1) % 3] == a);
        let Some(k) = k else { return false };
        let d = other[(k + 2) % 3];
        if c == d || self.half.contains_key(&(c, d)) || self.half.contains_key(&(d, c)) {
            return false;
        }
        if (c as usize) < n && (d as usize) < n && exists(c as usize, d as usize) {
            return false;
        }
        let p = |v: u32| pos[v as usize];
        let angle = |o: DVec3, x: DVec3, y: DVec3| (x - o).angle_between(y - o);
        let opposite = angle(p(c), p(a), p(b)) + angle(p(d), p(b), p(a));
        if !opposite.is_finite() || opposite <= std::f64::consts::PI + 1e-9 {
            return false;
        }
        // The swapped pair must face the way the old pair did (a convex quad).
        let normal = |x: u32, y: u32, z: u32| (p(y) - p(x)).cross(p(z) - p(x));
        let before = normal(a, b, c) + normal(b, a, d);
        let (n1, n2) = (normal(c, a, d), normal(d, b, c));
        if !(n1.dot(before) > 0.0 && n2.dot(before) > 0.0) {
            return false;
        }
        self.half.remove(&(a, b));
        self.half.remove(&(b, a));
        self.set(t, [c, a, d]);
        self.set(u, [d, b, c]);
        true
    }
}

/// The open surface's winding number where [`estimate`] needs it.
pub(crate) enum Level<'a> {
    /// Evaluated by the tree over the open surface.
    Tree(&'a WindingNumber),
    /// The open surface plus these patches (every patch, oriented outward) is closed and
    /// bounds a solid whose winding number is 1 inside and 0 outside: then the open
    /// surface's winding number at `q` is that integer minus the patches' own, which
    /// needs only the patch triangles. [`estimate`] evaluates it just off a patch, on
    /// the side it knows.
    Closed(&'a [PatchTriangles]),
}

/// One patch's triangles for [`Level::Closed`], with what its far field needs.
pub(crate) struct PatchTriangles {
    triangles: Vec<[DVec3; 3]>,
    /// Area-weighted centroid, radius of a ball about it holding every corner, and the
    /// summed area vectors (the dipole moment; the first moment about the area
    /// centroid vanishes for a flat patch).
    centre: DVec3,
    radius: f64,
    area_vector: DVec3,
}

impl PatchTriangles {
    pub(crate) fn new(triangles: Vec<[DVec3; 3]>) -> Self {
        let (mut weight, mut sum, mut area_vector) = (0.0, DVec3::ZERO, DVec3::ZERO);
        for t in &triangles {
            let a = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]);
            let l = a.length();
            weight += l;
            sum += l * (t[0] + t[1] + t[2]) / 3.0;
            area_vector += a;
        }
        let centre = if weight > 0.0 {
            sum / weight
        } else {
            triangles.first().map_or(DVec3::ZERO, |t| t[0])
        };
        let radius = triangles
            .iter()
            .flatten()
            .map(|v| v.distance(centre))
            .fold(0.0, f64::max);
        PatchTriangles {
            triangles,
            centre,
            radius,
            area_vector,
        }
    }

    /// The patch's solid angle seen from `q`: exact within [`FAR`] radii of its centre,
    /// its dipole term beyond (relative error about `(radius / distance)²`).
    fn solid_angle(&self, q: DVec3) -> f64 {
        let r = self.centre - q;
        let d2 = r.length_squared();
        if d2 > (FAR * self.radius).powi(2) {
            return self.area_vector.dot(r) / (d2 * d2.sqrt());
        }
        solid_angle_sum(&self.triangles, q)
    }
}

/// `Σ solid_angle(t, q)` over `tris` with one `atan2`: each triangle's half angle is the
/// argument of `den + i·num` in Van Oosterom and Strackee's formula (see
/// [`solid_angle`](crate::winding::solid_angle), whose in-plane rule it keeps), so the sum is the argument of their
/// product plus the turns it makes, counted where it crosses the negative real axis
/// (each factor turns it by less than π either way).
fn solid_angle_sum(tris: &[[DVec3; 3]], q: DVec3) -> f64 {
    let (mut re, mut im) = (1.0f64, 0.0f64);
    let mut turns = 0i32;
    for t in tris {
        let (a, b, c) = (t[0] - q, t[1] - q, t[2] - q);
        let num = a.dot(b.cross(c));
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        let l = la * lb * lc;
        if num.abs() <= l * crate::winding::COPLANAR {
            continue;
        }
        let den = l + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        // The factor scaled by 1/l (its modulus is then at most 4).
        let inv = 1.0 / l;
        let (fr, fi) = (den * inv, num * inv);
        let nr = re * fr - im * fi;
        // `+ 0.0` turns −0 into +0, so the axis itself counts as the upper half plane.
        let ni = (re * fi + im * fr) + 0.0;
        if im >= 0.0 && ni < 0.0 && fi > 0.0 {
            turns += 1;
        } else if im < 0.0 && ni >= 0.0 && fi < 0.0 {
            turns -= 1;
        }
        (re, im) = (nr, ni);
        let m = re.abs().max(im.abs());
        if !(1e-100..=1e100).contains(&m) {
            (re, im) = (re / m, im / m);
        }
    }
    2.0 * (im.atan2(re) + std::f64::consts::TAU * f64::from(turns))
}

/// Distance, in patch radii, beyond which [`Level::Closed`] takes a patch's dipole term.
const FAR: f64 = 3.0;

impl Level<'_> {
    /// The winding number at `p + h·n` and `p − h·n`, with `n` the patch's outward normal
    /// at `p` and `h` small against the patch's curvature.
    fn across(&self, p: DVec3, n: DVec3, h: f64) -> (f64, f64) {
        let (out, inn) = (p + n * h, p - n * h);
        match self {
            Level::Tree(wn) => (wn.at(out), wn.at(inn)),
            Level::Closed(patches) => {
                let (mut s_out, mut s_in) = (0.0, 0.0);
                for patch in *patches {
                    s_out += patch.solid_angle(out);
                    s_in += patch.solid_angle(inn);
                }
                let k = 0.25 * std::f64::consts::FRAC_1_PI;
                (-s_out * k, 1.0 - s_in * k)
            }
        }
    }
}

/// The volume between a patch (triangles `tris` on `pos`, new vertices `movable`) and
/// the level `w = ½` on either side of it, to first order: `Σ area · |w − ½| / |∂w/∂n|`
/// over the new vertices (at most [`ESTIMATE_SAMPLES`] of them, evenly strided, scaled
/// to the patch's area), with `w` and its derivative along the vertex
/// normal `n` from central differences across the patch. `None` when some vertex's
/// level is farther than `limit` by this estimate (the patch spans something else).
pub(crate) fn estimate(
    level: &Level<'_>,
    pos: &[DVec3],
    tris: &[[u32; 3]],
    movable: std::ops::Range<usize>,
    sigma: &[f64],
    limit: f64,
) -> Option<f64> {
    let first = movable.start;
    let m = movable.len();
    let mut area = vec![0.0f64; m];
    let mut normal = vec![DVec3::ZERO; m];
    for t in tris {
        let [a, b, c] = t.map(|i| pos[i as usize]);
        let cross = (b - a).cross(c - a);
        // A third of the triangle's area to each corner.
        let third = cross.length() / 6.0;
        for &v in t {
            if let Some(k) = (v as usize).checked_sub(first).filter(|&k| k < m) {
                area[k] += third;
                normal[k] += cross;
            }
        }
    }
    // At most ESTIMATE_SAMPLES vertices, evenly strided, scaled by area.
    let stride = m.div_ceil(ESTIMATE_SAMPLES).max(1);
    let (mut volume, mut sampled) = (0.0, 0.0);
    for k in (0..m).step_by(stride) {
        let n = normal[k].normalize_or_zero();
        if n == DVec3::ZERO {
            return None;
        }
        sampled += area[k];
        let h = 0.05 * sigma[k];
        let (w_out, w_in) = level.across(pos[first + k], n, h);
        let w = 0.5 * (w_out + w_in);
        let slope = (w_in - w_out) / (2.0 * h);
        let d = (w - 0.5).abs() / slope.abs();
        if d.is_nan() || d >= limit {
            return None;
        }
        // Unsigned: a level that weaves to both sides of the patch (the zigzag of a
        // loop along a mesh's edges) is as far from it as one to one side, though the
        // signed volumes would cancel.
        volume += d * area[k];
    }
    let total: f64 = area.iter().sum();
    Some(if sampled > 0.0 {
        volume * total / sampled
    } else {
        0.0
    })
}

/// Vertices of a patch that [`estimate`] evaluates at most.
const ESTIMATE_SAMPLES: usize = 16;

/// What [`fit`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Fit {
    /// Moved; this many vertices ended on the level (to 10⁻⁴ in `w`).
    Fitted(usize),
    /// Nothing to move.
    Close,
    /// Fitting would fold the patch or move it away from the hole: left as it was.
    Rejected,
}

/// A vertex may move this many times its distance to the loop.
const REACH: f64 = 4.0;

/// Fraction of a patch's vertices that must end on the level for the fit to be kept.
const MIN_ON_LEVEL: f64 = 0.9;

/// Rounds of [`fit`] at most.
const FIT_ROUNDS: usize = 24;

/// Moves the new vertices `movable` (indices into `pos`) of one patch (triangles `tris`
/// on `pos`, oriented outward) onto `wn = ½`, in rounds: each vertex steps along its
/// current vertex normal towards the level (at most its `sigma` per round, regula falsi
/// once the level is within reach), then the patch is relaxed tangentially (each vertex
/// towards the mean of its neighbours, within its tangent plane) so its triangles keep
/// their shape while it bulges; a vertex whose move would flip one of its triangles
/// stays where it was that round; one carried farther from its start than [`REACH`] ×
/// its distance to the loop (or `limit`) stays where it was from then on. A patch with a
/// collapsed triangle, or with fewer than [`MIN_ON_LEVEL`] of its vertices on the level
/// in the end, is put back ([`Fit::Rejected`]).
pub(crate) fn fit(
    wn: &WindingNumber,
    pos: &mut [DVec3],
    tris: &[[u32; 3]],
    movable: std::ops::Range<usize>,
    sigma: &[f64],
    limit: f64,
) -> Fit {
    if movable.is_empty() {
        return Fit::Close;
    }
    let first = movable.start;
    let m = movable.len();
    let local = |v: u32| (v as usize).checked_sub(first).filter(|&k| k < m);
    // Neighbours and incident triangles of each movable vertex.
    let mut ring: Vec<Vec<u32>> = vec![Vec::new(); m];
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); m];
    for (t, tri) in tris.iter().enumerate() {
        for e in 0..3 {
            if let Some(k) = local(tri[e]) {
                around[k].push(t as u32);
                for o in [tri[(e + 1) % 3], tri[(e + 2) % 3]] {
                    if !ring[k].contains(&o) {
                        ring[k].push(o);
                    }
                }
            }
        }
    }
    let face = |pos: &[DVec3], t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| pos[i as usize]);
        (b - a).cross(c - a)
    };
    let start: Vec<DVec3> = pos[movable.clone()].to_vec();
    // How far each vertex may go: REACH × its distance to the loop (the level leaves the
    // loop at an angle, and near the loop it is ill-defined: it turns around the
    // boundary curve), at most `limit`.
    let mut boundary: Vec<u32> = tris
        .iter()
        .flatten()
        .copied()
        .filter(|&v| local(v).is_none())
        .collect();
    boundary.sort_unstable();
    boundary.dedup();
    let reach: Vec<f64> = start
        .iter()
        .map(|p| {
            let d = boundary
                .iter()
                .map(|&b| (pos[b as usize] - *p).length())
                .fold(f64::INFINITY, f64::min);
            (REACH * d).min(limit)
        })
        .collect();
    let tol = 1e-4;
    let mut on_level = vec![false; m];
    let mut frozen = vec![false; m];
    for round in 0..FIT_ROUNDS {
        let faces: Vec<DVec3> = tris.iter().map(|t| face(pos, t)).collect();
        let normal = |k: usize| -> Option<DVec3> {
            around[k]
                .iter()
                .map(|&t| faces[t as usize])
                .sum::<DVec3>()
                .try_normalize()
        };
        // Step towards the level.
        let mut moved = 0usize;
        let mut largest = 0.0f64;
        let old: Vec<DVec3> = pos[movable.clone()].to_vec();
        for k in 0..m {
            if frozen[k] {
                continue;
            }
            let p0 = old[k];
            let f0 = wn.at(p0) - 0.5;
            if f0.abs() <= tol {
                on_level[k] = true;
                continue;
            }
            on_level[k] = false;
            // Along the patch normal, oriented outward by the winding number's gradient
            // (forward differences). Near the loop the gradient turns around the
            // boundary curve; where it is nearly tangent to the patch the vertex waits
            // for its neighbours (relaxation) instead.
            let h = 0.05 * sigma[k];
            let w0 = f0 + 0.5;
            let grad = DVec3::new(
                wn.at(p0 + DVec3::X * h) - w0,
                wn.at(p0 + DVec3::Y * h) - w0,
                wn.at(p0 + DVec3::Z * h) - w0,
            );
            let (Some(n), Some(g)) = (normal(k), (-grad).try_normalize()) else {
                continue;
            };
            let along = n.dot(g);
            if along.abs() < 0.2 {
                continue;
            }
            let dir = if along > 0.0 { n } else { -n };
            let s = step_to_level(wn, p0, dir, f0, 2.0 * sigma[k]);
            if s != 0.0 {
                pos[first + k] = p0 + dir * s;
                moved += 1;
                largest = largest.max(s.abs() / sigma[k]);
            }
        }
        // Converged: every step below a thousandth of the spacing.
        let converged = largest < 1e-3;
        // Tangential relaxation while the patch still moves much (then only projection).
        if round + 2 < FIT_ROUNDS && largest > 0.05 {
            let snapshot: Vec<DVec3> = pos.to_vec();
            let faces: Vec<DVec3> = tris.iter().map(|t| face(&snapshot, t)).collect();
            for k in 0..m {
                if frozen[k] {
                    continue;
                }
                let Some(n) = around[k]
                    .iter()
                    .map(|&t| faces[t as usize])
                    .sum::<DVec3>()
                    .try_normalize()
                else {
                    continue;
                };
                let p = snapshot[first + k];
                let mean = ring[k].iter().map(|&o| snapshot[o as usize]).sum::<DVec3>()
                    / ring[k].len().max(1) as f64;
                let d = mean - p;
                pos[first + k] = p + 0.5 * (d - n * d.dot(n));
            }
        }
        // A vertex carried farther than its reach from its start goes back to where it
        // was this round and stays there.
        for k in 0..m {
            if (pos[first + k] - start[k]).length() > reach[k] {
                pos[first + k] = old[k];
                frozen[k] = true;
                on_level[k] = false;
            }
        }
        // Undo the moves of vertices whose triangles would flip; a round that still
        // flips one is undone whole, and fitting stops there.
        for _ in 0..4 {
            let mut undone = false;
            for (t, tri) in tris.iter().enumerate() {
                if face(pos, tri).dot(faces[t]) > 0.0 {
                    continue;
                }
                for &v in tri {
                    if let Some(k) = local(v) {
                        if pos[v as usize] != old[k] {
                            pos[v as usize] = old[k];
                            undone = true;
                        }
                    }
                }
            }
            if !undone {
                break;
            }
        }
        let flipped = tris.iter().zip(&faces).any(|(t, f)| {
            face(pos, t).dot(*f).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        });
        if flipped {
            pos[movable.clone()].copy_from_slice(&old);
            break;
        }
        if moved == 0 || converged {
            break;
        }
    }
    // Every triangle keeps an area (rounds never flip one).
    let flat = tris.iter().any(|t| {
        let n = face(pos, t);
        n == DVec3::ZERO || !n.is_finite()
    });
    // Most vertices must have found the level: otherwise the patch spans something
    // else than the hole's level surface (or only parts of it moved).
    let reached = on_level.iter().filter(|&&b| b).count();
    if flat || (reached as f64) < MIN_ON_LEVEL * m as f64 {
        pos[movable].copy_from_slice(&start);
        return Fit::Rejected;
    }
    Fit::Fitted(reached)
}

/// The signed step along `dir` from `p0` (where `wn − ½ = f0 ≠ 0`) towards `wn = ½`: to
/// the level when it lies within `reach` (regula falsi, Illinois), else `±reach` (or
/// half of it) when that brings `w` closer to ½; 0 when neither does, or when the sign
/// change within reach is the open surface itself.
fn step_to_level(wn: &WindingNumber, p0: DVec3, dir: DVec3, f0: f64, reach: f64) -> f64 {
    if !(reach > 0.0 && reach.is_finite()) {
        return 0.0;
    }
    let f = |s: f64| wn.at(p0 + dir * s) - 0.5;
    // Inside (w > ½): the level is outward, along the outward normal.
    let mut s1 = if f0 > 0.0 { reach } else { -reach };
    let mut f1 = f(s1);
    if (f1 > 0.0) == (f0 > 0.0) && f1 != 0.0 {
        // No level within reach: a full step, if it brings w closer to ½ (near the loop
        // w turns around the boundary curve, and a step along the normal can lead
        // around it, away from the level); else a half step on the same terms.
        if f1.abs() < f0.abs() {
            return s1;
        }
        s1 *= 0.5;
        f1 = f(s1);
        if (f1 > 0.0) == (f0 > 0.0) && f1 != 0.0 {
            return if f1.abs() < f0.abs() { s1 } else { 0.0 };
        }
    }
    let (mut a, mut fa, mut b, mut fb) = (0.0f64, f0, s1, f1);
    let tol = 1e-4 * reach;
    let mut side = 0i8;
    for _ in 0..30 {
        if fb == 0.0 || (b - a).abs() <= tol {
            break;
        }
        let c = (a * fb - b * fa) / (fb - fa);
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if (fc > 0.0) == (fb > 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    // A sign change that does not shrink is the surface itself (w jumps by 1 across
    // it), not the level: no step.
    if fa.abs().min(fb.abs()) > JUMP {
        return 0.0;
    }
    if fa.abs() < fb.abs() {
        a
    } else {
        b
    }
}

/// `|w − ½|` left at both ends of a converged bracket above which the bracket holds the
/// open surface (a jump of w), not its ½ level.
const JUMP: f64 = 0.05;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::Rng;
    use crate::winding::solid_angle;

    /// The one-`atan2` sum against the per-triangle sum: random fans and closed
    /// octahedra seen from points near, inside and far, and from their own corners.
    #[test]
    fn solid_angle_sum_matches_the_sum_of_solid_angles() {
        let mut rng = Rng::new(11);
        for case in 0..400 {
            let n = 3 + case % 40;
            let centre = rng.in_unit_ball();
            // A wavy fan of n triangles around `centre` (a patch), some cases closed
            // up by a second fan below (a solid: sums near ±4π).
            let ring: Vec<DVec3> = (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    centre
                        + DVec3::new(a.cos(), a.sin(), 0.3 * (3.0 * a).sin())
                        + rng.in_unit_ball() * 0.05
                })
                .collect();
            let top = centre + DVec3::Z * (0.5 * rng.in_unit_ball().x);
            let mut tris: Vec<[DVec3; 3]> =
                (0..n).map(|k| [top, ring[k], ring[(k + 1) % n]]).collect();
            if case % 2 == 1 {
                let bottom = centre - DVec3::Z * 0.8;
                tris.extend((0..n).map(|k| [bottom, ring[(k + 1) % n], ring[k]]));
            }
            for probe in 0..8 {
                let q = match probe {
                    0 => top,
                    1 => ring[0],
                    2 => centre,
                    _ => centre + rng.in_unit_ball() * (0.2 * probe as f64),
                };
                let one: f64 = tris.iter().map(|t| solid_angle(t[0], t[1], t[2], q)).sum();
                let fast = solid_angle_sum(&tris, q);
                assert!(
                    (one - fast).abs() <= 1e-9,
                    "case {case} probe {probe}: {one} vs {fast}"
                );
            }
        }
    }
}
