//! Contact area between closed meshes: the area where a triangle of one and a triangle of
//! the other lie in the same plane, face each other and overlap.
//!
//! Fracture makes neighbouring fragments share their cut faces triangle for triangle, so
//! this recovers the bond areas of a [`FragmentSet`](crate::fragment::FragmentSet), and it
//! bonds the fragments of a re-fractured piece to the old neighbours of that piece (their
//! shared faces are coplanar caps, cut differently on each side).
//!
//! Candidate triangle pairs come from walking two bounding-volume hierarchies (one per
//! mesh, over the tolerance-grown triangle boxes) against each other: building them costs
//! `O(n log n)` per mesh, the walk about `O(k + s log n)` for `k` triangle pairs whose
//! boxes overlap and `s` triangles near the other mesh.

use std::collections::HashMap;

use glam::{DVec2, DVec3};

use crate::mesh::{plane_axes, Mesh};

/// Greatest `normal_a · normal_b` for two triangles to count as facing each other (about
/// 2.6° from exactly opposite): caps of one cut are coplanar up to rounding.
const OPPOSITE: f64 = -0.999;

/// Largest number of triangles in a hierarchy leaf.
const LEAF_SIZE: usize = 4;

/// How [`contact_area_with`] and [`contact_bonds_with`] match triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ContactOptions {
    /// Greatest distance (metres) of a triangle's corners from the other triangle's plane
    /// for the two to count as coplanar; also how far apart two boxes may be and still be
    /// tested. Negative or NaN counts as zero. Default `1e-6`.
    pub tolerance: f64,
    /// Only triangles marked [`SurfaceId::INTERIOR`](crate::mesh::SurfaceId::INTERIOR) on
    /// both sides count: the cut faces fracture makes. Exterior faces that happen to touch
    /// (two walls built flush) then make no bond. Default `false`.
    pub caps_only: bool,
}

impl Default for ContactOptions {
    fn default() -> Self {
        ContactOptions {
            tolerance: 1e-6,
            caps_only: false,
        }
    }
}

impl ContactOptions {
    /// The defaults with the given tolerance.
    #[must_use]
    pub fn new(tolerance: f64) -> Self {
        ContactOptions {
            tolerance,
            ..Self::default()
        }
    }

    /// The same options with [`caps_only`](Self::caps_only) set.
    #[must_use]
    pub fn with_caps_only(mut self, caps_only: bool) -> Self {
        self.caps_only = caps_only;
        self
    }
}

/// The contact area (m²) between two closed meshes: summed over every triangle of `a` and
/// triangle of `b` that are coplanar within `tolerance` metres, with opposite normals,
/// the area of their overlap projected onto the plane. All triangles count; see
/// [`contact_area_with`] to keep to cut faces.
///
/// ```
/// use glam::DVec3;
/// use shardfall::graph::contact_area;
/// use shardfall::mesh::primitives::box_at;
///
/// let a = box_at(DVec3::ZERO, DVec3::ONE);
/// let b = box_at(DVec3::new(1.0, 0.5, 0.0), DVec3::new(2.0, 1.5, 1.0));
/// assert!((contact_area(&a, &b, 1e-9) - 0.5).abs() < 1e-12);
/// ```
#[must_use]
pub fn contact_area(a: &Mesh, b: &Mesh, tolerance: f64) -> f64 {
    contact_area_with(a, b, &ContactOptions::new(tolerance))
}

/// [`contact_area`] with options.
#[must_use]
pub fn contact_area_with(a: &Mesh, b: &Mesh, options: &ContactOptions) -> f64 {
    let tol = tolerance(options);
    let a = Prepared::new(a, options.caps_only, tol);
    let b = Prepared::new(b, options.caps_only, tol);
    a.area_against(&b, tol, &mut Vec::new())
}

/// Every pair `(i, j, area)` of `pieces[i]` and `others[j]` with a contact area
/// ([`contact_area`]) above zero, ordered by `(i, j)`. Pairs whose bounds (grown by
/// `tolerance`) do not meet are skipped without looking at their triangles, and each
/// mesh is prepared once.
///
/// A pair whose two meshes are the same object (`std::ptr::eq`) is skipped, so passing one
/// slice as both gives every touching pair twice, once each way.
#[must_use]
pub fn contact_bonds(
    pieces: &[&Mesh],
    others: &[&Mesh],
    tolerance: f64,
) -> Vec<(usize, usize, f64)> {
    contact_bonds_with(pieces, others, &ContactOptions::new(tolerance))
}

