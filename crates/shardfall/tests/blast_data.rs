//! The blast runtime on real scenes (skipped with a notice when `../shared/data` is absent):
//!
//! - the Delft LoD1 tile classified by `assets/classes/delft.json`: a blast on its largest
//!   building fractures it (and craters the ground it meets) into closed, outward pieces
//!   whose volume is the building's solid volume, leaves every other building intact, and
//!   releases the pieces above the hole by support or by the blast;
//! - every ez-tree tree classified by `assets/classes/trees.json`: a blast at the trunk's
//!   foot cuts wood, releases every leaf cluster with the leaf triangle count intact, and
//!   a second instance of the same tree elsewhere is a cache hit placed where it stands.

use std::path::{Path, PathBuf};

use glam::{DAffine3, DVec3};
use shardfall::backend::BallisticBackend;
use shardfall::blast::{Blast, PieceKind, PieceState, World, WorldOptions};
use shardfall::lifecycle::LifecycleOptions;
use shardfall::scene::{self, Classification, TerrainType};
use shardfall_testkit::{check_closed_manifold, check_oriented_outward, require_data};

fn classes(name: &str) -> Classification {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/classes")
        .join(name);
    Classification::load(&path).unwrap()
}

fn keep_all() -> WorldOptions {
    WorldOptions::default()
        .with_lifecycle(LifecycleOptions::disabled())
        .with_seed(4)
}

#[test]
fn a_blast_on_a_delft_building() {
    let Some(path) = require_data("city/delft_lod1_tile.glb") else {
        return;
    };
    let scene = scene::load(&path, Some(&classes("delft.json"))).unwrap();
    let buildings = scene
        .objects
        .iter()
        .filter(|o| o.info.is_some_and(|i| i.terrain == TerrainType::Building))
        .count();
    assert_eq!(buildings, 163);
    // The largest building by triangles.
    let (index, target) = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.info.is_some_and(|i| i.terrain == TerrainType::Building))
        .max_by_key(|(_, o)| o.mesh().triangle_count())
        .unwrap();
    let name = target.name.clone();
    let (lo, hi) = target.bounds().unwrap();
    let at = DVec3::new(
        (lo.x + hi.x) * 0.5,
        lo.y + 0.5 * (hi.y - lo.y),
        (lo.z + hi.z) * 0.5,
    );
    let radius = 0.35 * (hi - lo).x.min((hi - lo).z);
    let mut w = World::new(scene, keep_all()).unwrap();
    let mut b = BallisticBackend::new(DVec3::Y, lo.y);
    w.attach(&mut b);
    let r = w.blast(&Blast::new(at, radius), &mut b).unwrap();
    assert!(r.failed.is_empty(), "{:?}", r.failed);
    assert!(r.fractured >= 1 && r.fragments > 1, "{r:?}");
    assert!(r.released_by_blast > 0, "{r:?}");
    assert!(!w.objects()[index].intact);
    let mut volume = 0.0;
    for p in w.pieces().filter(|p| p.source == name) {
        check_closed_manifold(&p.mesh).unwrap();
        check_oriented_outward(&p.mesh).unwrap();
        volume += p.mass.volume;
    }
    // The building's solid: LoD1 blocks are open at the bottom; repair closes them.
    let repaired = shardfall::repair::repair_object(
        &name,
        &w.objects()[index].object.mesh(),
        &shardfall::repair::RepairOptions::default(),
    )
    .unwrap();
    let solid = repaired.mesh.signed_volume();
    assert!(
        (volume - solid).abs() <= 1e-6 * solid,
        "{volume} vs {solid}"
    );
    // Every piece still standing reaches an anchor.
    for island in w.support_graph().islands() {
        assert!(island.anchored);
    }
    let intact = w.objects().iter().filter(|o| o.intact).count();
    assert!(intact >= w.objects().len() - r.objects_hit, "{intact}");
}

fn tree_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("eztree_"))
        })
        .collect();
    v.sort();
    v
}

#[test]
fn ez_trees_splinter_and_drop_their_leaves() {
    let Some(dir) = require_data("trees") else {
        return;
    };
    let files = tree_files(&dir);
    assert!(!files.is_empty());
    for file in files {
        let mut scene = scene::load(&file, Some(&classes("trees.json"))).unwrap();
        assert_eq!(scene.objects.len(), 1, "{}", file.display());
        let tree = scene.objects[0].clone();
        assert_eq!(tree.info.unwrap().terrain, TerrainType::LodTree);
        let leaf_triangles: usize = tree.lods[0]
            .parts
            .iter()
            .filter(|p| p.info.is_some_and(|i| i.terrain == TerrainType::TreeLeaf))
            .map(|p| p.mesh.triangle_count())
            .sum();
        assert!(leaf_triangles > 0);
        // A second instance 50 m away: same source meshes, another transform.
        let shift = DVec3::new(50.0, 0.0, 0.0);
        let mut copy = tree.clone();
        copy.name = format!("{}_copy", tree.name);
        for part in copy.lods.iter_mut().flat_map(|l| &mut l.parts) {
            for p in &mut part.mesh.positions {
                *p += shift;
            }
            if let Some(src) = &mut part.source {
                src.to_world = DAffine3::from_translation(shift) * src.to_world;
            }
        }
        scene.objects.push(copy);
        let (lo, hi) = tree.bounds().unwrap();
        let foot = DVec3::new(
            (lo.x + hi.x) * 0.5,
            lo.y + 0.1 * (hi.y - lo.y),
            (lo.z + hi.z) * 0.5,
        );
        let radius = 0.08 * (hi.y - lo.y);
        let mut w = World::new(scene, keep_all()).unwrap();
        let mut b = BallisticBackend::new(DVec3::Y, lo.y);
        w.attach(&mut b);
        for (k, at) in [foot, foot + shift].into_iter().enumerate() {
            let r = w.blast(&Blast::new(at, radius), &mut b).unwrap();
            assert_eq!(r.tree_cache_hits, k, "{}: {r:?}", file.display());
            assert!(r.leaves_released > 0, "{}: {r:?}", file.display());
            assert!(
                r.fragments > 0,
                "{}: the trunk is cut: {r:?}",
                file.display()
            );
        }
        for source in [tree.name.clone(), format!("{}_copy", tree.name)] {
            let leaves: usize = w
                .pieces()
                .filter(|p| p.source == source && p.kind == PieceKind::Leaf)
                .map(|p| p.mesh.triangle_count())
                .sum();
            assert_eq!(leaves, leaf_triangles, "{}: {source}", file.display());
        }
        for p in w.pieces() {
            if p.kind == PieceKind::Leaf {
                assert_eq!(p.state, PieceState::Dynamic);
            } else if p.cell.is_some() {
                check_closed_manifold(&p.mesh).unwrap();
            }
        }
        // The copy's pieces stand where the copy stood.
        for p in w.pieces().filter(|p| p.source.ends_with("_copy")) {
            assert!(p.bounds.0.x > lo.x + 40.0, "{}", file.display());
        }
    }
}
