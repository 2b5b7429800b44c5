//! Cost of one `RapierBackend::step` (1/60 s) with N debris hulls, fragments of 1 m boxes
//! fractured into 100 pieces each (one fixed pattern, seed 7), on a 40 m ground slab:
//!
//! - `step/resting/N`: the pieces were dropped from 1 m and left to settle (up to 20 s of
//!   simulated time) before timing; the line printed before it says how many are still
//!   awake, then and after 2, 4 and 6 s;
//! - `step/falling/N`: the pieces were just released 10 m up, all awake and touching their
//!   neighbours; the world is rebuilt (untimed) every 60 steps, before any piece lands;
//! - `step/released/200+300`: 300 pieces settled as for `resting`, then 200 more released on
//!   a free spot 2.5 m up: they fall, land and pile up (rebuilt every 60 steps).
//!
//! Run: `cargo bench -p shardfall-rapier --bench step`.

use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion};
use glam::DVec3;
use shardfall::backend::{DynamicBody, PhysicsBackend, Pose};
use shardfall::mesh::primitives::{box_at, cuboid};
use shardfall::prelude::*;
use shardfall_rapier::{RapierBackend, RapierOptions};

const DT: f64 = 1.0 / 60.0;
const PIECES_PER_BOX: usize = 100;

/// Fragments of a 1 m box centred at the origin (bottom at y = -0.5).
fn fragments() -> Vec<Fragment> {
    let mesh = cuboid(DVec3::splat(0.5));
    let pattern = Pattern::concrete(PIECES_PER_BOX, 7, SitePacking::Uniform).unwrap();
    let placement = Placement::random(7, DVec3::ZERO, 0.8);
    let mut set = Fracturer::new()
        .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
        .unwrap()
        .fragments;
    set.truncate(PIECES_PER_BOX);
    set
}

/// `n` pieces: copies of the fractured box on a 2 m grid, their bottoms `height` up.
fn scene(pieces: &[Fragment], n: usize, height: f64) -> RapierBackend {
    let mut physics = RapierBackend::new(RapierOptions::default());
    let ground = box_at(DVec3::new(-20.0, -1.0, -20.0), DVec3::new(20.0, 0.0, 20.0));
    physics.add_static(0, &ground, Pose::IDENTITY);
    add_boxes(&mut physics, pieces, n, height, 1, 0);
    physics
}

/// Adds `n` pieces as in [`scene`], ids from `id`, the first box at grid cell `cell`.
fn add_boxes(
    physics: &mut RapierBackend,
    pieces: &[Fragment],
    n: usize,
    height: f64,
    mut id: u32,
    cell: usize,
) {
    for b in 0..n.div_ceil(pieces.len()) {
        let c = b + cell;
        let offset = DVec3::new(
            2.0 * (c % 5) as f64 - 4.0,
            height + 0.5,
            2.0 * (c / 5) as f64 - 4.0,
        );
        for f in pieces.iter().take(n - b * pieces.len()) {
            let mesh = f.mesh.clone().translated(offset);
            let mass = f.mass.with_density(2400.0);
            physics.add_dynamic(DynamicBody {
                id,
                mesh: &mesh,
                mass: mass.mass,
                centre_of_mass: mass.centroid + offset,
                inertia: mass.inertia,
                pose: Pose::IDENTITY,
                linear_velocity: DVec3::ZERO,
                angular_velocity: DVec3::ZERO,
                debris: true,
            });
            id += 1;
        }
    }
}

/// Steps until every body sleeps (at most 20 s, at least 1 s); prints how many are awake.
fn settle(physics: &mut RapierBackend, label: &str) {
    let started = Instant::now();
    let mut steps = 0;
    let mut awake_at = [0; 3];
    while steps < 1200 && physics.counters().awake_bodies > 0 || steps < 60 {
        physics.step(DT);
        steps += 1;
        for (i, at) in [120, 240, 360].iter().enumerate() {
            if steps == *at {
                awake_at[i] = physics.counters().awake_bodies;
            }
        }
    }
    let c = physics.counters();
    eprintln!(
        "{label}: {} of {} awake after {steps} steps ({:.1} s wall); awake at 2/4/6 s: {awake_at:?}",
        c.awake_bodies,
        c.dynamic_bodies,
        started.elapsed().as_secs_f64(),
    );
}

fn bench_step(c: &mut Criterion) {
    let pieces = fragments();
    let mut group = c.benchmark_group("step");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    for n in [100, 500, 2000] {
        let mut resting = scene(&pieces, n, 1.0);
        settle(&mut resting, &format!("resting/{n}"));
        group.bench_with_input(BenchmarkId::new("resting", n), &n, |b, _| {
            b.iter(|| resting.step(DT));
        });
        drop(resting);

        group.bench_with_input(BenchmarkId::new("falling", n), &n, |b, &n| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut physics = scene(&pieces, n, 10.0);
                let mut age = 0;
                for _ in 0..iters {
                    if age == 60 {
                        physics = scene(&pieces, n, 10.0);
                        age = 0;
                    }
                    let t = Instant::now();
                    physics.step(DT);
                    total += t.elapsed();
                    age += 1;
                }
                total
            });
        });
    }

    // The frame the blast runtime cares about: 200 pieces just released 2.5 m up next to 300
    // resting ones. Every 60 steps (untimed) the 200 are removed and released again.
    let mut physics = scene(&pieces, 300, 1.0);
    settle(&mut physics, "released/200+300 (the 300)");
    group.bench_function("released/200+300", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut age = 60;
            let mut awake = 0;
            for _ in 0..iters {
                if age == 60 {
                    for id in 1000..1200 {
                        physics.remove(id);
                    }
                    add_boxes(&mut physics, &pieces, 200, 2.5, 1000, 3);
                    age = 0;
                }
                let t = Instant::now();
                physics.step(DT);
                total += t.elapsed();
                age += 1;
                awake = awake.max(physics.counters().awake_bodies);
            }
            eprintln!("released/200+300: at most {awake} of 500 awake");
            total
        });
    });
    group.finish();
}

// Written out rather than with `criterion_group!`, whose generated `pub fn` has no docs.
fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_step(&mut c);
    c.final_summary();
}
