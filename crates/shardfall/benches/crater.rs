//! Crater benchmarks on the shared terrain (fixed craters, no randomness): the coarse DEM
//! tiles (refinement from 3 km and 600 m triangles), the 64×64 DEM tile, the full 275k
//! DEM (with a budget large enough to refine it) and the 58 Mars photogrammetry tiles
//! (a crater across a tile seam). Per case: `prepare` (building the prepared `Ground`:
//! validation and the spatial grid, paid once per tile set) and `crater` (refinement,
//! displacement and normals on a fresh copy of the prepared ground).
//! `benches/crater_compare.py` times the Python baselines on the same cases.
//!
//! Run: `cargo bench -p shardfall --bench crater`.

use std::path::PathBuf;

use criterion::{BatchSize, Criterion};
use glam::DVec3;
use shardfall::mesh::{io, Mesh};
use shardfall::terrain::{CraterOptions, Ground, GroundOptions};

/// name, file, crater centre, radius, vertex budget. Shared with crater_compare.py.
const CASES: [(&str, &str, [f64; 3], f64, usize); 5] = [
    (
        "dem_stride32",
        "jacksboro_dem_coarse_stride32.glb",
        [15000.0, 0.0, 15000.0],
        8.0,
        65_534,
    ),
    (
        "dem_stride8",
        "jacksboro_dem_coarse_stride8.glb",
        [15000.0, 0.0, 15000.0],
        8.0,
        65_534,
    ),
    (
        "dem_tile64",
        "jacksboro_dem_tile64.glb",
        [13590.0, 0.0, 12200.0],
        8.0,
        65_534,
    ),
    (
        "dem_full_275k",
        "jacksboro_dem_full_275k.glb",
        [15000.0, 0.0, 15000.0],
        8.0,
        1_000_000,
    ),
    (
        "mars_58_tiles",
        "mars_landform_q0_fullres.glb",
        [74.85, 55.0, -19.4],
        8.0,
        65_534,
    ),
];

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let Some(data) = data_dir() else {
        eprintln!("shared data not found: crater benchmarks skipped");
        return;
    };
    for (name, file, at, r, budget) in CASES {
        let path = data.join("terrain").join(file);
        let meshes: Vec<Mesh> = match io::load(&path) {
            Ok(n) => n.into_iter().map(|n| n.mesh).collect(),
            Err(e) => {
                eprintln!("skipping {name}: {e}");
                continue;
            }
        };
        let options = CraterOptions::default().with_max_vertices(budget);
        let at = DVec3::from_array(at);
        let prepared = Ground::from_meshes(meshes.clone(), &GroundOptions::default()).unwrap();
        let mut group = c.benchmark_group(name);
        group.sample_size(20);
        group.bench_function("prepare", |b| {
            b.iter_batched(
                || meshes.clone(),
                |m| Ground::from_meshes(m, &GroundOptions::default()).unwrap(),
                BatchSize::LargeInput,
            )
        });
        group.bench_function("crater", |b| {
            b.iter_batched(
                || prepared.clone(),
                |mut g| {
                    g.crater(at, r, &options).unwrap();
                    g
                },
                BatchSize::LargeInput,
            )
        });
        group.finish();
    }
    c.final_summary();
}
