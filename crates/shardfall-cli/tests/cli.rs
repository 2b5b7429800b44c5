//! The `shardfall` binary end to end: every subcommand's output is what it claims (valid
//! patterns, closed fragments filling the input's volume, reports with every field),
//! the same inputs give the same bytes, and bad input exits non-zero naming the problem.
//!
//! Index:
//! - `pattern_*`: `shardfall pattern` writes a file that loads and validates.
//! - `fracture_*`: a generated box, negative impact coordinates, the report, determinism.
//! - `bad_*`: missing file, NaN in an OBJ, malformed pattern JSON, zero and negative
//!   radius, zero cells, conflicting flags: exit code 2 and a message naming the problem.
//! - `inspect_*`: closedness and volume of meshes, the summary of a pattern.
//! - the demo and `simulate` are tested in `simulate.rs`.
//! - `real_*`: shared data (skipped with a message when absent).

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{assert_ok, shardfall, stderr, stdout};

use glam::DVec3;
use serde_json::Value;
use shardfall::mesh::io::{self, OutputNode};
use shardfall::mesh::primitives;
use shardfall::pattern::Pattern;
use shardfall_testkit::{
    check_closed_manifold, check_oriented_outward, digest, require_data, volume, TempDir,
};

/// Asserts a failure with exit code 2 whose stderr names every one of `words`.
#[track_caller]
fn assert_bad_input(out: &Output, words: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{err}");
    assert!(err.contains("error"), "no error line:\n{err}");
    for w in words {
        assert!(
            err.to_lowercase().contains(&w.to_lowercase()),
            "stderr does not name {w:?}:\n{err}"
        );
    }
}

