//! Collision shapes for pieces: trimeshes for fixed bodies, hulls or decompositions for
//! dynamic ones, and the glam conversions between the core's math types and Rapier's.
//!
//! Rapier 0.36 speaks glam too, but a newer one than the core (0.33 against 0.30), so values
//! cross by components. All shapes are built in the body frame: rest-frame points minus
//! the body's offset (its centre of mass, or a fixed body's bounds centre), which keeps the
//! numbers small however far from the origin the tile lies.

use glam::{DMat3, DQuat, DVec3};
use rapier3d_f64::math::{Matrix, Rotation, Vector};
use rapier3d_f64::parry::shape::{SharedShape, TriMeshFlags};
use rapier3d_f64::parry::transformation::vhacd::{VHACDParameters, VHACD};
use rapier3d_f64::prelude::Pose as RapierPose;
use shardfall::mesh::Mesh;

use crate::RapierOptions;

/// Core vector → Rapier vector.
pub(crate) fn vec_in(v: DVec3) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// Rapier vector → core vector.
pub(crate) fn vec_out(v: Vector) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

/// Core quaternion → Rapier rotation.
pub(crate) fn rot_in(q: DQuat) -> Rotation {
    Rotation::from_xyzw(q.x, q.y, q.z, q.w)
}

/// Rapier rotation → core quaternion.
pub(crate) fn rot_out(q: Rotation) -> DQuat {
    DQuat::from_xyzw(q.x, q.y, q.z, q.w)
}

/// Core matrix → Rapier matrix.
pub(crate) fn mat_in(m: DMat3) -> Matrix {
    Matrix::from_cols_array(&m.to_cols_array())
}

/// A Rapier pose from rotation and translation.
pub(crate) fn pose_in(rotation: DQuat, translation: DVec3) -> RapierPose {
    RapierPose::from_parts(vec_in(translation), rot_in(rotation))
}

/// What a body's collider turned out to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ShapeKind {
    /// One convex hull of the piece.
    Hull,
    /// A compound of convex parts (V-HACD).
    Decomposition,
    /// The piece's bounding box: its points had no volume (flat or a line).
    BoxFallback,
    /// A triangle mesh (fixed bodies).
    TriMesh,
    /// The convex hull of a fixed body whose mesh is a closed convex solid.
    StaticHull,
    /// A ground tile as a compound of prisms, one per triangle, reaching below it.
    GroundPrisms,
}

/// The finite points of `mesh` in the body frame (minus `offset`).
fn local_points(mesh: &Mesh, offset: DVec3) -> Vec<Vector> {
    mesh.positions
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| vec_in(*p - offset))
        .collect()
}

/// The triangles of `mesh` whose indices are in range.
fn valid_indices(mesh: &Mesh) -> Vec<[u32; 3]> {
    let n = mesh.positions.len();
    mesh.indices
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < n))
        .copied()
        .collect()
}

/// What every fixed body starts from: `None` when `mesh` has a non-finite vertex or no
/// triangle with indices in range; `Ok` its hull when it is a closed convex solid; else
/// `Err` its body-frame points and valid triangles, for the caller's shape.
#[allow(clippy::type_complexity)]
fn fixed_input(
    mesh: &Mesh,
    offset: DVec3,
) -> Option<Result<(SharedShape, ShapeKind), (Vec<Vector>, Vec<[u32; 3]>)>> {
    if mesh.positions.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let points = local_points(mesh, offset);
    let indices = valid_indices(mesh);
    if indices.is_empty() {
        return None;
    }
    Some(match convex_solid(&points, &indices) {
        Some(hull) => Ok((hull, ShapeKind::StaticHull)),
        None => Err((points, indices)),
    })
}

/// The fixed-body shape of `mesh` in the body frame: its convex hull when the mesh is a
/// closed convex solid (a slab, a box tile: solid, so nothing pressed into it can end up
/// inside or behind a face), else a triangle mesh; `None` when it has no usable triangle
/// (empty, out-of-range indices, non-finite or all-degenerate vertices).
pub(crate) fn static_shape(mesh: &Mesh, offset: DVec3) -> Option<(SharedShape, ShapeKind)> {
    let (points, indices) = match fixed_input(mesh, offset)? {
        Ok(hull) => return Some(hull),
        Err(input) => input,
    };
    // Internal-edge fixing keeps bodies from catching on the seams between coplanar
    // triangles (ground tiles, fracture caps); degenerate triangles are dropped.
    let flags = TriMeshFlags::FIX_INTERNAL_EDGES | TriMeshFlags::DELETE_DEGENERATE_TRIANGLES;
    SharedShape::trimesh_with_flags(points, indices, flags)
        .ok()
        .map(|t| (t, ShapeKind::TriMesh))
}

