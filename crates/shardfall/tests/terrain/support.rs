//! Terrains built in code and the checks the terrain tests share.

use std::collections::HashMap;

use glam::{DVec2, DVec3, Vec2, Vec3};
use shardfall::mesh::Mesh;
use shardfall::terrain::CraterProfile;

/// Horizontal coordinates in the y-up frame.
pub fn h2(p: DVec3) -> DVec2 {
    DVec2::new(p.x, p.z)
}

/// A regular grid terrain over global grid nodes `i0..=i1` × `j0..=j1` (cell `cell`
/// metres, x = i · cell, z = j · cell), heights from `height`, each cell split along the
/// diagonal `flip(i, j)` chooses. Tiles built from adjacent ranges share their border
/// nodes bit for bit. Normals point up, UVs are the node's global grid coordinates.
pub fn grid_tile(
    (i0, i1): (i64, i64),
    (j0, j1): (i64, i64),
    cell: f64,
    height: &dyn Fn(f64, f64) -> f64,
    flip: &dyn Fn(i64, i64) -> bool,
) -> Mesh {
    let w = (i1 - i0 + 1) as usize;
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for j in j0..=j1 {
        for i in i0..=i1 {
            let (x, z) = (i as f64 * cell, j as f64 * cell);
            positions.push(DVec3::new(x, height(x, z), z));
            uvs.push(Vec2::new(i as f32, j as f32));
        }
    }
    let at = |i: i64, j: i64| ((j - j0) as usize * w + (i - i0) as usize) as u32;
    let mut indices = Vec::new();
    for j in j0..j1 {
        for i in i0..i1 {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
            // Counter-clockwise seen from +y: (i,j) → (i,j+1) → (i+1,j).
            if flip(i, j) {
                indices.push([a, c, d]);
                indices.push([a, d, b]);
            } else {
                indices.push([a, c, b]);
                indices.push([c, d, b]);
            }
        }
    }
    let mut mesh = Mesh::new(positions, indices);
    mesh.normals = Some(vec![Vec3::Y; mesh.positions.len()]);
    mesh.uvs = Some(uvs);
    mesh
}

/// The flat plane `y = 0`.
pub fn flat(_: f64, _: f64) -> f64 {
    0.0
}

/// Gentle hills.
pub fn hills(x: f64, z: f64) -> f64 {
    3.0 * (x * 0.05).sin() + 2.0 * (z * 0.07).cos() + 0.01 * x
}

pub fn no_flip(_: i64, _: i64) -> bool {
    false
}

pub fn checker(i: i64, j: i64) -> bool {
    (i + j) % 2 == 0
}

pub fn merged(meshes: &[Mesh]) -> Mesh {
    let mut out = Mesh::default();
    for m in meshes {
        out.append(m);
    }
    out
}

fn key(p: DVec3) -> [u64; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

/// An undirected edge by its end keys, and its use count with the two end points.
type EdgeUses = HashMap<([u64; 3], [u64; 3]), (usize, DVec3, DVec3)>;

/// Edges used by exactly one triangle, with vertices identified by bit-identical
/// position (so copies in different tiles or across UV seams are the same point).
/// Triangles with a repeated point are skipped.
pub fn open_edges(mesh: &Mesh) -> Vec<(DVec3, DVec3)> {
    let mut count: EdgeUses = HashMap::new();
    for t in 0..mesh.triangle_count() {
        let p = mesh.triangle(t);
        if key(p[0]) == key(p[1]) || key(p[1]) == key(p[2]) || key(p[0]) == key(p[2]) {
            continue;
        }
        for i in 0..3 {
            let (a, b) = (p[i], p[(i + 1) % 3]);
            let (ka, kb) = (key(a), key(b));
            let k = if ka < kb { (ka, kb) } else { (kb, ka) };
            count.entry(k).or_insert((0, a, b)).0 += 1;
        }
    }
    count
        .into_values()
        .filter(|e| e.0 == 1)
        .map(|e| (e.1, e.2))
        .collect()
}

fn on_segment(p: DVec2, a: DVec2, b: DVec2, eps: f64) -> bool {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
    (a + ab * t - p).length() <= eps
}

/// Every open edge after the crater lies (horizontally) on an open edge of the input:
/// refinement opened nothing and left no T-junction (a hanging vertex shows up as open
/// edges across the interior). `eps` is absolute, in metres.
pub fn assert_no_new_open_edges(before: &Mesh, after: &Mesh, eps: f64) {
    let old = open_edges(before);
    let new = open_edges(after);
    for (a, b) in &new {
        let (a2, b2) = (h2(*a), h2(*b));
        let ok = old.iter().any(|(c, d)| {
            on_segment(a2, h2(*c), h2(*d), eps) && on_segment(b2, h2(*c), h2(*d), eps)
        });
        assert!(ok, "new open edge {a:?} – {b:?} (T-junction or crack)");
    }
}

/// The height of the original surface above horizontal point `x` (first triangle that
/// contains it; the test terrains are height fields).
pub struct Original<'a> {
    mesh: &'a Mesh,
    boxes: Vec<(DVec2, DVec2)>,
}