/// The box `[-0.5, 0.5] × [0, 1] × [-0.5, 0.5]` as a glb in `dir`.
fn write_box(dir: &TempDir) -> PathBuf {
    let path = dir.path("box.glb");
    let mesh = primitives::box_at(DVec3::new(-0.5, 0.0, -0.5), DVec3::new(0.5, 1.0, 0.5));
    io::write_glb(
        &path,
        &[OutputNode {
            name: "box".into(),
            mesh,
            extras: Value::Null,
            attributes: Default::default(),
        }],
    )
    .unwrap();
    path
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Fractures `input` with a generated concrete pattern and checks the output file and
/// report against each other and against the invariants; returns the report.
fn fracture_and_check(dir: &TempDir, input: &Path, cells: &str, at: &str, radius: &str) -> Value {
    fracture_and_check_with(dir, input, cells, at, radius, &[])
}

/// [`fracture_and_check`] with more flags.
fn fracture_and_check_with(
    dir: &TempDir,
    input: &Path,
    cells: &str,
    at: &str,
    radius: &str,
    extra: &[&str],
) -> Value {
    let (glb, report) = (dir.str("out.glb"), dir.str("report.json"));
    let mut args = vec![
        "fracture",
        input.to_str().unwrap(),
        "--material",
        "concrete",
        "--cells",
        cells,
        "--at",
        at,
        "--radius",
        radius,
        "--seed",
        "3",
        "--out",
        &glb,
        "--report",
        &report,
    ];
    args.extend_from_slice(extra);
    let out = shardfall(&args);
    assert_ok(&out);
    assert!(
        stdout(&out).contains("fragments"),
        "no summary: {}",
        stdout(&out)
    );
    let doc = read_json(Path::new(&report));
    for key in [
        "placement",
        "fragments",
        "bonds",
        "input",
        "volume_error",
        "objects",
        "untouched",
        "timings_ms",
    ] {
        assert!(doc.get(key).is_some(), "report lacks {key}: {doc}");
    }
    for key in ["scale", "rotation", "translation"] {
        assert!(doc["placement"].get(key).is_some(), "placement lacks {key}");
    }
    assert_eq!(doc["placement"]["rotation"].as_array().unwrap().len(), 4);
    for key in ["fracture", "load", "write"] {
        assert!(doc["timings_ms"][key].is_number(), "timings lack {key}");
    }
    let error = doc["volume_error"].as_f64().unwrap();
    assert!(error < 1e-6, "volume error {error}");

    let fragments = doc["fragments"].as_array().unwrap();
    assert!(!fragments.is_empty());
    for f in fragments {
        for key in [
            "cell",
            "triangles",
            "volume",
            "closed",
            "centroid",
            "mass",
            "bounds",
            "inertia",
        ] {
            assert!(f.get(key).is_some(), "fragment lacks {key}: {f}");
        }
        assert_eq!(f["closed"], true, "{f}");
        assert_eq!(f["inertia"].as_array().unwrap().len(), 3);
    }
    for b in doc["bonds"].as_array().unwrap() {
        assert!(b["a"].as_u64().unwrap() < b["b"].as_u64().unwrap());
        assert!(b["area"].as_f64().unwrap() > 0.0);
    }

    // The glb: one closed node per fragment, extras matching the report.
    let nodes = io::load(Path::new(&glb)).unwrap();
    assert_eq!(nodes.len(), fragments.len());
    for (k, (node, f)) in nodes.iter().zip(fragments).enumerate() {
        // One object here: fragments numbered from 0 under its node name.
        let source = f["source"].as_str().expect("source");
        assert_eq!(node.name, format!("{source}/fragment_{k}"));
        let extras = &node.extras.as_ref().expect("extras")["shardfall"];
        assert_eq!(extras["cell"], f["cell"]);
        assert_eq!(extras["source"], f["source"]);
        assert_eq!(extras["volume"], f["volume"]);
        assert_eq!(extras["terrain"], "building");
        assert!(
            extras["released"].is_null(),
            "fragments written by fracture rest in place"
        );
        check_closed_manifold(&node.mesh).unwrap_or_else(|e| panic!("{}: {e}", node.name));
        check_oriented_outward(&node.mesh).unwrap_or_else(|e| panic!("{}: {e}", node.name));
        // Positions went through f32 (relative to the node centre).
        let v = f["volume"].as_f64().unwrap();
        assert!(
            (volume(&node.mesh) - v).abs() <= 1e-4 * v.abs().max(1e-9),
            "{}",
            node.name
        );
    }
    doc
}

#[test]
fn pattern_writes_a_valid_file() {
    let dir = TempDir::new("cli-pattern");
    for (material, cells) in [("concrete", "24"), ("wood", "8")] {
        let file = dir.str(&format!("{material}.json"));
        let out = shardfall(&[
            "pattern",
            "--material",
            material,
            "--cells",
            cells,
            "--seed",
            "5",
            "--out",
            &file,
        ]);
        assert_ok(&out);
        let pattern = Pattern::load(&file).unwrap();
        pattern.validate().unwrap();
        assert_eq!(pattern.material.name(), material);
        assert_eq!(pattern.seed, 5);
    }
    let centered = dir.str("centered.json");
    let out = shardfall(&[
        "pattern",
        "--material",
        "concrete",
        "--cells",
        "16",
        "--packing",
        "centered",
        "--out",
        &centered,
    ]);
    assert_ok(&out);
    assert_eq!(Pattern::load(&centered).unwrap().len(), 16);
}

#[test]
fn fracture_a_box_with_negative_coordinates() {
    let dir = TempDir::new("cli-box");
    let input = write_box(&dir);
    let doc = fracture_and_check(&dir, &input, "16", "-0.1,0.2,-0.3", "0.8");
    assert!((doc["input"]["volume"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(doc["input"]["triangles"], 12);
    assert_eq!(
        doc["placement"]["translation"],
        serde_json::json!([-0.1, 0.2, -0.3])
    );
    assert_eq!(doc["placement"]["scale"], 0.8);
}

/// Two crossing boxes in one node: cut as they are by default (the overlap counts
/// twice), their union with `--unite-closed` (the report says so).
#[test]
fn unite_closed_unites_crossing_parts() {
    let dir = TempDir::new("cli-unite");
    let path = dir.path("crossing.glb");
    let mut mesh = primitives::box_at(DVec3::ZERO, DVec3::splat(2.0));
    mesh.append(&primitives::box_at(
        DVec3::new(1.0, 0.7, 0.4),
        DVec3::new(3.0, 2.9, 2.6),
    ));
    io::write_glb(
        &path,
        &[OutputNode {
            name: "crossing".into(),
            mesh,
            extras: Value::Null,
            attributes: Default::default(),
        }],
    )
    .unwrap();
    let total = |extra: &[&str]| {
        let doc = fracture_and_check_with(&dir, &path, "16", "1.5,1.5,1.5", "1.5", extra);
        let v: f64 = doc["fragments"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["volume"].as_f64().unwrap())
            .sum();
        (v, doc["objects"][0]["report"]["union"].clone())
    };
    let (plain, none) = total(&[]);
    // The glb holds f32 positions: 0.7, 2.9 and the like are off by ~1e-8.
    assert!((plain - (8.0 + 9.68)).abs() < 1e-5, "{plain}");
    assert!(none.is_null());
    let (united, union) = total(&["--unite-closed"]);
    assert!((united - 15.6).abs() < 1e-5, "{united}");
    assert_eq!(union["components"], 2);
}

/// A sphere missing its top fifth: the hole's patch is fitted to the winding number
/// by default (interior vertices, less volume than the flat lid), kept flat with
/// `--no-fit-holes`; both fracture into checked fragments.
#[test]
fn curved_holes_are_fitted_unless_asked_not_to() {
    let dir = TempDir::new("cli-fit");
    let sphere = primitives::icosphere(4, 1.0);
    let keep: Vec<usize> = (0..sphere.triangle_count())
        .filter(|&t| sphere.triangle(t).iter().all(|p| p.y < 0.6))
        .collect();
    let mut open = sphere.clone();
    open.indices = keep.iter().map(|&t| sphere.indices[t]).collect();
    open.surfaces = keep.iter().map(|&t| sphere.surfaces[t]).collect();
    open.compact();
    let path = write_nodes(&dir, "open_sphere.glb", vec![("open", open, Value::Null)]);
    let run = |extra: &[&str]| {
        let doc = fracture_and_check_with(&dir, &path, "16", "0,0,0", "1.2", extra);
        let v: f64 = doc["fragments"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["volume"].as_f64().unwrap())
            .sum();
        (v, doc["objects"][0]["report"]["repair"].clone())
    };
    let (fitted, repair) = run(&[]);
    let (flat, flat_repair) = run(&["--no-fit-holes"]);
    assert!(
        repair["fill_vertices_fitted"].as_u64().unwrap() > 0,
        "{repair}"
    );
    assert_eq!(flat_repair["fill_vertices"], 0, "{flat_repair}");
    // The ½ level sags below the lid into the sphere.
    assert!(fitted < flat - 1e-3 * flat, "fitted {fitted}, flat {flat}");
}

#[test]
fn fracture_with_a_pattern_file_and_density() {
    let dir = TempDir::new("cli-patternfile");
    let input = write_box(&dir);
    let pattern = dir.str("p.json");
    assert_ok(&shardfall(&[
        "pattern",
        "--material",
        "wood",
        "--cells",
        "6",
        "--seed",
        "2",
        "--out",
        &pattern,
    ]));
    let report = dir.str("r.json");
    let out = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--pattern",
        &pattern,
        "--at",
        "0,0.5,0",
        "--radius",
        "0.6",
        "--density",
        "2400",
        "--out",
        &dir.str("o.glb"),
        "--report",
        &report,
    ]);
    assert_ok(&out);
    let doc = read_json(Path::new(&report));
    assert!(doc["volume_error"].as_f64().unwrap() < 1e-6);
    let total_mass: f64 = doc["fragments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["mass"].as_f64().unwrap())
        .sum();
    assert!((total_mass - 2400.0).abs() < 1e-6 * 2400.0, "{total_mass}");
}

/// Removes every `timings_ms` object (the only part of a report that varies by run).
fn strip_timings(v: &mut Value) {
    match v {
        Value::Object(map) => {
            map.remove("timings_ms");
            map.values_mut().for_each(strip_timings);
        }
        Value::Array(items) => items.iter_mut().for_each(strip_timings),
        _ => {}
    }
}

#[test]
fn fracture_is_deterministic() {
    let dir = TempDir::new("cli-determinism");
    let input = write_box(&dir);
    let run = |k: u32, threads: &str| {
        let (glb, report) = (
            dir.str(&format!("o{k}.glb")),
            dir.str(&format!("r{k}.json")),
        );
        let out = shardfall(&[
            "fracture",
            "--threads",
            threads,
            input.to_str().unwrap(),
            "--material",
            "concrete",
            "--cells",
            "32",
            "--at",
            "0.2,0.4,-0.1",
            "--radius",
            "0.7",
            "--seed",
            "11",
            "--out",
            &glb,
            "--report",
            &report,
        ]);
        assert_ok(&out);
        let mut doc = read_json(Path::new(&report));
        strip_timings(&mut doc);
        (digest(&std::fs::read(glb).unwrap()), doc)
    };
    let (glb_a, report_a) = run(0, "0");
    let (glb_b, report_b) = run(1, "0");
    assert_eq!(glb_a, glb_b, "glb bytes differ between identical runs");
    assert_eq!(
        report_a, report_b,
        "reports differ (beyond timings) between identical runs"
    );
    // This thread only, and three threads: the same bytes.
    for (k, threads) in [(2, "1"), (3, "3")] {
        let (glb, report) = run(k, threads);
        assert_eq!(glb, glb_a, "--threads {threads} changed the glb");
        assert_eq!(report, report_a, "--threads {threads} changed the report");
    }
}

#[test]
fn bad_missing_input() {
    let dir = TempDir::new("cli-missing");
    let out = shardfall(&[
        "fracture",
        &dir.str("nope.ply"),
        "--material",
        "concrete",
        "--cells",
        "8",
        "--at",
        "0,0,0",
        "--radius",
        "1",
        "--out",
        &dir.str("o.glb"),
    ]);
    assert_bad_input(&out, &["nope.ply"]);
    assert!(!dir.path("o.glb").exists());
}

#[test]
fn bad_nan_in_obj() {
    let dir = TempDir::new("cli-nan");
    let obj = dir.path("nan.obj");
    std::fs::write(
        &obj,
        "v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let out = shardfall(&[
        "fracture",
        obj.to_str().unwrap(),
        "--material",
        "concrete",
        "--cells",
        "8",
        "--at",
        "0,0,0",
        "--radius",
        "1",
        "--out",
        &dir.str("o.glb"),
    ]);
    assert_bad_input(&out, &["nan.obj", "non-finite"]);
    assert_bad_input(
        &shardfall(&["inspect", obj.to_str().unwrap()]),
        &["non-finite"],
    );
}

#[test]
fn bad_pattern_json() {
    let dir = TempDir::new("cli-badjson");
    let input = write_box(&dir);
    let pattern = dir.path("broken.json");
    std::fs::write(&pattern, "{\"format\": \"shardfall-pattern\", \"cells\": [").unwrap();
    let out = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--pattern",
        pattern.to_str().unwrap(),
        "--at",
        "0,0,0",
        "--radius",
        "1",
        "--out",
        &dir.str("o.glb"),
    ]);
    assert_bad_input(&out, &["broken.json", "json"]);
    assert_bad_input(
        &shardfall(&["inspect", pattern.to_str().unwrap()]),
        &["broken.json"],
    );
}

