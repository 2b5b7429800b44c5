//! Closedness, orientation and volume, computed here from the raw buffers.
//!
//! Nothing in this module calls into `shardfall`'s own topology code: the checker has
//! to catch the library's mistakes, so it welds and counts on its own.

use glam::DVec3;
use shardfall::mesh::Mesh;
use std::collections::HashMap;

/// A position as a hashable key: its exact bits, with `-0.0` read as `0.0` (the two are
/// the same point; a cutter may legitimately produce either).
pub(crate) fn position_key(p: DVec3) -> [u64; 3] {
    [
        (p.x + 0.0).to_bits(),
        (p.y + 0.0).to_bits(),
        (p.z + 0.0).to_bits(),
    ]
}

/// The mesh's triangles with vertices welded by exact position.
///
/// Returns one welded index triple per triangle and the number of welded vertices.
fn weld(mesh: &Mesh) -> Result<(Vec<[u32; 3]>, usize), String> {
    let mut ids: HashMap<[u64; 3], u32> = HashMap::with_capacity(mesh.positions.len());
    let mut remap = Vec::with_capacity(mesh.positions.len());
    for (i, p) in mesh.positions.iter().enumerate() {
        if !p.is_finite() {
            return Err(format!("vertex {i} is not finite: {p}"));
        }
        let next = ids.len() as u32;
        remap.push(*ids.entry(position_key(*p)).or_insert(next));
    }
    let mut tris = Vec::with_capacity(mesh.indices.len());
    for (t, tri) in mesh.indices.iter().enumerate() {
        let mut w = [0u32; 3];
        for (k, &i) in tri.iter().enumerate() {
            w[k] = *remap.get(i as usize).ok_or_else(|| {
                format!(
                    "triangle {t} has index {i}, out of range ({} vertices)",
                    remap.len()
                )
            })?;
        }
        tris.push(w);
    }
    Ok((tris, ids.len()))
}

/// Checks that `mesh` is a closed, consistently oriented 2-manifold.
///
/// Vertices are welded by exact position bits (so seams split for UVs or normals do not
/// count as holes). Then:
/// - no triangle uses the same welded vertex twice (a degenerate index triangle);
/// - every undirected edge is used by exactly two triangles, once in each direction
///   (closed, no non-manifold edge, consistent winding);
/// - around every welded vertex, the triangles form a single cycle (the vertex link is
///   one disk, so two solids touching at one vertex, a "bowtie", are rejected).
///
/// The error names the first offending triangle, edge or vertex and its position.
pub fn check_closed_manifold(mesh: &Mesh) -> Result<(), String> {
    if mesh.indices.is_empty() {
        return Err("mesh has no triangles".into());
    }
    let (tris, _) = weld(mesh)?;
    let pos_of = |t: usize, k: usize| mesh.positions[mesh.indices[t][k] as usize];

    for (t, &[a, b, c]) in tris.iter().enumerate() {
        if a == b || b == c || c == a {
            return Err(format!(
                "triangle {t} is degenerate (repeats a vertex): {}, {}, {}",
                pos_of(t, 0),
                pos_of(t, 1),
                pos_of(t, 2)
            ));
        }
    }

    // Directed edge -> (count, a triangle using it).
    let mut directed: HashMap<(u32, u32), (u32, usize)> = HashMap::with_capacity(tris.len() * 3);
    for (t, &[a, b, c]) in tris.iter().enumerate() {
        for (u, v) in [(a, b), (b, c), (c, a)] {
            directed.entry((u, v)).or_insert((0, t)).0 += 1;
        }
    }
    // Visit in a fixed order so the reported problem does not depend on hash order.
    let mut edges: Vec<_> = directed.iter().map(|(&k, &v)| (k, v)).collect();
    edges.sort_unstable_by_key(|&(k, (_, t))| (t, k));
    for &((u, v), (count, t)) in &edges {
        let reverse = directed.get(&(v, u)).map_or(0, |e| e.0);
        let describe = || {
            let k = tris[t].iter().position(|&w| w == u).unwrap_or(0);
            let l = tris[t].iter().position(|&w| w == v).unwrap_or(0);
            format!("edge {} -> {} (triangle {t})", pos_of(t, k), pos_of(t, l))
        };
        if count + reverse > 2 {
            return Err(format!(
                "non-manifold {}: used by {} triangles",
                describe(),
                count + reverse
            ));
        }
        if count == 2 {
            return Err(format!(
                "inconsistent winding at {}: both triangles run the same way",
                describe()
            ));
        }
        if reverse == 0 {
            return Err(format!(
                "boundary {}: used by one triangle only",
                describe()
            ));
        }
    }

    // Vertex links: each corner (v; a, b) of a triangle contributes the link edge a -> b.
    // With the edge checks above passing, every link vertex has one edge in and one out,
    // so the link is a union of cycles; it must be exactly one.
    let mut corners: Vec<(u32, u32, u32, usize)> = Vec::with_capacity(tris.len() * 3);
    for (t, &[a, b, c]) in tris.iter().enumerate() {
        corners.push((a, b, c, t));
        corners.push((b, c, a, t));
        corners.push((c, a, b, t));
    }
    corners.sort_unstable();
    let mut start = 0;
    while start < corners.len() {
        let v = corners[start].0;
        let end = start + corners[start..].iter().take_while(|c| c.0 == v).count();
        let group = &corners[start..end];
        // `group` is sorted by link-edge origin, so the successor of a link vertex is
        // found by binary search.
        let first = group[0].1;
        let mut at = first;
        let mut steps = 0usize;
        loop {
            let i = group
                .binary_search_by_key(&at, |c| c.1)
                .map_err(|_| format!("vertex {} has a broken link", pos_of(group[0].3, 0)))?;
            at = group[i].2;
            steps += 1;
            if at == first || steps > group.len() {
                break;
            }
        }
        if steps != group.len() {
            let t = group[0].3;
            let k = tris[t].iter().position(|&w| w == v).unwrap_or(0);
            return Err(format!(
                "vertex {} is not a manifold vertex: its {} triangles form more than one fan \
                 (e.g. two solids touching at a point)",
                pos_of(t, k),
                group.len()
            ));
        }
        start = end;
    }
    Ok(())
}

