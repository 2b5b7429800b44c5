//! Leaf clusters: leaf components grouped by repeated median splits of their centroids.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::DVec3;

/// A cluster waiting to be split: the range `start..end` of the item order, its spread
/// (largest side of its centroids' bounds) and the axis of that side.
#[derive(Clone, Copy, Debug)]
struct Pending {
    spread: f64,
    axis: usize,
    start: usize,
    end: usize,
}

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Pending {}
impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Pending {
    /// Widest first; among equals the earlier range, so the result is deterministic.
    fn cmp(&self, other: &Self) -> Ordering {
        self.spread
            .total_cmp(&other.spread)
            .then_with(|| other.start.cmp(&self.start))
    }
}

fn spread(points: &[DVec3], items: &[u32]) -> (f64, usize) {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for &i in items {
        lo = lo.min(points[i as usize]);
        hi = hi.max(points[i as usize]);
    }
    let d = hi - lo;
    if d.x >= d.y && d.x >= d.z {
        (d.x, 0)
    } else if d.y >= d.z {
        (d.y, 1)
    } else {
        (d.z, 2)
    }
}

/// Groups `points` (one per leaf component) into at most `max_clusters` clusters: the
/// cluster with the widest spread is split at the median of its centroids along its
/// widest axis, until there are `max_clusters`, or no cluster of two or more items spreads
/// more than `min_spread`. Returns the number of clusters and each point's cluster,
/// numbered in order of their lowest point. Equal input gives equal output.
pub(crate) fn cluster(points: &[DVec3], max_clusters: usize, min_spread: f64) -> (usize, Vec<u32>) {
    let n = points.len();
    if n == 0 {
        return (0, Vec::new());
    }
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut done: Vec<(usize, usize)> = Vec::new();
    let mut heap = BinaryHeap::new();
    let mut count = 1usize;
    let push = |heap: &mut BinaryHeap<Pending>,
                done: &mut Vec<(usize, usize)>,
                order: &[u32],
                start,
                end| {
        let (s, axis) = spread(points, &order[start..end]);
        if end - start >= 2 && s > min_spread && s > 0.0 {
            heap.push(Pending {
                spread: s,
                axis,
                start,
                end,
            });
        } else {
            done.push((start, end));
        }
    };
    push(&mut heap, &mut done, &order, 0, n);
    while count < max_clusters {
        let Some(p) = heap.pop() else { break };
        let mid = (p.end - p.start) / 2;
        let axis = p.axis;
        order[p.start..p.end].select_nth_unstable_by(mid, |&a, &b| {
            points[a as usize][axis]
                .total_cmp(&points[b as usize][axis])
                .then(a.cmp(&b))
        });
        push(&mut heap, &mut done, &order, p.start, p.start + mid);
        push(&mut heap, &mut done, &order, p.start + mid, p.end);
        count += 1;
    }
    done.extend(heap.into_iter().map(|p| (p.start, p.end)));
    // Number clusters by their lowest point.
    let mut ranges: Vec<(u32, usize, usize)> = done
        .into_iter()
        .map(|(s, e)| (order[s..e].iter().copied().min().unwrap_or(0), s, e))
        .collect();
    ranges.sort_unstable();
    let mut ids = vec![0u32; n];
    for (c, &(_, s, e)) in ranges.iter().enumerate() {
        for &i in &order[s..e] {
            ids[i as usize] = c as u32;
        }
    }
    (ranges.len(), ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_to_the_count_and_keeps_every_point() {
        let points: Vec<DVec3> = (0..100)
            .map(|i| DVec3::new(f64::from(i % 10), f64::from(i / 10), 0.0))
            .collect();
        let (count, ids) = cluster(&points, 8, 0.0);
        assert_eq!(count, 8);
        let mut sizes = vec![0; count];
        for &c in &ids {
            sizes[c as usize] += 1;
        }
        assert!(sizes.iter().all(|&s| s >= 6), "{sizes:?}");
        assert_eq!(sizes.iter().sum::<usize>(), 100);
        // Size-driven: clusters no wider than 3 m.
        let (count, _) = cluster(&points, 1000, 3.0);
        assert!(count > 8 && count < 100, "{count}");
        // Coincident points are never split.
        assert_eq!(cluster(&[DVec3::ONE; 5], 4, 0.0).0, 1);
        assert_eq!(cluster(&[], 4, 0.0).0, 0);
    }
}