#[test]
fn bad_numbers_on_the_command_line() {
    let dir = TempDir::new("cli-badnumbers");
    let input = write_box(&dir);
    let glb = dir.str("o.glb");
    let base = |radius: &str, cells: &str| {
        shardfall(&[
            "fracture",
            input.to_str().unwrap(),
            "--material",
            "concrete",
            "--cells",
            cells,
            "--at",
            "0,0,0",
            "--radius",
            radius,
            "--out",
            &glb,
        ])
    };
    assert_bad_input(&base("0", "8"), &["radius", "positive"]);
    assert_bad_input(&base("-1", "8"), &["radius", "positive"]);
    assert_bad_input(&base("nan", "8"), &["radius"]);
    assert_bad_input(&base("1", "0"), &["cells"]);
    let pattern_zero = shardfall(&[
        "pattern",
        "--material",
        "concrete",
        "--cells",
        "0",
        "--out",
        &dir.str("p.json"),
    ]);
    assert_bad_input(&pattern_zero, &["cells"]);
    let bad_at = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--material",
        "concrete",
        "--cells",
        "8",
        "--at",
        "1,2",
        "--radius",
        "1",
        "--out",
        &glb,
    ]);
    assert_bad_input(&bad_at, &["--at", "X,Y,Z"]);
    let both = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--pattern",
        "p.json",
        "--material",
        "wood",
        "--cells",
        "4",
        "--at",
        "0,0,0",
        "--radius",
        "1",
        "--out",
        &glb,
    ]);
    assert_bad_input(&both, &["--pattern"]);
    assert!(!dir.path("o.glb").exists());
}

