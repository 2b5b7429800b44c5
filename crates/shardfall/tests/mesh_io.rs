//! Invariants guarded here (the `mesh` stage):
//!
//! - Every loader turns well-formed files into validated, world-space meshes with the
//!   right triangle counts, names, materials and attributes, and turns malformed or
//!   hostile bytes (truncated, garbage, lying counts, random mutations) into an error,
//!   never a panic.
//! - Welding is by exact position: closed inputs report `is_closed()`, and boundary,
//!   non-manifold and inconsistently wound edges are counted exactly.
//! - `glb_bytes` output is valid, deterministic GLB that reads back to the same
//!   positions (within `f32` relative to the node centre), triangles, surfaces, material
//!   names and extras.
//!
//! Index: primitives · validation · topology · fixtures (OBJ, PLY, STL, glTF) · GLB
//! round trip · bad input · proptest fuzzing · shared real data (skipped when absent).

#![cfg(feature = "io")]

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec2, Vec3};
use proptest::prelude::*;
use serde_json::json;
use shardfall::mesh::io::{
    self, glb_bytes, load, load_bytes, load_merged, write_glb, Format, IoError, OutputNode,
};
use shardfall::mesh::primitives::{box_at, cuboid, icosphere, union_of_disjoint};
use shardfall::mesh::{Mesh, MeshError, SurfaceId, Topology, NO_NEIGHBOR};

// ---------------------------------------------------------------------------------------
// Helpers

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/tests")
        .join(name)
}

fn fixture_bytes(name: &str) -> Vec<u8> {
    std::fs::read(fixture(name)).expect("fixture missing: run assets/tests/make_fixtures.py")
}

/// The shared real-data folder: `$SHARDFALL_DATA`, else `../shared/data` beside the
/// workspace. `None` (with a message) when it is absent, so those tests skip.
fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var_os("SHARDFALL_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        });
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipping: shared data not found at {}", dir.display());
        None
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn only_node(nodes: Vec<io::LoadedNode>) -> io::LoadedNode {
    assert_eq!(
        nodes.len(),
        1,
        "expected one node, got {:?}",
        nodes.iter().map(|n| &n.name).collect::<Vec<_>>()
    );
    nodes.into_iter().next().unwrap()
}

/// Boundary, non-manifold and inconsistent edge counts.
fn edge_counts(mesh: &Mesh) -> [usize; 3] {
    let r = Topology::new(mesh).edge_report();
    [r.boundary_edges, r.non_manifold_edges, r.inconsistent_edges]
}

fn assert_closed(mesh: &Mesh, what: &str) {
    let report = Topology::new(mesh).edge_report();
    assert!(report.is_closed(), "{what} should be closed: {report:?}");
}

// ---------------------------------------------------------------------------------------
// Primitives

#[test]
fn cuboid_is_a_closed_unit_cube() {
    let m = cuboid(DVec3::splat(0.5));
    assert_eq!(m.triangle_count(), 12);
    assert_eq!(m.positions.len(), 8);
    assert!(close(m.signed_volume(), 1.0, 1e-12));
    assert!(close(m.area(), 6.0, 1e-12));
    assert_eq!(m.validate().unwrap().zero_area_triangles, 0);
    assert_closed(&m, "cuboid");
}

#[test]
fn box_at_keeps_exact_corners() {
    let (lo, hi) = (
        DVec3::new(30_000.1, 800.2, -31_000.3),
        DVec3::new(30_002.1, 803.2, -30_996.3),
    );
    let m = box_at(hi, lo);
    assert_eq!(m.bounds(), Some((lo, hi)));
    let v = (hi - lo).x * (hi - lo).y * (hi - lo).z;
    assert!(close(m.signed_volume(), v, 1e-9 * v));
    assert_closed(&m, "box_at");
}

#[test]
fn icosphere_is_closed_and_converges_to_the_ball() {
    for s in 0..4 {
        let m = icosphere(s, 2.0);
        assert_eq!(m.triangle_count(), 20 * 4usize.pow(s));
        assert_eq!(m.positions.len(), 10 * 4usize.pow(s) + 2);
        assert!(m.validate().unwrap().is_clean());
        assert_closed(&m, "icosphere");
        let (count, _) = Topology::new(&m).components();
        assert_eq!(count, 1);
        assert!(m.positions.iter().all(|p| close(p.length(), 2.0, 1e-12)));
        let ball = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
        assert!(m.signed_volume() > 0.0 && m.signed_volume() < ball);
    }
    let fine = icosphere(4, 1.0).signed_volume();
    assert!(close(fine, 4.0 / 3.0 * std::f64::consts::PI, 0.02));
}

#[test]
fn union_of_disjoint_keeps_components_apart() {
    let a = cuboid(DVec3::splat(0.5));
    let b = box_at(DVec3::splat(2.0), DVec3::splat(3.0));
    let u = union_of_disjoint(&[a, b]);
    assert_eq!(u.triangle_count(), 24);
    assert!(close(u.signed_volume(), 2.0, 1e-12));
    let topo = Topology::new(&u);
    assert!(topo.is_closed());
    let (count, ids) = topo.components();
    assert_eq!(count, 2);
    assert!(ids[..12].iter().all(|&c| c == 0) && ids[12..].iter().all(|&c| c == 1));
}

// ---------------------------------------------------------------------------------------
// Validation

fn triangle_mesh() -> Mesh {
    Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 2]])
}

