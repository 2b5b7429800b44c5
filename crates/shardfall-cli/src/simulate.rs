//! `shardfall simulate`: a scene, a scenario of blasts, physics; the run as an animated
//! glb and a report.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use shardfall::backend::{BallisticBackend, PhysicsBackend};
use shardfall::blast::{run_scenario, Recorder, RunReport, Scenario, World, WorldOptions};
use shardfall::mesh::io;
use shardfall::scene::{self, Classification, Scene};
use shardfall_rapier::{RapierBackend, RapierOptions};

use crate::fracture::write_json;
use crate::UsageError;

/// Which physics engine moves the pieces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// Rapier (rigid bodies, contacts, sleeping): the reference.
    Rapier,
    /// Gravity and a floor at the scene's lowest point, no contacts (fast, for checks).
    Ballistic,
}

/// Arguments of `shardfall simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// The scene (.glb/.gltf; nodes tagged by extras or by --classes).
    pub scene: PathBuf,
    /// The scenario (JSON: seconds, fps, blasts, lifecycle).
    #[arg(long)]
    pub scenario: PathBuf,
    /// The run: the scene at the end plus the animation of everything that moved (.glb).
    #[arg(long)]
    pub out: PathBuf,
    /// Where to write the report (JSON).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// A classification file (node and material name patterns → terrain types).
    #[arg(long)]
    pub classes: Option<PathBuf>,
    /// The physics engine.
    #[arg(long, value_enum, default_value = "rapier")]
    pub backend: Backend,
    /// Animation keys per second for moving pieces.
    #[arg(long, default_value_t = 30.0)]
    pub keys_per_second: f64,
    /// Give far-from-convex pieces a convex decomposition on Rapier (off: one hull each;
    /// a decomposition costs tens of milliseconds per piece when a blast releases them).
    #[arg(long)]
    pub decomposition: bool,
}

/// What one run made.
pub struct Outcome {
    /// The scenario's report.
    pub report: RunReport,
    /// Nodes written.
    pub nodes: usize,
    /// Nodes with an animation track.
    pub animated: usize,
    /// Seconds of wall time.
    pub seconds: f64,
}

/// Runs a scenario on a scene and writes the animated glb; `label` names the run on the
/// progress bar.
pub fn simulate(
    scene: Scene,
    scenario: &Scenario,
    backend: Backend,
    decomposition: bool,
    keys_per_second: f64,
    out: &Path,
    label: &str,
) -> anyhow::Result<Outcome> {
    let start = Instant::now();
    let lowest = scene
        .objects
        .iter()
        .filter_map(|o| o.bounds())
        .map(|(lo, _)| lo.y)
        .fold(f64::INFINITY, f64::min);
    let mut options = WorldOptions::default();
    if let Some(seed) = scenario.seed {
        options = options.with_seed(seed);
    }
    let mut world = World::new(scene, options).context("cannot set up the scene")?;
    world.prepare().context("cannot prepare the patterns")?;
    let mut physics: Box<dyn PhysicsBackend> = match backend {
        Backend::Rapier => {
            let mut options = RapierOptions::default();
            options.decomposition = decomposition;
            Box::new(RapierBackend::new(options))
        }
        Backend::Ballistic => Box::new(BallisticBackend::new(
            glam::DVec3::Y,
            if lowest.is_finite() { lowest } else { 0.0 },
        )),
    };
    world.attach(physics.as_mut());
    let frames = scenario.frames() as u64;
    let bar = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(frames);
        if let Ok(style) = ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} frames ({elapsed}, eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar.set_message(label.to_string());
        bar
    } else {
        ProgressBar::hidden()
    };
    let mut recorder = Recorder::new(&world, keys_per_second);
    let report = run_scenario(
        &mut world,
        physics.as_mut(),
        scenario,
        &mut |w, b, frame, _| {
            recorder.frame(w, b);
            bar.set_position(frame as u64);
        },
    )
    .context("the scenario failed")?;
    bar.finish_and_clear();
    let (nodes, animation) = recorder.finish(&world, physics.as_ref(), true);
    let animated = animation.tracks.len();
    io::write_glb_animated(out, &nodes, &animation)
        .with_context(|| format!("cannot write {}", out.display()))?;
    Ok(Outcome {
        report,
        nodes: nodes.len(),
        animated,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The report file: the run report plus what was written.
pub fn report_doc(outcome: &Outcome, extra: Value) -> anyhow::Result<Value> {
    let mut doc = serde_json::to_value(&outcome.report).context("cannot encode the report")?;
    doc["output"] = json!({ "nodes": outcome.nodes, "animated_nodes": outcome.animated });
    doc["wall_seconds"] = json!(outcome.seconds);
    if let (Value::Object(d), Value::Object(e)) = (&mut doc, extra) {
        d.extend(e);
    }
    Ok(doc)
}

/// One line per blast and the frame cost.
pub fn summary(outcome: &Outcome) -> Vec<String> {
    let r = &outcome.report;
    let mut lines = Vec::new();
    for (i, b) in r.blasts.iter().enumerate() {
        lines.push(format!(
            "blast {} at t={:.2}s ({:.1}, {:.1}, {:.1}) r={} m: {} hit, {} cratered, {} fractured, {} fragments, {} released by blast, {} by support, {} leaf clusters, {} tree cache hits{}",
            i + 1,
            b.time,
            b.at[0],
            b.at[1],
            b.at[2],
            b.radius,
            b.objects_hit,
            b.cratered,
            b.fractured,
            b.fragments,
            b.released_by_blast,
            b.released_by_support,
            b.leaves_released,
            b.tree_cache_hits,
            if b.failed.is_empty() { String::new() } else { format!(", {} failed", b.failed.len()) },
        ));
    }
    lines.push(format!(
        "{} frames: step median {:.2} ms, p95 {:.2} ms, max {:.2} ms; {} pieces expired, {} broken; {} pieces at the end ({} dynamic)",
        r.frames, r.step_ms.median, r.step_ms.p95, r.step_ms.max, r.expired, r.broken, r.pieces, r.dynamic
    ));
    lines
}

/// Runs the subcommand.
pub fn run(a: &SimulateArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.scenario)
        .with_context(|| format!("cannot read {}", a.scenario.display()))?;
    let scenario = Scenario::from_json(&text)
        .map_err(|e| UsageError(format!("{}: {e}", a.scenario.display())))?;
    if !(a.keys_per_second.is_finite() && a.keys_per_second >= 1.0 && a.keys_per_second <= 1000.0) {
        return Err(UsageError(format!(
            "--keys-per-second must be between 1 and 1000, got {}",
            a.keys_per_second
        ))
        .into());
    }
    let classes = match &a.classes {
        Some(p) => Some(Classification::load(p).map_err(|e| UsageError(e.to_string()))?),
        None => None,
    };
    let scene = scene::load(&a.scene, classes.as_ref()).map_err(|e| UsageError(e.to_string()))?;
    let outcome = simulate(
        scene,
        &scenario,
        a.backend,
        a.decomposition,
        a.keys_per_second,
        &a.out,
        "simulating",
    )?;
    if let Some(path) = &a.report {
        let doc = report_doc(
            &outcome,
            json!({ "scene": a.scene.display().to_string(), "scenario": a.scenario.display().to_string() }),
        )?;
        write_json(path, &doc)?;
    }
    for line in summary(&outcome) {
        println!("{line}");
    }
    println!("wrote {}", a.out.display());
    Ok(())
}
