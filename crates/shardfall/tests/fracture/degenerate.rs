//! Degenerate but valid input: blasts that cut nothing, and meshes whose vertices, edges
//! and faces lie exactly on cell planes. The symbolic perturbation must put every such
//! point on one side, so the output is still closed fragments of positive volume that
//! fill the mesh, with no zero-volume slivers.

use super::properties::Solid;
use super::support::{check_set, fracture};
use glam::{DQuat, DVec3};
use shardfall::mesh::primitives::{box_at, cuboid};
use shardfall::mesh::Mesh;
use shardfall::pattern::{Cell, Material, PatternPlane};
use shardfall::prelude::*;
use shardfall_testkit as tk;

/// A concrete pattern from sites and the pairs that share a face (bisector planes).
fn hand_pattern(sites: &[DVec3], pairs: &[(usize, usize)]) -> Pattern {
    let mut cells: Vec<Cell> = sites
        .iter()
        .map(|&site| Cell {
            site,
            planes: Vec::new(),
        })
        .collect();
    for &(i, j) in pairs {
        let normal = (sites[j] - sites[i]).normalize();
        let point = (sites[i] + sites[j]) * 0.5;
        cells[i].planes.push(PatternPlane {
            point,
            normal,
            neighbor: j as i32,
        });
        cells[j].planes.push(PatternPlane {
            point,
            normal: -normal,
            neighbor: i as i32,
        });
    }
    for c in &mut cells {
        c.planes.sort_by_key(|p| p.neighbor);
    }
    let pattern = Pattern {
        material: Material::Concrete,
        seed: 0,
        grain: None,
        cells,
    };
    pattern.validate().expect("the hand-made pattern is valid");
    pattern
}

/// The octahedron with vertices `±e_x, ±e_y, ±e_z` (volume 4/3).
fn octahedron() -> Mesh {
    let p = vec![
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ];
    let mut tris = Vec::new();
    for (x, sx) in [(0u32, 1.0), (1, -1.0)] {
        for (y, sy) in [(2u32, 1.0), (3, -1.0)] {
            for (z, sz) in [(4u32, 1.0), (5, -1.0)] {
                // Counter-clockwise from outside when the octant's orientation is positive.
                if sx * sy * sz > 0.0 {
                    tris.push([x, y, z]);
                } else {
                    tris.push([x, z, y]);
                }
            }
        }
    }
    let m = Mesh::new(p, tris);
    tk::check_closed_manifold(&m).unwrap();
    assert!((tk::volume(&m) - 4.0 / 3.0).abs() < 1e-15);
    m
}

fn run(mesh: &Mesh, pattern: &Pattern, placement: &Placement) -> FragmentSet {
    let set = fracture("degenerate", mesh, pattern, placement).unwrap_or_else(|e| panic!("{e}"));
    check_set(mesh, pattern, placement, &set).unwrap_or_else(|e| panic!("{e}"));
    set
}

fn volumes(set: &FragmentSet) -> Vec<f64> {
    set.fragments.iter().map(|f| f.mass.volume).collect()
}

/// The cell of `pattern` (placed) containing every corner of the mesh's bounds by at
/// least `margin` (pattern units), if one does.
fn cell_holding(
    mesh: &Mesh,
    pattern: &Pattern,
    placement: &Placement,
    margin: f64,
) -> Option<usize> {
    let (lo, hi) = mesh.bounds().unwrap();
    (0..pattern.len()).find(|&c| {
        (0..8).all(|i| {
            let p = DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let q = placement.to_pattern(p);
            pattern.cells[c]
                .planes
                .iter()
                .all(|pl| (q - pl.point).dot(pl.normal) < -margin)
        })
    })
}

fn assert_whole(mesh: &Mesh, set: &FragmentSet, cell: usize) {
    assert_eq!(set.fragments.len(), 1, "{:?}", volumes(set));
    let f = &set.fragments[0];
    assert_eq!(f.cell as usize, cell);
    assert!(f.uncut);
    assert!(set.bonds.is_empty());
    assert_eq!(f.mesh.triangle_count(), mesh.triangle_count());
    assert!(f.mesh.surfaces.iter().all(|s| !s.is_interior()));
    let mut a: Vec<_> = f
        .mesh
        .positions
        .iter()
        .map(|p| super::support::key(*p))
        .collect();
    let mut b: Vec<_> = mesh
        .positions
        .iter()
        .map(|p| super::support::key(*p))
        .collect();
    a.sort_unstable();
    a.dedup();
    b.sort_unstable();
    b.dedup();
    assert_eq!(a, b, "the whole fragment has other vertices than the mesh");
    assert!((f.mass.volume - mesh.signed_volume()).abs() < 1e-12 * f.mass.volume);
}

