//! The blast runtime's rules, one test each (issue: blast runtime):
//!
//! - a tower blown out in the middle drops its top through the support graph; a hit on a
//!   corner releases nothing by support;
//! - leaves are released whole: their triangle count is intact;
//! - only one LOD of a tree survives a blast;
//! - the second tree of a kind is a cache hit;
//! - the large-piece budget is never exceeded, after any blast or step;
//! - the same scenario and seed give the same bytes;
//! - volume is conserved by fracture and re-fracture while nothing expires;
//! - events mirror the state: every piece alive was announced, expired ones are gone;
//! - bad blasts, options and scenarios get their typed errors.

use glam::{DAffine3, DVec3};
use shardfall::backend::{BallisticBackend, PhysicsBackend};
use shardfall::blast::{
    run_scenario, Blast, BlastError, Event, PieceKind, PieceState, Release, Scenario,
    ScenarioError, World, WorldOptions,
};
use shardfall::lifecycle::LifecycleOptions;
use shardfall::mesh::io::glb_bytes;
use shardfall::mesh::{primitives, Mesh};
use shardfall::scene::{Lod, Scene, SceneObject, ScenePart, SourceMesh, TerrainInfo, TerrainType};
use shardfall_testkit::fixtures::ground_sheet;

fn building(name: &str, lo: DVec3, hi: DVec3) -> SceneObject {
    SceneObject::new(
        name,
        primitives::box_at(lo, hi),
        Some(TerrainInfo::new(TerrainType::Building)),
    )
}

fn world(objects: Vec<SceneObject>, options: WorldOptions) -> (World, BallisticBackend) {
    let w = World::new(Scene { objects }, options).unwrap();
    let mut b = BallisticBackend::new(DVec3::Y, 0.0);
    w.attach(&mut b);
    (w, b)
}

fn keep_all() -> WorldOptions {
    WorldOptions::default().with_lifecycle(LifecycleOptions::disabled())
}

/// A 3 × 30 × 3 m tower standing on y = 0.
fn tower() -> SceneObject {
    building(
        "tower",
        DVec3::new(-1.5, 0.0, -1.5),
        DVec3::new(1.5, 30.0, 1.5),
    )
}

#[test]
fn tower_blown_out_in_the_middle_drops_its_top() {
    let (mut w, mut b) = world(vec![tower()], keep_all().with_seed(3));
    let r = w
        .blast(&Blast::new(DVec3::new(0.0, 15.0, 0.0), 4.0), &mut b)
        .unwrap();
    assert_eq!(r.fractured, 1, "{r:?}");
    assert!(r.released_by_blast > 0, "{r:?}");
    assert!(
        r.released_by_support > 0,
        "the top must lose support: {r:?}"
    );
    // Nothing above the hole stands; everything below it that stands reaches the base.
    let mut top = 0;
    for p in w.pieces() {
        if p.mass.centroid.y > 19.5 {
            top += 1;
            assert_eq!(
                p.state,
                PieceState::Dynamic,
                "piece {} above the hole stands",
                p.id
            );
            assert_eq!(p.released, Some(Release::Support));
        }
    }
    assert!(top > 0);
    let graph = w.support_graph();
    for island in graph.islands() {
        assert!(
            island.anchored,
            "a standing island without anchor: {island:?}"
        );
    }
    // Pieces that fall by support are static no more: the graph holds only standing ones.
    for p in w.pieces().filter(|p| p.state == PieceState::Dynamic) {
        assert!(!graph.contains(p.id));
    }
}

#[test]
fn a_hit_on_a_corner_releases_nothing_by_support() {
    let (mut w, mut b) = world(vec![tower()], keep_all().with_seed(3));
    let r = w
        .blast(&Blast::new(DVec3::new(1.5, 29.0, 1.5), 2.0), &mut b)
        .unwrap();
    assert_eq!(r.fractured, 1);
    assert!(r.released_by_blast > 0, "{r:?}");
    assert_eq!(r.released_by_support, 0, "{r:?}");
    // The tower stands: nearly all of its volume is static, on its base.
    let standing: f64 = w
        .pieces()
        .filter(|p| p.state == PieceState::Static)
        .map(|p| p.mass.volume)
        .sum();
    assert!(standing > 0.95 * 270.0, "{standing}");
    let graph = w.support_graph();
    assert!(graph.pieces().any(|id| graph.is_anchored(id)));
}

