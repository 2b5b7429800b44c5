//! `shardfall crater`: every mesh node of the input is ground; one crater deforms the
//! nodes it reaches (refined locally, within the vertex budget), the others are written
//! unchanged. A `.png` input is a heightfield (with its `.json` sidecar).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use glam::DVec3;
use serde_json::{json, Value};
use shardfall::mesh::io::{self, OutputNode, VertexAttributes};
use shardfall::terrain::{
    CraterOptions, CraterProfile, Ground, GroundOptions, GroundTile, Heightfield, UpAxis,
    DISPLACEMENT_ATTRIBUTE,
};

use crate::args;
use crate::fracture::write_json;
use crate::progress::Steps;

/// Arguments of `shardfall crater`.
#[derive(Args, Debug)]
pub struct CraterArgs {
    /// Ground: a mesh file (.glb, .gltf, .obj, .ply, .stl; every node is a ground tile)
    /// or a 16-bit heightfield .png with a .json sidecar beside it.
    input: PathBuf,
    /// Blast point X,Y,Z (only its horizontal position matters).
    #[arg(long, value_parser = args::vec3, allow_hyphen_values = true)]
    at: DVec3,
    /// Crater radius in metres (depth = radius with the paper's profile).
    #[arg(long, value_parser = args::positive, allow_hyphen_values = true)]
    radius: f64,
    /// Output: .glb (meshes; for a heightfield, its grid as a mesh) or .png (heightfield
    /// input only; the sidecar is written beside it).
    #[arg(long)]
    out: PathBuf,
    /// Also write a JSON report (per mesh: vertices before/after and in the radius; timings).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Vertex budget per mesh.
    #[arg(long, default_value_t = 65_534)]
    max_vertices: usize,
    /// Up axis: x, y, z, -x, -y, -z (heightfields are always +y).
    #[arg(long, default_value = "y", value_parser = up_axis, allow_hyphen_values = true)]
    up: UpAxis,
    /// Depth at the centre as a multiple of the radius (paper: 1).
    #[arg(long, allow_hyphen_values = true)]
    depth_ratio: Option<f64>,
    /// Outer lip radius as a multiple of the radius (paper: 1.2).
    #[arg(long, allow_hyphen_values = true)]
    lip_radius_ratio: Option<f64>,
    /// Lip height as a multiple of the depth (paper: 0.15).
    #[arg(long, allow_hyphen_values = true)]
    lip_height_ratio: Option<f64>,
    /// Lip clamp as a multiple of the lip height (paper: 0.5).
    #[arg(long, allow_hyphen_values = true)]
    lip_clamp_ratio: Option<f64>,
    /// Longest edge allowed in the crater, as a fraction of the radius (default 0.125).
    #[arg(long, allow_hyphen_values = true)]
    max_edge_fraction: Option<f64>,
    /// The paper's vertex rule: at least radius × this many vertices in the radius (default 10).
    #[arg(long, allow_hyphen_values = true)]
    vertex_multiplier: Option<f64>,
}

fn up_axis(s: &str) -> Result<UpAxis, String> {
    UpAxis::parse(s).ok_or_else(|| format!("expected x, y, z, -x, -y or -z, got '{s}'"))
}

impl CraterArgs {
    fn options(&self) -> CraterOptions {
        let mut p = CraterProfile::default();
        if let Some(v) = self.depth_ratio {
            p = p.with_depth_ratio(v);
        }
        if let Some(v) = self.lip_radius_ratio {
            p = p.with_lip_radius_ratio(v);
        }
        if let Some(v) = self.lip_height_ratio {
            p = p.with_lip_height_ratio(v);
        }
        if let Some(v) = self.lip_clamp_ratio {
            p = p.with_lip_clamp_ratio(v);
        }
        let mut o = CraterOptions::default()
            .with_profile(p)
            .with_max_vertices(self.max_vertices);
        if let Some(v) = self.max_edge_fraction {
            o = o.with_max_edge_fraction(v);
        }
        if let Some(v) = self.vertex_multiplier {
            o = o.with_vertex_multiplier(v);
        }
        o
    }
}

fn ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

