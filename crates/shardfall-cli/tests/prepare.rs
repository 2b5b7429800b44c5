//! `shardfall prepare` end to end: the output glb has the input's node names, what the
//! report calls closed is closed, `--text` prints the summary, and bad input exits 2.

mod common;
use common::shardfall;

use serde_json::Value;
use shardfall::mesh::io;
use shardfall_testkit::{check_closed_manifold, require_data, volume, TempDir};

/// A unit cube without its top (two triangles), as OBJ, object `open_box`, plus a
/// closed tetrahedron `tetra`.
const OPEN_BOX: &str = "o open_box
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 4 3
f 1 3 2
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
o tetra
v 3 0 0
v 4 0 0
v 3 1 0
v 3 0 1
f 9 11 10
f 9 10 12
f 9 12 11
f 10 11 12
";

#[test]
fn prepare_fills_and_reports() {
    let dir = TempDir::new("prepare-fill");
    std::fs::write(dir.str("in.obj"), OPEN_BOX).unwrap();
    let out = shardfall(&[
        "prepare",
        &dir.str("in.obj"),
        "--out",
        &dir.str("out.glb"),
        "--report",
        &dir.str("report.json"),
        "--text",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("open_box") && stdout.contains("holes: 1 found, 1 filled"),
        "{stdout}"
    );
    let nodes = io::load(dir.str("out.glb").as_ref()).unwrap();
    let names: Vec<&str> = nodes.iter().map(|n| n.name.as_str()).collect();
    assert_eq!(names, ["open_box", "tetra"]);
    for n in &nodes {
        check_closed_manifold(&n.mesh).unwrap();
    }
    assert!((volume(&nodes[0].mesh) - 1.0).abs() < 1e-6);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.str("report.json")).unwrap()).unwrap();
    let r = &report["nodes"][0];
    assert_eq!(r["object"], "open_box");
    assert_eq!(r["holes_filled"], 1);
    assert_eq!(r["closed_after"], true);
    assert_eq!(report["nodes"][1]["unchanged"], true);
    assert_eq!(report["options"]["max_hole_edges"], 1000);
}

#[test]
fn prepare_options() {
    let dir = TempDir::new("prepare-opts");
    std::fs::write(dir.str("in.obj"), OPEN_BOX).unwrap();
    let out = shardfall(&[
        "prepare",
        &dir.str("in.obj"),
        "--out",
        &dir.str("out.glb"),
        "--report",
        &dir.str("r.json"),
        "--no-fill-holes",
        "--weld-tolerance",
        "0",
        "--max-hole-edges",
        "all",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.str("r.json")).unwrap()).unwrap();
    assert_eq!(report["nodes"][0]["closed_after"], false);
    assert_eq!(report["nodes"][0]["holes_left_open"]["not_requested"], 1);
    assert_eq!(report["options"]["max_hole_edges"], "all");
}

#[test]
fn prepare_bad_input_exits_2() {
    let dir = TempDir::new("prepare-bad");
    std::fs::write(dir.str("nan.obj"), "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n").unwrap();
    let out = shardfall(&["prepare", &dir.str("nan.obj"), "--out", &dir.str("o.glb")]);
    assert_eq!(out.status.code(), Some(2));
    // Everything welds away at an absurd tolerance: a typed repair error naming the node.
    std::fs::write(dir.str("in.obj"), OPEN_BOX).unwrap();
    let out = shardfall(&[
        "prepare",
        &dir.str("in.obj"),
        "--out",
        &dir.str("o.glb"),
        "--weld-tolerance",
        "100",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("open_box: no triangles left"), "{err}");
    let out = shardfall(&[
        "prepare",
        &dir.str("in.obj"),
        "--out",
        &dir.str("o.glb"),
        "--weld-tolerance",
        "-1",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn real_bunny_scan_closes() {
    let Some(path) = require_data("problem/stanford_bunny_scan_holes_69k.obj") else {
        return;
    };
    let dir = TempDir::new("prepare-bunny");
    let out = shardfall(&[
        "prepare",
        path.to_str().unwrap(),
        "--out",
        &dir.str("b.glb"),
        "--report",
        &dir.str("b.json"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.str("b.json")).unwrap()).unwrap();
    assert_eq!(report["nodes"][0]["closed_after"], true);
    let nodes = io::load(dir.str("b.glb").as_ref()).unwrap();
    check_closed_manifold(&nodes[0].mesh).unwrap();
}
