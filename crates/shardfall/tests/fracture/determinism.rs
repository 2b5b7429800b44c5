//! Determinism: the same mesh, pattern and placement give bit-identical output buffers,
//! whichever `Fracturer` runs them, however often, whatever it cut before (its cached
//! complex), on any thread. One digest is pinned as a regression value.

use super::properties::Solid;
use super::support::{check_set, fracture, options, set_digest};
use glam::DVec3;
use shardfall::mesh::primitives::cuboid;
use shardfall::prelude::*;

fn case() -> (Mesh, Pattern, Placement) {
    let mesh = Solid::Torus(0.35, 10, 16).mesh();
    let pattern = Pattern::concrete(48, 17, SitePacking::Centered { strength: 1.0 }).unwrap();
    let placement = Placement::random(17, DVec3::new(0.7, 0.05, 0.2), 0.9);
    (mesh, pattern, placement)
}

#[test]
fn same_output_across_instances_calls_and_threads() {
    let (mesh, pattern, placement) = case();
    let reference = set_digest(&fracture("first", &mesh, &pattern, &placement).unwrap());

    // Repeated calls on one instance, which reuses its cached complex.
    let mut f = Fracturer::new();
    f.prepare(&pattern).unwrap();
    for call in 0..3 {
        let set = f.fracture(&mesh, &pattern, &placement, &options()).unwrap();
        assert_eq!(set_digest(&set), reference, "call {call} on one instance");
    }
    // After another pattern and another mesh went through the same instance.
    let other = Pattern::wood(20, 3).unwrap();
    f.fracture(&cuboid(DVec3::splat(0.4)), &other, &placement, &options())
        .unwrap();
    let set = f.fracture(&mesh, &pattern, &placement, &options()).unwrap();
    assert_eq!(set_digest(&set), reference, "after another pattern");

    // A clone of the pattern (equal contents, another allocation) hits the same cache.
    let set = f
        .fracture(&mesh, &pattern.clone(), &placement, &options())
        .unwrap();
    assert_eq!(set_digest(&set), reference, "with a cloned pattern");

    // On other threads.
    let digests: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|_| {
                s.spawn(|| set_digest(&fracture("thread", &mesh, &pattern, &placement).unwrap()))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for d in digests {
        assert_eq!(d, reference, "on another thread");
    }
}

/// The density changes mass and inertia, nothing else.
#[test]
fn density_scales_mass_only() {
    let (mesh, pattern, placement) = case();
    let a = fracture("density 1", &mesh, &pattern, &placement).unwrap();
    let b = Fracturer::new()
        .fracture(&mesh, &pattern, &placement, &options().with_density(2500.0))
        .unwrap();
    assert_eq!(a.fragments.len(), b.fragments.len());
    for (fa, fb) in a.fragments.iter().zip(&b.fragments) {
        assert_eq!(fa.mesh, fb.mesh);
        assert_eq!(fa.mass.volume, fb.mass.volume);
        assert!((fb.mass.mass - 2500.0 * fa.mass.volume).abs() <= 1e-12 * fb.mass.mass);
        let (ia, ib) = (
            fa.mass.inertia.to_cols_array(),
            fb.mass.inertia.to_cols_array(),
        );
        let scale = ia.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in ia.iter().zip(&ib) {
            assert!((y - 2500.0 * x).abs() <= 1e-9 * 2500.0 * scale);
        }
    }
    assert_eq!(a.bonds, b.bonds);
}

/// The digest of one fixed fracture of the unit cube.
///
/// A regression value: it changes whenever the cutter's output changes in any bit
/// (positions, triangulation, vertex order, fragment order, bonds, mass properties). When
/// a change to the cutter is intended, check the other tests pass and update the value.
const CUBE_DIGEST: &str = "214fe69f3f4c4130d2cd3b3e369db0298023d987e186a8c354af852b0fb02017";

#[test]
fn pinned_digest_of_a_cube() {
    let mesh = cuboid(DVec3::splat(0.5));
    let pattern = Pattern::concrete(16, 7, SitePacking::Uniform).unwrap();
    let placement = Placement::random(7, DVec3::new(0.1, 0.0, -0.2), 0.8);
    let set = fracture("cube", &mesh, &pattern, &placement).unwrap();
    check_set(&mesh, &pattern, &placement, &set).unwrap();
    assert_eq!(
        set_digest(&set),
        CUBE_DIGEST,
        "{} fragments",
        set.fragments.len()
    );
}

/// `a` and `b` hold the same triangles (each with its corners in order: positions,
/// normals and UVs bit for bit, and its surface), in any order, and the same vertices.
fn assert_same_surface(a: &Mesh, b: &Mesh, name: &str) {
    let corners = |m: &Mesh| {
        let mut tris: Vec<Vec<u64>> = m
            .indices
            .iter()
            .zip(&m.surfaces)
            .map(|(t, s)| {
                let mut key = vec![u64::from(s.0)];
                for &v in t {
                    let v = v as usize;
                    key.extend(m.positions[v].to_array().map(f64::to_bits));
                    if let Some(n) = &m.normals {
                        key.extend(n[v].to_array().map(|x| u64::from(x.to_bits())));
                    }
                    if let Some(u) = &m.uvs {
                        key.extend(u[v].to_array().map(|x| u64::from(x.to_bits())));
                    }
                }
                key
            })
            .collect();
        tris.sort_unstable();
        tris
    };
    assert_eq!(corners(a), corners(b), "{name}: triangles");
    let mut pa: Vec<[u64; 3]> = a
        .positions
        .iter()
        .map(|p| p.to_array().map(f64::to_bits))
        .collect();
    let mut pb: Vec<[u64; 3]> = b
        .positions
        .iter()
        .map(|p| p.to_array().map(f64::to_bits))
        .collect();
    pa.sort_unstable();
    pb.sort_unstable();
    assert_eq!(pa, pb, "{name}: vertices");
    assert_eq!(a.materials, b.materials, "{name}: materials");
}

/// A prepared mesh gives the one-shot bytes and stats of its copy, on every path of
/// `fracture_prepared`: the fast one (closed by position, the grid welds nothing more),
/// and the fallbacks (vertices the grid welds together, a mesh that is only closed on the
/// grid, one that is not closed at all, one that reaches too far), errors included.
#[test]
fn prepared_mesh_matches_the_one_shot_cut() {
    use shardfall::clip::PreparedMesh;
    let (torus, pattern, placement) = case();
    let wood = Pattern::wood(20, 3).unwrap();
    // Two copies of a corner 1e-12 apart: distinct positions, one grid point.
    let mut noisy = cuboid(DVec3::splat(0.4));
    let n = noisy.positions.len() as u32;
    noisy
        .positions
        .push(noisy.positions[0] + DVec3::splat(1e-12));
    if let Some(normals) = &mut noisy.normals {
        normals.push(normals[0]);
    }
    if let Some(uvs) = &mut noisy.uvs {
        uvs.push(uvs[0]);
    }
    let t = noisy.indices.iter().position(|t| t.contains(&0)).unwrap();
    for i in &mut noisy.indices[t] {
        if *i == 0 {
            *i = n;
        }
    }
    // Closed by position, but two corners of different parts meet on one grid point.
    let touching = shardfall::mesh::primitives::union_of_disjoint(&[
        shardfall::mesh::primitives::box_at(DVec3::splat(-0.4), DVec3::ZERO),
        shardfall::mesh::primitives::box_at(DVec3::splat(1e-12), DVec3::splat(0.4)),
    ]);
    let mut open = Solid::Torus(0.35, 10, 16).mesh();
    open.indices.pop();
    open.surfaces.pop();
    let far = Placement {
        scale: 1e-6,
        ..placement
    };
    let cases: [(&str, &Mesh, &Pattern, &Placement); 6] = [
        ("torus", &torus, &pattern, &placement),
        ("torus, wood", &torus, &wood, &placement),
        ("noisy corner", &noisy, &pattern, &placement),
        ("touching boxes", &touching, &pattern, &placement),
        ("open", &open, &pattern, &placement),
        ("too far", &torus, &pattern, &far),
    ];
    let mut one_shot = Fracturer::new();
    let mut prepared_cutter = Fracturer::new();
    for (name, mesh, pattern, placement) in cases {
        let prepared = PreparedMesh::new(mesh).unwrap();
        assert_same_surface(prepared.mesh(), mesh, name);
        let a = one_shot.fracture(prepared.mesh(), pattern, placement, &options());
        for call in 0..2 {
            let b = prepared_cutter.fracture_prepared(&prepared, pattern, placement, &options());
            match (&a, &b) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(set_digest(a), set_digest(b), "{name}, call {call}");
                    assert_eq!(
                        one_shot.last_stats(),
                        prepared_cutter.last_stats(),
                        "{name}"
                    );
                }
                (Err(a), Err(b)) => assert_eq!(format!("{a:?}"), format!("{b:?}"), "{name}"),
                _ => panic!("{name}: {a:?} against {b:?}"),
            }
        }
    }
    // Invalid meshes fail in preparation with the one-shot call's error.
    let mut nan = cuboid(DVec3::ONE);
    nan.positions[1].y = f64::NAN;
    let a = Fracturer::new()
        .fracture(&nan, &pattern, &placement, &options())
        .unwrap_err();
    let b = PreparedMesh::new(&nan).unwrap_err();
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