#[test]
fn fracture_and_refracture_conserve_volume() {
    let (mut w, mut b) = world(vec![tower()], keep_all().with_seed(5));
    let total = |w: &World| w.pieces().map(|p| p.mass.volume).sum::<f64>();
    w.blast(&Blast::new(DVec3::new(0.0, 5.0, 0.0), 3.0), &mut b)
        .unwrap();
    assert!((total(&w) - 270.0).abs() < 1e-6 * 270.0, "{}", total(&w));
    for _ in 0..30 {
        w.step(1.0 / 60.0, &mut b);
    }
    // A second blast on the rubble and on the standing rest cuts pieces again.
    let r = w
        .blast(&Blast::new(DVec3::new(0.5, 6.0, 0.0), 3.0), &mut b)
        .unwrap();
    assert!(r.fractured > 0, "{r:?}");
    assert!((total(&w) - 270.0).abs() < 1e-6 * 270.0, "{}", total(&w));
    for p in w.pieces() {
        assert!(p.mass.volume > 0.0 && p.mass.mass > 0.0);
    }
}

/// A tree: a trunk (a closed box, material `bark`) and `cards` leaf quads (material `leaf`).
fn tree_parts(cards: usize, origin: DVec3) -> Vec<ScenePart> {
    let mut trunk = primitives::box_at(DVec3::new(-0.2, 0.0, -0.2), DVec3::new(0.2, 6.0, 0.2));
    trunk.materials = vec!["bark".into()];
    let mut leaves = Mesh::default();
    for k in 0..cards {
        let a = k as f64 * 2.399;
        let c = DVec3::new(a.cos() * 1.5, 4.0 + (k % 5) as f64 * 0.4, a.sin() * 1.5);
        let base = leaves.positions.len() as u32;
        for d in [
            DVec3::ZERO,
            DVec3::X * 0.3,
            DVec3::new(0.3, 0.3, 0.0),
            DVec3::Y * 0.3,
        ] {
            leaves.positions.push(c + d);
        }
        leaves.indices.push([base, base + 1, base + 2]);
        leaves.indices.push([base, base + 2, base + 3]);
        leaves
            .surfaces
            .extend([shardfall::mesh::SurfaceId::exterior(0); 2]);
    }
    leaves.materials = vec!["leaf".into()];
    let to_world = DAffine3::from_translation(origin);
    let place = |mut m: Mesh| {
        for p in &mut m.positions {
            *p += origin;
        }
        m
    };
    vec![
        ScenePart {
            name: "trunk".into(),
            mesh: place(trunk),
            info: None,
            source: Some(SourceMesh { key: 11, to_world }),
        },
        ScenePart {
            name: "leaves".into(),
            mesh: place(leaves),
            info: None,
            source: Some(SourceMesh { key: 12, to_world }),
        },
    ]
}

fn tree(name: &str, origin: DVec3, lods: &[usize]) -> SceneObject {
    SceneObject {
        name: name.into(),
        info: Some(TerrainInfo::new(TerrainType::LodTree)),
        lods: lods
            .iter()
            .enumerate()
            .map(|(i, &cards)| Lod {
                name: format!("{name}_LOD{i}"),
                parts: tree_parts(cards, origin),
            })
            .collect(),
        extras: None,
    }
}

