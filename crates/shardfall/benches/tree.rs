//! The paper's Table 2 (time to separate a tree: 62 ms uncached, 3.3 ms cached) on the
//! real trees of the shared data (`trees/*.glb`, skipped when absent), default options:
//!
//! - `uncached`: [`split_tree`] — LOD pick, classification, components, twig merging,
//!   leaf clusters, the meshes cut apart, grain axes.
//! - `cached`: [`TreeCache::split`] of a second instance (same source keys, another
//!   transform) on a warm cache: the lookup alone, O(parts).
//! - `cached_content`: the same for parts without source keys (translated copy): the
//!   lookup hashes the geometry, O(vertices).
//! - `place`: [`TreeSplit::placed`] of the cached split for that instance (every mesh
//!   transformed), which the paper's cached figure includes and a blast may skip for the
//!   parts it does not touch.
//!
//! Run: `cargo bench -p shardfall --bench tree -- --warm-up-time 1 --measurement-time 3`.

use std::path::PathBuf;

use criterion::Criterion;
use glam::{DAffine3, DQuat, DVec3};
use shardfall::mesh::{io, Mesh};
use shardfall::scene::{Lod, SceneObject, ScenePart, SourceMesh};
use shardfall::tree::{split_tree, TreeCache, TreeOptions, TreeSplit};

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

/// The tree's nodes as one LOD, each node an instance of source mesh `key_base + i`
/// placed by `to_world` (`keys: false` leaves the source out).
fn instance(
    nodes: &[(String, Mesh)],
    key_base: u64,
    to_world: DAffine3,
    keys: bool,
) -> SceneObject {
    let parts = nodes
        .iter()
        .enumerate()
        .map(|(i, (name, mesh))| {
            let mut mesh = mesh.clone();
            for p in &mut mesh.positions {
                *p = to_world.transform_point3(*p);
            }
            ScenePart {
                name: name.clone(),
                mesh,
                info: None,
                source: keys.then_some(SourceMesh {
                    key: key_base + i as u64,
                    to_world,
                }),
            }
        })
        .collect();
    SceneObject {
        name: "tree".to_string(),
        info: None,
        lods: vec![Lod {
            name: "LOD0".to_string(),
            parts,
        }],
        extras: None,
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let Some(dir) = data_dir() else {
        eprintln!("skipping the tree benchmark: shared data not found (set SHARDFALL_DATA)");
        return;
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("trees"))
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "glb"));
    files.sort();
    if files.is_empty() {
        eprintln!("skipping the tree benchmark: no trees/*.glb in the shared data");
        return;
    }
    let options = TreeOptions::default();
    let second = DAffine3::from_rotation_translation(
        DQuat::from_rotation_y(1.1),
        DVec3::new(250.0, 3.0, -80.0),
    );
    let moved = DAffine3::from_translation(DVec3::new(250.0, 3.0, -80.0));
    for (k, path) in files.iter().enumerate() {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let nodes: Vec<(String, Mesh)> = match io::load(path) {
            Ok(nodes) => nodes.into_iter().map(|n| (n.name, n.mesh)).collect(),
            Err(e) => {
                eprintln!("skipping {name}: {e}");
                continue;
            }
        };
        let key_base = 1000 * k as u64;
        let first = instance(&nodes, key_base, DAffine3::IDENTITY, true);
        let other = instance(&nodes, key_base, second, true);
        let plain_first = instance(&nodes, key_base, DAffine3::IDENTITY, false);
        let plain_other = instance(&nodes, key_base, moved, false);
        let mut cache = TreeCache::new();
        cache.split(&first, &options).unwrap();
        cache.split(&plain_first, &options).unwrap();
        let lookup = cache.split(&other, &options).unwrap();
        assert!(lookup.hit && cache.split(&plain_other, &options).unwrap().hit);
        let split: &TreeSplit = &lookup.split;
        eprintln!(
            "{name}: {} triangles, {} wood parts, {} leaf clusters",
            split.triangles(),
            split.wood.len(),
            split.leaves.len()
        );

        let mut group = c.benchmark_group(&name);
        group.bench_function("uncached", |b| {
            b.iter(|| split_tree(std::hint::black_box(&other), &options).unwrap())
        });
        group.bench_function("cached", |b| {
            b.iter(|| cache.split(std::hint::black_box(&other), &options).unwrap())
        });
        group.bench_function("cached_content", |b| {
            b.iter(|| {
                cache
                    .split(std::hint::black_box(&plain_other), &options)
                    .unwrap()
            })
        });
        group.bench_function("place", |b| b.iter(|| lookup.split.placed(lookup.to_world)));
        group.finish();
    }
    c.final_summary();
}
