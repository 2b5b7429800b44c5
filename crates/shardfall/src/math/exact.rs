//! Exact signs on an integer grid, behind an `f64` filter.
//!
//! Coordinates are `i64` grid units (|x| < 2^41), planes are `n·x + d` with |n| < 2^28 and
//! |d| < 2^54, so a plane value fits an `i128` with room to spare and the largest
//! predicate (a 3×3 determinant of plane values) fits a 256-bit integer. Every predicate
//! first tries `f64` with a conservative error bound and only falls back to [`I256`] near
//! zero, which on real input is rare.
//!
//! Exact zeros are broken by one symbolic perturbation for the whole cut: the mesh is moved
//! by `δ = (ε, ε², ε³)` with `ε → 0⁺`. A predicate whose exact value is zero then takes the
//! sign of its first non-vanishing coefficient in `δ`, so every point made from the mesh
//! lies strictly on one side of every plane, consistently for all cells.

use ethnum::I256;

/// A grid point.
pub(crate) type Coord = [i64; 3];

/// A plane `n·x + d = 0` with integer coefficients; `n·x + d > 0` is its positive side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct IPlane {
    pub n: [i64; 3],
    pub d: i128,
}

impl IPlane {
    /// The exact value at a grid point.
    #[inline]
    pub fn eval(&self, x: &Coord) -> i128 {
        i128::from(self.n[0]) * i128::from(x[0])
            + i128::from(self.n[1]) * i128::from(x[1])
            + i128::from(self.n[2]) * i128::from(x[2])
            + self.d
    }

    /// The sign of `n·δ`: the side a point exactly on the plane is pushed to.
    #[inline]
    pub fn lex_sign(&self) -> i8 {
        lex_sign_i128(
            i128::from(self.n[0]),
            i128::from(self.n[1]),
            i128::from(self.n[2]),
        )
    }

    /// The same plane reduced by the gcd of its coefficients, first non-zero normal
    /// component positive. Returns the plane and whether it was negated.
    pub fn canonical(self) -> (IPlane, bool) {
        let mut g = gcd_u128(self.d.unsigned_abs(), 0);
        for c in self.n {
            g = gcd_u128(g, u128::from(c.unsigned_abs()));
        }
        let g = g.max(1);
        let mut p = IPlane {
            n: [
                (i128::from(self.n[0]) / g as i128) as i64,
                (i128::from(self.n[1]) / g as i128) as i64,
                (i128::from(self.n[2]) / g as i128) as i64,
            ],
            d: self.d / g as i128,
        };
        let flip = p.lex_sign() < 0;
        if flip {
            p = p.negated();
        }
        (p, flip)
    }

    /// The plane with the other orientation.
    #[must_use]
    pub fn negated(self) -> IPlane {
        IPlane {
            n: [-self.n[0], -self.n[1], -self.n[2]],
            d: -self.d,
        }
    }

    /// Normal as `f64`.
    pub fn normal_f64(&self) -> [f64; 3] {
        [self.n[0] as f64, self.n[1] as f64, self.n[2] as f64]
    }
}

fn gcd_u128(mut a: u128, mut b: u128) -> u128 {
    while b != 0 {
        let t = a % b;
        a = b;
        b = t;
    }
    a
}

/// `v as f64`, correctly rounded like the cast, but through the one-instruction `i64`
/// conversion when `v` fits (plane values of real meshes do); the `i128` cast is a library
/// call several times slower.
///
/// Below 2^106 in magnitude (plane values of large meshes), `v = a·2^53 + b` with
/// `0 <= b < 2^53` and `|a| <= 2^53`: both terms are exact doubles, so their one rounded
/// sum is `v` correctly rounded, to nearest with ties to even, as the cast rounds.
#[inline]
pub(crate) fn to_f64(v: i128) -> f64 {
    match i64::try_from(v) {
        Ok(s) => s as f64,
        Err(_) if (v >> 106) == 0 || (v >> 106) == -1 => {
            const TWO_53: f64 = 9_007_199_254_740_992.0;
            let a = (v >> 53) as i64;
            let b = (v & ((1i128 << 53) - 1)) as i64;
            a as f64 * TWO_53 + b as f64
        }
        Err(_) => v as f64,
    }
}

