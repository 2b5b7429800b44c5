//! Shell mode: what [`thicken`](shardfall::shell::thicken) promises.
//!
//! The invariant: whatever the input surface (open, closed, non-manifold, inconsistently
//! wound, with duplicate or degenerate triangles), the output is a closed, consistently
//! outward-oriented 2-manifold (checked by the testkit's own welding and edge counting),
//! with no NaN; flat plates have volume area × thickness exactly, curved thin shells
//! approximately, boxes thickened inward exactly the box minus the inner box; and the
//! output fractures into closed fragments that add up to its volume.
//!
//! Index: cards and plates; closed meshes (both sides); curved open surfaces;
//! non-manifold and broken input; errors; property tests (random grids, strips, cards);
//! the real files of `../shared/data` (trees, city, problem meshes; skipped when absent)
//! and their fracture.

use glam::{DQuat, DVec3};
use proptest::prelude::*;
use shardfall::clip::{FractureOptions, Fracturer};
use shardfall::math::rng::Rng;
use shardfall::mesh::{io, primitives, Mesh};
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;
use shardfall::shell::{thicken, thicken_with_stats, ShellError, ShellOptions, ShellSide};
use shardfall_testkit::{check_closed_manifold, check_oriented_outward, data_dir, volume};

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn check(name: &str, mesh: &Mesh) {
    check_closed_manifold(mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
    check_oriented_outward(mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(
        mesh.positions.iter().all(|p| p.is_finite()),
        "{name}: NaN position"
    );
    if let Some(n) = &mesh.normals {
        assert!(n.iter().all(|v| v.is_finite()), "{name}: NaN normal");
    }
}

fn centered() -> ShellOptions {
    ShellOptions::default()
}

fn inward() -> ShellOptions {
    ShellOptions::default().with_side(ShellSide::Inward)
}

/// The unit square in the XY plane, two triangles.
fn card() -> Mesh {
    Mesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

/// A `nx × ny` grid of unit-spaced squares with heights `h(i, j)`, squares where
/// `hole(i, j)` left out.
fn grid(nx: u32, ny: u32, h: impl Fn(u32, u32) -> f64, hole: impl Fn(u32, u32) -> bool) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            positions.push(DVec3::new(f64::from(i), f64::from(j), h(i, j)));
        }
    }
    let id = |i: u32, j: u32| j * (nx + 1) + i;
    let mut indices = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            if hole(i, j) {
                continue;
            }
            indices.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            indices.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::new(positions, indices)
}

fn rotated(mesh: &Mesh, q: DQuat, t: DVec3) -> Mesh {
    let mut m = mesh.clone();
    for p in &mut m.positions {
        *p = q * *p + t;
    }
    m
}

// --- cards and plates ----------------------------------------------------------------

#[test]
fn a_card_becomes_a_box_of_area_times_thickness() {
    for (side, opts) in [("centered", centered()), ("inward", inward())] {
        let plate = thicken(&card(), 0.01, &opts).unwrap();
        check(side, &plate);
        assert_eq!(plate.triangle_count(), 12, "{side}");
        assert!(
            (volume(&plate) - 0.01).abs() < 1e-15,
            "{side}: {}",
            volume(&plate)
        );
    }
    // Flipped input: same plate, still outward.
    let mut flipped = card();
    flipped.indices.iter_mut().for_each(|t| t.swap(1, 2));
    let plate = thicken(&flipped, 0.01, &centered()).unwrap();
    check("flipped", &plate);
    assert!((volume(&plate) - 0.01).abs() < 1e-15);
}

