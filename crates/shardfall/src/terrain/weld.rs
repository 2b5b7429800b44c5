//! Per-crater welding of coincident vertices across tiles and attribute seams.
//!
//! Points within `tol` (max norm) of an earlier point get its id. Cells are `4 · tol`
//! wide, so a point only looks into a neighbouring cell along an axis where it lies
//! within `tol` of the cell's face: nearly always one hash look-up.

use glam::DVec3;

use crate::clip::FxMap;

#[derive(Default, Clone)]
pub(super) struct Weld {
    tol: f64,
    inv_cell: f64,
    /// First representative in each cell; representatives chain by `next`. Cells are
    /// keyed by a hash of their coordinates: cells whose keys collide share a chain, which
    /// only adds candidates to the exact test.
    heads: FxMap<u64, u32>,
    next: Vec<u32>,
    /// Position of each representative (the first point given that id).
    pub reps: Vec<DVec3>,
}

const NONE: u32 = u32::MAX;

impl Weld {
    pub fn reset(&mut self, tol: f64) {
        self.tol = tol;
        self.inv_cell = 1.0 / (4.0 * tol);
        self.heads.clear();
        self.next.clear();
        self.reps.clear();
    }

    fn cell(&self, p: DVec3) -> ([i64; 3], [f64; 3]) {
        let q = p * self.inv_cell;
        // floor without the libm call (truncation, one down for negative non-integers).
        let floor = |x: f64| {
            let t = x as i64 as f64;
            if t > x {
                t - 1.0
            } else {
                t
            }
        };
        let f = glam::DVec3::new(floor(q.x), floor(q.y), floor(q.z));
        (
            [f.x as i64, f.y as i64, f.z as i64],
            [q.x - f.x, q.y - f.y, q.z - f.z],
        )
    }

    fn key(cell: [i64; 3]) -> u64 {
        (cell[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (cell[1] as u64)
                .wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
                .rotate_left(21)
            ^ (cell[2] as u64)
                .wrapping_mul(0x1656_67B1_9E37_79F9)
                .rotate_left(42)
    }

    fn find_in(&self, cell: [i64; 3], p: DVec3) -> Option<u32> {
        let mut r = *self.heads.get(&Self::key(cell))?;
        while r != NONE {
            let d = (self.reps[r as usize] - p).abs();
            if d.x <= self.tol && d.y <= self.tol && d.z <= self.tol {
                return Some(r);
            }
            r = self.next[r as usize];
        }
        None
    }

    /// Room for `n` more points without rehashing.
    pub fn reserve(&mut self, n: usize) {
        self.heads.reserve(n);
        self.next.reserve(n);
        self.reps.reserve(n);
    }

    /// The id of `p`: an earlier point within `tol`, else a new id.
    pub fn id(&mut self, p: DVec3) -> u32 {
        let (cell, frac) = self.cell(p);
        if let Some(r) = self.find_in(cell, p) {
            return r;
        }
        // A quarter cell is `tol`: only neighbours across a face that close can hold a match.
        let near = |f: f64| -> ([i64; 2], usize) {
            if f < 0.25 {
                ([0, -1], 2)
            } else if f > 0.75 {
                ([0, 1], 2)
            } else {
                ([0, 0], 1)
            }
        };
        let (nx, ny, nz) = (near(frac[0]), near(frac[1]), near(frac[2]));
        for &dx in &nx.0[..nx.1] {
            for &dy in &ny.0[..ny.1] {
                for &dz in &nz.0[..nz.1] {
                    if (dx, dy, dz) == (0, 0, 0) {
                        continue;
                    }
                    let c = [cell[0] + dx, cell[1] + dy, cell[2] + dz];
                    if let Some(r) = self.find_in(c, p) {
                        return r;
                    }
                }
            }
        }
        let id = self.reps.len() as u32;
        self.reps.push(p);
        let head = self.heads.entry(Self::key(cell)).or_insert(NONE);
        self.next.push(*head);
        *head = id;
        id
    }
}
