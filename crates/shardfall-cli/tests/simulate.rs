//! `shardfall simulate` and `shardfall demo` end to end:
//!
//! - pieces released by support fall (their height drops) and come to rest above the
//!   ground; no piece ends below the terrain (here through the CLI on the ballistic
//!   backend; `crates/shardfall-rapier/tests/scene.rs` checks every piece against the
//!   terrain on Rapier, every frame);
//! - expired pieces are gone from the world (the report) and from the animation (hidden
//!   at scale 0 from their expiry on; absent from the end state);
//! - the output holds the animation and every node keeps its `shardfall` extras;
//! - the same scenario gives the same bytes;
//! - `demo` runs from a clean clone and writes `scene.glb` and `report.json`;
//! - bad scenarios exit 2 with the problem named.

use shardfall_testkit::fixtures::ground_sheet;
use shardfall_testkit::TempDir;
use std::path::Path;
use std::process::Output;

mod common;
use common::{assert_ok, shardfall, stderr};

use glam::DVec3;
use serde_json::{json, Value};
use shardfall::mesh::io::{self, OutputNode};
use shardfall::mesh::{primitives, Mesh};

/// A scene file: a 3 × 20 × 3 m concrete tower on a ground sheet, tagged by extras.
fn scene_file(dir: &TempDir) -> String {
    let node = |name: &str, mesh: Mesh, terrain: &str| OutputNode {
        name: name.into(),
        mesh,
        extras: json!({ "shardfall": { "terrain": terrain } }),
        attributes: Default::default(),
    };
    let nodes = vec![
        node("ground", ground_sheet(160.0, 80), "ground"),
        node(
            "tower",
            primitives::box_at(DVec3::new(-1.5, 0.0, -1.5), DVec3::new(1.5, 20.0, 1.5)),
            "building",
        ),
    ];
    let path = dir.str("scene.glb");
    io::write_glb(Path::new(&path), &nodes).unwrap();
    path
}

fn scenario_file(dir: &TempDir) -> String {
    let path = dir.str("scenario.json");
    let s = json!({
        "seconds": 4, "fps": 60,
        "blasts": [{"time": 0.2, "at": [0, 10, 0], "radius": 3.5, "power": 1}],
        "lifecycle": {"enabled": true, "small_volume": 0.5, "ttl": 1.5, "max_large": 50},
        "seed": 3
    });
    std::fs::write(&path, s.to_string()).unwrap();
    path
}

/// `shardfall simulate SCENE --scenario SCENARIO --out OUT` and `extra` flags.
fn simulate(scene: &str, scenario: &str, out: &str, extra: &[&str]) -> Output {
    let mut args = vec!["simulate", scene, "--scenario", scenario, "--out", out];
    args.extend_from_slice(extra);
    shardfall(&args)
}

