//! Invariants of `RapierBackend` as the blast runtime relies on them:
//!
//! - pose convention: a body added at `Pose::IDENTITY` reads back as the identity, and
//!   `pose.apply(rest point)` is where that point of the piece is now;
//! - contacts: dropped pieces fall, come to rest *on* static trimeshes (never sunk below the
//!   top by more than a centimetre), stacks settle without exploding, and bodies sleep;
//! - mass properties come from the core, not from Rapier: `Δv = J/m`, `Δω = I⁻¹ (r × J)`;
//! - `remove` forgets a body; concave pieces get a decomposition, debris a single hull;
//! - determinism: the same calls give bit-identical poses;
//! - pieces from shardfall's own fracture settle on the ground without sinking or flying off;
//! - large (UTM-scale) coordinates behave like small ones.
//!
//! Index: `identity_pose_reads_back`, `dropped_box_rests_on_ground_and_sleeps`,
//! `stack_of_three_settles`, `core_mass_sets_velocity_change`, `off_centre_impulse_spins`,
//! `removed_bodies_are_gone`, `concave_piece_gets_decomposition`, `same_calls_same_poses`,
//! `fractured_box_settles_on_ground`, `far_from_origin_rests_like_near`,
//! `fractured_pile_falls_asleep` (≥ 90 % of a fractured box's pieces asleep after 6 s),
//! `box_dropped_from_5_m_never_sinks` (checked every step),
//! `heavy_stack_on_a_ground_sheet_never_sinks_through` (an open sheet added as ground),
//! `debris_passes_through_debris_but_not_the_ground`,
//! `hulls_overlapping_when_made_separate_instead_of_exploding` (a U and the block in its
//! hollow stay put with the overlap filter, are pushed apart without it),
//! `resting_pieces_freeze_and_thaw_when_disturbed`.

use glam::{DMat3, DQuat, DVec3};
use shardfall::backend::{DynamicBody, PhysicsBackend, Pose};
use shardfall::mesh::primitives::{box_at, cuboid, union_of_disjoint};
use shardfall::mesh::Mesh;
use shardfall::prelude::*;
use shardfall_rapier::{RapierBackend, RapierOptions};
use shardfall_testkit::fixtures::ground_sheet;

const DT: f64 = 1.0 / 60.0;
const DENSITY: f64 = 2400.0;

/// A 40 m × 40 m ground slab whose top is at `y = top`, centred on `(x, z)`.
fn ground_at(centre: DVec3) -> Mesh {
    box_at(
        centre + DVec3::new(-20.0, -1.0, -20.0),
        centre + DVec3::new(20.0, 0.0, 20.0),
    )
}

/// Adds `mesh` as a dynamic body at rest, with concrete mass properties from the core.
fn add_piece(physics: &mut RapierBackend, id: u32, mesh: &Mesh, pose: Pose, debris: bool) {
    let mass = MassProperties::of_mesh(mesh, DENSITY);
    physics.add_dynamic(DynamicBody {
        id,
        mesh,
        mass: mass.mass,
        centre_of_mass: mass.centroid,
        inertia: mass.inertia,
        pose,
        linear_velocity: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        debris,
    });
}

/// Lowest height of the piece's vertices where it is now.
fn lowest(physics: &RapierBackend, id: u32, mesh: &Mesh) -> f64 {
    let pose = physics.pose(id).expect("body exists");
    mesh.positions
        .iter()
        .map(|p| pose.apply(*p).y)
        .fold(f64::INFINITY, f64::min)
}

fn speed(physics: &RapierBackend, id: u32) -> f64 {
    physics.velocity(id).map_or(0.0, |(v, _)| v.length())
}

fn no_gravity() -> RapierOptions {
    let mut options = RapierOptions::default();
    options.gravity = 0.0;
    options
}

