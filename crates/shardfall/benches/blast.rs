//! One blast on a building of the Delft tile (`city/delft_lod1_tile.glb`, skipped when the
//! shared data is absent), end to end through `World::blast`: overlap query over the
//! tile's 570 objects, craters, repair and fracture of the building (LoD1: open at the bottom),
//! response (support graph, impulses), support release and the lifecycle budget.
//!
//! The scene is classified by `assets/classes/delft.json` (163 buildings, 224 ground
//! objects, scenery); the blast is on the building nearest the tile's centre (see
//! `delft`), so it also craters the ground objects it meets; the world seed is fixed. Each
//! iteration starts from a fresh world whose pattern complexes are prepared
//! (`World::prepare`, as at load time; setup not timed). Before the criterion group,
//! 11 runs print the median of each stage (`BlastReport::timings_ms`).
//!
//! Run: `cargo bench -p shardfall --bench blast`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BatchSize, Criterion};
use glam::DVec3;
use shardfall::backend::BallisticBackend;
use shardfall::blast::{Blast, BlastTimings, World, WorldOptions};
use shardfall::scene::{self, Classification, Scene, TerrainType};

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

/// The tile as a scene classified by `assets/classes/delft.json` (buildings, ground,
/// scenery) and the blast: on the building nearest the tile's centre among those at
/// least 10 m across, at half its height, with a radius of half its smaller horizontal
/// extent clamped to 3..10 m.
fn delft(dir: &std::path::Path) -> Option<(Scene, Blast, String, usize)> {
    let classes = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/classes/delft.json");
    let classes = Classification::load(&classes).ok()?;
    let scene = scene::load(&dir.join("city/delft_lod1_tile.glb"), Some(&classes)).ok()?;
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for o in &scene.objects {
        if let Some((a, b)) = o.bounds() {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    let centre = (lo + hi) * 0.5;
    let target = scene
        .objects
        .iter()
        .filter(|o| o.info.is_some_and(|i| i.terrain == TerrainType::Building))
        .filter_map(|o| o.bounds().map(|b| (o, b)))
        .filter(|(_, (a, b))| (*b - *a).x.min((*b - *a).z) >= 10.0)
        .min_by(|x, y| {
            let d = |b: &(DVec3, DVec3)| ((b.0 + b.1) * 0.5 - centre).length_squared();
            d(&x.1).total_cmp(&d(&y.1))
        })?;
    let (o, (a, b)) = target;
    let at = DVec3::new((a.x + b.x) * 0.5, (a.y + b.y) * 0.5, (a.z + b.z) * 0.5);
    let radius = (0.5 * (b - a).x.min((b - a).z)).clamp(3.0, 10.0);
    let name = o.name.clone();
    let triangles = o.mesh().triangle_count();
    Some((scene.clone(), Blast::new(at, radius), name, triangles))
}

fn world(scene: &Scene) -> (World, BallisticBackend) {
    let w =
        World::new(scene.clone(), WorldOptions::default().with_seed(7)).expect("the tile loads");
    let mut b = BallisticBackend::new(DVec3::Y, 0.0);
    w.attach(&mut b);
    (w, b)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let Some(dir) = data_dir() else {
        eprintln!("skipping the blast benchmark: shared data not found");
        return;
    };
    let Some((scene, blast, name, triangles)) = delft(&dir) else {
        eprintln!("skipping the blast benchmark: city/delft_lod1_tile.glb not readable");
        return;
    };
    let mut runs: Vec<BlastTimings> = Vec::new();
    let mut last = None;
    for _ in 0..11 {
        let (mut w, mut b) = world(&scene);
        let r = w.blast(&blast, &mut b).expect("the blast is valid");
        runs.push(r.timings_ms);
        last = Some(r);
    }
    let stage = |f: fn(&BlastTimings) -> f64| median(runs.iter().map(f).collect());
    let r = last.expect("eleven runs");
    eprintln!(
        "delft blast on {name} ({triangles} triangles, radius {:.1} m): {} objects hit, {} fractured, {} cratered tiles, {} fragments, {} released by blast, {} by support, {} failed",
        blast.radius, r.objects_hit, r.fractured, r.cratered, r.fragments, r.released_by_blast, r.released_by_support, r.failed.len()
    );
    eprintln!(
        "median ms: query {:.3}, crater {:.3}, tree {:.3}, fracture {:.3}, response {:.3}, support {:.3}, lifecycle {:.3}, total {:.3}",
        stage(|t| t.query),
        stage(|t| t.crater),
        stage(|t| t.tree),
        stage(|t| t.fracture),
        stage(|t| t.response),
        stage(|t| t.support),
        stage(|t| t.lifecycle),
        stage(|t| t.total),
    );

    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5))
        .configure_from_args();
    c.bench_function("blast/delft_building", |bench| {
        bench.iter_batched(
            || world(&scene),
            |(mut w, mut b)| w.blast(&blast, &mut b).expect("valid"),
            BatchSize::LargeInput,
        );
    });
    c.final_summary();
}
