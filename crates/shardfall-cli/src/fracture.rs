//! `shardfall fracture`: one placed pattern, every mesh node it reaches fractured as its
//! own object (repaired, solid or shell), fragments and untouched nodes out as glb.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use glam::DVec3;
use serde_json::{json, Value};
use shardfall::clip::{FractureError, FractureOptions, Fracturer};
use shardfall::fragment::{Bond, FragmentSet};
use shardfall::mesh::io::{self, LoadedNode, OutputNode};
use shardfall::object::{fracture_object, Mode, ObjectError, ObjectOptions, ObjectTimings};
use shardfall::pattern::{Material, Pattern};
use shardfall::placement::Placement;

use crate::args::{self, MaterialArg, PackingArg};
use crate::progress::Steps;
use crate::report::{self, Timings};

/// Arguments of `shardfall fracture`.
#[derive(Args, Debug)]
pub struct FractureArgs {
    /// The mesh file (.glb, .gltf, .obj, .ply, .stl). Each mesh node whose bounds meet
    /// the blast sphere is fractured as its own object; the others are written unchanged.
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
    /// How objects are understood: `solid` (filled, the default) or `shell` (walls of
    /// --thickness). A node's extras `{"shardfall": {"mode": ..., "thickness": ...}}`
    /// and --node-mode override it per object.
    #[arg(long, value_enum, default_value_t = ModeArg::Solid)]
    mode: ModeArg,
    /// Per-object mode: NAME=solid|shell for nodes whose name starts with NAME
    /// (repeatable; the longest matching NAME wins), e.g. --node-mode Building/=shell.
    #[arg(long, value_parser = node_mode)]
    node_mode: Vec<(String, ModeArg)>,
    /// Wall thickness in shell mode and plate thickness of sheets (leaf cards, single
    /// walls), in metres. Default: 5 % of each object's mean edge length.
    #[arg(long, value_parser = args::positive, allow_hyphen_values = true)]
    thickness: Option<f64>,
    /// Do not repair: solid objects must then be closed.
    #[arg(long)]
    no_repair: bool,
    /// Unite crossing closed parts of objects that are closed as they come (objects that
    /// repair closes are always united); without it closed input gives the plain cut.
    #[arg(long)]
    unite_closed: bool,
    /// Leave hole patches on curved loops flat on their loop instead of refining them
    /// and moving them onto the ½ level of the surface's winding number.
    #[arg(long)]
    no_fit_holes: bool,
    /// Print per object the path taken, the repair summary and the parts.
    #[arg(long)]
    text: bool,
    /// Where to write the fragments and the untouched nodes (.glb).
    #[arg(long)]
    out: PathBuf,
    /// Also write a JSON report (placement, objects with their repair, fragments, bonds,
    /// volume error, timings).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Threads for the cut: 0 (the default) uses every core, 1 only this thread. The
    /// output is the same bytes either way.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// Object mode on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Filled.
    Solid,
    /// Walls of a thickness.
    Shell,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::Solid => Mode::Solid,
            ModeArg::Shell => Mode::Shell,
        }
    }
}

fn node_mode(s: &str) -> Result<(String, ModeArg), String> {
    let (name, mode) = s
        .rsplit_once('=')
        .ok_or_else(|| format!("expected NAME=solid|shell, got '{s}'"))?;
    let mode = match mode.trim() {
        "solid" => ModeArg::Solid,
        "shell" => ModeArg::Shell,
        other => return Err(format!("mode must be solid or shell, got '{other}'")),
    };
    Ok((name.to_string(), mode))
}

/// The placement the CLI uses for a pattern: random rotation from `seed`; wood follows
/// the up axis (+Y) with a random spin.
pub fn placement_for(pattern: &Pattern, seed: u64, at: DVec3, radius: f64) -> Placement {
    match pattern.material {
        Material::Wood => Placement::with_grain(seed, at, radius, DVec3::Y),
        Material::Concrete => Placement::random(seed, at, radius),
    }
}

/// One glb node per fragment, `<prefix>fragment_<k>`, extras
/// `{"shardfall": {"cell", "source", "terrain", "released", "volume"}}` (`source` only
/// when given).
pub fn fragment_nodes(
    set: &FragmentSet,
    prefix: &str,
    source: Option<&str>,
    terrain: &str,
    offset: impl Fn(DVec3) -> DVec3,
) -> Vec<OutputNode> {
    set.fragments
        .iter()
        .enumerate()
        .map(|(k, f)| OutputNode {
            name: format!("{prefix}fragment_{k}"),
            mesh: f.mesh.clone().translated(offset(f.mass.centroid)),
            extras: report::fragment_extras(f, source, terrain),
            attributes: Default::default(),
        })
        .collect()
}

