//! A uniform grid over triangles in the horizontal plane, across all tiles.
//!
//! Built once as a compact CSR table; triangles made later by refinement go into a
//! per-cell overflow list. A triangle's slot is reused by one of its children, whose
//! footprint lies inside the parent's, so the table stays conservative without updates:
//! every query is followed by an exact test.

use glam::DVec2;

use crate::clip::FxMap;

/// A triangle: its tile and its index in the tile's mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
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
    /// A grid over `boxes` (horizontal bounds per triangle) inside `lo..hi`, with about
    /// one triangle per cell.
    pub fn build(lo: DVec2, hi: DVec2, boxes: &[(TriRef, DVec2, DVec2)]) -> Grid {
        let size = (hi - lo).max(DVec2::splat(1e-9));
        let n = boxes.len().max(1) as f64;
        let mut cell = (size.x * size.y / n).sqrt();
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
        for (_, a, b) in boxes {
            let (x0, x1, y0, y1) = grid.range(*a, *b);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    grid.start[y * nx + x + 1] += 1;
                }
            }
        }
        for i in 0..nx * ny {
            grid.start[i + 1] += grid.start[i];
        }
        let mut fill = grid.start.clone();
        grid.items = vec![TriRef { tile: 0, tri: 0 }; grid.start[nx * ny] as usize];
        for (t, a, b) in boxes {
            let (x0, x1, y0, y1) = grid.range(*a, *b);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    grid.items[fill[c] as usize] = *t;
                    fill[c] += 1;
                }
            }
        }
        grid
    }

    fn coord(&self, v: f64, origin: f64, n: usize) -> usize {
        let c = ((v - origin) * self.inv_cell).floor();
        if c.is_nan() || c < 0.0 {
            0
        } else {
            (c as usize).min(n - 1)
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
