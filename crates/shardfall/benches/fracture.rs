//! Fracture and pattern-generation benchmarks on fixed meshes with fixed seeds.
//!
//! Meshes: icospheres of 20k, 80k and 320k triangles, the closed Stanford bunny and a
//! building, from `../shared/data/meshes` (or `$SHARDFALL_DATA/meshes`); the icospheres
//! fall back to `primitives::icosphere` when the data is absent, the others are skipped.
//! Each is cut by a concrete pattern of 16, 64 and 256 cells (seed 7), placed by
//! `Placement::random(7, centre, radius)` at the centre of the mesh's bounds with
//! `radius = 0.5 × half the bounds diagonal`: the blast ball spans the inner half of
//! the mesh (about two thirds of a sphere's volume), so most cells touch the mesh and
//! the unbounded outer cells take the rest. `benches/manifold_compare.py --bench` times
//! manifold3d on the same cases.
//!
//! Each case is timed twice: `CELLS` is the one-shot `Fracturer::fracture` (validation and
//! the closedness analysis of the mesh on every call), `prepared/CELLS` is
//! `Fracturer::fracture_prepared` on a `PreparedMesh` made once outside the timing (the
//! same output; what an engine that loads an object once and blasts it often pays).
//!
//! Run: `cargo bench -p shardfall --bench fracture` (a few minutes).

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion};
use glam::DVec3;
use shardfall::clip::{FractureOptions, Fracturer, PreparedMesh};
use shardfall::mesh::{io, primitives, Mesh};
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;

const SEED: u64 = 7;
const CELLS: [usize; 3] = [16, 64, 256];

/// `$SHARDFALL_DATA`, else `shared/data` beside the clone.
fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

/// The benchmark meshes: name and mesh.
fn meshes() -> Vec<(&'static str, Mesh)> {
    let data = data_dir();
    let load = |file: &str| -> Option<Mesh> {
        let path = data.as_ref()?.join("meshes").join(file);
        match io::load_merged(&path) {
            Ok(m) => Some(m),
            Err(e) => {
                eprintln!("skipping {}: {e}", path.display());
                None
            }
        }
    };
    if data.is_none() {
        eprintln!("shared data not found: icospheres built in code, bunny and building skipped");
    }
    let mut out = Vec::new();
    for (name, file, level) in [
        ("icosphere_20k", "icosphere_s5.ply", 5),
        ("icosphere_80k", "icosphere_s6.ply", 6),
        ("icosphere_320k", "icosphere_s7.ply", 7),
    ] {
        out.push((
            name,
            load(file).unwrap_or_else(|| primitives::icosphere(level, 1.0)),
        ));
    }
    for (name, file) in [
        ("bunny", "stanford-bunny-closed.obj"),
        ("building", "building.ply"),
    ] {
        if let Some(m) = load(file) {
            out.push((name, m));
        }
    }
    out
}

/// The placement rule of the benchmarks (see the module docs).
fn placement(mesh: &Mesh) -> Placement {
    let (lo, hi) = mesh
        .bounds()
        .unwrap_or((DVec3::splat(-1.0), DVec3::splat(1.0)));
    Placement::random(SEED, (lo + hi) * 0.5, 0.5 * (hi - lo).length() * 0.5)
}

fn fracture(c: &mut Criterion) {
    let options = FractureOptions::default();
    for (name, mesh) in meshes() {
        let mut group = c.benchmark_group(format!("fracture/{name}"));
        group
            .sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2));
        let place = placement(&mesh);
        let prepared = match PreparedMesh::new(&mesh) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("skipping fracture/{name}: {e}");
                continue;
            }
        };
        // One cutter for the whole group: its caches are part of what is measured.
        let mut fracturer = Fracturer::new();
        for cells in CELLS {
            let pattern =
                Pattern::concrete(cells, SEED, SitePacking::Uniform).expect("valid pattern");
            if let Err(e) = fracturer.fracture(&mesh, &pattern, &place, &options) {
                eprintln!("skipping fracture/{name}/{cells}: {e}");
                continue;
            }
            group.bench_with_input(
                BenchmarkId::from_parameter(cells),
                &pattern,
                |b, pattern| {
                    b.iter(|| {
                        fracturer
                            .fracture(&mesh, pattern, &place, &options)
                            .map(|s| s.fragments.len())
                    });
                },
            );
            group.bench_with_input(
                BenchmarkId::new("prepared", cells),
                &pattern,
                |b, pattern| {
                    b.iter(|| {
                        fracturer
                            .fracture_prepared(&prepared, pattern, &place, &options)
                            .map(|s| s.fragments.len())
                    });
                },
            );
        }
        group.finish();
    }
}

fn patterns(c: &mut Criterion) {
    let mut group = c.benchmark_group("pattern/concrete");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for cells in [64, 256] {
        group.bench_with_input(BenchmarkId::from_parameter(cells), &cells, |b, &cells| {
            b.iter(|| Pattern::concrete(cells, SEED, SitePacking::Uniform).map(|p| p.len()));
        });
    }
    group.finish();
}

// Written out rather than with `criterion_group!`, whose generated `pub fn` has no docs.
fn main() {
    let mut c = Criterion::default().configure_from_args();
    fracture(&mut c);
    patterns(&mut c);
    c.final_summary();
}