#[test]
fn identity_pose_reads_back() {
    let mut physics = RapierBackend::default();
    // Far from the origin, off-centre, so the COM offset is not trivially zero.
    let mesh = box_at(DVec3::new(3.0, 7.0, -2.0), DVec3::new(3.5, 9.0, -1.2));
    add_piece(&mut physics, 1, &mesh, Pose::IDENTITY, false);
    let pose = physics.pose(1).unwrap();
    assert!(pose.translation.length() < 1e-6, "{pose:?}");
    assert!(pose.rotation.angle_between(DQuat::IDENTITY) < 1e-6);

    // A moved pose reads back too.
    let moved = Pose {
        rotation: DQuat::from_rotation_z(0.3),
        translation: DVec3::new(1.0, 2.0, 3.0),
    };
    add_piece(&mut physics, 2, &mesh, moved, false);
    let back = physics.pose(2).unwrap();
    assert!((back.translation - moved.translation).length() < 1e-6);
    assert!(back.rotation.angle_between(moved.rotation) < 1e-6);

    physics.add_static(3, &mesh, moved);
    let back = physics.pose(3).unwrap();
    assert!((back.translation - moved.translation).length() < 1e-6);
}

#[test]
fn dropped_box_rests_on_ground_and_sleeps() {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let cube = cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 5.5, 0.0));
    add_piece(&mut physics, 1, &cube, Pose::IDENTITY, false);

    let start = lowest(&physics, 1, &cube);
    let mut min_seen = start;
    let mut asleep_at = None;
    for step in 0..300 {
        physics.step(DT);
        let low = lowest(&physics, 1, &cube);
        min_seen = min_seen.min(low);
        if step == 30 {
            assert!(low < start - 1.0, "falls: {low} from {start}");
        }
        if asleep_at.is_none() && physics.is_sleeping(1) {
            asleep_at = Some(step);
        }
    }
    let low = lowest(&physics, 1, &cube);
    assert!(min_seen > -0.01, "never sinks below the ground: {min_seen}");
    assert!((-0.01..0.03).contains(&low), "rests on the ground: {low}");
    assert!(asleep_at.is_some(), "sleeps within 5 s");
}

#[test]
fn stack_of_three_settles() {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let cubes: Vec<Mesh> = (0..3)
        .map(|i| {
            cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 0.501 + 1.001 * i as f64, 0.0))
        })
        .collect();
    for (i, cube) in cubes.iter().enumerate() {
        add_piece(&mut physics, i as u32 + 1, cube, Pose::IDENTITY, false);
    }
    let mut max_speed: f64 = 0.0;
    for _ in 0..240 {
        physics.step(DT);
        for id in 1..=3 {
            max_speed = max_speed.max(speed(&physics, id));
        }
    }
    assert!(max_speed < 0.5, "no explosion: {max_speed} m/s");
    let heights: Vec<f64> = (1..=3)
        .map(|id| lowest(&physics, id, &cubes[id as usize - 1]))
        .collect();
    for (i, h) in heights.iter().enumerate() {
        assert!((h - i as f64).abs() < 0.05, "box {i} at {h}");
    }
    assert!(heights[0] < heights[1] && heights[1] < heights[2]);
}

#[test]
fn core_mass_sets_velocity_change() {
    let mut physics = RapierBackend::new(no_gravity());
    let cube = cuboid(DVec3::splat(0.5));
    let far = cube.clone().translated(DVec3::new(100.0, 0.0, 0.0));
    for (id, mesh, mass) in [(1, &cube, 5000.0), (2, &far, 2.0)] {
        // Same geometry, very different masses: Rapier must not recompute them.
        let unit = MassProperties::of_mesh(mesh, 1.0);
        physics.add_dynamic(DynamicBody {
            id,
            mesh,
            mass,
            centre_of_mass: unit.centroid,
            inertia: unit.inertia * mass,
            pose: Pose::IDENTITY,
            linear_velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            debris: false,
        });
    }
    let j = DVec3::new(10.0, 0.0, 0.0);
    physics.apply_impulse(1, j, DVec3::ZERO);
    physics.apply_impulse(2, j, DVec3::new(100.0, 0.0, 0.0));
    physics.step(DT);
    for (id, mass) in [(1, 5000.0), (2, 2.0)] {
        let (v, w) = physics.velocity(id).unwrap();
        let expected = 10.0 / mass;
        assert!(
            (v.x - expected).abs() < 0.01 * expected,
            "body {id}: {v} vs {expected}"
        );
        assert!(w.length() < 1e-9);
    }
}

