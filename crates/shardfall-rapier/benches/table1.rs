//! The paper's Table 1 on real data: 25 buildings of the Delft LoD1 tile destroyed, frame
//! cost with the lifecycle on (the defaults: small pieces expire after 4 s, at most 200 large
//! dynamic pieces) against keeping every piece (`LifecycleOptions::disabled()`).
//!
//! The 25 buildings with the largest footprints each take one blast (centre 40 % up the
//! building, radius 0.35 × its smaller horizontal extent, power 1), one every 2 frames from
//! t = 0.5 s; the run lasts [`SECONDS`] at 60 Hz on `RapierBackend` as `shardfall simulate`
//! makes it (one hull per piece), single-threaded. A frame is `World::step` (Rapier's step
//! plus the lifecycle) and, on blast frames, the blasts: the same sample as `simulate`'s
//! `step_ms`.
//!
//! First the run-through, printed as a table per configuration: fragments made, pieces
//! alive and dynamic at the end, frame median / p95 / max over the whole run and over the
//! settled window (from [`WINDOW_FROM`] s, past every small piece's expiry). Then criterion
//! times frames from the state the run-through ends in (`table1/<config>/frame`).
//!
//! Needs `../shared/data/city/delft_lod1_tile.glb`; prints a notice and does nothing
//! without it. Run: `cargo bench -p shardfall-rapier --bench table1`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::Criterion;
use glam::DVec3;
use shardfall::blast::{Blast, World, WorldOptions};
use shardfall::lifecycle::LifecycleOptions;
use shardfall::scene::{self, Classification, Scene, TerrainType};
use shardfall_rapier::{RapierBackend, RapierOptions};

const FPS: f64 = 60.0;
/// Simulated seconds of the run-through.
const SECONDS: f64 = 10.0;
/// Start of the settled window, seconds.
const WINDOW_FROM: f64 = 6.0;
const BUILDINGS: usize = 25;

fn delft() -> Option<Scene> {
    let path = shardfall_testkit::require_data("city/delft_lod1_tile.glb")?;
    let classes = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/classes/delft.json");
    let classes = Classification::load(&classes).expect("assets/classes/delft.json");
    Some(scene::load(&path, Some(&classes)).expect("the Delft tile loads"))
}

/// One blast per building, the largest footprints first, with its frame.
fn blasts(scene: &Scene) -> Vec<(usize, Blast)> {
    let mut buildings: Vec<(f64, DVec3, DVec3)> = scene
        .objects
        .iter()
        .filter(|o| o.info.is_some_and(|i| i.terrain == TerrainType::Building))
        .filter_map(|o| o.bounds())
        .map(|(lo, hi)| ((hi.x - lo.x) * (hi.z - lo.z), lo, hi))
        .collect();
    buildings.sort_by(|a, b| b.0.total_cmp(&a.0));
    buildings
        .iter()
        .take(BUILDINGS)
        .enumerate()
        .map(|(i, &(_, lo, hi))| {
            let at = DVec3::new(
                (lo.x + hi.x) * 0.5,
                lo.y + 0.4 * (hi.y - lo.y),
                (lo.z + hi.z) * 0.5,
            );
            let radius = 0.35 * (hi - lo).x.min((hi - lo).z);
            (30 + 2 * i, Blast::new(at, radius))
        })
        .collect()
}

fn backend() -> RapierBackend {
    let mut options = RapierOptions::default();
    options.decomposition = false;
    if std::env::var("TABLE1_NO_OVERLAPS").is_ok() {
        options.ignore_initial_overlaps = false;
    }
    RapierBackend::new(options)
}

struct Run {
    world: World,
    backend: RapierBackend,
    /// Milliseconds per frame.
    frames: Vec<f64>,
    fragments: usize,
    peak_dynamic: usize,
    expired: usize,
    broken: usize,
}