/// [`contact_bonds`] with options.
#[must_use]
pub fn contact_bonds_with(
    pieces: &[&Mesh],
    others: &[&Mesh],
    options: &ContactOptions,
) -> Vec<(usize, usize, f64)> {
    let tol = tolerance(options);
    // Each distinct mesh is prepared once, even when it is in both slices. The map is only
    // looked up, never iterated, so addresses cannot reach the result.
    let mut prepared: Vec<Prepared> = Vec::new();
    let mut by_address: HashMap<*const Mesh, usize> = HashMap::new();
    let mut slot = |m: &Mesh| {
        *by_address.entry(std::ptr::from_ref(m)).or_insert_with(|| {
            prepared.push(Prepared::new(m, options.caps_only, tol));
            prepared.len() - 1
        })
    };
    let piece_slots: Vec<usize> = pieces.iter().map(|m| slot(m)).collect();
    let other_slots: Vec<usize> = others.iter().map(|m| slot(m)).collect();
    let mut stack = Vec::new();
    let mut out = Vec::new();
    for (i, &pi) in piece_slots.iter().enumerate() {
        let p = &prepared[pi];
        for (j, &oj) in other_slots.iter().enumerate() {
            let o = &prepared[oj];
            if pi == oj || !overlaps(p.lo, p.hi, o.lo, o.hi) {
                continue;
            }
            let area = p.area_against(o, tol, &mut stack);
            if area > 0.0 {
                out.push((i, j, area));
            }
        }
    }
    out
}

fn tolerance(options: &ContactOptions) -> f64 {
    // NaN.max(0.0) is 0.0.
    options.tolerance.max(0.0)
}

fn overlaps(alo: DVec3, ahi: DVec3, blo: DVec3, bhi: DVec3) -> bool {
    alo.cmple(bhi).all() && blo.cmple(ahi).all()
}

/// One usable triangle: corners, unit normal, area, box grown by the tolerance.
#[derive(Clone, Copy, Debug)]
struct Tri {
    p: [DVec3; 3],
    n: DVec3,
    area: f64,
    lo: DVec3,
    hi: DVec3,
}

/// A mesh's usable triangles (finite, non-degenerate, in range, caps when asked), their
/// overall box and their hierarchy.
struct Prepared {
    tris: Vec<Tri>,
    lo: DVec3,
    hi: DVec3,
    bvh: Bvh,
}

impl Prepared {
    fn new(mesh: &Mesh, caps_only: bool, tol: f64) -> Self {
        let mut tris = Vec::with_capacity(mesh.indices.len());
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        'tris: for (t, idx) in mesh.indices.iter().enumerate() {
            if caps_only && !mesh.surfaces.get(t).is_some_and(|s| s.is_interior()) {
                continue;
            }
            let mut p = [DVec3::ZERO; 3];
            for (k, &i) in idx.iter().enumerate() {
                match mesh.positions.get(i as usize) {
                    Some(q) if q.is_finite() => p[k] = *q,
                    _ => continue 'tris,
                }
            }
            let cross = (p[1] - p[0]).cross(p[2] - p[0]);
            let len = cross.length();
            if !(len > 0.0 && len.is_finite()) {
                continue;
            }
            let grow = DVec3::splat(tol);
            let tlo = p[0].min(p[1]).min(p[2]) - grow;
            let thi = p[0].max(p[1]).max(p[2]) + grow;
            lo = lo.min(tlo);
            hi = hi.max(thi);
            tris.push(Tri {
                p,
                n: cross / len,
                area: 0.5 * len,
                lo: tlo,
                hi: thi,
            });
        }
        let bvh = Bvh::new(&tris);
        Prepared { tris, lo, hi, bvh }
    }

    /// Contact area of these triangles against `other`, summed in the (fixed) order of
    /// a walk of both hierarchies at once.
    fn area_against(&self, other: &Prepared, tol: f64, stack: &mut Vec<(u32, u32)>) -> f64 {
        let (a, b) = (&self.bvh, &other.bvh);
        if a.nodes.is_empty() || b.nodes.is_empty() {
            return 0.0;
        }
        let mut total = 0.0;
        stack.clear();
        stack.push((0, 0));
        while let Some((i, j)) = stack.pop() {
            let (na, nb) = (&a.nodes[i as usize], &b.nodes[j as usize]);
            if !overlaps(na.lo, na.hi, nb.lo, nb.hi) {
                continue;
            }
            // Open the larger inner node (by box diagonal); two leaves: test their pairs.
            let open_a = match (na.count == 0, nb.count == 0) {
                (false, false) => {
                    for &ta in a.leaf(na) {
                        let ta = &self.tris[ta as usize];
                        for &tb in b.leaf(nb) {
                            let tb = &other.tris[tb as usize];
                            if overlaps(ta.lo, ta.hi, tb.lo, tb.hi) {
                                total += pair_area(ta, tb, tol);
                            }
                        }
                    }
                    continue;
                }
                (true, false) => true,
                (false, true) => false,
                (true, true) => {
                    (na.hi - na.lo).length_squared() >= (nb.hi - nb.lo).length_squared()
                }
            };
            if open_a {
                stack.push((na.first + 1, j));
                stack.push((na.first, j));
            } else {
                stack.push((i, nb.first + 1));
                stack.push((i, nb.first));
            }
        }
        total
    }
}