#[test]
fn attributes_are_copied_to_both_sides_and_the_bands() {
    let mut m = card();
    m.uvs = Some(vec![
        glam::Vec2::new(0.0, 0.0),
        glam::Vec2::new(1.0, 0.0),
        glam::Vec2::new(1.0, 1.0),
        glam::Vec2::new(0.0, 1.0),
    ]);
    m.normals = Some(vec![glam::Vec3::Z; 4]);
    m.surfaces = vec![shardfall::mesh::SurfaceId(2), shardfall::mesh::SurfaceId(5)];
    m.materials = (0..6).map(|i| format!("m{i}")).collect();
    let plate = thicken(&m, 0.1, &centered()).unwrap();
    plate.validate().unwrap();
    check("attributes", &plate);
    assert_eq!(plate.materials, m.materials);
    let uvs = plate.uvs.as_ref().unwrap();
    let normals = plate.normals.as_ref().unwrap();
    for (t, tri) in plate.indices.iter().enumerate() {
        let s = plate.surfaces[t].0;
        assert!(s == 2 || s == 5);
        for &v in tri {
            let p = plate.positions[v as usize];
            // UVs follow x, y on every copy.
            assert!((f64::from(uvs[v as usize].x) - p.x).abs() < 1e-6);
            assert!((f64::from(uvs[v as usize].y) - p.y).abs() < 1e-6);
            assert!((normals[v as usize].length() - 1.0).abs() < 1e-6);
        }
    }
}

#[test]
fn a_flat_grid_with_holes_keeps_area_times_thickness() {
    let g = grid(
        6,
        5,
        |_, _| 0.0,
        |i, j| (i == 2 && j == 2) || (i == 4 && j == 1),
    );
    let area = g.area();
    let q = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 0.7);
    let g = rotated(&g, q, DVec3::new(1e3, -2e3, 5e2));
    for opts in [centered(), inward()] {
        let plate = thicken(&g, 0.05, &opts).unwrap();
        check("grid", &plate);
        let v = volume(&plate);
        assert!(
            (v - area * 0.05).abs() < 1e-9 * area,
            "{v} vs {}",
            area * 0.05
        );
    }
}

// --- closed meshes -------------------------------------------------------------------

#[test]
fn a_box_thickened_inward_is_the_box_minus_the_inner_box() {
    let b = primitives::box_at(DVec3::ZERO, DVec3::splat(10.0));
    let shell = thicken(&b, 0.3, &inward()).unwrap();
    check("box inward", &shell);
    let expected = 1000.0 - 9.4f64.powi(3);
    assert!(
        (volume(&shell) - expected).abs() < 1e-9,
        "{}",
        volume(&shell)
    );
    // The outside has not moved.
    let (lo, hi) = shell.bounds().unwrap();
    assert_eq!((lo, hi), (DVec3::ZERO, DVec3::splat(10.0)));
    let shell = thicken(&b, 0.3, &centered()).unwrap();
    check("box centered", &shell);
    let expected = 10.3f64.powi(3) - 9.7f64.powi(3);
    assert!(
        (volume(&shell) - expected).abs() < 1e-9,
        "{}",
        volume(&shell)
    );
    // An inside-out box gives the same shell.
    let mut inside_out = b.clone();
    inside_out.indices.iter_mut().for_each(|t| t.swap(1, 2));
    let shell = thicken(&inside_out, 0.3, &inward()).unwrap();
    check("box inside out", &shell);
    assert!((volume(&shell) - (1000.0 - 9.4f64.powi(3))).abs() < 1e-9);
}

#[test]
fn a_closed_sphere_becomes_two_nested_surfaces() {
    let s = primitives::icosphere(3, 1.0);
    let t = 0.02;
    let shell = thicken(&s, t, &inward()).unwrap();
    check("sphere inward", &shell);
    // Shell of a sphere: V(1) − V(1 − t) = (4π/3)(3t − 3t² + t³); on the polyhedron the
    // faces sit at the inscribed distance, so compare with area × thickness corrected by
    // curvature: A·t·(1 − t) for a unit sphere, within 1 %.
    let expected = s.area() * t * (1.0 - t);
    let v = volume(&shell);
    assert!((v - expected).abs() < 1e-2 * expected, "{v} vs {expected}");
}

// --- curved open surfaces ------------------------------------------------------------

