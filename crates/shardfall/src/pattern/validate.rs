//! Pattern validation: the errors of the pattern stage and the invariants the exact
//! cutter relies on, checked by [`Pattern::validate`].

use std::path::PathBuf;

use glam::DVec3;

use super::generate::MAX_CELLS;
use super::polytope::{Clipper, Polytope, BOX_TAG};
use super::{Material, Pattern};
use crate::math::rng::Rng;

/// Why a pattern could not be generated, read or accepted.
///
/// Bad input (the file or the arguments) is reported with the cell and plane at fault;
/// generated patterns never fail validation, so a failure on one is a bug to report.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PatternError {
    /// A material name other than `concrete` or `wood`.
    #[error("unknown material {0:?} (expected concrete or wood)")]
    UnknownMaterial(String),
    /// A generator was asked for no cell or too many, or a file holds none or too many.
    #[error("{requested} cells requested; patterns have 1 to {max} cells")]
    CellCount {
        /// The number asked for (or found in the file).
        requested: usize,
        /// The largest number allowed.
        max: usize,
    },
    /// `SitePacking::Centered` with a negative or non-finite strength.
    #[error("site packing strength {strength} must be finite and non-negative")]
    Packing {
        /// The strength given.
        strength: f64,
    },
    /// The text is not JSON; the message has the line and column.
    #[error("not valid JSON: {message}")]
    Json {
        /// What the parser found, and where.
        message: String,
    },
    /// Valid JSON, but not a pattern file: wrong format string, missing field, wrong type
    /// or array length. The message names the cell and plane.
    #[error("not a shardfall pattern file: {message}")]
    Format {
        /// What is wrong, and where.
        message: String,
    },
    /// A pattern file of a version this build cannot read.
    #[error("pattern file version {found} is not supported (this build reads version 1)")]
    Version {
        /// The version in the file.
        found: u64,
    },
    /// The grain does not match the material (wood: exactly `[0, 0, 1]`, concrete: none).
    /// Rotate the placement rather than the pattern.
    #[error("grain: {message}")]
    Grain {
        /// What is wrong.
        message: String,
    },
    /// A NaN or infinite coordinate (`null` or an overflowing number in a file).
    #[error("cell {cell}: {} is not finite", match plane { Some(p) => format!("plane {p}"), None => "site".to_string() })]
    NonFinite {
        /// The cell.
        cell: usize,
        /// The plane, or `None` for the site.
        plane: Option<usize>,
    },
    /// A normal whose length is not 1 within `1e-9` (zero, or not normalised).
    #[error("cell {cell} plane {plane}: normal has length {length}, expected 1")]
    ZeroNormal {
        /// The cell.
        cell: usize,
        /// The plane.
        plane: usize,
        /// The normal's length.
        length: f64,
    },
    /// `neighbor` is below `-1`, not a cell index, or the cell itself.
    #[error("cell {cell} plane {plane}: neighbor {neighbor} is not -1 or another cell's index")]
    NeighborOutOfRange {
        /// The cell.
        cell: usize,
        /// The plane.
        plane: usize,
        /// The neighbor found.
        neighbor: i64,
    },
    /// Two planes of one cell name the same neighbor.
    #[error("cell {cell} plane {plane}: neighbor {neighbor} already has a plane in this cell")]
    DuplicateNeighbor {
        /// The cell.
        cell: usize,
        /// The second plane naming the neighbor.
        plane: usize,
        /// The neighbor.
        neighbor: usize,
    },
    /// The neighbor does not carry this plane bit-identically with the normal negated.
    #[error(
        "cell {cell} plane {plane}: cell {neighbor} does not store the same plane negated \
         (bit for bit) with neighbor {cell}"
    )]
    Asymmetric {
        /// The cell.
        cell: usize,
        /// The plane.
        plane: usize,
        /// The neighbor that lacks the mirror plane.
        neighbor: usize,
    },
    /// A stored plane disagrees with the bisector of the two sites by more than `1e-9`
    /// (relative), or the sites coincide. The cutter would use the bisector instead.
    #[error("cell {cell} plane {plane}: not the perpendicular bisector of the two sites")]
    NotBisector {
        /// The cell.
        cell: usize,
        /// The plane.
        plane: usize,
    },
    /// The cell has no volume inside the box `[-2, 2]³`.
    #[error("cell {cell} is empty inside the box [-2, 2]^3")]
    EmptyCell {
        /// The cell.
        cell: usize,
    },
    /// The cell's site is not strictly inside this plane of its cell.
    #[error("cell {cell}: site is not strictly inside plane {plane}")]
    SiteOutside {
        /// The cell.
        cell: usize,
        /// The plane the site is on or beyond.
        plane: usize,
    },
    /// Two cells overlap: a sample point lies inside both.
    #[error("cells {a} and {b} overlap at {point:?}")]
    Overlap {
        /// One cell.
        a: usize,
        /// The other cell.
        b: usize,
        /// A point inside both.
        point: [f64; 3],
    },
    /// The cells leave a gap: a sample point lies in none.
    #[error("no cell contains {point:?}: the cells leave a gap")]
    Gap {
        /// A point in no cell.
        point: [f64; 3],
    },
    /// The cells' volumes inside the box `[-2, 2]³` do not add up to the box's.
    #[error("cell volumes inside the box [-2, 2]^3 add up to {total}, expected {expected}")]
    VolumeMismatch {
        /// The sum found.
        total: f64,
        /// The box volume.
        expected: f64,
    },
    /// A pattern of a library file failed; `source` says why.
    #[error("pattern {index} of the library: {source}")]
    Library {
        /// The pattern's position in the file.
        index: usize,
        /// What is wrong with it.
        source: Box<PatternError>,
    },
    /// Reading or writing a file failed.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's message.
        message: String,
    },
}