fn read_json(path: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn released_pieces_fall_and_rest_above_the_ground_and_expired_ones_are_gone() {
    let dir = TempDir::new("sim-tower");
    let (scene, scenario) = (scene_file(&dir), scenario_file(&dir));
    let (out, report) = (dir.str("out.glb"), dir.str("report.json"));
    let run = simulate(
        &scene,
        &scenario,
        &out,
        &["--report", &report, "--backend", "ballistic"],
    );
    assert_ok(&run);
    let doc = read_json(&report);
    assert_eq!(doc["frames"], 240);
    let blast = &doc["blasts"][0];
    assert_eq!(blast["fractured"], 1);
    assert!(
        blast["released_by_support"].as_u64().unwrap() > 0,
        "{blast}"
    );
    assert!(doc["expired"].as_u64().unwrap() > 0, "{doc}");
    for k in ["median", "p95", "max"] {
        assert!(doc["step_ms"][k].as_f64().unwrap() > 0.0);
    }

    // The animation: read with the gltf crate.
    let bytes = std::fs::read(&out).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    assert_eq!(gltf.animations().count(), 1);
    let doc_nodes: Vec<_> = gltf.nodes().collect();
    let mut support = 0;
    let mut hidden = 0;
    for n in &doc_nodes {
        let extras: Value = serde_json::from_str(n.extras().as_ref().unwrap().get()).unwrap();
        let info = &extras["shardfall"];
        assert!(
            info["source"].is_string() && info.get("released").is_some(),
            "{extras}"
        );
        let (_, _, scale) = n.transform().decomposed();
        if scale[0] == 0.0 {
            hidden += 1;
        }
        if info["released"] == "support" && scale[0] > 0.0 {
            support += 1;
        }
    }
    assert!(hidden > 0, "expired pieces and the tower end hidden");
    assert!(support > 0);
    // The end state as a viewer shows it: hidden nodes skipped, everything above ground.
    let nodes = io::load(Path::new(&out)).unwrap();
    assert!(nodes.len() < doc_nodes.len());
    for n in &nodes {
        let (lo, _) = n.mesh.bounds().unwrap();
        assert!(lo.y > -0.1, "{} ends below the ground: {}", n.name, lo.y);
        if n.name.starts_with("tower/") {
            let info = &n.extras.as_ref().unwrap()["shardfall"];
            if info["released"] == "support" {
                // The top fell: nothing of it is still up where it stood (above 13.5 m).
                assert!(lo.y < 13.5, "{} did not fall: {}", n.name, lo.y);
            }
        }
    }
    // Same scenario, same bytes.
    let again = dir.str("again.glb");
    assert_ok(&simulate(
        &scene,
        &scenario,
        &again,
        &["--backend", "ballistic"],
    ));
    assert_eq!(std::fs::read(&again).unwrap(), bytes);
}

/// On Rapier: the run is recorded (animation, extras on every node), the top of the tower
/// falls by support, and the same scenario gives the same bytes.
#[test]
fn a_rapier_run_is_recorded_and_repeatable() {
    let dir = TempDir::new("sim-rapier");
    let (scene, scenario) = (scene_file(&dir), scenario_file(&dir));
    let (out, report) = (dir.str("out.glb"), dir.str("report.json"));
    assert_ok(&simulate(&scene, &scenario, &out, &["--report", &report]));
    let doc = read_json(&report);
    assert!(doc["blasts"][0]["released_by_support"].as_u64().unwrap() > 0);
    let bytes = std::fs::read(&out).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    assert_eq!(gltf.animations().count(), 1);
    for n in gltf.nodes() {
        let extras: Value = serde_json::from_str(n.extras().as_ref().unwrap().get()).unwrap();
        assert!(extras["shardfall"]["source"].is_string());
    }
    // Pieces released by support end lower than the hole they fell from.
    let nodes = io::load(Path::new(&out)).unwrap();
    let fallen: Vec<f64> = nodes
        .iter()
        .filter(|n| n.extras.as_ref().unwrap()["shardfall"]["released"] == "support")
        .map(|n| n.mesh.bounds().unwrap().0.y)
        .collect();
    assert!(
        !fallen.is_empty() && fallen.iter().all(|&y| y < 13.5),
        "{fallen:?}"
    );
    let again = dir.str("again.glb");
    assert_ok(&simulate(&scene, &scenario, &again, &[]));
    assert_eq!(std::fs::read(&again).unwrap(), bytes);
}

#[test]
fn bad_scenarios_exit_2() {
    let dir = TempDir::new("sim-bad");
    let scene = scene_file(&dir);
    for (name, text) in [
        ("empty.json", "{"),
        ("fps.json", r#"{"seconds": 1, "fps": 0, "blasts": []}"#),
        (
            "late.json",
            r#"{"seconds": 1, "fps": 30, "blasts": [{"time": 3, "at": [0,0,0], "radius": 1}]}"#,
        ),
    ] {
        let path = dir.str(name);
        std::fs::write(&path, text).unwrap();
        let out = simulate(&scene, &path, &dir.str("x.glb"), &[]);
        assert_eq!(out.status.code(), Some(2), "{name}: {}", stderr(&out));
        assert!(stderr(&out).contains(name));
    }
}

#[test]
fn the_demo_runs() {
    let dir = TempDir::new("sim-demo");
    let out_dir = dir.str("demo");
    let out = shardfall(&["demo", "--out", &out_dir]);
    assert_ok(&out);
    let report = read_json(&format!("{out_dir}/report.json"));
    let blasts = report["blasts"].as_array().unwrap();
    assert_eq!(blasts.len(), 5);
    assert!(blasts[0]["cratered"].as_u64().unwrap() >= 1);
    assert!(blasts[1]["released_by_support"].as_u64().unwrap() > 0);
    assert!(blasts[2]["leaves_released"].as_u64().unwrap() > 0);
    assert!(blasts
        .iter()
        .any(|b| b["tree_cache_hits"].as_u64().unwrap() > 0));
    let bytes = std::fs::read(format!("{out_dir}/scene.glb")).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    assert_eq!(gltf.animations().count(), 1);
}