#[test]
fn leaves_are_released_whole() {
    let (mut w, mut b) = world(vec![tree("oak", DVec3::ZERO, &[40])], keep_all());
    let r = w
        .blast(&Blast::new(DVec3::new(0.0, 1.0, 0.0), 1.5), &mut b)
        .unwrap();
    assert!(r.leaves_released > 0, "{r:?}");
    let leaf_triangles: usize = w
        .pieces()
        .filter(|p| p.kind == PieceKind::Leaf)
        .map(|p| p.mesh.triangle_count())
        .sum();
    assert_eq!(leaf_triangles, 80);
    for p in w.pieces().filter(|p| p.kind == PieceKind::Leaf) {
        assert_eq!(p.state, PieceState::Dynamic);
        assert_eq!(p.cell, None, "leaves are never cut");
        assert_eq!(p.terrain, TerrainType::TreeLeaf);
    }
    // The trunk was cut along its grain, near the blast.
    assert!(w
        .pieces()
        .any(|p| p.terrain == TerrainType::TreeWood && p.cell.is_some()));
}

#[test]
fn only_one_lod_survives() {
    let (mut w, mut b) = world(vec![tree("oak", DVec3::ZERO, &[40, 10])], keep_all());
    w.blast(&Blast::new(DVec3::new(0.0, 1.0, 0.0), 1.5), &mut b)
        .unwrap();
    let leaf_triangles: usize = w
        .pieces()
        .filter(|p| p.kind == PieceKind::Leaf)
        .map(|p| p.mesh.triangle_count())
        .sum();
    assert_eq!(leaf_triangles, 80, "LOD0's leaves, and none of LOD1's");
    let wood: f64 = w
        .pieces()
        .filter(|p| p.terrain == TerrainType::TreeWood)
        .map(|p| p.mass.volume)
        .sum();
    assert!((wood - 0.96).abs() < 1e-9, "one trunk, not two: {wood}");
    let nodes = w.output_nodes(&b);
    assert!(nodes.iter().all(|n| !n.name.contains("LOD1")));
    assert!(!w.objects()[0].intact);
}

#[test]
fn the_second_tree_of_a_kind_is_a_cache_hit() {
    let objects = vec![
        tree("oak_a", DVec3::ZERO, &[30]),
        tree("oak_b", DVec3::new(20.0, 0.0, 0.0), &[30]),
    ];
    let (mut w, mut b) = world(objects, keep_all());
    let first = w
        .blast(&Blast::new(DVec3::new(0.0, 1.0, 0.0), 1.5), &mut b)
        .unwrap();
    let second = w
        .blast(&Blast::new(DVec3::new(20.0, 1.0, 0.0), 1.5), &mut b)
        .unwrap();
    assert_eq!((first.tree_cache_hits, second.tree_cache_hits), (0, 1));
    // The cached split is placed where the second tree stands.
    let leaves_b: Vec<_> = w
        .pieces()
        .filter(|p| p.kind == PieceKind::Leaf && p.source == "oak_b")
        .collect();
    assert!(!leaves_b.is_empty());
    for p in leaves_b {
        assert!(p.bounds.0.x > 17.0, "{:?}", p.bounds);
    }
}

#[test]
fn the_large_piece_budget_is_never_exceeded() {
    let life = LifecycleOptions::default()
        .with_small_volume(0.05)
        .with_max_large(3)
        .with_ttl(0.5);
    let objects = vec![
        tower(),
        building(
            "block",
            DVec3::new(4.0, 0.0, -2.0),
            DVec3::new(10.0, 8.0, 2.0),
        ),
    ];
    let (mut w, mut b) = world(
        objects,
        WorldOptions::default().with_lifecycle(life).with_seed(9),
    );
    let mut broke = 0;
    let blasts = [
        Blast::new(DVec3::new(0.0, 15.0, 0.0), 5.0),
        Blast::new(DVec3::new(7.0, 4.0, 0.0), 4.0),
    ];
    for blast in &blasts {
        w.blast(blast, &mut b).unwrap();
        assert!(w.large_dynamic_count() <= 3);
        for _ in 0..60 {
            broke += w.step(1.0 / 60.0, &mut b).broken;
            assert!(w.large_dynamic_count() <= 3);
        }
    }
    // Broken pieces became short-lived debris, which expires.
    for _ in 0..120 {
        w.step(1.0 / 60.0, &mut b);
    }
    assert!(w.pieces().all(|p| p.kind != PieceKind::Debris));
    let events = w.drain_events();
    let broken = events
        .iter()
        .filter(|e| matches!(e, Event::Broken { .. }))
        .count();
    assert!(
        broken > 0,
        "the budget had something to do ({broke} in steps)"
    );
    assert!(events.iter().any(|e| matches!(e, Event::Expired { .. })));
}

