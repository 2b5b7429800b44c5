//! Winding-number benchmarks: tree build time and queries per second.
//!
//! Meshes: the open 69k-triangle Stanford bunny scan with holes
//! (`problem/stanford_bunny_scan_holes_69k.obj`) and the closed 28k bunny
//! (`meshes/stanford-bunny-closed.obj`) from `../shared/data` (or `$SHARDFALL_DATA`),
//! skipped when absent, and an icosphere of 20k triangles built in code. Queries: 4096
//! points drawn (seed 7) uniformly in the mesh bounds grown by 10 % on each side, so
//! they mix near-surface and far points like the cap and cell-corner queries of the
//! fracture path. `exact` is the brute-force reference on 64 of those points.
//!
//! Run: `cargo bench -p shardfall --bench winding`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput};
use glam::DVec3;
use shardfall::math::rng::Rng;
use shardfall::mesh::{io, primitives, Mesh};
use shardfall::winding::WindingNumber;

/// `$SHARDFALL_DATA`, else `shared/data` beside the clone.
fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

fn meshes() -> Vec<(&'static str, Mesh)> {
    let mut out = vec![("icosphere_20k", primitives::icosphere(5, 1.0))];
    let Some(dir) = data_dir() else {
        eprintln!("shared data not found: bunnies skipped");
        return out;
    };
    for (name, file) in [
        (
            "bunny_scan_holes_69k",
            "problem/stanford_bunny_scan_holes_69k.obj",
        ),
        ("bunny_closed_28k", "meshes/stanford-bunny-closed.obj"),
    ] {
        match io::load_merged(&dir.join(file)) {
            Ok(m) => out.push((name, m)),
            Err(e) => eprintln!("skipping {file}: {e}"),
        }
    }
    out
}

fn queries(mesh: &Mesh, n: usize) -> Vec<DVec3> {
    let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ONE));
    let pad = (hi - lo) * 0.1;
    let (lo, hi) = (lo - pad, hi + pad);
    let mut rng = Rng::new(7);
    (0..n)
        .map(|_| {
            DVec3::new(
                rng.range(lo.x, hi.x),
                rng.range(lo.y, hi.y),
                rng.range(lo.z, hi.z),
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let meshes = meshes();
    let mut build = c.benchmark_group("winding_build");
    build
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for (name, mesh) in &meshes {
        build.throughput(Throughput::Elements(mesh.triangle_count() as u64));
        build.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| WindingNumber::new(mesh).unwrap());
        });
    }
    build.finish();

    let mut query = c.benchmark_group("winding_query");
    query
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for (name, mesh) in &meshes {
        let wn = WindingNumber::new(mesh).unwrap();
        let pts = queries(mesh, 4096);
        query.throughput(Throughput::Elements(pts.len() as u64));
        query.bench_function(BenchmarkId::new("fast", name), |b| {
            b.iter(|| wn.at_many(&pts));
        });
        let few = &pts[..64];
        query.throughput(Throughput::Elements(few.len() as u64));
        query.bench_function(BenchmarkId::new("exact", name), |b| {
            b.iter(|| few.iter().map(|&p| wn.exact_at(p)).sum::<f64>());
        });
    }
    query.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