/// `triangle_mesh()` changed by `edit`.
fn edited(edit: impl FnOnce(&mut Mesh)) -> Mesh {
    let mut m = triangle_mesh();
    edit(&mut m);
    m
}

#[test]
fn validate_reports_each_error() {
    use MeshError::*;
    let len = |attribute, expected, found| AttributeLength {
        attribute,
        expected,
        found,
    };
    let bad_attr = |attribute, vertex| NonFiniteAttribute { attribute, vertex };
    let bad_index = IndexOutOfRange {
        triangle: 0,
        index: 3,
        vertex_count: 3,
    };
    let nan_normal = Vec3::new(f32::NAN, 0.0, 1.0);
    let inf_uv = Vec2::splat(f32::INFINITY);
    let cases = [
        (Mesh::default(), Empty),
        (Mesh::new(vec![DVec3::ZERO], vec![]), Empty),
        (
            edited(|m| m.positions[1].y = f64::NAN),
            NonFinite { vertex: 1 },
        ),
        (
            edited(|m| m.positions[2].z = f64::NEG_INFINITY),
            NonFinite { vertex: 2 },
        ),
        (edited(|m| m.indices[0][2] = 3), bad_index),
        (
            edited(|m| m.normals = Some(vec![Vec3::Z; 2])),
            len("normals", 3, 2),
        ),
        (
            edited(|m| m.uvs = Some(vec![Vec2::ZERO; 4])),
            len("uvs", 3, 4),
        ),
        (edited(|m| m.surfaces.clear()), len("surfaces", 1, 0)),
        (
            edited(|m| m.normals = Some(vec![Vec3::Z, Vec3::Z, nan_normal])),
            bad_attr("normal", 2),
        ),
        (
            edited(|m| m.uvs = Some(vec![Vec2::ZERO, inf_uv, Vec2::ZERO])),
            bad_attr("uv", 1),
        ),
        (edited(|m| m.positions[2] = DVec3::X * 2.0), NoTrianglesLeft),
    ];
    for (mesh, expected) in cases {
        assert_eq!(mesh.validate(), Err(expected));
    }
    // Errors say what is wrong in words.
    assert!(NonFinite { vertex: 7 }.to_string().contains('7'));
}

#[test]
fn drop_degenerate_keeps_collinear_slivers_and_surfaces_aligned() {
    let positions = vec![
        DVec3::ZERO,
        DVec3::X,
        DVec3::Y,
        DVec3::X * 2.0,
        DVec3::X,
        DVec3::new(-0.0, 0.0, 0.0),
    ];
    let indices = vec![
        [0, 1, 2], // fine
        [0, 0, 2], // repeated index
        [0, 1, 3], // collinear, distinct corners: kept
        [1, 4, 2], // vertices 1 and 4 coincide
        [2, 0, 5], // -0.0 and 0.0 coincide
        [2, 1, 0], // fine
    ];
    let mut m = Mesh::new(positions, indices);
    m.surfaces = (0..6).map(SurfaceId::exterior).collect();
    let report = m.validate().unwrap();
    assert_eq!(report.repeated_index_triangles, 1);
    assert_eq!(report.zero_area_triangles, 3);
    assert_eq!(m.drop_degenerate(), 3);
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 1, 3], [2, 1, 0]]);
    assert_eq!(m.surfaces, vec![SurfaceId(0), SurfaceId(2), SurfaceId(5)]);
    assert_eq!(m.drop_degenerate(), 0);

    m.normals = Some((0..6).map(|i| Vec3::splat(i as f32)).collect());
    assert_eq!(m.compact(), 2);
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.normals.as_ref().unwrap()[3], Vec3::splat(3.0));
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 1, 3], [2, 1, 0]]);
    m.validate().unwrap();

    // Out-of-range indices: neither clean-up panics or touches the mesh.
    let mut bad = triangle_mesh();
    bad.indices.push([0, 1, 9]);
    assert_eq!(bad.drop_degenerate(), 0);
    assert_eq!(bad.compact(), 0);
}

// ---------------------------------------------------------------------------------------
// Topology

#[test]
fn welding_is_exact_and_normalises_negative_zero() {
    let soup = Mesh::new(
        vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::new(-0.0, 0.0, -0.0),
            DVec3::Y,
            DVec3::new(1.0 + 1e-15, 0.0, 0.0),
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    );
    let topo = Topology::new(&soup);
    assert_eq!(topo.weld, vec![0, 1, 2, 0, 2, 3]);
    assert_eq!(topo.welded_positions.len(), 4);
    assert_eq!(topo.triangles, vec![[0, 1, 2], [0, 2, 3]]);
}

