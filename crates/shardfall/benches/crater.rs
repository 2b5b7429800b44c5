//! Crater benchmarks on the shared terrain (fixed craters, no randomness): the coarse DEM
//! tiles (refinement from 3 km and 600 m triangles), the 64×64 DEM tile, the full 275k
//! DEM (with a budget large enough to refine it) and the 58 Mars photogrammetry tiles
//! (a crater across a tile seam), and a 64,000-vertex crop of the full DEM (256 × 250
//! samples; no shared file is near the 65k-vertex tile size of the issue, so it is cut
//! out of the full DEM in memory, by the same box in `crater_compare.py`). Per case: `prepare` (building the prepared `Ground`:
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

/// Horizontal crop box `[x0, z0, x1, z1]`: triangles with every corner inside are kept.
type Crop = Option<[f64; 4]>;

/// name, file, crater centre, radius, vertex budget, crop. Shared with crater_compare.py.
type Case = (&'static str, &'static str, [f64; 3], f64, usize, Crop);

const CASES: [Case; 6] = [
    (
        "dem_stride32",
        "jacksboro_dem_coarse_stride32.glb",
        [15000.0, 0.0, 15000.0],
        8.0,
        65_534,
        None,
    ),
    (
        "dem_stride8",
        "jacksboro_dem_coarse_stride8.glb",
        [15000.0, 0.0, 15000.0],
        8.0,
        65_534,
        None,
    ),
    (
        "dem_tile64",
        "jacksboro_dem_tile64.glb",
        [13590.0, 0.0, 12200.0],
        8.0,
        65_534,
        None,
    ),
    (
        "dem_full_275k",
        "jacksboro_dem_full_275k.glb",
        [15000.0, 0.0, 15000.0],
        8.0,
        1_000_000,
        None,
    ),
    (
        "mars_58_tiles",
        "mars_landform_q0_fullres.glb",
        [74.85, 55.0, -19.4],
        8.0,
        65_534,
        None,
    ),
    (
        "dem_crop_64k",
        "jacksboro_dem_full_275k.glb",
        [15000.0, 0.0, 15000.0],
        8.0,
        65_534,
        Some([5400.0, 3200.0, 24500.0, 26300.0]),
    ),
];

/// Keeps the triangles whose corners all lie in the horizontal (x, z) box, then drops
/// the vertices no triangle uses (vertex order kept).
fn crop(mut m: Mesh, b: [f64; 4]) -> Mesh {
    let inside = |p: glam::DVec3| p.x >= b[0] && p.x <= b[2] && p.z >= b[1] && p.z <= b[3];
    let keep: Vec<bool> = m
        .indices
        .iter()
        .map(|t| t.iter().all(|&i| inside(m.positions[i as usize])))
        .collect();
    let mut k = keep.iter();
    m.indices.retain(|_| *k.next().unwrap_or(&false));
    let mut k = keep.iter();
    m.surfaces.retain(|_| *k.next().unwrap_or(&false));
    m.compact();
    m
}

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
    for (name, file, at, r, budget, crop_box) in CASES {
        let path = data.join("terrain").join(file);
        let meshes: Vec<Mesh> = match io::load(&path) {
            Ok(n) => n
                .into_iter()
                .map(|n| match crop_box {
                    Some(b) => crop(n.mesh, b),
                    None => n.mesh,
                })
                .collect(),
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
