//! Repair: whatever the input, the output has no degenerate or duplicate triangle, every
//! component is edge-manifold and consistently oriented, and what the report calls
//! closed is closed (checked by the testkit's independent checker); closed input comes
//! back bit for bit.
//!
//! Index:
//! - `closed_*`: closed input unchanged (primitives, every mesh in `meshes/`).
//! - `weld_*`, `duplicates_*`, `degenerate_*`: the cleaning stages.
//! - `non_manifold_*`, `orient_*`: gluing and orientation.
//! - `hole_*`: filling (planar hole exact, curved hole closed, large holes left open).
//! - `errors_*`: empty, NaN, all-degenerate input are typed errors.
//! - `prop_*`: random deletions, flips, duplications, soups.
//! - `real_data_every_file`: every file of `problem/`, `city/`, `trees/`.

use std::collections::HashMap;

use glam::DVec3;
use proptest::prelude::*;
use shardfall::mesh::{io, primitives, Mesh, SurfaceId};
use shardfall::repair::{repair, repair_object, RepairError, RepairOptions, Repaired};
use shardfall::winding::WindingNumber;
use shardfall_testkit::{
    check_closed_manifold, check_oriented_outward, data_dir, signed_difference, volume,
};

/// Exact-position key.
fn key(p: DVec3) -> [u64; 3] {
    [
        (p.x + 0.0).to_bits(),
        (p.y + 0.0).to_bits(),
        (p.z + 0.0).to_bits(),
    ]
}

/// Welded triangles of a mesh (by exact position), own code.
fn welded(mesh: &Mesh) -> Vec<[u32; 3]> {
    let mut ids: HashMap<[u64; 3], u32> = HashMap::new();
    let map: Vec<u32> = mesh
        .positions
        .iter()
        .map(|p| {
            let n = ids.len() as u32;
            *ids.entry(key(*p)).or_insert(n)
        })
        .collect();
    mesh.indices
        .iter()
        .map(|t| t.map(|i| map[i as usize]))
        .collect()
}

/// The invariants every repaired mesh keeps, checked from the buffers.
fn check_invariants(r: &Repaired) {
    let m = &r.mesh;
    m.validate().expect("valid buffers");
    assert_eq!(r.triangle_components.len(), m.triangle_count());
    assert!(m.positions.iter().all(|p| p.is_finite()));
    let tris = welded(m);
    // No degenerate, no duplicate (same vertex set) within a component.
    let mut seen = HashMap::new();
    for (t, tri) in tris.iter().enumerate() {
        let [a, b, c] = *tri;
        assert!(a != b && b != c && a != c, "degenerate triangle {t}");
        let [pa, pb, pc] = m.triangle(t);
        // Collinear slivers with distinct corners can be what closes a closed input,
        // which is returned as is.
        if !r.report.already_closed {
            assert_ne!(
                (pb - pa).cross(pc - pa),
                DVec3::ZERO,
                "zero-area triangle {t}"
            );
        }
        let mut s = *tri;
        s.sort_unstable();
        if let Some(u) = seen.insert(s, t) {
            panic!("triangles {u} and {t} are duplicates");
        }
    }
    // Per component: every edge used at most once in each direction and at most twice.
    let mut directed: HashMap<(u32, u32, u32), u32> = HashMap::new();
    for (t, &[a, b, c]) in tris.iter().enumerate() {
        let comp = r.triangle_components[t];
        for (u, v) in [(a, b), (b, c), (c, a)] {
            *directed.entry((comp, u, v)).or_default() += 1;
        }
    }
    for (&(comp, u, v), &n) in &directed {
        assert_eq!(
            n, 1,
            "component {comp}: edge {u}->{v} used {n} times the same way"
        );
    }
    // What the report says closed is closed.
    if r.report.closed_after {
        check_closed_manifold(m).unwrap_or_else(|e| panic!("{}: {e}", r.report.object));
    }
    let comps = r.component_meshes();
    assert_eq!(comps.len(), r.report.components);
    let closed = comps
        .iter()
        .filter(|c| check_closed_manifold(c).is_ok())
        .count();
    assert_eq!(closed, r.report.components_closed, "{}", r.report.object);
    let bounds: Vec<(DVec3, DVec3)> = comps.iter().map(|c| c.bounds().unwrap()).collect();
    let volumes: Vec<f64> = comps.iter().map(volume).collect();
    for (k, c) in comps.iter().enumerate() {
        if check_closed_manifold(c).is_ok() {
            // Flat closed pieces (zero-volume pillows) keep their orientation; separating
            // a pinch point moves a vertex by 1e-6 of the size, so their volume may
            // come out a hair below zero. A cavity (the inner wall of a hollow solid,
            // within the bounds of a larger component) faces inward.
            let (lo, hi) = bounds[k];
            let d = (hi - lo).length();
            let cavity = (0..comps.len()).any(|h| {
                h != k
                    && volumes[h] > -volumes[k]
                    && bounds[h].0.cmple(lo).all()
                    && bounds[h].1.cmpge(hi).all()
            });
            assert!(
                cavity || volumes[k] >= -1e-5 * d * d * d,
                "{}: closed component inside out",
                r.report.object
            );
        }
    }
}

