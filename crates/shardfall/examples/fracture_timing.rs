//! Development harness: fractures a mesh file `ITERS` times with a concrete (or wood)
//! pattern of N cells and prints timing, volume error, closedness and an output digest.
//! `fracture_timing MESH CELLS [concrete|wood]`; `SHARDFALL_PROFILE=1` adds stage times.
use glam::DVec3;
use shardfall::prelude::*;
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = &args[1];
    let cells: usize = args[2].parse().unwrap();
    let material = args.get(3).map(|s| s.as_str()).unwrap_or("concrete");
    let mesh = shardfall::mesh::io::load_merged(std::path::Path::new(path)).unwrap();
    let (lo, hi) = mesh.bounds().unwrap();
    let c = (lo + hi) * 0.5;
    let r = (hi - lo).length() * 0.25;
    let pattern = if material == "wood" {
        Pattern::wood(cells, 7).unwrap()
    } else {
        Pattern::concrete(cells, 7, SitePacking::Uniform).unwrap()
    };
    let placement = if material == "wood" {
        Placement::with_grain(7, c, r, DVec3::Y)
    } else {
        Placement::random(7, c + DVec3::new(0.01, 0.02, 0.0) * r, r)
    };
    let mut f = Fracturer::new();
    let t0 = Instant::now();
    f.prepare(&pattern).unwrap();
    let tp = t0.elapsed();
    let mut times = vec![];
    let mut set = None;
    let iters: usize = std::env::var("ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    for _ in 0..iters {
        let t = Instant::now();
        set = Some(f.fracture(&mesh, &pattern, &placement, &FractureOptions::default()));
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let set = set.unwrap();
    match set {
        Ok(set) => {
            let total: f64 = set.fragments.iter().map(|f| f.mass.volume).sum();
            let v = mesh.signed_volume();
            times.sort_by(|a, b| a.total_cmp(b));
            println!("{path}: {} tris, {} fragments, {} bonds, rel vol err {:.2e}, complex {:.1} ms, fracture median {:.2} ms, stats {:?}", mesh.indices.len(), set.fragments.len(), set.bonds.len(), ((total - v) / v).abs(), tp.as_secs_f64() * 1e3, times[times.len() / 2], f.last_stats());
            let topo_bad = set
                .fragments
                .iter()
                .filter(|fr| !shardfall::mesh::Topology::new(&fr.mesh).is_closed())
                .count();
            println!("  not closed: {topo_bad}  digest {:016x}", digest(&set));
        }
        Err(e) => println!("{path}: error {e}"),
    }
}

/// FNV-1a over every output byte that matters (positions, attributes, indices, mass, bonds),
/// to check that an optimisation leaves the output unchanged.
fn digest(set: &FragmentSet) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut mix = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x1000_0000_01b3);
    };
    for f in &set.fragments {
        mix(u64::from(f.cell));
        mix(u64::from(f.uncut));
        for p in &f.mesh.positions {
            for v in p.to_array() {
                mix(v.to_bits());
            }
        }
        for n in f.mesh.normals.iter().flatten() {
            for v in n.to_array() {
                mix(u64::from(v.to_bits()));
            }
        }
        for n in f.mesh.uvs.iter().flatten() {
            for v in n.to_array() {
                mix(u64::from(v.to_bits()));
            }
        }
        for t in &f.mesh.indices {
            for &i in t {
                mix(u64::from(i));
            }
        }
        for s in &f.mesh.surfaces {
            mix(u64::from(s.0));
        }
        mix(f.mass.volume.to_bits());
        for v in f.mass.centroid.to_array() {
            mix(v.to_bits());
        }
        for v in f.mass.inertia.to_cols_array() {
            mix(v.to_bits());
        }
    }
    for b in &set.bonds {
        mix(u64::from(b.a));
        mix(u64::from(b.b));
        mix(b.area.to_bits());
    }
    h
}