#[test]
fn off_centre_impulse_spins() {
    let mut physics = RapierBackend::new(no_gravity());
    let slab = box_at(DVec3::new(-1.0, -0.25, -0.5), DVec3::new(1.0, 0.25, 0.5));
    let mass = MassProperties::of_mesh(&slab, DENSITY);
    add_piece(&mut physics, 1, &slab, Pose::IDENTITY, false);
    let j = DVec3::new(0.0, 100.0, 0.0);
    let point = DVec3::new(0.9, 0.0, 0.0);
    physics.apply_impulse(1, j, point);
    assert!(!physics.is_sleeping(1));
    physics.step(DT);
    let (v, w) = physics.velocity(1).unwrap();
    let expected_w = mass.inertia.inverse() * (point - mass.centroid).cross(j);
    assert!(w.z > 0.1, "spins about +z: {w}");
    assert!(
        (w - expected_w).length() < 0.01 * expected_w.length(),
        "{w} vs {expected_w}"
    );
    assert!((v.y - 100.0 / mass.mass).abs() < 0.01 * 100.0 / mass.mass);
}

#[test]
fn removed_bodies_are_gone() {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let cube = cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 2.0, 0.0));
    add_piece(&mut physics, 1, &cube, Pose::IDENTITY, false);
    add_piece(
        &mut physics,
        2,
        &cube.clone().translated(DVec3::X * 3.0),
        Pose::IDENTITY,
        true,
    );
    physics.step(DT);
    assert_eq!(physics.counters().bodies, 3);
    assert_eq!(physics.counters().colliders, 3);

    physics.remove(1);
    physics.remove(0);
    physics.remove(99);
    assert!(physics.pose(1).is_none() && physics.velocity(1).is_none());
    assert!(physics.pose(0).is_none());
    assert!(!physics.is_sleeping(1));
    let c = physics.counters();
    assert_eq!((c.bodies, c.colliders, c.dynamic_bodies), (1, 1, 1));
    physics.step(DT);
    assert!(physics.pose(2).is_some());
    assert_eq!(physics.ids().collect::<Vec<_>>(), vec![2]);
}

#[test]
fn concave_piece_gets_decomposition() {
    let mut physics = RapierBackend::default();
    // An L: hull volume / volume ≈ 1.64.
    let l = union_of_disjoint(&[
        box_at(DVec3::ZERO, DVec3::new(2.0, 0.5, 0.5)),
        box_at(DVec3::new(0.0, 0.5, 0.0), DVec3::new(0.5, 2.0, 0.5)),
    ]);
    add_piece(&mut physics, 1, &l, Pose::IDENTITY, false);
    add_piece(
        &mut physics,
        2,
        &l.clone().translated(DVec3::X * 5.0),
        Pose::IDENTITY,
        true,
    );
    add_piece(
        &mut physics,
        3,
        &cuboid(DVec3::ONE).translated(DVec3::X * 10.0),
        Pose::IDENTITY,
        false,
    );
    let c = physics.counters();
    assert_eq!(c.decompositions, 1, "{c:?}");
    assert_eq!(c.hulls, 2, "debris and the convex box keep one hull: {c:?}");
    assert_eq!(c.mass_fallbacks, 0);
}

