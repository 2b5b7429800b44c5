//! Wood patterns: a 2D Voronoi diagram across the grain, extruded along it, each column
//! split in three.
//!
//! The grain is `+Z` exactly (`grain: Some(DVec3::Z)`); a
//! [`Placement`](crate::placement::Placement) turns it to the tree's axis. Columns are
//! the 2D Voronoi cells of seeded sites in the unit disc, built like the concrete cells
//! (a polygon clipped from the square `[-L, L]²`, nearest sites first, Voro++
//! termination). Column `i` is split at two seeded heights `h1 < h2` in `(-0.9, 0.9)`,
//! at least [`MIN_SPLIT_GAP`] apart, into
//!
//! | cell     | piece  | extent           | site `z`       |
//! |----------|--------|------------------|----------------|
//! | `3i`     | bottom | `z < h1`         | `h1 - 0.5`     |
//! | `3i + 1` | middle | `h1 < z < h2`    | `(h1 + h2) / 2`|
//! | `3i + 2` | top    | `z > h2`         | `h2 + 0.5`     |
//!
//! so a pattern asked for `cells` cells has `3 · ceil(cells / 3)`. Every piece keeps its
//! column's site in `x, y`.
//!
//! Side planes are vertical: the bisectors of the column sites with `z` dropped, normal
//! `z` exactly `0`, point the midpoint of the sites' `x, y` at `z = 0`. A column's side face
//! borders all three pieces of the neighbouring column (their splits are at other
//! heights); `neighbor` names the one at the same level, `3j + level`, and that piece
//! stores the same plane negated. The split planes are horizontal, `neighbor = -1`,
//! normal exactly `±Z`, stored bit-identically negated in the two pieces they separate.

use glam::{DVec2, DVec3};

use super::generate::{check_cell_count, symmetric, GEN_TOL, MIN_SITE_DISTANCE, VORONOI_BOX_HALF};
use super::polytope::{Polygon, BOX_TAG};
use super::{Cell, Material, Pattern, PatternError, PatternPlane};
use crate::math::rng::Rng;

/// Smallest distance between the two split heights of a column.
pub const MIN_SPLIT_GAP: f64 = 0.2;

/// Split heights are drawn in `(-SPLIT_RANGE, SPLIT_RANGE)`.
const SPLIT_RANGE: f64 = 0.9;