fn run(scene: Scene, blasts: &[(usize, Blast)], lifecycle: LifecycleOptions, label: &str) -> Run {
    let options = WorldOptions::default()
        .with_lifecycle(lifecycle)
        .with_seed(1);
    let mut world = World::new(scene, options).expect("world");
    world.prepare().expect("patterns");
    let mut backend = backend();
    world.attach(&mut backend);
    let dt = 1.0 / FPS;
    let count = (SECONDS * FPS).round() as usize;
    let mut run = Run {
        frames: Vec::with_capacity(count),
        fragments: 0,
        peak_dynamic: 0,
        expired: 0,
        broken: 0,
        world,
        backend,
    };
    for frame in 0..count {
        let t = Instant::now();
        for (_, blast) in blasts.iter().filter(|(f, _)| *f == frame) {
            let report = run.world.blast(blast, &mut run.backend).expect("blast");
            run.fragments += report.fragments;
        }
        let step = run.world.step(dt, &mut run.backend);
        run.frames.push(t.elapsed().as_secs_f64() * 1e3);
        run.expired += step.expired;
        run.broken += step.broken;
        run.peak_dynamic = run.peak_dynamic.max(dynamic(&run.world));
        if frame % 60 == 59 {
            eprintln!(
                "  {label}: {:>4.1} s, {} dynamic, {} awake, last frame {:.2} ms (Rapier {:.2} ms), {} bodies, {} frozen ({} freezes, {} thaws)",
                (frame + 1) as f64 * dt,
                dynamic(&run.world),
                run.backend.counters().awake_bodies,
                run.frames[frame],
                run.backend.counters().last_step.as_secs_f64() * 1e3,
                run.backend.counters().bodies,
                run.backend.counters().frozen_bodies,
                run.backend.counters().freezes,
                run.backend.counters().thaws,
            );
        }
    }
    run
}

fn dynamic(world: &World) -> usize {
    world
        .pieces()
        .filter(|p| p.state == shardfall::blast::PieceState::Dynamic)
        .count()
}

fn stats(samples: &[f64]) -> (f64, f64, f64) {
    let mut s = samples.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.95), s[s.len() - 1])
}

fn report(label: &str, run: &Run) -> f64 {
    let window = (WINDOW_FROM * FPS) as usize;
    let (m, p95, max) = stats(&run.frames);
    let (wm, wp95, wmax) = stats(&run.frames[window..]);
    println!(
        "table1/{label}: {} fragments, peak {} dynamic, at the end {} pieces ({} dynamic), \
         {} expired, {} broken",
        run.fragments,
        run.peak_dynamic,
        run.world.pieces().count(),
        dynamic(&run.world),
        run.expired,
        run.broken
    );
    println!(
        "table1/{label}: frame ms, whole run median {m:.2} p95 {p95:.2} max {max:.1}; \
         from {WINDOW_FROM} s median {wm:.2} p95 {wp95:.2} max {wmax:.1}"
    );
    wm
}

fn main() {
    let Some(scene) = delft() else {
        return;
    };
    let plan = blasts(&scene);
    // `TABLE1_ONLY=on` or `=off`: the run-through of one configuration, no criterion.
    if let Ok(only) = std::env::var("TABLE1_ONLY") {
        let life = if only == "off" {
            LifecycleOptions::disabled()
        } else {
            LifecycleOptions::default()
        };
        let r = run(scene, &plan, life, &only);
        report(&only, &r);
        return;
    }
    let on = run(
        scene.clone(),
        &plan,
        LifecycleOptions::default(),
        "lifecycle_on",
    );
    let off = run(scene, &plan, LifecycleOptions::disabled(), "lifecycle_off");
    let on_median = report("lifecycle_on", &on);
    let off_median = report("lifecycle_off", &off);
    let whole = stats(&off.frames).0 / stats(&on.frames).0;
    println!(
        "table1: keeping every piece costs {:.1}x the lifecycle per frame from {WINDOW_FROM} s \
         (medians), {whole:.1}x over the whole run",
        off_median / on_median
    );

    let mut c = Criterion::default()
        .configure_from_args()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (label, mut r) in [("lifecycle_on", on), ("lifecycle_off", off)] {
        let dt = 1.0 / FPS;
        c.bench_function(&format!("table1/{label}/frame"), |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    r.world.step(dt, &mut r.backend);
                }
                t.elapsed()
            });
        });
    }
    c.final_summary();
}
