//! Bad input gives the documented error, never a panic: open, flipped and non-manifold
//! meshes, broken buffers, invalid placements and options, meshes too far from the blast,
//! and every open or broken file among the shared problem meshes.

use super::support::{check_set, options};
use glam::{DQuat, DVec3, Vec3};
use shardfall::mesh::io::load_merged;
use shardfall::mesh::primitives::{box_at, cuboid};
use shardfall::mesh::{Mesh, MeshError};
use shardfall::prelude::*;
use shardfall_testkit as tk;

fn pattern() -> Pattern {
    Pattern::concrete(16, 1, SitePacking::Uniform).unwrap()
}

fn blast() -> Placement {
    Placement::random(1, DVec3::new(0.05, 0.0, 0.1), 0.6)
}

fn run(mesh: &Mesh, placement: &Placement, options: &FractureOptions) -> FractureError {
    match Fracturer::new().fracture(mesh, &pattern(), placement, options) {
        Ok(set) => panic!("accepted, {} fragments", set.fragments.len()),
        Err(e) => e,
    }
}

fn cube() -> Mesh {
    cuboid(DVec3::splat(0.5))
}

#[test]
fn open_mesh_is_not_closed() {
    let mut m = cube();
    m.indices.pop();
    m.surfaces.pop();
    match run(&m, &blast(), &options()) {
        FractureError::NotClosed {
            boundary_edges: 3,
            non_manifold_edges: 0,
            inconsistent_edges: 0,
        } => {}
        e => panic!("{e:?}"),
    }
}

#[test]
fn flipped_triangle_is_inconsistent() {
    let mut m = cube();
    m.indices[5].swap(1, 2);
    match run(&m, &blast(), &options()) {
        FractureError::NotClosed {
            boundary_edges: 0,
            non_manifold_edges: 0,
            inconsistent_edges: 3,
        } => {}
        e => panic!("{e:?}"),
    }
}

/// Two boxes sharing a whole face: each edge of the face has four triangles.
#[test]
fn boxes_sharing_a_face_are_non_manifold() {
    let mut m = box_at(DVec3::ZERO, DVec3::ONE);
    m.append(&box_at(
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(2.0, 1.0, 1.0),
    ));
    match run(&m, &blast(), &options()) {
        FractureError::NotClosed {
            non_manifold_edges, ..
        } if non_manifold_edges > 0 => {}
        e => panic!("{e:?}"),
    }
}

#[test]
fn broken_buffers() {
    let mut nan = cube();
    nan.positions[3].y = f64::NAN;
    assert!(matches!(
        run(&nan, &blast(), &options()),
        FractureError::Mesh(MeshError::NonFinite { vertex: 3 })
    ));
    let mut inf = cube();
    inf.positions[0].z = f64::INFINITY;
    assert!(matches!(
        run(&inf, &blast(), &options()),
        FractureError::Mesh(MeshError::NonFinite { vertex: 0 })
    ));
    assert!(matches!(
        run(&Mesh::default(), &blast(), &options()),
        FractureError::Mesh(MeshError::Empty)
    ));
    let no_triangles = Mesh::new(cube().positions, Vec::new());
    assert!(matches!(
        run(&no_triangles, &blast(), &options()),
        FractureError::Mesh(MeshError::Empty)
    ));
    let mut out_of_range = cube();
    out_of_range.indices[7][1] = 8;
    assert!(matches!(
        run(&out_of_range, &blast(), &options()),
        FractureError::Mesh(MeshError::IndexOutOfRange {
            triangle: 7,
            index: 8,
            vertex_count: 8
        })
    ));
    let mut surfaces = cube();
    surfaces.surfaces.pop();
    assert!(matches!(
        run(&surfaces, &blast(), &options()),
        FractureError::Mesh(MeshError::AttributeLength {
            attribute: "surfaces",
            ..
        })
    ));
    let mut normals = cube();
    normals.normals = Some(vec![Vec3::Y; 8]);
    normals.normals.as_mut().unwrap()[2] = Vec3::NAN;
    assert!(matches!(
        run(&normals, &blast(), &options()),
        FractureError::Mesh(MeshError::NonFiniteAttribute {
            attribute: "normal",
            vertex: 2
        })
    ));
    let flat = Mesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0],
        vec![[0, 1, 2], [0, 2, 1]],
    );
    assert!(matches!(
        run(&flat, &blast(), &options()),
        FractureError::Mesh(MeshError::NoTrianglesLeft)
    ));
}

#[test]
fn invalid_placements() {
    for scale in [0.0, -1.0, f64::NAN, f64::INFINITY, -0.0] {
        let p = Placement { scale, ..blast() };
        match run(&cube(), &p, &options()) {
            FractureError::InvalidPlacement { scale: s } => {
                assert!(s.to_bits() == scale.to_bits(), "{s} for {scale}")
            }
            e => panic!("scale {scale}: {e:?}"),
        }
    }
    for rotation in [
        DQuat::from_xyzw(0.0, 0.0, 0.0, 2.0),
        DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0),
        DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0),
    ] {
        let p = Placement {
            rotation,
            ..blast()
        };
        assert!(
            matches!(
                run(&cube(), &p, &options()),
                FractureError::InvalidPlacement { .. }
            ),
            "{rotation}"
        );
    }
    let p = Placement {
        translation: DVec3::new(0.0, f64::NAN, 0.0),
        ..blast()
    };
    assert!(matches!(
        run(&cube(), &p, &options()),
        FractureError::InvalidPlacement { .. }
    ));
}

