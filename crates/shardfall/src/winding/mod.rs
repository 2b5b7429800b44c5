//! Generalized winding numbers: inside/outside for meshes that are not closed.
//!
//! The winding number of a surface at a point `p` is the signed solid angle the surface
//! subtends at `p`, divided by 4π. For a closed, outward-oriented surface it is exactly 1
//! inside and 0 outside; for an open surface (a scan with holes, a building without a
//! floor) it varies smoothly across the gaps, and `w > ½` is the natural solid (Jacobson,
//! Kavan, Sorkine-Hornung 2013). [`WindingNumber`] evaluates it fast with the method of
//! Barill, Dickson, Schmidt, Levin and Jacobson 2018 ("Fast Winding Numbers for Soups
//! and Clouds"): a bounding volume hierarchy over the triangles whose nodes carry a
//! far-field (Taylor) expansion, used when the query point is far from the node, and the
//! exact solid angle of each triangle (Van Oosterom–Strackee) otherwise.
//!
//! ```
//! use glam::DVec3;
//! use shardfall::mesh::primitives::icosphere;
//! use shardfall::winding::WindingNumber;
//!
//! let mut sphere = icosphere(3, 1.0);
//! sphere.indices.truncate(sphere.indices.len() - 40); // punch a hole
//! sphere.surfaces.truncate(sphere.indices.len());
//! let wn = WindingNumber::new(&sphere).unwrap();
//! assert!(wn.inside(DVec3::ZERO));
//! assert!(!wn.inside(DVec3::splat(2.0)));
//! assert!((wn.at(DVec3::new(0.1, 0.2, 0.0)) - wn.exact_at(DVec3::new(0.1, 0.2, 0.0))).abs() < 1e-3);
//! ```
//!
//! ## Values on the surface
//!
//! A triangle whose plane contains `p` to rounding (`|a·(b×c)| ≤ 2⁻⁴⁰·|a||b||c|` with the
//! corners relative to `p`; this includes `p` on its edges or corners, or `p` equal to a
//! vertex) contributes exactly 0: the average of its two one-sided limits (±½ for `p`
//! inside the triangle, 0 elsewhere in the plane), i.e. the principal value. So on a face
//! of a closed mesh the value is ½, on an edge the fraction of the full angle the solid
//! occupies there (¼ on a cube's edge), on a corner the solid-angle fraction (⅛ on a
//! cube's corner). The value is finite everywhere; nothing returns NaN for finite `p`.
//!
//! ## Degenerate triangles
//!
//! Triangles whose area is zero to rounding (`|(b−a)×(c−a)| ≤ 2⁻⁴⁰·|b−a|·|c−a|`: repeated
//! or coincident corners, collinear corners) contribute 0 and are left out of the tree.

mod bvh;
pub(crate) mod nesting;
mod sampling;

pub use sampling::solid_volume_by_sampling;

use glam::DVec3;

use crate::mesh::{Mesh, MeshError};
use bvh::Tree;

/// Why a [`WindingNumber`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WindingError {
    /// The mesh failed [`Mesh::validate`] (empty, NaN positions, indices out of range...).
    /// A mesh whose triangles are all degenerate is accepted (its winding number is 0).
    #[error("invalid mesh: {0}")]
    Mesh(MeshError),
    /// `beta` is not finite or not above 1 (the far-field series only converges for
    /// points outside the node's bounding ball, `beta > 1`; 2 is a good default).
    #[error("invalid accuracy beta = {0}: must be finite and > 1")]
    InvalidBeta(f64),
    /// The expansion order is not 1, 2 or 3.
    #[error("invalid far-field order {0}: must be 1, 2 or 3")]
    InvalidOrder(u8),
}

/// Options of [`WindingNumber::with_options`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct WindingOptions {
    /// Accuracy parameter β: a node's far-field expansion is used when the query is more
    /// than `β × radius` from the node's centre, else its children (or, in a leaf, the
    /// exact solid angles) are visited. Larger is more accurate and slower. Default 2
    /// (Barill et al.'s choice).
    pub beta: f64,
    /// Terms of the far-field (Taylor) expansion: 1 = the dipole term alone (the
    /// area-weighted normal sum at the node centre), 2 = plus the first-moment term, 3 =
    /// plus the second-moment term (Barill et al.'s expansion orders 0, 1 and 2). A
    /// node's truncation error relative to its own contribution falls like
    /// `β^-order`. Default 3.
    pub order: u8,
}

impl Default for WindingOptions {
    fn default() -> Self {
        WindingOptions {
            beta: 2.0,
            order: 3,
        }
    }
}

impl WindingOptions {
    /// These options with another β.
    #[must_use]
    pub fn with_beta(mut self, beta: f64) -> Self {
        self.beta = beta;
        self
    }

    /// These options with another expansion order (1, 2 or 3).
    #[must_use]
    pub fn with_order(mut self, order: u8) -> Self {
        self.order = order;
        self
    }
}

/// The generalized winding number of a triangle mesh (any mesh: open, non-manifold, a
/// soup), evaluated by a BVH with far-field expansions.
///
/// Accuracy of [`WindingNumber::at`] against [`WindingNumber::exact_at`] with the default
/// options (β = 2, order 3): the absolute error is below 5·10⁻³ at every point tested
/// (closed and open spheres, a torus, random soups, the 69k-triangle bunny scan with
/// holes, on and off the surface), with measured maxima of about 1·10⁻³ (bunny, open
/// sphere) to 3·10⁻³ (just inside a closed sphere); `tests/winding.rs` checks this bound.
/// The error comes from nodes just beyond `β × radius`, whose truncation error is about
/// `β^-3` of their own contribution; raise β (or the order) for more accuracy. It does not
/// grow near the surface (near nodes are opened down to exact triangles), so `inside` is
/// reliable wherever `|w − ½|` exceeds the bound.
#[derive(Clone)]
pub struct WindingNumber {
    tree: Tree,
    options: WindingOptions,
}