#[test]
fn an_open_sphere_becomes_a_closed_plate() {
    let mut s = primitives::icosphere(3, 1.0);
    let keep: Vec<[u32; 3]> = (0..s.triangle_count())
        .filter(|&t| s.triangle(t).iter().all(|p| p.z < 0.6))
        .map(|t| s.indices[t])
        .collect();
    s.surfaces.truncate(keep.len());
    s.indices = keep;
    for (side, opts) in [("centered", centered()), ("inward", inward())] {
        let t = 0.01;
        let (plate, stats) = thicken_with_stats(&s, t, &opts).unwrap();
        check(side, &plate);
        assert!(stats.band_sides > 0);
        // Centred: A·t (the t³ curvature term is 1e-7 of it). Inward: the inner copy
        // is smaller by (1 − t)² on a unit sphere, A·t·(1 − t/2) for a thin shell. The
        // polygonal offset is not exactly perpendicular at every face (the stretch is
        // right on average around each vertex), hence the tolerance: 0.5 %.
        let expected = match opts.side {
            ShellSide::Inward => s.area() * t * (1.0 - 0.5 * t),
            _ => s.area() * t,
        };
        let v = volume(&plate);
        assert!(
            (v - expected).abs() < 5e-3 * expected,
            "{side}: {v} vs {expected}"
        );
    }
}

// --- non-manifold and broken input ---------------------------------------------------

#[test]
fn non_manifold_and_broken_input_still_gives_a_manifold() {
    let q = |a: DVec3, b: DVec3, c: DVec3, d: DVec3| {
        Mesh::new(vec![a, b, c, d], vec![[0, 1, 2], [0, 2, 3]])
    };
    let mut cases: Vec<(&str, Mesh)> = Vec::new();
    // Three quads on one edge (a T of walls).
    let mut t = q(DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y);
    t.append(&q(
        DVec3::ZERO,
        DVec3::Y,
        DVec3::new(-1.0, 1.0, 0.0),
        DVec3::new(-1.0, 0.0, 0.0),
    ));
    t.append(&q(
        DVec3::ZERO,
        DVec3::Z,
        DVec3::new(0.0, 1.0, 1.0),
        DVec3::Y,
    ));
    cases.push(("T of walls", t));
    // Two coplanar cards touching at one corner (a pinched vertex).
    let mut bow = card();
    bow.append(&card().translated(DVec3::new(1.0, 1.0, 0.0)));
    cases.push(("bowtie cards", bow));
    // Two boxes sharing an edge.
    let mut boxes = primitives::box_at(DVec3::ZERO, DVec3::ONE);
    boxes.append(&primitives::box_at(DVec3::ONE, DVec3::new(2.0, 2.0, 0.0)));
    cases.push(("boxes on an edge", boxes));
    // Duplicate and reversed-duplicate faces, degenerate triangles, an isolated vertex.
    let mut dup = grid(3, 3, |i, j| f64::from(i * j) * 0.1, |_, _| false);
    let first = dup.indices[0];
    dup.indices.push(first);
    dup.indices.push([first[0], first[2], first[1]]);
    dup.indices.push([1, 1, 2]);
    dup.positions.push(DVec3::splat(7.0));
    let n = dup.positions.len() as u32;
    dup.positions.push(DVec3::splat(0.5));
    dup.positions.push(DVec3::splat(0.5));
    dup.indices.push([n - 1, n, 5]);
    dup.surfaces.resize(dup.indices.len(), dup.surfaces[0]);
    cases.push(("duplicates and degenerates", dup));
    // Inconsistent winding: every other triangle of a grid flipped.
    let mut mixed = grid(4, 4, |i, _| f64::from(i).sin(), |_, _| false);
    for (k, t) in mixed.indices.iter_mut().enumerate() {
        if k % 3 == 0 {
            t.swap(1, 2);
        }
    }
    cases.push(("inconsistent winding", mixed));
    // A Möbius strip (not orientable).
    let m = 24u32;
    let mut positions = Vec::new();
    for i in 0..m {
        let a = std::f64::consts::TAU * f64::from(i) / f64::from(m);
        let (s, c) = (a.sin(), a.cos());
        let tw = a / 2.0;
        for w in [-0.2, 0.2] {
            let r = 1.0 + w * tw.cos();
            positions.push(DVec3::new(r * c, r * s, w * tw.sin()));
        }
    }
    let mut indices = Vec::new();
    for i in 0..m {
        let (a, b) = (2 * i, 2 * i + 1);
        let (c, d) = if i + 1 == m {
            (1, 0)
        } else {
            (2 * i + 2, 2 * i + 3)
        };
        indices.push([a, c, d]);
        indices.push([a, d, b]);
    }
    cases.push(("moebius", Mesh::new(positions, indices)));
    // A zero-area sliver in a fan (collinear corners), and a triangle of collinear points.
    let mut sliver = card();
    sliver.positions.push(DVec3::new(0.5, 0.0, 0.0));
    sliver.indices.push([0, 4, 1]);
    sliver
        .positions
        .extend([DVec3::splat(3.0), DVec3::splat(4.0), DVec3::splat(5.0)]);
    sliver.indices.push([5, 6, 7]);
    sliver
        .surfaces
        .resize(sliver.indices.len(), sliver.surfaces[0]);
    cases.push(("slivers", sliver));
    for (name, mesh) in cases {
        for opts in [centered(), inward()] {
            let (out, stats) = thicken_with_stats(&mesh, 0.05, &opts).unwrap();
            check(name, &out);
            eprintln!("{name}: {stats:?}");
        }
    }
}

