//! Shell mode: thin or open surfaces thickened into closed plates.
//!
//! Fracture needs a volume, and much real input has none: roofs and walls as loose
//! polygons, leaf cards, open trunk tubes, scans with holes. [`thicken`] turns any
//! surface into a closed, consistently outward-oriented 2-manifold: every vertex is moved
//! along its normal to an outer and an inner copy, the inner copy is reversed, and every
//! boundary edge is closed by a band of two triangles between the copies. A unit square
//! card becomes a box of volume `thickness`; a closed surface becomes two nested closed
//! surfaces (a hollow building's walls).
//!
//! ```
//! use glam::DVec3;
//! use shardfall::mesh::Mesh;
//! use shardfall::shell::{thicken, ShellOptions};
//!
//! // A leaf card: one quad, open on all four sides.
//! let card = Mesh::new(
//!     vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
//!     vec![[0, 1, 2], [0, 2, 3]],
//! );
//! let plate = thicken(&card, 0.01, &ShellOptions::default()).unwrap();
//! assert!((plate.signed_volume() - 0.01).abs() < 1e-15);
//! assert!(shardfall::mesh::Topology::new(&plate).is_closed());
//! ```
//!
//! ## Sides
//!
//! [`ShellSide::Centered`] (the default) offsets by `±thickness/2`, right for surfaces
//! that stand for a thin solid (a leaf, a roof polygon, a wall). [`ShellSide::Inward`]
//! keeps the surface where it is and puts the inner copy `thickness` behind it (against
//! the triangles' normals): the walls of a hollow building, whose outside must not move.
//!
//! ## Normals and thickness
//!
//! Vertex normals are angle-weighted sums of the face normals around the vertex (so they
//! do not depend on how a face is triangulated), and the offset is stretched by
//! `1 / (mean cos)` of the angle between the vertex normal and its faces, clamped to
//! [`ShellOptions::max_stretch`], so the walls keep the given thickness measured
//! perpendicular to each face: a box's inward offset is exact, corners included.
//!
//! ## The local repair this needs
//!
//! Repairing meshes (welding with tolerance, filling holes) is another module's job; this
//! one does only what the construction requires, and reports it in [`ShellStats`]:
//! 1. vertices are welded by exact position (as [`Topology`](crate::mesh::Topology) does);
//!    triangles with a repeated welded corner are dropped, and of several triangles on
//!    the same three welded vertices only the first is kept;
//!    zero-area slivers `(a, m, b)` that close a T-junction are removed by splitting the
//!    triangle across their long edge `ab` at `m` (offset, a sliver's corners move along
//!    different normals and it would gain area folded over its neighbours);
//! 2. an edge joins its two triangles only when exactly two use it; edges of one triangle
//!    or of three and more (non-manifold) are open borders of every triangle on them and
//!    get bands (except that two triangles on a non-manifold edge whose ends lie in the
//!    same vertex fans are joined again: two boxes sharing an edge stay two boxes);
//! 3. triangles are flipped so that each connected piece is consistently oriented (a
//!    closed piece so that it encloses positive volume, an open one so that most of its
//!    area keeps the input's orientation); an edge that cannot be made consistent (a
//!    Möbius strip) is opened;
//! 4. a vertex is split into one copy per fan of triangles around it (two leaf cards
//!    touching at a corner, a non-manifold edge), each with its own normal;
//! 5. copies that would land on the same position (coplanar fans around a pinched vertex)
//!    are moved apart by a millionth of the shortest incident edge towards their fans, so
//!    that the output is a 2-manifold even when vertices are welded by position.
//!
//! Degenerate input never gives NaN: zero-area triangles add nothing to the normals, a
//! vertex whose normal sum is zero takes its neighbours' normals, and failing that `+Z`.
//!
//! ## Limitations
//!
//! An offset larger than the local feature size (half the thickness of a thin part for
//! [`ShellSide::Inward`], or the radius of curvature) makes the offset surface intersect
//! itself: the output is then still closed and consistently oriented combinatorially,
//! but not embedded, and its signed volume is not the shell's volume.
//! [`ShellOptions::max_offset_edge_ratio`] mitigates this by capping each vertex's
//! offset at a multiple of its shortest incident edge (at the price of a locally thinner
//! wall). Overlapping or interpenetrating input parts (branches entering their parent)
//! stay overlapping: each is thickened on its own.

mod offset;
mod surface;

use crate::mesh::{Mesh, MeshError};

/// Which way the two copies of the surface go.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum ShellSide {
    /// Outer copy at `+thickness/2` along the normal, inner copy at `−thickness/2`.
    #[default]
    Centered,
    /// The surface itself is the outer copy; the inner one is `thickness` behind it.
    Inward,
}

/// Options of [`thicken`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ShellOptions {
    /// Where the copies go. Default [`ShellSide::Centered`].
    pub side: ShellSide,
    /// Largest factor by which a vertex's offset is stretched to keep the thickness
    /// perpendicular to its faces (√2 on a box edge, √3 on a box corner; sharp spikes
    /// would need much more). At least 1. Default 3.
    pub max_stretch: f64,
    /// When set, each vertex's total offset is capped at this multiple of its shortest
    /// incident edge, which keeps the offset of fine meshes from folding over (see the
    /// module's limitations). Positive. Default `None` (no cap).
    pub max_offset_edge_ratio: Option<f64>,
}

