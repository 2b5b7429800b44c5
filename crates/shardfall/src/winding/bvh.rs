//! The tree behind [`WindingNumber`](super::WindingNumber): nodes with bounding balls and
//! far-field moments, leaves of at most [`LEAF_SIZE`] triangles stored contiguously.

use glam::{DMat3, DVec3};

use super::solid_angle;

/// Largest number of triangles in a leaf.
pub(super) const LEAF_SIZE: usize = 8;

/// Deepest stack a query can need: a median split halves the triangles, so the depth is
/// at most log2(n / LEAF_SIZE) + 1, far below this for any `u32` count.
const MAX_DEPTH: usize = 96;

/// One node: a ball holding all its triangles and their far-field moments about its centre.
#[derive(Clone, Debug)]
pub(super) struct Node {
    /// Area-weighted centroid of the triangles (the expansion point).
    centre: DVec3,
    /// Radius of a ball about `centre` holding every corner.
    radius: f64,
    /// Total area of the triangles (weights the centres of inner nodes).
    area: f64,
    /// `Σ A_t`, the area vectors (area × unit normal) summed: the dipole moment.
    normal_sum: DVec3,
    /// `Σ A_t ⊗ (x̄_t − centre)` (column j = Σ A_t · d_j): the first moment. Exact for the
    /// integral of `n ⊗ (x − centre)` over the triangles, since it is linear in `x`.
    moment: DMat3,
    /// `Σ_t A_t ⊗ ∫_t d dᵀ dA / area_t` with `d = x − centre`, as three symmetric matrices
    /// (`second[i]` holds the `(j, k)` entries for normal component `i`): the second
    /// moment, again exact for flat triangles.
    second: [DMat3; 3],
    /// Leaf: first triangle index; inner node: index of the left child (right = left + 1).
    first: u32,
    /// Leaf: number of triangles (≥ 1); inner node: 0.
    count: u32,
}

/// The tree: nodes (root first) and the triangles in leaf order.
#[derive(Clone, Debug, Default)]
pub(super) struct Tree {
    pub(super) nodes: Vec<Node>,
    pub(super) triangles: Vec<[DVec3; 3]>,
}

fn area_vector(t: &[DVec3; 3]) -> DVec3 {
    0.5 * (t[1] - t[0]).cross(t[2] - t[0])
}

fn centroid(t: &[DVec3; 3]) -> DVec3 {
    (t[0] + t[1] + t[2]) / 3.0
}

impl Tree {
    /// Builds the tree; `triangles` are reordered into leaf order.
    pub(super) fn build(triangles: Vec<[DVec3; 3]>) -> Tree {
        let mut tree = Tree {
            nodes: Vec::new(),
            triangles,
        };
        if tree.triangles.is_empty() {
            return tree;
        }
        let mut order: Vec<u32> = (0..tree.triangles.len() as u32).collect();
        let centroids: Vec<DVec3> = tree.triangles.iter().map(centroid).collect();
        tree.nodes.push(placeholder());
        tree.split(0, &mut order, 0, &centroids);
        tree.triangles = order.iter().map(|&i| tree.triangles[i as usize]).collect();
        tree.fill_moments(0);
        tree
    }