#[inline]
fn sign_i256(v: I256) -> i8 {
    if v > I256::ZERO {
        1
    } else if v < I256::ZERO {
        -1
    } else {
        0
    }
}

#[inline]
fn wide(v: i128) -> I256 {
    I256::from(v)
}

/// Sign of a plane value at a mesh vertex, perturbed: never zero.
#[inline]
pub(crate) fn sign_vertex(value: i128, plane: &IPlane) -> i8 {
    match value.signum() {
        0 => plane.lex_sign(),
        s => s as i8,
    }
}

/// Sign of plane `Q` at the point where mesh edge `a→b` crosses plane `P`, perturbed.
///
/// `pa, pb` are `P` at the edge's ends (opposite perturbed signs), `qa, qb` are `Q` there.
/// `Q(E) = (qa·pb − pa·qb) / (pb − pa)`; at an exact zero the δ-coefficient
/// `(pb − pa)·n_Q − (qb − qa)·n_P` decides.
#[cfg(test)]
pub(crate) fn sign_edge_point(
    pa: i128,
    pb: i128,
    qa: i128,
    qb: i128,
    np: &[i64; 3],
    nq: &[i64; 3],
) -> i8 {
    let f = [to_f64(pa), to_f64(pb), to_f64(qa), to_f64(qb)];
    sign_edge_point_f(pa, pb, qa, qb, f, np, nq)
}

/// [`sign_edge_point`] with `f = [pa, pb, qa, qb]` already converted by [`to_f64`] (the
/// caller keeps them per plane).
#[inline]
pub(crate) fn sign_edge_point_f(
    pa: i128,
    pb: i128,
    qa: i128,
    qb: i128,
    f: [f64; 4],
    np: &[i64; 3],
    nq: &[i64; 3],
) -> i8 {
    let den = pb - pa;
    let den_sign = den.signum() as i8;
    let (fa, fb) = (f[2] * f[1], f[0] * f[3]);
    let approx = fa - fb;
    let bound = (fa.abs() + fb.abs()) * 4.0 * f64::EPSILON;
    let num_sign = if approx > bound {
        1
    } else if approx < -bound {
        -1
    } else {
        sign_i256(wide(qa) * wide(pb) - wide(pa) * wide(qb))
    };
    if num_sign != 0 {
        return num_sign * den_sign;
    }
    let dq = qb - qa;
    let w = |k: usize| den * i128::from(nq[k]) - dq * i128::from(np[k]);
    let s = lex_sign_i128(w(0), w(1), w(2));
    s * den_sign
}

/// [`sign_edge_point`] from `f64` values alone, when they decide it: `pa, pb` are
/// approximations of `P` at the edge's ends within `ep` of the exact values, `qa, qb` of
/// `Q` within `eq`. `None` when an end is within its bound of `P` (the denominator's
/// sign is not certain) or the numerator is within its error bound of zero; the exact
/// predicate decides those.
///
/// The numerator `qa·pb − pa·qb` differs from the one of the approximations by at most
/// `ep (|qa| + |qb| + eq) + eq (|pa| + |pb| + ep)` (each product moves by its factors'
/// errors times the other factors, bounded from the approximations), and its `f64`
/// evaluation errs by less than `2 ε (|qa pb| + |pa qb|)`; the sum, rounded up by a
/// margin far above its own rounding, bounds the difference from the exact numerator.
#[inline]
pub(crate) fn sign_edge_point_approx(
    pa: f64,
    pb: f64,
    qa: f64,
    qb: f64,
    ep: f64,
    eq: f64,
) -> Option<i8> {
    let den_sign = if pa < -ep && pb > ep {
        1
    } else if pa > ep && pb < -ep {
        -1
    } else {
        return None;
    };
    let (x, y) = (qa * pb, pa * qb);
    let num = x - y;
    let bound = (ep * (qa.abs() + qb.abs() + eq)
        + eq * (pa.abs() + pb.abs() + ep)
        + 2.0 * f64::EPSILON * (x.abs() + y.abs()))
        * (1.0 + 1e-9);
    if num > bound {
        Some(den_sign)
    } else if num < -bound {
        Some(-den_sign)
    } else {
        None
    }
}

