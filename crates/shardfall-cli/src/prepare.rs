//! `shardfall prepare`: repair every mesh node of a file and write it back as glb.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use serde_json::json;
use shardfall::mesh::io::{self, OutputNode};
use shardfall::repair::{repair_object, RepairOptions};

/// Arguments of `shardfall prepare`.
#[derive(Args, Debug)]
pub struct PrepareArgs {
    /// The mesh file (.glb, .gltf, .obj, .ply, .stl); every mesh node is repaired.
    input: PathBuf,
    /// Where to write the repaired nodes (.glb, same node names).
    #[arg(long)]
    out: PathBuf,
    /// Also write a JSON report: options, and per node what was repaired.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Print a human-readable summary per node.
    #[arg(long)]
    text: bool,
    /// Weld distance as a fraction of each node's bounding-box diagonal.
    #[arg(long, value_parser = tolerance, default_value_t = 1e-6)]
    weld_tolerance: f64,
    /// Leave holes open.
    #[arg(long)]
    no_fill_holes: bool,
    /// Largest hole filled, in boundary edges, or `all`.
    #[arg(long, value_parser = hole_edges, default_value = "1000")]
    max_hole_edges: usize,
    /// Also fill loops that look like the border of a sheet (a card, a single wall).
    #[arg(long)]
    fill_sheets: bool,
    /// Leave patches on curved loops flat on their loop instead of refining them and
    /// moving them onto the ½ level of the surface's winding number.
    #[arg(long)]
    no_fit_holes: bool,
}

fn tolerance(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(format!("must be zero or positive and finite, got {s}"))
    }
}

fn hole_edges(s: &str) -> Result<usize, String> {
    if s.trim().eq_ignore_ascii_case("all") {
        return Ok(usize::MAX);
    }
    s.trim()
        .parse()
        .map_err(|_| format!("expected a whole number of edges or 'all', got '{s}'"))
}

/// Runs the subcommand.
pub fn run(a: &PrepareArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let nodes = io::load(&a.input)
        .with_context(|| format!("cannot read the mesh {}", a.input.display()))?;
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let opts = RepairOptions::default()
        .with_weld_tolerance(a.weld_tolerance)
        .with_fill_holes(!a.no_fill_holes)
        .with_max_hole_edges(a.max_hole_edges)
        .with_fill_sheets(a.fill_sheets)
        .with_fit_holes(!a.no_fit_holes);

    let start = Instant::now();
    let mut out = Vec::with_capacity(nodes.len());
    let mut reports = Vec::with_capacity(nodes.len());
    for node in nodes {
        let repaired = repair_object(&node.name, &node.mesh, &opts)
            .with_context(|| format!("cannot repair {}", a.input.display()))?;
        if a.text {
            print!("{}", repaired.report);
        }
        // Custom vertex attributes stay only on meshes repair left as they were: a
        // repaired mesh has other vertices.
        let attributes = if repaired.report.unchanged {
            node.attributes
        } else {
            Default::default()
        };
        reports.push(repaired.report);
        let closed = shardfall::mesh::Topology::new(&repaired.mesh).is_closed();
        let volume = closed.then(|| repaired.mesh.signed_volume());
        out.push(OutputNode {
            extras: crate::report::untouched_extras(&node.name, node.extras, volume),
            name: node.name,
            mesh: repaired.mesh,
            attributes,
        });
    }
    let repair_ms = start.elapsed().as_secs_f64() * 1e3;

    let start = Instant::now();
    io::write_glb(&a.out, &out).with_context(|| format!("cannot write {}", a.out.display()))?;
    let write_ms = start.elapsed().as_secs_f64() * 1e3;
    if let Some(path) = &a.report {
        let max_hole_edges = if opts.max_hole_edges == usize::MAX {
            json!("all")
        } else {
            json!(opts.max_hole_edges)
        };
        let doc = json!({
            "input": a.input.display().to_string(),
            "options": {
                "weld_tolerance": opts.weld_tolerance,
                "fill_holes": opts.fill_holes,
                "max_hole_edges": max_hole_edges,
                "fit_holes": opts.fit_holes,
            },
            "nodes": reports,
            "timings_ms": { "load": load_ms, "repair": repair_ms, "write": write_ms },
        });
        crate::fracture::write_json(path, &doc)?;
    }
    let closed = reports.iter().filter(|r| r.closed_after).count();
    println!(
        "{}: {} nodes, {closed} closed after repair, repair {repair_ms:.1} ms -> {}",
        a.input.display(),
        reports.len(),
        a.out.display()
    );
    Ok(())
}
