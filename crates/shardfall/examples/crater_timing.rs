//! Times `Ground::crater` on a mesh file: the one-off preparation (spatial grid) and the
//! crater itself on a fresh copy of the prepared ground, median of N runs.
//!
//! `cargo run --release -p shardfall --example crater_timing -- FILE X,Y,Z RADIUS [RUNS] [MAX_VERTICES] [X0,Z0,X1,Z1]`
//!
//! The optional box keeps only the triangles whose corners all lie in it horizontally
//! (x, z), before timing (as `benches/crater.rs` and `benches/crater_compare.py` crop).
//!
//! Prints one JSON line: `{"prepare_ms": .., "crater_ms": .., "total_ms": .., ...}` (medians;
//! `total_ms` = prepare + crater of the same run, what a one-shot call pays without I/O;
//! `vertices_after` = vertices of all tiles after the crater).

use std::time::Instant;

use glam::DVec3;
use shardfall::mesh::{io, Mesh};
use shardfall::terrain::{CraterOptions, Ground, GroundOptions};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Keeps the triangles whose corners all lie in the horizontal (x, z) box, then drops
/// the vertices no triangle uses (vertex order kept).
fn crop(mut m: Mesh, b: &[f64]) -> Mesh {
    let inside = |p: DVec3| p.x >= b[0] && p.x <= b[2] && p.z >= b[1] && p.z <= b[3];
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

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: crater_timing FILE X,Y,Z RADIUS [RUNS] [MAX_VERTICES] [X0,Z0,X1,Z1]");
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
    let crop_box: Option<Vec<f64>> = args
        .get(6)
        .map(|s| s.split(',').map(|v| v.parse().expect("number")).collect());
    let meshes: Vec<_> = nodes
        .into_iter()
        .map(|n| match &crop_box {
            Some(b) => crop(n.mesh, b),
            None => n.mesh,
        })
        .collect();
    let vertices: usize = meshes.iter().map(|m| m.positions.len()).sum();
    let (mut prepare, mut crater, mut total) = (Vec::new(), Vec::new(), Vec::new());
    let mut added = 0;
    let mut after = 0;
    let mut in_radius = 0;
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
        in_radius = out.vertices_in_radius;
        after = ground.tiles().iter().map(|t| t.mesh.positions.len()).sum();
        prepare.push(p);
        crater.push(c);
        total.push(p + c);
    }
    println!(
        "{{\"file\": {:?}, \"vertices\": {vertices}, \"radius\": {radius}, \"runs\": {runs}, \"prepare_ms\": {:.4}, \"crater_ms\": {:.4}, \"total_ms\": {:.4}, \"vertices_added\": {added}, \"vertices_after\": {after}, \"in_radius\": {in_radius}, \"budget_reached\": {budget}}}",
        args[1],
        median(prepare),
        median(crater),
        median(total)
    );
}