/// Volume by the divergence theorem, about a local origin (the first vertex) so that
/// large coordinates keep their precision. Positive for an outward-oriented closed mesh.
#[must_use]
pub fn volume(mesh: &Mesh) -> f64 {
    let Some(&origin) = mesh.positions.first() else {
        return 0.0;
    };
    let mut sum = 0.0;
    for &[a, b, c] in &mesh.indices {
        let pa = mesh.positions[a as usize] - origin;
        let pb = mesh.positions[b as usize] - origin;
        let pc = mesh.positions[c as usize] - origin;
        sum += pa.dot(pb.cross(pc));
    }
    sum / 6.0
}

/// Checks that the mesh encloses positive volume (its triangles face outward).
///
/// This is a whole-mesh test: a closed mesh turned inside out fails it, as does a single
/// flipped component that outweighs the rest. Run [`check_closed_manifold`] first; on an
/// open mesh the volume means nothing.
pub fn check_oriented_outward(mesh: &Mesh) -> Result<(), String> {
    let v = volume(mesh);
    if v > 0.0 {
        Ok(())
    } else {
        Err(format!("mesh encloses volume {v:e}; triangles face inward"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures;

    #[test]
    fn accepts_every_fixture() {
        for (name, mesh) in [
            ("cube", fixtures::unit_cube()),
            ("icosphere", fixtures::icosphere(2)),
            ("l_shape", fixtures::l_shape()),
            ("torus", fixtures::torus(0.25, 1.0, 8, 16)),
            ("two_cubes", fixtures::two_cubes()),
        ] {
            check_closed_manifold(&mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
            check_oriented_outward(&mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn rejects_an_open_cube() {
        let mut cube = fixtures::unit_cube();
        cube.indices.pop();
        cube.surfaces.pop();
        let err = check_closed_manifold(&cube).unwrap_err();
        assert!(err.contains("boundary"), "{err}");
    }

    #[test]
    fn rejects_a_flipped_triangle() {
        let mut cube = fixtures::unit_cube();
        cube.indices[3].swap(1, 2);
        let err = check_closed_manifold(&cube).unwrap_err();
        assert!(err.contains("inconsistent"), "{err}");
    }

    #[test]
    fn rejects_a_bowtie_vertex() {
        // Two tetrahedra touching at the origin: every edge is fine, the vertex is not.
        let tet = |s: f64| {
            let p = vec![
                DVec3::ZERO,
                DVec3::new(s, 0.0, 0.0),
                DVec3::new(0.0, s, 0.0),
                DVec3::new(0.0, 0.0, s),
            ];
            let mut m = Mesh::new(p, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]);
            if volume(&m) < 0.0 {
                m.indices.iter_mut().for_each(|t| t.swap(1, 2));
            }
            m
        };
        let mut bowtie = tet(1.0);
        bowtie.append(&tet(-1.0));
        let err = check_closed_manifold(&bowtie).unwrap_err();
        assert!(err.contains("not a manifold vertex"), "{err}");
    }

    #[test]
    fn rejects_a_degenerate_index_triangle() {
        let mut cube = fixtures::unit_cube();
        let [a, b, _] = cube.indices[0];
        cube.indices.push([a, b, a]);
        cube.surfaces.push(cube.surfaces[0]);
        let err = check_closed_manifold(&cube).unwrap_err();
        assert!(err.contains("degenerate"), "{err}");
    }

    #[test]
    fn rejects_a_doubled_face() {
        let mut cube = fixtures::unit_cube();
        let t = cube.indices[0];
        cube.indices.push(t);
        cube.surfaces.push(cube.surfaces[0]);
        assert!(check_closed_manifold(&cube).is_err());
    }

    #[test]
    fn welds_split_seams() {
        // Duplicate every vertex of every triangle: topology must not change.
        let cube = fixtures::unit_cube();
        let mut positions = Vec::new();
        let mut indices = Vec::new();
        for t in 0..cube.triangle_count() {
            let base = positions.len() as u32;
            positions.extend(cube.triangle(t));
            indices.push([base, base + 1, base + 2]);
        }
        check_closed_manifold(&Mesh::new(positions, indices)).unwrap();
    }

    #[test]
    fn rejects_inside_out_and_nan() {
        let mut cube = fixtures::unit_cube();
        cube.indices.iter_mut().for_each(|t| t.swap(1, 2));
        check_closed_manifold(&cube).unwrap();
        assert!(check_oriented_outward(&cube).is_err());
        let mut nan = fixtures::unit_cube();
        nan.positions[0].x = f64::NAN;
        assert!(check_closed_manifold(&nan)
            .unwrap_err()
            .contains("not finite"));
    }

    #[test]
    fn volumes_of_fixtures() {
        assert!((volume(&fixtures::unit_cube()) - 1.0).abs() < 1e-15);
        assert!((volume(&fixtures::l_shape()) - 3.0).abs() < 1e-14);
        assert!((volume(&fixtures::two_cubes()) - 2.0).abs() < 1e-14);
        let far = fixtures::unit_cube().translated(DVec3::splat(1.0e6));
        assert!((volume(&far) - 1.0).abs() < 1e-9);
    }
}
