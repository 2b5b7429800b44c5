//! Support graph and contact benchmarks, fixed graphs and seeds.
//!
//! - `release/*`: one piece removed, then `release_unsupported`, on graphs of about 10k
//!   pieces: a wall of 100 × 100 pieces (4-neighbour bonds, bottom row anchored) losing a
//!   piece in its middle or at a top corner, and the wall losing a whole row at mid height
//!   (5,000 pieces released); a block of 22 × 22 × 21 pieces (6-neighbour bonds, bottom
//!   layer anchored) losing its centre. `islands/*` is the full recomputation on the
//!   same graphs, for comparison. The graph is cloned outside the timed part.
//! - `contact_bonds/bunny_64`: the 64-cell concrete fracture (seed 7) of
//!   `meshes/stanford-bunny-closed.obj` from `../shared/data` (or `$SHARDFALL_DATA`,
//!   skipped when absent), every fragment against every other.
//!
//! Run: `cargo bench -p shardfall --bench graph`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BatchSize, Criterion};
use shardfall::clip::{FractureOptions, Fracturer};
use shardfall::graph::{contact_bonds, SupportGraph};
use shardfall::mesh::{io, Mesh};
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;

/// `$SHARDFALL_DATA`, else `shared/data` beside the clone.
fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

/// A grid of pieces `x + nx * (y + ny * z)`, bonded to their axis neighbours, the
/// `y == 0` layer anchored.
fn grid(nx: u32, ny: u32, nz: u32) -> SupportGraph {
    let id = |x: u32, y: u32, z: u32| x + nx * (y + ny * z);
    let mut g = SupportGraph::new();
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                g.add_piece(id(x, y, z), y == 0).unwrap();
                if x > 0 {
                    g.add_bond(id(x - 1, y, z), id(x, y, z), 1.0).unwrap();
                }
                if y > 0 {
                    g.add_bond(id(x, y - 1, z), id(x, y, z), 1.0).unwrap();
                }
                if z > 0 {
                    g.add_bond(id(x, y, z - 1), id(x, y, z), 1.0).unwrap();
                }
            }
        }
    }
    assert!(g.release_unsupported().is_empty());
    g
}

fn release(c: &mut Criterion) {
    let wall = grid(100, 100, 1);
    let block = grid(22, 22, 21);
    let cases: Vec<(&str, &SupportGraph, Vec<u32>, usize)> = vec![
        ("wall_middle", &wall, vec![50 + 100 * 50], 0),
        ("wall_top_corner", &wall, vec![99 + 100 * 99], 0),
        (
            "wall_row",
            &wall,
            (0..100).map(|x| x + 100 * 50).collect(),
            4900,
        ),
        ("block_centre", &block, vec![11 + 22 * (11 + 22 * 10)], 0),
    ];
    let mut group = c.benchmark_group("release");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (name, graph, remove, falls) in &cases {
        group.bench_function(*name, |b| {
            b.iter_batched(
                || (*graph).clone(),
                |mut g| {
                    for &id in remove {
                        g.remove_piece(id).unwrap();
                    }
                    let released = g.release_unsupported();
                    assert_eq!(released.len(), *falls);
                    g
                },
                BatchSize::LargeInput,
            );
        });
    }
    group.finish();
    let mut group = c.benchmark_group("islands");
    group
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (name, graph) in [("wall", &wall), ("block", &block)] {
        group.bench_function(name, |b| b.iter(|| graph.islands().len()));
    }
    group.finish();
}

fn contact(c: &mut Criterion) {
    let Some(dir) = data_dir() else {
        eprintln!("shared data not found: contact_bonds skipped");
        return;
    };
    let mesh = match io::load_merged(&dir.join("meshes/stanford-bunny-closed.obj")) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("skipping contact_bonds: {e}");
            return;
        }
    };
    let (lo, hi) = mesh.bounds().unwrap();
    let diag = (hi - lo).length();
    let pattern = Pattern::concrete(64, 7, SitePacking::Uniform).unwrap();
    let placement = Placement::random(7, (lo + hi) * 0.5, 0.6 * diag);
    let set = Fracturer::new()
        .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
        .unwrap();
    let meshes: Vec<&Mesh> = set.fragments.iter().map(|f| &f.mesh).collect();
    let tol = 1e-9 * diag;
    let found = contact_bonds(&meshes, &meshes, tol);
    let triangles: usize = meshes.iter().map(|m| m.triangle_count()).sum();
    eprintln!(
        "bunny_64: {} fragments, {triangles} triangles, {} bonds, {} found each way",
        meshes.len(),
        set.bonds.len(),
        found.iter().filter(|b| b.0 < b.1).count()
    );
    let mut group = c.benchmark_group("contact_bonds");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    group.bench_function("bunny_64", |b| {
        b.iter(|| contact_bonds(&meshes, &meshes, tol).len());
    });
    group.finish();
}

// Written out rather than with `criterion_group!`, whose generated `pub fn` has no docs.
fn main() {
    let mut c = Criterion::default().configure_from_args();
    release(&mut c);
    contact(&mut c);
    c.final_summary();
}
