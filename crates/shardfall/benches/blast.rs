//! One blast on a building of the Delft tile (`city/delft_lod1_tile.glb`, skipped when the
//! shared data is absent), end to end through `World::blast`: overlap query over the
//! tile's 570 objects, repair and fracture of the building (LoD1: open at the bottom),
//! response (support graph, impulses), support release and the lifecycle budget.
//!
//! The building is the `Building/` node with the most triangles; the blast sits at its
//! centre with a radius of half its horizontal extent; the world seed is fixed. Each
//! iteration starts from a fresh world (setup not timed). Before the criterion group,
//! 11 runs print the median of each stage (`BlastReport::timings_ms`).
//!
//! Run: `cargo bench -p shardfall --bench blast`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BatchSize, Criterion};
use glam::DVec3;
use shardfall::backend::BallisticBackend;
use shardfall::blast::{Blast, BlastTimings, World, WorldOptions};
use shardfall::mesh::io;
use shardfall::scene::{Scene, SceneObject, TerrainInfo, TerrainType};

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

/// The tile as a scene (buildings classified by their node names) and the blast.
fn delft(dir: &std::path::Path) -> Option<(Scene, Blast, String, usize)> {
    let nodes = io::load(&dir.join("city/delft_lod1_tile.glb")).ok()?;
    let mut objects = Vec::new();
    let mut best: Option<(usize, usize)> = None;
    for (i, n) in nodes.into_iter().enumerate() {
        let info = n
            .name
            .starts_with("Building/")
            .then(|| TerrainInfo::new(TerrainType::Building));
        if info.is_some() && best.is_none_or(|(_, t)| n.mesh.triangle_count() > t) {
            best = Some((i, n.mesh.triangle_count()));
        }
        objects.push(SceneObject::new(n.name, n.mesh, info));
    }
    let (i, triangles) = best?;
    let (lo, hi) = objects[i].bounds()?;
    let extent = (hi - lo).x.max((hi - lo).z);
    let blast = Blast::new((lo + hi) * 0.5, 0.5 * extent);
    let name = objects[i].name.clone();
    Some((Scene { objects }, blast, name, triangles))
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
    let mut fragments = 0;
    let mut hit = 0;
    for _ in 0..11 {
        let (mut w, mut b) = world(&scene);
        let r = w.blast(&blast, &mut b).expect("the blast is valid");
        fragments = r.fragments;
        hit = r.objects_hit;
        runs.push(r.timings_ms);
    }
    let stage = |f: fn(&BlastTimings) -> f64| median(runs.iter().map(f).collect());
    eprintln!(
        "delft blast on {name} ({triangles} triangles, radius {:.1} m): {hit} objects hit, {fragments} fragments",
        blast.radius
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
