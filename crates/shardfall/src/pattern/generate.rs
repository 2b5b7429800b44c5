//! Concrete patterns: the 3D Voronoi diagram of seeded sites in the unit ball.
//!
//! Each cell is built on its own, Voro++ style: start from the box `[-L, L]³`
//! ([`VORONOI_BOX_HALF`], `L = 1e4`), clip it by the bisector planes of the other sites
//! in order of increasing distance, and stop once the farthest remaining vertex is closer
//! than half the distance to the next site (a site at distance `D` can only cut a cell
//! having a vertex farther than `D / 2`). The bisectors that left a face of non-zero area
//! become the cell's planes; the box faces are dropped, so outer cells stay unbounded.
//!
//! The box is the one approximation: a face between two unbounded cells that only
//! appears farther than `L` from the origin (some ten thousand blast radii) is missed.
//! With sites in the unit ball such faces belong to nearly parallel outer cells and
//! bound nothing a blast reaches.
//!
//! Every bisector is written once per pair from the sites (see the contract in the
//! [module docs](super)), so shared planes are bit-identical and exactly negated.

use glam::DVec3;

use super::polytope::{Clipper, Polytope, BOX_TAG};
use super::{Cell, Material, Pattern, PatternError, PatternPlane, SitePacking};
use crate::math::rng::Rng;

/// Largest number of cells a generator accepts ([`Pattern::concrete`], [`Pattern::wood`]).
pub const MAX_CELLS: usize = 4096;

/// Half the side of the box each Voronoi cell is clipped from before its bisectors.
pub const VORONOI_BOX_HALF: f64 = 1e4;

/// Sites closer than this to an earlier site are drawn again: a near-duplicate site
/// would give a sliver cell and an ill-conditioned bisector.
pub const MIN_SITE_DISTANCE: f64 = 1e-6;

/// Clipping tolerance of the generators, relative to the box.
pub(super) const GEN_TOL: f64 = 1e-13 * VORONOI_BOX_HALF;

/// How many nearest sites are sorted before the rest: interior cells rarely need more.
const NEAR_BATCH: usize = 64;

impl Pattern {
    /// A concrete pattern: the 3D Voronoi diagram of `cells` seeded sites in the unit ball.
    ///
    /// Cells keep the order the sites were drawn in; each plane with `neighbor = j` is the
    /// perpendicular bisector of the two sites. Outer cells are unbounded. The same
    /// `(cells, seed, packing)` gives the same pattern, bit for bit, on every platform.
    ///
    /// # Errors
    /// [`PatternError::CellCount`] unless `1 <= cells <= MAX_CELLS`;
    /// [`PatternError::Packing`] for a `Centered` strength that is negative or not finite.
    ///
    /// ```
    /// use shardfall::pattern::{Pattern, SitePacking};
    /// let p = Pattern::concrete(32, 7, SitePacking::Centered { strength: 1.0 }).unwrap();
    /// assert_eq!(p.len(), 32);
    /// assert!(p.validate().is_ok());
    /// ```
    pub fn concrete(
        cells: usize,
        seed: u64,
        packing: SitePacking,
    ) -> Result<Pattern, PatternError> {
        check_cell_count(cells)?;
        if let SitePacking::Centered { strength } = packing {
            if !(strength.is_finite() && strength >= 0.0) {
                return Err(PatternError::Packing { strength });
            }
        }
        let mut rng = Rng::new(seed);
        let mut sites: Vec<DVec3> = Vec::with_capacity(cells);
        while sites.len() < cells {
            let p = match packing {
                SitePacking::Uniform => rng.in_unit_ball(),
                SitePacking::Centered { strength } => centered_point(&mut rng, strength),
            };
            let min2 = MIN_SITE_DISTANCE * MIN_SITE_DISTANCE;
            if sites.iter().all(|q| (p - *q).length_squared() >= min2) {
                sites.push(p);
            }
        }

        let neighbors = symmetric(voronoi_neighbors(&sites));
        let mut planes: Vec<Vec<PatternPlane>> = vec![Vec::new(); cells];
        for (i, list) in neighbors.iter().enumerate() {
            for &j in list.iter().filter(|&&j| j > i) {
                let (si, sj) = (sites[i], sites[j]);
                let normal = (sj - si).normalize();
                let point = (si + sj) * 0.5;
                planes[i].push(PatternPlane {
                    point,
                    normal,
                    neighbor: j as i32,
                });
                planes[j].push(PatternPlane {
                    point,
                    normal: -normal,
                    neighbor: i as i32,
                });
            }
        }
        let cells = sites
            .into_iter()
            .zip(planes)
            .map(|(site, mut planes)| {
                planes.sort_by_key(|p| p.neighbor);
                Cell { site, planes }
            })
            .collect();
        Ok(Pattern {
            material: Material::Concrete,
            seed,
            grain: None,
            cells,
        })
    }
}

/// `CellCount` unless `1 <= cells <= MAX_CELLS`.
pub(super) fn check_cell_count(cells: usize) -> Result<(), PatternError> {
    if (1..=MAX_CELLS).contains(&cells) {
        Ok(())
    } else {
        Err(PatternError::CellCount {
            requested: cells,
            max: MAX_CELLS,
        })
    }
}