/// Ground, a few rotated boxes falling onto each other, and fracture pieces.
fn scene_run(steps: usize) -> Vec<(u32, Pose)> {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    for i in 0..6u32 {
        let cube = cuboid(DVec3::new(0.4, 0.3, 0.2)).translated(DVec3::new(
            0.3 * f64::from(i % 2),
            1.0 + 0.8 * f64::from(i),
            -0.2 * f64::from(i % 3),
        ));
        let pose = Pose::about(
            cube.bounds().map(|(lo, hi)| (lo + hi) * 0.5).unwrap(),
            DVec3::new(0.0, 1.0 + 0.8 * f64::from(i), 0.0),
            DQuat::from_euler(glam::EulerRot::XYZ, 0.3 * f64::from(i), 0.2, 0.1),
        );
        add_piece(&mut physics, i + 1, &cube, pose, i % 2 == 0);
    }
    for (i, f) in fracture_box(DVec3::new(3.0, 1.5, 0.0), 12, 3)
        .iter()
        .enumerate()
    {
        add_fragment(&mut physics, 100 + i as u32, f, f.mass.volume < 0.01);
    }
    physics.apply_impulse(3, DVec3::new(5.0, 0.0, 1.0), DVec3::new(0.1, 2.0, 0.0));
    for _ in 0..steps {
        physics.step(DT);
    }
    physics
        .ids()
        .map(|id| (id, physics.pose(id).unwrap()))
        .collect()
}

fn bits(pose: &Pose) -> [u64; 7] {
    let q = pose.rotation;
    let t = pose.translation;
    [q.x, q.y, q.z, q.w, t.x, t.y, t.z].map(f64::to_bits)
}

#[test]
fn same_calls_same_poses() {
    let a = scene_run(200);
    let b = scene_run(200);
    assert_eq!(a.len(), b.len());
    for ((ia, pa), (ib, pb)) in a.iter().zip(&b) {
        assert_eq!(ia, ib);
        assert_eq!(bits(pa), bits(pb), "body {ia}");
    }
    // And the bodies did move.
    assert!(a.iter().any(|(_, p)| p.translation.length() > 0.5));
}

/// Fragments of a 1 m box centred at `centre`, `cells` cells.
fn fracture_box(centre: DVec3, cells: usize, seed: u64) -> Vec<Fragment> {
    let mesh = cuboid(DVec3::splat(0.5)).translated(centre);
    let pattern = Pattern::concrete(cells, seed, SitePacking::Uniform).unwrap();
    let placement = Placement::random(seed, centre + DVec3::new(0.1, 0.0, -0.2), 0.8);
    let mut fracturer = Fracturer::new();
    fracturer
        .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
        .unwrap()
        .fragments
}

fn add_fragment(physics: &mut RapierBackend, id: u32, f: &Fragment, debris: bool) {
    let mass = f.mass.with_density(DENSITY);
    physics.add_dynamic(DynamicBody {
        id,
        mesh: &f.mesh,
        mass: mass.mass,
        centre_of_mass: mass.centroid,
        inertia: mass.inertia,
        pose: Pose::IDENTITY,
        linear_velocity: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        debris,
    });
}

#[test]
fn fractured_box_settles_on_ground() {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let fragments = fracture_box(DVec3::new(0.0, 1.5, 0.0), 24, 7);
    assert!(fragments.len() > 10);
    for (i, f) in fragments.iter().enumerate() {
        add_fragment(&mut physics, i as u32 + 1, f, f.mass.volume < 0.01);
    }
    // Transient penetration while the pile collapses is Rapier's soft contact at work; what
    // must hold is where the pieces end up.
    for _ in 0..240 {
        physics.step(DT);
    }
    for (i, f) in fragments.iter().enumerate() {
        let id = i as u32 + 1;
        let low = lowest(&physics, id, &f.mesh);
        // Rapier's contacts are soft (a pile presses its bottom pieces ~1 cm in).
        assert!(low > -0.02, "piece {id} below the ground: {low}");
        let pose = physics.pose(id).unwrap();
        let centre = pose.apply(f.mass.centroid);
        assert!(centre.length() < 5.0, "piece {id} flew away to {centre}");
        assert!(
            physics.is_sleeping(id) || speed(&physics, id) < 1.0,
            "piece {id} still at {} m/s",
            speed(&physics, id)
        );
    }
    let c = physics.counters();
    assert_eq!(c.dynamic_bodies, fragments.len());
    assert_eq!(c.without_collider + c.mass_fallbacks, 0, "{c:?}");
}

