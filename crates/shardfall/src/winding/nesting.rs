//! How the closed components of one mesh nest: each component's signed volume and
//! bounds, and the component around a cavity. Shared by the cutter (which joins a
//! cavity to its host) and repair (which reverses a component of negative volume that
//! has no host: a solid turned inside out).

use glam::DVec3;

/// Per-component measures of a mesh (see [`Components::of`]).
pub(crate) struct Components<'a> {
    tris: &'a [[u32; 3]],
    pos: &'a [DVec3],
    /// Six times each component's signed volume, about its first corner.
    pub six_volume: Vec<f64>,
    pub lo: Vec<DVec3>,
    pub hi: Vec<DVec3>,
    /// Each component's first triangle (`usize::MAX`: none).
    pub first: Vec<usize>,
    /// Each triangle's component (`u32::MAX` for none).
    comp: &'a [u32],
    /// `(start, order)`: `order[start[k]..start[k + 1]]` are the triangles of component
    /// `k`, ascending; made on the first winding number asked for.
    by_comp: std::cell::OnceCell<(Vec<usize>, Vec<u32>)>,
}

impl<'a> Components<'a> {
    /// The measures of the `count` components of `tris` on `pos`; `comp` gives each
    /// triangle's component, `u32::MAX` for a triangle that belongs to none.
    pub(crate) fn of(
        tris: &'a [[u32; 3]],
        pos: &'a [DVec3],
        comp: &'a [u32],
        count: usize,
    ) -> Self {
        let mut origin: Vec<Option<DVec3>> = vec![None; count];
        let mut six_volume = vec![0.0f64; count];
        let mut lo = vec![DVec3::INFINITY; count];
        let mut hi = vec![DVec3::NEG_INFINITY; count];
        let mut first = vec![usize::MAX; count];
        for (t, &k) in comp.iter().enumerate() {
            let k = k as usize;
            if k >= count {
                continue;
            }
            let [pa, pb, pc] = tris[t].map(|i| pos[i as usize]);
            let o = *origin[k].get_or_insert(pa);
            six_volume[k] += (pa - o).dot((pb - o).cross(pc - o));
            lo[k] = lo[k].min(pa).min(pb).min(pc);
            hi[k] = hi[k].max(pa).max(pb).max(pc);
            if first[k] == usize::MAX {
                first[k] = t;
            }
        }
        Components {
            tris,
            pos,
            six_volume,
            lo,
            hi,
            first,
            comp,
            by_comp: std::cell::OnceCell::new(),
        }
    }

    /// A point of component `k`'s surface: the centroid of its first triangle.
    pub(crate) fn point(&self, k: usize) -> DVec3 {
        let [a, b, c] = self.tris[self.first[k]].map(|i| self.pos[i as usize]);
        (a + b + c) / 3.0
    }

    /// Whether `p` lies in component `h`'s bounds.
    pub(crate) fn in_bounds(&self, p: DVec3, h: usize) -> bool {
        p.cmpge(self.lo[h]).all() && p.cmple(self.hi[h]).all()
    }

    /// Winding number of component `k` at `p`, by solid angles.
    pub(crate) fn winding(&self, k: usize, p: DVec3) -> f64 {
        let (start, order) = self.by_comp.get_or_init(|| {
            // Triangles of no component go to an extra bucket that is never read.
            let count = self.six_volume.len();
            let keys: Vec<u32> = self.comp.iter().map(|&k| k.min(count as u32)).collect();
            crate::math::buckets::by_key(&keys, count + 1)
        });
        let mut sum = 0.0;
        for &t in &order[start[k]..start[k + 1]] {
            let [a, b, c] = self.tris[t as usize].map(|i| self.pos[i as usize]);
            sum += super::solid_angle(a, b, c, p);
        }
        sum / (4.0 * std::f64::consts::PI)
    }

    /// The host of cavity `k` (negative volume): the smallest component of positive
    /// volume larger than the cavity's with winding number 1 at a point of it.
    pub(crate) fn host(&self, k: usize) -> Option<usize> {
        let p = self.point(k);
        let v = &self.six_volume;
        (0..v.len())
            .filter(|&h| v[h] > 0.0 && v[h] > -v[k] && self.in_bounds(p, h))
            .filter(|&h| (self.winding(h, p) - 1.0).abs() < 0.5)
            .min_by(|&x, &y| v[x].total_cmp(&v[y]))
    }
}
