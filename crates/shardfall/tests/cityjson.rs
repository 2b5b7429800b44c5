//! CityJSON reader: fixtures written for this test (`assets/tests/cityjson/`), malformed
//! documents (each a typed error, never a panic) and the shared Delft and Rotterdam city
//! models (skipped when the shared data is absent), compared with the cjio conversion of
//! the same Delft data (`delft_lod1_tile.glb`).

#![cfg(feature = "io")]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::DVec3;
use serde_json::{json, Value};
use shardfall::mesh::io::{self, load_bytes, read_cityjson, Format, IoError, LoadedNode};
use shardfall::mesh::{Mesh, Topology};
use shardfall_testkit::{check_closed_manifold, check_oriented_outward, data_dir};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/tests/cityjson")
        .join(name)
}

fn read_fixture(name: &str) -> (Vec<LoadedNode>, io::CityJsonStats) {
    let bytes = std::fs::read(fixture(name)).unwrap();
    read_cityjson(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn cityjson_err(doc: &str) -> IoError {
    match load_bytes(doc.as_bytes(), Format::CityJson, "test") {
        Ok(nodes) => panic!("expected an error, loaded {} nodes", nodes.len()),
        Err(e) => e,
    }
}

/// A minimal valid document around one object's geometry list and some vertices.
fn doc_with(geometry: &Value, vertices: &Value) -> String {
    json!({
        "type": "CityJSON",
        "version": "2.0",
        "transform": {"scale": [1.0, 1.0, 1.0], "translate": [0.0, 0.0, 0.0]},
        "CityObjects": {"o": {"type": "Building", "geometry": geometry}},
        "vertices": vertices,
    })
    .to_string()
}

fn square_vertices() -> Value {
    json!([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
}

fn area_by_material(mesh: &Mesh) -> HashMap<String, f64> {
    let mut out = HashMap::new();
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle(t);
        let name = mesh.materials[mesh.surfaces[t].0 as usize].clone();
        *out.entry(name).or_insert(0.0) += 0.5 * (b - a).cross(c - a).length();
    }
    out
}

// ---------------------------------------------------------------------------------------
// Format selection

#[test]
fn format_from_path() {
    assert_eq!(
        Format::from_path(Path::new("d/delft.city.json")),
        Some(Format::CityJson)
    );
    assert_eq!(
        Format::from_path(Path::new("x.CITY.JSON")),
        Some(Format::CityJson)
    );
    assert_eq!(
        Format::from_path(Path::new("x.cityjson")),
        Some(Format::CityJson)
    );
    // A plain .json is a fracture pattern, not a mesh.
    assert_eq!(Format::from_path(Path::new("pattern.json")), None);
    assert_eq!(Format::from_path(Path::new("city.json")), None);
    assert_eq!(Format::CityJson.name(), "cityjson");
}

// ---------------------------------------------------------------------------------------
// Fixtures

#[test]
fn solid_cube_is_closed_outward_volume_one() {
    let nodes = io::load(&fixture("cube_solid.city.json")).unwrap();
    assert_eq!(nodes.len(), 1, "the object without geometry gives no node");
    let node = &nodes[0];
    assert_eq!(node.name, "Building/cube-1");
    let m = &node.mesh;
    assert_eq!(
        m.triangle_count(),
        12,
        "the LoD 2.2 solid, not the LoD 0 footprint"
    );
    assert_eq!(m.positions.len(), 8);
    check_closed_manifold(m).unwrap();
    check_oriented_outward(m).unwrap();
    assert!(
        (m.signed_volume() - 1.0).abs() < 1e-9,
        "{}",
        m.signed_volume()
    );
    assert!(Topology::new(m).is_closed());

    // translate (1000.25, 2000.75, -3.5) minus the origin (1000, 2000, -4): the cube sits
    // at east 0.25..1.25, north 0.75..1.75, up 0.5..1.5; output z = -north.
    let (lo, hi) = m.bounds().unwrap();
    let expect_lo = DVec3::new(0.25, 0.5, -1.75);
    let expect_hi = DVec3::new(1.25, 1.5, -0.75);
    assert!((lo - expect_lo).abs().max_element() < 1e-9, "{lo}");
    assert!((hi - expect_hi).abs().max_element() < 1e-9, "{hi}");

    let extras = node.extras.as_ref().unwrap();
    assert_eq!(
        extras["cityjson"],
        json!({"type": "Building", "id": "cube-1", "lod": "2.2", "origin": [1000.0, 2000.0, -4.0]})
    );
    assert_eq!(extras["storeys"], json!(1));
    assert_eq!(extras["name"], json!("unit cube"));
}

#[test]
fn semantics_become_materials() {
    let (nodes, _) = read_fixture("cube_solid.city.json");
    let m = &nodes[0].mesh;
    let mut names = m.materials.clone();
    names.sort();
    assert_eq!(names, ["GroundSurface", "RoofSurface", "WallSurface"]);
    let areas = area_by_material(m);
    assert!((areas["WallSurface"] - 4.0).abs() < 1e-9);
    assert!((areas["GroundSurface"] - 1.0).abs() < 1e-9);
    assert!((areas["RoofSurface"] - 1.0).abs() < 1e-9);
    // The roof faces up (+y), the ground down.
    for t in 0..m.triangle_count() {
        let [a, b, c] = m.triangle(t);
        let n = (b - a).cross(c - a).normalize();
        match m.materials[m.surfaces[t].0 as usize].as_str() {
            "RoofSurface" => assert!(n.y > 0.99),
            "GroundSurface" => assert!(n.y < -0.99),
            _ => assert!(n.y.abs() < 1e-9),
        }
    }
}

#[test]
fn polygons_with_holes_version_1_without_transform() {
    let (nodes, stats) = read_fixture("holes_v1.city.json");
    assert_eq!(nodes.len(), 1);
    let node = &nodes[0];
    assert_eq!(node.name, "LandUse/square-1");
    let m = &node.mesh;
    // Two 4x4 squares with 2x2 holes: 2 * (16 - 4).
    assert!((m.area() - 24.0).abs() < 1e-9, "area {}", m.area());
    // A square with a square hole: 8 corners, 8 triangles; twice.
    assert_eq!(m.triangle_count(), 16);
    // Every triangle faces up (the outer rings turn counter-clockwise seen from above),
    // whichever way the hole ring was given.
    for t in 0..m.triangle_count() {
        let [a, b, c] = m.triangle(t);
        assert!((b - a).cross(c - a).y > 0.0, "triangle {t} faces down");
    }
    // The collinear sliver and the two-point ring.
    assert_eq!(stats.skipped_rings, 2);
    assert_eq!(stats.objects, 1);
    assert_eq!(stats.nodes, 1);
    assert_eq!(m.materials, ["LandUse"], "no semantics: the object type");
    let extras = node.extras.as_ref().unwrap();
    assert_eq!(extras["cityjson"]["lod"], json!("1"));
    // No transform: the minimum vertex, rounded down.
    assert_eq!(
        extras["cityjson"]["origin"],
        json!([85000.0, 447000.0, 2.0])
    );
    assert_eq!(extras["function"], json!("test"));
    let (lo, hi) = m.bounds().unwrap();
    assert!((lo - DVec3::new(0.0, 0.0, -4.0)).length() < 1e-9, "{lo}");
    assert!((hi - DVec3::new(14.0, 0.0, 0.0)).length() < 1e-9, "{hi}");
}

#[test]
fn geometry_instances_resolve_through_templates() {
    let (nodes, stats) = read_fixture("instances.city.json");
    assert_eq!(stats.skipped_instances, 0);
    let names: Vec<&str> = nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "SolitaryVegetationObject/tree-a",
            "SolitaryVegetationObject/tree-b",
            "SolitaryVegetationObject/tree-c"
        ],
        "file order"
    );
    for n in &nodes {
        check_closed_manifold(&n.mesh).unwrap();
        check_oriented_outward(&n.mesh).unwrap();
        let v = n.mesh.signed_volume();
        assert!((v - 1.0 / 6.0).abs() < 1e-9, "{}: volume {v}", n.name);
        assert_eq!(n.extras.as_ref().unwrap()["cityjson"]["lod"], json!("2"));
    }
    // Reference points (0,0,0), (10,0,0), (0,10,0) m; template corners at unit distance.
    let b = |k: usize| nodes[k].mesh.bounds().unwrap();
    let close = |a: DVec3, e: DVec3| (a - e).length() < 1e-9;
    // tree-a: identity at the origin: east 0..1, up 0..1, north 0..1 (z = -north).
    assert!(close(b(0).0, DVec3::new(0.0, 0.0, -1.0)) && close(b(0).1, DVec3::new(1.0, 1.0, 0.0)));
    // tree-b: rotated 90° about up (x -> north, y -> -east), at east 10.
    assert!(close(b(1).0, DVec3::new(9.0, 0.0, -1.0)) && close(b(1).1, DVec3::new(10.0, 1.0, 0.0)));
    // tree-c: mirrored in east, at north 10.
    assert!(
        close(b(2).0, DVec3::new(-1.0, 0.0, -11.0)) && close(b(2).1, DVec3::new(0.0, 1.0, -10.0))
    );
}

#[test]
fn instances_without_templates_are_skipped_and_counted() {
    let doc = json!({
        "type": "CityJSON", "version": "2.0",
        "transform": {"scale": [1.0, 1.0, 1.0], "translate": [0.0, 0.0, 0.0]},
        "CityObjects": {
            "t": {"type": "SolitaryVegetationObject", "geometry": [
                {"type": "GeometryInstance", "template": 0, "boundaries": [0],
                 "transformationMatrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]},
            "g": {"type": "GenericCityObject", "geometry": [
                {"type": "MultiSurface", "lod": "1", "boundaries": [[[0, 1, 2]]]}]}
        },
        "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
    })
    .to_string();
    let (nodes, stats) = read_cityjson(doc.as_bytes()).unwrap();
    assert_eq!(stats.skipped_instances, 1);
    assert_eq!(nodes.len(), 1);
    assert_eq!(nodes[0].name, "GenericCityObject/g");
}

#[test]
fn multisolid_and_composite_surface_nesting() {
    // Two cubes side by side as a MultiSolid, and the same two as a CompositeSolid.
    let mut v = Vec::new();
    for x in 0..3 {
        for y in 0..2 {
            for z in 0..2 {
                v.push(json!([x, y, z]));
            }
        }
    }
    let id = |x: u64, y: u64, z: u64| x * 4 + y * 2 + z;
    let cube = |x0: u64| {
        let c = |dx: u64, dy: u64, dz: u64| id(x0 + dx, dy, dz);
        json!([[
            [[c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)]],
            [[c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)]],
            [[c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)]],
            [[c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)]],
            [[c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)]],
            [[c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)]]
        ]])
    };
    for kind in ["MultiSolid", "CompositeSolid"] {
        let g = json!([{"type": kind, "lod": "1", "boundaries": [cube(0), cube(1)]}]);
        let doc = doc_with(&g, &Value::Array(v.clone()));
        let nodes = load_bytes(doc.as_bytes(), Format::CityJson, "t").unwrap();
        let m = &nodes[0].mesh;
        assert_eq!(m.triangle_count(), 24, "{kind}");
        assert!((m.signed_volume() - 2.0).abs() < 1e-9, "{kind}");
        check_oriented_outward(m).unwrap();
    }
    // The first cube's faces as a CompositeSurface: one level less.
    let faces = cube(0)[0].clone();
    let g = json!([{"type": "CompositeSurface", "lod": "2", "boundaries": faces}]);
    let nodes = load_bytes(
        doc_with(&g, &Value::Array(v)).as_bytes(),
        Format::CityJson,
        "t",
    )
    .unwrap();
    assert!((nodes[0].mesh.signed_volume() - 1.0).abs() < 1e-9);
}

