//! The grain of wood: the principal axis of a part's surface, by area-weighted PCA.

use glam::{DMat3, DVec3};

use crate::mesh::Mesh;

/// Area-weighted moments of a set of triangles, about a reference point (positions are
/// taken relative to it, so large world coordinates cost no precision).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Moments {
    /// Total area.
    pub area: f64,
    /// Σ area × centroid.
    pub first: DVec3,
    /// Σ ∫ x xᵀ dA over each triangle (exact for a linear element).
    pub second: DMat3,
    /// Σ area × unit normal (the vector area).
    pub vector_area: DVec3,
    /// Σ area × n nᵀ.
    pub normal_second: DMat3,
}

impl Default for Moments {
    /// All zero (glam's `DMat3::default()` is the identity, which must not leak in here).
    fn default() -> Self {
        Moments {
            area: 0.0,
            first: DVec3::ZERO,
            second: DMat3::ZERO,
            vector_area: DVec3::ZERO,
            normal_second: DMat3::ZERO,
        }
    }
}

fn outer(u: DVec3, v: DVec3) -> DMat3 {
    DMat3::from_cols(u * v.x, u * v.y, u * v.z)
}

impl Moments {
    /// Adds the triangle `a, b, c` (already relative to the reference point).
    pub fn add(&mut self, a: DVec3, b: DVec3, c: DVec3) {
        let cross = (b - a).cross(c - a);
        let twice = cross.length();
        if twice.is_nan() || twice <= 0.0 {
            return;
        }
        let area = 0.5 * twice;
        let s = a + b + c;
        self.area += area;
        self.first += s * (area / 3.0);
        self.second += (outer(a, a) + outer(b, b) + outer(c, c) + outer(s, s)) * (area / 12.0);
        self.vector_area += cross * 0.5;
        let n = cross / twice;
        self.normal_second += outer(n, n) * area;
    }

    /// Area-weighted centroid relative to the reference point; `None` without area.
    pub fn centroid(&self) -> Option<DVec3> {
        (self.area > 0.0).then(|| self.first / self.area)
    }

    /// Covariance of the surface about its centroid (per unit area).
    pub fn covariance(&self) -> DMat3 {
        let Some(m) = self.centroid() else {
            return DMat3::ZERO;
        };
        self.second * (1.0 / self.area) - outer(m, m)
    }
}

/// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations: eigenvalues
/// in descending order and their unit eigenvectors.
pub(crate) fn sym_eigen(m: DMat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = [
        [m.x_axis.x, m.y_axis.x, m.z_axis.x],
        [m.x_axis.y, m.y_axis.y, m.z_axis.y],
        [m.x_axis.z, m.y_axis.z, m.z_axis.z],
    ];
    // Symmetrise (the sums above are symmetric up to rounding).
    for (p, q) in [(0, 1), (0, 2), (1, 2)] {
        let s = 0.5 * (a[p][q] + a[q][p]);
        a[p][q] = s;
        a[q][p] = s;
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..32 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off.is_nan() || off <= 1e-300 || off <= scale * 1e-18 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = if theta.is_finite() {
                theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
            } else {
                0.0
            };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A ← Jᵀ A J with J the rotation in the (p, q) plane.
            for row in &mut a {
                let (x, y) = (row[p], row[q]);
                row[p] = c * x - s * y;
                row[q] = s * x + c * y;
            }
            let (row_p, row_q) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * row_p[k] - s * row_q[k];
                a[q][k] = s * row_p[k] + c * row_q[k];
            }
            for row in &mut v {
                let (x, y) = (row[p], row[q]);
                row[p] = c * x - s * y;
                row[q] = s * x + c * y;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let values = order.map(|i| a[i][i]);
    let vectors = order.map(|i| DVec3::new(v[0][i], v[1][i], v[2][i]).normalize_or(DVec3::Y));
    (values, vectors)
}

/// `axis` or its opposite, whichever has a positive coordinate of largest magnitude (so a
/// trunk's axis points up in a y-up or z-up scene, and equal inputs give equal signs).
pub(crate) fn canonical_sign(axis: DVec3) -> DVec3 {
    let a = axis.abs();
    let big = if a.x >= a.y && a.x >= a.z {
        axis.x
    } else if a.y >= a.z {
        axis.y
    } else {
        axis.z
    };
    if big < 0.0 {
        -axis
    } else {
        axis
    }
}

/// The positional principal axis when the spread along it is clearly the largest
/// (`λ1 ≥ ratio² · λ2`); `None` otherwise.
fn positional_axis(m: &Moments, ratio: f64) -> Option<DVec3> {
    if m.area.is_nan() || m.area <= 0.0 {
        return None;
    }
    let (values, vectors) = sym_eigen(m.covariance());
    (values[0] > 0.0 && values[0] >= ratio * ratio * values[1].max(0.0))
        .then(|| canonical_sign(vectors[0]))
}

/// The direction the surface's normals avoid (a tube's normals are all perpendicular to
/// its axis), when it is clear: the smallest eigenvalue of Σ A n nᵀ at most `ratio` times
/// the middle one; `None` otherwise.
fn normal_axis(m: &Moments, ratio: f64) -> Option<DVec3> {
    if m.area.is_nan() || m.area <= 0.0 {
        return None;
    }
    let (values, vectors) = sym_eigen(m.normal_second);
    (values[1] > 0.0 && values[2] <= ratio * values[1]).then(|| canonical_sign(vectors[2]))
}

/// Moments of every triangle of `mesh` for which `keep` holds, about its first vertex.
fn moments_where(mesh: &Mesh, mut keep: impl FnMut([DVec3; 3]) -> bool) -> Moments {
    let mut m = Moments::default();
    let Some(&origin) = mesh.positions.first() else {
        return m;
    };
    let n = mesh.positions.len();
    for tri in &mesh.indices {
        if tri.iter().any(|&i| i as usize >= n) {
            continue;
        }
        let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
        if keep([a, b, c]) {
            m.add(a - origin, b - origin, c - origin);
        }
    }
    m
}

/// The unit grain axis of a wood part: the principal axis of its surface by area-weighted
/// PCA (the direction of largest spread). The sign is fixed so that the coordinate of
/// largest magnitude is positive (a trunk's axis points up).
///
/// When the spread has no clearly largest direction (λ1 and λ2 within 0.1 %, e.g. a
/// sphere), the direction the normals avoid is used if there is one (a short, thick
/// tube), else `+Y`. A mesh without area gives `+Y`. Never panics: triangles with
/// out-of-range indices or non-finite area are skipped.
#[must_use]
pub fn grain_axis(mesh: &Mesh) -> DVec3 {
    let m = moments_where(mesh, |_| true);
    axis_of(&m)
}

pub(crate) fn axis_of(m: &Moments) -> DVec3 {
    positional_axis(m, 1.0005)
        .or_else(|| normal_axis(m, 0.5))
        .unwrap_or(DVec3::Y)
}

/// The grain axis near a point: PCA of the triangles that come within `radius` of `at`,
/// used to orient the wood pattern at a blast (a bent branch has a different grain at
/// each end).
///
/// Near a blast only a short piece of a thick trunk may lie within the radius, and the
/// spread of a short tube is largest across it, not along it. So the local positional
/// axis is used only when it is clearly elongated (λ1 ≥ 2.25 λ2), else the direction the
/// local normals avoid (clear when its eigenvalue is at most a quarter of the middle one),
/// and otherwise — no triangle in reach, a flat or round patch, a non-finite `at` or a
/// radius that is not positive — the whole mesh's [`grain_axis`].
#[must_use]
pub fn grain_axis_near(mesh: &Mesh, at: DVec3, radius: f64) -> DVec3 {
    if !(at.is_finite() && radius > 0.0 && radius.is_finite()) {
        return grain_axis(mesh);
    }
    let r2 = radius * radius;
    let m = moments_where(mesh, |[a, b, c]| {
        closest_on_triangle(at, a, b, c).distance_squared(at) <= r2
    });
    positional_axis(&m, 1.5)
        .or_else(|| normal_axis(&m, 0.25))
        .unwrap_or_else(|| grain_axis(mesh))
}

/// The point of triangle `a, b, c` closest to `p` (Ericson, Real-Time Collision
/// Detection, 5.1.5); degenerate triangles give a point on their edges.
pub(crate) fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = va + vb + vc;
    if denom == 0.0 || !denom.is_finite() {
        // Degenerate: the nearest vertex is close enough for a reach test.
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| x.distance_squared(p).total_cmp(&y.distance_squared(p)))
            .unwrap_or(a);
    }
    let v = vb / denom;
    let w = vc / denom;
    a + ab * v + ac * w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_of_a_rotated_diagonal() {
        let r =
            glam::DMat3::from_quat(glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1));
        let d = DMat3::from_diagonal(DVec3::new(5.0, 2.0, 0.5));
        let (values, vectors) = sym_eigen(r * d * r.transpose());
        assert!((values[0] - 5.0).abs() < 1e-12 && (values[1] - 2.0).abs() < 1e-12);
        assert!((values[2] - 0.5).abs() < 1e-12);
        assert!(vectors[0].dot(r.x_axis).abs() > 1.0 - 1e-12);
        assert!(vectors[2].dot(r.z_axis).abs() > 1.0 - 1e-12);
    }

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let inside = closest_on_triangle(DVec3::new(0.2, 0.2, 1.0), a, b, c);
        assert!(inside.distance(DVec3::new(0.2, 0.2, 0.0)) < 1e-12);
        assert_eq!(closest_on_triangle(DVec3::new(-1.0, -1.0, 0.0), a, b, c), a);
        assert_eq!(
            closest_on_triangle(DVec3::new(0.5, -1.0, 0.0), a, b, c),
            DVec3::new(0.5, 0.0, 0.0)
        );
    }
}

#[cfg(test)]
mod eigen_tests {
    use super::*;

    #[test]
    fn eigen_of_a_branch_covariance() {
        let m = DMat3::from_cols_array(&[
            0.2385670470234182,
            0.06014836212308107,
            -0.2943212024447667,
            0.06014836212308107,
            0.021145735178958645,
            -0.07460685367850134,
            -0.2943212024447667,
            -0.07460685367850134,
            0.36368278085862715,
        ]);
        let (values, vectors) = sym_eigen(m);
        for k in 0..3 {
            let r = m * vectors[k] - vectors[k] * values[k];
            assert!(r.length() < 1e-9, "{values:?} {vectors:?} {k}");
        }
    }
}
