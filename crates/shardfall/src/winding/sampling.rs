//! Volume of the solid a winding number defines, by stratified sampling.

use glam::DVec3;

use super::WindingNumber;
use crate::math::rng::Rng;

/// Estimates the volume of `{p in bounds : wn.inside(p)}` and its standard error.
///
/// The box `bounds = (min, max)` is cut into `n³` equal cells with `n = ⌈samples^⅓⌉`
/// (so at least `samples` points), and one point is drawn uniformly in each cell (a
/// jittered grid, seeded by `seed`). Stratification makes the error come only from the
/// cells the surface crosses: about `V · N^(-2/3)` instead of Monte Carlo's `V · N^(-1/2)`
/// for `N` points.
///
/// The standard error is estimated from pairs of neighbouring cells along x:
/// `(V/N) · sqrt(Σ_pairs (y_a − y_b)²)` with `y` the 0/1 inside indicators. Each pair
/// term's expectation is the sum of the two cells' variances plus the square of the
/// difference of their means, so the estimate is conservative.
///
/// Returns `(0, 0)` for an empty or inverted box or `samples == 0`.
#[must_use]
pub fn solid_volume_by_sampling(
    wn: &WindingNumber,
    bounds: (DVec3, DVec3),
    samples: usize,
    seed: u64,
) -> (f64, f64) {
    let (lo, hi) = bounds;
    let size = hi - lo;
    if samples == 0
        || size.min_element().partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        || !size.is_finite()
    {
        return (0.0, 0.0);
    }
    let mut n = (samples as f64).cbrt().round().max(1.0) as usize;
    while n * n * n < samples {
        n += 1;
    }
    let cell = size / n as f64;
    let mut rng = Rng::new(seed);
    let mut inside = 0usize;
    let mut pair_sq = 0usize;
    let mut row = Vec::with_capacity(n);
    for k in 0..n {
        for j in 0..n {
            row.clear();
            for i in 0..n {
                let jitter = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64());
                let p = lo + (DVec3::new(i as f64, j as f64, k as f64) + jitter) * cell;
                row.push(wn.inside(p));
            }
            inside += row.iter().filter(|&&b| b).count();
            pair_sq += row.chunks_exact(2).filter(|c| c[0] != c[1]).count();
        }
    }
    let total = (n * n * n) as f64;
    let volume = size.x * size.y * size.z;
    let estimate = volume * inside as f64 / total;
    let error = volume / total * (pair_sq as f64).sqrt();
    (estimate, error)
}