#[test]
fn cube_topology_closed_open_flipped_nonmanifold() {
    let cube = cuboid(DVec3::splat(0.5));
    let topo = Topology::new(&cube);
    assert!(topo.is_closed());
    let neighbors = topo.edge_neighbors();
    assert!(neighbors.iter().flatten().all(|&n| n != NO_NEIGHBOR));
    for (t, ns) in neighbors.iter().enumerate() {
        for &n in ns {
            assert!(
                neighbors[n as usize].contains(&(t as u32)),
                "neighbour relation must be symmetric"
            );
        }
    }

    let mut open = cube.clone();
    open.indices.remove(5);
    open.surfaces.remove(5);
    assert_eq!(edge_counts(&open), [3, 0, 0]);
    assert_eq!(
        Topology::new(&open)
            .edge_neighbors()
            .iter()
            .flatten()
            .filter(|&&n| n == NO_NEIGHBOR)
            .count(),
        3
    );

    let mut flipped = cube.clone();
    flipped.indices[4].swap(1, 2);
    assert_eq!(edge_counts(&flipped), [0, 0, 3]);
    assert!(!Topology::new(&flipped).is_closed());

    // Two unit cubes touching along the edge x = 1, y = 1.
    let a = box_at(DVec3::ZERO, DVec3::ONE);
    let b = box_at(DVec3::new(1.0, 1.0, 0.0), DVec3::new(2.0, 2.0, 1.0));
    let pair = union_of_disjoint(&[a, b]);
    let topo = Topology::new(&pair);
    assert_eq!(edge_counts(&pair), [0, 1, 0]);
    assert_eq!(
        topo.components().0,
        1,
        "a shared edge connects the components"
    );

    // Unindexed soup welds to the same closed cube.
    let mut soup = Mesh::default();
    for t in 0..12 {
        let base = soup.positions.len() as u32;
        soup.positions.extend_from_slice(&cube.triangle(t));
        soup.indices.push([base, base + 1, base + 2]);
        soup.surfaces.push(SurfaceId(0));
    }
    let topo = Topology::new(&soup);
    assert_eq!(topo.welded_positions.len(), 8);
    assert!(topo.is_closed());
}

#[test]
fn degenerate_triangles_are_ignored_by_edge_counting() {
    let mut m = cuboid(DVec3::splat(0.5));
    m.indices.push([0, 0, 1]);
    m.surfaces.push(SurfaceId(0));
    let topo = Topology::new(&m);
    assert!(topo.is_closed());
    assert_eq!(topo.edge_neighbors()[12], [NO_NEIGHBOR; 3]);
    assert_eq!(
        topo.components().0,
        2,
        "a degenerate triangle is its own component"
    );
}

// ---------------------------------------------------------------------------------------
// Fixtures

#[test]
fn format_from_path() {
    assert_eq!(Format::from_path(Path::new("a/b.GLB")), Some(Format::Glb));
    assert_eq!(Format::from_path(Path::new("x.gltf")), Some(Format::Gltf));
    assert_eq!(Format::from_path(Path::new("x.Obj")), Some(Format::Obj));
    assert_eq!(Format::from_path(Path::new("x.ply")), Some(Format::Ply));
    assert_eq!(Format::from_path(Path::new("x.stl")), Some(Format::Stl));
    assert_eq!(Format::from_path(Path::new("x.fbx")), None);
    assert_eq!(Format::from_path(Path::new("noext")), None);
    assert!(matches!(
        load(Path::new("model.fbx")),
        Err(IoError::UnknownFormat { .. })
    ));
    assert!(matches!(
        load(&fixture("does_not_exist.obj")),
        Err(IoError::Io { .. })
    ));
}

#[test]
fn obj_two_objects_with_attributes_and_materials() {
    let nodes = load(&fixture("two_objects.obj")).unwrap();
    let names: Vec<&str> = nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, ["cube", "tetra"]);

    let cube = &nodes[0].mesh;
    assert_eq!(cube.triangle_count(), 12);
    // One vertex per distinct (v, vt, vn): every corner of every face.
    assert_eq!(cube.positions.len(), 24);
    assert_eq!(cube.materials, ["brick", "roof"]);
    assert_eq!(cube.surfaces.iter().filter(|s| s.0 == 0).count(), 6);
    let normals = cube.normals.as_ref().unwrap();
    assert_eq!(normals[0], Vec3::new(-1.0, 0.0, 0.0));
    assert_eq!(cube.uvs.as_ref().unwrap()[2], Vec2::new(1.0, 1.0));
    assert!(close(cube.signed_volume(), 1.0, 1e-12));
    assert_closed(cube, "OBJ cube");

    let tetra = &nodes[1].mesh;
    assert_eq!((tetra.triangle_count(), tetra.positions.len()), (4, 4));
    assert_eq!(tetra.materials, ["stone"]);
    assert!(tetra.normals.is_none() && tetra.uvs.is_none());
    assert_eq!(tetra.bounds().unwrap().0, DVec3::new(3.0, 0.0, 0.0));
    assert!(close(tetra.signed_volume(), 1.0 / 6.0, 1e-12));
    assert_closed(tetra, "OBJ tetra");

    let merged = load_merged(&fixture("two_objects.obj")).unwrap();
    assert_eq!(merged.triangle_count(), 16);
    assert_eq!(merged.materials, ["brick", "roof", "stone"]);
}

