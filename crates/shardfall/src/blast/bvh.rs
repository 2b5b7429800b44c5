//! A bounding-volume hierarchy over axis-aligned boxes, queried by spheres.

use glam::DVec3;

/// Boxes per leaf.
const LEAF: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: `start..start + count` in `items`; inner: children at `start`, `start + 1`.
    start: u32,
    count: u32,
}

/// A static tree of `(id, box)` items, built top-down by median splits on the longest
/// axis of the box centres. Rebuilt when its items change (`O(n log n)`), queried in
/// `O(log n + hits)`.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    items: Vec<(u32, DVec3, DVec3)>,
}

impl Bvh {
    /// Builds the tree over `items` (`id`, `min`, `max`). Items with non-finite boxes are left out.
    #[must_use]
    pub fn build(items: Vec<(u32, DVec3, DVec3)>) -> Bvh {
        let mut items: Vec<_> = items
            .into_iter()
            .filter(|(_, lo, hi)| lo.is_finite() && hi.is_finite())
            .collect();
        let mut nodes = Vec::with_capacity(2 * items.len() / LEAF + 1);
        if !items.is_empty() {
            nodes.push(Node {
                lo: DVec3::ZERO,
                hi: DVec3::ZERO,
                start: 0,
                count: 0,
            });
            let n = items.len();
            split(&mut nodes, &mut items, 0, 0, n);
        }
        Bvh { nodes, items }
    }

    /// Number of items.
    #[must_use]
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when there are no items.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Ids of the items whose box meets the closed ball, in ascending id order.
    #[must_use]
    pub fn query_sphere(&self, centre: DVec3, radius: f64) -> Vec<u32> {
        let mut out = Vec::new();
        if self.nodes.is_empty() {
            return out;
        }
        let r2 = radius * radius;
        let meets = |lo: DVec3, hi: DVec3| centre.clamp(lo, hi).distance_squared(centre) <= r2;
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let node = self.nodes[i];
            if !meets(node.lo, node.hi) {
                continue;
            }
            if node.count > 0 {
                let s = node.start as usize;
                for &(id, lo, hi) in &self.items[s..s + node.count as usize] {
                    if meets(lo, hi) {
                        out.push(id);
                    }
                }
            } else {
                stack.push(node.start as usize);
                stack.push(node.start as usize + 1);
            }
        }
        out.sort_unstable();
        out
    }
}

fn split(
    nodes: &mut Vec<Node>,
    items: &mut [(u32, DVec3, DVec3)],
    node: usize,
    a: usize,
    b: usize,
) {
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    let (mut clo, mut chi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for &(_, l, h) in &items[a..b] {
        lo = lo.min(l);
        hi = hi.max(h);
        let c = (l + h) * 0.5;
        clo = clo.min(c);
        chi = chi.max(c);
    }
    nodes[node].lo = lo;
    nodes[node].hi = hi;
    if b - a <= LEAF {
        nodes[node].start = a as u32;
        nodes[node].count = (b - a) as u32;
        return;
    }
    let extent = chi - clo;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = (a + b) / 2;
    // Ties broken by id, so the tree does not depend on the input order.
    items[a..b].select_nth_unstable_by(mid - a, |x, y| {
        let cx = (x.1[axis] + x.2[axis]) * 0.5;
        let cy = (y.1[axis] + y.2[axis]) * 0.5;
        cx.total_cmp(&cy).then(x.0.cmp(&y.0))
    });
    let left = nodes.len();
    let empty = Node {
        lo: DVec3::ZERO,
        hi: DVec3::ZERO,
        start: 0,
        count: 0,
    };
    nodes.push(empty);
    nodes.push(empty);
    nodes[node].start = left as u32;
    nodes[node].count = 0;
    split(nodes, items, left, a, mid);
    split(nodes, items, left + 1, mid, b);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_query_matches_a_scan() {
        let mut rng = crate::math::rng::Rng::new(5);
        let items: Vec<_> = (0..500)
            .map(|i| {
                let c = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 100.0;
                let e = DVec3::splat(rng.next_f64() * 3.0);
                (i, c - e, c + e)
            })
            .collect();
        let bvh = Bvh::build(items.clone());
        for k in 0..50 {
            let centre = DVec3::new(k as f64 * 2.0, 50.0, 40.0);
            let r = 1.0 + (k % 7) as f64 * 3.0;
            let mut expected: Vec<u32> = items
                .iter()
                .filter(|(_, lo, hi)| centre.clamp(*lo, *hi).distance(centre) <= r)
                .map(|x| x.0)
                .collect();
            expected.sort_unstable();
            assert_eq!(bvh.query_sphere(centre, r), expected);
        }
    }
}