impl Default for ShellOptions {
    fn default() -> Self {
        ShellOptions {
            side: ShellSide::Centered,
            max_stretch: 3.0,
            max_offset_edge_ratio: None,
        }
    }
}

impl ShellOptions {
    /// These options with another side.
    #[must_use]
    pub fn with_side(mut self, side: ShellSide) -> Self {
        self.side = side;
        self
    }

    /// These options with another stretch limit.
    #[must_use]
    pub fn with_max_stretch(mut self, max_stretch: f64) -> Self {
        self.max_stretch = max_stretch;
        self
    }

    /// These options with a cap on each vertex's offset (a multiple of its shortest edge).
    #[must_use]
    pub fn with_max_offset_edge_ratio(mut self, ratio: f64) -> Self {
        self.max_offset_edge_ratio = Some(ratio);
        self
    }
}

/// Why a surface could not be thickened.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ShellError {
    /// The mesh failed [`Mesh::validate`] (empty, NaN, bad indices, or every triangle
    /// degenerate).
    #[error("invalid mesh: {0}")]
    Mesh(#[from] MeshError),
    /// The thickness is not positive and finite.
    #[error("invalid thickness {0}: must be positive and finite")]
    InvalidThickness(f64),
    /// An option is out of range (`max_stretch` below 1 or not finite,
    /// `max_offset_edge_ratio` not positive and finite).
    #[error("invalid option {name} = {value}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// No triangle is left once triangles with repeated welded corners are dropped.
    #[error("no proper triangle: every triangle repeats a corner position")]
    NoSurface,
}

/// What [`thicken_with_stats`] did to the input.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ShellStats {
    /// Triangles with a repeated welded corner, dropped.
    pub degenerate_dropped: usize,
    /// Triangles on the same three welded vertices as an earlier one, dropped.
    pub duplicates_dropped: usize,
    /// Zero-area sliver triangles (collinear corners closing a T-junction) removed by
    /// splitting their neighbour across the long edge.
    pub slivers_resolved: usize,
    /// Connected pieces that were closed surfaces: each becomes two nested closed
    /// surfaces (a hollow shell).
    pub closed_pieces: usize,
    /// Triangles flipped to orient their piece consistently.
    pub flipped: usize,
    /// Non-manifold edges (three or more triangles) in the input.
    pub non_manifold_edges: usize,
    /// Edges that could not be oriented consistently (opened).
    pub orientation_conflicts: usize,
    /// Triangle sides closed by a band (open borders of the surface).
    pub band_sides: usize,
    /// Vertex copies beyond one per welded vertex (split fans).
    pub split_vertices: usize,
    /// Vertex copies moved apart because they would coincide.
    pub nudged: usize,
    /// Vertex copies whose offset was capped by `max_stretch` or `max_offset_edge_ratio`.
    pub clamped: usize,
}

/// Thickens `mesh` into a closed, consistently outward-oriented 2-manifold of the given
/// `thickness` (see the module documentation).
///
/// Surfaces (material ids) and UVs are copied to both copies; band triangles take the
/// surface of the triangle whose border they close and the UVs of its corners. Normals,
/// when the input has them, are the input's on the outer copy (negated where the
/// triangle was flipped), negated on the inner copy, and perpendicular to the band.
///
/// # Errors
/// [`ShellError::Mesh`] for a mesh that fails validation, [`ShellError::InvalidThickness`],
/// [`ShellError::InvalidOption`], and [`ShellError::NoSurface`].
pub fn thicken(mesh: &Mesh, thickness: f64, options: &ShellOptions) -> Result<Mesh, ShellError> {
    thicken_with_stats(mesh, thickness, options).map(|(m, _)| m)
}

/// [`thicken`], also returning what was repaired on the way.
///
/// # Errors
/// As [`thicken`].
pub fn thicken_with_stats(
    mesh: &Mesh,
    thickness: f64,
    options: &ShellOptions,
) -> Result<(Mesh, ShellStats), ShellError> {
    if !(thickness.is_finite() && thickness > 0.0) {
        return Err(ShellError::InvalidThickness(thickness));
    }
    if !(options.max_stretch.is_finite() && options.max_stretch >= 1.0) {
        return Err(ShellError::InvalidOption {
            name: "max_stretch",
            value: options.max_stretch,
        });
    }
    if let Some(r) = options.max_offset_edge_ratio {
        if !(r.is_finite() && r > 0.0) {
            return Err(ShellError::InvalidOption {
                name: "max_offset_edge_ratio",
                value: r,
            });
        }
    }
    mesh.validate()?;
    let mut stats = ShellStats::default();
    let surface = surface::Surface::build(mesh, &mut stats).ok_or(ShellError::NoSurface)?;
    let out = offset::build(mesh, &surface, thickness, options, &mut stats);
    Ok((out, stats))
}