#[test]
fn inspect_a_mesh_and_a_pattern() {
    let dir = TempDir::new("cli-inspect");
    let input = write_box(&dir);
    let out = shardfall(&["inspect", input.to_str().unwrap()]);
    assert_ok(&out);
    let text = stdout(&out);
    assert!(text.contains("closed:    yes"), "{text}");
    assert!(text.contains("volume:    1"), "{text}");
    assert!(text.contains("triangles: 12"), "{text}");

    let out = shardfall(&["inspect", "--json", input.to_str().unwrap()]);
    assert_ok(&out);
    let doc: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(doc["nodes"][0]["closed"], true);
    assert!((doc["nodes"][0]["volume"].as_f64().unwrap() - 1.0).abs() < 1e-9);

    // An open mesh: closed no, with the boundary edges counted.
    let mut open = primitives::cuboid(DVec3::splat(0.5));
    open.indices.pop();
    open.surfaces.pop();
    let open_path = dir.path("open.glb");
    io::write_glb(
        &open_path,
        &[OutputNode {
            name: "open".into(),
            mesh: open,
            extras: Value::Null,
            attributes: Default::default(),
        }],
    )
    .unwrap();
    let out = shardfall(&["inspect", open_path.to_str().unwrap()]);
    assert_ok(&out);
    assert!(
        stdout(&out).contains("closed:    no (3 boundary"),
        "{}",
        stdout(&out)
    );

    let pattern = dir.str("p.json");
    assert_ok(&shardfall(&[
        "pattern",
        "--material",
        "concrete",
        "--cells",
        "12",
        "--out",
        &pattern,
    ]));
    let out = shardfall(&["inspect", "--json", &pattern]);
    assert_ok(&out);
    let doc: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(doc["material"], "concrete");
    assert_eq!(doc["cells"], 12);
    assert_eq!(doc["valid"], true);
    assert!(doc["bounded_cells"].as_u64().unwrap() <= 12);
}