/// The fixed-body shape of a ground tile in the body frame: solid below its surface.
///
/// A terrain tile is an open sheet. As a triangle mesh it is infinitely thin, and a piece
/// pressed into it by the pile above (or landing fast) ends up with its centre behind a
/// face, where the contact normal flips and the solver pushes it *down* through the sheet.
/// Here each triangle becomes the convex prism it sweeps when pushed `thickness` metres
/// down (against `up`; a steep triangle, a crater wall, is pushed back along its own
/// normal instead). Neighbouring prisms share their side faces, so the union is a solid
/// crust: whatever sinks into it is pushed back up. A closed convex tile keeps its hull.
/// `None` when no triangle is usable.
pub(crate) fn ground_shape(
    mesh: &Mesh,
    offset: DVec3,
    up: DVec3,
    thickness: f64,
) -> Option<(SharedShape, ShapeKind)> {
    let (points, indices) = match fixed_input(mesh, offset)? {
        Ok(hull) => return Some(hull),
        Err(input) => input,
    };
    let up = vec_in(up);
    let extent = mesh
        .bounds()
        .map_or(1.0, |(lo, hi)| (hi - lo).max_element().max(1e-3));
    let min_area2 = (1e-9 * extent * extent).powi(2);
    let parts: Vec<_> = indices
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|i| points[i as usize]);
            let n = (b - a).cross(c - a);
            if n.length_squared() <= min_area2 {
                return None;
            }
            let n = n.normalize();
            // Up-facing: straight down, so neighbours' prisms meet without gaps. Steep or
            // facing down: into the ground behind the face.
            let push = if n.dot(up) > 0.25 { -up } else { -n } * thickness;
            let prism = [a, b, c, a + push, b + push, c + push];
            SharedShape::convex_hull(&prism).map(|hull| (RapierPose::IDENTITY, hull))
        })
        .collect();
    if parts.is_empty() {
        return None;
    }
    Some((SharedShape::compound(parts), ShapeKind::GroundPrisms))
}

/// The convex hull of a closed mesh whose enclosed volume is (within 0.1 %) its hull's:
/// the mesh is a convex solid. `None` for open, flat or concave meshes.
fn convex_solid(points: &[Vector], indices: &[[u32; 3]]) -> Option<SharedShape> {
    let mesh_volume = volume(points, indices);
    if mesh_volume.is_nan() || mesh_volume <= 0.0 {
        return None;
    }
    let hull = SharedShape::convex_hull(points)?;
    let hull_volume = hull.mass_properties(1.0).mass();
    // An open mesh (a single ground quad, a terrain sheet) encloses no volume; a closed
    // concave one encloses less than its hull.
    ((hull_volume - mesh_volume).abs() <= 1e-3 * hull_volume).then_some(hull)
}

/// The dynamic-body shape of `mesh`: its convex hull, a V-HACD decomposition when the
/// piece is far from convex (not for debris), or its bounding box when its points span no
/// volume. `None` when the mesh has no finite point.
pub(crate) fn dynamic_shape(
    mesh: &Mesh,
    offset: DVec3,
    debris: bool,
    options: &RapierOptions,
) -> Option<(SharedShape, ShapeKind)> {
    let points = local_points(mesh, offset);
    if points.is_empty() {
        return None;
    }
    let hull = SharedShape::convex_hull(&points).filter(|hull| {
        // A flat or collinear cloud can give a hull with no volume (and so no mass).
        let extent = hull.compute_local_aabb().extents().max_element();
        hull.mass_properties(1.0).mass() > 1e-9 * extent * extent * extent
    });
    let Some(hull) = hull else {
        return Some((bounding_box(&points), ShapeKind::BoxFallback));
    };
    let wants_decomposition = options.decomposition
        && !debris
        && mesh.positions.len() == points.len()
        && mesh.triangle_count() <= options.decomposition_max_triangles;
    if wants_decomposition {
        let indices = valid_indices(mesh);
        let mesh_volume = volume(&points, &indices);
        let hull_volume = hull.mass_properties(1.0).mass();
        if mesh_volume > 0.0 && hull_volume > options.decomposition_hull_ratio * mesh_volume {
            if let Some(parts) = decompose(&points, &indices, options) {
                return Some((parts, ShapeKind::Decomposition));
            }
        }
    }
    Some((hull, ShapeKind::Hull))
}

/// Signed volume enclosed by the triangles (divergence theorem about the body origin).
fn volume(points: &[Vector], indices: &[[u32; 3]]) -> f64 {
    indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| points[i as usize]);
            a.dot(b.cross(c))
        })
        .sum::<f64>()
        / 6.0
}

/// A compound of convex parts, or `None` when V-HACD gives fewer than two.
fn decompose(
    points: &[Vector],
    indices: &[[u32; 3]],
    options: &RapierOptions,
) -> Option<SharedShape> {
    let params = VHACDParameters {
        resolution: options.decomposition_resolution.clamp(8, 128),
        max_convex_hulls: options.decomposition_max_parts.max(1),
        ..VHACDParameters::default()
    };
    let decomposition = VHACD::decompose(&params, points, indices, true);
    let parts: Vec<_> = decomposition
        .compute_exact_convex_hulls(points, indices)
        .into_iter()
        .filter_map(|(vertices, triangles)| SharedShape::convex_mesh(vertices, &triangles))
        .map(|part| (RapierPose::IDENTITY, part))
        .collect();
    (parts.len() >= 2).then(|| SharedShape::compound(parts))
}

/// The axis-aligned box around `points`, each half-extent at least 1 mm.
fn bounding_box(points: &[Vector]) -> SharedShape {
    let (lo, hi) = points.iter().fold((points[0], points[0]), |(lo, hi), p| {
        (lo.min(*p), hi.max(*p))
    });
    let half = ((hi - lo) * 0.5).max(Vector::splat(1e-3));
    let centre = (lo + hi) * 0.5;
    SharedShape::compound(vec![(
        RapierPose::from_translation(centre),
        SharedShape::cuboid(half.x, half.y, half.z),
    )])
}

/// Radius of the sphere about the body origin that holds every point.
pub(crate) fn bounding_radius(mesh: &Mesh, offset: DVec3) -> f64 {
    mesh.positions
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| p.distance(offset))
        .fold(0.0, f64::max)
}
