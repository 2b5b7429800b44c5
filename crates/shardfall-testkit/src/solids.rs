//! Comparing two solids by sampling where their inside tests disagree.

use glam::DVec3;
use shardfall::math::rng::Rng;
use shardfall::winding::WindingNumber;

/// `∫ (1[a inside] − 1[b inside])` over `bounds`, by one jittered point in each of `n³`
/// equal cells (seeded), and its standard error.
///
/// The indicator difference is nonzero only between the two solids' surfaces, so this
/// resolves volume differences far below the sampling error of either volume: use it
/// to compare a repaired or fractured solid with the solid a winding number defines.
#[must_use]
pub fn signed_difference(
    a: &WindingNumber,
    b: &WindingNumber,
    bounds: (DVec3, DVec3),
    n: usize,
    seed: u64,
) -> (f64, f64) {
    let (lo, hi) = bounds;
    let cell = (hi - lo) / n.max(1) as f64;
    let mut rng = Rng::new(seed);
    let (mut sum, mut sq) = (0i64, 0i64);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let jitter = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64());
                let p = lo + (DVec3::new(i as f64, j as f64, k as f64) + jitter) * cell;
                let d = i64::from(a.inside(p)) - i64::from(b.inside(p));
                sum += d;
                sq += d * d;
            }
        }
    }
    let dv = cell.x * cell.y * cell.z;
    (sum as f64 * dv, (sq as f64).sqrt() * dv)
}