/// Where a cube dropped 2 m onto a ground slab around `origin` comes to rest, relative to
/// `origin`.
fn drop_near(origin: DVec3) -> (DVec3, f64) {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(origin), Pose::IDENTITY);
    let cube = cuboid(DVec3::splat(0.5)).translated(origin + DVec3::new(0.0, 2.5, 0.0));
    add_piece(&mut physics, 1, &cube, Pose::IDENTITY, false);
    for _ in 0..240 {
        physics.step(DT);
    }
    let pose = physics.pose(1).unwrap();
    let centre = pose.apply(origin + DVec3::new(0.0, 2.5, 0.0)) - origin;
    (centre, lowest(&physics, 1, &cube) - origin.y)
}

#[test]
fn far_from_origin_rests_like_near() {
    // UTM-like coordinates: 500 km east, 4 000 km north.
    let (far, far_low) = drop_near(DVec3::new(5.0e5, 120.0, 4.0e6));
    let (near, near_low) = drop_near(DVec3::ZERO);
    assert!(
        (-0.01..0.03).contains(&far_low),
        "rests on the far ground: {far_low}"
    );
    assert!((far - near).length() < 0.01, "far {far} vs near {near}");
    assert!((far_low - near_low).abs() < 0.005);
}

#[test]
fn bad_input_does_not_panic() {
    let mut physics = RapierBackend::default();
    let cube = cuboid(DVec3::splat(0.5));
    physics.add_dynamic(DynamicBody {
        id: 1,
        mesh: &cube,
        mass: f64::NAN,
        centre_of_mass: DVec3::ZERO,
        inertia: DMat3::ZERO,
        pose: Pose::IDENTITY,
        linear_velocity: DVec3::NAN,
        angular_velocity: DVec3::ZERO,
        debris: false,
    });
    physics.add_static(2, &Mesh::new(Vec::new(), Vec::new()), Pose::IDENTITY);
    let flat = Mesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::Z, DVec3::ONE.with_y(0.0)],
        vec![[0, 1, 2], [1, 3, 2]],
    );
    add_piece(&mut physics, 3, &flat, Pose::IDENTITY, true);
    physics.apply_impulse(1, DVec3::NAN, DVec3::ZERO);
    physics.step(f64::NAN);
    physics.step(DT);
    let c = physics.counters();
    assert_eq!(c.mass_fallbacks, 2, "{c:?}");
    assert_eq!(c.without_collider, 1, "{c:?}");
    assert_eq!(c.box_fallbacks, 1, "{c:?}");
    assert!(physics.pose(1).unwrap().translation.is_finite());
    assert!(physics.pose(3).unwrap().translation.is_finite());
}

#[test]
fn fractured_pile_falls_asleep() {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let fragments = fracture_box(DVec3::new(0.0, 1.5, 0.0), 100, 7);
    assert!(fragments.len() >= 60, "{}", fragments.len());
    for (i, f) in fragments.iter().enumerate() {
        add_fragment(&mut physics, i as u32 + 1, f, true);
    }
    for _ in 0..360 {
        physics.step(DT);
    }
    let asleep = (1..=fragments.len() as u32)
        .filter(|&id| physics.is_sleeping(id))
        .count();
    let c = physics.counters();
    assert_eq!(c.awake_bodies, fragments.len() - asleep, "{c:?}");
    assert!(
        asleep * 10 >= fragments.len() * 9,
        "{asleep} of {} asleep after 6 s",
        fragments.len()
    );
    for (i, f) in fragments.iter().enumerate() {
        let low = lowest(&physics, i as u32 + 1, &f.mesh);
        assert!(low > -0.02, "piece {} below the ground: {low}", i + 1);
    }
}