#[test]
fn debris_is_capped_and_the_excess_goes_whole() {
    // No room for debris: every large piece over the budget is removed, never broken.
    let life = LifecycleOptions::default()
        .with_small_volume(0.05)
        .with_max_large(2)
        .with_max_debris(0);
    let (mut w, mut b) = world(
        vec![tower()],
        WorldOptions::default().with_lifecycle(life).with_seed(9),
    );
    w.blast(&Blast::new(DVec3::new(0.0, 15.0, 0.0), 5.0), &mut b)
        .unwrap();
    for _ in 0..30 {
        let out = w.step(1.0 / 60.0, &mut b);
        assert_eq!(out.broken, 0);
        assert!(w.large_dynamic_count() <= 2);
    }
    assert!(w.pieces().all(|p| p.kind != PieceKind::Debris));
    let events = w.drain_events();
    assert!(!events.iter().any(|e| matches!(e, Event::Broken { .. })));
    assert!(events.iter().any(|e| matches!(e, Event::Expired { .. })));

    // Room for some: small pieces alive (debris and small solids) never pass the cap.
    let life = life.with_max_debris(40);
    let (mut w, mut b) = world(
        vec![tower()],
        WorldOptions::default().with_lifecycle(life).with_seed(9),
    );
    w.blast(&Blast::new(DVec3::new(0.0, 15.0, 0.0), 5.0), &mut b)
        .unwrap();
    let debris = |w: &World| {
        w.pieces()
            .filter(|p| p.state == PieceState::Dynamic)
            .filter(|p| p.kind == PieceKind::Debris || p.mass.volume < 0.05)
            .count()
    };
    assert!(debris(&w) <= 40);
    for _ in 0..30 {
        w.step(1.0 / 60.0, &mut b);
        assert!(debris(&w) <= 40, "{} debris", debris(&w));
    }
}

#[test]
fn pieces_thrown_off_the_world_are_removed() {
    let life = LifecycleOptions::default().with_ttl(1000.0);
    let (mut w, _) = world(vec![tower()], WorldOptions::default().with_lifecycle(life));
    // A floor far below: pieces fall past the scene's lowest point (y = 0).
    let mut b = BallisticBackend::new(DVec3::Y, -1000.0);
    w.attach(&mut b);
    let r = w
        .blast(&Blast::new(DVec3::new(0.0, 15.0, 0.0), 5.0), &mut b)
        .unwrap();
    assert!(r.released_by_blast > 0);
    // 50 m below y = 0: under 7 s for a piece thrown up at 20 m/s from 15 m.
    for _ in 0..(10 * 60) {
        w.step(1.0 / 60.0, &mut b);
    }
    let dynamic = w
        .pieces()
        .filter(|p| p.state == PieceState::Dynamic)
        .count();
    assert_eq!(dynamic, 0, "every falling piece went");
    // With the lifecycle off, every piece stays.
    let (mut w, _) = world(vec![tower()], keep_all());
    let mut b = BallisticBackend::new(DVec3::Y, -1000.0);
    w.attach(&mut b);
    w.blast(&Blast::new(DVec3::new(0.0, 15.0, 0.0), 5.0), &mut b)
        .unwrap();
    let before = w.pieces().count();
    for _ in 0..(10 * 60) {
        w.step(1.0 / 60.0, &mut b);
    }
    assert_eq!(w.pieces().count(), before);
}