fn is_png(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// Runs the subcommand.
pub fn run(a: &CraterArgs) -> anyhow::Result<()> {
    if is_png(&a.input) {
        return run_heightfield(a);
    }
    if is_png(&a.out) {
        return Err(
            crate::UsageError("a .png output needs a heightfield (.png) input".into()).into(),
        );
    }
    let options = a.options();
    options.validate()?;
    let mut steps = Steps::new(3);
    steps.step(format!("loading {}", a.input.display()));
    let start = Instant::now();
    let nodes = io::load(&a.input)
        .with_context(|| format!("cannot read the mesh {}", a.input.display()))?;
    let mut tiles = Vec::with_capacity(nodes.len());
    for node in &nodes {
        if let Some(up) = stored_up(node.extras.as_ref()) {
            if up != a.up {
                return Err(crate::UsageError(format!(
                    "node {} was cratered with --up {}, not {}: the crater state is along that axis",
                    node.name,
                    up.name(),
                    a.up.name()
                ))
                .into());
            }
        }
        let displacement = match node.attributes.get(DISPLACEMENT_ATTRIBUTE) {
            Some(v) => v.iter().map(|&d| f64::from(d)).collect(),
            None => vec![0.0; node.mesh.positions.len()],
        };
        tiles.push(GroundTile::with_displacement(
            node.mesh.clone(),
            displacement,
        ));
    }
    let load_ms = ms(start);

    let total_vertices: usize = tiles.iter().map(|t| t.mesh.positions.len()).sum();
    steps.step(format!(
        "crater of radius {} m on {} meshes ({total_vertices} vertices)",
        a.radius,
        tiles.len()
    ));
    let start = Instant::now();
    let mut ground = Ground::new(tiles, &GroundOptions::default().with_up(a.up))
        .with_context(|| format!("cannot prepare the ground of {}", a.input.display()))?;
    let prepare_ms = ms(start);
    let start = Instant::now();
    let outcome = ground.crater(a.at, a.radius, &options)?;
    let crater_ms = ms(start);

    steps.step(format!("writing {}", a.out.display()));
    let start = Instant::now();
    let touched: Vec<bool> = (0..nodes.len())
        .map(|i| outcome.tiles.iter().any(|t| t.tile == i))
        .collect();
    let tiles = ground.into_tiles();
    let out_nodes: Vec<OutputNode> = nodes
        .into_iter()
        .zip(tiles)
        .zip(&touched)
        .map(|((node, tile), &hit)| {
            let mut attributes: VertexAttributes = node.attributes;
            let mut extras = node.extras.unwrap_or(Value::Null);
            if !extras.is_object() {
                extras = if extras.is_null() {
                    json!({})
                } else {
                    json!({ "extras": extras })
                };
            }
            extras["shardfall"] = json!({
                "source": node.name,
                "terrain": "ground",
                "released": Value::Null,
                "volume": Value::Null,
            });
            if hit {
                attributes.insert(
                    DISPLACEMENT_ATTRIBUTE.into(),
                    tile.displacement.iter().map(|&d| d as f32).collect(),
                );
                extras["shardfall_ground"] = json!({ "up": a.up.name() });
            }
            OutputNode {
                name: node.name,
                mesh: tile.mesh,
                extras,
                attributes,
            }
        })
        .collect();
    io::write_glb(&a.out, &out_nodes)
        .with_context(|| format!("cannot write {}", a.out.display()))?;
    let write_ms = ms(start);

    let meshes: Vec<Value> = out_nodes
        .iter()
        .enumerate()
        .map(|(i, n)| match outcome.tiles.iter().find(|t| t.tile == i) {
            Some(t) => json!({
                "name": n.name, "touched": true,
                "vertices_before": t.vertices_before, "vertices_after": t.vertices_after,
                "triangles_before": t.triangles_before, "triangles_after": t.triangles_after,
                "vertices_in_radius": t.vertices_in_radius, "vertices_moved": t.vertices_moved,
                "budget_reached": t.budget_reached,
            }),
            None => json!({
                "name": n.name, "touched": false,
                "vertices_before": n.mesh.positions.len(), "vertices_after": n.mesh.positions.len(),
                "triangles_before": n.mesh.indices.len(), "triangles_after": n.mesh.indices.len(),
                "vertices_in_radius": 0, "vertices_moved": 0, "budget_reached": false,
            }),
        })
        .collect();
    if let Some(path) = &a.report {
        let p = options.profile;
        let doc = json!({
            "input": a.input.display().to_string(),
            "crater": {
                "at": a.at.to_array(), "radius": a.radius, "up": a.up.name(),
                "depth": p.depth(a.radius), "lip_radius": p.lip_radius(a.radius),
                "lip_clamp": p.lip_clamp(a.radius), "max_vertices": a.max_vertices,
                "max_edge": outcome.max_edge, "rounds": outcome.rounds,
                "vertices_required": outcome.vertices_required,
                "vertices_in_radius": outcome.vertices_in_radius,
                "budget_reached": outcome.budget_reached,
            },
            "meshes": meshes,
            // total = preparation (spatial grid) + refinement + deformation; no file I/O.
            "timings_ms": {
                "total": prepare_ms + crater_ms, "prepare": prepare_ms, "crater": crater_ms,
                "load": load_ms, "write": write_ms,
            },
        });
        write_json(path, &doc)?;
    }
    steps.finish();
    let changed = outcome.tiles.len();
    let added: usize = outcome
        .tiles
        .iter()
        .map(|t| t.vertices_after - t.vertices_before)
        .sum();
    println!(
        "{}: crater r = {} m touched {changed} of {} meshes, +{added} vertices, {} in the radius, {:.2} ms -> {}",
        a.input.display(),
        a.radius,
        out_nodes.len(),
        outcome.vertices_in_radius,
        prepare_ms + crater_ms,
        a.out.display()
    );
    if outcome.budget_reached {
        let names: Vec<&str> = outcome
            .tiles
            .iter()
            .filter(|t| t.budget_reached)
            .map(|t| out_nodes[t.tile].name.as_str())
            .collect();
        println!(
            "note: the vertex budget ({}) bound in {}; the longest edges nearest the centre were split first",
            a.max_vertices,
            names.join(", ")
        );
    }
    Ok(())
}

fn stored_up(extras: Option<&Value>) -> Option<UpAxis> {
    UpAxis::parse(extras?.get("shardfall_ground")?.get("up")?.as_str()?)
}

fn run_heightfield(a: &CraterArgs) -> anyhow::Result<()> {
    let options = a.options();
    options.validate()?;
    if a.up != UpAxis::PosY {
        return Err(crate::UsageError("heightfields are always +y up; drop --up".into()).into());
    }
    let mut steps = Steps::new(3);
    steps.step(format!("loading {}", a.input.display()));
    let start = Instant::now();
    let mut hf = Heightfield::load(&a.input)?;
    let load_ms = ms(start);
    steps.step(format!("crater on a {}×{} grid", hf.cols, hf.rows));
    let start = Instant::now();
    let outcome = hf.crater(a.at, a.radius, &options.profile)?;
    let crater_ms = ms(start);
    steps.step(format!("writing {}", a.out.display()));
    let start = Instant::now();
    if is_png(&a.out) {
        hf.save(&a.out)?;
    } else {
        let mut attributes = VertexAttributes::new();
        attributes.insert(
            DISPLACEMENT_ATTRIBUTE.into(),
            hf.displacement.iter().map(|&d| d as f32).collect(),
        );
        let stem = a
            .input
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("heightfield");
        let node = OutputNode {
            name: stem.to_string(),
            mesh: hf.to_mesh(),
            extras: json!({
                "shardfall_ground": { "up": "+y" },
                "shardfall": { "source": stem, "terrain": "ground", "released": Value::Null, "volume": Value::Null },
            }),
            attributes,
        };
        io::write_glb(&a.out, &[node])
            .with_context(|| format!("cannot write {}", a.out.display()))?;
    }
    let write_ms = ms(start);
    if let Some(path) = &a.report {
        let n = hf.cols * hf.rows;
        let doc = json!({
            "input": a.input.display().to_string(),
            "crater": { "at": a.at.to_array(), "radius": a.radius, "up": "+y" },
            "meshes": [{
                "name": "heightfield", "touched": outcome.nodes_moved > 0,
                "vertices_before": n, "vertices_after": n,
                "vertices_in_radius": outcome.nodes_in_radius, "vertices_moved": outcome.nodes_moved,
                "budget_reached": false,
            }],
            "timings_ms": { "total": crater_ms, "crater": crater_ms, "load": load_ms, "write": write_ms },
        });
        write_json(path, &doc)?;
    }
    steps.finish();
    println!(
        "{}: crater r = {} m moved {} grid nodes ({} in the radius), {:.2} ms -> {}",
        a.input.display(),
        a.radius,
        outcome.nodes_moved,
        outcome.nodes_in_radius,
        crater_ms,
        a.out.display()
    );
    Ok(())
}