// --- errors --------------------------------------------------------------------------

#[test]
fn bad_thickness_and_options_are_typed_errors() {
    for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            thicken(&card(), t, &centered()),
            Err(ShellError::InvalidThickness(_))
        ));
    }
    assert!(matches!(
        thicken(&card(), 0.1, &centered().with_max_stretch(0.5)),
        Err(ShellError::InvalidOption { .. })
    ));
    assert!(matches!(
        thicken(&card(), 0.1, &centered().with_max_offset_edge_ratio(-1.0)),
        Err(ShellError::InvalidOption { .. })
    ));
    let mut nan = card();
    nan.positions[1].z = f64::NAN;
    assert!(matches!(
        thicken(&nan, 0.1, &centered()),
        Err(ShellError::Mesh(_))
    ));
    assert!(matches!(
        thicken(&Mesh::default(), 0.1, &centered()),
        Err(ShellError::Mesh(_))
    ));
}

// --- property tests ------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48), failure_persistence: None, ..ProptestConfig::default() })]

    /// Random height-field grids with random holes, thin strips and rotated cards: the
    /// output is closed and outward; flat ones have volume area × thickness.
    #[test]
    fn random_open_surfaces_thicken_to_closed_plates(
        seed in any::<u64>(),
        nx in 1u32..7,
        ny in 1u32..7,
        flat in any::<bool>(),
        inward_side in any::<bool>(),
        log_t in -3.0f64..-1.0,
    ) {
        let mut rng = Rng::new(seed);
        let heights: Vec<f64> = (0..(nx + 1) * (ny + 1)).map(|_| rng.range(-0.3, 0.3)).collect();
        let holes: Vec<bool> = (0..nx * ny).map(|_| rng.next_f64() < 0.25).collect();
        let mut g = grid(
            nx,
            ny,
            |i, j| if flat { 0.0 } else { heights[(j * (nx + 1) + i) as usize] },
            |i, j| holes[(j * nx + i) as usize],
        );
        if g.indices.is_empty() {
            g = card();
        }
        let g = rotated(&g, rng.rotation(), DVec3::new(rng.range(-50.0, 50.0), 0.0, 3.0));
        let t = 10f64.powf(log_t);
        let opts = if inward_side { inward() } else { centered() };
        let (out, stats) = thicken_with_stats(&g, t, &opts).unwrap();
        check_closed_manifold(&out).map_err(TestCaseError::fail)?;
        check_oriented_outward(&out).map_err(TestCaseError::fail)?;
        if flat {
            // Exact to rounding, unless copies at a pinched vertex (holes touching at a
            // corner) were moved apart (by up to 1e-3 of the thickness, within the plane)
            // or offsets were clamped.
            let moved = stats.nudged + stats.clamped + stats.split_vertices > 0;
            let tol = if moved { 1e-3 } else { 1e-8 };
            let (v, expected) = (volume(&out), g.area() * t);
            prop_assert!((v - expected).abs() < tol * expected, "{} vs {}", v, expected);
        }
    }
}

// --- real files ----------------------------------------------------------------------

