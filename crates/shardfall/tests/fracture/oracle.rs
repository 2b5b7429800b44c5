//! Exactness: the volume (and centroid) of each cell's fragments equals that of
//! `mesh ∩ cell` computed independently, here in `f64` with a half-space polytope clipper.
//!
//! The meshes are convex, so `mesh ∩ cell` is the intersection of the half-spaces of the
//! mesh's triangles and of the cell's planes. They are built in the pattern frame with
//! vertices on the cutter's grid and placed into the world by the placement, so the
//! cutter's snapping moves nothing and the comparison can be tight (1e-9 relative): any
//! lost or doubled piece, or a cut in the wrong place, shows at once. Convexity of the
//! snapped meshes is checked exactly (integer orientation tests) before use.

use super::support::{cases, check_set, fracture, grid_planes, rotation_from, GridPlane, GRID};
use glam::{DQuat, DVec3};
use proptest::prelude::*;
use shardfall::mesh::Mesh;
use shardfall::prelude::*;

/// A convex polytope as outward-oriented polygon faces.
#[derive(Clone)]
struct Polytope {
    faces: Vec<Vec<DVec3>>,
}

impl Polytope {
    fn cube(lo: DVec3, hi: DVec3) -> Self {
        let c = |i: usize| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        let quads = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        Polytope {
            faces: quads
                .iter()
                .map(|q| q.iter().map(|&i| c(i)).collect())
                .collect(),
        }
    }

    /// Keeps the part with `n · x ≤ c` (`n` a unit vector). Points within `EPS` of the
    /// plane count as on it, so a plane through an existing face (the second triangle of
    /// a flat quad) changes nothing instead of doubling the face.
    fn clip(&mut self, n: DVec3, c: f64) {
        const EPS: f64 = 1e-13;
        let side = |p: DVec3| {
            let d = n.dot(p) - c;
            if d.abs() <= EPS {
                0.0
            } else {
                d
            }
        };
        if !self.faces.iter().flatten().any(|&p| side(p) > 0.0) {
            return;
        }
        let mut on_plane: Vec<DVec3> = Vec::new();
        let mut faces = Vec::with_capacity(self.faces.len() + 1);
        for face in &self.faces {
            let mut out = Vec::with_capacity(face.len() + 2);
            for k in 0..face.len() {
                let (p, q) = (face[k], face[(k + 1) % face.len()]);
                let (dp, dq) = (side(p), side(q));
                if dp <= 0.0 {
                    out.push(p);
                }
                if dp == 0.0 {
                    on_plane.push(p);
                }
                if (dp < 0.0 && dq > 0.0) || (dp > 0.0 && dq < 0.0) {
                    let x = p + (q - p) * (dp / (dp - dq));
                    out.push(x);
                    on_plane.push(x);
                }
            }
            if out.len() >= 3 {
                faces.push(out);
            }
        }
        if on_plane.len() >= 3 {
            // The new face: the points on the plane around their centroid, counter-clockwise
            // seen from outside (along +n).
            let centre = on_plane.iter().copied().sum::<DVec3>() / on_plane.len() as f64;
            let u = n.any_orthonormal_vector();
            let v = n.cross(u);
            on_plane.sort_by(|a, b| {
                let (da, db) = (*a - centre, *b - centre);
                da.dot(v)
                    .atan2(da.dot(u))
                    .total_cmp(&db.dot(v).atan2(db.dot(u)))
            });
            faces.push(on_plane);
        }
        self.faces = faces;
    }

    /// Volume and centroid (divergence theorem over the face fans, about `origin`).
    fn volume_centroid(&self, origin: DVec3) -> (f64, DVec3) {
        let (mut v, mut m) = (0.0, DVec3::ZERO);
        for f in &self.faces {
            let a = f[0] - origin;
            for k in 1..f.len() - 1 {
                let (b, c) = (f[k] - origin, f[k + 1] - origin);
                let d = a.dot(b.cross(c));
                v += d;
                m += d * (a + b + c);
            }
        }
        if v == 0.0 {
            return (0.0, origin);
        }
        (v / 6.0, origin + m / (4.0 * v))
    }
}

