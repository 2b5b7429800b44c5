//! Small closed meshes built in code, with known volumes and topology, and an open ground
//! sheet.
//!
//! Built here rather than with `shardfall::mesh::primitives` so that a bug in the
//! library's primitives cannot hide in the tests that use them.

use glam::{DVec2, DVec3};
use shardfall::mesh::Mesh;
use std::collections::HashMap;

/// The cube `[-0.5, 0.5]³`: volume 1, 8 vertices, 12 triangles.
#[must_use]
pub fn unit_cube() -> Mesh {
    let square = [
        DVec2::new(-0.5, -0.5),
        DVec2::new(0.5, -0.5),
        DVec2::new(0.5, 0.5),
        DVec2::new(-0.5, 0.5),
    ];
    prism(&square, 0, -0.5, 0.5)
}

/// Two disjoint unit cubes, centred at the origin and at `(3, 0, 0)`: volume 2.
#[must_use]
pub fn two_cubes() -> Mesh {
    let mut mesh = unit_cube();
    mesh.append(&unit_cube().translated(DVec3::new(3.0, 0.0, 0.0)));
    mesh
}

/// A non-convex closed solid: the L-shaped polygon (0,0) (2,0) (2,1) (1,1) (1,2) (0,2)
/// extruded from `z = 0` to `z = 1`. Volume 3.
#[must_use]
pub fn l_shape() -> Mesh {
    let l = [
        DVec2::new(0.0, 0.0),
        DVec2::new(2.0, 0.0),
        DVec2::new(2.0, 1.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(1.0, 2.0),
        DVec2::new(0.0, 2.0),
    ];
    // The fan from the reflex corner (1, 1) covers the L without overlap.
    prism(&l, 3, 0.0, 1.0)
}

/// A prism over a counter-clockwise polygon that is star-shaped from vertex `apex`,
/// from `z = z0` to `z = z1`.
fn prism(polygon: &[DVec2], apex: usize, z0: f64, z1: f64) -> Mesh {
    let n = polygon.len();
    let mut positions: Vec<DVec3> = polygon.iter().map(|p| p.extend(z0)).collect();
    positions.extend(polygon.iter().map(|p| p.extend(z1)));
    let n32 = n as u32;
    let mut indices = Vec::new();
    for k in 1..n - 1 {
        let i = ((apex + k) % n) as u32;
        let j = ((apex + k + 1) % n) as u32;
        let a = apex as u32;
        indices.push([a + n32, i + n32, j + n32]); // top, facing +z
        indices.push([a, j, i]); // bottom, facing -z
    }
    for i in 0..n32 {
        let j = (i + 1) % n32;
        indices.push([i, j, j + n32]);
        indices.push([i, j + n32, i + n32]);
    }
    Mesh::new(positions, indices)
}

/// An icosphere of radius 1: an icosahedron whose faces are split in four `subdivisions`
/// times, new vertices pushed onto the sphere. `20 · 4^subdivisions` triangles.
#[must_use]
pub fn icosphere(subdivisions: u32) -> Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut positions: Vec<DVec3> = [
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
    let mut indices: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, positions: &mut Vec<DVec3>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let p = ((positions[a as usize] + positions[b as usize]) * 0.5).normalize();
                positions.push(p);
                positions.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(indices.len() * 4);
        for [a, b, c] in indices {
            let ab = mid(a, b, &mut positions);
            let bc = mid(b, c, &mut positions);
            let ca = mid(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        indices = next;
    }
    Mesh::new(positions, indices)
}

/// A torus (genus 1) around the `Y` axis: tube radius `r`, ring radius `big_r`, `n`
/// segments around the tube and `m` around the ring (`n, m ≥ 3`, `r < big_r`).
///
/// Its volume tends to `2π² · big_r · r²` as `n` and `m` grow.
#[must_use]
pub fn torus(r: f64, big_r: f64, n: u32, m: u32) -> Mesh {
    assert!(
        n >= 3 && m >= 3 && r > 0.0 && r < big_r,
        "bad torus parameters"
    );
    let tau = std::f64::consts::TAU;
    let mut positions = Vec::with_capacity((n * m) as usize);
    for i in 0..m {
        let u = tau * f64::from(i) / f64::from(m);
        for j in 0..n {
            let v = tau * f64::from(j) / f64::from(n);
            let ring = big_r + r * v.cos();
            positions.push(DVec3::new(ring * u.cos(), r * v.sin(), ring * u.sin()));
        }
    }
    let at = |i: u32, j: u32| (i % m) * n + (j % n);
    let mut indices = Vec::with_capacity((2 * n * m) as usize);
    for i in 0..m {
        for j in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            indices.push([a, c, b]);
            indices.push([a, d, c]);
        }
    }
    let mut mesh = Mesh::new(positions, indices);
    if crate::volume(&mesh) < 0.0 {
        mesh.indices.iter_mut().for_each(|t| t.swap(1, 2));
    }
    mesh
}

/// An open ground sheet: `n × n` square cells over `size × size` metres at `y = 0`,
/// centred on the origin, two triangles per cell, facing `+Y`.
#[must_use]
pub fn ground_sheet(size: f64, n: u32) -> Mesh {
    let n = n.max(1);
    let at = |k: u32| f64::from(k) / f64::from(n) * size - size / 2.0;
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            positions.push(DVec3::new(at(i), 0.0, at(j)));
        }
    }
    let mut indices = Vec::with_capacity((2 * n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            indices.push([a, c, b]);
            indices.push([b, c, d]);
        }
    }
    Mesh::new(positions, indices)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_counts_and_volume() {
        let s = icosphere(3);
        assert_eq!(s.triangle_count(), 20 * 64);
        let v = crate::volume(&s);
        let ball = 4.0 / 3.0 * std::f64::consts::PI;
        assert!(v > 0.95 * ball && v < ball, "{v}");
        assert!(s.positions.iter().all(|p| (p.length() - 1.0).abs() < 1e-12));
    }

    #[test]
    fn torus_volume_is_near_the_formula() {
        let t = torus(0.25, 1.0, 32, 64);
        let exact = 2.0 * std::f64::consts::PI.powi(2) * 0.25f64.powi(2);
        let v = crate::volume(&t);
        assert!((v - exact).abs() < 0.02 * exact, "{v} vs {exact}");
        // Euler characteristic 0: V - E + F = 0 with E = 3F/2.
        let (vtx, f) = (t.positions.len() as i64, t.triangle_count() as i64);
        assert_eq!(vtx - 3 * f / 2 + f, 0);
    }
}