#[test]
fn events_mirror_the_world() {
    let life = LifecycleOptions::default().with_ttl(0.25);
    let (mut w, mut b) = world(
        vec![tower(), tree("oak", DVec3::new(4.0, 0.0, 0.0), &[20])],
        WorldOptions::default().with_lifecycle(life),
    );
    w.blast(&Blast::new(DVec3::new(2.0, 14.0, 0.0), 5.0), &mut b)
        .unwrap();
    w.blast(&Blast::new(DVec3::new(4.0, 2.0, 0.0), 2.0), &mut b)
        .unwrap();
    for _ in 0..90 {
        w.step(1.0 / 60.0, &mut b);
    }
    let mut alive = std::collections::BTreeSet::new();
    let mut dynamic = std::collections::BTreeSet::new();
    for e in w.drain_events() {
        match e {
            Event::Fractured { id, pieces, .. } => {
                alive.remove(&id);
                dynamic.remove(&id);
                alive.extend(pieces);
            }
            Event::Broken { id, pieces, .. } => {
                alive.remove(&id);
                dynamic.remove(&id);
                alive.extend(pieces.iter().copied());
                dynamic.extend(pieces);
            }
            Event::Released { id, .. } => {
                assert!(alive.contains(&id));
                dynamic.insert(id);
            }
            Event::Expired { id, .. } => {
                assert!(alive.remove(&id), "expired twice or unknown: {id}");
                dynamic.remove(&id);
            }
            Event::Cratered { .. } => {}
        }
    }
    let live: std::collections::BTreeSet<u32> = w.pieces().map(|p| p.id).collect();
    assert_eq!(alive, live);
    let moving: std::collections::BTreeSet<u32> = w
        .pieces()
        .filter(|p| p.state == PieceState::Dynamic)
        .map(|p| p.id)
        .collect();
    assert_eq!(dynamic, moving);
    // Expired pieces are gone from the backend as well.
    for id in b.dynamic_ids() {
        assert!(live.contains(&id));
    }
}

/// A flat square of side `size` on y = 0, `n` × `n` quads.
#[test]
fn the_ground_craters() {
    let ground = ground_sheet(20.0, 20);
    let objects = vec![SceneObject::new(
        "ground",
        ground,
        Some(TerrainInfo::new(TerrainType::Ground)),
    )];
    let (mut w, mut b) = world(objects, keep_all());
    let r = w
        .blast(&Blast::new(DVec3::new(0.0, 0.0, 0.0), 3.0), &mut b)
        .unwrap();
    assert_eq!(r.cratered, 1, "{r:?}");
    let mesh = w.object_mesh(&w.objects()[0]);
    let lowest = mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest < -2.0, "the bowl is about a radius deep: {lowest}");
    let centre = w.ground_height_at(DVec3::ZERO).unwrap();
    assert!((centre - lowest).abs() < 0.5, "{centre} vs {lowest}");
    assert_eq!(w.ground_height_at(DVec3::new(9.0, 5.0, 9.0)), Some(0.0));
    assert_eq!(w.ground_height_at(DVec3::new(50.0, 0.0, 0.0)), None);
}

fn scenario_text() -> &'static str {
    r#"{"seconds": 2, "fps": 30,
        "blasts": [{"time": 0.1, "at": [0, 15, 0], "radius": 4, "power": 1},
                   {"time": 1.0, "at": [0, 3, 0], "radius": 3}],
        "lifecycle": {"enabled": true, "small_volume": 0.02, "ttl": 0.5, "max_large": 20}}"#
}

#[test]
fn the_same_scenario_and_seed_give_the_same_bytes() {
    let run = || {
        let (mut w, mut b) = world(vec![tower()], WorldOptions::default().with_seed(21));
        let s = Scenario::from_json(scenario_text()).unwrap();
        let report = run_scenario(&mut w, &mut b, &s, &mut |_, _, _, _| {}).unwrap();
        let bytes = glb_bytes(&w.output_nodes(&b)).unwrap();
        (report, bytes)
    };
    let (r1, a) = run();
    let (r2, b) = run();
    assert_eq!(a, b);
    assert_eq!(r1.blasts.len(), 2);
    assert_eq!(r1.frames, 60);
    for (x, y) in r1.blasts.iter().zip(&r2.blasts) {
        assert_eq!(
            (x.fragments, x.released_by_blast, x.released_by_support),
            (y.fragments, y.released_by_blast, y.released_by_support)
        );
    }
}

