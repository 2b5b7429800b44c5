//! Floating-point convex clipping: a 3D polytope and a 2D polygon, cut by half-spaces.
//!
//! Used by the generators (Voronoi cells by half-space clipping, Voro++ style) and by the
//! validator (cell volumes inside a box). This is plain `f64` with a tolerance; the exact
//! cutter lives in `clip` and does not use it.
//!
//! Vertices within `tol` of a cutting plane count as on it, so near-coincident planes
//! produce no sliver faces; `tol` is chosen by the caller relative to the coordinates in
//! play (a polytope spanning `[-L, L]³` uses about `1e-13 · L`).

use glam::{DVec2, DVec3};

/// Tag of the six faces of a starting box: `BOX_TAG + k`, above any plane index in use.
pub(crate) const BOX_TAG: usize = usize::MAX - 8;

/// A face: a vertex cycle, counter-clockwise seen from outside, and its plane's tag.
#[derive(Clone, Debug)]
pub(crate) struct Face {
    pub(crate) tag: usize,
    pub(crate) verts: Vec<u32>,
}

/// A convex polytope as vertices and faces; empty when it has no face.
#[derive(Clone, Debug)]
pub(crate) struct Polytope {
    pub(crate) verts: Vec<DVec3>,
    pub(crate) faces: Vec<Face>,
    tol: f64,
}

/// Scratch buffers reused between clips, so a cell's dozens of clips allocate little.
#[derive(Default)]
struct Scratch {
    dist: Vec<f64>,
    remap: Vec<u32>,
    on: Vec<bool>,
}

