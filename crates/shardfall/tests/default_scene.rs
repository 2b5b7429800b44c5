//! The demo's built-in scene (`scene::default`) keeps these invariants:
//!
//! - every building is a closed, outward-oriented 2-manifold, hollow (positive volume
//!   below its bounding box's), with its base at y = 0 on ground of height 0;
//! - every tree has two LODs, the first more detailed; the two oaks share source keys at
//!   different places; trunks are closed;
//! - the ground is one object whose triangles all face up;
//! - equal options give equal scenes;
//! - a world builds from it and every scripted blast runs without failures, doing what
//!   the script says (crater, tower top falling, leaves released, a cache hit).

use glam::DVec3;
use shardfall::backend::BallisticBackend;
use shardfall::blast::{World, WorldOptions};
use shardfall::scene::default::{default_blasts, default_scene, DefaultSceneOptions};
use shardfall::scene::{Scene, SceneObject, TerrainType};
use shardfall_testkit::{check_closed_manifold, check_oriented_outward};

fn scene() -> Scene {
    default_scene(&DefaultSceneOptions::default())
}

fn of_type(scene: &Scene, t: TerrainType) -> Vec<&SceneObject> {
    scene
        .objects
        .iter()
        .filter(|o| o.info.map(|i| i.terrain) == Some(t))
        .collect()
}

#[test]
fn names_are_unique_and_expected() {
    let scene = scene();
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        ["ground", "house", "block", "tower", "hall", "oak_1", "oak_2", "pine_1"]
    );
}

#[test]
fn buildings_are_closed_hollow_and_stand_on_flat_ground() {
    let scene = scene();
    let world = World::new(scene.clone(), WorldOptions::default()).unwrap();
    let buildings = of_type(&scene, TerrainType::Building);
    assert_eq!(buildings.len(), 4);
    for b in buildings {
        let info = b.info.unwrap();
        assert_eq!(info.material, shardfall::pattern::Material::Concrete);
        assert_eq!(info.density, 2400.0);
        let mesh = b.mesh();
        check_closed_manifold(&mesh).unwrap_or_else(|e| panic!("{}: {e}", b.name));
        check_oriented_outward(&mesh).unwrap_or_else(|e| panic!("{}: {e}", b.name));
        let (lo, hi) = mesh.bounds().unwrap();
        let bbox = (hi - lo).element_product();
        let v = shardfall_testkit::volume(&mesh);
        assert!(v > 0.0 && v < 0.9 * bbox, "{}: {v} of {bbox}", b.name);
        assert!(lo.y.abs() < 1e-9, "{}: base at {}", b.name, lo.y);
        for m in ["wall", "window", "roof"] {
            assert!(mesh.materials.iter().any(|n| n == m), "{}: {m}", b.name);
        }
        for (x, z) in [
            (lo.x, lo.z),
            (hi.x, lo.z),
            (lo.x, hi.z),
            (hi.x, hi.z),
            ((lo.x + hi.x) / 2.0, (lo.z + hi.z) / 2.0),
        ] {
            let h = world.ground_height_at(DVec3::new(x, 0.0, z)).unwrap();
            assert!(h.abs() < 1e-9, "{}: ground at {h} under ({x}, {z})", b.name);
        }
    }
}

#[test]
fn trees_have_two_lods_and_the_oaks_share_their_source() {
    let scene = scene();
    let trees = of_type(&scene, TerrainType::LodTree);
    assert_eq!(trees.len(), 3);
    for t in &trees {
        assert_eq!(t.lods.len(), 2, "{}", t.name);
        let tris = |l: usize| -> usize {
            t.lods[l]
                .parts
                .iter()
                .map(|p| p.mesh.triangle_count())
                .sum()
        };
        assert!(tris(0) > tris(1), "{}: {} vs {}", t.name, tris(0), tris(1));
        for lod in &t.lods {
            let names: Vec<&str> = lod.parts.iter().map(|p| p.name.as_str()).collect();
            assert_eq!(names, ["trunk", "leaves"]);
            let trunk = &lod.parts[0].mesh;
            assert_eq!(trunk.materials, ["bark"]);
            assert_eq!(lod.parts[1].mesh.materials, ["leaf"]);
            check_closed_manifold(trunk).unwrap_or_else(|e| panic!("{}: {e}", t.name));
            check_oriented_outward(trunk).unwrap_or_else(|e| panic!("{}: {e}", t.name));
        }
        let cards = t.lods[0].parts[1].mesh.triangle_count() / 2;
        assert!((40..=80).contains(&cards), "{}: {cards} cards", t.name);
    }
    let (oak_1, oak_2, pine) = (trees[0], trees[1], trees[2]);
    for (a, b) in oak_1.lods.iter().zip(&oak_2.lods) {
        for (pa, pb) in a.parts.iter().zip(&b.parts) {
            let (sa, sb) = (pa.source.unwrap(), pb.source.unwrap());
            assert_eq!(sa.key, sb.key);
            assert_ne!(sa.to_world, sb.to_world);
        }
    }
    assert_ne!(
        oak_1.lods[0].parts[0].source.unwrap().key,
        pine.lods[0].parts[0].source.unwrap().key
    );
}

#[test]
fn the_ground_is_one_object_facing_up() {
    let scene = scene();
    let ground = of_type(&scene, TerrainType::Ground);
    assert_eq!(ground.len(), 1);
    let mesh = ground[0].mesh();
    assert_eq!(mesh.materials, ["ground"]);
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle(t);
        assert!((b - a).cross(c - a).y > 0.0, "triangle {t} faces down");
    }
    // Hills somewhere: the tile is not flat.
    assert!(mesh.positions.iter().any(|p| p.y > 0.5));
}

#[test]
fn equal_options_give_equal_scenes() {
    let options = DefaultSceneOptions::default();
    assert_eq!(default_scene(&options), default_scene(&options));
    assert_eq!(default_blasts(&options), default_blasts(&options));
    let other = default_scene(&options.clone().with_seed(8));
    assert_ne!(default_scene(&options), other);
}

#[test]
fn the_scripted_blasts_run() {
    let options = DefaultSceneOptions::default();
    let mut world = World::new(default_scene(&options), WorldOptions::default()).unwrap();
    let mut backend = BallisticBackend::new(DVec3::Y, 0.0);
    world.attach(&mut backend);
    let blasts = default_blasts(&options);
    let mut reports = Vec::new();
    for b in &blasts {
        while world.time() + 1e-9 < b.time {
            world.step(1.0 / 30.0, &mut backend);
        }
        let r = world.blast(&b.blast(), &mut backend).unwrap();
        assert!(r.failed.is_empty(), "{b:?}: {r:?}");
        reports.push(r);
    }
    let [crater, tower, oak_1, rubble, oak_2] = &reports[..] else {
        panic!("five blasts: {reports:?}");
    };
    assert!(crater.cratered >= 1, "{crater:?}");
    assert!(tower.released_by_support > 0, "{tower:?}");
    assert!(oak_1.leaves_released > 0, "{oak_1:?}");
    assert!(rubble.fractured > 0, "{rubble:?}");
    assert!(oak_2.leaves_released > 0, "{oak_2:?}");
    assert!(oak_2.tree_cache_hits >= 1, "{oak_2:?}");
    for r in &reports {
        eprintln!(
            "hit {} cratered {} fractured {} fragments {} by_blast {} by_support {} leaves {} cache {}",
            r.objects_hit,
            r.cratered,
            r.fractured,
            r.fragments,
            r.released_by_blast,
            r.released_by_support,
            r.leaves_released,
            r.tree_cache_hits
        );
    }
}