#[inline]
fn lex_sign_i128(a: i128, b: i128, c: i128) -> i8 {
    if a != 0 {
        a.signum() as i8
    } else if b != 0 {
        b.signum() as i8
    } else {
        c.signum() as i8
    }
}

/// `det [[p0 p1 p2] [q0 q1 q2] [1 1 1]]` exactly: twice the signed area of the triangle in
/// the (P, Q) plane coordinates, `= n_t · (n_P × n_Q)`.
pub(crate) fn det_pq1(p: &[i128; 3], q: &[i128; 3]) -> I256 {
    let (dp1, dp2) = (wide(p[1] - p[0]), wide(p[2] - p[0]));
    let (dq1, dq2) = (wide(q[1] - q[0]), wide(q[2] - q[0]));
    dp1 * dq2 - dp2 * dq1
}

/// Sign of `det_pq1`, filtered.
pub(crate) fn sign_det_pq1(p: &[i128; 3], q: &[i128; 3]) -> i8 {
    let (dp1, dp2) = (to_f64(p[1] - p[0]), to_f64(p[2] - p[0]));
    let (dq1, dq2) = (to_f64(q[1] - q[0]), to_f64(q[2] - q[0]));
    let (a, b) = (dp1 * dq2, dp2 * dq1);
    let approx = a - b;
    let bound = (a.abs() + b.abs()) * 8.0 * f64::EPSILON;
    if approx > bound {
        1
    } else if approx < -bound {
        -1
    } else {
        sign_i256(det_pq1(p, q))
    }
}

/// A 3×3 determinant in `f64` and a bound on its rounding error.
pub(crate) fn det3_f64(r0: [f64; 3], r1: [f64; 3], r2: [f64; 3]) -> (f64, f64) {
    let t = [
        r0[0] * r1[1] * r2[2],
        -r0[0] * r1[2] * r2[1],
        -r0[1] * r1[0] * r2[2],
        r0[1] * r1[2] * r2[0],
        r0[2] * r1[0] * r2[1],
        -r0[2] * r1[1] * r2[0],
    ];
    let sum: f64 = t.iter().sum();
    let mag: f64 = t.iter().map(|x| x.abs()).sum();
    (sum, mag * 16.0 * f64::EPSILON)
}

fn det3_exact(r0: &[i128; 3], r1: &[i128; 3], r2: &[i128; 3]) -> I256 {
    let m = |a: i128, b: i128| wide(a) * wide(b);
    let c0 = m(r1[1], r2[2]) - m(r1[2], r2[1]);
    let c1 = m(r1[0], r2[2]) - m(r1[2], r2[0]);
    let c2 = m(r1[0], r2[1]) - m(r1[1], r2[0]);
    wide(r0[0]) * c0 - wide(r0[1]) * c1 + wide(r0[2]) * c2
}

pub(crate) fn f3(v: &[i128; 3]) -> [f64; 3] {
    [to_f64(v[0]), to_f64(v[1]), to_f64(v[2])]
}

/// Why a predicate could not be decided even with the perturbation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Unresolvable;

/// Sign of plane `R` at the point where the triangle (corners `a, b, c`) meets the line
/// `P ∩ Q`, perturbed. `p, q, r` are the planes' values at the three corners.
///
/// With barycentric coordinates, `R(X) = det(P,Q,R) / det(P,Q,1)` (rows are the values at
/// the corners). Moving the mesh by δ adds `n·δ` to every value of a row, which changes
/// the numerator by `δ · (n_P det(1,Q,R) + n_Q det(P,1,R) + n_R det(P,Q,1))` and leaves the
/// denominator alone. The only undecidable case is `R` containing the line `P ∩ Q`.
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sign_tri_point(
    p: &[i128; 3],
    q: &[i128; 3],
    r: &[i128; 3],
    np: &[i64; 3],
    nq: &[i64; 3],
    nr: &[i64; 3],
    den_sign: i8,
) -> Result<i8, Unresolvable> {
    sign_tri_point_f(p, q, r, [f3(p), f3(q), f3(r)], np, nq, nr, den_sign)
}