impl Pattern {
    /// A wood pattern of `3 · ceil(cells / 3)` cells: `ceil(cells / 3)` columns along `+Z`,
    /// each split into bottom, middle and top (cells `3i`, `3i + 1`, `3i + 2`).
    ///
    /// The same `(cells, seed)` gives the same pattern, bit for bit, on every platform.
    ///
    /// # Errors
    /// [`PatternError::CellCount`] unless `1 <= cells <= MAX_CELLS`.
    ///
    /// ```
    /// use shardfall::pattern::Pattern;
    /// let p = Pattern::wood(16, 3).unwrap();
    /// assert_eq!(p.len(), 18);
    /// assert_eq!(p.grain, Some(glam::DVec3::Z));
    /// ```
    pub fn wood(cells: usize, seed: u64) -> Result<Pattern, PatternError> {
        check_cell_count(cells)?;
        let columns = cells.div_ceil(3);
        let mut rng = Rng::new(seed);
        let mut sites: Vec<DVec2> = Vec::with_capacity(columns);
        while sites.len() < columns {
            let p = rng.in_unit_disc();
            let min2 = MIN_SITE_DISTANCE * MIN_SITE_DISTANCE;
            if sites.iter().all(|q| (p - *q).length_squared() >= min2) {
                sites.push(p);
            }
        }
        let heights: Vec<(f64, f64)> = (0..columns).map(|_| split_heights(&mut rng)).collect();

        let neighbors = symmetric(voronoi_neighbors_2d(&sites));
        let mut sides: Vec<Vec<(DVec3, DVec3, usize)>> = vec![Vec::new(); columns];
        for (i, list) in neighbors.iter().enumerate() {
            for &j in list.iter().filter(|&&j| j > i) {
                let (si, sj) = (sites[i], sites[j]);
                let normal = DVec3::new(sj.x - si.x, sj.y - si.y, 0.0).normalize();
                let mid = (si + sj) * 0.5;
                let point = DVec3::new(mid.x, mid.y, 0.0);
                sides[i].push((point, normal, j));
                sides[j].push((point, -normal, i));
            }
        }

        let mut out = Vec::with_capacity(3 * columns);
        for (i, (side, &(h1, h2))) in sides.iter_mut().zip(&heights).enumerate() {
            side.sort_by_key(|s| s.2);
            let (x, y) = (sites[i].x, sites[i].y);
            let low = PatternPlane {
                point: DVec3::new(x, y, h1),
                normal: DVec3::Z,
                neighbor: -1,
            };
            let high = PatternPlane {
                point: DVec3::new(x, y, h2),
                normal: DVec3::Z,
                neighbor: -1,
            };
            let flip = |p: PatternPlane| PatternPlane {
                normal: -p.normal,
                ..p
            };
            let pieces: [(f64, Vec<PatternPlane>); 3] = [
                (h1 - 0.5, vec![low]),
                ((h1 + h2) * 0.5, vec![flip(low), high]),
                (h2 + 0.5, vec![flip(high)]),
            ];
            for (level, (z, splits)) in pieces.into_iter().enumerate() {
                let mut planes: Vec<PatternPlane> = side
                    .iter()
                    .map(|&(point, normal, j)| PatternPlane {
                        point,
                        normal,
                        neighbor: (3 * j + level) as i32,
                    })
                    .collect();
                planes.extend(splits);
                out.push(Cell {
                    site: DVec3::new(x, y, z),
                    planes,
                });
            }
        }
        Ok(Pattern {
            material: Material::Wood,
            seed,
            grain: Some(DVec3::Z),
            cells: out,
        })
    }
}

/// Two heights `h1 < h2` in `(-0.9, 0.9)` with `h2 - h1 >= MIN_SPLIT_GAP`, uniform over
/// the allowed pairs (rejection sampling).
fn split_heights(rng: &mut Rng) -> (f64, f64) {
    loop {
        let a = rng.range(-SPLIT_RANGE, SPLIT_RANGE);
        let b = rng.range(-SPLIT_RANGE, SPLIT_RANGE);
        // `range` is half-open: exclude the lower end too.
        if a == -SPLIT_RANGE || b == -SPLIT_RANGE {
            continue;
        }
        let (h1, h2) = if a < b { (a, b) } else { (b, a) };
        if h2 - h1 >= MIN_SPLIT_GAP {
            return (h1, h2);
        }
    }
}

/// For each 2D site, the sites whose bisector bounds its cell with an edge of non-zero
/// length (the 2D analogue of the concrete construction).
fn voronoi_neighbors_2d(sites: &[DVec2]) -> Vec<Vec<usize>> {
    sites
        .iter()
        .enumerate()
        .map(|(i, &si)| {
            let mut others: Vec<(f64, usize)> = sites
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(j, &sj)| ((sj - si).length_squared(), j))
                .collect();
            others.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut cell = Polygon::square(VORONOI_BOX_HALF, GEN_TOL);
            // Work around the site: translate the square so the site is the origin.
            for v in &mut cell.verts {
                *v -= si;
            }
            for &(d2, j) in &others {
                let reach = cell.max_dist_sq(DVec2::ZERO).sqrt() + GEN_TOL;
                if 4.0 * reach * reach < d2 {
                    break;
                }
                let d = d2.sqrt();
                cell.clip((sites[j] - si) / d, 0.5 * d, j);
            }
            let mut found: Vec<usize> = (0..cell.verts.len())
                .filter(|&k| cell.tags[k] < BOX_TAG && cell.edge_len(k) > 0.0)
                .map(|k| cell.tags[k])
                .collect();
            found.sort_unstable();
            found.dedup();
            found
        })
        .collect()
}
