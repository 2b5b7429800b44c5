//! Times `Fracturer::fracture` on one mesh with a cached pattern complex, for profilers
//! (callgrind, perf): the benchmarks' placement rule, seed 7.
//!
//! `cargo run --release --example fracture_timing -p shardfall -- MESH CELLS [--prepared]`
//! (`ITERS` repeats, default 20; the first, which builds the complex, is not timed).
//! With `--prepared` the mesh is made a `PreparedMesh` once, untimed, and every call is
//! `Fracturer::fracture_prepared`; without it every call is the one-shot `fracture`.

use std::time::Instant;

use shardfall::clip::{FractureOptions, Fracturer, PreparedMesh};
use shardfall::mesh::io;
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: fracture_timing MESH CELLS")?;
    let cells: usize = args
        .next()
        .ok_or("usage: fracture_timing MESH CELLS")?
        .parse()?;
    let prepared_mode = args.next().as_deref() == Some("--prepared");
    let iters: usize = std::env::var("ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let mesh = io::load_merged(std::path::Path::new(&path))?;
    let (lo, hi) = mesh.bounds().ok_or("empty mesh")?;
    let placement = Placement::random(7, (lo + hi) * 0.5, 0.5 * (hi - lo).length() * 0.5);
    let pattern = Pattern::concrete(cells, 7, SitePacking::Uniform)?;
    let options = FractureOptions::default();
    let mut fracturer = Fracturer::new();
    let prepared = if prepared_mode {
        Some(PreparedMesh::new(&mesh)?)
    } else {
        None
    };
    let cut = |f: &mut Fracturer| match &prepared {
        Some(p) => f.fracture_prepared(p, &pattern, &placement, &options),
        None => f.fracture(&mesh, &pattern, &placement, &options),
    };
    let set = cut(&mut fracturer)?;
    let mut times = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t = Instant::now();
        let again = cut(&mut fracturer)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(again.fragments.len(), set.fragments.len());
    }
    times.sort_by(f64::total_cmp);
    let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
    println!(
        "{} triangles, {cells} cells{}: {} fragments, median {median:.3} ms over {iters}",
        mesh.triangle_count(),
        if prepared_mode { " (prepared)" } else { "" },
        set.fragments.len()
    );
    Ok(())
}