/// Overlap area of two triangles when they face each other in one plane, else 0.
fn pair_area(a: &Tri, b: &Tri, tol: f64) -> f64 {
    if a.n.dot(b.n) > OPPOSITE {
        return 0.0;
    }
    // The larger triangle's normal is the more accurate: it defines the plane.
    let (r, o) = if a.area >= b.area { (a, b) } else { (b, a) };
    let origin = r.p[0];
    if o.p.iter().any(|q| (*q - origin).dot(r.n).abs() > tol) {
        return 0.0;
    }
    let (u, v) = plane_axes(r.n);
    let proj = |q: DVec3| {
        let d = q - origin;
        DVec2::new(d.dot(u), d.dot(v))
    };
    // `r` projects counter-clockwise (u × v = r.n); `o` faces the other way, so reverse it.
    let clip = [proj(r.p[0]), proj(r.p[1]), proj(r.p[2])];
    let mut poly = Poly::from(&[proj(o.p[0]), proj(o.p[2]), proj(o.p[1])]);
    let mut next = Poly::default();
    for e in 0..3 {
        let (e0, e1) = (clip[e], clip[(e + 1) % 3]);
        let dir = e1 - e0;
        next.len = 0;
        for k in 0..poly.len {
            let (p, q) = (poly.pts[k], poly.pts[(k + 1) % poly.len]);
            let (sp, sq) = (dir.perp_dot(p - e0), dir.perp_dot(q - e0));
            if sp >= 0.0 {
                next.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                next.push(p + (q - p) * (sp / (sp - sq)));
            }
        }
        std::mem::swap(&mut poly, &mut next);
        if poly.len < 3 {
            return 0.0;
        }
    }
    let mut twice = 0.0;
    for k in 0..poly.len {
        twice += poly.pts[k].perp_dot(poly.pts[(k + 1) % poly.len]);
    }
    (0.5 * twice).max(0.0)
}

/// A convex polygon of at most 9 corners (a triangle clipped by three half-planes has at
/// most 6; the slack absorbs rounding at corners).
#[derive(Clone, Copy, Default)]
struct Poly {
    pts: [DVec2; 9],
    len: usize,
}

impl Poly {
    fn from(pts: &[DVec2; 3]) -> Self {
        let mut p = Poly::default();
        p.pts[..3].copy_from_slice(pts);
        p.len = 3;
        p
    }

    fn push(&mut self, q: DVec2) {
        if self.len < self.pts.len() {
            self.pts[self.len] = q;
            self.len += 1;
        }
    }
}

/// A bounding-box hierarchy over triangle boxes, median split on the longest axis of the
/// box centres.
struct Bvh {
    nodes: Vec<Node>,
    /// Triangle indices in leaf order.
    order: Vec<u32>,
}

struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first entry of `order`; inner: left child (right = left + 1).
    first: u32,
    /// Leaf: number of triangles; inner: 0.
    count: u32,
}

impl Bvh {
    fn new(tris: &[Tri]) -> Self {
        let mut bvh = Bvh {
            nodes: Vec::new(),
            order: (0..tris.len() as u32).collect(),
        };
        if !tris.is_empty() {
            bvh.nodes.push(Node {
                lo: DVec3::ZERO,
                hi: DVec3::ZERO,
                first: 0,
                count: 0,
            });
            let mut order = std::mem::take(&mut bvh.order);
            bvh.split(0, &mut order, 0, tris);
            bvh.order = order;
        }
        bvh
    }

    fn split(&mut self, node: usize, order: &mut [u32], offset: usize, tris: &[Tri]) {
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        let (mut clo, mut chi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for &t in order.iter() {
            let t = &tris[t as usize];
            lo = lo.min(t.lo);
            hi = hi.max(t.hi);
            let c = (t.lo + t.hi) * 0.5;
            clo = clo.min(c);
            chi = chi.max(c);
        }
        self.nodes[node].lo = lo;
        self.nodes[node].hi = hi;
        if order.len() <= LEAF_SIZE {
            self.nodes[node].first = offset as u32;
            self.nodes[node].count = order.len() as u32;
            return;
        }
        let ext = chi - clo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = order.len() / 2;
        // Ties broken by index: the split (and so the summation order) is repeatable.
        order.select_nth_unstable_by(mid, |&i, &j| {
            let (ti, tj) = (&tris[i as usize], &tris[j as usize]);
            let ci = ti.lo[axis] + ti.hi[axis];
            let cj = tj.lo[axis] + tj.hi[axis];
            ci.total_cmp(&cj).then(i.cmp(&j))
        });
        let left = self.nodes.len();
        for _ in 0..2 {
            self.nodes.push(Node {
                lo: DVec3::ZERO,
                hi: DVec3::ZERO,
                first: 0,
                count: 0,
            });
        }
        self.nodes[node].first = left as u32;
        self.nodes[node].count = 0;
        let (l, r) = order.split_at_mut(mid);
        self.split(left, l, offset, tris);
        self.split(left + 1, r, offset + mid, tris);
    }

    /// The triangles of a leaf.
    fn leaf(&self, node: &Node) -> &[u32] {
        &self.order[node.first as usize..(node.first + node.count) as usize]
    }
}