#[test]
fn box_dropped_from_5_m_never_sinks() {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let cube = cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 5.5, 0.0));
    add_piece(&mut physics, 1, &cube, Pose::IDENTITY, false);
    let mut fastest: f64 = 0.0;
    for step in 0..240 {
        physics.step(DT);
        fastest = fastest.max(speed(&physics, 1));
        let low = lowest(&physics, 1, &cube);
        assert!(low > -0.02, "step {step}: {low} below the ground top");
    }
    assert!(fastest > 9.0, "it fell 5 m: {fastest} m/s");
    let low = lowest(&physics, 1, &cube);
    assert!((-0.01..0.03).contains(&low), "rests on the ground: {low}");
    assert!(physics.is_sleeping(1));
}

#[test]
fn heavy_stack_on_a_ground_sheet_never_sinks_through() {
    // An open sheet added as ground (prisms below the surface) holds a falling steel stack.
    // (A plain triangle-mesh sheet holds this one too; what it does not hold is a pile of
    // fracture hulls: `tests/scene.rs` sank pieces 1.8 m and 52 m through one.)
    let mut physics = RapierBackend::default();
    physics.add_ground(0, &ground_sheet(20.0, 10), Pose::IDENTITY);
    let cubes: Vec<Mesh> = (0..6)
        .map(|i| {
            cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 0.5 + 1.2 * f64::from(i), 0.0))
        })
        .collect();
    for (i, cube) in cubes.iter().enumerate() {
        // Dense as steel: 7.8 t per cube.
        let mass = MassProperties::of_mesh(cube, 7800.0);
        physics.add_dynamic(DynamicBody {
            id: i as u32 + 1,
            mesh: cube,
            mass: mass.mass,
            centre_of_mass: mass.centroid,
            inertia: mass.inertia,
            pose: Pose::IDENTITY,
            linear_velocity: DVec3::new(0.0, -8.0, 0.0),
            angular_velocity: DVec3::ZERO,
            debris: false,
        });
    }
    for step in 0..300 {
        physics.step(DT);
        let low = lowest(&physics, 1, &cubes[0]);
        assert!(
            low > -0.1,
            "step {step}: the bottom cube is {low} m into the ground"
        );
    }
    let low = lowest(&physics, 1, &cubes[0]);
    assert!((-0.03..0.05).contains(&low), "rests on the sheet: {low}");
}

#[test]
fn debris_passes_through_debris_but_not_the_ground() {
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let low_box = cuboid(DVec3::splat(0.25)).translated(DVec3::new(0.0, 0.25, 0.0));
    let high_box = cuboid(DVec3::splat(0.25)).translated(DVec3::new(0.0, 1.5, 0.0));
    add_piece(&mut physics, 1, &low_box, Pose::IDENTITY, true);
    add_piece(&mut physics, 2, &high_box, Pose::IDENTITY, true);
    for _ in 0..120 {
        physics.step(DT);
    }
    // Both on the ground, one through the other.
    assert!(lowest(&physics, 1, &low_box).abs() < 0.03);
    assert!(lowest(&physics, 2, &high_box).abs() < 0.03);
    // Not debris: the upper box lands on the lower one.
    let mut physics = RapierBackend::default();
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    add_piece(&mut physics, 1, &low_box, Pose::IDENTITY, false);
    add_piece(&mut physics, 2, &high_box, Pose::IDENTITY, true);
    for _ in 0..120 {
        physics.step(DT);
    }
    let top = lowest(&physics, 2, &high_box);
    assert!(
        (0.47..0.53).contains(&top),
        "debris rests on a large piece: {top}"
    );
}

