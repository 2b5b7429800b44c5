//! `shardfall demo`: the built-in scene (terrain, buildings with rooms, trees with two
//! LODs) under a scripted sequence of blasts, simulated on Rapier and written as an
//! animated glb with a report.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use serde_json::json;
use shardfall::blast::Scenario;
use shardfall::lifecycle::LifecycleOptions;
use shardfall::scene::default::{default_blasts, default_scene, DefaultSceneOptions};

use crate::fracture::write_json;
use crate::simulate::{report_doc, simulate, summary, Backend};

/// Arguments of `shardfall demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder for `scene.glb` and `report.json`.
    #[arg(long, default_value = "shardfall-demo")]
    out: PathBuf,
    /// Seconds to simulate.
    #[arg(long, default_value_t = 8.0)]
    seconds: f64,
    /// The physics engine.
    #[arg(long, value_enum, default_value = "rapier")]
    backend: Backend,
}

/// Runs the subcommand.
pub fn run(a: &DemoArgs) -> anyhow::Result<()> {
    let options = DefaultSceneOptions::default();
    let scene = default_scene(&options);
    let blasts = default_blasts(&options);
    let last = blasts.iter().map(|b| b.time).fold(0.0, f64::max);
    let scenario = Scenario {
        seconds: a.seconds.max(last + 0.5),
        fps: 60.0,
        blasts,
        lifecycle: LifecycleOptions::default(),
        seed: Some(7),
    };
    scenario
        .validate()
        .map_err(|e| crate::UsageError(e.to_string()))?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let glb = a.out.join("scene.glb");
    let outcome = simulate(
        scene,
        &scenario,
        a.backend,
        false,
        30.0,
        &glb,
        "shardfall demo",
    )?;
    let doc = report_doc(&outcome, json!({ "scenario": scenario }))?;
    let report = a.out.join("report.json");
    write_json(&report, &doc)?;
    println!(
        "shardfall demo: the built-in scene, {} blasts, {} s",
        scenario.blasts.len(),
        scenario.seconds
    );
    for line in summary(&outcome) {
        println!("  {line}");
    }
    println!("wrote {} and {}", glb.display(), report.display());
    Ok(())
}