impl std::fmt::Debug for WindingNumber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WindingNumber")
            .field("triangles", &self.tree.triangles.len())
            .field("nodes", &self.tree.nodes.len())
            .field("options", &self.options)
            .finish()
    }
}

impl WindingNumber {
    /// Builds the tree over `mesh`'s triangles with the default [`WindingOptions`].
    ///
    /// # Errors
    /// [`WindingError::Mesh`] when the mesh fails validation.
    pub fn new(mesh: &Mesh) -> Result<Self, WindingError> {
        Self::with_options(mesh, WindingOptions::default())
    }

    /// Builds the tree with the given options. The build is deterministic: median split
    /// of the triangle centroids on the longest axis (ties by triangle index), leaves of
    /// at most 8 triangles.
    ///
    /// # Errors
    /// [`WindingError::Mesh`] when the mesh fails validation (an all-degenerate mesh is
    /// accepted), [`WindingError::InvalidBeta`], [`WindingError::InvalidOrder`].
    pub fn with_options(mesh: &Mesh, options: WindingOptions) -> Result<Self, WindingError> {
        if !(options.beta.is_finite() && options.beta > 1.0) {
            return Err(WindingError::InvalidBeta(options.beta));
        }
        if !(1..=3).contains(&options.order) {
            return Err(WindingError::InvalidOrder(options.order));
        }
        match mesh.validate() {
            Ok(_) | Err(MeshError::NoTrianglesLeft) => {}
            Err(e) => return Err(WindingError::Mesh(e)),
        }
        let triangles: Vec<[DVec3; 3]> = (0..mesh.triangle_count())
            .map(|t| mesh.triangle(t))
            .filter(|&[a, b, c]| !is_degenerate(a, b, c))
            .collect();
        Ok(WindingNumber {
            tree: Tree::build(triangles),
            options,
        })
    }

    /// The options in use.
    #[must_use]
    pub fn options(&self) -> WindingOptions {
        self.options
    }

    /// Number of (non-degenerate) triangles in the tree.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.tree.triangles.len()
    }

    /// The fast winding number at `p` (see the type's documentation for its accuracy).
    #[must_use]
    pub fn at(&self, p: DVec3) -> f64 {
        self.tree.query(p, self.options.beta, self.options.order)
            * (0.25 * std::f64::consts::FRAC_1_PI)
    }

    /// [`WindingNumber::at`] at every point, in order (single-threaded).
    #[must_use]
    pub fn at_many(&self, points: &[DVec3]) -> Vec<f64> {
        points.iter().map(|&p| self.at(p)).collect()
    }

    /// True when the fast winding number at `p` is above ½: `p` is in the solid the
    /// surface defines.
    #[must_use]
    pub fn inside(&self, p: DVec3) -> bool {
        self.at(p) > 0.5
    }

    /// The winding number at `p` by brute force: the exact solid angle of every triangle,
    /// summed. Linear in the triangle count; the reference for tests.
    #[must_use]
    pub fn exact_at(&self, p: DVec3) -> f64 {
        self.tree
            .triangles
            .iter()
            .map(|&[a, b, c]| solid_angle(a, b, c, p))
            .sum::<f64>()
            * (0.25 * std::f64::consts::FRAC_1_PI)
    }
}

/// True when the triangle's area is zero to rounding (see the module docs).
fn is_degenerate(a: DVec3, b: DVec3, c: DVec3) -> bool {
    let (u, v) = (b - a, c - a);
    let cross = u.cross(v).length();
    // Also catches NaN (the comparison is false), though validated meshes have none.
    let tolerance = u.length() * v.length() * (1.0 / (1u64 << 40) as f64);
    cross.partial_cmp(&tolerance) != Some(std::cmp::Ordering::Greater)
}

/// Relative size of `a·(b×c)` below which `p` counts as in the triangle's plane.
pub(crate) const COPLANAR: f64 = 1.0 / (1u64 << 40) as f64;

/// Signed solid angle of triangle `abc` seen from `p` (positive when `p` sees the
/// triangle counter-clockwise, i.e. from behind its normal), by Van Oosterom and
/// Strackee's formula `tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b|)`
/// with `a, b, c` relative to `p`. Exactly 0 when `p` lies in the triangle's plane to
/// rounding (`|a·(b×c)| ≤ 2⁻⁴⁰·|a||b||c|`, which includes `p` on an edge or a corner):
/// the principal value, see the module docs.
#[must_use]
pub fn solid_angle(a: DVec3, b: DVec3, c: DVec3, p: DVec3) -> f64 {
    let (a, b, c) = (a - p, b - p, c - p);
    let num = a.dot(b.cross(c));
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    // `num / (la lb lc)` is about twice the solid angle when it is small, so this drops
    // contributions below ~1e-12 sr; it exists for `p` in the plane to rounding (on an
    // edge, `num` and `den` are both rounding noise and their angle is arbitrary).
    if num.abs() <= la * lb * lc * COPLANAR {
        return 0.0;
    }
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    2.0 * num.atan2(den)
}
