//! Welding by position within a distance: grid hashing with a neighbour-cell check.
//!
//! Works on the distinct positions of a [`Topology`] (exact duplicates are already one
//! point). Positions are visited in order; each joins the lowest-numbered earlier
//! cluster leader within the distance, else leads a new cluster. The result depends only
//! on that order, never on hash iteration (the table is only probed).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use glam::DVec3;

use crate::mesh::Topology;

/// Cells are this many weld distances wide: a point then needs a neighbour cell only
/// when it lies within the distance of that side, which is rare, and a cell holds a
/// bounded number of leaders (they are pairwise farther apart than the distance).
const CELL_FACTOR: f64 = 16.0;

/// Clusters of the distinct positions.
pub(crate) struct Welded {
    /// Cluster of every distinct position of the topology.
    pub cluster: Vec<u32>,
    /// True for the distinct positions that lead their cluster (keep their position).
    pub leader: Vec<bool>,
    /// Position of every cluster: its leader's.
    pub positions: Vec<DVec3>,
}

/// Multiply-rotate hasher for the grid keys (fixed, so runs are reproducible).
#[derive(Default)]
pub(crate) struct GridHasher(u64);

impl Hasher for GridHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(b));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }
}

pub(crate) type GridMap<K, V> = HashMap<K, V, BuildHasherDefault<GridHasher>>;

/// Clusters the distinct positions of `topo` within `distance` (0: no merging).
pub(crate) fn weld(topo: &Topology, distance: f64) -> Welded {
    let pts = &topo.welded_positions;
    let n = pts.len();
    if distance <= 0.0 || n == 0 {
        return Welded {
            cluster: (0..n as u32).collect(),
            leader: vec![true; n],
            positions: pts.clone(),
        };
    }
    let lo = pts.iter().fold(DVec3::INFINITY, |a, p| a.min(*p));
    let cell = distance * CELL_FACTOR;
    let frac = 1.0 / CELL_FACTOR;
    // Leaders per cell as linked lists: `head` in the map, `next` per leader.
    let mut head: GridMap<[i64; 3], u32> = GridMap::default();
    head.reserve(n);
    let mut next: Vec<u32> = Vec::with_capacity(n);
    let mut leaders: Vec<u32> = Vec::with_capacity(n); // distinct-position index of each
    let mut cluster = Vec::with_capacity(n);
    let mut leader = vec![false; n];
    let d2 = distance * distance;
    for (i, &p) in pts.iter().enumerate() {
        let g = (p - lo) / cell;
        let c = g.floor();
        let key = [c.x as i64, c.y as i64, c.z as i64];
        let f = g - c;
        let range = |k: usize| -> (i64, i64) {
            (
                if f[k] < frac { -1 } else { 0 },
                if f[k] > 1.0 - frac { 1 } else { 0 },
            )
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        let mut best = u32::MAX;
        for dx in rx.0..=rx.1 {
            for dy in ry.0..=ry.1 {
                for dz in rz.0..=rz.1 {
                    let k = [key[0] + dx, key[1] + dy, key[2] + dz];
                    let mut at = head.get(&k).copied().unwrap_or(u32::MAX);
                    while at != u32::MAX {
                        let q = pts[leaders[at as usize] as usize];
                        if at < best && (q - p).length_squared() <= d2 {
                            best = at;
                        }
                        at = next[at as usize];
                    }
                }
            }
        }
        if best == u32::MAX {
            let id = leaders.len() as u32;
            leaders.push(i as u32);
            leader[i] = true;
            let slot = head.entry(key).or_insert(u32::MAX);
            next.push(*slot);
            *slot = id;
            cluster.push(id);
        } else {
            cluster.push(best);
        }
    }
    let positions = leaders.iter().map(|&i| pts[i as usize]).collect();
    Welded {
        cluster,
        leader,
        positions,
    }
}