/// [`sign_tri_point`] with the rows `p, q, r` already converted by [`to_f64`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn sign_tri_point_f(
    p: &[i128; 3],
    q: &[i128; 3],
    r: &[i128; 3],
    f: [[f64; 3]; 3],
    np: &[i64; 3],
    nq: &[i64; 3],
    nr: &[i64; 3],
    den_sign: i8,
) -> Result<i8, Unresolvable> {
    let (approx, bound) = det3_f64(f[0], f[1], f[2]);
    let num_sign = if approx > bound {
        1
    } else if approx < -bound {
        -1
    } else {
        sign_i256(det3_exact(p, q, r))
    };
    if num_sign != 0 {
        return Ok(num_sign * den_sign);
    }
    let one = [1i128, 1, 1];
    let a = det3_exact(&one, q, r);
    let b = det3_exact(p, &one, r);
    let c = det3_exact(p, q, &one);
    for k in 0..3 {
        let w =
            wide(i128::from(np[k])) * a + wide(i128::from(nq[k])) * b + wide(i128::from(nr[k])) * c;
        let s = sign_i256(w);
        if s != 0 {
            return Ok(s * den_sign);
        }
    }
    Err(Unresolvable)
}

/// Barycentric coordinates (as `f64`) of the point where the triangle meets `P ∩ Q`.
#[cfg(test)]
pub(crate) fn tri_point_barycentric(p: &[i128; 3], q: &[i128; 3]) -> [f64; 3] {
    tri_point_barycentric_f(f3(p), f3(q))
}

/// [`tri_point_barycentric`] of the rows already converted by [`to_f64`].
pub(crate) fn tri_point_barycentric_f(pf: [f64; 3], qf: [f64; 3]) -> [f64; 3] {
    // α, β, γ solve [p; q; 1]·[α β γ]ᵀ = [0 0 1]ᵀ.
    let d = (pf[1] - pf[0]) * (qf[2] - qf[0]) - (pf[2] - pf[0]) * (qf[1] - qf[0]);
    if d == 0.0 {
        return [1.0 / 3.0; 3];
    }
    let alpha = (pf[1] * qf[2] - pf[2] * qf[1]) / d;
    let beta = (pf[2] * qf[0] - pf[0] * qf[2]) / d;
    let gamma = 1.0 - alpha - beta;
    [alpha, beta, gamma]
}

/// Sign of plane `s` at the point where planes `a, b, c` meet (exact, no perturbation;
/// zero means the point is on `s`). `None` when `a, b, c` do not meet in one point.
pub(crate) fn sign_plane_vertex(a: &IPlane, b: &IPlane, c: &IPlane, s: &IPlane) -> Option<i8> {
    // sign(S(V)) = sign(det4[a b c s]) · sign(det3[n_a n_b n_c]).
    let den = det3_normals(a, b, c);
    if den == 0 {
        return None;
    }
    let num = det4_sign(a, b, c, s);
    Some(num * den.signum() as i8)
}

fn det3_normals(a: &IPlane, b: &IPlane, c: &IPlane) -> i128 {
    let (x, y, z) = (
        a.n.map(i128::from),
        b.n.map(i128::from),
        c.n.map(i128::from),
    );
    x[0] * (y[1] * z[2] - y[2] * z[1]) - x[1] * (y[0] * z[2] - y[2] * z[0])
        + x[2] * (y[0] * z[1] - y[1] * z[0])
}