/// The parallel cut (`FractureOptions::parallel`) gives the sequential bytes and stats:
/// triangles split in runs whose new vertices are renumbered in the merge, caps
/// triangulated apart, groups assembled apart. Run in a pool of three threads, so the
/// work is split even on a one-core machine, on meshes large enough to be shared out:
/// spheres, a torus, two disjoint parts (several components), concrete and wood, and the
/// bunny and the building from `../shared/data` when present.
#[test]
fn parallel_cut_gives_the_sequential_bytes() {
    use shardfall::mesh::primitives::{box_at, icosphere, union_of_disjoint};
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let mut meshes = vec![
        ("icosphere", icosphere(5, 1.0)),
        ("torus", Solid::Torus(0.35, 48, 64).mesh()),
        (
            "two parts",
            union_of_disjoint(&[
                icosphere(4, 0.5),
                box_at(DVec3::new(0.6, -0.4, -0.4), DVec3::new(1.4, 0.4, 0.4)),
            ]),
        ),
    ];
    for name in ["stanford-bunny-closed.obj", "building.ply"] {
        if let Some(path) = shardfall_testkit::require_data(&format!("meshes/{name}")) {
            meshes.push((name, shardfall::mesh::io::load_merged(&path).unwrap()));
        }
    }
    let patterns = [
        Pattern::concrete(16, 7, SitePacking::Uniform).unwrap(),
        Pattern::concrete(64, 3, SitePacking::Centered { strength: 1.0 }).unwrap(),
        Pattern::wood(32, 5).unwrap(),
    ];
    let mut sequential = Fracturer::new();
    let mut parallel = Fracturer::new();
    let options_par = options().with_parallel(true);
    for (name, mesh) in &meshes {
        let (lo, hi) = mesh.bounds().unwrap();
        let (centre, diag) = ((lo + hi) * 0.5, (hi - lo).length());
        for (pi, pattern) in patterns.iter().enumerate() {
            for (seed, at, radius) in [
                (7, centre, 0.25 * diag),
                (3, lo + (hi - lo) * 0.3, 0.4 * diag),
            ] {
                let placement = Placement::random(seed, at, radius);
                let a = sequential
                    .fracture(mesh, pattern, &placement, &options())
                    .unwrap();
                let b = pool
                    .install(|| parallel.fracture(mesh, pattern, &placement, &options_par))
                    .unwrap();
                assert_eq!(
                    set_digest(&a),
                    set_digest(&b),
                    "{name}, pattern {pi}, seed {seed}"
                );
                assert_eq!(sequential.last_stats(), parallel.last_stats(), "{name}");
            }
        }
    }
}