/// A blast hundreds of radii away: the mesh lies in one outer cell and comes back whole.
#[test]
fn blast_far_away_cuts_nothing() {
    let mesh = Solid::Torus(0.3, 10, 16).mesh();
    let pattern = Pattern::concrete(32, 4, SitePacking::Uniform).unwrap();
    let mut tried = 0;
    for seed in 0..20 {
        let placement = Placement::random(seed, DVec3::new(60.0, -20.0, 10.0), 0.1);
        let Some(cell) = cell_holding(&mesh, &pattern, &placement, 1e-3) else {
            continue;
        };
        let mut f = Fracturer::new();
        let set = f
            .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
            .unwrap();
        assert_whole(&mesh, &set, cell);
        assert_eq!(f.last_stats().triangles_clipped, 0);
        tried += 1;
    }
    assert!(tried >= 3, "only {tried} seeds left the mesh in one cell");
}

/// A blast a thousand times the mesh's size, centred so that the mesh sits on a site:
/// the mesh is far inside one cell.
#[test]
fn huge_radius_puts_the_mesh_in_one_cell() {
    let mesh = Solid::Icosphere(2, 1.0).mesh();
    let pattern = Pattern::concrete(40, 8, SitePacking::Uniform).unwrap();
    let rotation = super::support::rotation_from([0.3, 0.1, 0.8]);
    let scale = 1000.0;
    for cell in [0usize, 17, 39] {
        let site = pattern.cells[cell].site;
        let placement = Placement {
            scale,
            rotation,
            translation: -(rotation * (site * scale)),
        };
        assert_eq!(cell_holding(&mesh, &pattern, &placement, 1e-4), Some(cell));
        let set = run(&mesh, &pattern, &placement);
        assert_whole(&mesh, &set, cell);
    }
    // Centred on the mesh instead: still valid output, whatever the cells.
    let placement = Placement::random(8, DVec3::new(0.01, 0.0, 0.0), 1e4);
    run(&mesh, &pattern, &placement);
}

/// The set without its triangles that have two corners at the same position (zero
/// area): what remains must pass every check.
fn without_repeated_corners(set: &FragmentSet) -> FragmentSet {
    let mut out = set.clone();
    for f in &mut out.fragments {
        let m = &mut f.mesh;
        let keep: Vec<bool> = (0..m.triangle_count())
            .map(|t| {
                let [a, b, c] = m.triangle(t).map(super::support::key);
                a != b && b != c && a != c
            })
            .collect();
        let mut k = keep.iter();
        m.indices.retain(|_| *k.next().unwrap());
        let mut k = keep.iter();
        m.surfaces.retain(|_| *k.next().unwrap());
    }
    out
}

/// Triangles with two corners at the same position, over all fragments.
fn repeated_corner_triangles(set: &FragmentSet) -> usize {
    let full: usize = set.fragments.iter().map(|f| f.mesh.triangle_count()).sum();
    let kept: usize = without_repeated_corners(set)
        .fragments
        .iter()
        .map(|f| f.mesh.triangle_count())
        .sum();
    full - kept
}

fn two_halves() -> Pattern {
    hand_pattern(
        &[DVec3::new(-0.25, 0.0, 0.0), DVec3::new(0.25, 0.0, 0.0)],
        &[(0, 1)],
    )
}

fn octants() -> Pattern {
    let sites: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { -0.5 } else { 0.5 },
                if i & 2 == 0 { -0.5 } else { 0.5 },
                if i & 4 == 0 { -0.5 } else { 0.5 },
            )
        })
        .collect();
    let pairs: Vec<(usize, usize)> = (0..8)
        .flat_map(|i| [1, 2, 4].map(|b| (i, i ^ b)))
        .filter(|&(i, j)| i < j)
        .collect();
    hand_pattern(&sites, &pairs)
}