#[test]
fn degenerate_rings_are_skipped_never_a_panic() {
    let g = json!([{"type": "MultiSurface", "lod": "1", "boundaries": [
        [[0, 1, 2, 3]],       // kept
        [[0, 0, 0]],          // one distinct point
        [[0, 1]],             // two points
        [[]],                 // empty ring
        [],                   // empty surface
        [[0, 1, 1, 0]],       // back and forth: no area
        [[0, 1, 2, 3], [0, 0, 0]],  // a degenerate hole
    ]}]);
    let doc = doc_with(&g, &square_vertices());
    let (nodes, stats) = read_cityjson(doc.as_bytes()).unwrap();
    assert_eq!(nodes[0].mesh.triangle_count(), 4);
    assert!((nodes[0].mesh.area() - 2.0).abs() < 1e-12);
    assert_eq!(stats.skipped_rings, 6);
    // Only degenerate geometry: no node, so no meshes.
    let g = json!([{"type": "MultiSurface", "lod": "1", "boundaries": [[[0, 1, 0]]]}]);
    assert!(matches!(
        cityjson_err(&doc_with(&g, &square_vertices())),
        IoError::NoMeshes { .. }
    ));
}

#[test]
fn self_touching_rings_are_split_at_the_pinch() {
    // Two unit squares joined at the corner (1, 1), as one ring visiting it twice.
    let v = json!([
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [2, 1, 0],
        [2, 2, 0],
        [1, 2, 0],
        [0, 1, 0]
    ]);
    let g =
        json!([{"type": "MultiSurface", "lod": "1", "boundaries": [[[0, 1, 2, 3, 4, 5, 2, 6]]]}]);
    let (nodes, stats) = read_cityjson(doc_with(&g, &v).as_bytes()).unwrap();
    assert_eq!(stats.triangulation_fallbacks, 0);
    let m = &nodes[0].mesh;
    assert!((m.area() - 2.0).abs() < 1e-12, "{}", m.area());
    assert_eq!(m.triangle_count(), 4);
    assert_eq!(m.positions.len(), 7);
    for t in 0..m.triangle_count() {
        let [a, b, c] = m.triangle(t);
        assert!((b - a).cross(c - a).y > 0.0);
    }
    // A long ring going round the same square again and again is skipped quickly, not
    // ear-clipped in cubic time.
    let ring: Vec<u64> = (0..6000).map(|k| [0, 1, 2, 6][k % 4]).collect();
    let g = json!([{"type": "MultiSurface", "lod": "1", "boundaries": [[ring], [[0, 1, 2]]]}]);
    let start = std::time::Instant::now();
    let (nodes, stats) = read_cityjson(doc_with(&g, &v).as_bytes()).unwrap();
    assert!(start.elapsed().as_secs_f64() < 5.0);
    assert_eq!(stats.skipped_rings, 1);
    assert_eq!(nodes[0].mesh.triangle_count(), 1);
}

