//! `shardfall inspect`: what is in a mesh or pattern file.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use glam::DVec3;
use serde_json::{json, Value};
use shardfall::mesh::io;
use shardfall::mesh::{Mesh, Topology};
use shardfall::pattern::Pattern;

/// Arguments of `shardfall inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// A mesh file (.glb, .gltf, .obj, .ply, .stl) or a pattern file (.json).
    file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs the subcommand.
pub fn run(a: &InspectArgs) -> anyhow::Result<()> {
    let is_json = a
        .file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let doc = if is_json {
        inspect_pattern(&a.file)?
    } else {
        inspect_mesh(&a.file)?
    };
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).context("cannot encode JSON")?
        );
    } else {
        print_text(&doc);
    }
    Ok(())
}

fn vec3(v: DVec3) -> Value {
    json!([v.x, v.y, v.z])
}

/// The description of one mesh (a node of a file).
pub fn mesh_json(name: &str, mesh: &Mesh) -> Value {
    let edges = Topology::new(mesh).edge_report();
    let closed = edges.is_closed();
    let mut materials: Vec<String> = mesh.materials.clone();
    if mesh.surfaces.iter().any(|s| s.is_interior()) {
        materials.push("interior".to_string());
    }
    let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    json!({
        "name": name,
        "vertices": mesh.positions.len(),
        "triangles": mesh.triangle_count(),
        "closed": closed,
        "boundary_edges": edges.boundary_edges,
        "non_manifold_edges": edges.non_manifold_edges,
        "inconsistent_edges": edges.inconsistent_edges,
        "volume": if closed { json!(mesh.signed_volume()) } else { Value::Null },
        "bounds": { "min": vec3(lo), "max": vec3(hi) },
        "materials": materials,
    })
}

fn inspect_mesh(path: &Path) -> anyhow::Result<Value> {
    let nodes =
        io::load(path).with_context(|| format!("cannot read the mesh {}", path.display()))?;
    let described: Vec<Value> = nodes
        .iter()
        .map(|n| {
            let mut v = mesh_json(&n.name, &n.mesh);
            if let Some(extras) = &n.extras {
                v["extras"] = extras.clone();
            }
            v
        })
        .collect();
    Ok(json!({ "file": path.display().to_string(), "kind": "mesh", "nodes": described }))
}

fn inspect_pattern(path: &Path) -> anyhow::Result<Value> {
    let pattern = Pattern::load(path)
        .with_context(|| format!("cannot read the pattern {}", path.display()))?;
    let report = pattern
        .validate()
        .with_context(|| format!("invalid pattern {}", path.display()))?;
    Ok(json!({
        "file": path.display().to_string(),
        "kind": "pattern",
        "material": pattern.material.name(),
        "seed": pattern.seed,
        "cells": report.cells,
        "planes": report.planes,
        "split_planes": report.split_planes,
        "max_planes": report.max_planes,
        "bounded_cells": report.bounded_cells,
        "min_cell_volume": report.min_cell_volume,
        "valid": true,
    }))
}

fn print_text(doc: &Value) {
    println!("{}", doc["file"].as_str().unwrap_or(""));
    if doc["kind"] == "pattern" {
        println!(
            "  material:      {}",
            doc["material"].as_str().unwrap_or("?")
        );
        println!("  seed:          {}", doc["seed"]);
        println!("  cells:         {}", doc["cells"]);
        println!(
            "  planes:        {} ({} split)",
            doc["planes"], doc["split_planes"]
        );
        println!("  bounded cells: {}", doc["bounded_cells"]);
        println!("  validation:    ok");
        return;
    }
    for node in doc["nodes"].as_array().into_iter().flatten() {
        println!("  node {}", node["name"].as_str().unwrap_or("?"));
        println!("    vertices:  {}", node["vertices"]);
        println!("    triangles: {}", node["triangles"]);
        if let Some(cell) = node["extras"]["shardfall"]["cell"].as_u64() {
            println!("    cell:      {cell}");
        }
        if node["closed"] == true {
            let volume = node["volume"].as_f64().unwrap_or(f64::NAN);
            if volume < 0.0 {
                // `fracture` reverses such a component first (repair's orientation).
                println!("    closed:    yes, inside out (negative volume)");
            } else {
                println!("    closed:    yes");
            }
            println!("    volume:    {volume}");
        } else {
            println!(
                "    closed:    no ({} boundary, {} non-manifold, {} inconsistent edges)",
                node["boundary_edges"], node["non_manifold_edges"], node["inconsistent_edges"]
            );
        }
        let b = &node["bounds"];
        println!(
            "    bounds:    {} .. {}",
            fmt_vec(&b["min"]),
            fmt_vec(&b["max"])
        );
        let materials: Vec<&str> = node["materials"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
            .collect();
        println!(
            "    materials: {}",
            if materials.is_empty() {
                "(none)".to_string()
            } else {
                materials.join(", ")
            }
        );
    }
}

fn fmt_vec(v: &Value) -> String {
    let parts: Vec<String> = v
        .as_array()
        .into_iter()
        .flatten()
        .map(|x| format!("{:.4}", x.as_f64().unwrap_or(f64::NAN)))
        .collect();
    format!("({})", parts.join(", "))
}