#[test]
fn obj_without_objects_is_named_after_the_file() {
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    let node = only_node(load_bytes(text.as_bytes(), Format::Obj, "tet").unwrap());
    assert_eq!(node.name, "tet");
    assert_eq!(node.mesh.materials, ["default"]);
    assert_closed(&node.mesh, "OBJ without o");

    // A trailing backslash continues a line.
    let text = "v 0 0 0\nv 1 0 \\\n 0\nv 0 1 0\nf 1 2 \\\n3\nf 1 2 x\n";
    match load_bytes(text.as_bytes(), Format::Obj, "cont") {
        Err(IoError::Parse { line: Some(7), .. }) => {}
        other => panic!("expected a parse error at line 7, got {other:?}"),
    }
    let node =
        only_node(load_bytes(&text.as_bytes()[..text.len() - 8], Format::Obj, "cont").unwrap());
    assert_eq!(node.mesh.positions[1], DVec3::X);
    assert_eq!(node.mesh.triangle_count(), 1);
}

#[test]
fn ply_ascii_and_binary_both_endians() {
    let tetra = only_node(load(&fixture("tetra_ascii.ply")).unwrap());
    assert_eq!(tetra.name, "tetra_ascii");
    assert_eq!(
        (tetra.mesh.triangle_count(), tetra.mesh.positions.len()),
        (4, 4)
    );
    let n0 = tetra.mesh.normals.as_ref().unwrap()[0];
    assert!((n0 - Vec3::splat(-1.0 / 3f32.sqrt())).length() < 1e-5);
    assert!(close(tetra.mesh.signed_volume(), 1.0 / 6.0, 1e-12));
    assert_closed(&tetra.mesh, "ASCII PLY");

    let cube = only_node(load(&fixture("cube_binary_le.ply")).unwrap()).mesh;
    assert_eq!((cube.triangle_count(), cube.positions.len()), (12, 8));
    assert!(cube.normals.is_none() && cube.uvs.is_none());
    assert!(close(cube.signed_volume(), 1.0, 1e-12));
    assert_closed(&cube, "binary LE PLY");

    // A CRLF header must not shift the start of the binary body.
    let le = fixture_bytes("cube_binary_le.ply");
    let body = le.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let mut crlf = String::from_utf8(le[..body].to_vec())
        .unwrap()
        .replace('\n', "\r\n")
        .into_bytes();
    crlf.extend_from_slice(&le[body..]);
    let again = only_node(load_bytes(&crlf, Format::Ply, "crlf").unwrap()).mesh;
    assert_eq!(again.positions, cube.positions);

    let be = only_node(load(&fixture("tetra_binary_be.ply")).unwrap()).mesh;
    assert_eq!(be.triangle_count(), 4);
    assert_eq!(be.uvs.as_ref().unwrap()[1], Vec2::new(1.0, 0.0));
    assert!(close(be.signed_volume(), 1.0 / 6.0, 1e-12));
    assert_closed(&be, "binary BE PLY");
}

#[test]
fn stl_ascii_and_binary_with_solid_header() {
    for name in ["cube_ascii.stl", "cube_binary.stl"] {
        let m = only_node(load(&fixture(name)).unwrap()).mesh;
        assert_eq!((m.triangle_count(), m.positions.len()), (12, 36), "{name}");
        assert!(close(m.signed_volume(), 1.0, 1e-12), "{name}");
        let topo = Topology::new(&m);
        assert_eq!(topo.welded_positions.len(), 8);
        assert!(topo.is_closed(), "{name}");
    }
}

fn check_hierarchy(nodes: &[io::LoadedNode]) {
    let names: Vec<&str> = nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, ["box", "mirror", "strip_mesh"]);

    // root: translate (10, 0, 0), scale 2; box: translate (0, 1, 0).
    let b = &nodes[0];
    assert_eq!(
        b.mesh.bounds(),
        Some((DVec3::new(9.0, 1.0, -1.0), DVec3::new(11.0, 3.0, 1.0)))
    );
    assert!(close(b.mesh.signed_volume(), 8.0, 1e-9));
    assert_eq!(b.mesh.materials, ["brick", "material_1"]);
    assert_eq!(
        b.mesh
            .surfaces
            .iter()
            .filter(|s| **s == SurfaceId(1))
            .count(),
        6
    );
    assert_eq!(
        b.mesh.positions.len(),
        8,
        "primitives sharing POSITION share vertices"
    );
    assert_eq!(b.extras, Some(json!({ "destructible": true, "hp": 5 })));
    assert_closed(&b.mesh, "glTF box");

    // Mirrored by scale (-1, 1, 1): the winding is flipped back to outward.
    let m = &nodes[1];
    assert_eq!(
        m.mesh.bounds(),
        Some((DVec3::new(9.0, -1.0, 9.0), DVec3::new(11.0, 1.0, 11.0)))
    );
    assert!(close(m.mesh.signed_volume(), 8.0, 1e-9));
    assert_eq!(m.extras, None);
    assert_closed(&m.mesh, "glTF mirror");

    // A non-indexed triangle strip: two triangles, both facing +z.
    let s = &nodes[2].mesh;
    assert_eq!(s.triangle_count(), 2);
    assert_eq!(s.materials, ["default"]);
    for t in 0..2 {
        let [a, b, c] = s.triangle(t);
        assert!((b - a).cross(c - a).z > 0.0);
    }
    assert!(close(s.area(), 1.0, 1e-12));
}