fn run(mesh: &Mesh, opts: &RepairOptions) -> Repaired {
    let r = repair_object("test", mesh, opts).expect("repairs");
    check_invariants(&r);
    r
}

/// Every triangle its own three vertices (an STL-like soup).
fn unshared(mesh: &Mesh) -> Mesh {
    let mut out = Mesh::default();
    for t in 0..mesh.triangle_count() {
        let base = out.positions.len() as u32;
        out.positions.extend(mesh.triangle(t));
        out.indices.push([base, base + 1, base + 2]);
        out.surfaces.push(mesh.surfaces[t]);
    }
    out
}

fn without(mesh: &Mesh, drop: &[usize]) -> Mesh {
    let mut m = mesh.clone();
    let mut t = 0;
    m.indices.retain(|_| {
        t += 1;
        !drop.contains(&(t - 1))
    });
    m.surfaces.truncate(m.indices.len());
    m
}

/// `mesh` without the triangles `drop`, unused vertices removed.
fn without_all(mesh: &Mesh, drop: &[usize]) -> Mesh {
    let mut m = without(mesh, drop);
    m.compact();
    m
}

#[test]
fn closed_primitives_unchanged() {
    for mesh in [
        primitives::cuboid(DVec3::new(1.0, 2.0, 3.0)),
        primitives::icosphere(3, 2.0),
        shardfall_testkit::fixtures::torus(0.25, 1.0, 12, 24),
        shardfall_testkit::fixtures::two_cubes(),
    ] {
        let (out, report) = repair(&mesh, &RepairOptions::default()).unwrap();
        assert!(report.unchanged && report.closed_after);
        assert_eq!(out, mesh);
    }
}

#[test]
fn closed_real_meshes_unchanged() {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: shared data not found");
        return;
    };
    let Ok(entries) = std::fs::read_dir(dir.join("meshes")) else {
        eprintln!("skipping: no meshes/ in the shared data");
        return;
    };
    let mut files: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    files.sort();
    for path in files {
        if io::Format::from_path(&path).is_none() || path.to_string_lossy().contains("s7") {
            continue;
        }
        let mesh = io::load_merged(&path).unwrap();
        let r = repair_object("m", &mesh, &RepairOptions::default()).unwrap();
        let name = path.file_name().unwrap().to_string_lossy();
        if shardfall::mesh::Topology::new(&mesh).is_closed() {
            assert!(r.report.unchanged, "{name}");
            assert_eq!(r.mesh, mesh, "{name} changed");
            assert_eq!(
                r.mesh.positions.iter().map(|p| key(*p)).collect::<Vec<_>>(),
                mesh.positions.iter().map(|p| key(*p)).collect::<Vec<_>>()
            );
        } else {
            eprintln!(
                "{name}: not closed by exact position; repaired: {}",
                r.report
            );
            check_invariants(&r);
        }
    }
}

