//! A closed surface around the region where a scalar field exceeds a level, by marching
//! tetrahedra on a regular grid.
//!
//! This is the last resort for input whose surface cannot be repaired into a closed one:
//! the field is the generalized winding number of the broken surface, the level ½, and the
//! result is a closed, consistently oriented 2-manifold that approximates the solid the
//! winding number defines (to within a grid cell).
//!
//! Each grid cube is split into the six tetrahedra around its main diagonal (the Kuhn
//! triangulation, which is the same in every cube, so neighbouring cubes split their
//! shared faces the same way). A grid point is inside when its value is strictly above
//! the level; the surface is the zero set of the piecewise-linear interpolant, which for
//! a binary inside/outside labelling is always a closed manifold: every triangle edge lies
//! on a tetrahedron face and is shared by exactly the two tetrahedra on either side.
//! Vertices on a grid edge are created once and shared, and kept a fiftieth of a step
//! away from grid points, so the output is closed when welded by position as well as by
//! index.

use super::Mesh;
use glam::DVec3;
use std::collections::HashMap;

/// Surface vertices stay this fraction of a grid step away from grid points, so that
/// vertices on different edges around one grid point are never closer than about a
/// thirtieth of a step (a cutter welding positions on its own grid would merge them).
const CLAMP: f64 = 0.02;

/// The grid and the field values of an [`extract`] call, kept for reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Grid points along x, y, z.
    pub dims: [usize; 3],
    /// Position of grid point (0, 0, 0).
    pub origin: DVec3,
    /// Spacing of the grid.
    pub step: f64,
}

impl Grid {
    /// A grid over `[lo, hi]` with `resolution` cells along its longest side and one empty
    /// cell of padding on every side (so the surface is closed even where the solid
    /// touches the box).
    #[must_use]
    pub fn around(lo: DVec3, hi: DVec3, resolution: usize) -> Grid {
        let resolution = resolution.max(2);
        let size = (hi - lo).max_element().max(f64::MIN_POSITIVE);
        let step = size / resolution as f64;
        let cells = ((hi - lo) / step).ceil();
        let dims = [
            cells.x as usize + 3,
            cells.y as usize + 3,
            cells.z as usize + 3,
        ];
        Grid {
            dims,
            origin: lo - DVec3::splat(step),
            step,
        }
    }

    /// Number of grid points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// True when the grid has no points.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The position of grid point `(i, j, k)`.
    #[must_use]
    pub fn point(&self, i: usize, j: usize, k: usize) -> DVec3 {
        self.origin + DVec3::new(i as f64, j as f64, k as f64) * self.step
    }

    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.dims[1] + j) * self.dims[0] + i
    }
}

/// The six tetrahedra of a cube around the diagonal from corner 0 to corner 7, as cube
/// corner numbers (`bit 0 = x, bit 1 = y, bit 2 = z`), each positively oriented.
const TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 3, 2, 7],
    [0, 2, 6, 7],
    [0, 6, 4, 7],
    [0, 4, 5, 7],
    [0, 5, 1, 7],
];

