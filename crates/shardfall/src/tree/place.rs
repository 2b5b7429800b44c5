//! Placing a split (stored in its source frame) in the world of one instance.

use glam::{DAffine3, DMat3, DVec3};

use super::{LeafCluster, TreeSplit, WoodPart};
use crate::mesh::Mesh;

/// `mesh` under `to_world`: positions transformed, normals by the inverse transpose
/// (renormalised), and the winding reversed when `to_world` mirrors (negative
/// determinant), so outward faces stay outward. UVs, surfaces and materials are kept.
pub(crate) fn transform_mesh(mesh: &Mesh, to_world: DAffine3) -> Mesh {
    let linear = to_world.matrix3;
    let normal_matrix: DMat3 = if linear.determinant() != 0.0 {
        linear.inverse().transpose()
    } else {
        linear
    };
    let mirrored = linear.determinant() < 0.0;
    Mesh {
        positions: mesh
            .positions
            .iter()
            .map(|&p| to_world.transform_point3(p))
            .collect(),
        normals: mesh.normals.as_ref().map(|ns| {
            ns.iter()
                .map(|n| {
                    let t = normal_matrix * n.as_dvec3();
                    t.normalize_or(n.as_dvec3()).as_vec3()
                })
                .collect()
        }),
        uvs: mesh.uvs.clone(),
        indices: if mirrored {
            mesh.indices.iter().map(|&[a, b, c]| [a, c, b]).collect()
        } else {
            mesh.indices.clone()
        },
        surfaces: mesh.surfaces.clone(),
        materials: mesh.materials.clone(),
    }
}

/// A direction under `to_world` (its linear part), renormalised.
pub(crate) fn transform_axis(axis: DVec3, to_world: DAffine3) -> DVec3 {
    to_world.transform_vector3(axis).normalize_or(axis)
}

impl WoodPart {
    /// The part's mesh placed by `to_world` (a [`TreeLookup::to_world`](super::TreeLookup)).
    #[must_use]
    pub fn mesh_in_world(&self, to_world: DAffine3) -> Mesh {
        transform_mesh(&self.mesh, to_world)
    }

    /// The grain axis placed by `to_world` (unit length).
    #[must_use]
    pub fn axis_in_world(&self, to_world: DAffine3) -> DVec3 {
        transform_axis(self.axis, to_world)
    }
}

impl LeafCluster {
    /// The cluster's mesh placed by `to_world` (a [`TreeLookup::to_world`](super::TreeLookup)).
    #[must_use]
    pub fn mesh_in_world(&self, to_world: DAffine3) -> Mesh {
        transform_mesh(&self.mesh, to_world)
    }
}

impl TreeSplit {
    /// The whole split placed by `to_world`: every mesh transformed (see
    /// [`WoodPart::mesh_in_world`]), every axis turned. Linear in the split's size; a
    /// blast that touches a few parts can place just those instead.
    #[must_use]
    pub fn placed(&self, to_world: DAffine3) -> TreeSplit {
        TreeSplit {
            lod: self.lod,
            wood: self
                .wood
                .iter()
                .map(|w| WoodPart {
                    mesh: w.mesh_in_world(to_world),
                    axis: w.axis_in_world(to_world),
                    name: w.name.clone(),
                    part: w.part,
                })
                .collect(),
            leaves: self
                .leaves
                .iter()
                .map(|l| LeafCluster {
                    mesh: l.mesh_in_world(to_world),
                    triangles: l.triangles,
                    components: l.components,
                })
                .collect(),
            wood_triangles: self.wood_triangles,
            leaf_triangles: self.leaf_triangles,
            classified: self.classified,
        }
    }
}