/// Slabs `x < -½`, `-½ < x < ½`, `x > ½` (sites at `x = -1, 0, 1`).
fn slabs() -> Pattern {
    hand_pattern(
        &[
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
        ],
        &[(0, 1), (1, 2)],
    )
}

/// Vertices and edges exactly on cell planes, with the placement scaled by `scale`.
/// Checks everything but the zero-area triangles (see the `bug_` test below).
fn on_planes(
    name: &str,
    mesh: &Mesh,
    pattern: &Pattern,
    scale: f64,
    pieces: usize,
    each: f64,
    bonds: usize,
) {
    let placement = Placement {
        scale,
        ..Placement::IDENTITY
    };
    let set = fracture(name, mesh, pattern, &placement).unwrap();
    let v = volumes(&set);
    assert_eq!(v.len(), pieces, "{name}: {v:?}");
    for x in &v {
        assert!((x - each).abs() < 1e-14, "{name}: {v:?}");
    }
    assert_eq!(set.bonds.len(), bonds, "{name}");
    check_set(mesh, pattern, &placement, &without_repeated_corners(&set))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
}

/// Two cells split by `x = 0`; the octahedron `±e_i` has four vertices and four edges on
/// it. Eight octants (sites `(±½, ±½, ±½)`, planes `x, y, z = 0`, eight cells meeting at
/// the origin, four along each axis): all six vertices and twelve edges of the octahedron
/// lie on planes, and the cube `[-½, ½]³` has vertices of its triangles on them.
#[test]
fn vertices_and_edges_on_cell_planes() {
    on_planes(
        "octahedron / halves",
        &octahedron(),
        &two_halves(),
        1.0,
        2,
        2.0 / 3.0,
        1,
    );
    on_planes(
        "octahedron / octants",
        &octahedron(),
        &octants(),
        1.0,
        8,
        1.0 / 6.0,
        12,
    );
    let cube = cuboid(DVec3::splat(0.5));
    on_planes("cube / octants", &cube, &octants(), 1.0, 8, 1.0 / 8.0, 12);
    on_planes(
        "cube / octants at 2^-10",
        &cube,
        &octants(),
        1.0 / 1024.0,
        8,
        1.0 / 8.0,
        12,
    );
}

