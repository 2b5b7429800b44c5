//! Times `repair_object` on one mesh (median of `ITERS`, default 11), with and without
//! fitting hole patches to the winding number, for profilers and the benchmarks.
//!
//! `cargo run --release --example repair_timing -p shardfall -- MESH`

use std::time::Instant;

use shardfall::mesh::io;
use shardfall::repair::{repair_object, RepairOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: repair_timing MESH")?;
    let iters: usize = std::env::var("ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(11);
    let mesh = io::load_merged(std::path::Path::new(&path))?;
    let mut build = Vec::new();
    for _ in 0..iters.max(1) {
        let t = Instant::now();
        let wn = shardfall::winding::WindingNumber::new(&mesh)?;
        build.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(wn);
    }
    build.sort_by(f64::total_cmp);
    println!(
        "winding number of the input: median build {:.2} ms",
        build[build.len() / 2]
    );
    for fit in [false, true] {
        let options = RepairOptions::default().with_fit_holes(fit);
        let mut times = Vec::with_capacity(iters);
        let mut last = None;
        for _ in 0..iters.max(1) {
            let t = Instant::now();
            let r = repair_object("mesh", &mesh, &options)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            last = Some(r);
        }
        times.sort_by(f64::total_cmp);
        let r = last.ok_or("no run")?;
        println!(
            "fit_holes {fit}: median {:.2} ms over {iters}; volume {:.9e}; {} fill vertices, {} fitted, {} rejected",
            times[times.len() / 2],
            r.mesh.signed_volume(),
            r.report.fill_vertices,
            r.report.fill_vertices_fitted,
            r.report.fits_rejected
        );
    }
    Ok(())
}