/// Extracts the surface `{value > level}` of `values` sampled on `grid` (x fastest, then
/// y, then z). Points on the outermost layer of the grid must be outside for the result to
/// be closed (they are when the grid comes from [`Grid::around`] and the solid lies in the
/// box); inside points there are treated as outside.
///
/// The result is oriented with normals pointing out of the region.
#[must_use]
pub fn extract(grid: &Grid, values: &[f64], level: f64) -> Mesh {
    assert_eq!(values.len(), grid.len(), "one value per grid point");
    let [nx, ny, nz] = grid.dims;
    let inside = |i: usize, j: usize, k: usize| {
        i > 0
            && j > 0
            && k > 0
            && i + 1 < nx
            && j + 1 < ny
            && k + 1 < nz
            && values[grid.index(i, j, k)] > level
    };
    let mut positions: Vec<DVec3> = Vec::new();
    let mut indices: Vec<[u32; 3]> = Vec::new();
    // Vertex on the grid edge between two points (by linear index, lower first).
    let mut edge_vertex: HashMap<(usize, usize), u32> = HashMap::new();
    for k in 0..nz.saturating_sub(1) {
        for j in 0..ny.saturating_sub(1) {
            for i in 0..nx.saturating_sub(1) {
                let corner = |c: usize| (i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                let mut mask = 0u8;
                for c in 0..8 {
                    let (a, b, d) = corner(c);
                    if inside(a, b, d) {
                        mask |= 1 << c;
                    }
                }
                if mask == 0 || mask == 0xff {
                    continue;
                }
                for tet in TETS {
                    let ins = tet.map(|c| mask & (1 << c) != 0);
                    let count = ins.iter().filter(|&&x| x).count();
                    if count == 0 || count == 4 {
                        continue;
                    }
                    let mut vertex = |a: usize, b: usize| -> u32 {
                        let (pa, pb) = (corner(tet[a]), corner(tet[b]));
                        let (ia, ib) = (grid.index(pa.0, pa.1, pa.2), grid.index(pb.0, pb.1, pb.2));
                        let key = (ia.min(ib), ia.max(ib));
                        *edge_vertex.entry(key).or_insert_with(|| {
                            let (va, vb) = (values[ia], values[ib]);
                            let t = if va == vb {
                                0.5
                            } else {
                                ((level - va) / (vb - va)).clamp(CLAMP, 1.0 - CLAMP)
                            };
                            let t = if t.is_finite() { t } else { 0.5 };
                            let (xa, xb) =
                                (grid.point(pa.0, pa.1, pa.2), grid.point(pb.0, pb.1, pb.2));
                            positions.push(xa + (xb - xa) * t);
                            (positions.len() - 1) as u32
                        })
                    };
                    emit(tet_triangles(ins), &mut vertex, &mut indices);
                }
            }
        }
    }
    Mesh::new(positions, indices)
}

/// The triangles of one tetrahedron (local corners 0..4) for an inside pattern, each
/// corner given as the tetrahedron edge that carries it, oriented so the normal points
/// from the inside corners towards the outside ones.
fn tet_triangles(ins: [bool; 4]) -> Vec<[(usize, usize); 3]> {
    let inside: Vec<usize> = (0..4).filter(|&c| ins[c]).collect();
    let outside: Vec<usize> = (0..4).filter(|&c| !ins[c]).collect();
    let tris = match (inside.len(), outside.len()) {
        (1, 3) => {
            let a = inside[0];
            vec![[(a, outside[0]), (a, outside[1]), (a, outside[2])]]
        }
        (3, 1) => {
            let a = outside[0];
            vec![[(inside[0], a), (inside[1], a), (inside[2], a)]]
        }
        (2, 2) => {
            let [a, b] = [inside[0], inside[1]];
            let [c, d] = [outside[0], outside[1]];
            // The quad (a,c) (a,d) (b,d) (b,c), split along (a,d)-(b,c).
            vec![[(a, c), (a, d), (b, c)], [(a, d), (b, d), (b, c)]]
        }
        _ => Vec::new(),
    };
    let (ci, co) = (centre(&inside), centre(&outside));
    tris.into_iter().map(|t| orient(t, ci, co)).collect()
}

/// Tetrahedron corner positions in a reference frame, for orientation decisions only.
/// Every tetrahedron of [`TETS`] is the image of this one under an affine map of positive
/// determinant, which keeps the sign of `normal · (outside − inside)`.
const REF: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

fn mid(e: (usize, usize)) -> DVec3 {
    (DVec3::from_array(REF[e.0]) + DVec3::from_array(REF[e.1])) * 0.5
}

fn centre(cs: &[usize]) -> DVec3 {
    cs.iter().map(|&c| DVec3::from_array(REF[c])).sum::<DVec3>() / cs.len().max(1) as f64
}

/// `tri` oriented so its normal points from `inside` to `outside` (reference frame).
fn orient(tri: [(usize, usize); 3], inside: DVec3, outside: DVec3) -> [(usize, usize); 3] {
    let n = (mid(tri[1]) - mid(tri[0])).cross(mid(tri[2]) - mid(tri[0]));
    if n.dot(outside - inside) >= 0.0 {
        tri
    } else {
        [tri[0], tri[2], tri[1]]
    }
}

fn emit(
    tris: Vec<[(usize, usize); 3]>,
    vertex: &mut impl FnMut(usize, usize) -> u32,
    out: &mut Vec<[u32; 3]>,
) {
    for t in tris {
        let v = t.map(|(a, b)| vertex(a, b));
        if v[0] != v[1] && v[1] != v[2] && v[0] != v[2] {
            out.push(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_field(grid: &Grid, r: f64) -> Vec<f64> {
        let mut v = Vec::with_capacity(grid.len());
        for k in 0..grid.dims[2] {
            for j in 0..grid.dims[1] {
                for i in 0..grid.dims[0] {
                    v.push(r - grid.point(i, j, k).length());
                }
            }
        }
        v
    }

    #[test]
    fn sphere_is_closed_outward_and_close_in_volume() {
        let grid = Grid::around(DVec3::splat(-1.0), DVec3::splat(1.0), 24);
        let values = sphere_field(&grid, 0.9);
        let mesh = extract(&grid, &values, 0.0);
        let topo = crate::mesh::Topology::new(&mesh);
        assert!(topo.is_closed(), "{:?}", topo.edge_report());
        let v = mesh.signed_volume();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.9f64.powi(3);
        assert!(v > 0.0, "outward");
        assert!(((v - exact) / exact).abs() < 0.02, "{v} vs {exact}");
    }

    #[test]
    fn region_touching_the_box_is_still_closed() {
        // A field inside everywhere: the padding layer closes it.
        let grid = Grid::around(DVec3::ZERO, DVec3::ONE, 4);
        let values = vec![1.0; grid.len()];
        let mesh = extract(&grid, &values, 0.5);
        assert!(crate::mesh::Topology::new(&mesh).is_closed());
        assert!(mesh.signed_volume() > 0.0);
    }
}
