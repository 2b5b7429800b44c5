//! Times `repair::union::union_crossing_components` on the repaired parts of one file,
//! for profilers: `cargo run --release --example union_timing -p shardfall -- MESH`
//! (`ITERS` repeats, default 5).

use std::time::Instant;

use shardfall::mesh::io;
use shardfall::repair::{repair_object, union::union_crossing_components};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: union_timing MESH")?;
    let iters: usize = std::env::var("ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let mesh = io::load_merged(std::path::Path::new(&path))?;
    let repaired = repair_object("mesh", &mesh, &Default::default())?;
    let mut times = Vec::with_capacity(iters);
    let mut report = None;
    for _ in 0..iters {
        let t = Instant::now();
        let u = union_crossing_components(&repaired.mesh, &repaired.triangle_components)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        report = u.map(|u| u.report);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{} triangles: median {:.2} ms over {iters}; {report:?}",
        repaired.mesh.triangle_count(),
        times[times.len() / 2]
    );
    Ok(())
}
