//! The blast runtime on Rapier, on the built-in scene: what the demo does, checked.
//!
//! - no dynamic piece sinks into the terrain (with the ground as a plain triangle mesh,
//!   pieces pressed into it by the pile ended 1.8 m and 52 m below it): in every frame each vertex is at most
//!   [`LANDING_TOLERANCE`] below `World::ground_height_at` (a heavy piece landing fast), and
//!   at the end, the pieces at rest, at most [`REST_TOLERANCE`];
//! - pieces released by support fall (their height drops) and come to rest above the ground;
//! - the same scenario gives bit-identical poses.
//!
//! Index: `pieces_never_sink_into_terrain` (as the demo runs: one hull per piece),
//! `pieces_with_decompositions_never_sink_into_terrain`, `released_by_support_fall_and_rest`,
//! `same_scenario_same_poses`.

use glam::DVec3;
use shardfall::backend::PhysicsBackend;
use shardfall::blast::{
    run_scenario, PieceKind, PieceState, Release, Scenario, World, WorldOptions,
};
use shardfall::lifecycle::LifecycleOptions;
use shardfall::scene::default::{default_blasts, default_scene, DefaultSceneOptions};
use shardfall_rapier::{RapierBackend, RapierOptions};

/// How far (m) a vertex may lie below the terrain in any frame: the penetration a heavy
/// piece landing at speed has for a frame or two before the contact pushes it back.
const LANDING_TOLERANCE: f64 = 0.15;
/// How far (m) a vertex may lie below the terrain at the end, the pieces at rest:
/// Rapier's contact slop.
const REST_TOLERANCE: f64 = 0.02;

fn world() -> World {
    let options = DefaultSceneOptions::default();
    let mut world = World::new(default_scene(&options), WorldOptions::default()).unwrap();
    world.prepare().unwrap();
    world
}

/// The backend as `shardfall demo` and `simulate` make it: one hull per piece.
fn demo_backend() -> RapierBackend {
    let mut options = RapierOptions::default();
    options.decomposition = false;
    RapierBackend::new(options)
}

fn scenario(seconds: f64) -> Scenario {
    let mut blasts = default_blasts(&DefaultSceneOptions::default());
    blasts.retain(|b| b.time < seconds);
    Scenario {
        seconds,
        fps: 60.0,
        blasts,
        lifecycle: LifecycleOptions::default(),
        seed: Some(7),
    }
}

/// The deepest a live piece's vertex lies below the terrain, with the piece's id.
fn deepest(world: &World, backend: &dyn PhysicsBackend) -> Option<(f64, u32)> {
    let mut worst: Option<(f64, u32)> = None;
    for p in world.pieces().filter(|p| p.state == PieceState::Dynamic) {
        let Some(pose) = backend.pose(p.id) else {
            continue;
        };
        for v in &p.mesh.positions {
            let w = pose.apply(*v);
            if let Some(h) = world.ground_height_at(w) {
                let depth = h - w.y;
                if worst.is_none_or(|(d, _)| depth > d) {
                    worst = Some((depth, p.id));
                }
            }
        }
    }
    worst
}

#[test]
fn pieces_never_sink_into_terrain() {
    never_sinks(demo_backend());
}

#[test]
fn pieces_with_decompositions_never_sink_into_terrain() {
    never_sinks(RapierBackend::default());
}

fn never_sinks(mut backend: RapierBackend) {
    let mut world = world();
    world.attach(&mut backend);
    let mut worst = (f64::NEG_INFINITY, 0, 0);
    let scenario = scenario(6.0);
    run_scenario(
        &mut world,
        &mut backend,
        &scenario,
        &mut |w, b, frame, _| {
            if let Some((depth, id)) = deepest(w, b) {
                if depth > worst.0 {
                    worst = (depth, id, frame);
                }
            }
        },
    )
    .unwrap();
    let (depth, id, frame) = worst;
    assert!(
        depth < LANDING_TOLERANCE,
        "piece {id} is {depth:.3} m below the terrain at frame {frame}"
    );
    if let Some((depth, id)) = deepest(&world, &backend) {
        assert!(
            depth < REST_TOLERANCE,
            "piece {id} ends {depth:.3} m below the terrain"
        );
    }
}

#[test]
fn released_by_support_fall_and_rest() {
    let mut world = world();
    let mut backend = demo_backend();
    // Height of every piece released by support when it was released.
    let mut start: std::collections::BTreeMap<u32, f64> = Default::default();
    // The crater, the tower and the first tree; then 7 s for the tower's top to come down.
    let mut scenario = scenario(10.0);
    scenario.blasts.retain(|b| b.time < 4.0);
    run_scenario(&mut world, &mut backend, &scenario, &mut |w, b, _, _| {
        for p in w.pieces() {
            if p.released == Some(Release::Support) && p.kind == PieceKind::Solid {
                start
                    .entry(p.id)
                    .or_insert_with(|| centre_height(p.mass.centroid, b.pose(p.id)));
            }
        }
    })
    .unwrap();
    assert!(
        start.len() >= 3,
        "the tower's top and the tree's crown are released by support: {start:?}"
    );
    let mut resting = 0;
    let mut alive = 0;
    for (id, y0) in &start {
        let Some(p) = world.piece(*id) else {
            continue; // expired
        };
        alive += 1;
        let pose = backend.pose(*id);
        let y = centre_height(p.mass.centroid, pose);
        assert!(
            y < y0 - 0.5,
            "piece {id} released at {y0:.2} m is still at {y:.2} m"
        );
        let (v, _) = backend.velocity(*id).unwrap_or_default();
        if backend.is_sleeping(*id) || v.length() < 0.5 {
            resting += 1;
        }
        let centre = pose.map_or(p.mass.centroid, |pose| pose.apply(p.mass.centroid));
        let ground = world.ground_height_at(centre).expect("on the tile");
        assert!(
            y > ground,
            "piece {id}'s centre ended at {y:.2} m, the ground is at {ground:.2} m"
        );
    }
    assert!(alive >= 3, "released pieces outlive the run: {alive}");
    assert!(
        resting * 5 >= alive * 4,
        "{resting} of {alive} released pieces are at rest (asleep or slower than 0.5 m/s)"
    );
}

fn centre_height(centroid: DVec3, pose: Option<shardfall::backend::Pose>) -> f64 {
    pose.map_or(centroid.y, |pose| pose.apply(centroid).y)
}

#[test]
fn same_scenario_same_poses() {
    let run = || {
        let mut world = world();
        let mut backend = demo_backend();
        world.attach(&mut backend);
        run_scenario(
            &mut world,
            &mut backend,
            &scenario(3.0),
            &mut |_, _, _, _| {},
        )
        .unwrap();
        world
            .pieces()
            .filter_map(|p| backend.pose(p.id).map(|pose| (p.id, pose)))
            .map(|(id, pose)| {
                let r = pose.rotation.to_array().map(f64::to_bits);
                let t = pose.translation.to_array().map(f64::to_bits);
                (id, r, t)
            })
            .collect::<Vec<_>>()
    };
    let a = run();
    assert!(!a.is_empty());
    assert_eq!(a, run());
}