/// True when the box `(lo, hi)` meets the ball of `radius` around `at`.
fn box_meets_ball(lo: DVec3, hi: DVec3, at: DVec3, radius: f64) -> bool {
    let nearest = at.clamp(lo, hi);
    nearest.distance_squared(at) <= radius * radius
}

/// The mode and thickness of one node: --node-mode, else its extras, else the default.
fn object_options(
    a: &FractureArgs,
    node: &LoadedNode,
    density: f64,
) -> anyhow::Result<ObjectOptions> {
    let extras = node.extras.as_ref().and_then(|e| e.get("shardfall"));
    let mut mode: Mode = a.mode.into();
    let mut thickness = a.thickness;
    if let Some(x) = extras {
        match x.get("mode").and_then(Value::as_str) {
            Some("solid") => mode = Mode::Solid,
            Some("shell") => mode = Mode::Shell,
            Some(other) => {
                return Err(crate::UsageError(format!(
                "node {}: extras shardfall.mode must be \"solid\" or \"shell\", got \"{other}\"",
                node.name
            ))
                .into())
            }
            None => {}
        }
        if let Some(t) = x.get("thickness").and_then(Value::as_f64) {
            thickness = Some(t);
        }
    }
    if let Some((_, m)) = a
        .node_mode
        .iter()
        .filter(|(prefix, _)| node.name.starts_with(prefix.as_str()))
        .max_by_key(|(prefix, _)| prefix.len())
    {
        mode = (*m).into();
    }
    let mut options = ObjectOptions::default()
        .with_mode(mode)
        .with_repair(!a.no_repair)
        .with_unite_closed_input(a.unite_closed)
        .with_repair_options(
            shardfall::repair::RepairOptions::default().with_fit_holes(!a.no_fit_holes),
        )
        .with_fracture(
            FractureOptions::default()
                .with_density(density)
                .with_parallel(a.threads != 1),
        );
    options.thickness = thickness;
    Ok(options)
}

/// The `--text` lines of one object.
fn print_object(r: &shardfall::object::ObjectReport, fragments: usize) {
    println!(
        "{}: {} mode, path {:?}, {fragments} fragments, volume {:.6e}{}",
        r.object,
        r.mode.name(),
        r.path,
        r.fragment_volume,
        r.thickness
            .map_or(String::new(), |t| format!(", thickness {t:.4} m"))
    );
    if let Some(repair) = &r.repair {
        print!("{repair}");
    }
    let p = &r.parts;
    if r.path == shardfall::object::Path::Parts {
        println!(
            "  parts: {} closed, {} refilled, {} enclosed by winding number, {} plates; fallbacks: {} winding closures, {} per-triangle prisms; {} empty, {} dropped, {} open fragments dropped",
            p.closed, p.refilled, p.enclosed, p.plates, p.closure_fallbacks, p.prism_fallbacks, p.empty, p.parts_dropped, p.open_fragments_dropped
        );
    }
}