#[test]
fn invalid_options() {
    for density in [0.0, -2.0, f64::NAN, f64::INFINITY] {
        match run(&cube(), &blast(), &options().with_density(density)) {
            FractureError::InvalidOption {
                name: "density",
                value,
            } => assert!(value.to_bits() == density.to_bits()),
            e => panic!("density {density}: {e:?}"),
        }
    }
    let mut o = options();
    o.uv_scale = 0.0;
    assert!(matches!(
        run(&cube(), &blast(), &o),
        FractureError::InvalidOption {
            name: "uv_scale",
            ..
        }
    ));
}

#[test]
fn mesh_far_from_the_blast_is_too_large() {
    let placement = blast();
    let far = cube().translated(DVec3::new(1e6 * placement.scale, 0.0, 0.0));
    match run(&far, &placement, &options()) {
        FractureError::ExtentTooLarge { extent, limit } => {
            // The extent is the largest pattern-frame coordinate seen so far, at least
            // 1e6/√3 radii here.
            assert!(extent > limit && extent > 5.7e5, "{extent} {limit}")
        }
        e => panic!("{e:?}"),
    }
    // A tiny blast on a big mesh is the same error.
    let tiny = Placement {
        scale: 1e-6,
        ..placement
    };
    assert!(matches!(
        run(&cube(), &tiny, &options()),
        FractureError::ExtentTooLarge { .. }
    ));
}

/// A blast radius so large that the grid's step merges the mesh's vertices is refused
/// with the limit named; one just under it, and a large one that merges nothing, cut.
#[test]
fn radius_far_larger_than_the_mesh_is_refused() {
    let mut speck = cube();
    speck.positions.iter_mut().for_each(|p| *p *= 1e-6);
    let huge = Placement {
        scale: 30.0,
        ..blast()
    };
    match run(&speck, &huge, &options()) {
        FractureError::RadiusTooLarge {
            radius,
            size,
            step,
            limit,
        } => {
            assert_eq!(radius, 30.0);
            assert!((size - 3f64.sqrt() * 1e-6).abs() < 1e-15, "{size}");
            assert!((step - 30.0 / 16_777_216.0).abs() < 1e-18, "{step}");
            assert!(limit < radius && limit > 1e-3, "{limit}");
            // At the suggested limit the cut works and the speck comes back whole.
            let ok = Placement {
                scale: limit * 0.99,
                ..blast()
            };
            let set = Fracturer::new()
                .fracture(&speck, &pattern(), &ok, &options())
                .unwrap();
            let v: f64 = set.fragments.iter().map(|f| f.mass.volume).sum();
            assert!((v - 1e-18).abs() < 1e-27, "{v}");
        }
        e => panic!("{e:?}"),
    }
    assert!(format!("{}", run(&speck, &huge, &options())).contains("use a radius below"));
    // The grid merges nothing: a radius 10⁵ times the mesh still cuts.
    let large = Placement {
        scale: 1e5,
        ..blast()
    };
    let set = Fracturer::new()
        .fracture(&cube(), &pattern(), &large, &options())
        .unwrap();
    check_set(&cube(), &pattern(), &large, &set).unwrap();
}

/// A pattern the cutter cannot use is an error, not a panic.
#[test]
fn broken_patterns() {
    let empty = Pattern {
        cells: Vec::new(),
        ..pattern()
    };
    let r = Fracturer::new().fracture(&cube(), &empty, &blast(), &options());
    assert!(
        matches!(
            r,
            Err(FractureError::DegeneratePattern(_)) | Err(FractureError::Pattern(_))
        ),
        "{r:?}"
    );
    let mut dangling = pattern();
    dangling.cells[0].planes[0].neighbor = 1000;
    let r = Fracturer::new().fracture(&cube(), &dangling, &blast(), &options());
    assert!(r.is_err(), "a plane naming a missing cell was accepted");
}

/// Every shared problem mesh is refused with `NotClosed` or a mesh error, or, when it is
/// closed at the cutter's resolution, fractured into fragments that pass every check.
#[test]
fn shared_problem_meshes_are_refused_cleanly() {
    let Some(dir) = tk::data_dir() else {
        eprintln!("skipping: shared data not found (set SHARDFALL_DATA or place shared/ beside the clone)");
        return;
    };
    let mut names: Vec<_> = std::fs::read_dir(dir.join("problem"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    for path in names {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let Ok(mesh) = load_merged(&path) else {
            continue; // Refused by the loader: not the cutter's business.
        };
        let (lo, hi) = mesh.bounds().unwrap();
        let placement = Placement::random(2, (lo + hi) * 0.5, 0.25 * (hi - lo).length());
        let result = Fracturer::new().fracture(&mesh, &pattern(), &placement, &options());
        let closed = tk::check_closed_manifold(&mesh).is_ok();
        match &result {
            Err(FractureError::NotClosed { .. }) | Err(FractureError::Mesh(_)) => {
                eprintln!("{name}: refused: {}", result.as_ref().unwrap_err());
            }
            Err(e) => panic!("{name}: unexpected error {e}"),
            Ok(set) => {
                eprintln!(
                    "{name}: accepted, {} fragments, volume {} of {}",
                    set.fragments.len(),
                    set.total_volume(),
                    mesh.signed_volume()
                );
                // Accepted: closed once welded on the cutter's grid (2^-24 radii), as
                // documented; then the output must be as good as for any closed input.
                check_set(&mesh, &pattern(), &placement, set)
                    .unwrap_or_else(|e| panic!("{name} (closed by exact weld: {closed}): {e}"));
            }
        }
    }
}
