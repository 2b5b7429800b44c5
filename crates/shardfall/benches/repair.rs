//! Repair benchmarks on fixed real meshes from `../shared/data/problem/` (or
//! `$SHARDFALL_DATA/problem`), skipped when the data is absent, and on a fixed
//! generated case: an icosphere of 20k triangles with every 97th triangle removed.
//!
//! Run: `cargo bench -p shardfall --bench repair`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::Criterion;
use shardfall::mesh::{io, primitives, Mesh};
use shardfall::repair::{repair, RepairOptions};

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

fn meshes() -> Vec<(String, Mesh)> {
    let mut out = Vec::new();
    let mut sphere = primitives::icosphere(5, 1.0);
    let mut t = 0;
    sphere.indices.retain(|_| {
        t += 1;
        t % 97 != 0
    });
    sphere.surfaces.truncate(sphere.indices.len());
    out.push(("icosphere_20k_holes".to_string(), sphere));
    match data_dir() {
        Some(dir) => {
            for file in [
                "problem/stanford_bunny_scan_holes_69k.obj",
                "problem/lionstatue_open_badwinding.obj",
                "problem/cycloidal_nonmanifold.ply",
                "problem/bunny_trimesh_defects.ply",
                "meshes/stanford-bunny-closed.obj",
            ] {
                match io::load_merged(&dir.join(file)) {
                    Ok(m) => out.push((file.to_string(), m)),
                    Err(e) => eprintln!("skipping {file}: {e}"),
                }
            }
        }
        None => eprintln!("skipping the real meshes: shared data not found"),
    }
    out
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(20)
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    let opts = RepairOptions::default();
    let mut group = c.benchmark_group("repair");
    for (name, mesh) in meshes() {
        group.bench_function(name, |b| {
            b.iter(|| repair(&mesh, &opts).map(|r| r.1.triangles_out))
        });
    }
    group.finish();
    c.final_summary();
}