/// Every mesh file of the folders the shell mode is for.
fn real_files() -> Vec<std::path::PathBuf> {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: shared data not found");
        return Vec::new();
    };
    let mut files = Vec::new();
    for sub in ["trees", "city", "problem"] {
        let Ok(entries) = std::fs::read_dir(dir.join(sub)) else {
            eprintln!("skipping {sub}: not found");
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if io::Format::from_path(&p).is_some() {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// The thickness used for a node: 5 % of its mean edge length (thin next to its
/// features, so the offset does not fold over), at least 1e-6 of its size.
fn thickness_for(mesh: &Mesh) -> f64 {
    let mut sum = 0.0;
    let mut count = 0usize;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle(t);
        sum += a.distance(b) + b.distance(c) + c.distance(a);
        count += 3;
    }
    let (lo, hi) = mesh.bounds().unwrap();
    (0.05 * sum / count as f64).max(1e-6 * (hi - lo).length())
}

#[test]
fn real_meshes_thicken_to_closed_outward_manifolds() {
    for path in real_files() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let nodes = io::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (mut tris, mut bands, mut nudged, mut splits, mut failures) = (0, 0, 0, 0, 0);
        for node in &nodes {
            let t = thickness_for(&node.mesh);
            match thicken_with_stats(&node.mesh, t, &centered()) {
                Ok((out, stats)) => {
                    check(&format!("{name}/{}", node.name), &out);
                    tris += out.triangle_count();
                    bands += stats.band_sides;
                    nudged += stats.nudged;
                    splits += stats.split_vertices;
                }
                Err(ShellError::NoSurface) => failures += 1,
                Err(e) => panic!("{name}/{}: {e}", node.name),
            }
        }
        eprintln!(
            "{name}: {} nodes → {tris} triangles, {bands} band sides, {splits} split vertices, \
             {nudged} nudged, {failures} nodes without a surface",
            nodes.len()
        );
    }
}

/// Minimal reproduction of the cutter's limit with hollow shells: a box thickened inward
/// is two nested closed surfaces (outer outward, inner reversed), closed and oriented
/// (checked above), but the cutter caps each connected component on its own by that
/// component's winding number, so the reversed inner surface (winding −1 inside) gets no
/// caps and the fragments it passes through are open. Expected: closed fragments whose
/// volumes add up to `1000 − 9.4³`. Needs the caps to use the winding number of all
/// components together (or nested components grouped) in `clip/caps.rs`.
#[test]
fn hollow_box_shell_fractures_into_closed_fragments() {
    let b = primitives::box_at(DVec3::ZERO, DVec3::splat(10.0));
    let shell = thicken(&b, 0.3, &inward()).unwrap();
    let pattern = Pattern::concrete(32, 7, SitePacking::Uniform).unwrap();
    let placement = Placement::random(7, DVec3::splat(5.0), 6.0);
    let set = Fracturer::new()
        .fracture(&shell, &pattern, &placement, &FractureOptions::default())
        .unwrap();
    for f in &set.fragments {
        check_closed_manifold(&f.mesh).unwrap_or_else(|e| panic!("cell {}: {e}", f.cell));
    }
    let total: f64 = set.fragments.iter().map(|f| f.mass.volume).sum();
    assert!((total - (1000.0 - 9.4f64.powi(3))).abs() < 1e-9, "{total}");
}

#[test]
fn thickened_real_meshes_fracture_into_closed_fragments() {
    // Each node is one object (a building, a road, a tree's branches or leaves), thickened
    // and fractured on its own, the blast at its centre spanning half its size.
    //
    // Two kinds of node are known to fail, for reasons in the cutter, and are counted
    // (and listed with --nocapture) instead of failing the test:
    // - hollow: the input has closed pieces, which become two nested surfaces; the cutter
    //   caps components one by one (`bug_hollow_box_shell_fractures_into_open_fragments`);
    // - self-intersecting: the thick mesh intersects itself (input parts that cross, or
    //   an offset folding at features smaller than the thickness) and the cutter reports
    //   cap failures, its documented limit.
    // Every other node must give closed fragments adding up to its volume (1e-6).
    //
    // Thickening a whole file as one object is not checked here: where nodes share faces
    // (the stacked storeys of `three_story_building_nonindexed.glb`) or meet along edges
    // (the Delft ground polygons at every wall foot), the output is closed and oriented
    // for the testkit, which welds by exact position, but a few copies end up closer than
    // the cutter's weld grid (2^-24 blast radii) and the cutter sees non-manifold edges.
    //
    // Nodes that fail for reasons not yet diagnosed are pinned by name, so that a new
    // failure, or one of these starting to pass, fails the test:
    // - a Delft PlantCover polygon whose fragments hold triangles repeating a position
    //   (no cap failure; maybe the cutter's vertex-on-a-cell-plane case);
    // - the three storeys of `three_story_building_nonindexed.glb` (overlapping boxes
    //   with duplicate faces per node): the cutter finds 2 non-manifold edges after its
    //   grid weld;
    // - `eztree_bush_1.glb/branches`: fragments with non-manifold edges, no cap failure.
    const UNDIAGNOSED: [&str; 6] = [
        "delft_lod1_tile.glb/PlantCover/b2c16cf36-2d29-11e6-9a38-393caa90be70",
        "delft.city.json/PlantCover/b2c16cf36-2d29-11e6-9a38-393caa90be70",
        "three_story_building_nonindexed.glb/floor_0",
        "three_story_building_nonindexed.glb/floor_1",
        "three_story_building_nonindexed.glb/floor_2",
        "eztree_bush_1.glb/branches",
    ];
    let pattern = Pattern::concrete(32, 7, SitePacking::Uniform).unwrap();
    let mut fracturer = Fracturer::new();
    let mut failures: Vec<String> = Vec::new();
    let mut undiagnosed: Vec<String> = Vec::new();
    let (mut passed, mut hollow, mut crossing) = (0, 0, 0);
    for path in real_files() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (mut fragments, mut worst, mut nodes) = (0, 0.0f64, 0);
        for node in io::load(&path).unwrap() {
            let Ok((thick, shell)) =
                thicken_with_stats(&node.mesh, thickness_for(&node.mesh), &centered())
            else {
                continue;
            };
            let label = format!("{name}/{}", node.name);
            let (lo, hi) = thick.bounds().unwrap();
            let placement = Placement::random(7, (lo + hi) * 0.5, 0.25 * (hi - lo).length());
            let mut problems: Vec<String> = Vec::new();
            let mut cap_failures = 0;
            match fracturer.fracture(&thick, &pattern, &placement, &FractureOptions::default()) {
                Err(e) => problems.push(e.to_string()),
                Ok(set) => {
                    cap_failures = fracturer.last_stats().cap_failures;
                    for f in &set.fragments {
                        if let Err(e) = check_closed_manifold(&f.mesh) {
                            problems.push(format!("cell {}: {e}", f.cell));
                        }
                    }
                    let total: f64 = set.fragments.iter().map(|f| f.mass.volume).sum();
                    let expected = thick.signed_volume();
                    let rel = (total - expected).abs() / expected.abs();
                    if rel >= 1e-6 {
                        problems.push(format!("volume {total} vs {expected}"));
                    }
                    worst = worst.max(rel);
                    fragments += set.fragments.len();
                }
            }
            nodes += 1;
            if problems.is_empty() {
                passed += 1;
            } else if shell.closed_pieces > 0 {
                hollow += 1;
                eprintln!(
                    "known (hollow, {} closed pieces) {label}: {}",
                    shell.closed_pieces, problems[0]
                );
            } else if cap_failures > 0 {
                crossing += 1;
                eprintln!(
                    "known (self-intersecting, {cap_failures} cap failures) {label}: {}",
                    problems[0]
                );
            } else if UNDIAGNOSED.contains(&label.as_str()) {
                eprintln!("known (undiagnosed) {label}: {}", problems[0]);
                undiagnosed.push(label);
            } else {
                failures.push(format!("{label}: {}", problems.join("; ")));
            }
        }
        eprintln!("{name}: {nodes} nodes → {fragments} fragments, worst volume error {worst:.1e}");
    }
    eprintln!(
        "{passed} nodes passed, {hollow} known hollow, {crossing} known self-intersecting, \
         {} undiagnosed, {} failed",
        undiagnosed.len(),
        failures.len()
    );
    for f in &failures {
        eprintln!("FAIL {f}");
    }
    assert!(
        failures.is_empty(),
        "{} nodes failed (listed above)",
        failures.len()
    );
    if data_dir().is_some() {
        assert_eq!(
            undiagnosed.len(),
            UNDIAGNOSED.len(),
            "update UNDIAGNOSED: {undiagnosed:?}"
        );
    }
}