    /// Makes node `node` hold `order[..]` (which starts at `offset` in the leaf order).
    fn split(&mut self, node: usize, order: &mut [u32], offset: usize, centroids: &[DVec3]) {
        if order.len() <= LEAF_SIZE {
            self.nodes[node].first = offset as u32;
            self.nodes[node].count = order.len() as u32;
            return;
        }
        let (lo, hi) = order.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), &i| (lo.min(centroids[i as usize]), hi.max(centroids[i as usize])),
        );
        let extent = hi - lo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = order.len() / 2;
        // A total order (coordinate, then index) so the split does not depend on how the
        // selection algorithm breaks ties: the coordinate's bits mapped so that integer
        // order is `f64::total_cmp` order, selected on a contiguous copy of the keys.
        let mut keys: Vec<(u64, u32)> = order
            .iter()
            .map(|&i| (total_order_bits(centroids[i as usize][axis]), i))
            .collect();
        keys.select_nth_unstable(mid);
        for (o, k) in order.iter_mut().zip(&keys) {
            *o = k.1;
        }
        let left = self.nodes.len();
        self.nodes.push(placeholder());
        self.nodes.push(placeholder());
        self.nodes[node].first = left as u32;
        self.nodes[node].count = 0;
        let (l, r) = order.split_at_mut(mid);
        self.split(left, l, offset, centroids);
        self.split(left + 1, r, offset + mid, centroids);
    }

    /// Computes centre, radius and moments of `node` and its subtree.
    fn fill_moments(&mut self, node: usize) {
        let Node { first, count, .. } = self.nodes[node];
        let (first, count) = (first as usize, count as usize);
        if count > 0 {
            let tris = &self.triangles[first..first + count];
            let (mut weight, mut sum) = (0.0, DVec3::ZERO);
            for t in tris {
                let a = area_vector(t).length();
                weight += a;
                sum += a * centroid(t);
            }
            let centre = if weight > 0.0 {
                sum / weight
            } else {
                centroid(&tris[0])
            };
            let mut n = DVec3::ZERO;
            let mut m = DMat3::ZERO;
            let mut second = [DMat3::ZERO; 3];
            let mut radius: f64 = 0.0;
            for t in tris {
                let a = area_vector(t);
                n += a;
                m += outer(a, centroid(t) - centre);
                // ∫ d dᵀ dA = area/12 · (Σ v vᵀ + s sᵀ), corners v relative to the centre
                // and s = Σ v.
                let v = t.map(|p| p - centre);
                let s = v[0] + v[1] + v[2];
                let moment2 =
                    (outer(v[0], v[0]) + outer(v[1], v[1]) + outer(v[2], v[2]) + outer(s, s))
                        * (1.0 / 12.0);
                for i in 0..3 {
                    second[i] += moment2 * a[i];
                }
                for &v in t {
                    radius = radius.max(v.distance(centre));
                }
            }
            let node = &mut self.nodes[node];
            node.centre = centre;
            node.radius = radius;
            node.area = weight;
            node.normal_sum = n;
            node.moment = m;
            node.second = second;
            return;
        }
        let (l, r) = (first, first + 1);
        self.fill_moments(l);
        self.fill_moments(r);
        let (a, b) = (&self.nodes[l], &self.nodes[r]);
        // Any centre is valid (the moments are shifted exactly); the area-weighted one
        // keeps the first moment, and so the truncation error, small.
        let (wa, wb) = (a.area, b.area);
        let centre = if wa + wb > 0.0 {
            (a.centre * wa + b.centre * wb) / (wa + wb)
        } else {
            a.centre
        };
        let radius =
            (a.centre.distance(centre) + a.radius).max(b.centre.distance(centre) + b.radius);
        let n = a.normal_sum + b.normal_sum;
        // Σ A ⊗ (x − c) = Σ A ⊗ (x − c_child) + (Σ A) ⊗ (c_child − c).
        let m = a.moment
            + outer(a.normal_sum, a.centre - centre)
            + b.moment
            + outer(b.normal_sum, b.centre - centre);
        // With d' = d + e (e = child centre − centre):
        // T'_ijk = T_ijk + M_ij e_k + M_ik e_j + N_i e_j e_k.
        let mut second = [DMat3::ZERO; 3];
        for child in [a, b] {
            let e = child.centre - centre;
            for (i, s) in second.iter_mut().enumerate() {
                let row = child.moment.row(i);
                *s += child.second[i]
                    + outer(row, e)
                    + outer(e, row)
                    + outer(e, e) * child.normal_sum[i];
            }
        }
        let node = &mut self.nodes[node];
        node.centre = centre;
        node.radius = radius;
        node.second = second;
        node.area = wa + wb;
        node.normal_sum = n;
        node.moment = m;
    }

    /// 4π × the winding number at `p`.
    pub(super) fn query(&self, p: DVec3, beta: f64, order: u8) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        let mut stack = [0u32; MAX_DEPTH];
        let mut top = 1;
        let mut sum = 0.0;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let r = node.centre - p;
            let d2 = r.length_squared();
            let reach = beta * node.radius;
            if d2 > reach * reach {
                sum += far_field(node, r, d2, order);
            } else if node.count > 0 {
                let first = node.first as usize;
                for t in &self.triangles[first..first + node.count as usize] {
                    sum += solid_angle(t[0], t[1], t[2], p);
                }
            } else {
                stack[top] = node.first;
                stack[top + 1] = node.first + 1;
                top += 2;
            }
        }
        sum
    }
}

