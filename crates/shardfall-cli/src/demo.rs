//! `shardfall demo`: a built-in scene fractured by one blast, written for a glTF viewer.
//!
//! The scene is a box-shaped building and an icosphere boulder beside it, each one
//! closed object fractured separately by a concrete pattern placed at the same blast.
//! Fragments are pushed slightly away from the blast centre so the cracks show.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use glam::DVec3;
use serde_json::{json, Value};
use shardfall::clip::FractureOptions;
use shardfall::mesh::io;
use shardfall::mesh::{primitives, Mesh};
use shardfall::pattern::{Pattern, SitePacking};

use crate::fracture::{cut, fragment_nodes, placement_for, write_json};
use crate::progress::Steps;
use crate::report::{self, Timings};

/// Arguments of `shardfall demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder for `fragments.glb` and `report.json`.
    #[arg(long, default_value = "shardfall-demo")]
    out: PathBuf,
}

/// Blast centre: at the building's corner facing the boulder, a little above ground.
const BLAST: DVec3 = DVec3::new(3.0, 2.0, -2.0);
/// Blast radius in metres.
const RADIUS: f64 = 4.0;
/// How far fragments move away from the blast centre, in metres.
const EXPLODE: f64 = 0.12;
/// Cells of the pattern; fixed seeds so every run draws the same scene.
const CELLS: usize = 96;
const SEED: u64 = 2024;
/// Density of concrete and rock, kg/m³.
const DENSITY: f64 = 2400.0;

/// The objects of the scene: name and closed mesh.
fn scene() -> Vec<(&'static str, Mesh)> {
    let building = primitives::box_at(DVec3::new(-3.0, 0.0, -3.0), DVec3::new(3.0, 9.0, 3.0));
    let boulder = primitives::icosphere(3, 1.3).translated(DVec3::new(4.6, 1.3, -1.2));
    vec![("building", building), ("boulder", boulder)]
}

/// Runs the subcommand.
pub fn run(a: &DemoArgs) -> anyhow::Result<()> {
    let objects = scene();
    let mut steps = Steps::new(objects.len() + 2);
    steps.step("generating the pattern");
    let start = Instant::now();
    let pattern = Pattern::concrete(CELLS, SEED, SitePacking::Centered { strength: 1.0 })
        .context("cannot generate the demo pattern")?;
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let placement = placement_for(&pattern, SEED, BLAST, RADIUS);
    let options = FractureOptions::default().with_density(DENSITY);

    let mut nodes = Vec::new();
    let mut reports = Vec::new();
    let mut summary = Vec::new();
    for (name, mesh) in &objects {
        steps.step(format!("fracturing the {name}"));
        let outcome = cut(mesh, &pattern, &placement, &options)
            .with_context(|| format!("cannot fracture the demo {name}"))?;
        nodes.extend(fragment_nodes(
            &outcome.set,
            &format!("{name}/"),
            Some(name),
            "building",
            |centroid| (centroid - BLAST).normalize_or_zero() * EXPLODE,
        ));
        let timings = Timings {
            load: load_ms,
            fracture: outcome.millis,
            prepare: outcome.prepare_millis,
            write: 0.0,
        };
        let pattern_info =
            json!({ "file": Value::Null, "material": "concrete", "cells": CELLS, "seed": SEED });
        let mut doc = report::fracture(
            mesh,
            pattern_info,
            &placement,
            &outcome.set,
            &outcome.stats,
            timings,
        );
        doc["name"] = json!(name);
        reports.push(doc);
        summary.push(format!(
            "{name}: {} fragments in {:.1} ms (volume error {:.1e})",
            outcome.set.fragments.len(),
            outcome.millis,
            report::volume_error(&outcome.set, mesh.signed_volume())
        ));
    }

    steps.step(format!("writing {}", a.out.display()));
    let start = Instant::now();
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let glb = a.out.join("fragments.glb");
    io::write_glb(&glb, &nodes).with_context(|| format!("cannot write {}", glb.display()))?;
    // Per object, `timings_ms.write` is 0: the scene is written once, timed here.
    let doc = json!({
        "blast": { "center": [BLAST.x, BLAST.y, BLAST.z], "radius": RADIUS },
        "explode_offset": EXPLODE,
        "objects": reports,
        "timings_ms": { "write": start.elapsed().as_secs_f64() * 1e3 },
    });
    write_json(&a.out.join("report.json"), &doc)?;
    steps.finish();

    println!(
        "shardfall demo: blast at ({}, {}, {}), radius {RADIUS} m",
        BLAST.x, BLAST.y, BLAST.z
    );
    for line in summary {
        println!("  {line}");
    }
    println!(
        "wrote {} and {}",
        glb.display(),
        a.out.join("report.json").display()
    );
    Ok(())
}
