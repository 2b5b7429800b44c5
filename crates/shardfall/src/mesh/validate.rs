//! Structural validation of a [`Mesh`] and the two clean-ups that are always safe:
//! dropping triangles without area that cannot matter to closedness, and dropping unused
//! vertices.
//!
//! Validation is about the buffers (lengths, index ranges, finite numbers), not about
//! topology: whether the surface is closed is [`Topology`](super::Topology)'s question.

use super::Mesh;

/// Why a mesh's buffers cannot be used. Returned by [`Mesh::validate`] and by every loader.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The mesh has no triangles or no vertices. Nothing can be fractured; check that the
    /// right file, node or primitive was loaded.
    #[error("mesh is empty (no triangles or no vertices)")]
    Empty,
    /// A vertex position is NaN or infinite. Fix the exporter or the transform that
    /// produced it; no geometric predicate is meaningful on such a point.
    #[error("vertex {vertex} has a non-finite position")]
    NonFinite {
        /// Index of the first offending vertex.
        vertex: usize,
    },
    /// A normal or texture coordinate is NaN or infinite. Drop the attribute
    /// (`mesh.normals = None`) or recompute it.
    #[error("vertex {vertex} has a non-finite {attribute}")]
    NonFiniteAttribute {
        /// `"normal"` or `"uv"`.
        attribute: &'static str,
        /// Index of the first offending vertex.
        vertex: usize,
    },
    /// A triangle refers to a vertex that does not exist. The index buffer does not belong
    /// to this vertex buffer (or was truncated); reload or rebuild the mesh.
    #[error("triangle {triangle} uses vertex {index}, but the mesh has {vertex_count} vertices")]
    IndexOutOfRange {
        /// Index of the first offending triangle.
        triangle: usize,
        /// The out-of-range vertex index.
        index: u32,
        /// Number of vertices in the mesh.
        vertex_count: usize,
    },
    /// An attribute buffer has the wrong length: `normals`/`uvs` must match `positions`,
    /// `surfaces` must match `indices`. Resize or drop the attribute.
    #[error("{attribute} has {found} entries, expected {expected}")]
    AttributeLength {
        /// `"normals"`, `"uvs"` or `"surfaces"`.
        attribute: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        found: usize,
    },
    /// Every triangle has zero area (repeated indices, coincident or collinear corners),
    /// so the mesh has no surface at all. Check the units and the index buffer.
    #[error("every triangle is degenerate; no surface is left")]
    NoTrianglesLeft,
}

/// What [`Mesh::validate`] counted on a mesh whose buffers are usable.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ValidationReport {
    /// Number of triangles.
    pub triangles: usize,
    /// Number of vertices.
    pub vertices: usize,
    /// Triangles with three distinct indices whose cross product is exactly zero in `f64`
    /// (coincident or collinear corners). Kept: a collinear sliver can still close a crack.
    pub zero_area_triangles: usize,
    /// Triangles that use the same vertex index twice.
    pub repeated_index_triangles: usize,
}

impl ValidationReport {
    /// True when no triangle is degenerate.
    #[must_use]
    pub fn is_clean(&self) -> bool {
        self.zero_area_triangles == 0 && self.repeated_index_triangles == 0
    }
}

fn has_repeated_index([a, b, c]: [u32; 3]) -> bool {
    a == b || b == c || a == c
}

