//! Smoke: a cube fractured by a concrete pattern gives closed pieces that fill it.
use glam::DVec3;
use shardfall::mesh::primitives::{cuboid, icosphere};
use shardfall::prelude::*;
use std::collections::HashMap;

fn closed(m: &Mesh) -> Result<(), String> {
    let key = |p: DVec3| (p.x.to_bits(), p.y.to_bits(), p.z.to_bits());
    let mut ids: HashMap<(u64, u64, u64), u32> = HashMap::new();
    let w: Vec<u32> = m
        .positions
        .iter()
        .map(|p| {
            let n = ids.len() as u32;
            *ids.entry(key(*p)).or_insert(n)
        })
        .collect();
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &m.indices {
        let c = t.map(|i| w[i as usize]);
        for k in 0..3 {
            *edges.entry((c[k], c[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        let back = edges.get(&(b, a)).copied().unwrap_or(0);
        if n != 1 || back != 1 {
            return Err(format!("edge {a}-{b}: {n} forward, {back} back"));
        }
    }
    Ok(())
}

fn run(mesh: &Mesh, cells: usize, seed: u64, at: DVec3, r: f64) {
    let pattern = Pattern::concrete(cells, seed, SitePacking::Uniform).unwrap();
    let placement = Placement::random(seed, at, r);
    let mut f = Fracturer::new();
    let set = f.fracture(mesh, &pattern, &placement, &FractureOptions::default()).unwrap();
    let total: f64 = set.fragments.iter().map(|f| f.mass.volume).sum();
    let v = mesh.signed_volume();
    eprintln!("{} fragments, stats {:?}, vol {total} vs {v}", set.fragments.len(), f.last_stats());
    for (i, fr) in set.fragments.iter().enumerate() {
        closed(&fr.mesh).unwrap_or_else(|e| panic!("fragment {i} (cell {}): {e}", fr.cell));
        assert!(fr.mass.volume > 0.0, "fragment {i} volume {}", fr.mass.volume);
    }
    assert!(((total - v) / v).abs() < 1e-9, "volume {total} vs {v}");
}

#[test]
fn cube_16() {
    run(&cuboid(DVec3::splat(0.5)), 16, 7, DVec3::new(0.1, 0.0, -0.2), 0.8);
}

#[test]
fn cube_many_seeds() {
    for seed in 0..20 {
        run(&cuboid(DVec3::splat(0.5)), 32, seed, DVec3::new(0.05 * seed as f64, 0.1, -0.2), 0.6);
    }
}

#[test]
fn sphere_64() {
    run(&icosphere(3, 1.0), 64, 3, DVec3::new(0.2, 0.1, 0.0), 1.0);
}