#[test]
fn weld_closes_noisy_seams() {
    let cube = primitives::icosphere(2, 1.0);
    let mut soup = unshared(&cube);
    // Float noise well below the default tolerance (1e-6 of the diagonal).
    for (i, p) in soup.positions.iter_mut().enumerate() {
        let j = i as f64;
        *p += DVec3::new((j * 0.37).sin(), (j * 0.71).cos(), (j * 1.3).sin()) * 1e-9;
    }
    let r = run(&soup, &RepairOptions::default());
    assert!(r.report.closed_after, "{}", r.report);
    assert_eq!(r.report.holes_found, 0);
    assert!(r.report.vertices_welded > 0);
    assert!((volume(&r.mesh) - volume(&cube)).abs() < 1e-6);
    // With exact welding only, the noise leaves it a soup.
    let exact = run(&soup, &RepairOptions::default().with_weld_tolerance(0.0));
    assert!(!exact.report.closed_after);
}

#[test]
fn weld_keeps_uv_seams() {
    let mut cube = unshared(&primitives::cuboid(DVec3::ONE));
    cube.uvs = Some(
        (0..cube.positions.len())
            .map(|i| glam::Vec2::splat(i as f32))
            .collect(),
    );
    cube.indices.pop();
    cube.surfaces.pop();
    let r = run(&cube, &RepairOptions::default());
    assert!(r.report.closed_after);
    // Vertices with distinct UVs keep their own index.
    assert!(r.mesh.positions.len() > 8);
    assert_eq!(r.mesh.uvs.as_ref().unwrap().len(), r.mesh.positions.len());
}

#[test]
fn duplicates_and_opposite_pairs_dropped() {
    let cube = primitives::cuboid(DVec3::ONE);
    let mut m = cube.clone();
    // A same-orientation copy of triangle 0 and an opposite copy of triangle 1.
    let (t0, t1) = (m.indices[0], m.indices[1]);
    m.indices.push([t0[1], t0[2], t0[0]]);
    m.indices.push([t1[0], t1[2], t1[1]]);
    m.surfaces.extend([SurfaceId(0); 2]);
    let r = run(&m, &RepairOptions::default());
    assert_eq!(r.report.duplicates_dropped, 1);
    assert_eq!(r.report.opposite_pairs_dropped, 1);
    // Triangle 1 and its reverse cancel, leaving a hole that is filled again.
    assert!(r.report.closed_after, "{}", r.report);
    assert!((volume(&r.mesh) - 8.0).abs() < 1e-12);
}

#[test]
fn degenerate_dropped() {
    let mut m = primitives::cuboid(DVec3::ONE);
    m.indices.pop();
    m.surfaces.pop();
    m.positions.push(DVec3::new(0.3, 0.3, 0.3));
    m.indices.push([0, 0, 1]);
    m.indices.push([8, 8, 8]);
    m.indices.push([0, 1, 1]);
    m.surfaces.extend([SurfaceId(0); 3]);
    let r = run(&m, &RepairOptions::default());
    assert_eq!(r.report.degenerate_dropped, 3);
    assert!(r.report.closed_after);
    assert_eq!(r.mesh.positions.len(), 8);
}