impl Mesh {
    /// Checks the buffers: lengths, index ranges and finite values, then counts degenerate
    /// triangles. Linear time, never panics.
    ///
    /// # Errors
    /// The first problem found, as a [`MeshError`]; checks run in the order empty,
    /// attribute lengths, index ranges, positions, normals, UVs, all-degenerate.
    pub fn validate(&self) -> Result<ValidationReport, MeshError> {
        let n = self.positions.len();
        if n == 0 || self.indices.is_empty() {
            return Err(MeshError::Empty);
        }
        let check_len = |attribute, expected, found| {
            if expected == found {
                Ok(())
            } else {
                Err(MeshError::AttributeLength {
                    attribute,
                    expected,
                    found,
                })
            }
        };
        if let Some(normals) = &self.normals {
            check_len("normals", n, normals.len())?;
        }
        if let Some(uvs) = &self.uvs {
            check_len("uvs", n, uvs.len())?;
        }
        check_len("surfaces", self.indices.len(), self.surfaces.len())?;
        for (triangle, tri) in self.indices.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(MeshError::IndexOutOfRange {
                    triangle,
                    index,
                    vertex_count: n,
                });
            }
        }
        if let Some(vertex) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(MeshError::NonFinite { vertex });
        }
        if let Some(vertex) = self.normals.iter().flatten().position(|v| !v.is_finite()) {
            return Err(MeshError::NonFiniteAttribute {
                attribute: "normal",
                vertex,
            });
        }
        if let Some(vertex) = self.uvs.iter().flatten().position(|v| !v.is_finite()) {
            return Err(MeshError::NonFiniteAttribute {
                attribute: "uv",
                vertex,
            });
        }

        let mut report = ValidationReport {
            triangles: self.indices.len(),
            vertices: n,
            ..Default::default()
        };
        for &tri in &self.indices {
            if has_repeated_index(tri) {
                report.repeated_index_triangles += 1;
            } else {
                let [a, b, c] = tri.map(|i| self.positions[i as usize]);
                if (b - a).cross(c - a) == glam::DVec3::ZERO {
                    report.zero_area_triangles += 1;
                }
            }
        }
        if report.zero_area_triangles + report.repeated_index_triangles == report.triangles {
            return Err(MeshError::NoTrianglesLeft);
        }
        Ok(report)
    }

    /// Removes the triangles that are degenerate in a way that cannot matter: a repeated
    /// vertex index or two corners at the same position (which also makes the cross
    /// product exactly zero). Returns how many were removed; `surfaces` stays aligned.
    ///
    /// Triangles with three distinct but collinear corners are kept: such a sliver is
    /// still part of the surface's edge structure (it can be what closes a T-junction),
    /// so dropping it could open the mesh. Triangles with out-of-range indices are kept
    /// too; [`Mesh::validate`] reports them.
    pub fn drop_degenerate(&mut self) -> usize {
        let positions = &self.positions;
        let keep: Vec<bool> = self
            .indices
            .iter()
            .map(|&tri| {
                if has_repeated_index(tri) {
                    return false;
                }
                match tri.map(|i| positions.get(i as usize)) {
                    [Some(a), Some(b), Some(c)] => a != b && b != c && a != c,
                    _ => true,
                }
            })
            .collect();
        let removed = keep.iter().filter(|k| !**k).count();
        if removed == 0 {
            return 0;
        }
        let mut t = 0;
        self.indices.retain(|_| {
            t += 1;
            keep[t - 1]
        });
        let mut t = 0;
        self.surfaces.retain(|_| {
            t += 1;
            keep.get(t - 1).copied().unwrap_or(true)
        });
        removed
    }

    /// Removes vertices no triangle uses, renumbering the indices (vertex order is kept).
    /// Returns the number of vertices removed.
    ///
    /// Does nothing (and returns 0) when an index is out of range, since such a mesh has
    /// no consistent numbering to compact; [`Mesh::validate`] reports it.
    pub fn compact(&mut self) -> usize {
        let n = self.positions.len();
        let mut used = vec![false; n];
        for tri in &self.indices {
            for &i in tri {
                match used.get_mut(i as usize) {
                    Some(u) => *u = true,
                    None => return 0,
                }
            }
        }
        let mut remap = vec![u32::MAX; n];
        let mut next = 0u32;
        for (i, &u) in used.iter().enumerate() {
            if u {
                remap[i] = next;
                next += 1;
            }
        }
        let removed = n - next as usize;
        if removed == 0 {
            return 0;
        }
        fn keep_used<T: Copy>(v: &mut Vec<T>, used: &[bool]) {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                used.get(i - 1).copied().unwrap_or(false)
            });
        }
        keep_used(&mut self.positions, &used);
        if let Some(normals) = &mut self.normals {
            keep_used(normals, &used);
        }
        if let Some(uvs) = &mut self.uvs {
            keep_used(uvs, &used);
        }
        for tri in &mut self.indices {
            *tri = tri.map(|i| remap[i as usize]);
        }
        removed
    }
}