#[test]
fn highest_lod_wins_ties_take_the_first() {
    let tri = |a: u64, b: u64, c: u64| json!([[[a, b, c]]]);
    let g = json!([
        {"type": "MultiSurface", "lod": "1.2", "boundaries": tri(0, 1, 2)},
        {"type": "MultiSurface", "lod": "2.2", "boundaries": [[[0, 1, 2, 3]]]},
        {"type": "MultiSurface", "lod": "2.2", "boundaries": tri(0, 2, 3)},
        {"type": "MultiLineString", "lod": "3", "boundaries": [[0, 1]]},
    ]);
    let nodes = load_bytes(
        doc_with(&g, &square_vertices()).as_bytes(),
        Format::CityJson,
        "t",
    )
    .unwrap();
    assert_eq!(nodes[0].mesh.triangle_count(), 2);
    assert_eq!(
        nodes[0].extras.as_ref().unwrap()["cityjson"]["lod"],
        json!("2.2")
    );
}

// ---------------------------------------------------------------------------------------
// Malformed input: typed errors

#[test]
fn not_json() {
    for bad in [
        "",
        "{",
        "CityJSON",
        "{\"type\": \"CityJSON\",}",
        "\u{feff}nope",
    ] {
        assert!(
            matches!(cityjson_err(bad), IoError::NotJson { .. }),
            "{bad:?}"
        );
    }
}