#[test]
fn output_nodes_carry_their_origin() {
    let (mut w, mut b) = world(
        vec![
            tower(),
            building(
                "shed",
                DVec3::new(20.0, 0.0, 0.0),
                DVec3::new(23.0, 3.0, 3.0),
            ),
        ],
        keep_all(),
    );
    w.blast(&Blast::new(DVec3::new(0.0, 15.0, 0.0), 4.0), &mut b)
        .unwrap();
    let nodes = w.output_nodes(&b);
    let shed = nodes.iter().find(|n| n.name == "shed").unwrap();
    assert_eq!(shed.extras["shardfall"]["terrain"], "building");
    assert!(shed.extras["shardfall"]["released"].is_null());
    assert!(shed.extras["shardfall"].get("cell").is_none());
    let mut released = [0, 0];
    for n in nodes
        .iter()
        .filter(|n| n.name.starts_with("tower/fragment_"))
    {
        let s = &n.extras["shardfall"];
        assert_eq!(s["source"], "tower");
        assert!(s["cell"].is_u64());
        assert!(s["volume"].as_f64().unwrap() > 0.0);
        match s["released"].as_str() {
            Some("blast") => released[0] += 1,
            Some("support") => released[1] += 1,
            None => {}
            Some(other) => panic!("{other}"),
        }
    }
    assert!(released[0] > 0 && released[1] > 0, "{released:?}");
}

#[test]
fn bad_input_gets_typed_errors() {
    let (mut w, mut b) = world(vec![tower()], keep_all());
    for blast in [
        Blast::new(DVec3::new(f64::NAN, 0.0, 0.0), 1.0),
        Blast::new(DVec3::ZERO, 0.0),
        Blast::new(DVec3::ZERO, -1.0),
        Blast::new(DVec3::ZERO, 1e9),
        Blast::new(DVec3::ZERO, 1.0).with_power(f64::INFINITY),
        Blast::new(DVec3::ZERO, 1.0).with_power(-1.0),
    ] {
        assert!(
            matches!(
                w.blast(&blast, &mut b),
                Err(BlastError::InvalidBlast { .. })
            ),
            "{blast:?}"
        );
    }
    let bad_life =
        WorldOptions::default().with_lifecycle(LifecycleOptions::default().with_ttl(f64::NAN));
    assert!(matches!(
        World::new(Scene::default(), bad_life),
        Err(BlastError::Lifecycle(_))
    ));
    let nan = SceneObject::new("nan", Mesh::new(vec![DVec3::NAN; 3], vec![[0, 1, 2]]), None);
    assert!(matches!(
        World::new(Scene { objects: vec![nan] }, WorldOptions::default()),
        Err(BlastError::InvalidObject { .. })
    ));
    for text in [
        "{",
        r#"{"seconds": 0, "fps": 60, "blasts": []}"#,
        r#"{"seconds": 1, "fps": 1e9, "blasts": []}"#,
        r#"{"seconds": 1, "fps": 60, "blasts": [{"time": 5, "at": [0,0,0], "radius": 1}]}"#,
        r#"{"seconds": 1, "fps": 60, "blasts": [{"time": 0, "at": [0,0,0], "radius": -1}]}"#,
        r#"{"seconds": 1, "fps": 60, "blasts": [], "lifecycle": {"ttl": -1}}"#,
        r#"{"seconds": 1, "fps": 60, "blasts": [], "surprise": 1}"#,
    ] {
        assert!(Scenario::from_json(text).is_err(), "{text}");
    }
    assert!(matches!(
        Scenario::from_json(
            r#"{"seconds": 1, "fps": 60, "blasts": [{"time": 0, "at": [0,0,0], "radius": -1}]}"#
        ),
        Err(ScenarioError::Blast { index: 0, .. })
    ));
    // A blast that meets nothing is not an error.
    let r = w
        .blast(&Blast::new(DVec3::splat(500.0), 1.0), &mut b)
        .unwrap();
    assert_eq!(r.objects_hit, 0);
    let _ = b.dynamic_count();
    let _: &dyn PhysicsBackend = &b;
}

