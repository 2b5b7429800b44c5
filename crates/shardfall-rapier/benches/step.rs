//! Cost of one `RapierBackend::step` (1/60 s) with N debris hulls, fragments of 1 m boxes
//! fractured into 100 pieces each (one fixed pattern, seed 7), on a 40 m ground slab:
//!
//! - `step/resting/N`: the pieces were dropped from 1 m and left to settle (up to 20 s of
//!   simulated time) before timing; the line printed before it says how many are still
//!   awake (piles of fracture pieces often keep creeping and do not all fall asleep);
//! - `step/falling/N`: the pieces were just released 10 m up, all awake and touching their
//!   neighbours; the world is rebuilt (untimed) every 60 steps, before any piece lands.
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
    let mut id = 1;
    for b in 0..n.div_ceil(pieces.len()) {
        let offset = DVec3::new(
            2.0 * (b % 5) as f64 - 4.0,
            height + 0.5,
            2.0 * (b / 5) as f64 - 4.0,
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
    physics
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
        let started = Instant::now();
        let mut settle_steps = 0;
        while settle_steps < 1200 && resting.counters().awake_bodies > 0 || settle_steps < 60 {
            resting.step(DT);
            settle_steps += 1;
        }
        eprintln!(
            "resting/{n}: settled in {settle_steps} steps ({:.1} s wall), {} of {} awake, {} colliders",
            started.elapsed().as_secs_f64(),
            resting.counters().awake_bodies,
            resting.counters().dynamic_bodies,
            resting.counters().colliders,
        );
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
    group.finish();
}

// Written out rather than with `criterion_group!`, whose generated `pub fn` has no docs.
fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_step(&mut c);
    c.final_summary();
}