#[test]
fn real_building_with_64_cells() {
    let Some(building) = require_data("meshes/building.ply") else {
        return;
    };
    let mesh = io::load_merged(&building).unwrap();
    let (lo, hi) = mesh.bounds().unwrap();
    let centre = (lo + hi) * 0.5;
    let radius = 0.5 * (hi - lo).length() * 0.5;
    let dir = TempDir::new("cli-building");
    let at = format!("{},{},{}", centre.x, centre.y, centre.z);
    let doc = fracture_and_check(&dir, &building, "64", &at, &radius.to_string());
    assert!(doc["fragments"].as_array().unwrap().len() > 1);
}

/// Writes `nodes` (name, mesh) as one glb in `dir`.
fn write_nodes(
    dir: &TempDir,
    file: &str,
    nodes: Vec<(&str, shardfall::mesh::Mesh, Value)>,
) -> PathBuf {
    let path = dir.path(file);
    let nodes: Vec<OutputNode> = nodes
        .into_iter()
        .map(|(name, mesh, extras)| OutputNode {
            name: name.into(),
            mesh,
            extras,
            attributes: Default::default(),
        })
        .collect();
    io::write_glb(&path, &nodes).unwrap();
    path
}

/// A box without its floor (open at the bottom, like a city-model building).
fn open_box(lo: DVec3, hi: DVec3) -> shardfall::mesh::Mesh {
    let mut b = primitives::box_at(lo, hi);
    let keep: Vec<usize> = (0..b.triangle_count())
        .filter(|&t| !b.triangle(t).iter().all(|p| p.y == lo.y))
        .collect();
    b.indices = keep.iter().map(|&t| b.indices[t]).collect();
    b.surfaces = keep.iter().map(|&t| b.surfaces[t]).collect();
    b
}