impl<'a> Original<'a> {
    pub fn new(mesh: &'a Mesh) -> Self {
        let boxes = (0..mesh.triangle_count())
            .map(|t| {
                let p = mesh.triangle(t).map(h2);
                (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
            })
            .collect();
        Original { mesh, boxes }
    }

    pub fn height_at(&self, x: DVec2) -> Option<f64> {
        for (t, (lo, hi)) in self.boxes.iter().enumerate() {
            if x.x < lo.x - 1e-9 || x.y < lo.y - 1e-9 || x.x > hi.x + 1e-9 || x.y > hi.y + 1e-9 {
                continue;
            }
            let p = self.mesh.triangle(t);
            let (a, b, c) = (h2(p[0]), h2(p[1]), h2(p[2]));
            let det = (b - a).perp_dot(c - a);
            if det.abs() < 1e-12 {
                continue;
            }
            let l1 = (x - a).perp_dot(c - a) / det;
            let l2 = (b - a).perp_dot(x - a) / det;
            let l0 = 1.0 - l1 - l2;
            if l0 >= -1e-9 && l1 >= -1e-9 && l2 >= -1e-9 {
                return Some(l0 * p[0].y + l1 * p[1].y + l2 * p[2].y);
            }
        }
        None
    }
}

/// What [`check_profile`] measured.
#[derive(Debug, Default)]
pub struct ProfileCheck {
    pub samples: usize,
    pub bowl_samples: usize,
    pub max_error: f64,
}

/// Samples points inside every triangle of `after` near the crater and compares the
/// interpolated height with the original surface plus the analytic profile. The error is
/// bounded by `L · h` (L the profile's Lipschitz constant, h the triangle's longest
/// horizontal edge) everywhere, and by `M h² / 2` (M the bowl's curvature bound) on
/// triangles inside the bowl.
pub fn check_profile(
    original: &Mesh,
    after: &Mesh,
    centre: DVec3,
    r: f64,
    profile: &CraterProfile,
) -> ProfileCheck {
    let orig = Original::new(original);
    let c = h2(centre);
    let outer = profile.lip_radius(r);
    let lip_l = profile.lipschitz(r);
    let curv = profile.bowl_curvature(r);
    let bary = [
        [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
        [0.6, 0.2, 0.2],
        [0.2, 0.6, 0.2],
        [0.2, 0.2, 0.6],
        [0.05, 0.475, 0.475],
        [0.475, 0.05, 0.475],
        [0.475, 0.475, 0.05],
    ];
    let mut out = ProfileCheck::default();
    for t in 0..after.triangle_count() {
        let p = after.triangle(t);
        let q = p.map(h2);
        let h = (0..3)
            .map(|i| q[i].distance(q[(i + 1) % 3]))
            .fold(0.0, f64::max);
        if q.iter().all(|v| v.distance(c) > outer + h) {
            continue;
        }
        if (q[1] - q[0]).perp_dot(q[2] - q[0]).abs() < 1e-12 * h * h {
            continue;
        }
        for l in bary {
            let x = q[0] * l[0] + q[1] * l[1] + q[2] * l[2];
            let Some(g) = orig.height_at(x) else { continue };
            let surface = p[0].y * l[0] + p[1].y * l[1] + p[2].y * l[2];
            let d = x.distance(c);
            let want = g + profile.displacement(r, d);
            let err = (surface - want).abs();
            let tiny = 1e-9 * (1.0 + g.abs() + r);
            assert!(
                err <= lip_l * h + tiny,
                "surface {surface} vs profile {want} at {x:?} (d = {d}): error {err} > L·h = {}",
                lip_l * h
            );
            if q.iter().all(|v| v.distance(c) <= r) {
                let bound = curv * h * h / 2.0 + tiny;
                assert!(
                    err <= bound,
                    "in the bowl at d = {d}: error {err} > M h²/2 = {bound}"
                );
                out.bowl_samples += 1;
            }
            out.max_error = out.max_error.max(err);
            out.samples += 1;
        }
    }
    out
}

/// Longest horizontal edge of any triangle of `mesh` meeting the disc of radius `outer`.
pub fn longest_edge_near(mesh: &Mesh, centre: DVec3, outer: f64) -> f64 {
    let c = h2(centre);
    let mut worst: f64 = 0.0;
    for t in 0..mesh.triangle_count() {
        let q = mesh.triangle(t).map(h2);
        if !meets_disc(q, c, outer) {
            continue;
        }
        for i in 0..3 {
            worst = worst.max(q[i].distance(q[(i + 1) % 3]));
        }
    }
    worst
}

/// The triangle meets the disc (independent of the library's test).
pub fn meets_disc(q: [DVec2; 3], c: DVec2, r: f64) -> bool {
    let det = (q[1] - q[0]).perp_dot(q[2] - q[0]);
    if det.abs() > 0.0 {
        let l1 = (c - q[0]).perp_dot(q[2] - q[0]) / det;
        let l2 = (q[1] - q[0]).perp_dot(c - q[0]) / det;
        if l1 >= 0.0 && l2 >= 0.0 && l1 + l2 <= 1.0 {
            return true;
        }
    }
    (0..3).any(|i| on_segment(c, q[i], q[(i + 1) % 3], r))
}