/// A convex mesh in the pattern frame with vertices on the grid (integer grid units).
#[derive(Clone, Debug)]
struct GridMesh {
    points: Vec<[i64; 3]>,
    triangles: Vec<[u32; 3]>,
}

fn orient(a: [i64; 3], b: [i64; 3], c: [i64; 3], d: [i64; 3]) -> i128 {
    let s = |p: [i64; 3], q: [i64; 3]| [0, 1, 2].map(|k| i128::from(p[k] - q[k]));
    let (u, v, w) = (s(b, a), s(c, a), s(d, a));
    let cross = [
        v[1] * w[2] - v[2] * w[1],
        v[2] * w[0] - v[0] * w[2],
        v[0] * w[1] - v[1] * w[0],
    ];
    u[0] * cross[0] + u[1] * cross[1] + u[2] * cross[2]
}

impl GridMesh {
    fn snapped(points: &[DVec3], triangles: Vec<[u32; 3]>) -> Self {
        let points = points
            .iter()
            .map(|p| (*p * GRID).round().to_array().map(|x| x as i64))
            .collect();
        GridMesh { points, triangles }
    }

    /// Exact: every vertex on the inner side of (or on) every triangle's plane, and at least
    /// one strictly (no flat triangle pair folding outward).
    fn is_convex(&self) -> bool {
        self.triangles.iter().all(|t| {
            let [a, b, c] = t.map(|i| self.points[i as usize]);
            self.points.iter().all(|&d| orient(a, b, c, d) <= 0)
        })
    }

    fn pattern_points(&self) -> Vec<DVec3> {
        self.points
            .iter()
            .map(|g| DVec3::new(g[0] as f64, g[1] as f64, g[2] as f64) / GRID)
            .collect()
    }

    fn to_world(&self, placement: &Placement) -> Mesh {
        let positions = self
            .pattern_points()
            .into_iter()
            .map(|p| placement.to_world(p))
            .collect();
        Mesh::new(positions, self.triangles.clone())
    }

    /// The mesh as the intersection of its triangles' half-spaces (pattern frame).
    fn hull(&self) -> Polytope {
        let pts = self.pattern_points();
        let lo = pts.iter().copied().fold(DVec3::INFINITY, DVec3::min);
        let hi = pts.iter().copied().fold(DVec3::NEG_INFINITY, DVec3::max);
        let pad = (hi - lo).max_element() * 0.01;
        let mut poly = Polytope::cube(lo - pad, hi + pad);
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            let n = (b - a).cross(c - a).normalize();
            poly.clip(n, n.dot(a));
        }
        poly
    }
}

/// The shapes of the oracle, in the pattern frame (blast radius 1).
#[derive(Clone, Debug)]
enum Shape {
    /// An icosphere of the given level, centre and radius.
    Ico(u32, DVec3, f64),
    /// A box: centre, half extents, and a rotation given by an integer quaternion (so
    /// that its corners are exactly on the grid and its faces exactly planar; a rotation
    /// in general position would fold each face by a grid unit, and clipping by two
    /// nearly coplanar planes is ill-conditioned in `f64`).
    Box(DVec3, DVec3, [i64; 4]),
    /// A tetrahedron.
    Tet([DVec3; 4]),
}