/// 4π × the node's far-field winding number at `p`, with `r = centre − p`: the kernel
/// `K(x) = x/|x|³` (the solid angle of a small patch of area vector `A` at `x` seen from
/// the origin is `A·K(x)`) expanded about the centre,
/// `Σ A·K(r + d) ≈ N·K(r) + Σ M_ij ∂_j K_i(r) + ½ Σ T_ijk ∂_j ∂_k K_i(r)` with
/// `∂_j K_i = δ_ij/ρ³ − 3 r_i r_j/ρ⁵` and
/// `∂_j ∂_k K_i = −3 (δ_ij r_k + δ_ik r_j + δ_jk r_i)/ρ⁵ + 15 r_i r_j r_k/ρ⁷`.
fn far_field(node: &Node, r: DVec3, d2: f64, order: u8) -> f64 {
    let inv2 = 1.0 / d2;
    let inv = inv2.sqrt();
    let inv3 = inv * inv2;
    let mut w = node.normal_sum.dot(r) * inv3;
    if order >= 2 {
        let m = &node.moment;
        let trace = m.x_axis.x + m.y_axis.y + m.z_axis.z;
        // rᵀ M r with M_ij = (column j)_i.
        let rmr = r.dot(*m * r);
        w += (trace - 3.0 * rmr * inv2) * inv3;
    }
    if order >= 3 {
        let t = &node.second;
        // u_k = Σ_i T_iik, v_i = Σ_j T_ijj, q = Σ_i r_i (rᵀ T_i r).
        let u = t[0].row(0) + t[1].row(1) + t[2].row(2);
        let v = DVec3::new(
            t[0].x_axis.x + t[0].y_axis.y + t[0].z_axis.z,
            t[1].x_axis.x + t[1].y_axis.y + t[1].z_axis.z,
            t[2].x_axis.x + t[2].y_axis.y + t[2].z_axis.z,
        );
        let q = r.x * r.dot(t[0] * r) + r.y * r.dot(t[1] * r) + r.z * r.dot(t[2] * r);
        let inv5 = inv3 * inv2;
        w += 0.5 * (-3.0 * (2.0 * r.dot(u) + r.dot(v)) * inv5 + 15.0 * q * inv5 * inv2);
    }
    w
}

/// `a ⊗ b` as a matrix with entries `a_i b_j` (column j = `a · b_j`).
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

fn placeholder() -> Node {
    Node {
        centre: DVec3::ZERO,
        radius: 0.0,
        area: 0.0,
        normal_sum: DVec3::ZERO,
        moment: DMat3::ZERO,
        second: [DMat3::ZERO; 3],
        first: 0,
        count: 0,
    }
}

/// `x`'s bits mapped so that unsigned integer order is [`f64::total_cmp`] order.
fn total_order_bits(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_order_bits_follow_total_cmp() {
        let values = [
            f64::NEG_INFINITY,
            -1e300,
            -1.5,
            -f64::MIN_POSITIVE,
            -0.0,
            0.0,
            f64::MIN_POSITIVE,
            2.0,
            1e300,
            f64::INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        for a in values {
            for b in values {
                assert_eq!(
                    total_order_bits(a).cmp(&total_order_bits(b)),
                    a.total_cmp(&b),
                    "{a} vs {b}"
                );
            }
        }
    }
    use crate::math::rng::Rng;

    /// One leaf's expansion against the exact sum: the error of order `k` falls like
    /// `d^-(k+2)` with the distance `d` (each term adds one power of `radius / d`).
    #[test]
    fn each_order_adds_one_power_of_the_distance() {
        let mut rng = Rng::new(5);
        let tris: Vec<[DVec3; 3]> = (0..LEAF_SIZE)
            .map(|_| {
                let c = rng.in_unit_ball() * 0.5;
                [0, 1, 2].map(|_| c + rng.in_unit_ball() * 0.4)
            })
            .collect();
        let tree = Tree::build(tris.clone());
        assert_eq!(tree.nodes.len(), 1);
        let dir = DVec3::new(0.3, -0.5, 0.8).normalize();
        for order in 1..=3u8 {
            let err = |d: f64| {
                let p = tree.nodes[0].centre + dir * d;
                let exact: f64 = tris.iter().map(|t| solid_angle(t[0], t[1], t[2], p)).sum();
                let r = tree.nodes[0].centre - p;
                (far_field(&tree.nodes[0], r, r.length_squared(), order) - exact).abs()
            };
            let (e1, e2) = (err(20.0), err(40.0));
            let slope = (e1 / e2).log2();
            assert!(
                (slope - f64::from(order) - 2.0).abs() < 0.3,
                "order {order}: error falls like d^-{slope}"
            );
        }
    }
}
