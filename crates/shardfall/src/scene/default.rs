//! The demo's built-in scene, made in code: a terrain tile, four concrete buildings with
//! rooms and window recesses, and three trees with two levels of detail each.
//!
//! Y is up, units are metres, and everything random comes from
//! [`DefaultSceneOptions::seed`], so equal options give equal scenes.
//!
//! ```
//! use shardfall::scene::default::{default_blasts, default_scene, DefaultSceneOptions};
//!
//! let options = DefaultSceneOptions::default();
//! let scene = default_scene(&options);
//! assert!(scene.objects.iter().any(|o| o.name == "tower"));
//! assert_eq!(default_blasts(&options).len(), 5);
//! ```
//!
//! # What is in it
//!
//! - `ground`: a heightfield grid with a few seeded gaussian hills, exactly flat (height
//!   0) under and around every building and tree, triangles facing up, material `ground`.
//! - `house` (6 × 4 × 6 m, one storey), `block` (12 × 10 × 8 m, three storeys), `tower`
//!   (8 × 30 × 8 m, ten storeys), `hall` (24 × 6 × 10 m, one storey of three rooms):
//!   closed, outward 2-manifolds standing on y = 0. The rooms are cavities (inner boxes
//!   facing inward, disjoint from the walls' outer surface and from each other), so the
//!   solid is the walls, floors and ceilings. Windows are *recesses* 0.1 m deep in the
//!   outer walls (a hole into a room would join the outer surface and the cavity into one
//!   surface of higher genus); they carry material `window`, walls `wall`, the top `roof`.
//! - `oak_1`, `oak_2` (one source geometry, two places: the second split is a cache hit)
//!   and `pine_1`: `lod_tree` objects whose levels `LOD0` (12-sided trunk, branches, 40–80
//!   leaf cards) and `LOD1` (6-sided trunk, 10 cards) have parts `trunk` (material `bark`,
//!   closed) and `leaves` (material `leaf`, open two-triangle cards).

use std::collections::HashMap;

use glam::{DAffine3, DVec3};

use super::{Lod, Scene, SceneObject, ScenePart, SourceMesh, TerrainInfo, TerrainType};
use crate::blast::ScenarioBlast;
use crate::math::rng::Rng;
use crate::mesh::{Mesh, SurfaceId};
use crate::pattern::Material;

/// Options of [`default_scene`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct DefaultSceneOptions {
    /// Seed of the hills and of the trees' branches and leaves (default 7).
    pub seed: u64,
    /// Side of the square terrain tile, metres (default 120). Values below 100 m (or not
    /// finite) are raised to 100 m so every building and tree stands on the tile.
    pub terrain_size: f64,
    /// Spacing of the terrain grid, metres (default 4: coarse, so a crater's refinement
    /// shows). Clamped so the tile has between 4 and 1024 cells a side.
    pub terrain_spacing: f64,
}

impl Default for DefaultSceneOptions {
    fn default() -> Self {
        DefaultSceneOptions {
            seed: 7,
            terrain_size: 120.0,
            terrain_spacing: 4.0,
        }
    }
}

impl DefaultSceneOptions {
    /// With this seed.
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// With this terrain tile size and grid spacing, metres.
    #[must_use]
    pub fn with_terrain(mut self, size: f64, spacing: f64) -> Self {
        self.terrain_size = size;
        self.terrain_spacing = spacing;
        self
    }

    /// The tile side and the number of grid cells along it, after clamping.
    fn grid(&self) -> (f64, usize) {
        let size = if self.terrain_size.is_finite() {
            self.terrain_size.max(100.0)
        } else {
            100.0
        };
        let spacing = if self.terrain_spacing.is_finite() && self.terrain_spacing > 0.0 {
            self.terrain_spacing
        } else {
            4.0
        };
        let cells = (size / spacing).round().clamp(4.0, 1024.0) as usize;
        (size, cells)
    }
}

/// A building of the scene: footprint corner, size, storeys and rooms per storey.
struct BuildingSpec {
    name: &'static str,
    /// Minimum corner (x, z) of the footprint.
    at: (f64, f64),
    /// Width (x), height (y), depth (z).
    size: DVec3,
    storeys: usize,
    /// Rooms along x and along z.
    rooms: (usize, usize),
}

