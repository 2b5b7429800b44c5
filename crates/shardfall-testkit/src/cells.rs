//! Checks that relate fragments to the pattern cells and to each other.

use crate::check::position_key;
use glam::DVec3;
use shardfall::fragment::{Fragment, FragmentSet};
use shardfall::mesh::Mesh;
use shardfall::pattern::{Cell, Pattern};
use shardfall::placement::Placement;
use std::collections::{HashMap, HashSet};

/// True when the world point `p` lies in `cell` placed by `placement`, up to `tol`.
///
/// The test runs in the pattern frame, where the blast radius is 1, so `tol` is a
/// fraction of the blast radius: `p` passes a plane when `(q − point)·n̂ ≤ tol` for its
/// pattern-frame image `q` and the plane's unit normal `n̂`.
#[must_use]
pub fn point_in_cell(p: DVec3, cell: &Cell, placement: &Placement, tol: f64) -> bool {
    let q = placement.to_pattern(p);
    cell.planes.iter().all(|plane| {
        let n = plane.normal.normalize_or_zero();
        (q - plane.point).dot(n) <= tol
    })
}

/// Checks that every vertex of `fragment` lies inside its cell, up to `tol_relative` of
/// the blast radius (see [`point_in_cell`]).
///
/// The cutter works on sites snapped to a grid of 2^-24 blast radii and cuts by their
/// exact bisectors, which may sit ~1e-7 radii from the stored planes: use a tolerance
/// of about `1e-6`, far below any visible gap and far above `f64` rounding.
pub fn check_inside_cell(
    fragment: &Fragment,
    pattern: &Pattern,
    placement: &Placement,
    tol_relative: f64,
) -> Result<(), String> {
    let cell = pattern.cells.get(fragment.cell as usize).ok_or_else(|| {
        format!(
            "fragment names cell {}, pattern has {}",
            fragment.cell,
            pattern.cells.len()
        )
    })?;
    for (i, &p) in fragment.mesh.positions.iter().enumerate() {
        if !point_in_cell(p, cell, placement, tol_relative) {
            let q = placement.to_pattern(p);
            let worst = cell
                .planes
                .iter()
                .map(|pl| (q - pl.point).dot(pl.normal.normalize_or_zero()))
                .fold(f64::NEG_INFINITY, f64::max);
            return Err(format!(
                "vertex {i} {p} of the fragment of cell {} lies {worst:e} blast radii outside it",
                fragment.cell
            ));
        }
    }
    Ok(())
}

/// Exact positions of the vertices of a fragment's cap (interior) triangles.
fn cap_vertices(mesh: &Mesh) -> HashSet<[u64; 3]> {
    let mut set = HashSet::new();
    for (t, tri) in mesh.indices.iter().enumerate() {
        if mesh.surfaces.get(t).is_some_and(|s| s.is_interior()) {
            for &i in tri {
                set.insert(position_key(mesh.positions[i as usize]));
            }
        }
    }
    set
}

/// Checks that neighbouring fragments share their cut vertices bit for bit.
///
/// The formulation: every vertex of a cap triangle of fragment `a` occurs, with a
/// bit-identical position, among the cap-triangle vertices of at least one fragment `b`
/// bonded to `a` (`Bond { a, b }` in either order).
///
/// Why it must hold: a cap is a piece of a cell face with solid on both sides, so the
/// same piece of face is a cap of the fragment(s) across it, which are bonded to `a`;
/// a cap vertex (mesh edge × plane, triangle × cell edge, or cell vertex) lies on that
/// shared face, so it must also be a vertex of the other side's cap unless the other
/// side has a T-junction or a crack there. The check also rejects bonds that are out of
/// order, repeated, self-bonds, out of range, or with non-positive area.
pub fn check_shared_vertices(set: &FragmentSet) -> Result<(), String> {
    let n = set.fragments.len();
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut seen = HashSet::new();
    for bond in &set.bonds {
        let (a, b) = (bond.a as usize, bond.b as usize);
        if a >= b || b >= n {
            return Err(format!(
                "bond ({a}, {b}) is out of order or range ({n} fragments)"
            ));
        }
        if !seen.insert((a, b)) {
            return Err(format!("bond ({a}, {b}) is listed twice"));
        }
        if !(bond.area > 0.0 && bond.area.is_finite()) {
            return Err(format!("bond ({a}, {b}) has area {}", bond.area));
        }
        neighbours[a].push(b);
        neighbours[b].push(a);
    }
    let caps: Vec<HashSet<[u64; 3]>> = set
        .fragments
        .iter()
        .map(|f| cap_vertices(&f.mesh))
        .collect();
    for (a, frag) in set.fragments.iter().enumerate() {
        let mut lonely: Vec<&[u64; 3]> = caps[a]
            .iter()
            .filter(|k| !neighbours[a].iter().any(|&b| caps[b].contains(*k)))
            .collect();
        if !lonely.is_empty() {
            lonely.sort_unstable();
            let k = lonely[0];
            let p = DVec3::new(
                f64::from_bits(k[0]),
                f64::from_bits(k[1]),
                f64::from_bits(k[2]),
            );
            return Err(format!(
                "fragment {a} (cell {}): {} cap vertices appear in no bonded neighbour, e.g. {p} \
                 (neighbours {:?})",
                frag.cell,
                lonely.len(),
                neighbours[a]
            ));
        }
    }
    Ok(())
}

