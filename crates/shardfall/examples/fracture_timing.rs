//! Times `Fracturer::fracture` on one mesh with a cached pattern complex, for profilers
//! (callgrind, perf): the benchmarks' placement rule, seed 7.
//!
//! `cargo run --release --example fracture_timing -p shardfall -- MESH CELLS [--prepared] [--parallel | --compare] [--outside]`
//! (`ITERS` repeats, default 20; the first, which builds the complex, is not timed).
//! With `--prepared` the mesh is made a `PreparedMesh` once, untimed, and every call is
//! `Fracturer::fracture_prepared`; without it every call is the one-shot `fracture`.
//! `--parallel` sets `FractureOptions::parallel` (rayon's pool: `RAYON_NUM_THREADS`).
//! This thread is then one of the pool's threads (rayon's `use_current_thread`), as in a
//! program that fractures from its main loop and sets rayon up for it: each call then
//! runs here, without handing the call to a pool thread and waiting to be woken at its
//! end. `--outside` leaves rayon's default pool, this thread outside it.
//! `--compare` alternates sequential and parallel calls (`ITERS` pairs), so that both
//! meet the same machine, and prints both medians and the median of the pairs' ratios.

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
    let flags: Vec<String> = args.collect();
    let prepared_mode = flags.iter().any(|f| f == "--prepared");
    let parallel = flags.iter().any(|f| f == "--parallel");
    let iters: usize = std::env::var("ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let outside = flags.iter().any(|f| f == "--outside");
    if (parallel || flags.iter().any(|f| f == "--compare")) && !outside {
        rayon::ThreadPoolBuilder::new()
            .use_current_thread()
            .build_global()?;
    }
    let mesh = io::load_merged(std::path::Path::new(&path))?;
    let (lo, hi) = mesh.bounds().ok_or("empty mesh")?;
    let placement = Placement::random(7, (lo + hi) * 0.5, 0.5 * (hi - lo).length() * 0.5);
    let pattern = Pattern::concrete(cells, 7, SitePacking::Uniform)?;
    let options = FractureOptions::default().with_parallel(parallel);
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
    if flags.iter().any(|f| f == "--compare") {
        // Sequential and parallel calls alternated, so both meet the same machine.
        let (seq, par) = (
            options.clone().with_parallel(false),
            options.clone().with_parallel(true),
        );
        let run =
            |f: &mut Fracturer, o: &FractureOptions| -> Result<f64, Box<dyn std::error::Error>> {
                let t = Instant::now();
                match &prepared {
                    Some(p) => f.fracture_prepared(p, &pattern, &placement, o)?,
                    None => f.fracture(&mesh, &pattern, &placement, o)?,
                };
                Ok(t.elapsed().as_secs_f64() * 1e3)
            };
        run(&mut fracturer, &par)?;
        let (mut a, mut b, mut r) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..iters {
            let x = run(&mut fracturer, &seq)?;
            let y = run(&mut fracturer, &par)?;
            a.push(x);
            b.push(y);
            r.push(x / y);
        }
        for v in [&mut a, &mut b, &mut r] {
            v.sort_by(f64::total_cmp);
        }
        let m = iters / 2;
        println!(
            "{} triangles, {cells} cells: sequential median {:.3} ms, parallel median {:.3} ms, speed-up (median of pairs) {:.2}x over {iters} pairs",
            mesh.triangle_count(),
            a[m],
            b[m],
            r[m]
        );
        return Ok(());
    }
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
        "{} triangles, {cells} cells{}{}: {} fragments, median {median:.3} ms over {iters} (min {:.3} ms)",
        mesh.triangle_count(),
        if prepared_mode { " (prepared)" } else { "" },
        if parallel { " (parallel)" } else { "" },
        set.fragments.len(),
        times.first().copied().unwrap_or(f64::NAN)
    );
    Ok(())
}