impl Polytope {
    /// The box `[lo, hi]`, faces tagged `BOX_TAG + 0..6` (−x, +x, −y, +y, −z, +z).
    pub(crate) fn cuboid(lo: DVec3, hi: DVec3, tol: f64) -> Self {
        let verts = (0..8)
            .map(|k| {
                DVec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        // Each cycle is counter-clockwise seen from outside (right-handed about the normal).
        let cycles: [[u32; 4]; 6] = [
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
        ];
        let faces = cycles
            .iter()
            .enumerate()
            .map(|(k, c)| Face {
                tag: BOX_TAG + k,
                verts: c.to_vec(),
            })
            .collect();
        Polytope { verts, faces, tol }
    }

    /// True when clipping removed everything.
    pub(crate) fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    /// Largest squared distance of a vertex from `centre` (0 when empty).
    pub(crate) fn max_dist_sq(&self, centre: DVec3) -> f64 {
        self.verts
            .iter()
            .map(|v| (*v - centre).length_squared())
            .fold(0.0, f64::max)
    }

    /// Keeps the part with `normal · x <= offset`; the new face gets `tag`.
    /// Returns true when the polytope changed.
    #[cfg(test)]
    pub(crate) fn clip(&mut self, normal: DVec3, offset: f64, tag: usize) -> bool {
        let mut scratch = Scratch::default();
        self.clip_with(normal, offset, tag, &mut scratch)
    }

    fn clip_with(&mut self, normal: DVec3, offset: f64, tag: usize, s: &mut Scratch) -> bool {
        if self.is_empty() {
            return false;
        }
        let tol = self.tol;
        s.dist.clear();
        s.dist
            .extend(self.verts.iter().map(|v| normal.dot(*v) - offset));
        let max = s.dist.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if max <= tol {
            return false;
        }
        let min = s.dist.iter().copied().fold(f64::INFINITY, f64::min);
        if min >= -tol {
            self.verts.clear();
            self.faces.clear();
            return true;
        }

        // Kept vertices first, renumbered; `on` marks those lying on the cutting plane.
        let mut verts = Vec::with_capacity(self.verts.len() + 8);
        s.remap.clear();
        s.on.clear();
        for (v, &d) in self.verts.iter().zip(&s.dist) {
            if d > tol {
                s.remap.push(u32::MAX);
            } else {
                s.remap.push(verts.len() as u32);
                verts.push(*v);
                s.on.push(d >= -tol);
            }
        }
        // Edge intersections are shared by the two faces of the edge: memoise by the pair.
        let mut cuts: Vec<((u32, u32), u32)> = Vec::new();
        let mut faces = Vec::with_capacity(self.faces.len() + 1);
        for face in &self.faces {
            let n = face.verts.len();
            let mut cycle = Vec::with_capacity(n + 1);
            let mut has_inner = false;
            for k in 0..n {
                let a = face.verts[k];
                let b = face.verts[(k + 1) % n];
                let (da, db) = (s.dist[a as usize], s.dist[b as usize]);
                if da <= tol {
                    cycle.push(s.remap[a as usize]);
                    has_inner |= da < -tol;
                }
                if (da < -tol && db > tol) || (da > tol && db < -tol) {
                    let key = (a.min(b), a.max(b));
                    let idx = match cuts.iter().find(|(k2, _)| *k2 == key) {
                        Some(&(_, idx)) => idx,
                        None => {
                            // Interpolate from the inner end so the point is computed the
                            // same way for both faces (they see the edge in opposite order).
                            let (pi, di, po, dout) = if da < 0.0 {
                                (self.verts[a as usize], da, self.verts[b as usize], db)
                            } else {
                                (self.verts[b as usize], db, self.verts[a as usize], da)
                            };
                            let t = di / (di - dout);
                            let idx = verts.len() as u32;
                            verts.push(pi + (po - pi) * t);
                            s.on.push(true);
                            cuts.push((key, idx));
                            idx
                        }
                    };
                    cycle.push(idx);
                }
            }
            // A face left with only on-plane vertices lies in the cut: the cap replaces it.
            if has_inner && cycle.len() >= 3 {
                faces.push(Face {
                    tag: face.tag,
                    verts: cycle,
                });
            }
        }
        if faces.len() < 3 {
            self.verts.clear();
            self.faces.clear();
            return true;
        }

        // The cap: every on-plane vertex still in use, ordered around the normal.
        let mut used = vec![false; verts.len()];
        for f in &faces {
            for &v in &f.verts {
                used[v as usize] = true;
            }
        }
        let cap: Vec<u32> = (0..verts.len() as u32)
            .filter(|&v| used[v as usize] && s.on[v as usize])
            .collect();
        if cap.len() >= 3 {
            let centre = cap.iter().map(|&v| verts[v as usize]).sum::<DVec3>() / cap.len() as f64;
            let u = any_orthonormal(normal);
            let w = normal.cross(u);
            let mut keyed: Vec<(f64, u32)> = cap
                .iter()
                .map(|&v| {
                    let d = verts[v as usize] - centre;
                    (pseudo_angle(d.dot(u), d.dot(w)), v)
                })
                .collect();
            keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            faces.push(Face {
                tag,
                verts: keyed.into_iter().map(|(_, v)| v).collect(),
            });
        }

        // Drop vertices no face uses any more (on-plane ones of removed faces).
        let mut renum = vec![u32::MAX; verts.len()];
        let mut compact = Vec::with_capacity(verts.len());
        for (i, v) in verts.iter().enumerate() {
            if used[i] {
                renum[i] = compact.len() as u32;
                compact.push(*v);
            }
        }
        for f in &mut faces {
            for v in &mut f.verts {
                *v = renum[*v as usize];
            }
        }
        self.verts = compact;
        self.faces = faces;
        true
    }

    /// Area of one face, via Newell's formula.
    pub(crate) fn face_area(&self, face: &Face) -> f64 {
        let mut n = DVec3::ZERO;
        let k = face.verts.len();
        for i in 0..k {
            let a = self.verts[face.verts[i] as usize];
            let b = self.verts[face.verts[(i + 1) % k] as usize];
            n += a.cross(b);
        }
        0.5 * n.length()
    }

    /// Volume (0 when empty), from tetrahedra fanned from the vertex centroid.
    pub(crate) fn volume(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        let c = self.verts.iter().sum::<DVec3>() / self.verts.len() as f64;
        let mut six_v = 0.0;
        for f in &self.faces {
            let a = self.verts[f.verts[0] as usize] - c;
            for k in 1..f.verts.len() - 1 {
                let b = self.verts[f.verts[k] as usize] - c;
                let d = self.verts[f.verts[k + 1] as usize] - c;
                six_v += a.dot(b.cross(d));
            }
        }
        six_v / 6.0
    }

    /// Axis-aligned bounds `(min, max)`; `None` when empty.
    pub(crate) fn bounds(&self) -> Option<(DVec3, DVec3)> {
        if self.is_empty() {
            return None;
        }
        let lo = self.verts.iter().copied().fold(DVec3::INFINITY, DVec3::min);
        let hi = self
            .verts
            .iter()
            .copied()
            .fold(DVec3::NEG_INFINITY, DVec3::max);
        Some((lo, hi))
    }
}

/// Clips repeatedly with shared scratch buffers.
pub(crate) struct Clipper {
    scratch: Scratch,
}

impl Clipper {
    pub(crate) fn new() -> Self {
        Clipper {
            scratch: Scratch::default(),
        }
    }

    /// As [`Polytope::clip`], reusing this clipper's buffers.
    pub(crate) fn clip(
        &mut self,
        poly: &mut Polytope,
        normal: DVec3,
        offset: f64,
        tag: usize,
    ) -> bool {
        poly.clip_with(normal, offset, tag, &mut self.scratch)
    }
}

/// A unit vector orthogonal to the unit vector `n`, chosen without trigonometry.
fn any_orthonormal(n: DVec3) -> DVec3 {
    let a = if n.x.abs() < 0.6 { DVec3::X } else { DVec3::Y };
    let u = a - n * n.dot(a);
    u / u.length()
}

/// A monotone stand-in for `atan2(y, x)` in `[0, 4)`, exact and libm-free so that the
/// face order (and so every later rounding) is the same on every platform.
fn pseudo_angle(x: f64, y: f64) -> f64 {
    let s = x.abs() + y.abs();
    if s == 0.0 {
        return 0.0;
    }
    let p = y / s; // in [-1, 1]
    if x >= 0.0 {
        if p >= 0.0 {
            p
        } else {
            4.0 + p
        }
    } else {
        2.0 - p
    }
}

/// A convex polygon in the plane: `verts[k] → verts[k+1]` is the edge tagged `tags[k]`.
#[derive(Clone, Debug)]
pub(crate) struct Polygon {
    pub(crate) verts: Vec<DVec2>,
    pub(crate) tags: Vec<usize>,
    tol: f64,
}

impl Polygon {
    /// The square `[-half, half]²`, counter-clockwise, edges tagged `BOX_TAG + 0..4`.
    pub(crate) fn square(half: f64, tol: f64) -> Self {
        Polygon {
            verts: vec![
                DVec2::new(-half, -half),
                DVec2::new(half, -half),
                DVec2::new(half, half),
                DVec2::new(-half, half),
            ],
            tags: (0..4).map(|k| BOX_TAG + k).collect(),
            tol,
        }
    }

    /// Largest squared distance of a vertex from `centre`.
    pub(crate) fn max_dist_sq(&self, centre: DVec2) -> f64 {
        self.verts
            .iter()
            .map(|v| (*v - centre).length_squared())
            .fold(0.0, f64::max)
    }

    /// Keeps `normal · x <= offset` (Sutherland–Hodgman with a tolerance band); the new
    /// edge gets `tag`.
    pub(crate) fn clip(&mut self, normal: DVec2, offset: f64, tag: usize) {
        let tol = self.tol;
        let n = self.verts.len();
        if n == 0 {
            return;
        }
        let dist: Vec<f64> = self.verts.iter().map(|v| normal.dot(*v) - offset).collect();
        if dist.iter().all(|&d| d <= tol) {
            return;
        }
        let mut verts = Vec::with_capacity(n + 1);
        let mut tags = Vec::with_capacity(n + 1);
        for k in 0..n {
            let (a, b) = (self.verts[k], self.verts[(k + 1) % n]);
            let (da, db) = (dist[k], dist[(k + 1) % n]);
            let t = self.tags[k];
            if da <= tol {
                verts.push(a);
                // From an on-plane vertex towards the outside, the boundary follows the cut.
                tags.push(if db > tol && da >= -tol { tag } else { t });
                if da < -tol && db > tol {
                    verts.push(a + (b - a) * (da / (da - db)));
                    tags.push(tag);
                }
            } else if db < -tol {
                verts.push(b + (a - b) * (db / (db - da)));
                tags.push(t);
            }
        }
        if verts.len() < 3 {
            verts.clear();
            tags.clear();
        }
        self.verts = verts;
        self.tags = tags;
    }

    /// Length of edge `k`.
    pub(crate) fn edge_len(&self, k: usize) -> f64 {
        let n = self.verts.len();
        (self.verts[(k + 1) % n] - self.verts[k]).length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_cut_in_half() {
        let mut p = Polytope::cuboid(DVec3::splat(-1.0), DVec3::splat(1.0), 1e-12);
        assert!((p.volume() - 8.0).abs() < 1e-12);
        assert!(p.clip(DVec3::X, 0.0, 0));
        assert!((p.volume() - 4.0).abs() < 1e-12);
        let n = DVec3::new(1.0, 1.0, 1.0).normalize();
        p.clip(n, 0.0, 1);
        assert!(p.volume() > 0.0 && p.volume() < 4.0);
        assert!(!p.clip(DVec3::X, 5.0, 2));
        p.clip(-DVec3::X, 2.0 - 1e-3, 3);
        p.clip(DVec3::X, -1.5, 4);
        assert!(p.is_empty());
    }

    #[test]
    fn corner_cut_volume() {
        let mut p = Polytope::cuboid(DVec3::ZERO, DVec3::ONE, 1e-13);
        let n = DVec3::ONE.normalize();
        p.clip(n, 1.0 / 3f64.sqrt(), 0); // keeps x + y + z <= 1: a tetrahedron of 1/6
        assert!((p.volume() - 1.0 / 6.0).abs() < 1e-14, "{}", p.volume());
        assert_eq!(p.faces.len(), 4);
    }

    #[test]
    fn square_clip() {
        let mut s = Polygon::square(1.0, 1e-12);
        s.clip(DVec2::X, 0.0, 7);
        assert_eq!(s.verts.len(), 4);
        assert_eq!(s.tags.iter().filter(|&&t| t == 7).count(), 1);
        let k = s.tags.iter().position(|&t| t == 7).unwrap();
        assert!((s.edge_len(k) - 2.0).abs() < 1e-12);
    }
}