/// The two tower rules do not hang on one lucky pattern: every seed gives them.
#[test]
fn the_tower_rules_hold_for_every_seed() {
    for seed in 0..8 {
        let (mut w, mut b) = world(vec![tower()], keep_all().with_seed(seed));
        let middle = w
            .blast(&Blast::new(DVec3::new(0.0, 15.0, 0.0), 4.0), &mut b)
            .unwrap();
        assert!(middle.released_by_support > 0, "seed {seed}: {middle:?}");
        let (mut w, mut b) = world(vec![tower()], keep_all().with_seed(seed));
        let corner = w
            .blast(&Blast::new(DVec3::new(1.5, 29.0, 1.5), 2.0), &mut b)
            .unwrap();
        assert!(corner.released_by_blast > 0, "seed {seed}: {corner:?}");
        assert_eq!(corner.released_by_support, 0, "seed {seed}: {corner:?}");
    }
}

/// The recorder replays the run: every object and piece that existed has a node, gone
/// ones end hidden (scale 0), fallen pieces end lower than they started, and the file
/// holds the animation; the same run gives the same bytes.
#[test]
fn the_recorder_replays_the_run() {
    use shardfall::blast::Recorder;
    use shardfall::mesh::io::glb_bytes_animated;
    let run = || {
        let (mut w, mut b) = world(vec![tower()], WorldOptions::default().with_seed(21));
        let s = Scenario::from_json(scenario_text()).unwrap();
        let mut rec = Recorder::new(&w, 30.0);
        // Pieces made and removed within one call (a blast's pieces over the small-piece
        // budget) are never in a frame, so never in the file.
        let mut seen = std::collections::BTreeSet::new();
        run_scenario(&mut w, &mut b, &s, &mut |w, b, _, _| {
            seen.extend(w.pieces().map(|p| p.id));
            rec.frame(w, b);
        })
        .unwrap();
        let expired: Vec<u32> = w
            .drain_events()
            .iter()
            .filter_map(|e| match e {
                Event::Expired { id, .. } => Some(*id),
                _ => None,
            })
            .filter(|id| seen.contains(id))
            .collect();
        let alive = w.pieces().count();
        let (nodes, anim) = rec.finish(&w, &b, true);
        (nodes, anim, expired, alive)
    };
    let (nodes, anim, expired, alive) = run();
    assert!(
        !expired.is_empty(),
        "the scenario's lifecycle expires pieces"
    );
    // The tower (gone), every live piece and every expired one have a node.
    assert!(nodes.len() >= 1 + alive + expired.len());
    assert_eq!(nodes[0].name, "tower");
    let track_of = |i: usize| anim.tracks.iter().find(|t| t.node == i);
    let tower = track_of(0).expect("the tower disappears");
    assert_eq!(*tower.scales.last().unwrap(), 0.0);
    for id in &expired {
        let i = nodes
            .iter()
            .position(|n| n.name.ends_with(&format!("_{id}")))
            .expect("an expired piece keeps its node");
        assert_eq!(*track_of(i).unwrap().scales.last().unwrap(), 0.0);
    }
    // Pieces that fell by support end lower than they started.
    let mut fell = 0;
    for (i, n) in nodes.iter().enumerate() {
        if n.extras["shardfall"]["released"] == "support" {
            let t = track_of(i).unwrap();
            let (lo, hi) = n.mesh.bounds().unwrap();
            let c = (lo + hi) * 0.5;
            let k = t.times.len() - 1;
            let end = t.rotations[k] * c + t.translations[k];
            if t.scales[k] > 0.0 {
                assert!(end.y < c.y - 1.0, "{}: {} -> {}", n.name, c.y, end.y);
                fell += 1;
            }
        }
    }
    assert!(fell > 0);
    for t in &anim.tracks {
        assert!(t.times.windows(2).all(|w| w[0] < w[1]));
    }
    let bytes = glb_bytes_animated(&nodes, &anim).unwrap();
    let (nodes2, anim2, _, _) = run();
    assert_eq!(bytes, glb_bytes_animated(&nodes2, &anim2).unwrap());
}