fn det4_sign(a: &IPlane, b: &IPlane, c: &IPlane, s: &IPlane) -> i8 {
    let rows = [a, b, c, s];
    let f: [[f64; 4]; 4] = rows.map(|p| [p.n[0] as f64, p.n[1] as f64, p.n[2] as f64, to_f64(p.d)]);
    let minor_rows = |i: usize| -> [usize; 3] {
        match i {
            0 => [1, 2, 3],
            1 => [0, 2, 3],
            2 => [0, 1, 3],
            _ => [0, 1, 2],
        }
    };
    // Laplace expansion along the last column, in f64 with a bound.
    let mut sum = 0.0;
    let mut mag = 0.0;
    for i in 0..4 {
        let [r0, r1, r2] = minor_rows(i);
        let row = |k: usize| [f[k][0], f[k][1], f[k][2]];
        let (m, mb) = det3_f64(row(r0), row(r1), row(r2));
        let sign = if (i + 3) % 2 == 0 { 1.0 } else { -1.0 };
        sum += sign * f[i][3] * m;
        // The minor's own error bound plus the rounding of d, of the product and of the sum.
        mag += f[i][3].abs() * (mb * 1.01 + m.abs() * 8.0 * f64::EPSILON);
    }
    if sum > mag {
        return 1;
    }
    if sum < -mag {
        return -1;
    }
    let mut total = I256::ZERO;
    for i in 0..4 {
        let [r0, r1, r2] = minor_rows(i);
        let n = |k: usize| rows[k].n.map(i128::from);
        let m = det3_exact(&n(r0), &n(r1), &n(r2));
        let term = wide(rows[i].d) * m;
        if (i + 3) % 2 == 0 {
            total += term;
        } else {
            total -= term;
        }
    }
    sign_i256(total)
}