/// Checks that bond areas account for the caps: for every fragment, the total area of
/// its cap triangles equals the sum of the areas of its bonds, within `rel_tol` of the
/// cap area (each piece of cap faces exactly one neighbour across it).
pub fn check_bond_areas(set: &FragmentSet, rel_tol: f64) -> Result<(), String> {
    let mut bonded: HashMap<usize, f64> = HashMap::new();
    for bond in &set.bonds {
        *bonded.entry(bond.a as usize).or_default() += bond.area;
        *bonded.entry(bond.b as usize).or_default() += bond.area;
    }
    for (i, frag) in set.fragments.iter().enumerate() {
        let m = &frag.mesh;
        let cap: f64 = (0..m.triangle_count())
            .filter(|&t| m.surfaces.get(t).is_some_and(|s| s.is_interior()))
            .map(|t| {
                let [a, b, c] = m.triangle(t);
                (b - a).cross(c - a).length() * 0.5
            })
            .sum();
        let bonds = bonded.get(&i).copied().unwrap_or(0.0);
        if (cap - bonds).abs() > rel_tol * cap.max(bonds) {
            return Err(format!(
                "fragment {i} (cell {}): cap area {cap} but its bonds add up to {bonds}",
                frag.cell
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;
    use shardfall::fragment::{Bond, MassProperties};
    use shardfall::mesh::SurfaceId;
    use shardfall::pattern::PatternPlane;

    fn half_space_cell() -> Cell {
        Cell {
            site: DVec3::new(-0.5, 0.0, 0.0),
            planes: vec![PatternPlane {
                point: DVec3::ZERO,
                normal: DVec3::X,
                neighbor: 1,
            }],
        }
    }

    #[test]
    fn point_in_cell_follows_the_placement() {
        let cell = half_space_cell();
        let placement = Placement {
            scale: 2.0,
            rotation: DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
            translation: DVec3::new(10.0, 0.0, 0.0),
        };
        // Pattern +X maps to world +Y; the plane passes through the translation.
        assert!(point_in_cell(
            DVec3::new(10.0, -1.0, 0.0),
            &cell,
            &placement,
            0.0
        ));
        assert!(!point_in_cell(
            DVec3::new(10.0, 1.0, 0.0),
            &cell,
            &placement,
            0.0
        ));
        assert!(point_in_cell(
            DVec3::new(10.0, 0.01, 0.0),
            &cell,
            &placement,
            0.01
        ));
        assert!(!point_in_cell(
            DVec3::new(10.0, 0.03, 0.0),
            &cell,
            &placement,
            0.01
        ));
    }

    /// The unit cube split at x = 0 into two closed halves with shared cut vertices.
    fn split_cube(shift_one_vertex: bool) -> FragmentSet {
        let half = |x0: f64, x1: f64, cap_at_min: bool| {
            let mut m = crate::fixtures::unit_cube();
            for p in &mut m.positions {
                p.x = if p.x < 0.0 { x0 } else { x1 };
            }
            let cap_x = if cap_at_min { x0 } else { x1 };
            for t in 0..m.triangle_count() {
                if m.triangle(t).iter().all(|p| p.x == cap_x) {
                    m.surfaces[t] = SurfaceId::INTERIOR;
                }
            }
            let mass = MassProperties::of_mesh(&m, 1.0);
            let bounds = m.bounds().unwrap();
            Fragment {
                cell: 0,
                mesh: m,
                mass,
                bounds,
                uncut: false,
            }
        };
        let mut right = half(0.0, 0.5, true);
        right.cell = 1;
        if shift_one_vertex {
            let i = right
                .mesh
                .positions
                .iter()
                .position(|p| p.x == 0.0)
                .unwrap();
            right.mesh.positions[i].y += 1e-12;
        }
        FragmentSet {
            fragments: vec![half(-0.5, 0.0, false), right],
            bonds: vec![Bond {
                a: 0,
                b: 1,
                area: 1.0,
            }],
        }
    }

    #[test]
    fn shared_vertices_accept_a_clean_split_and_reject_a_crack() {
        let set = split_cube(false);
        for f in &set.fragments {
            crate::check_closed_manifold(&f.mesh).unwrap();
        }
        check_shared_vertices(&set).unwrap();
        check_bond_areas(&set, 1e-12).unwrap();
        let cracked = split_cube(true);
        assert!(check_shared_vertices(&cracked)
            .unwrap_err()
            .contains("no bonded neighbour"));
        let mut unbonded = split_cube(false);
        unbonded.bonds.clear();
        assert!(check_shared_vertices(&unbonded).is_err());
        assert!(check_bond_areas(&unbonded, 1e-12).is_err());
    }
}

#[cfg(test)]
mod against_the_cutter {
    //! The checkers must accept what the real cutter produces (else they are too strict).
    use super::*;
    use crate::{check_closed_manifold, check_oriented_outward, fixtures, volume};
    use shardfall::clip::{FractureOptions, Fracturer};
    use shardfall::pattern::SitePacking;

    fn check_all(name: &str, mesh: &Mesh, cells: usize, at: DVec3, radius: f64) {
        let pattern = Pattern::concrete(cells, 3, SitePacking::Uniform).unwrap();
        let placement = Placement::random(3, at, radius);
        let set = Fracturer::new()
            .fracture(mesh, &pattern, &placement, &FractureOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut total = 0.0;
        for (i, f) in set.fragments.iter().enumerate() {
            check_closed_manifold(&f.mesh).unwrap_or_else(|e| panic!("{name} fragment {i}: {e}"));
            check_oriented_outward(&f.mesh).unwrap_or_else(|e| panic!("{name} fragment {i}: {e}"));
            check_inside_cell(f, &pattern, &placement, 1e-6)
                .unwrap_or_else(|e| panic!("{name} fragment {i}: {e}"));
            total += volume(&f.mesh);
        }
        let v = volume(mesh);
        assert!((total - v).abs() < 1e-9 * v, "{name}: {total} vs {v}");
        check_shared_vertices(&set).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_bond_areas(&set, 1e-9).unwrap_or_else(|e| panic!("{name}: {e}"));
    }

    #[test]
    fn fixtures_fracture_cleanly() {
        check_all(
            "cube",
            &fixtures::unit_cube(),
            16,
            DVec3::new(0.1, -0.2, 0.05),
            0.6,
        );
        check_all(
            "l_shape",
            &fixtures::l_shape(),
            24,
            DVec3::new(1.0, 1.0, 0.5),
            1.0,
        );
        check_all(
            "torus",
            &fixtures::torus(0.3, 1.0, 12, 24),
            32,
            DVec3::new(0.8, 0.0, 0.3),
            0.9,
        );
        check_all(
            "two_cubes",
            &fixtures::two_cubes(),
            16,
            DVec3::new(1.5, 0.0, 0.0),
            2.0,
        );
        check_all("icosphere", &fixtures::icosphere(3), 64, DVec3::ZERO, 0.7);
        let far = fixtures::unit_cube().translated(DVec3::new(3.0e5, 10.0, -4.0e5));
        check_all("far cube", &far, 16, DVec3::new(3.0e5, 10.2, -4.0e5), 0.6);
    }
}