const BUILDINGS: [BuildingSpec; 4] = [
    BuildingSpec {
        name: "house",
        at: (-30.0, 10.0),
        size: DVec3::new(6.0, 4.0, 6.0),
        storeys: 1,
        rooms: (1, 1),
    },
    BuildingSpec {
        name: "block",
        at: (-8.0, 20.0),
        size: DVec3::new(12.0, 10.0, 8.0),
        storeys: 3,
        rooms: (3, 2),
    },
    BuildingSpec {
        name: "tower",
        at: (10.0, -4.0),
        size: DVec3::new(8.0, 30.0, 8.0),
        storeys: 10,
        rooms: (2, 2),
    },
    BuildingSpec {
        name: "hall",
        at: (-36.0, -30.0),
        size: DVec3::new(24.0, 6.0, 10.0),
        storeys: 1,
        rooms: (3, 1),
    },
];

/// Tree kinds.
#[derive(Clone, Copy, PartialEq, Eq)]
enum TreeKind {
    Oak,
    Pine,
}

/// The trees: name, kind, where the trunk's foot stands (x, z).
const TREES: [(&str, TreeKind, (f64, f64)); 3] = [
    ("oak_1", TreeKind::Oak, (-10.0, 0.0)),
    ("oak_2", TreeKind::Oak, (0.0, -8.0)),
    ("pine_1", TreeKind::Pine, (28.0, 20.0)),
];

/// Where the scripted crater goes: open ground, away from everything.
const CRATER_AT: (f64, f64) = (30.0, -30.0);

/// Thickness of outer walls, inner walls and slabs.
const WALL: f64 = 0.3;
/// Depth of a window recess (less than [`WALL`], so it never reaches a room).
const RECESS: f64 = 0.1;
/// Flat ground around every footprint (at least this; more on coarse grids).
const FLAT_MARGIN: f64 = 6.0;
/// Width of the ramp from flat ground to the hills.
const RAMP: f64 = 10.0;

/// The demo's scene: `ground`, `house`, `block`, `tower`, `hall`, `oak_1`, `oak_2`,
/// `pine_1`, in that order (see the [module docs](self)). Deterministic in `options`.
#[must_use]
pub fn default_scene(options: &DefaultSceneOptions) -> Scene {
    let terrain = Terrain::new(options);
    let mut objects = vec![SceneObject::new(
        "ground",
        terrain.mesh(),
        Some(TerrainInfo::new(TerrainType::Ground)),
    )];
    let concrete = TerrainInfo::new(TerrainType::Building)
        .with_material(Material::Concrete)
        .with_density(2400.0);
    for spec in &BUILDINGS {
        objects.push(SceneObject::new(
            spec.name,
            building_mesh(spec),
            Some(concrete),
        ));
    }
    for &(name, kind, (x, z)) in &TREES {
        objects.push(tree_object(name, kind, DVec3::new(x, 0.0, z), options.seed));
    }
    Scene { objects }
}

/// The demo's scripted blasts on [`default_scene`] with the same options, in time order:
///
/// 1. t = 0.5 s, a crater on open ground at (30, h, −30) (h the ground height there);
/// 2. t = 1.5 s, the tower blown through the middle (y = 15, radius 7): its top loses
///    support and falls;
/// 3. t = 3.0 s, `oak_1` splintered at the foot of its trunk;
/// 4. t = 4.5 s, a second blast at the tower's foot, on its rubble and standing base;
/// 5. t = 6.0 s, `oak_2` hit at its foot: the same kind as `oak_1`, a tree-cache hit.
#[must_use]
pub fn default_blasts(options: &DefaultSceneOptions) -> Vec<ScenarioBlast> {
    let terrain = Terrain::new(options);
    let (cx, cz) = CRATER_AT;
    let tower = &BUILDINGS[2];
    let tower_centre = (
        tower.at.0 + tower.size.x / 2.0,
        tower.at.1 + tower.size.z / 2.0,
    );
    let blast = |time: f64, at: [f64; 3], radius: f64, power: f64| ScenarioBlast {
        time,
        at,
        radius,
        power,
    };
    let (oak_1, oak_2) = (TREES[0].2, TREES[1].2);
    vec![
        blast(0.5, [cx, terrain.height(cx, cz), cz], 4.0, 1.0),
        blast(
            1.5,
            [tower_centre.0, tower.size.y / 2.0, tower_centre.1],
            7.0,
            4.0,
        ),
        blast(3.0, [oak_1.0, 0.8, oak_1.1], 1.5, 1.0),
        blast(
            4.5,
            [
                tower_centre.0,
                2.0,
                tower.at.1 + tower.size.z + 1.0, // in front of the tower's +z wall
            ],
            4.0,
            1.0,
        ),
        blast(6.0, [oak_2.0, 0.8, oak_2.1], 1.5, 1.0),
    ]
}

