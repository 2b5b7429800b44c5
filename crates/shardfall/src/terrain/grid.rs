//! A uniform grid over triangles in the horizontal plane, across all tiles.
//!
//! Built once as a compact CSR table; triangles made later by refinement go into a
//! per-cell overflow list. A triangle's slot is reused by one of its children, whose
//! footprint lies inside the parent's, so the table stays conservative without updates:
//! every query is followed by an exact test.

use glam::DVec2;

use crate::clip::FxMap;

/// A triangle: its tile and its index in the tile's mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(super) struct TriRef {
    pub tile: u32,
    pub tri: u32,
}

#[derive(Clone)]
pub(super) struct Grid {
    origin: DVec2,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<TriRef>,
    extra: FxMap<u32, Vec<TriRef>>,
}

impl Grid {
    /// A grid over the triangles of `tiles` (`tri_2d(tile, k)` gives triangle `k` of tile
    /// `tile` in the horizontal plane; `counts[tile]` triangles each), whose horizontal
    /// bounds are `lo..hi`, with a cell of about twice the mean triangle's side.
    pub fn build(
        lo: DVec2,
        hi: DVec2,
        counts: &[usize],
        tri_2d: impl Fn(usize, usize) -> [DVec2; 3],
    ) -> Grid {
        let size = (hi - lo).max(DVec2::splat(1e-9));
        let total: usize = counts.iter().sum();
        let n = total.max(1) as f64;
        // Two mean sides per cell: a triangle's box then meets about 2 × 2 cells, against
        // about 3 × 3 at one side per cell, with a few more triangles per query.
        let mut cell = 2.0 * (size.x * size.y / n).sqrt();
        if !(cell.is_finite() && cell > 0.0) {
            cell = size.x.max(size.y);
        }
        // Keep the table at most ~2 cells per triangle along thin extents too.
        let limit = 2.0 * n + 16.0;
        while ((size.x / cell).ceil() * (size.y / cell).ceil()) > limit {
            cell *= 1.25;
        }
        let nx = ((size.x / cell).ceil() as usize).max(1);
        let ny = ((size.y / cell).ceil() as usize).max(1);
        let mut grid = Grid {
            origin: lo,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            items: Vec::new(),
            extra: FxMap::default(),
        };
        // Cell ranges once (x0, x1, y0, y1), then count and fill from them.
        let mut ranges: Vec<[u32; 4]> = Vec::with_capacity(total);
        for (tile, &count) in counts.iter().enumerate() {
            for k in 0..count {
                let t = tri_2d(tile, k);
                let (a, b) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
                let (x0, x1, y0, y1) = grid.range(a, b);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        grid.start[y * nx + x + 1] += 1;
                    }
                }
                ranges.push([x0 as u32, x1 as u32, y0 as u32, y1 as u32]);
            }
        }
        for i in 0..nx * ny {
            grid.start[i + 1] += grid.start[i];
        }
        let mut fill = grid.start.clone();
        grid.items = vec![TriRef { tile: 0, tri: 0 }; grid.start[nx * ny] as usize];
        let mut r = ranges.iter();
        for (tile, &count) in counts.iter().enumerate() {
            for k in 0..count {
                let Some(&[x0, x1, y0, y1]) = r.next() else {
                    break;
                };
                let t = TriRef {
                    tile: tile as u32,
                    tri: k as u32,
                };
                for y in y0 as usize..=y1 as usize {
                    for x in x0 as usize..=x1 as usize {
                        let c = y * nx + x;
                        grid.items[fill[c] as usize] = t;
                        fill[c] += 1;
                    }
                }
            }
        }
        grid
    }

    fn coord(&self, v: f64, origin: f64, n: usize) -> usize {
        // Truncation is the floor for the non-negative values kept; below 0 (and NaN)
        // clamps to the first cell, above to the last (`as` saturates).
        let c = (v - origin) * self.inv_cell;
        if c > 0.0 {
            (c as usize).min(n - 1)
        } else {
            0
        }
    }

    /// Cell ranges (inclusive) covering the box, clamped to the grid.
    fn range(&self, a: DVec2, b: DVec2) -> (usize, usize, usize, usize) {
        (
            self.coord(a.x, self.origin.x, self.nx),
            self.coord(b.x, self.origin.x, self.nx),
            self.coord(a.y, self.origin.y, self.ny),
            self.coord(b.y, self.origin.y, self.ny),
        )
    }

    /// Adds a triangle made by refinement.
    pub fn insert(&mut self, t: TriRef, a: DVec2, b: DVec2) {
        let (x0, x1, y0, y1) = self.range(a, b);
        for y in y0..=y1 {
            for x in x0..=x1 {
                self.extra
                    .entry((y * self.nx + x) as u32)
                    .or_default()
                    .push(t);
            }
        }
    }

    /// Calls `f` for every triangle listed in a cell the box touches (with repeats when a
    /// triangle spans several cells).
    pub fn for_each(&self, a: DVec2, b: DVec2, mut f: impl FnMut(TriRef)) {
        let (x0, x1, y0, y1) = self.range(a, b);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = y * self.nx + x;
                for t in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    f(*t);
                }
                if let Some(more) = self.extra.get(&(c as u32)) {
                    for t in more {
                        f(*t);
                    }
                }
            }
        }
    }
}