/// BUG (library): a mesh vertex lying exactly on a cell plane gives fragments with
/// zero-area triangles whose two corners have the same position (the vertex and the
/// "edge × plane" point at the same spot, kept as two vertices). Judged on positions, as
/// the crate's own docs judge topology, such a fragment is not a 2-manifold (testkit:
/// "triangle 4 is degenerate (repeats a vertex): [0, 1, 0], [0, 0, 1], [0, 0, 1]").
/// Reproduction: the octahedron `±e_i` cut by the two cells of sites `(±¼, 0, 0)` under
/// the identity placement. Expected: no triangle repeats a position.
#[test]
#[ignore = "open problem: a mesh vertex exactly on a cell plane yields cut points at the vertex's position (zero-area triangles when welded by position); fix by collapsing symbolic points that coincide"]
fn bug_vertex_on_a_cell_plane_leaves_zero_area_triangles() {
    for (name, mesh, pattern) in [
        ("octahedron / halves", octahedron(), two_halves()),
        ("octahedron / octants", octahedron(), octants()),
        ("cube / octants", cuboid(DVec3::splat(0.5)), octants()),
    ] {
        let set = fracture(name, &mesh, &pattern, &Placement::IDENTITY).unwrap();
        assert_eq!(repeated_corner_triangles(&set), 0, "{name}");
        check_set(&mesh, &pattern, &Placement::IDENTITY, &set)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// A box face on a cell plane that the perturbation (`+ε` along `x`) moves away from the
/// cell beyond, and a box straddling a plane through four of its vertices.
#[test]
fn box_faces_on_cell_planes() {
    for (name, mesh, pieces) in [
        (
            "-x face on a plane",
            box_at(DVec3::new(-0.5, -0.5, -0.5), DVec3::new(0.0, 0.5, 0.5)),
            1,
        ),
        (
            "straddling, vertices on a plane",
            box_at(DVec3::new(-0.5, -0.5, -0.5), DVec3::new(1.5, 0.5, 0.5)),
            2,
        ),
    ] {
        let set = run(&mesh, &slabs(), &Placement::IDENTITY);
        assert_eq!(set.fragments.len(), pieces, "{name}: {:?}", volumes(&set));
    }
}

/// BUG (library): a box face lying exactly on a cell plane, on the side the perturbation
/// (`+ε` along `x`) pushes across it, comes out as a separate fragment of volume 0 (the
/// flat face alone, in the cell beyond), bonded to the real piece by a phantom bond of
/// the face's area; the real piece gets an interior cap where its exterior face was, so
/// the exterior surface is lost.
/// Reproduction: the cube `[-½, ½]³` and the slabs of sites `x = -1, 0, 1` (planes
/// `x = ±½`), identity placement: 2 fragments, volumes `[1, 0]`, bond area 1.
/// Expected: one fragment, the whole cube, uncut.
#[test]
#[ignore = "open problem: a mesh face exactly on a cell plane is pushed across by the symbolic perturbation, leaving a zero-volume fragment and an interior cap in place of the face"]
fn bug_box_face_on_a_cell_plane_gives_a_flat_fragment() {
    for (name, mesh) in [
        ("both x faces on planes", cuboid(DVec3::splat(0.5))),
        (
            "+x face on a plane",
            box_at(DVec3::new(0.0, -0.5, -0.5), DVec3::new(0.5, 0.5, 0.5)),
        ),
    ] {
        let set = fracture(name, &mesh, &slabs(), &Placement::IDENTITY).unwrap();
        assert_eq!(
            set.fragments.len(),
            1,
            "{name}: volumes {:?}, bonds {:?}",
            volumes(&set),
            set.bonds
        );
        check_set(&mesh, &slabs(), &Placement::IDENTITY, &set)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// An axis-aligned box with dyadic corners under the identity placement, cut by
/// generated patterns: coordinates on the grid, the pattern frame the world frame.
#[test]
fn grid_aligned_box_under_generated_patterns() {
    let mesh = box_at(DVec3::new(-0.5, -0.25, -0.75), DVec3::new(0.5, 0.75, 0.25));
    for seed in 0..6 {
        let pattern = Pattern::concrete(64, seed, SitePacking::Uniform).unwrap();
        run(&mesh, &pattern, &Placement::IDENTITY);
        let quarter = Placement {
            rotation: DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
            ..Placement::IDENTITY
        };
        run(&mesh, &pattern, &quarter);
    }
}

/// A fragment's mesh as a new input: its caps become exterior surface 7, so that the
/// checks can tell them from the new caps.
fn as_input(f: &Fragment) -> Mesh {
    let mut piece = f.mesh.clone();
    for s in &mut piece.surfaces {
        if s.is_interior() {
            *s = shardfall::mesh::SurfaceId::exterior(7);
        }
    }
    piece
}

/// Secondary fracture: every fragment of a first blast, cut again by another blast.
#[test]
fn refracturing_fragments_by_another_blast() {
    let mesh = Solid::Icosphere(3, 1.0).mesh();
    let pattern = Pattern::concrete(24, 31, SitePacking::Uniform).unwrap();
    let first = run(
        &mesh,
        &pattern,
        &Placement::random(31, DVec3::new(0.05, -0.1, 0.02), 0.9),
    );
    let second = Pattern::concrete(40, 32, SitePacking::Centered { strength: 1.0 }).unwrap();
    for (i, f) in first.fragments.iter().enumerate() {
        let piece = as_input(f);
        let placement = Placement::random(32 + i as u64, f.mass.centroid + DVec3::splat(0.01), 0.3);
        let again = fracture("again", &piece, &second, &placement).unwrap();
        check_set(&piece, &second, &placement, &again)
            .unwrap_or_else(|e| panic!("fragment {i} (cell {}): {e}", f.cell));
    }
}

/// BUG (library): fracturing a fragment again by the same placed pattern (a second blast
/// with the same library pattern, seed and impact point) gives flat, inverted or pinched
/// fragments. The fragment's caps lie within a grid unit of the cell planes; the cutter
/// decides sides on the mesh snapped to the grid, where the cap vertices fall on both
/// sides of the plane, so it cuts grid-unit-thin slivers off. Some come out with volume
/// exactly 0 or negative (decided on snapped positions, emitted at the unsnapped ones),
/// others with an edge of 4 triangles.
/// Reproduction: the cube `[-½, ½]³`, `Pattern::concrete(2, 6, Uniform)`,
/// `Placement::random(6, (0.05, -0.1, 0.02), 0.9)`; fracture, then fracture fragment 1
/// again: 4 pieces of volumes `[0.0, 2.0e-14, 3.0e-11, 0.59545]`. On an icosphere cut
/// into 24, 22 of 24 re-fractured fragments give such pieces (volumes down to -1.6e-10,
/// non-manifold edges). Expected: closed, outward pieces (ideally the fragment whole).
#[test]
#[ignore = "open problem: re-cutting a fragment by the same placed pattern leaves slivers where old caps straddle the snapped planes; the runtime must re-seed the placement until fixed"]
fn bug_refracturing_a_fragment_by_the_same_pattern() {
    let cube = cuboid(DVec3::splat(0.5));
    let pattern = Pattern::concrete(2, 6, SitePacking::Uniform).unwrap();
    let placement = Placement::random(6, DVec3::new(0.05, -0.1, 0.02), 0.9);
    let first = run(&cube, &pattern, &placement);
    let piece = as_input(&first.fragments[1]);
    let again = fracture("again", &piece, &pattern, &placement).unwrap();
    check_set(&piece, &pattern, &placement, &again)
        .unwrap_or_else(|e| panic!("cube, fragment 1: {e}; volumes {:?}", volumes(&again)));

    let mesh = Solid::Icosphere(3, 1.0).mesh();
    let pattern = Pattern::concrete(24, 31, SitePacking::Uniform).unwrap();
    let placement = Placement::random(31, DVec3::new(0.05, -0.1, 0.02), 0.9);
    let first = run(&mesh, &pattern, &placement);
    for (i, f) in first.fragments.iter().enumerate() {
        let piece = as_input(f);
        let again = fracture("again", &piece, &pattern, &placement).unwrap();
        check_set(&piece, &pattern, &placement, &again)
            .unwrap_or_else(|e| panic!("icosphere, fragment {i} (cell {}): {e}", f.cell));
    }
}

/// A zero-thickness sheet (a triangle and its exact reverse) next to a cube: "closed" edge
/// by edge, but it bounds nothing. The pair is dropped and counted; the cube fractures as
/// if the sheet were not there, and every fragment is a proper closed manifold.
#[test]
fn reversed_pair_sheet_is_dropped() {
    let mut mesh = cuboid(DVec3::splat(0.5));
    let base = mesh.positions.len() as u32;
    mesh.positions.extend([
        DVec3::new(0.9, 0.0, 0.0),
        DVec3::new(0.9, 0.6, 0.1),
        DVec3::new(0.8, 0.1, 0.7),
    ]);
    mesh.indices.push([base, base + 1, base + 2]);
    mesh.indices.push([base, base + 2, base + 1]);
    mesh.surfaces.extend([SurfaceId::exterior(0); 2]);
    let pattern = Pattern::concrete(16, 3, SitePacking::Uniform).unwrap();
    let placement = Placement::random(3, DVec3::new(0.3, 0.1, 0.0), 0.9);
    let mut fracturer = Fracturer::new();
    let set = fracturer
        .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
        .unwrap();
    assert_eq!(fracturer.last_stats().reversed_pairs_dropped, 2);
    let total: f64 = set.fragments.iter().map(|f| f.mass.volume).sum();
    assert!((total - 1.0).abs() < 1e-12, "{total}");
    for f in &set.fragments {
        tk::check_closed_manifold(&f.mesh).unwrap();
    }
    // The same as the cube alone, bit for bit.
    let alone = Fracturer::new()
        .fracture(
            &cuboid(DVec3::splat(0.5)),
            &pattern,
            &placement,
            &FractureOptions::default(),
        )
        .unwrap();
    assert_eq!(set.fragments.len(), alone.fragments.len());
    for (a, b) in set.fragments.iter().zip(&alone.fragments) {
        assert_eq!(a.mesh.indices, b.mesh.indices);
        assert_eq!(a.mass.volume, b.mass.volume);
    }
}
