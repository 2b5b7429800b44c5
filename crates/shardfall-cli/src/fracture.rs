//! `shardfall fracture`: one mesh, one placed pattern, fragments out as glb.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use glam::DVec3;
use serde_json::{json, Value};
use shardfall::clip::{FractureOptions, Fracturer};
use shardfall::fragment::FragmentSet;
use shardfall::mesh::io::{self, OutputNode};
use shardfall::mesh::Mesh;
use shardfall::pattern::{Material, Pattern};
use shardfall::placement::Placement;

use crate::args::{self, MaterialArg, PackingArg};
use crate::progress::Steps;
use crate::report::{self, Timings};

/// Arguments of `shardfall fracture`.
#[derive(Args, Debug)]
pub struct FractureArgs {
    /// The mesh to fracture (.glb, .gltf, .obj, .ply, .stl); all its nodes form one object.
    input: PathBuf,
    /// A pattern file written by `shardfall pattern`.
    #[arg(long, conflicts_with_all = ["material", "cells"], required_unless_present = "material")]
    pattern: Option<PathBuf>,
    /// Generate the pattern: its material (needs --cells).
    #[arg(long, value_enum, requires = "cells")]
    material: Option<MaterialArg>,
    /// Generate the pattern: its number of cells (needs --material).
    #[arg(long, value_parser = args::cells, allow_hyphen_values = true, requires = "material")]
    cells: Option<usize>,
    /// Impact point X,Y,Z in the mesh's coordinates (e.g. --at -3,0,2).
    #[arg(long, value_parser = args::vec3, allow_hyphen_values = true)]
    at: DVec3,
    /// Blast radius: the pattern's unit ball is scaled to it.
    #[arg(long, value_parser = args::positive, allow_hyphen_values = true)]
    radius: f64,
    /// Seed of the generated pattern and of the placement's rotation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Density in kg/m³ for fragment masses.
    #[arg(long, value_parser = args::positive, allow_hyphen_values = true, default_value_t = 1.0)]
    density: f64,
    /// Where to write the fragments (.glb), one node per fragment.
    #[arg(long)]
    out: PathBuf,
    /// Also write a JSON report (placement, fragments, bonds, volume error, timings).
    #[arg(long)]
    report: Option<PathBuf>,
}

/// The placement the CLI uses for a pattern: random rotation from `seed`; wood follows
/// the up axis (+Y) with a random spin.
pub fn placement_for(pattern: &Pattern, seed: u64, at: DVec3, radius: f64) -> Placement {
    match pattern.material {
        Material::Wood => Placement::with_grain(seed, at, radius, DVec3::Y),
        Material::Concrete => Placement::random(seed, at, radius),
    }
}

/// A fracture and how long the cut took.
pub struct Outcome {
    /// The fragments.
    pub set: FragmentSet,
    /// The cutter's counters.
    pub stats: shardfall::clip::FractureStats,
    /// Milliseconds spent in the cut (the pattern's exact complex already built).
    pub millis: f64,
    /// Milliseconds spent building the pattern's exact cell complex (once per pattern; a
    /// program that keeps its `Fracturer` pays it once for all blasts with that pattern).
    pub prepare_millis: f64,
}

/// Cuts `mesh`, timing the cut alone.
pub fn cut(
    mesh: &Mesh,
    pattern: &Pattern,
    placement: &Placement,
    options: &FractureOptions,
) -> anyhow::Result<Outcome> {
    let mut fracturer = Fracturer::new();
    let start = Instant::now();
    fracturer.prepare(pattern)?;
    let prepare_millis = start.elapsed().as_secs_f64() * 1e3;
    let start = Instant::now();
    let set = fracturer.fracture(mesh, pattern, placement, options)?;
    let millis = start.elapsed().as_secs_f64() * 1e3;
    Ok(Outcome {
        set,
        stats: fracturer.last_stats().clone(),
        millis,
        prepare_millis,
    })
}

/// One glb node per fragment, `fragment_<k>` (with `prefix` before it when not empty).
pub fn fragment_nodes(
    set: &FragmentSet,
    prefix: &str,
    offset: impl Fn(DVec3) -> DVec3,
) -> Vec<OutputNode> {
    set.fragments
        .iter()
        .enumerate()
        .map(|(k, f)| OutputNode {
            name: format!("{prefix}fragment_{k}"),
            mesh: f.mesh.clone().translated(offset(f.mass.centroid)),
            extras: report::fragment_extras(f),
            attributes: Default::default(),
        })
        .collect()
}

fn load_mesh(path: &Path) -> anyhow::Result<Mesh> {
    io::load_merged(path).with_context(|| format!("cannot read the mesh {}", path.display()))
}

/// Runs the subcommand.
pub fn run(a: &FractureArgs) -> anyhow::Result<()> {
    let mut steps = Steps::new(3);
    steps.step(format!("loading {}", a.input.display()));
    let start = Instant::now();
    let mesh = load_mesh(&a.input)?;
    let (pattern, pattern_info) = match (&a.pattern, a.material, a.cells) {
        (Some(path), _, _) => {
            let p = Pattern::load(path)
                .with_context(|| format!("cannot read the pattern {}", path.display()))?;
            let info = json!({ "file": path.display().to_string(), "material": p.material.name(), "cells": p.len(), "seed": p.seed });
            (p, info)
        }
        (None, Some(material), Some(cells)) => {
            let material: Material = material.into();
            let p = crate::pattern::generate(material, cells, a.seed, PackingArg::Uniform)?;
            let info = json!({ "file": Value::Null, "material": material.name(), "cells": p.len(), "seed": a.seed });
            (p, info)
        }
        _ => {
            return Err(
                crate::UsageError("give --pattern FILE, or --material and --cells".into()).into(),
            )
        }
    };
    let load_ms = start.elapsed().as_secs_f64() * 1e3;

    steps.step(format!(
        "fracturing {} triangles with {} cells",
        mesh.triangle_count(),
        pattern.len()
    ));
    let placement = placement_for(&pattern, a.seed, a.at, a.radius);
    let options = FractureOptions::default().with_density(a.density);
    let outcome = cut(&mesh, &pattern, &placement, &options)
        .with_context(|| format!("cannot fracture {}", a.input.display()))?;

    steps.step(format!("writing {}", a.out.display()));
    let start = Instant::now();
    let nodes = fragment_nodes(&outcome.set, "", |_| DVec3::ZERO);
    io::write_glb(&a.out, &nodes).with_context(|| format!("cannot write {}", a.out.display()))?;
    // The report's own write time cannot be in it; `write` covers the glb.
    let timings = Timings {
        load: load_ms,
        fracture: outcome.millis,
        prepare: outcome.prepare_millis,
        write: start.elapsed().as_secs_f64() * 1e3,
    };
    if let Some(path) = &a.report {
        let doc = report::fracture(
            &mesh,
            pattern_info,
            &placement,
            &outcome.set,
            &outcome.stats,
            timings,
        );
        write_json(path, &doc)?;
    }
    steps.finish();

    let error = report::volume_error(&outcome.set, mesh.signed_volume());
    println!(
        "{}: {} fragments, {} bonds, volume error {error:.2e}, fracture {:.1} ms -> {}",
        a.input.display(),
        outcome.set.fragments.len(),
        outcome.set.bonds.len(),
        outcome.millis,
        a.out.display()
    );
    Ok(())
}

/// Writes `doc` as pretty JSON with a final newline.
pub fn write_json(path: &Path, doc: &Value) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(doc).context("cannot encode the report")?;
    text.push('\n');
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}