#[test]
fn hulls_overlapping_when_made_separate_instead_of_exploding() {
    // A U-shaped piece and a block in its hollow: the U's hull swallows the block.
    let a = union_of_disjoint(&[
        box_at(DVec3::new(0.0, 0.0, 0.0), DVec3::new(3.0, 0.5, 1.0)),
        box_at(DVec3::new(0.0, 0.5, 0.0), DVec3::new(0.5, 2.0, 1.0)),
        box_at(DVec3::new(2.5, 0.5, 0.0), DVec3::new(3.0, 2.0, 1.0)),
    ]);
    let b = box_at(DVec3::new(0.75, 0.75, 0.0), DVec3::new(2.25, 1.75, 1.0));
    let run = |ignore: bool| {
        let mut options = no_gravity();
        options.ignore_initial_overlaps = ignore;
        options.decomposition = false;
        let mut physics = RapierBackend::new(options);
        add_piece(&mut physics, 1, &a, Pose::IDENTITY, false);
        add_piece(&mut physics, 2, &b, Pose::IDENTITY, false);
        physics.step(DT);
        let pairs = physics.counters().overlapping_pairs;
        for _ in 0..30 {
            physics.step(DT);
        }
        (pairs, speed(&physics, 1).max(speed(&physics, 2)))
    };
    let (pairs, fastest) = run(true);
    assert_eq!(pairs, 1, "the interlocked hulls are one ignored pair");
    assert!(fastest < 1e-6, "left alone they stay put: {fastest} m/s");
    let (pairs, fastest) = run(false);
    assert_eq!(pairs, 0);
    assert!(
        fastest > 0.1,
        "without it the solver pushes them apart: {fastest} m/s"
    );
}

#[test]
fn resting_pieces_freeze_and_thaw_when_disturbed() {
    // Rapier's own sleep held off (100 s), so only freezing can stop them; the same 5 cm
    // neighbourhood as the defaults (0.0005 m/s × 100 s).
    let mut options = RapierOptions::default();
    options.time_until_sleep = 100.0;
    options.sleep_linear_threshold = 0.0005;
    options.freeze_after = 1.0;
    let mut physics = RapierBackend::new(options);
    physics.add_static(0, &ground_at(DVec3::ZERO), Pose::IDENTITY);
    let lower = cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 0.5, 0.0));
    let upper = cuboid(DVec3::splat(0.5)).translated(DVec3::new(0.0, 1.5, 0.0));
    let aside = cuboid(DVec3::splat(0.5)).translated(DVec3::new(5.0, 0.5, 0.0));
    add_piece(&mut physics, 1, &lower, Pose::IDENTITY, false);
    add_piece(&mut physics, 2, &upper, Pose::IDENTITY, false);
    add_piece(&mut physics, 3, &aside, Pose::IDENTITY, false);
    for _ in 0..120 {
        physics.step(DT);
    }
    assert_eq!(
        physics.counters().frozen_bodies,
        3,
        "{:?}",
        physics.counters()
    );
    assert!((1..=3).all(|id| physics.is_sleeping(id)));
    assert_eq!(physics.counters().awake_bodies, 0);
    // Taking the lower box away thaws the one resting on it: it falls to the ground.
    physics.remove(1);
    for _ in 0..90 {
        physics.step(DT);
    }
    let low = lowest(&physics, 2, &upper);
    assert!(low.abs() < 0.03, "the upper box fell to the ground: {low}");
    // The box aside stayed frozen; an impulse thaws and moves it.
    assert!(physics.is_sleeping(3));
    physics.apply_impulse(3, DVec3::new(0.0, 0.0, 2000.0), DVec3::new(5.0, 0.5, 0.0));
    physics.step(DT);
    assert!(speed(&physics, 3) > 0.5, "{}", speed(&physics, 3));
}