/// Runs the subcommand.
pub fn run(a: &FractureArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    if a.threads > 1 {
        // Only the first pool built counts; a second build (tests in one process) is
        // harmless to ignore.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(a.threads)
            .build_global();
    }
    let nodes = io::load(&a.input)
        .with_context(|| format!("cannot read the mesh {}", a.input.display()))?;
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
    let placement = placement_for(&pattern, a.seed, a.at, a.radius);
    let hit: Vec<bool> = nodes
        .iter()
        .map(|n| {
            n.mesh
                .bounds()
                .is_some_and(|(lo, hi)| box_meets_ball(lo, hi, a.at, a.radius))
        })
        .collect();
    let targets = hit.iter().filter(|h| **h).count();
    let mut steps = Steps::new(targets + 2);
    steps.step(format!("building the {}-cell pattern", pattern.len()));
    let mut fracturer = Fracturer::new();
    let t = Instant::now();
    fracturer.prepare(&pattern)?;
    let prepare_ms = t.elapsed().as_secs_f64() * 1e3;

    let mut out: Vec<OutputNode> = Vec::new();
    let mut all = FragmentSet::default();
    let mut objects: Vec<Value> = Vec::new();
    let mut fragment_sources: Vec<String> = Vec::new();
    let mut untouched: Vec<String> = Vec::new();
    // Objects left whole because the blast's grid is too coarse for them.
    let mut too_small: Vec<String> = Vec::new();
    let mut totals = ObjectTimings::default();
    let (mut solid_volume, mut input_triangles) = (0.0, 0usize);
    let mut done = 0usize;
    for (node, hit) in nodes.into_iter().zip(hit) {
        if !hit {
            untouched.push(node.name.clone());
            out.push(unchanged(node));
            continue;
        }
        done += 1;
        steps.step(format!(
            "fracturing {} ({} triangles), object {done} of {targets}",
            node.name,
            node.mesh.triangle_count()
        ));
        let options = object_options(a, &node, a.density)?;
        let r = match fracture_object(
            &mut fracturer,
            &node.name,
            &node.mesh,
            &pattern,
            &placement,
            &options,
        ) {
            // An object far smaller than the blast's grid step (a small prop under a
            // blast of kilometres) stays whole, as in a simulated blast, when other
            // objects are fractured; alone, the error is the answer.
            Err(
                e @ ObjectError::Fracture {
                    source: FractureError::RadiusTooLarge { .. },
                    ..
                },
            ) if targets > 1 => {
                let e = anyhow::Error::from(e);
                steps.suspend(|| eprintln!("warning: {} left whole: {e:#}", node.name));
                too_small.push(node.name.clone());
                untouched.push(node.name.clone());
                out.push(unchanged(node));
                continue;
            }
            r => r.with_context(|| format!("cannot fracture {}", a.input.display()))?,
        };
        if a.text {
            steps.suspend(|| print_object(&r.report, r.set.fragments.len()));
        }
        let first = all.fragments.len();
        out.extend(fragment_nodes(
            &r.set,
            &format!("{}/", node.name),
            Some(&node.name),
            report::terrain_of(node.extras.as_ref())
                .as_deref()
                .unwrap_or("building"),
            |_| DVec3::ZERO,
        ));
        let base = first as u32;
        all.bonds.extend(r.set.bonds.iter().map(|b| Bond {
            a: b.a + base,
            b: b.b + base,
            area: b.area,
        }));
        fragment_sources.extend(std::iter::repeat_n(
            node.name.clone(),
            r.set.fragments.len(),
        ));
        all.fragments.extend(r.set.fragments);
        solid_volume += r.report.solid_volume;
        input_triangles += node.mesh.triangle_count();
        let t = &r.report.timings_ms;
        totals.repair += t.repair;
        totals.winding += t.winding;
        totals.shell += t.shell;
        totals.fracture += t.fracture;
        totals.check += t.check;
        totals.total += t.total;
        objects.push(json!({
            "name": node.name,
            "triangles": node.mesh.triangle_count(),
            "fragments": [first, all.fragments.len()],
            "report": r.report,
        }));
    }

    let fractured = targets - too_small.len();
    steps.step(format!("writing {}", a.out.display()));
    let start = Instant::now();
    io::write_glb(&a.out, &out).with_context(|| format!("cannot write {}", a.out.display()))?;
    let write_ms = start.elapsed().as_secs_f64() * 1e3;
    if let Some(path) = &a.report {
        let doc = report::fracture_objects(
            report::ObjectsInput {
                triangles: input_triangles,
                solid_volume,
                objects,
                untouched,
                left_whole: too_small,
                sources: &fragment_sources,
            },
            pattern_info,
            &placement,
            &all,
            Timings {
                load: load_ms,
                fracture: totals.total,
                prepare: prepare_ms,
                write: write_ms,
            },
            &totals,
        );
        write_json(path, &doc)?;
    }
    steps.finish();

    let error = report::volume_error(&all, solid_volume);
    println!(
        "{}: {fractured} objects fractured, {} nodes unchanged, {} fragments, {} bonds, volume error {error:.2e}, {:.1} ms (repair {:.1}, winding {:.1}, shell {:.1}, cut {:.1}) -> {}",
        a.input.display(),
        out.len() - all.fragments.len(),
        all.fragments.len(),
        all.bonds.len(),
        totals.total,
        totals.repair,
        totals.winding,
        totals.shell,
        totals.fracture,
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

/// A node written as it was read, with the origin block every output node carries (its
/// volume when closed).
fn unchanged(node: LoadedNode) -> OutputNode {
    let closed = shardfall::mesh::Topology::new(&node.mesh).is_closed();
    let volume = closed.then(|| node.mesh.signed_volume());
    OutputNode {
        extras: report::untouched_extras(&node.name, node.extras, volume),
        name: node.name,
        mesh: node.mesh,
        attributes: node.attributes,
    }
}