/// What [`Pattern::validate`] measured on a valid pattern.
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct PatternReport {
    /// Number of cells.
    pub cells: usize,
    /// Planes stored, over all cells (a shared plane counts once per cell).
    pub planes: usize,
    /// Of those, split planes (`neighbor = -1`).
    pub split_planes: usize,
    /// Most planes of one cell.
    pub max_planes: usize,
    /// Cells bounded within the box `[-1e6, 1e6]³`; the others reach to infinity.
    pub bounded_cells: usize,
    /// Smallest volume of a cell inside the unit ball (the blast), approximated by the
    /// 384-face polyhedron circumscribed about the ball (slightly over: the polyhedron
    /// has about 1% more volume than the ball).
    pub min_cell_volume: f64,
    /// Sum of the cell volumes inside the box `[-2, 2]³` (64 for a valid pattern).
    pub box_volume: f64,
    /// Sample points tested for the tiling.
    pub samples: usize,
    /// Of those, points skipped for lying within `1e-9` of a deciding plane.
    pub samples_skipped: usize,
}

/// Allowed deviation of a normal's length from 1.
const UNIT_TOL: f64 = 1e-9;
/// Allowed (relative) disagreement with the bisector of the sites.
const BISECTOR_TOL: f64 = 1e-9;
/// Half the side of the tiling box.
const BOX_HALF: f64 = 2.0;
/// Allowed relative error of the summed volumes.
const VOLUME_TOL: f64 = 1e-9;
/// Points within this distance of a plane are not used by the sampling test.
const SAMPLE_BAND: f64 = 1e-9;
/// Number of sample points, and their fixed seed.
const SAMPLES: usize = 20_000;
const SAMPLE_SEED: u64 = 0x5A3D_FA11_0000_0001;
/// The box within which a cell counts as bounded.
const BOUNDED_HALF: f64 = 1e6;
/// Grid of tangent planes per cube face for the unit-ball approximation.
const BALL_GRID: usize = 8;