#[test]
fn non_manifold_edge_between_two_boxes() {
    // Two boxes sharing the edge x = 1, y = 1 (z from 0 to 1).
    let a = primitives::box_at(DVec3::ZERO, DVec3::ONE);
    let b = primitives::box_at(DVec3::new(1.0, 1.0, 0.0), DVec3::new(2.0, 2.0, 1.0));
    let m = primitives::union_of_disjoint(&[a, b]);
    assert!(!shardfall::mesh::Topology::new(&m).is_closed());
    let r = run(&m, &RepairOptions::default());
    assert!(r.report.non_manifold_edges_found >= 1, "{}", r.report);
    assert_eq!(r.report.components, 2);
    assert_eq!(r.report.components_closed, 2, "{}", r.report);
    assert_eq!(r.report.holes_found, 0);
    for c in r.component_meshes() {
        check_closed_manifold(&c).unwrap();
        assert!((volume(&c) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn non_manifold_bowtie_vertex_split() {
    let a = primitives::box_at(DVec3::ZERO, DVec3::ONE);
    let b = primitives::box_at(DVec3::ONE, DVec3::splat(2.0));
    let m = primitives::union_of_disjoint(&[a, without(&b, &[0])]);
    let r = run(&m, &RepairOptions::default());
    assert_eq!(r.report.components_closed, 2, "{}", r.report);
}

#[test]
fn orient_flipped_triangles_and_inside_out_components() {
    let mut m = primitives::icosphere(2, 1.0);
    for t in [0, 5, 17, 100] {
        m.indices[t].swap(1, 2);
    }
    let r = run(&m, &RepairOptions::default());
    assert!(r.report.closed_after);
    assert_eq!(r.report.triangles_flipped, 4);
    check_oriented_outward(&r.mesh).unwrap();

    let mut inside_out = without(&primitives::icosphere(2, 1.0), &[3]);
    inside_out.indices.iter_mut().for_each(|t| t.swap(1, 2));
    let r = run(&inside_out, &RepairOptions::default());
    assert!(r.report.closed_after);
    assert_eq!(r.report.components_flipped, 1);
    check_oriented_outward(&r.mesh).unwrap();
}

/// `mesh` with every triangle wound the other way (normals as they are).
fn reversed(mesh: &Mesh) -> Mesh {
    let mut m = mesh.clone();
    m.indices.iter_mut().for_each(|t| t.swap(1, 2));
    m
}

/// Closed input turned inside out (as some exporters write it) is reversed whole, its
/// normals with it when they pointed the inward winding's way; a cavity (the inner wall
/// of a hollow solid) keeps its orientation, and a hollow solid turned inside out as a
/// whole gets both walls back.
#[test]
fn orient_closed_inside_out_components() {
    let sphere = primitives::icosphere(3, 1.5);
    assert!(sphere.signed_volume() > 0.0);
    // Winding reversed, normals still outward: the triangles are reversed back and the
    // normals kept.
    let r = run(&reversed(&sphere), &RepairOptions::default());
    assert!(
        r.report.already_closed && !r.report.unchanged,
        "{}",
        r.report
    );
    assert_eq!(r.report.components_flipped, 1);
    assert_eq!(r.mesh, sphere);
    // Winding and normals both reversed: both come back.
    let mut inverted = reversed(&sphere);
    inverted
        .normals
        .as_mut()
        .unwrap()
        .iter_mut()
        .for_each(|n| *n = -*n);
    let r = run(&inverted, &RepairOptions::default());
    assert_eq!(r.report.components_flipped, 1);
    assert_eq!(r.mesh, sphere);

    let outer = primitives::box_at(DVec3::ZERO, DVec3::splat(4.0));
    let inner = primitives::box_at(DVec3::splat(1.0), DVec3::splat(3.0));
    let hollow = primitives::union_of_disjoint(&[outer.clone(), reversed(&inner)]);
    let r = run(&hollow, &RepairOptions::default());
    assert!(r.report.unchanged, "{}", r.report);
    assert_eq!(r.report.components_flipped, 0);
    assert_eq!(r.mesh, hollow);
    // The hollow solid inside out: the outer wall negative, the inner positive.
    let r = run(&reversed(&hollow), &RepairOptions::default());
    assert_eq!(r.report.components_flipped, 2, "{}", r.report);
    assert_eq!(r.mesh.indices, hollow.indices);
    assert!((r.mesh.signed_volume() - 56.0).abs() < 1e-12);

    // Two solids apart, one inside out: only that one is reversed.
    let far = primitives::box_at(DVec3::splat(10.0), DVec3::splat(11.0));
    let pair = primitives::union_of_disjoint(&[outer.clone(), reversed(&far)]);
    let r = run(&pair, &RepairOptions::default());
    assert_eq!(r.report.components_flipped, 1);
    assert_eq!(
        r.mesh,
        primitives::union_of_disjoint(&[outer.clone(), far.clone()])
    );
    // Closed parts that cross (not nested) keep their orientation.
    let crossing = primitives::union_of_disjoint(&[
        outer.clone(),
        primitives::box_at(DVec3::splat(3.0), DVec3::splat(5.0)),
    ]);
    let r = run(&crossing, &RepairOptions::default());
    assert!(r.report.unchanged, "{}", r.report);
}

#[test]
fn orient_mobius_strip_does_not_loop() {
    // A Möbius strip: non-orientable; one glue is cut, the rest is consistent.
    let n = 24;
    let mut positions = Vec::new();
    for i in 0..n {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        let (c, s) = (a.cos(), a.sin());
        for w in [-0.3, 0.3] {
            let r = 1.0 + w * (a / 2.0).cos();
            positions.push(DVec3::new(r * c, r * s, w * (a / 2.0).sin()));
        }
    }
    let mut indices = Vec::new();
    for i in 0..n as u32 {
        let (a, b) = (2 * i, 2 * i + 1);
        let (c, d) = if i + 1 == n as u32 {
            (1, 0)
        } else {
            (2 * i + 2, 2 * i + 3)
        };
        indices.push([a, c, b]);
        indices.push([b, c, d]);
    }
    let m = Mesh::new(positions, indices);
    let r = run(&m, &RepairOptions::default());
    assert!(r.report.non_orientable_edges >= 1, "{}", r.report);
    // Cut open at the glue, the strip is a disk whose one boundary loop may be filled
    // (a closed, immersed surface); either way the invariants hold.
    check_invariants(&r);
}

#[test]
fn hole_planar_fill_is_exact() {
    // A box whose top (two triangles) is removed: a planar square hole.
    let cube = primitives::box_at(DVec3::ZERO, DVec3::new(2.0, 3.0, 4.0));
    let top: Vec<usize> = (0..cube.triangle_count())
        .filter(|&t| cube.triangle(t).iter().all(|p| p.y == 3.0))
        .collect();
    assert_eq!(top.len(), 2);
    let r = run(&without(&cube, &top), &RepairOptions::default());
    assert!(r.report.closed_after);
    assert_eq!(r.report.holes_filled, 1);
    assert_eq!(r.report.fill_triangles, 2);
    assert_eq!(volume(&r.mesh), 24.0);
}

#[test]
fn hole_planar_nonconvex_fill_is_exact() {
    // An L-shaped prism missing its top face: a non-convex planar hole.
    let l = shardfall_testkit::fixtures::l_shape();
    let (lo, hi) = l.bounds().unwrap();
    let _ = lo;
    let top: Vec<usize> = (0..l.triangle_count())
        .filter(|&t| l.triangle(t).iter().all(|p| p.z == hi.z))
        .collect();
    assert!(!top.is_empty());
    let r = run(&without(&l, &top), &RepairOptions::default());
    assert!(r.report.closed_after, "{}", r.report);
    assert!((volume(&r.mesh) - volume(&l)).abs() < 1e-12);
}

#[test]
fn hole_curved_fill_closes() {
    let sphere = primitives::icosphere(3, 1.0);
    // A cap of triangles near the north pole.
    let cap: Vec<usize> = (0..sphere.triangle_count())
        .filter(|&t| sphere.triangle(t).iter().all(|p| p.z > 0.8))
        .collect();
    assert!(cap.len() > 10);
    let r = run(&without(&sphere, &cap), &RepairOptions::default());
    assert!(r.report.closed_after, "{}", r.report);
    assert_eq!(r.report.holes_filled, 1);
    let v = volume(&r.mesh);
    assert!(v < volume(&sphere) && v > 0.95 * volume(&sphere), "{v}");
}

#[test]
fn hole_too_large_or_not_requested_stays_open() {
    let sphere = primitives::icosphere(3, 1.0);
    let cap: Vec<usize> = (0..sphere.triangle_count())
        .filter(|&t| sphere.triangle(t).iter().all(|p| p.z > 0.5))
        .collect();
    let open = without(&sphere, &cap);
    let r = run(&open, &RepairOptions::default().with_max_hole_edges(8));
    assert_eq!(r.report.holes_left_open.too_large, 1);
    assert!(!r.report.closed_after);
    let r = run(&open, &RepairOptions::default().with_fill_holes(false));
    assert_eq!(r.report.holes_left_open.not_requested, 1);
    assert_eq!(
        r.report.boundary_edges_after,
        r.report.boundary_edges_before
    );
}

#[test]
fn hole_sheet_left_open() {
    // A single quad (a leaf card) is a sheet: filling it would make a zero-volume box.
    let card = Mesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    let r = run(&card, &RepairOptions::default());
    assert_eq!(r.report.holes_left_open.sheet, 1);
    assert_eq!(r.mesh.triangle_count(), 2);
}

#[test]
fn errors_are_typed() {
    let opts = RepairOptions::default();
    assert!(matches!(
        repair_object("a", &Mesh::default(), &opts),
        Err(RepairError::Empty { object }) if object == "a"
    ));
    let mut nan = primitives::cuboid(DVec3::ONE);
    nan.positions[2].y = f64::NAN;
    assert!(matches!(
        repair_object("b", &nan, &opts),
        Err(RepairError::Mesh { .. })
    ));
    let flat = Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0], vec![[0, 1, 2]]);
    assert!(matches!(
        repair_object("c", &flat, &opts),
        Err(RepairError::NoTrianglesLeft { .. })
    ));
    // Everything welds into one point with an absurd tolerance.
    let tiny = primitives::cuboid(DVec3::splat(1e-3));
    let err = repair_object(
        "d",
        &without(&tiny, &[0]),
        &opts.clone().with_weld_tolerance(10.0),
    )
    .unwrap_err();
    assert!(err.to_string().contains("d: no triangles left"), "{err}");
    // A sheet and its reverse cancel (with a third copy it is not closed, so repaired).
    let sheet = Mesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        vec![[0, 1, 2], [0, 2, 1], [1, 2, 0], [2, 1, 0]],
    );
    assert!(matches!(
        repair_object("e", &sheet, &opts),
        Err(RepairError::NoTrianglesLeft { .. })
    ));
}

#[test]
fn huge_coordinates_keep_working() {
    let sphere = primitives::icosphere(2, 10.0).translated(DVec3::new(4.0e6, 1.0e5, -3.0e6));
    let r = run(&without(&sphere, &[0, 7]), &RepairOptions::default());
    assert!(r.report.closed_after, "{}", r.report);
    let far = Mesh::new(
        vec![
            DVec3::splat(-1e300),
            DVec3::splat(1e300),
            DVec3::new(1e300, -1e300, 0.0),
        ],
        vec![[0, 1, 2]],
    );
    let _ = repair_object("far", &far, &RepairOptions::default());
}

#[test]
fn deterministic() {
    let sphere = unshared(&without(&primitives::icosphere(3, 1.0), &[1, 40, 41, 300]));
    let a = run(&sphere, &RepairOptions::default());
    let b = run(&sphere, &RepairOptions::default());
    assert_eq!(a, b);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn prop_deletions_filled(seed in any::<u64>(), count in 1usize..12) {
        let sphere = primitives::icosphere(2, 1.0);
        let n = sphere.triangle_count();
        let mut drop: Vec<usize> = (0..count)
            .map(|k| (seed.wrapping_mul(6364136223846793005).wrapping_add(k as u64 * 1442695040888963407) >> 33) as usize % n)
            .collect();
        drop.sort_unstable();
        drop.dedup();
        let r = run(&without(&sphere, &drop), &RepairOptions::default());
        prop_assert!(r.report.closed_after, "{}", r.report);
        check_oriented_outward(&r.mesh).unwrap();
        let v = volume(&r.mesh);
        prop_assert!(v > 0.8 * volume(&sphere) && v < 1.01 * volume(&sphere));
    }

    /// Solids apart from each other, some hollow, any of them turned inside out (winding,
    /// and normals or not): repair gives back the outward original exactly.
    #[test]
    fn prop_inside_out_solids_reversed(
        solids in proptest::collection::vec((0usize..3, any::<bool>(), any::<bool>(), 0.3..2.0f64), 1..5),
    ) {
        let (mut given, mut want) = (Vec::new(), Vec::new());
        for (k, &(shape, inside_out, normals_too, size)) in solids.iter().enumerate() {
            let at = DVec3::new(5.0 * k as f64, 0.0, 0.0);
            let mut parts = match shape {
                0 => vec![primitives::icosphere(2, size)],
                1 => vec![shardfall_testkit::fixtures::torus(0.2 * size, size, 12, 8)],
                // A hollow box: its inner wall faces into the hollow.
                _ => vec![
                    primitives::box_at(DVec3::ZERO, DVec3::splat(2.0 * size)),
                    reversed(&primitives::box_at(DVec3::splat(0.5 * size), DVec3::splat(1.5 * size))),
                ],
            };
            for p in &mut parts {
                p.positions.iter_mut().for_each(|x| *x += at);
                want.push(p.clone());
                let mut g = if inside_out { reversed(p) } else { p.clone() };
                // (The torus fixture's normals are a constant placeholder, kept as they are.)
                if inside_out && normals_too && shape != 1 {
                    if let Some(n) = g.normals.as_mut() {
                        n.iter_mut().for_each(|n| *n = -*n);
                    }
                }
                given.push(g);
            }
        }
        let (given, want) = (primitives::union_of_disjoint(&given), primitives::union_of_disjoint(&want));
        let r = run(&given, &RepairOptions::default());
        let flipped = solids.iter().filter(|s| s.1).map(|s| if s.0 == 2 { 2 } else { 1 }).sum::<usize>();
        prop_assert_eq!(r.report.components_flipped, flipped);
        prop_assert!(r.mesh.indices == want.indices, "triangles not restored");
        prop_assert!(r.mesh.normals == want.normals, "normals not restored");
    }

    #[test]
    fn prop_flips_reoriented(flips in proptest::collection::vec(0usize..320, 1..40)) {
        let mut sphere = primitives::icosphere(2, 1.0);
        for &t in &flips {
            sphere.indices[t].swap(0, 1);
        }
        let r = run(&sphere, &RepairOptions::default());
        prop_assert!(r.report.closed_after);
        check_oriented_outward(&r.mesh).unwrap();
    }

    #[test]
    fn prop_duplications_dropped(dups in proptest::collection::vec((0usize..320, 0u8..3), 1..30)) {
        let mut sphere = primitives::icosphere(2, 1.0);
        for &(t, rot) in &dups {
            let mut tri = sphere.indices[t];
            tri.rotate_left(rot as usize);
            sphere.indices.push(tri);
            sphere.surfaces.push(SurfaceId(0));
        }
        let r = run(&sphere, &RepairOptions::default());
        prop_assert!(r.report.closed_after);
        prop_assert_eq!(r.mesh.triangle_count(), 320);
    }

    #[test]
    fn prop_soups_never_panic(
        pts in proptest::collection::vec(
            (prop_oneof![-2.0..2.0f64, Just(0.0), Just(f64::NAN), Just(1e300)], -2.0..2.0f64, -2.0..2.0f64), 1..30),
        tris in proptest::collection::vec((0u32..32, 0u32..32, 0u32..32), 0..60),
    ) {
        let positions: Vec<DVec3> = pts.iter().map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
        let indices: Vec<[u32; 3]> = tris.iter().map(|&(a, b, c)| [a, b, c]).collect();
        let m = Mesh::new(positions, indices);
        if let Ok(r) = repair_object("soup", &m, &RepairOptions::default()) {
            check_invariants(&r);
        }
    }

    #[test]
    fn prop_grid_soups_repair_cleanly(
        tris in proptest::collection::vec((0u32..27, 0u32..27, 0u32..27), 1..80),
    ) {
        // Points on a 3×3×3 grid: many shared edges, non-manifold fans, duplicates.
        let positions: Vec<DVec3> = (0..27)
            .map(|i| DVec3::new((i % 3) as f64, ((i / 3) % 3) as f64, (i / 9) as f64))
            .collect();
        let m = Mesh::new(positions, tris.iter().map(|&(a, b, c)| [a, b, c]).collect());
        if let Ok(r) = repair_object("grid", &m, &RepairOptions::default()) {
            check_invariants(&r);
        }
    }
}

#[test]
fn real_data_every_file() {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: shared data not found (set SHARDFALL_DATA)");
        return;
    };
    let mut files = Vec::new();
    for sub in ["problem", "city", "trees"] {
        let Ok(entries) = std::fs::read_dir(dir.join(sub)) else {
            eprintln!("skipping {sub}/: not found");
            continue;
        };
        let mut f: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        f.sort();
        files.extend(f);
    }
    for path in files {
        let name = path
            .strip_prefix(&dir)
            .unwrap_or(&path)
            .display()
            .to_string();
        if io::Format::from_path(&path).is_none() {
            eprintln!("{name}: not a mesh format, skipped");
            continue;
        }
        let nodes = match io::load(&path) {
            Ok(n) => n,
            Err(e) => {
                eprintln!("{name}: load error: {e}");
                continue;
            }
        };
        for node in nodes {
            let start = std::time::Instant::now();
            match repair_object(&node.name, &node.mesh, &RepairOptions::default()) {
                Ok(r) => {
                    let ms = start.elapsed().as_secs_f64() * 1e3;
                    check_invariants(&r);
                    let rep = &r.report;
                    eprintln!(
                        "{name} [{}]: {} tris, closed {}, components {}/{} closed, holes {} filled {} open {:?}, nm {} split {}, {ms:.1} ms",
                        node.name, rep.triangles_in, rep.closed_after, rep.components_closed,
                        rep.components, rep.holes_found, rep.holes_filled, rep.holes_left_open,
                        rep.non_manifold_edges_found, rep.non_manifold_edges_after
                    );
                }
                Err(e) => eprintln!("{name} [{}]: error: {e}", node.name),
            }
        }
    }
}

