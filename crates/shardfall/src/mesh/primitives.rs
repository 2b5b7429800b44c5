//! Closed, outward-oriented meshes built in code, for examples, tests and benchmarks.
//!
//! Every mesh here shares its vertices between triangles (closed by index, not only by
//! position) and puts every triangle on exterior surface 0.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use super::Mesh;

/// Corner `i` of a box: bit 0 selects x, bit 1 y, bit 2 z (0 = min, 1 = max).
fn box_corner(min: DVec3, max: DVec3, i: usize) -> DVec3 {
    DVec3::new(
        if i & 1 == 0 { min.x } else { max.x },
        if i & 2 == 0 { min.y } else { max.y },
        if i & 4 == 0 { min.z } else { max.z },
    )
}

/// The 12 triangles of a box on the corners of [`box_corner`], counter-clockwise seen from
/// outside.
#[rustfmt::skip]
const BOX_TRIANGLES: [[u32; 3]; 12] = [
    [0, 4, 6], [0, 6, 2], // -x
    [1, 3, 7], [1, 7, 5], // +x
    [0, 1, 5], [0, 5, 4], // -y
    [2, 6, 7], [2, 7, 3], // +y
    [0, 2, 3], [0, 3, 1], // -z
    [4, 5, 7], [4, 7, 6], // +z
];

/// An axis-aligned box centred at the origin: 8 vertices, 12 triangles, outward.
///
/// Negative half extents are taken by absolute value so the result is always outward.
#[must_use]
pub fn cuboid(half_extents: DVec3) -> Mesh {
    let h = half_extents.abs();
    box_at(-h, h)
}

/// The axis-aligned box spanning `min` to `max`: 8 vertices, 12 triangles, outward. The
/// corners are exactly `min` and `max` component-wise (no rounding through a centre).
///
/// The two corners may be given in any order; each axis is sorted first.
#[must_use]
pub fn box_at(min: DVec3, max: DVec3) -> Mesh {
    let (lo, hi) = (min.min(max), min.max(max));
    let positions = (0..8).map(|i| box_corner(lo, hi, i)).collect();
    Mesh::new(positions, BOX_TRIANGLES.to_vec())
}

/// The largest subdivision level [`icosphere`] builds (20·4¹⁰ ≈ 21 M triangles).
pub const MAX_ICOSPHERE_SUBDIVISIONS: u32 = 10;

/// A geodesic sphere centred at the origin: an icosahedron whose triangles are split in
/// four `subdivisions` times (20·4ⁿ triangles), vertices pushed onto the sphere. Closed,
/// outward, with unit normals.
///
/// `subdivisions` above [`MAX_ICOSPHERE_SUBDIVISIONS`] is clamped to it.
#[must_use]
pub fn icosphere(subdivisions: u32, radius: f64) -> Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut dirs: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    #[rustfmt::skip]
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ];
    for _ in 0..subdivisions.min(MAX_ICOSPHERE_SUBDIVISIONS) {
        // One midpoint per undirected edge, so neighbouring triangles share it by index.
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 3 / 2);
        let mut mid = |a: u32, b: u32, dirs: &mut Vec<DVec3>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                dirs.push((dirs[a as usize] + dirs[b as usize]).normalize());
                (dirs.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for &[a, b, c] in &tris {
            let ab = mid(a, b, &mut dirs);
            let bc = mid(b, c, &mut dirs);
            let ca = mid(c, a, &mut dirs);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    let normals: Vec<Vec3> = dirs.iter().map(|d| d.as_vec3()).collect();
    let mut mesh = Mesh::new(dirs.iter().map(|d| *d * radius).collect(), tris);
    mesh.normals = Some(normals);
    mesh
}

/// All `meshes` in one mesh (vertices and triangles appended, materials merged by name).
/// The caller keeps them disjoint; nothing is welded or intersected.
#[must_use]
pub fn union_of_disjoint(meshes: &[Mesh]) -> Mesh {
    let mut out = Mesh::default();
    for m in meshes {
        out.append(m);
    }
    out
}