#[test]
fn fracture_each_node_in_the_blast_as_its_own_object() {
    let dir = TempDir::new("cli-nodes");
    let input = write_nodes(
        &dir,
        "street.glb",
        vec![
            (
                "house_a",
                open_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 4.0)),
                Value::Null,
            ),
            (
                "house_b",
                open_box(DVec3::new(5.0, 0.0, 0.0), DVec3::new(9.0, 3.0, 4.0)),
                serde_json::json!({"shardfall": {"mode": "shell", "thickness": 0.2}}),
            ),
            (
                "far_away",
                primitives::box_at(DVec3::splat(100.0), DVec3::splat(101.0)),
                Value::Null,
            ),
        ],
    );
    let (glb, report) = (dir.str("out.glb"), dir.str("report.json"));
    let out = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--material",
        "concrete",
        "--cells",
        "24",
        "--at",
        "4.5,1.5,2",
        "--radius",
        "3",
        "--out",
        &glb,
        "--report",
        &report,
    ]);
    assert_ok(&out);
    let doc = read_json(Path::new(&report));
    assert_eq!(doc["untouched"], serde_json::json!(["far_away"]));
    let objects = doc["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2);
    assert_eq!(objects[0]["report"]["mode"], "solid");
    assert_eq!(objects[1]["report"]["mode"], "shell");
    assert_eq!(objects[1]["report"]["thickness"], 0.2);
    // The open houses were repaired (their floor filled) before fracture.
    assert_eq!(objects[0]["report"]["repair"]["holes_filled"], 1);
    assert!(doc["volume_error"].as_f64().unwrap() < 1e-9);
    // Solid house: 48 m³; shell house: walls and roof 0.2 m thick, floor open.
    let volume_of = |name: &str| -> f64 {
        doc["fragments"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["source"] == name)
            .map(|f| f["volume"].as_f64().unwrap())
            .sum()
    };
    assert!((volume_of("house_a") - 48.0).abs() < 1e-9);
    let shell = volume_of("house_b");
    assert!(
        shell > 0.0 && shell < 48.0 - 3.6 * 2.8 * 3.6 + 1e-6,
        "{shell}"
    );

    let nodes = io::load(Path::new(&glb)).unwrap();
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for node in &nodes {
        if node.name == "far_away" {
            assert_eq!(node.mesh.triangle_count(), 12);
            // Written unchanged, with the origin block every output node carries.
            let extras = &node.extras.as_ref().unwrap()["shardfall"];
            assert_eq!(extras["source"], "far_away");
            assert!(extras["terrain"].is_null() && extras["released"].is_null());
            assert!((extras["volume"].as_f64().unwrap() - 1.0).abs() < 1e-9);
            continue;
        }
        let (source, rest) = node.name.split_once('/').expect("<node>/fragment_<k>");
        let k = *counts.get(source).unwrap_or(&0);
        assert_eq!(rest, format!("fragment_{k}"));
        counts.insert(source.to_string(), k + 1);
        let extras = &node.extras.as_ref().unwrap()["shardfall"];
        assert_eq!(extras["source"], source);
        check_closed_manifold(&node.mesh).unwrap_or_else(|e| panic!("{}: {e}", node.name));
        check_oriented_outward(&node.mesh).unwrap_or_else(|e| panic!("{}: {e}", node.name));
    }
    assert_eq!(counts.len(), 2);
}