// ---------------------------------------------------------------------------------------
// Terrain

/// The seeded height function, flat near every footprint.
struct Terrain {
    size: f64,
    cells: usize,
    /// Gaussian bumps: centre x, centre z, amplitude, sigma.
    bumps: Vec<(f64, f64, f64, f64)>,
    /// Footprints (min x, min z, max x, max z) kept at height 0.
    flat: Vec<(f64, f64, f64, f64)>,
    margin: f64,
}

impl Terrain {
    fn new(options: &DefaultSceneOptions) -> Self {
        let (size, cells) = options.grid();
        let mut rng = Rng::new(options.seed ^ 0x5eed_7e44_a1e5_0001);
        let half = size / 2.0;
        let bumps = (0..5)
            .map(|_| {
                (
                    rng.range(-half, half),
                    rng.range(-half, half),
                    rng.range(1.5, 4.0),
                    rng.range(10.0, 22.0),
                )
            })
            .collect();
        let mut flat: Vec<_> = BUILDINGS
            .iter()
            .map(|b| (b.at.0, b.at.1, b.at.0 + b.size.x, b.at.1 + b.size.z))
            .collect();
        flat.extend(
            TREES
                .iter()
                .map(|&(_, _, (x, z))| (x - 1.0, z - 1.0, x + 1.0, z + 1.0)),
        );
        // A triangle touching a footprint has its corners within a cell diagonal of it.
        let margin = FLAT_MARGIN.max(1.5 * size / cells as f64);
        Terrain {
            size,
            cells,
            bumps,
            flat,
            margin,
        }
    }

    /// Height at (x, z): hills times a mask that is exactly 0 near every footprint.
    fn height(&self, x: f64, z: f64) -> f64 {
        let mask = self
            .flat
            .iter()
            .map(|&(x0, z0, x1, z1)| {
                let dx = (x0 - x).max(x - x1).max(0.0);
                let dz = (z0 - z).max(z - z1).max(0.0);
                let t = (((dx * dx + dz * dz).sqrt() - self.margin) / RAMP).clamp(0.0, 1.0);
                t * t * (3.0 - 2.0 * t)
            })
            .fold(1.0, f64::min);
        if mask == 0.0 {
            return 0.0;
        }
        let hills: f64 = self
            .bumps
            .iter()
            .map(|&(bx, bz, a, s)| {
                let d2 = (x - bx).powi(2) + (z - bz).powi(2);
                a * (-d2 / (2.0 * s * s)).exp()
            })
            .sum::<f64>()
            + 0.3 * (x * 0.11).sin() * (z * 0.07).cos();
        hills * mask
    }

    /// The grid, two triangles a cell, counter-clockwise seen from above.
    fn mesh(&self) -> Mesh {
        let n = self.cells;
        let coord = |k: usize| k as f64 / n as f64 * self.size - self.size / 2.0;
        let mut positions = Vec::with_capacity((n + 1) * (n + 1));
        for j in 0..=n {
            for i in 0..=n {
                let (x, z) = (coord(i), coord(j));
                positions.push(DVec3::new(x, self.height(x, z), z));
            }
        }
        let mut indices = Vec::with_capacity(2 * n * n);
        let row = n as u32 + 1;
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                indices.push([a, c, b]);
                indices.push([b, c, d]);
            }
        }
        let mut mesh = Mesh::new(positions, indices);
        mesh.materials = vec!["ground".into()];
        mesh
    }
}

// ---------------------------------------------------------------------------------------
// Buildings

/// Material indices of building meshes.
const WALL_MAT: u32 = 0;
const WINDOW_MAT: u32 = 1;
const ROOF_MAT: u32 = 2;

/// Builds a mesh whose vertices are shared by exact position.
#[derive(Default)]
struct Builder {
    mesh: Mesh,
    index: HashMap<[u64; 3], u32>,
}