impl Pattern {
    /// Checks every invariant the cutter relies on, in this order, and measures the pattern:
    ///
    /// 1. At least one and at most `MAX_CELLS + 2` cells (the largest wood pattern); the
    ///    grain is `Some(+Z)` exactly for wood and `None` for concrete.
    /// 2. Every number finite; every normal of unit length within `1e-9` (never
    ///    renormalised: what is stored is what the cutter gets).
    /// 3. `neighbor` is `-1` or another cell's index, at most once per cell.
    /// 4. Symmetry: if cell `i` has a plane with `neighbor = j`, cell `j` has one with
    ///    `neighbor = i`, the bit-identical point and the exactly negated normal.
    /// 5. Bisector contract: that plane agrees within `1e-9` (relative) with the
    ///    perpendicular bisector of the two sites (across the grain for wood: `z`
    ///    dropped), which is what the cutter uses in its place.
    /// 6. Every site lies strictly inside every plane of its cell.
    /// 7. Tiling: every cell clipped to the box `[-2, 2]³` has positive volume; 20 000
    ///    seeded points of the box, each farther than `1e-9` from the planes deciding it,
    ///    lie in exactly one cell; the clipped volumes add up to `64` within `1e-9`
    ///    (relative). Patterns live in the frame where the blast is the unit ball, so
    ///    every cell must reach into that box.
    ///
    /// Cost: a few clips per cell and 20 000 point tests; milliseconds for hundreds of
    /// cells. [`Pattern::from_json`] calls it.
    ///
    /// # Errors
    /// The first broken invariant, naming the cell and plane.
    pub fn validate(&self) -> Result<PatternReport, PatternError> {
        let n = self.cells.len();
        let max = MAX_CELLS + 2;
        if n == 0 || n > max {
            return Err(PatternError::CellCount { requested: n, max });
        }
        self.check_grain()?;
        let across_grain = self.grain.is_some();
        let mut report = PatternReport {
            cells: n,
            ..PatternReport::default()
        };

        // Per-plane checks, and each cell's (neighbor, plane) list for the symmetry check.
        let mut by_neighbor: Vec<Vec<(usize, usize)>> = Vec::with_capacity(n);
        for (i, cell) in self.cells.iter().enumerate() {
            if !cell.site.is_finite() {
                return Err(PatternError::NonFinite {
                    cell: i,
                    plane: None,
                });
            }
            let mut list = Vec::with_capacity(cell.planes.len());
            for (k, plane) in cell.planes.iter().enumerate() {
                if !(plane.point.is_finite() && plane.normal.is_finite()) {
                    return Err(PatternError::NonFinite {
                        cell: i,
                        plane: Some(k),
                    });
                }
                let length = plane.normal.length();
                if (length - 1.0).abs() > UNIT_TOL {
                    return Err(PatternError::ZeroNormal {
                        cell: i,
                        plane: k,
                        length,
                    });
                }
                let j = plane.neighbor;
                if j == -1 {
                    report.split_planes += 1;
                    continue;
                }
                if j < -1 || j as usize >= n || j as usize == i {
                    return Err(PatternError::NeighborOutOfRange {
                        cell: i,
                        plane: k,
                        neighbor: i64::from(j),
                    });
                }
                list.push((j as usize, k));
            }
            list.sort_unstable();
            if let Some(w) = list.windows(2).find(|w| w[0].0 == w[1].0) {
                return Err(PatternError::DuplicateNeighbor {
                    cell: i,
                    plane: w[1].1,
                    neighbor: w[1].0,
                });
            }
            report.planes += cell.planes.len();
            report.max_planes = report.max_planes.max(cell.planes.len());
            by_neighbor.push(list);
        }

        for (i, cell) in self.cells.iter().enumerate() {
            for &(j, k) in &by_neighbor[i] {
                let plane = &cell.planes[k];
                let mirror = by_neighbor[j]
                    .binary_search_by_key(&i, |&(nb, _)| nb)
                    .ok()
                    .map(|m| &self.cells[j].planes[by_neighbor[j][m].1]);
                let negated = |a: DVec3, b: DVec3| {
                    (-a).to_array()
                        .iter()
                        .zip(b.to_array())
                        .all(|(x, y)| x.to_bits() == y.to_bits())
                };
                let same = |a: DVec3, b: DVec3| {
                    a.to_array()
                        .iter()
                        .zip(b.to_array())
                        .all(|(x, y)| x.to_bits() == y.to_bits())
                };
                match mirror {
                    Some(m) if same(plane.point, m.point) && negated(plane.normal, m.normal) => {}
                    _ => {
                        return Err(PatternError::Asymmetric {
                            cell: i,
                            plane: k,
                            neighbor: j,
                        })
                    }
                }
                if !is_bisector(
                    cell.site,
                    self.cells[j].site,
                    plane.point,
                    plane.normal,
                    across_grain,
                ) {
                    return Err(PatternError::NotBisector { cell: i, plane: k });
                }
            }
            for (k, plane) in cell.planes.iter().enumerate() {
                // Strict: a site on its own face would make that cell degenerate there.
                if plane.normal.dot(cell.site - plane.point) >= 0.0 {
                    return Err(PatternError::SiteOutside { cell: i, plane: k });
                }
            }
        }

        self.check_tiling(&mut report)?;
        Ok(report)
    }

    fn check_grain(&self) -> Result<(), PatternError> {
        match (self.material, self.grain) {
            (Material::Concrete, None) => Ok(()),
            (Material::Wood, Some(g)) if g == DVec3::Z => Ok(()),
            (Material::Concrete, Some(_)) => Err(PatternError::Grain {
                message: "concrete patterns have no grain".into(),
            }),
            (Material::Wood, g) => Err(PatternError::Grain {
                message: format!(
                    "wood patterns need grain [0, 0, 1] exactly, found {:?}",
                    g.map(|g| g.to_array())
                ),
            }),
        }
    }