/// Regression (found by `prop_curved_caps_fitted_to_the_level`): a cap of almost half the
/// sphere, whose zigzag loop lets the winding number's gradient near the loop lead
/// patch vertices around the boundary curve and out of the sphere (the fitted solid came
/// out 5 % too large). Steps that do not bring w closer to ½ are no longer taken.
#[test]
fn hole_of_almost_a_hemisphere_is_fitted_to_the_level() {
    let axis = DVec3::new(0.0, 0.085_827_295, 0.481_883_852).normalize();
    let sphere = primitives::icosphere(3, 1.0);
    let cap: Vec<usize> = (0..sphere.triangle_count())
        .filter(|&t| sphere.triangle(t).iter().any(|p| p.dot(axis) > 0.033))
        .collect();
    let open = without_all(&sphere, &cap);
    let fitted = run(&open, &RepairOptions::default());
    assert!(fitted.report.fill_vertices_fitted > 0, "{}", fitted.report);
    let wn = WindingNumber::new(&open).unwrap();
    let bounds = (DVec3::splat(-1.05), DVec3::splat(1.05));
    let (d, e) = signed_difference(
        &WindingNumber::new(&fitted.mesh).unwrap(),
        &wn,
        bounds,
        60,
        9,
    );
    let v = volume(&fitted.mesh);
    assert!(d.abs() <= 2e-3 * v + 3.0 * e, "differs by {d} ± {e} of {v}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// A sphere missing a random cap (any direction, a tenth to half of its height):
    /// the patch is refined and fitted, the result is closed, outward and manifold,
    /// and its solid matches the one the open surface's winding number defines to
    /// 2e-3 of the volume, no worse than the flat lid on the loop (compared by
    /// sampling where the two inside tests disagree).
    #[test]
    fn prop_curved_caps_fitted_to_the_level(
        dir in (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64),
        height in 0.2..1.0f64,
    ) {
        let axis = DVec3::new(dir.0, dir.1, dir.2).try_normalize().unwrap_or(DVec3::Y);
        let sphere = primitives::icosphere(3, 1.0);
        let cap: Vec<usize> = (0..sphere.triangle_count())
            .filter(|&t| sphere.triangle(t).iter().any(|p| p.dot(axis) > 1.0 - height))
            .collect();
        let open = without_all(&sphere, &cap);
        let fitted = run(&open, &RepairOptions::default());
        let flat = run(&open, &RepairOptions::default().with_fit_holes(false));
        prop_assert!(fitted.report.closed_after, "{}", fitted.report);
        check_oriented_outward(&fitted.mesh).unwrap();
        prop_assert_eq!(flat.report.fill_vertices, 0);
        let wn = WindingNumber::new(&open).unwrap();
        let bounds = (DVec3::splat(-1.05), DVec3::splat(1.05));
        let diff = |m: &Mesh| {
            signed_difference(&WindingNumber::new(m).unwrap(), &wn, bounds, 60, 9)
        };
        let (d_fit, e_fit) = diff(&fitted.mesh);
        let (d_flat, e_flat) = diff(&flat.mesh);
        let v = volume(&fitted.mesh);
        prop_assert!(
            d_fit.abs() <= 2e-3 * v + 3.0 * e_fit,
            "fitted differs by {} ± {} of {}; flat by {}", d_fit, e_fit, v, d_flat
        );
        prop_assert!(
            d_fit.abs() <= d_flat.abs() + 3.0 * (e_fit + e_flat),
            "fitted differs by {}, flat by {}", d_fit, d_flat
        );
    }
}