#[test]
fn gltf_embedded_hierarchy_transforms_materials_extras() {
    check_hierarchy(&load(&fixture("hierarchy_embedded.gltf")).unwrap());
    let bytes = fixture_bytes("hierarchy_embedded.gltf");
    check_hierarchy(&load_bytes(&bytes, Format::Gltf, "h").unwrap());
}

#[test]
fn gltf_external_buffer_resolves_next_to_the_file() {
    check_hierarchy(&load(&fixture("hierarchy_external.gltf")).unwrap());
    // Bytes alone have no directory to resolve the buffer in.
    let bytes = fixture_bytes("hierarchy_external.gltf");
    assert!(matches!(
        load_bytes(&bytes, Format::Gltf, "h"),
        Err(IoError::Gltf(_))
    ));
}

/// A file that requires compressed geometry (Draco, meshopt) is refused by name: its
/// accessors hold no usable data without the decoder. Other required extensions (a
/// material's) do not change the geometry and load.
#[test]
fn gltf_required_geometry_compression_is_refused_by_name() {
    let base: serde_json::Value =
        serde_json::from_slice(&fixture_bytes("hierarchy_embedded.gltf")).unwrap();
    for (ext, refused) in [
        ("KHR_draco_mesh_compression", true),
        ("EXT_meshopt_compression", true),
        ("KHR_materials_unlit", false),
    ] {
        let mut doc = base.clone();
        doc["extensionsUsed"] = json!([ext]);
        doc["extensionsRequired"] = json!([ext]);
        let bytes = serde_json::to_vec(&doc).unwrap();
        let result = load_bytes(&bytes, Format::Gltf, "h");
        if refused {
            match result {
                Err(IoError::Gltf(m)) => assert!(m.contains(ext), "{m}"),
                other => panic!("{ext}: {other:?}"),
            }
        } else {
            check_hierarchy(&result.unwrap());
        }
    }
}

// ---------------------------------------------------------------------------------------
// GLB writer

fn sample_nodes() -> Vec<OutputNode> {
    // Far from the origin, two exterior materials and caps, normals and UVs.
    let lo = DVec3::new(30_000.25, 800.5, 31_000.75);
    let mut a = box_at(lo, lo + DVec3::new(1.75, 2.5, 3.25));
    a.materials = vec!["stone".into(), "brick".into()];
    let exterior = [1, 1, 1, 1, 0, 0, 0, 0].map(SurfaceId);
    a.surfaces = exterior
        .into_iter()
        .chain([SurfaceId::INTERIOR; 4])
        .collect();
    let centre = lo + DVec3::new(0.7, 1.2, 1.5);
    a.normals = Some(
        a.positions
            .iter()
            .map(|p| (*p - centre).normalize().as_vec3())
            .collect(),
    );
    a.uvs = Some(
        (0..8)
            .map(|i| Vec2::new(i as f32, 8.0 - i as f32) / 8.0)
            .collect(),
    );
    let mut b = icosphere(1, 0.3).translated(DVec3::new(-5.0, 0.0, 2.0));
    b.materials = vec!["stone".into()];
    let node = |name: &str, mesh, extras| OutputNode {
        name: name.into(),
        mesh,
        extras,
        attributes: Default::default(),
    };
    vec![
        node(
            "wall",
            a,
            json!({ "kind": "fragment", "id": 3, "nested": { "a": [1, 2] } }),
        ),
        node("rock", b, serde_json::Value::Null),
        node("empty", Mesh::default(), json!("kept")),
    ]
}

fn sorted_triangles(mesh: &Mesh) -> Vec<([u32; 3], String)> {
    let name = |s: SurfaceId| match s.is_interior() {
        true => "interior".to_string(),
        false => mesh.materials[s.0 as usize].clone(),
    };
    let tris = mesh.indices.iter().zip(&mesh.surfaces);
    let mut v: Vec<_> = tris.map(|(t, s)| (*t, name(*s))).collect();
    v.sort();
    v
}

#[test]
fn glb_round_trip_keeps_geometry_surfaces_and_extras() {
    let nodes = sample_nodes();
    let bytes = glb_bytes(&nodes).unwrap();
    assert_eq!(
        bytes,
        glb_bytes(&nodes).unwrap(),
        "output must be deterministic"
    );
    let back = load_bytes(&bytes, Format::Glb, "rt").unwrap();
    assert_eq!(back.len(), 2, "the empty node has no geometry to load");
    for (orig, got) in nodes.iter().zip(&back) {
        assert_eq!(orig.name, got.name);
        let (lo, hi) = orig.mesh.bounds().unwrap();
        let tol = 1e-6 * (1.0 + (hi - lo).length());
        assert_eq!(orig.mesh.positions.len(), got.mesh.positions.len());
        for (p, q) in orig.mesh.positions.iter().zip(&got.mesh.positions) {
            assert!((*p - *q).length() <= tol, "{p} vs {q}");
        }
        assert_eq!(sorted_triangles(&orig.mesh), sorted_triangles(&got.mesh));
        assert_eq!(orig.mesh.normals.is_some(), got.mesh.normals.is_some());
        assert_eq!(orig.mesh.uvs, got.mesh.uvs);
        assert_closed(&got.mesh, &got.name);
    }
    assert_eq!(back[0].extras, Some(nodes[0].extras.clone()));
    assert_eq!(back[1].extras, None);
    assert!(back[0].mesh.surfaces.contains(&SurfaceId::INTERIOR));
}