/// The point where three planes meet, in `f64` grid units (Cramer's rule).
pub(crate) fn plane_vertex_f64(a: &IPlane, b: &IPlane, c: &IPlane) -> Option<[f64; 3]> {
    let n = [a.normal_f64(), b.normal_f64(), c.normal_f64()];
    let d = [-to_f64(a.d), -to_f64(b.d), -to_f64(c.d)];
    let (det, _) = det3_f64(n[0], n[1], n[2]);
    if det == 0.0 {
        return None;
    }
    let col = |k: usize| {
        let mut m = n;
        for r in 0..3 {
            m[r][k] = d[r];
        }
        det3_f64(m[0], m[1], m[2]).0 / det
    };
    Some([col(0), col(1), col(2)])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(n: [i64; 3], d: i128) -> IPlane {
        IPlane { n, d }
    }

    #[test]
    fn plane_vertex_sign_matches_geometry() {
        let a = plane([1, 0, 0], -2); // x = 2
        let b = plane([0, 1, 0], -3); // y = 3
        let c = plane([0, 0, 1], -5); // z = 5
        let s = plane([1, 1, 1], -9); // x+y+z = 9: value at (2,3,5) = 1
        assert_eq!(sign_plane_vertex(&a, &b, &c, &s), Some(1));
        let s0 = plane([1, 1, 1], -10);
        assert_eq!(sign_plane_vertex(&a, &b, &c, &s0), Some(0));
        let v = plane_vertex_f64(&a, &b, &c).unwrap();
        assert_eq!(v, [2.0, 3.0, 5.0]);
    }

    proptest::proptest! {
        /// Whenever the `f64` edge-point sign decides, it is the exact one: random
        /// values, approximated within random bounds (at the bound itself too).
        #[test]
        fn edge_point_approx_agrees_with_exact(
            pa in -(1i128 << 60)..(1i128 << 60),
            pb in -(1i128 << 60)..(1i128 << 60),
            qa in -(1i128 << 60)..(1i128 << 60),
            qb in -(1i128 << 60)..(1i128 << 60),
            small in proptest::bool::ANY,
            e in 0.0f64..1e6,
            w in proptest::array::uniform4(-1.0f64..=1.0),
        ) {
            // Small values too, where the bounds matter.
            let (pa, pb, qa, qb) = if small {
                (pa >> 40, pb >> 40, qa >> 40, qb >> 40)
            } else {
                (pa, pb, qa, qb)
            };
            proptest::prop_assume!((pa < 0) != (pb < 0) && pa != 0 && pb != 0);
            let (ep, eq) = (e, e * 0.5);
            let f = [to_f64(pa) + w[0] * ep, to_f64(pb) + w[1] * ep, to_f64(qa) + w[2] * eq, to_f64(qb) + w[3] * eq];
            // The approximations are within the bounds of the exact values only up to
            // their own rounding: widen the bounds given by that.
            let slack = |v: i128| to_f64(v).abs() * f64::EPSILON;
            let (ep2, eq2) = (ep + slack(pa).max(slack(pb)) * 2.0, eq + slack(qa).max(slack(qb)) * 2.0);
            if let Some(s) = sign_edge_point_approx(f[0], f[1], f[2], f[3], ep2, eq2) {
                let exact = sign_edge_point(pa, pb, qa, qb, &[1, 0, 0], &[0, 1, 0]);
                proptest::prop_assert_eq!(s, exact);
            }
        }
    }

    #[test]
    fn edge_point_sign_and_perturbation() {
        // Edge from x=0 to x=4 crossing P: x = 2; Q: y = 0 evaluated at y = 0 exactly.
        let p = plane([1, 0, 0], -2);
        let q = plane([0, 1, 0], 0);
        let (a, b) = ([0i64, 0, 0], [4i64, 0, 0]);
        let s = sign_edge_point(p.eval(&a), p.eval(&b), q.eval(&a), q.eval(&b), &p.n, &q.n);
        // Exactly on Q: the perturbation moves the mesh by +δ, so y = ε² > 0.
        assert_eq!(s, 1);
        let q2 = plane([1, 0, 0], -3); // x = 3, E at x = 2 is on the negative side
        let s2 = sign_edge_point(
            p.eval(&a),
            p.eval(&b),
            q2.eval(&a),
            q2.eval(&b),
            &p.n,
            &q2.n,
        );
        assert_eq!(s2, -1);
    }

    #[test]
    fn tri_point_sign() {
        // Triangle in z = 0; P: x = 1, Q: y = 1 → point (1,1,0). R: x + y = 3 → value −1.
        let (a, b, c) = ([0i64, 0, 0], [4i64, 0, 0], [0i64, 4, 0]);
        let p = plane([1, 0, 0], -1);
        let q = plane([0, 1, 0], -1);
        let r = plane([1, 1, 0], -3);
        let vals = |pl: &IPlane| [pl.eval(&a), pl.eval(&b), pl.eval(&c)];
        let den = sign_det_pq1(&vals(&p), &vals(&q));
        let s = sign_tri_point(&vals(&p), &vals(&q), &vals(&r), &p.n, &q.n, &r.n, den).unwrap();
        assert_eq!(s, -1);
        let bary = tri_point_barycentric(&vals(&p), &vals(&q));
        let x = bary[1] * 4.0;
        let y = bary[2] * 4.0;
        assert!((x - 1.0).abs() < 1e-12 && (y - 1.0).abs() < 1e-12);
        // R through the point but not containing the line P∩Q: decided by the perturbation.
        let r0 = plane([1, 1, 1], -2);
        assert!(sign_tri_point(&vals(&p), &vals(&q), &vals(&r0), &p.n, &q.n, &r0.n, den).is_ok());
        // R containing the line P∩Q (x = 1 plane again, shifted normal): undecidable.
        let r_line = plane([2, 0, 0], -2);
        assert!(sign_tri_point(
            &vals(&p),
            &vals(&q),
            &vals(&r_line),
            &p.n,
            &q.n,
            &r_line.n,
            den
        )
        .is_err());
    }

    #[test]
    fn to_f64_rounds_as_the_cast() {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for shift in 0..=60 {
            for _ in 0..2000 {
                let v = ((i128::from(next()) << 64) | i128::from(next())) >> shift;
                assert_eq!(to_f64(v).to_bits(), (v as f64).to_bits(), "{v}");
            }
        }
        // Ties and the ends of the split range.
        for v in [
            (1i128 << 106) - 1,
            -(1i128 << 106),
            (1i128 << 64) + (1 << 11),
            (1i128 << 64) + (3 << 11),
            -((1i128 << 64) + (1 << 11)),
            (1i128 << 105) + (1 << 52),
            i128::from(i64::MAX) + 1,
            i128::from(i64::MIN) - 1,
        ] {
            assert_eq!(to_f64(v).to_bits(), (v as f64).to_bits(), "{v}");
        }
    }

    #[test]
    fn canonical_reduces_and_orients() {
        let (p, flip) = plane([-4, 2, 0], 6).canonical();
        assert_eq!(p, plane([2, -1, 0], -3));
        assert!(flip);
    }
}