#[test]
fn not_cityjson() {
    assert!(matches!(
        cityjson_err("[1, 2, 3]"),
        IoError::NotCityJson { found: None }
    ));
    assert!(matches!(
        cityjson_err(r#"{"CityObjects": {}, "vertices": []}"#),
        IoError::NotCityJson { found: None }
    ));
    match cityjson_err(r#"{"type": "FeatureCollection", "features": []}"#) {
        IoError::NotCityJson { found: Some(t) } => assert_eq!(t, "FeatureCollection"),
        e => panic!("{e}"),
    }
    let e = cityjson_err(r#"{"type": "CityJSONFeature", "CityObjects": {}, "vertices": []}"#);
    assert!(matches!(e, IoError::NotCityJson { .. }));
    assert!(e.to_string().contains("CityJSONFeature"), "{e}");
}

#[test]
fn vertex_index_out_of_range() {
    let g = json!([{"type": "MultiSurface", "lod": "1", "boundaries": [[[0, 1, 9]]]}]);
    match cityjson_err(&doc_with(&g, &square_vertices())) {
        IoError::VertexIndexOutOfRange {
            object,
            index,
            count,
        } => {
            assert_eq!(object, "Building/o");
            assert_eq!((index, count), (9, 4));
        }
        e => panic!("{e}"),
    }
}

#[test]
fn malformed_boundaries() {
    let cases = [
        // Too shallow for a MultiSurface (a ring, not a list of surfaces).
        json!({"type": "MultiSurface", "lod": "1", "boundaries": [0, 1, 2]}),
        json!({"type": "MultiSurface", "lod": "1", "boundaries": [[0, 1, 2]]}),
        // Too deep: a Solid's nesting given to a MultiSurface.
        json!({"type": "MultiSurface", "lod": "1", "boundaries": [[[[0, 1, 2]]]]}),
        // A MultiSurface's nesting given to a Solid.
        json!({"type": "Solid", "lod": "1", "boundaries": [[[0, 1, 2]]]}),
        // Not integers.
        json!({"type": "MultiSurface", "lod": "1", "boundaries": [[[0, 1.5, 2]]]}),
        json!({"type": "MultiSurface", "lod": "1", "boundaries": [[[0, -1, 2]]]}),
        json!({"type": "MultiSurface", "lod": "1", "boundaries": [[["0", 1, 2]]]}),
        json!({"type": "MultiSurface", "lod": "1", "boundaries": [[[0, null, 2]]]}),
        json!({"type": "MultiSurface", "lod": "1", "boundaries": "none"}),
        json!({"type": "MultiSurface", "lod": "1"}),
    ];
    for g in cases {
        let doc = doc_with(&json!([g]), &square_vertices());
        match cityjson_err(&doc) {
            IoError::MalformedBoundaries { object, message } => {
                assert_eq!(object, "Building/o");
                assert!(!message.is_empty());
            }
            e => panic!("{g}: {e}"),
        }
    }
}

#[test]
fn bad_transform() {
    let base = |t: Value| {
        json!({"type": "CityJSON", "version": "2.0", "transform": t,
               "CityObjects": {}, "vertices": []})
        .to_string()
    };
    for t in [
        json!({"scale": [0.0, 1.0, 1.0], "translate": [0.0, 0.0, 0.0]}),
        json!({"scale": [1.0, 1.0], "translate": [0.0, 0.0, 0.0]}),
        json!({"scale": [1.0, 1.0, 1.0]}),
        json!({"scale": [1.0, "a", 1.0], "translate": [0.0, 0.0, 0.0]}),
        json!({"scale": [1.0, 1.0, 1.0], "translate": [0.0, null, 0.0]}),
        json!([1.0, 1.0, 1.0]),
    ] {
        assert!(
            matches!(cityjson_err(&base(t.clone())), IoError::BadTransform { .. }),
            "{t}"
        );
    }
}

#[test]
fn other_invalid_documents() {
    let docs = [
        r#"{"type": "CityJSON", "vertices": []}"#.to_string(),
        r#"{"type": "CityJSON", "CityObjects": [], "vertices": []}"#.to_string(),
        r#"{"type": "CityJSON", "CityObjects": {}}"#.to_string(),
        r#"{"type": "CityJSON", "CityObjects": {}, "vertices": [[0, 0]]}"#.to_string(),
        r#"{"type": "CityJSON", "CityObjects": {"a": 3}, "vertices": []}"#.to_string(),
        r#"{"type": "CityJSON", "CityObjects": {"a": {"geometry": []}}, "vertices": []}"#
            .to_string(),
        doc_with(
            &json!([{"type": "Polyhedron", "boundaries": []}]),
            &square_vertices(),
        ),
        // An instance of a template that does not exist.
        json!({"type": "CityJSON", "CityObjects": {"t": {"type": "Tree", "geometry": [
            {"type": "GeometryInstance", "template": 3, "boundaries": [0],
             "transformationMatrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]}},
            "geometry-templates": {"templates": [], "vertices-templates": []},
            "vertices": [[0, 0, 0]]})
        .to_string(),
    ];
    for doc in &docs {
        assert!(
            matches!(cityjson_err(doc), IoError::InvalidCityJson { .. }),
            "{doc}"
        );
    }
}

#[test]
fn mutated_fixtures_never_panic() {
    // Every single-byte truncation and a few byte substitutions of the fixtures: errors
    // or validated meshes, never a panic.
    for name in [
        "cube_solid.city.json",
        "holes_v1.city.json",
        "instances.city.json",
    ] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        for cut in 0..bytes.len() {
            if let Ok(nodes) = load_bytes(&bytes[..cut], Format::CityJson, "t") {
                for n in nodes {
                    n.mesh.validate().unwrap();
                }
            }
        }
        for (k, sub) in [b'9', b'[', b']', b'-', b'0', b'e'].iter().enumerate() {
            for at in (k..bytes.len()).step_by(7) {
                let mut b = bytes.clone();
                b[at] = *sub;
                if let Ok(nodes) = load_bytes(&b, Format::CityJson, "t") {
                    for n in nodes {
                        n.mesh.validate().unwrap();
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Shared real data

fn shared(name: &str) -> Option<PathBuf> {
    let Some(dir) = data_dir() else {
        eprintln!(
            "skipping: shared data not found (set SHARDFALL_DATA or place shared/ beside the clone)"
        );
        return None;
    };
    let path = dir.join(name);
    if !path.exists() {
        eprintln!("skipping: {} not found", path.display());
        return None;
    }
    Some(path)
}

#[test]
fn real_city_models_load_and_validate() {
    for name in ["city/delft.city.json", "city/rotterdam_subset.city.json"] {
        let Some(path) = shared(name) else {
            return;
        };
        let start = std::time::Instant::now();
        let nodes = io::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let (_, stats) = read_cityjson(&std::fs::read(&path).unwrap()).unwrap();
        let tris: usize = nodes.iter().map(|n| n.mesh.triangle_count()).sum();
        eprintln!(
            "{name}: {} nodes, {tris} triangles, {ms:.0} ms; {stats:?}",
            nodes.len()
        );
        for n in &nodes {
            n.mesh
                .validate()
                .unwrap_or_else(|e| panic!("{name} {}: {e}", n.name));
            let ex = &n.extras.as_ref().unwrap()["cityjson"];
            assert_eq!(
                n.name,
                format!(
                    "{}/{}",
                    ex["type"].as_str().unwrap(),
                    ex["id"].as_str().unwrap()
                )
            );
            let (lo, hi) = n.mesh.bounds().unwrap();
            assert!(lo.abs().max_element() < 1e4 && hi.abs().max_element() < 1e4);
        }
    }
}

#[test]
fn delft_matches_the_cjio_conversion() {
    let (Some(city), Some(glb)) = (
        shared("city/delft.city.json"),
        shared("city/delft_lod1_tile.glb"),
    ) else {
        return;
    };
    let ours = io::load(&city).unwrap();
    let theirs = io::load(&glb).unwrap();
    assert_eq!(ours.len(), theirs.len(), "one node per city object");
    let by_name: HashMap<&str, &LoadedNode> = theirs.iter().map(|n| (n.name.as_str(), n)).collect();
    let origin = &ours[0].extras.as_ref().unwrap()["cityjson"]["origin"];
    // cjio shifted by -(84616, 447422, -1): the translate rounded down, as ours.
    assert_eq!(origin, &json!([84616.0, 447422.0, -1.0]));

    let (mut tris_ours, mut tris_theirs) = (0usize, 0usize);
    let (mut area_ours, mut area_theirs) = (0.0f64, 0.0f64);
    let mut count_mismatch = 0usize;
    let mut worst_area: (f64, &str) = (0.0, "");
    let mut worst_bounds = 0.0f64;
    for n in &ours {
        let t = by_name
            .get(n.name.as_str())
            .unwrap_or_else(|| panic!("{} not in the glb", n.name));
        let (a, b) = (n.mesh.area(), t.mesh.area());
        tris_ours += n.mesh.triangle_count();
        tris_theirs += t.mesh.triangle_count();
        area_ours += a;
        area_theirs += b;
        if n.mesh.triangle_count() != t.mesh.triangle_count() {
            count_mismatch += 1;
        }
        let rel = (a - b).abs() / b.max(1e-9);
        if rel > worst_area.0 {
            worst_area = (rel, n.name.as_str());
        }
        let (lo, hi) = n.mesh.bounds().unwrap();
        let (tlo, thi) = t.mesh.bounds().unwrap();
        worst_bounds = worst_bounds
            .max((lo - tlo).abs().max_element())
            .max((hi - thi).abs().max_element());
    }
    eprintln!(
        "delft: {} nodes; triangles ours {tris_ours} / cjio {tris_theirs}, {count_mismatch} nodes differ in count; \
         area ours {area_ours:.3} / cjio {area_theirs:.3} m² (rel {:.2e}); worst node area rel {:.2e} ({}); \
         worst bounds difference {worst_bounds:.2e} m",
        ours.len(),
        (area_ours - area_theirs).abs() / area_theirs,
        worst_area.0,
        worst_area.1
    );
    // Same data, same origin and axes: bounds agree to the glb's f32 precision.
    assert!(worst_bounds < 1e-3, "bounds differ by {worst_bounds} m");
    assert!((area_ours - area_theirs).abs() / area_theirs < 1e-4);
    assert!(
        worst_area.0 < 1e-3,
        "{} area differs by {:.2e}",
        worst_area.1,
        worst_area.0
    );
    let dt = (tris_ours as f64 - tris_theirs as f64).abs() / tris_theirs as f64;
    assert!(dt < 0.01, "triangle counts differ by {:.2} %", dt * 100.0);
}