#[test]
fn glb_container_and_json_are_well_formed() {
    let bytes = glb_bytes(&sample_nodes()).unwrap();
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32_at(4), 2);
    assert_eq!(u32_at(8), bytes.len());
    let json_len = u32_at(12);
    assert_eq!(&bytes[16..20], b"JSON");
    assert_eq!(json_len % 4, 0);
    let bin_at = 20 + json_len;
    assert_eq!(&bytes[bin_at + 4..bin_at + 8], b"BIN\0");
    assert_eq!(u32_at(bin_at) % 4, 0);
    assert_eq!(bin_at + 8 + u32_at(bin_at), bytes.len());

    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    assert_eq!(doc["asset"]["version"], "2.0");
    assert_eq!(doc["asset"]["generator"], "shardfall");
    assert_eq!(doc["scenes"][0]["nodes"], json!([0, 1, 2]));
    let names: Vec<&str> = doc["materials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["stone", "brick", "interior"],
        "materials are shared by name across nodes"
    );
    for m in doc["materials"].as_array().unwrap() {
        assert_eq!(m["doubleSided"], false);
    }
    let color = |i: usize| {
        doc["materials"][i]["pbrMetallicRoughness"]["baseColorFactor"][0]
            .as_f64()
            .unwrap()
    };
    assert!(color(2) < color(0), "caps are darker");
    for view in doc["bufferViews"].as_array().unwrap() {
        assert_eq!(view["byteOffset"].as_u64().unwrap() % 4, 0);
    }
    // The node sits at the centre of its bounds; POSITION min/max are relative to it.
    let t = &doc["nodes"][0]["translation"];
    assert!(close(t[0].as_f64().unwrap(), 30_001.125, 1e-3));
    let pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize;
    assert!(close(
        doc["accessors"][pos]["max"][0].as_f64().unwrap(),
        0.875,
        1e-3
    ));
    assert_eq!(doc["meshes"][0]["primitives"].as_array().unwrap().len(), 3);
    assert_eq!(doc["nodes"][2]["extras"], "kept");
    assert!(doc["nodes"][2].get("mesh").is_none());
    assert!(doc["nodes"][1].get("extras").is_none());
    // The gltf crate (with its validation) accepts the file too.
    gltf::Gltf::from_slice(&bytes).unwrap();
}

#[test]
fn write_glb_then_load_from_disk() {
    let path = std::env::temp_dir().join(format!("shardfall_mesh_io_{}.glb", std::process::id()));
    write_glb(&path, &sample_nodes()).unwrap();
    let merged = load_merged(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(merged.triangle_count(), 12 + 80);
    assert_eq!(merged.materials, ["stone", "brick"]);
    let mut bad = sample_nodes();
    bad[1].mesh.positions[0].x = f64::NAN;
    assert!(matches!(
        glb_bytes(&bad),
        Err(IoError::Mesh(MeshError::NonFinite { vertex: 0 }))
    ));
}

// ---------------------------------------------------------------------------------------
// Bad input

const ALL_FORMATS: [Format; 5] = [
    Format::Glb,
    Format::Gltf,
    Format::Obj,
    Format::Ply,
    Format::Stl,
];

#[test]
fn nan_vertex_and_bad_indices_are_reported() {
    let nan = "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n";
    assert!(matches!(
        load_bytes(nan.as_bytes(), Format::Obj, "nan"),
        Err(IoError::Mesh(MeshError::NonFinite { vertex: 1 }))
    ));
    let bad = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n";
    match load_bytes(bad.as_bytes(), Format::Obj, "bad") {
        Err(IoError::Parse {
            format: "obj",
            line: Some(4),
            message,
        }) => assert!(message.contains("vertex index 4")),
        other => panic!("expected a parse error at line 4, got {other:?}"),
    }
    let zero = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n";
    assert!(matches!(
        load_bytes(zero.as_bytes(), Format::Obj, "zero"),
        Err(IoError::Parse { line: Some(4), .. })
    ));
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
               element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n";
    assert!(matches!(
        load_bytes(ply.as_bytes(), Format::Ply, "ply"),
        Err(IoError::Mesh(MeshError::IndexOutOfRange {
            triangle: 0,
            index: 9,
            vertex_count: 3
        }))
    ));
    let stl = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid x\n";
    assert!(matches!(
        load_bytes(stl.as_bytes(), Format::Stl, "stl"),
        Err(IoError::Parse { line: Some(7), .. })
    ));
}

#[test]
fn truncated_binary_files_are_parse_errors() {
    let stl = fixture_bytes("cube_binary.stl");
    for cut in [0, 50, 83, 84, 100, stl.len() - 1] {
        let r = load_bytes(&stl[..cut], Format::Stl, "cut");
        assert!(
            matches!(r, Err(IoError::Parse { .. })),
            "cut at {cut}: {r:?}"
        );
    }
    for name in [
        "cube_binary_le.ply",
        "tetra_binary_be.ply",
        "tetra_ascii.ply",
    ] {
        let ply = fixture_bytes(name);
        let header_end = ply.windows(10).position(|w| w == b"end_header").unwrap();
        // ASCII tails can end on a valid number, so only binary files are cut at the end.
        let tail: &[usize] = if name.contains("ascii") {
            &[]
        } else {
            &[ply.len() - 3, ply.len() - 1]
        };
        for &cut in [3, header_end, header_end + 11].iter().chain(tail) {
            let r = load_bytes(&ply[..cut], Format::Ply, "cut");
            assert!(
                matches!(r, Err(IoError::Parse { .. })),
                "{name} cut at {cut}: {r:?}"
            );
        }
    }
    let glb = glb_bytes(&sample_nodes()).unwrap();
    for cut in [0, 11, 20, glb.len() / 2, glb.len() - 4] {
        assert!(
            load_bytes(&glb[..cut], Format::Glb, "cut").is_err(),
            "glb cut at {cut}"
        );
    }
}

#[test]
fn lying_headers_do_not_allocate() {
    let ply =
        b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\nproperty float x\n\
                property float y\nproperty float z\nend_header\n\0\0\0\0";
    assert!(matches!(
        load_bytes(ply, Format::Ply, "lie"),
        Err(IoError::Parse { .. })
    ));
    let mut stl = vec![0u8; 84];
    stl[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        load_bytes(&stl, Format::Stl, "lie"),
        Err(IoError::Parse { .. })
    ));
    let ply_list = b"ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list int int vertex_indices\n\
                     end_header\n\xff\xff\xff\x7f";
    assert!(matches!(
        load_bytes(ply_list, Format::Ply, "lie"),
        Err(IoError::Parse { .. })
    ));
}