fn build(shape: &Shape) -> GridMesh {
    match shape {
        Shape::Ico(level, c, r) => {
            let m = shardfall::mesh::primitives::icosphere(*level, *r);
            let pts: Vec<DVec3> = m.positions.iter().map(|p| *p + *c).collect();
            GridMesh::snapped(&pts, m.indices)
        }
        Shape::Box(c, half, q) => {
            // R = M / N for the integer quaternion q (N = |q|²), half extents multiples of N
            // grid units: the corners are integers, the faces exactly planar.
            let [w, x, y, z] = *q;
            let n = w * w + x * x + y * y + z * z;
            let m = [
                [
                    w * w + x * x - y * y - z * z,
                    2 * (x * y - w * z),
                    2 * (x * z + w * y),
                ],
                [
                    2 * (x * y + w * z),
                    w * w - x * x + y * y - z * z,
                    2 * (y * z - w * x),
                ],
                [
                    2 * (x * z - w * y),
                    2 * (y * z + w * x),
                    w * w - x * x - y * y + z * z,
                ],
            ];
            let k = half
                .to_array()
                .map(|h| ((h * GRID) / n as f64).round().max(1.0) as i64);
            let centre = (*c * GRID).round().to_array().map(|v| v as i64);
            let points = (0..8)
                .map(|i| {
                    let s = [i & 1, i & 2, i & 4].map(|b| if b == 0 { -1 } else { 1 });
                    let h = [0, 1, 2].map(|a| s[a] * k[a]);
                    [0, 1, 2].map(|r| centre[r] + (0..3).map(|a| m[r][a] * h[a]).sum::<i64>())
                })
                .collect();
            let mut triangles = Vec::new();
            for [a, b, c, d] in [
                [0u32, 4, 6, 2],
                [1, 3, 7, 5],
                [0, 1, 5, 4],
                [2, 6, 7, 3],
                [0, 2, 3, 1],
                [4, 5, 7, 6],
            ] {
                triangles.extend([[a, b, c], [a, c, d]]);
            }
            GridMesh { points, triangles }
        }
        Shape::Tet(p) => {
            let mut g = GridMesh::snapped(p, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]);
            if orient(g.points[0], g.points[1], g.points[2], g.points[3]) < 0 {
                g.triangles.iter_mut().for_each(|t| t.swap(1, 2));
            }
            g
        }
    }
}

/// Compares every cell's fragments with the oracle. Returns the worst relative error.
fn compare(shape: &Shape, pattern: &Pattern, placement: &Placement) -> Result<f64, String> {
    let grid = build(shape);
    if !grid.is_convex() {
        return Err(format!("precondition: {shape:?} is not convex on the grid"));
    }
    let mesh = grid.to_world(placement);
    let set = fracture("oracle", &mesh, pattern, placement)?;
    check_set(&mesh, pattern, placement, &set)?;
    let hull = grid.hull();
    let s3 = placement.scale.powi(3);
    let (total, _) = hull.volume_centroid(grid.pattern_points()[0]);
    let mut worst: f64 = 0.0;
    for cell in 0..pattern.len() {
        let mut poly = hull.clone();
        for GridPlane { unit, point } in grid_planes(pattern, cell) {
            // Grid units to pattern units: the plane keeps its normal, the point scales.
            poly.clip(unit, unit.dot(point / GRID));
        }
        let (want, centroid) = if poly.faces.is_empty() {
            (0.0, DVec3::ZERO)
        } else {
            poly.volume_centroid(poly.faces[0][0])
        };
        let frags: Vec<&Fragment> = set
            .fragments
            .iter()
            .filter(|f| f.cell as usize == cell)
            .collect();
        let got: f64 = frags.iter().map(|f| f.mass.volume).sum::<f64>() / s3;
        let err = (got - want).abs();
        if err > 1e-9 * want + 1e-13 * total {
            return Err(format!(
                "cell {cell}: fragments hold {got:e} (pattern units), the oracle {want:e} \
                 ({} fragments)",
                frags.len()
            ));
        }
        if want > 1e-9 * total {
            worst = worst.max(err / want);
            // A convex mesh in a convex cell gives one piece, centred where the oracle says.
            if frags.len() != 1 {
                return Err(format!(
                    "cell {cell}: {} fragments of a convex piece",
                    frags.len()
                ));
            }
            let c = placement.to_pattern(frags[0].mass.centroid);
            if (c - centroid).length() > 1e-9 {
                return Err(format!(
                    "cell {cell}: centroid {c} but the oracle says {centroid}"
                ));
            }
        }
    }
    Ok(worst)
}