/// An object far smaller than the blast's grid step (a micrometre speck under a 30 m
/// blast) is left whole, with a warning and `left_whole` in the report, while the others
/// are fractured; alone, it is a bad-input error naming the radius limit.
#[test]
fn speck_under_a_huge_blast_is_left_whole() {
    let dir = TempDir::new("cli-speck");
    let speck = primitives::box_at(DVec3::splat(0.25), DVec3::splat(0.25 + 1e-6));
    let input = write_nodes(
        &dir,
        "scene.glb",
        vec![
            (
                "block",
                primitives::box_at(DVec3::ZERO, DVec3::splat(4.0)),
                Value::Null,
            ),
            ("speck", speck.clone(), Value::Null),
        ],
    );
    let (glb, report) = (dir.str("out.glb"), dir.str("report.json"));
    let args = |input: &str, out: &str| {
        vec![
            "fracture".to_string(),
            input.to_string(),
            "--material".into(),
            "concrete".into(),
            "--cells".into(),
            "16".into(),
            "--at".into(),
            "2,2,2".into(),
            "--radius".into(),
            "30".into(),
            "--out".into(),
            out.to_string(),
        ]
    };
    let mut both = args(input.to_str().unwrap(), &glb);
    both.extend(["--report".to_string(), report.clone()]);
    let out = shardfall(&both.iter().map(String::as_str).collect::<Vec<_>>());
    assert_ok(&out);
    assert!(
        stderr(&out).contains("speck left whole") && stderr(&out).contains("use a radius below"),
        "{}",
        stderr(&out)
    );
    let doc = read_json(Path::new(&report));
    assert_eq!(doc["left_whole"], serde_json::json!(["speck"]));
    assert_eq!(doc["untouched"], serde_json::json!(["speck"]));
    assert!(doc["volume_error"].as_f64().unwrap() < 1e-9);
    let nodes = io::load(Path::new(&glb)).unwrap();
    assert!(nodes
        .iter()
        .any(|n| n.name == "speck" && n.mesh.triangle_count() == 12));
    assert!(nodes.iter().any(|n| n.name.starts_with("block/fragment_")));

    let alone = write_nodes(&dir, "speck.glb", vec![("speck", speck, Value::Null)]);
    let one = args(alone.to_str().unwrap(), &dir.str("speck_out.glb"));
    let out = shardfall(&one.iter().map(String::as_str).collect::<Vec<_>>());
    assert_bad_input(&out, &["speck", "blast radius", "use a radius below"]);
}

#[test]
fn bad_open_object_without_repair_names_the_node() {
    let dir = TempDir::new("cli-norepair");
    let input = write_nodes(
        &dir,
        "open.glb",
        vec![(
            "shed",
            open_box(DVec3::ZERO, DVec3::splat(2.0)),
            Value::Null,
        )],
    );
    let out = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--material",
        "concrete",
        "--cells",
        "8",
        "--at",
        "1,1,1",
        "--radius",
        "2",
        "--no-repair",
        "--out",
        &dir.str("out.glb"),
    ]);
    assert_bad_input(&out, &["shed", "not closed"]);
    // Bad per-node mode in extras.
    let input = write_nodes(
        &dir,
        "badmode.glb",
        vec![(
            "shed",
            primitives::box_at(DVec3::ZERO, DVec3::splat(2.0)),
            serde_json::json!({"shardfall": {"mode": "liquid"}}),
        )],
    );
    let out = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--material",
        "concrete",
        "--cells",
        "8",
        "--at",
        "1,1,1",
        "--radius",
        "2",
        "--out",
        &dir.str("out.glb"),
    ]);
    assert_bad_input(&out, &["shed", "liquid"]);
    let out = shardfall(&[
        "fracture",
        input.to_str().unwrap(),
        "--material",
        "concrete",
        "--cells",
        "8",
        "--at",
        "1,1,1",
        "--radius",
        "2",
        "--node-mode",
        "shed",
        "--out",
        &dir.str("out.glb"),
    ]);
    assert_bad_input(&out, &["NAME=solid|shell"]);
}