#[test]
fn garbage_and_empty_input_are_errors_for_every_format() {
    let garbage: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    for format in ALL_FORMATS {
        assert!(
            load_bytes(&[], format, "empty").is_err(),
            "{format:?} empty"
        );
        assert!(
            load_bytes(&garbage, format, "garbage").is_err(),
            "{format:?} garbage"
        );
        assert!(
            load_bytes(b"solid \n", format, "short").is_err(),
            "{format:?} short"
        );
    }
    assert!(matches!(
        load_bytes(b"# nothing\n", Format::Obj, "c"),
        Err(IoError::NoMeshes { .. })
    ));
}

// ---------------------------------------------------------------------------------------
// Fuzzing: no parser panics on any bytes.

fn seeds() -> Vec<(Format, Vec<u8>)> {
    vec![
        (Format::Obj, fixture_bytes("two_objects.obj")),
        (Format::Ply, fixture_bytes("tetra_ascii.ply")),
        (Format::Ply, fixture_bytes("cube_binary_le.ply")),
        (Format::Ply, fixture_bytes("tetra_binary_be.ply")),
        (Format::Stl, fixture_bytes("cube_ascii.stl")),
        (Format::Stl, fixture_bytes("cube_binary.stl")),
        (Format::Gltf, fixture_bytes("hierarchy_embedded.gltf")),
        (Format::Glb, glb_bytes(&sample_nodes()).unwrap()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1024), f in 0usize..5) {
        let _ = load_bytes(&bytes, ALL_FORMATS[f], "fuzz");
    }

    #[test]
    fn mutated_files_never_panic(
        seed in 0usize..8,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..4), 1..12),
        cut in proptest::option::of(any::<prop::sample::Index>()),
    ) {
        let (format, mut bytes) = seeds().swap_remove(seed);
        // Bytes from the formats' own alphabet reach deeper than uniform noise.
        const ALPHABET: &[u8] = b"0123456789-+.eE /\n\r{}[]\":,nafvt";
        for (at, byte, kind) in edits {
            let i = at.index(bytes.len());
            match kind {
                0 => bytes[i] = byte,
                1 => bytes[i] = ALPHABET[byte as usize % ALPHABET.len()],
                2 => { bytes.remove(i); }
                _ => bytes.insert(i, ALPHABET[byte as usize % ALPHABET.len()]),
            }
        }
        if let Some(cut) = cut {
            let at = cut.index(bytes.len() + 1);
            bytes.truncate(at);
        }
        let _ = load_bytes(&bytes, format, "fuzz");
    }
}

// ---------------------------------------------------------------------------------------
// Shared real data

/// Documented as closed (watertight, consistent winding) in SOURCES.md: every file in
/// `meshes/`, and the rabbit (closed parts that interpenetrate).
fn documented_closed(rel: &str) -> bool {
    rel.starts_with("meshes/") || rel == "problem/rabbit_intersecting_parts.obj"
}