/// A point with radius `u^((1 + strength) / 3)` and a uniform direction.
fn centered_point(rng: &mut Rng, strength: f64) -> DVec3 {
    // 1 - [0, 1) is (0, 1], so the logarithm below is finite.
    let u = 1.0 - rng.next_f64();
    let dir = loop {
        let d = rng.in_unit_ball();
        let l2 = d.length_squared();
        if l2 > 1e-6 {
            break d / l2.sqrt();
        }
    };
    dir * det_pow(u, (1.0 + strength) / 3.0)
}

/// Sorts the next `batch` entries of `others[from..]` (squared distance, index) into
/// place, nearest first; the rest stays unsorted until a cell needs it.
fn sort_batch(others: &mut [(f64, usize)], from: usize, batch: usize) {
    let cmp = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    let rest = &mut others[from..];
    if rest.len() > batch {
        rest.select_nth_unstable_by(batch, cmp);
        rest[..batch].sort_unstable_by(cmp);
    } else {
        rest.sort_unstable_by(cmp);
    }
}

/// For each site, the sites whose bisector bounds its cell with a face of non-zero area.
fn voronoi_neighbors(sites: &[DVec3]) -> Vec<Vec<usize>> {
    let mut clipper = Clipper::new();
    let mut others: Vec<(f64, usize)> = Vec::with_capacity(sites.len());
    let l = DVec3::splat(VORONOI_BOX_HALF);
    sites
        .iter()
        .enumerate()
        .map(|(i, &si)| {
            others.clear();
            others.extend(
                sites
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(j, &sj)| ((sj - si).length_squared(), j)),
            );
            // Work around the site: small coordinates keep the rounding small.
            let mut cell = Polytope::cuboid(-l - si, l - si, GEN_TOL);
            let mut sorted_upto = 0;
            let mut reach = cell.max_dist_sq(DVec3::ZERO).sqrt() + GEN_TOL;
            for k in 0..others.len() {
                if k == sorted_upto {
                    // Batches double, so an outer cell that needs every site sorts in
                    // O(n log n) rather than O(n²).
                    let batch = NEAR_BATCH.max(k);
                    sort_batch(&mut others, k, batch);
                    sorted_upto = (k + batch).min(others.len());
                }
                let (d2, j) = others[k];
                if 4.0 * reach * reach < d2 {
                    break;
                }
                let delta = sites[j] - si;
                let d = d2.sqrt();
                if clipper.clip(&mut cell, delta / d, 0.5 * d, j) {
                    reach = cell.max_dist_sq(DVec3::ZERO).sqrt() + GEN_TOL;
                }
            }
            let mut found: Vec<usize> = cell
                .faces
                .iter()
                .filter(|f| f.tag < BOX_TAG && cell.face_area(f) > 0.0)
                .map(|f| f.tag)
                .collect();
            found.sort_unstable();
            found.dedup();
            found
        })
        .collect()
}

/// Makes adjacency symmetric by union: float noise can find a tiny face from one side
/// only, and an extra bisector never changes a Voronoi cell, while a missing one would.
pub(super) fn symmetric(mut neighbors: Vec<Vec<usize>>) -> Vec<Vec<usize>> {
    let pairs: Vec<(usize, usize)> = neighbors
        .iter()
        .enumerate()
        .flat_map(|(i, l)| l.iter().map(move |&j| (j, i)))
        .collect();
    for (j, i) in pairs {
        neighbors[j].push(i);
    }
    for l in &mut neighbors {
        l.sort_unstable();
        l.dedup();
    }
    neighbors
}

/// `x^y` for `x` in `(0, 1]`, `y > 0`, from `+ - * /` only: libm's `powf` may round
/// differently between platforms, and the pattern must be the same everywhere.
fn det_pow(x: f64, y: f64) -> f64 {
    if x >= 1.0 {
        return 1.0;
    }
    det_exp(y * det_ln(x))
}

/// Natural logarithm of a positive normal `x`, accurate to a few ulps.
fn det_ln(x: f64) -> f64 {
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    // ln m = 2 atanh t with |t| <= 0.172: the series converges fast.
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let mut term = t;
    let mut sum = 0.0;
    for k in 0..14 {
        sum += term / f64::from(2 * k + 1);
        term *= t2;
    }
    2.0 * sum + e as f64 * std::f64::consts::LN_2
}

/// `e^x` for `x <= 0`, accurate to a few ulps; underflows to 0.
fn det_exp(x: f64) -> f64 {
    if x < -700.0 {
        return 0.0;
    }
    let k = (x / std::f64::consts::LN_2).round();
    let r = x - k * std::f64::consts::LN_2;
    let mut term = 1.0;
    let mut sum = 1.0;
    for i in 1..=22 {
        term *= r / f64::from(i);
        sum += term;
    }
    // 2^k with k in [-1010, 0]: build it from the exponent bits.
    let scale = f64::from_bits(((1023 + k as i64) as u64) << 52);
    sum * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn det_pow_matches_powf() {
        for &(x, y) in &[
            (0.5, 1.0 / 3.0),
            (0.01, 2.0 / 3.0),
            (0.9999, 4.0 / 3.0),
            (1e-16, 1.0),
        ] {
            let (a, b) = (det_pow(x, y), f64::powf(x, y));
            assert!((a - b).abs() <= 1e-14 * b, "{x}^{y}: {a} vs {b}");
        }
        assert_eq!(det_pow(1.0, 2.0), 1.0);
    }
}
