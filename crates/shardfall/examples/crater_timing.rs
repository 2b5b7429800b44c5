//! Times `Ground::crater` on a mesh file: the one-off preparation (spatial grid) and the
//! crater itself on a fresh copy of the prepared ground, median of N runs.
//!
//! `cargo run --release -p shardfall --example crater_timing -- FILE X,Y,Z RADIUS [RUNS] [MAX_VERTICES]`
//!
//! Prints one JSON line: `{"prepare_ms": .., "crater_ms": .., "total_ms": .., ...}` (medians;
//! `total_ms` = prepare + crater of the same run, what a one-shot call pays without I/O).

use std::time::Instant;

use glam::DVec3;
use shardfall::mesh::io;
use shardfall::terrain::{CraterOptions, Ground, GroundOptions};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: crater_timing FILE X,Y,Z RADIUS [RUNS] [MAX_VERTICES]");
        std::process::exit(2);
    }
    let nodes = io::load(args[1].as_ref()).expect("readable mesh");
    let at: Vec<f64> = args[2]
        .split(',')
        .map(|s| s.parse().expect("number"))
        .collect();
    let at = DVec3::new(at[0], at[1], at[2]);
    let radius: f64 = args[3].parse().expect("radius");
    let runs: usize = args.get(4).map_or(21, |s| s.parse().expect("runs"));
    let mut options = CraterOptions::default();
    if let Some(m) = args.get(5) {
        options = options.with_max_vertices(m.parse().expect("max vertices"));
    }
    let meshes: Vec<_> = nodes.into_iter().map(|n| n.mesh).collect();
    let vertices: usize = meshes.iter().map(|m| m.positions.len()).sum();
    let (mut prepare, mut crater, mut total) = (Vec::new(), Vec::new(), Vec::new());
    let mut added = 0;
    let mut budget = false;
    for _ in 0..runs {
        let copy = meshes.clone();
        let t = Instant::now();
        let mut ground =
            Ground::from_meshes(copy, &GroundOptions::default()).expect("valid ground");
        let p = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let out = ground.crater(at, radius, &options).expect("valid crater");
        let c = t.elapsed().as_secs_f64() * 1e3;
        added = out
            .tiles
            .iter()
            .map(|t| t.vertices_after - t.vertices_before)
            .sum::<usize>();
        budget = out.budget_reached;
        prepare.push(p);
        crater.push(c);
        total.push(p + c);
    }
    println!(
        "{{\"file\": {:?}, \"vertices\": {vertices}, \"radius\": {radius}, \"runs\": {runs}, \"prepare_ms\": {:.4}, \"crater_ms\": {:.4}, \"total_ms\": {:.4}, \"vertices_added\": {added}, \"budget_reached\": {budget}}}",
        args[1],
        median(prepare),
        median(crater),
        median(total)
    );
}