/// Files SOURCES.md calls closed (checked there after trimesh's tolerant vertex merge)
/// that are not closed when welded by exact position: their seams carry positions that
/// differ in the last bits. Fracture must weld them with a tolerance or repair them first.
/// `cad_featuretype.stl`: 288 bottom-face vertices have z = -2.7e-16 in some facets and
/// exactly 0 in their neighbours, leaving 576 boundary edges.
const OPEN_AFTER_EXACT_WELD: &[&str] = &["meshes/cad_featuretype.stl"];

/// Triangle counts from SOURCES.md.
const TRIANGLES: &[(&str, usize)] = &[
    ("meshes/stanford-bunny-closed.obj", 28576),
    ("meshes/icosphere_s5.ply", 20480),
    ("meshes/icosphere_s7.ply", 327_680),
    ("meshes/building.ply", 304),
    ("meshes/armadillo_86k.obj", 86482),
    ("meshes/dragon_15k.glb", 14782),
    ("meshes/torus_8700.stl", 8700),
    ("problem/soup_100tris.stl", 100),
    ("problem/wallhole.obj", 66),
    ("problem/two_objects.obj", 16),
    ("problem/cycloidal_nonmanifold.ply", 43368),
    ("problem/bunny_trimesh_defects.ply", 16301),
    ("problem/boolean_overlapping.glb", 3936),
    ("problem/multibody_bad_winding.stl", 32),
    ("city/delft_lod1_tile.glb", 36271),
    ("city/three_story_building_nonindexed.glb", 72),
    ("trees/tree_cc0_trunk_leafcards.glb", 2076),
    ("terrain/jacksboro_dem_full_275k.glb", 275_772),
    ("terrain/mars_landform_q0_fullres.glb", 46445),
];

#[test]
fn shared_data_loads_and_closed_files_are_closed() {
    let Some(root) = shared_data() else { return };
    let mut checked = 0;
    let mut open_after_exact_weld: Vec<String> = Vec::new();
    for dir in ["meshes", "problem", "city", "trees", "terrain"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        let mut paths: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        paths.sort();
        for path in paths {
            if Format::from_path(&path).is_none() {
                continue;
            }
            let rel = format!("{dir}/{}", path.file_name().unwrap().to_string_lossy());
            let nodes = load(&path).unwrap_or_else(|e| panic!("{rel}: {e}"));
            let mut mesh = Mesh::default();
            for n in &nodes {
                mesh.append(&n.mesh);
            }
            let report = mesh.validate().unwrap();
            let topo = Topology::new(&mesh);
            let edges = topo.edge_report();
            let (components, _) = topo.components();
            println!(
                "{rel}: {} nodes, {} tris, {} verts -> {} welded, {edges:?}, {components} components, \
                 {} zero-area, {} repeated-index",
                nodes.len(),
                report.triangles,
                report.vertices,
                topo.welded_positions.len(),
                report.zero_area_triangles,
                report.repeated_index_triangles,
            );
            if let Some((_, n)) = TRIANGLES.iter().find(|(p, _)| *p == rel) {
                assert_eq!(report.triangles, *n, "{rel} triangle count");
            }
            if documented_closed(&rel) {
                if edges.is_closed() {
                    assert!(mesh.signed_volume() > 0.0, "{rel} should be outward");
                } else {
                    open_after_exact_weld.push(rel.clone());
                }
            }
            checked += 1;
        }
    }
    assert!(checked > 0, "no mesh files found under {}", root.display());
    assert_eq!(
        open_after_exact_weld, OPEN_AFTER_EXACT_WELD,
        "documented-closed files that are open after exact welding"
    );
}

#[test]
fn shared_data_defects_are_counted() {
    let Some(root) = shared_data() else { return };
    // [boundary, non-manifold, inconsistent] after exact welding.
    let expected = [
        ("problem/two_boxes_shared_edge.stl", [0, 1, 0]),
        ("problem/multibody_bad_winding.stl", [0, 0, 12]),
        ("problem/soup_100tris.stl", [300, 0, 0]),
        ("problem/stanford_bunny_scan_holes_69k.obj", [223, 0, 0]),
        ("problem/lionstatue_open_badwinding.obj", [322, 0, 4]),
        ("problem/joined_tetrahedra.obj", [0, 3, 0]),
        ("terrain/jacksboro_dem_tile64.glb", [256, 0, 0]),
        ("meshes/cad_featuretype.stl", [576, 0, 0]),
    ];
    for (rel, counts) in expected {
        let mesh = load_merged(&root.join(rel)).unwrap();
        assert_eq!(edge_counts(&mesh), counts, "{rel}");
    }
}

#[test]
fn shared_data_welding_a_large_mesh() {
    let Some(root) = shared_data() else { return };
    let path = root.join("meshes/icosphere_s7.ply");
    if !path.exists() {
        println!("skipping: {} not found", path.display());
        return;
    }
    let mesh = load_merged(&path).unwrap();
    let start = std::time::Instant::now();
    let topo = Topology::new(&mesh);
    // Printed, not asserted: timings belong in benches.
    println!(
        "Topology::new on {} triangles: {:?}",
        mesh.triangle_count(),
        start.elapsed()
    );
    assert_eq!(topo.welded_positions.len(), 163_842);
    assert!(topo.is_closed());
}