fn placement(u: [f64; 3], scale: f64, translation: DVec3) -> Placement {
    Placement {
        scale,
        rotation: rotation_from(u),
        translation,
    }
}

#[test]
fn oracle_fixed_cases() {
    let cases = [
        (Shape::Ico(2, DVec3::new(0.1, -0.2, 0.05), 0.9), 64, 1),
        (Shape::Ico(1, DVec3::ZERO, 1.5), 32, 2),
        (
            Shape::Box(
                DVec3::new(0.0, 0.1, 0.0),
                DVec3::new(0.7, 0.4, 0.9),
                [1, 2, 2, 0],
            ),
            64,
            3,
        ),
        (
            Shape::Box(DVec3::ZERO, DVec3::splat(0.5), [1, 0, 0, 0]),
            16,
            4,
        ),
        (
            Shape::Tet([
                DVec3::new(-0.8, -0.5, -0.4),
                DVec3::new(0.9, -0.3, -0.2),
                DVec3::new(0.1, 0.9, -0.3),
                DVec3::new(0.0, 0.1, 0.8),
            ]),
            48,
            5,
        ),
    ];
    for (shape, cells, seed) in cases {
        let pattern = Pattern::concrete(cells, seed, SitePacking::Uniform).unwrap();
        let p = placement([0.2, 0.7, 0.4], 1.7, DVec3::new(3.0, -1.0, 2.0));
        let worst = compare(&shape, &pattern, &p).unwrap_or_else(|e| panic!("{shape:?}: {e}"));
        eprintln!("{shape:?}: worst relative volume error {worst:.1e}");
    }
}

fn arb_shape() -> impl Strategy<Value = Shape> {
    let vec3 = |r: f64| (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| DVec3::new(x, y, z));
    prop_oneof![
        (0u32..=2, vec3(1.0), 0.1f64..2.5).prop_map(|(l, c, r)| Shape::Ico(l, c, r)),
        (
            vec3(1.0),
            (0.05f64..1.5, 0.05f64..1.5, 0.05f64..1.5),
            [-3i64..=3, -3i64..=3, -3i64..=3, -3i64..=3]
        )
            .prop_filter("a quaternion", |(_, _, q)| q.iter().any(|&x| x != 0))
            .prop_map(|(c, (x, y, z), q)| Shape::Box(c, DVec3::new(x, y, z), q)),
        [vec3(1.5), vec3(1.5), vec3(1.5), vec3(1.5)]
            .prop_filter("a tetrahedron with volume", |p| {
                (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]).abs() > 0.05
            })
            .prop_map(Shape::Tet),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(32), failure_persistence: None, ..ProptestConfig::default() })]

    /// Random convex shapes, patterns and placements: each cell's fragments have the
    /// volume and centroid of the exact intersection.
    #[test]
    fn oracle_random(
        shape in arb_shape(),
        cells in 1usize..64,
        seed in any::<u64>(),
        strength in prop_oneof![Just(0.0), 0.0f64..3.0],
        u in [0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0],
        scale in 0.05f64..20.0,
        t in (-50.0f64..50.0, -50.0f64..50.0, -50.0f64..50.0),
    ) {
        let pattern = Pattern::concrete(cells, seed, SitePacking::Centered { strength }).unwrap();
        let p = placement(u, scale, DVec3::new(t.0, t.1, t.2));
        compare(&shape, &pattern, &p).map_err(TestCaseError::fail)?;
    }
}

/// The same with the identity placement, where the grid is the world's own dyadic grid.
#[test]
fn oracle_identity_placement() {
    let pattern = Pattern::concrete(40, 99, SitePacking::Uniform).unwrap();
    let shape = Shape::Box(
        DVec3::new(0.25, 0.0, -0.125),
        DVec3::new(0.75, 0.5, 0.625),
        [1, 0, 0, 0],
    );
    compare(&shape, &pattern, &Placement::IDENTITY).unwrap();
    let turned = Placement {
        rotation: DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2),
        ..Placement::IDENTITY
    };
    compare(&shape, &pattern, &turned).unwrap();
}