    /// Volumes, boundedness and the sampling test (invariant 7).
    fn check_tiling(&self, report: &mut PatternReport) -> Result<(), PatternError> {
        let half = DVec3::splat(BOX_HALF);
        let big = DVec3::splat(BOUNDED_HALF);
        let ball = ball_planes();
        let mut bounds = Vec::with_capacity(self.cells.len());
        let mut total = 0.0;
        let mut min_ball = f64::INFINITY;
        let mut clipper = Clipper::new();
        for (i, cell) in self.cells.iter().enumerate() {
            let mut inside = Polytope::cuboid(-half, half, 1e-12);
            let mut far = Polytope::cuboid(-big, big, 1e-13 * BOUNDED_HALF);
            for (k, p) in cell.planes.iter().enumerate() {
                let offset = p.normal.dot(p.point);
                clipper.clip(&mut inside, p.normal, offset, k);
                clipper.clip(&mut far, p.normal, offset, k);
            }
            let volume = inside.volume();
            let Some(b) = inside.bounds().filter(|_| volume > 0.0) else {
                return Err(PatternError::EmptyCell { cell: i });
            };
            if !far.is_empty() && far.faces.iter().all(|f| f.tag < BOX_TAG) {
                report.bounded_cells += 1;
            }
            total += volume;
            bounds.push(b);
            let mut in_ball = inside;
            for n in &ball {
                if in_ball.max_dist_sq(DVec3::ZERO) <= 1.0 {
                    break;
                }
                clipper.clip(&mut in_ball, *n, 1.0, usize::MAX);
            }
            min_ball = min_ball.min(in_ball.volume());
        }
        report.box_volume = total;
        report.min_cell_volume = min_ball;

        let mut rng = Rng::new(SAMPLE_SEED);
        'points: for _ in 0..SAMPLES {
            let x = DVec3::new(
                rng.range(-BOX_HALF, BOX_HALF),
                rng.range(-BOX_HALF, BOX_HALF),
                rng.range(-BOX_HALF, BOX_HALF),
            );
            report.samples += 1;
            let mut first = None;
            for (c, &(lo, hi)) in bounds.iter().enumerate() {
                let pad = DVec3::splat(SAMPLE_BAND);
                if x.cmplt(lo - pad).any() || x.cmpgt(hi + pad).any() {
                    continue;
                }
                let mut near = false;
                let mut out = false;
                for p in &self.cells[c].planes {
                    let s = p.normal.dot(x - p.point);
                    if s > SAMPLE_BAND {
                        out = true;
                        break;
                    }
                    near |= s >= -SAMPLE_BAND;
                }
                if out {
                    continue;
                }
                if near {
                    report.samples_skipped += 1;
                    continue 'points;
                }
                if let Some(a) = first {
                    return Err(PatternError::Overlap {
                        a,
                        b: c,
                        point: x.to_array(),
                    });
                }
                first = Some(c);
            }
            if first.is_none() {
                return Err(PatternError::Gap {
                    point: x.to_array(),
                });
            }
        }

        let expected = (2.0 * BOX_HALF).powi(3);
        if (total - expected).abs() > VOLUME_TOL * expected {
            return Err(PatternError::VolumeMismatch { total, expected });
        }
        Ok(())
    }
}

/// True when `(point, normal)` is, within [`BISECTOR_TOL`], the perpendicular bisector
/// of `si` and `sj` with the normal towards `sj`; `across_grain` drops `z` first.
fn is_bisector(si: DVec3, sj: DVec3, point: DVec3, normal: DVec3, across_grain: bool) -> bool {
    let mut d = sj - si;
    let mut mid = (si + sj) * 0.5;
    if across_grain {
        d.z = 0.0;
        mid.z = 0.0;
    }
    let scale = 1.0f64
        .max(si.abs().max_element())
        .max(sj.abs().max_element());
    let len = d.length();
    if len <= 1e-12 * scale {
        return false;
    }
    let b = d / len;
    (normal - b).length() <= BISECTOR_TOL && b.dot(point - mid).abs() <= BISECTOR_TOL * scale
}

/// Normals of the planes tangent to the unit ball at a grid on each cube face, pushed
/// to the sphere: a circumscribed polyhedron built without trigonometry.
fn ball_planes() -> Vec<DVec3> {
    let mut out = Vec::with_capacity(6 * BALL_GRID * BALL_GRID);
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            for a in 0..BALL_GRID {
                for b in 0..BALL_GRID {
                    let u = -1.0 + (2.0 * a as f64 + 1.0) / BALL_GRID as f64;
                    let v = -1.0 + (2.0 * b as f64 + 1.0) / BALL_GRID as f64;
                    let mut p = [0.0; 3];
                    p[axis] = sign;
                    p[(axis + 1) % 3] = u;
                    p[(axis + 2) % 3] = v;
                    out.push(DVec3::from_array(p).normalize());
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::SitePacking;

    #[test]
    fn ball_approximation_is_close() {
        let one = Pattern::concrete(1, 0, SitePacking::Uniform).unwrap();
        let v = one.validate().unwrap().min_cell_volume;
        let ball = 4.0 / 3.0 * std::f64::consts::PI;
        assert!(v > ball && v < ball * 1.01, "{v}");
    }
}