impl Builder {
    fn vertex(&mut self, p: DVec3) -> u32 {
        let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        let positions = &mut self.mesh.positions;
        *self.index.entry(key).or_insert_with(|| {
            positions.push(p);
            (positions.len() - 1) as u32
        })
    }

    fn triangle(&mut self, [a, b, c]: [DVec3; 3], material: u32) {
        let t = [self.vertex(a), self.vertex(b), self.vertex(c)];
        self.mesh.indices.push(t);
        self.mesh.surfaces.push(SurfaceId::exterior(material));
    }

    /// A planar quad `a b c d` (in order around it) as two triangles.
    fn quad(&mut self, [a, b, c, d]: [DVec3; 4], material: u32) {
        self.triangle([a, b, c], material);
        self.triangle([a, c, d], material);
    }
}

/// Sorted, deduplicated grid lines.
fn lines(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// `count` windows of width up to 1.2 m, one centred in each of `count` equal bays of
/// `[lo, hi]`.
fn window_spans(lo: f64, hi: f64, count: usize) -> Vec<(f64, f64)> {
    let bay = (hi - lo) / count as f64;
    let w = 1.2f64.min(bay * 0.5);
    (0..count)
        .map(|k| {
            let c = lo + bay * (k as f64 + 0.5);
            (c - w / 2.0, c + w / 2.0)
        })
        .collect()
}

/// A closed building: the outer box (walls gridded so window recesses share every vertex
/// with their neighbours) and one inward-facing cavity per room.
fn building_mesh(spec: &BuildingSpec) -> Mesh {
    let lo = DVec3::new(spec.at.0, 0.0, spec.at.1);
    let hi = lo + spec.size;
    let pitch = (spec.size.y - WALL) / spec.storeys as f64;
    // Windows: one per bay per storey on every wall; front and back share their x spans,
    // the two sides their z spans, all walls their y spans, so each window is one cell of
    // the grid below and no edge ends on another's middle.
    let x_spans = window_spans(lo.x, hi.x, spec.rooms.0.max(1));
    let z_spans = window_spans(lo.z, hi.z, spec.rooms.1.max((spec.size.z / 4.0) as usize));
    let sill = (pitch - WALL) * 0.3;
    let y_spans: Vec<(f64, f64)> = (0..spec.storeys)
        .map(|k| {
            let floor = lo.y + WALL + k as f64 * pitch;
            (floor + sill, floor + sill + (pitch - WALL) * 0.45)
        })
        .collect();
    let flatten = |lo: f64, hi: f64, spans: &[(f64, f64)]| {
        let mut v = vec![lo, hi];
        v.extend(spans.iter().flat_map(|&(a, b)| [a, b]));
        lines(v)
    };
    let grid = [
        flatten(lo.x, hi.x, &x_spans),
        flatten(lo.y, hi.y, &y_spans),
        flatten(lo.z, hi.z, &z_spans),
    ];
    let inside = |spans: &[(f64, f64)], c: f64| spans.iter().any(|&(a, b)| a < c && c < b);

    let mut b = Builder::default();
    b.mesh.materials = vec!["wall".into(), "window".into(), "roof".into()];
    // The six faces: normal axis k and side; (i, j) the in-plane axes.
    for k in 0..3 {
        for positive in [false, true] {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let mut normal = DVec3::ZERO;
            normal[k] = if positive { 1.0 } else { -1.0 };
            let plane = if positive { hi[k] } else { lo[k] };
            let material = match (k, positive) {
                (1, true) => ROOF_MAT,
                _ => WALL_MAT,
            };
            let spans_i: &[(f64, f64)] = match (k, i) {
                (1, _) => &[],
                (_, 0) => &x_spans,
                (_, 1) => &y_spans,
                _ => &z_spans,
            };
            let spans_j: &[(f64, f64)] = match (k, j) {
                (1, _) => &[],
                (_, 0) => &x_spans,
                (_, 1) => &y_spans,
                _ => &z_spans,
            };
            let point = |u: f64, v: f64| {
                let mut p = DVec3::ZERO;
                p[k] = plane;
                p[i] = u;
                p[j] = v;
                p
            };
            let (gi, gj) = (&grid[i], &grid[j]);
            for a in 0..gi.len() - 1 {
                for c in 0..gj.len() - 1 {
                    let mut q = [
                        point(gi[a], gj[c]),
                        point(gi[a + 1], gj[c]),
                        point(gi[a + 1], gj[c + 1]),
                        point(gi[a], gj[c + 1]),
                    ];
                    if (q[1] - q[0]).cross(q[2] - q[0]).dot(normal) < 0.0 {
                        q.reverse();
                    }
                    let window = inside(spans_i, (gi[a] + gi[a + 1]) / 2.0)
                        && inside(spans_j, (gj[c] + gj[c + 1]) / 2.0);
                    if !window {
                        b.quad(q, material);
                        continue;
                    }
                    // A recess: the pane set back by RECESS, four reveals joining it to
                    // the wall (each reveal runs its wall edge the other way).
                    let back = q.map(|p| p - normal * RECESS);
                    b.quad(back, WINDOW_MAT);
                    for e in 0..4 {
                        let f = (e + 1) % 4;
                        b.quad([q[e], q[f], back[f], back[e]], WALL_MAT);
                    }
                }
            }
        }
    }
    // Rooms: inner boxes facing inward.
    let (nx, nz) = (spec.rooms.0.max(1), spec.rooms.1.max(1));
    let room_w = (spec.size.x - WALL * (nx as f64 + 1.0)) / nx as f64;
    let room_d = (spec.size.z - WALL * (nz as f64 + 1.0)) / nz as f64;
    for s in 0..spec.storeys {
        let y0 = lo.y + WALL + s as f64 * pitch;
        let y1 = lo.y + (s as f64 + 1.0) * pitch;
        for rx in 0..nx {
            for rz in 0..nz {
                let x0 = lo.x + WALL + rx as f64 * (room_w + WALL);
                let z0 = lo.z + WALL + rz as f64 * (room_d + WALL);
                let mut room = crate::mesh::primitives::box_at(
                    DVec3::new(x0, y0, z0),
                    DVec3::new(x0 + room_w, y1, z0 + room_d),
                );
                for t in &mut room.indices {
                    t.swap(1, 2);
                }
                for t in 0..room.indices.len() {
                    let tri = room.triangle(t);
                    b.triangle(tri, WALL_MAT);
                }
            }
        }
    }
    b.mesh
}

// ---------------------------------------------------------------------------------------
// Trees

/// A closed tapered prism from `base` (radius `r0`) to `top` (radius `r1`), `sides` sides,
/// capped by fans around the end centres, outward.
fn prism(base: DVec3, top: DVec3, r0: f64, r1: f64, sides: usize) -> Mesh {
    let axis = (top - base).normalize();
    let e1 = axis.any_orthonormal_vector();
    let e2 = axis.cross(e1);
    let ring = |c: DVec3, r: f64, k: usize| {
        let t = std::f64::consts::TAU * k as f64 / sides as f64;
        c + (e1 * t.cos() + e2 * t.sin()) * r
    };
    let mut positions = vec![base, top];
    for k in 0..sides {
        positions.push(ring(base, r0, k));
        positions.push(ring(top, r1, k));
    }
    let bot = |k: usize| (2 + 2 * (k % sides)) as u32;
    let tip = |k: usize| (3 + 2 * (k % sides)) as u32;
    let mut indices = Vec::with_capacity(4 * sides);
    for k in 0..sides {
        indices.push([bot(k), bot(k + 1), tip(k + 1)]);
        indices.push([bot(k), tip(k + 1), tip(k)]);
        indices.push([1, tip(k), tip(k + 1)]);
        indices.push([0, bot(k + 1), bot(k)]);
    }
    let mut mesh = Mesh::new(positions, indices);
    if mesh.signed_volume() < 0.0 {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
    }
    mesh
}

/// `count` leaf cards (two-triangle quads of side `size`) scattered in the crown.
fn leaf_cards(rng: &mut Rng, kind: TreeKind, count: usize, size: f64) -> Mesh {
    let mut mesh = Mesh::default();
    for _ in 0..count {
        let centre = match kind {
            TreeKind::Oak => {
                DVec3::new(0.0, 5.5, 0.0) + rng.in_unit_ball() * DVec3::new(2.6, 1.6, 2.6)
            }
            TreeKind::Pine => {
                let y = rng.range(3.0, 9.0);
                let r = (9.5 - y) * 0.35 * rng.range(0.4, 1.0);
                let t = rng.range(0.0, std::f64::consts::TAU);
                DVec3::new(r * t.cos(), y, r * t.sin())
            }
        };
        let u = rng.in_unit_ball().normalize_or(DVec3::X);
        let v = u
            .cross(rng.in_unit_ball())
            .normalize_or(u.any_orthonormal_vector());
        let (u, v) = (u * size / 2.0, v * size / 2.0);
        let base = mesh.positions.len() as u32;
        mesh.positions.extend([
            centre - u - v,
            centre + u - v,
            centre + u + v,
            centre - u + v,
        ]);
        mesh.indices.push([base, base + 1, base + 2]);
        mesh.indices.push([base, base + 2, base + 3]);
        mesh.surfaces.extend([SurfaceId::exterior(0); 2]);
    }
    mesh.materials = vec!["leaf".into()];
    mesh
}

/// One level of a tree kind in its source frame (trunk foot at the origin): trunk and
/// branches, and leaves.
fn tree_source(kind: TreeKind, lod: usize, seed: u64) -> (Mesh, Mesh) {
    let mut rng = Rng::new(seed ^ (kind as u64 + 1).wrapping_mul(0x9e37_79b9) ^ lod as u64);
    let detailed = lod == 0;
    let sides = if detailed { 12 } else { 6 };
    let (height, r0, r1) = match kind {
        TreeKind::Oak => (5.0, 0.35, 0.2),
        TreeKind::Pine => (9.0, 0.28, 0.08),
    };
    let mut wood = vec![prism(DVec3::ZERO, DVec3::Y * height, r0, r1, sides)];
    if detailed {
        let branches = match kind {
            TreeKind::Oak => 4,
            TreeKind::Pine => 5,
        };
        for k in 0..branches {
            let y = match kind {
                TreeKind::Oak => 2.8 + 0.45 * k as f64,
                TreeKind::Pine => 2.5 + 1.1 * k as f64,
            };
            let t = std::f64::consts::TAU * (k as f64 / branches as f64) + rng.range(-0.3, 0.3);
            let out = DVec3::new(t.cos(), 0.0, t.sin());
            let r_here = r0 + (r1 - r0) * y / height;
            // Start just outside the trunk so the pieces stay disjoint.
            let start = DVec3::Y * y + out * (r_here + 0.03);
            let (len, rise) = match kind {
                TreeKind::Oak => (rng.range(1.4, 2.0), 0.8),
                TreeKind::Pine => (rng.range(0.8, 1.3), 0.2),
            };
            let end = start + (out + DVec3::Y * rise).normalize() * len;
            wood.push(prism(start, end, 0.09, 0.04, 6));
        }
    }
    let mut trunk = crate::mesh::primitives::union_of_disjoint(&wood);
    trunk.materials = vec!["bark".into()];
    let leaves = match (kind, detailed) {
        (TreeKind::Oak, true) => leaf_cards(&mut rng, kind, 64, 0.5),
        (TreeKind::Pine, true) => leaf_cards(&mut rng, kind, 48, 0.6),
        (_, false) => leaf_cards(&mut rng, kind, 10, 1.2),
    };
    (trunk, leaves)
}

/// FNV-1a of a name and the seed: the source key of one part of one tree kind.
fn source_key(name: &str, seed: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in name.bytes().chain(seed.to_le_bytes()) {
        h = (h ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

fn tree_object(name: &str, kind: TreeKind, foot: DVec3, seed: u64) -> SceneObject {
    let to_world = DAffine3::from_translation(foot);
    let kind_name = match kind {
        TreeKind::Oak => "oak",
        TreeKind::Pine => "pine",
    };
    let place = |mut mesh: Mesh| {
        for p in &mut mesh.positions {
            *p = to_world.transform_point3(*p);
        }
        mesh
    };
    let lods = (0..2)
        .map(|lod| {
            let (trunk, leaves) = tree_source(kind, lod, seed);
            let part = |part: &str, mesh: Mesh| ScenePart {
                name: part.into(),
                mesh: place(mesh),
                info: None,
                source: Some(SourceMesh {
                    key: source_key(
                        &format!("shardfall/default_scene/{kind_name}/LOD{lod}/{part}"),
                        seed,
                    ),
                    to_world,
                }),
            };
            Lod {
                name: format!("LOD{lod}"),
                parts: vec![part("trunk", trunk), part("leaves", leaves)],
            }
        })
        .collect();
    SceneObject {
        name: name.into(),
        info: Some(TerrainInfo::new(TerrainType::LodTree)),
        lods,
        extras: None,
    }
}
