//! Trees (`shardfall::tree`): the split loses nothing and cuts nothing — every triangle of
//! the kept level of detail is, unchanged, in exactly one wood part or one leaf cluster,
//! and no leaf component (nor wood component) is shared by two pieces; only the most
//! detailed level is kept; the cache gives the second tree of a kind the same split,
//! placed by its own transform; bad input is an error, never a panic.
//!
//! Index: the real trees of `../shared/data/trees` (skipped when absent) with the counts
//! seen on each; LOD pick; cache (source keys, content keys, counters); grain axis;
//! property test on synthetic trees; errors.

use std::collections::{BTreeMap, HashMap};

use glam::{DAffine3, DQuat, DVec3};
use proptest::prelude::*;
use shardfall::mesh::{io, Mesh};
use shardfall::scene::{Lod, SceneObject, ScenePart, SourceMesh, TerrainInfo, TerrainType};
use shardfall::tree::{
    grain_axis, grain_axis_near, lod_suffix, select_lod, split_tree, TreeCache, TreeError,
    TreeOptions, TreeSplit,
};
use shardfall_testkit::data_dir;

// ---------------------------------------------------------------- helpers

fn part(name: &str, mesh: Mesh) -> ScenePart {
    ScenePart {
        name: name.to_string(),
        mesh,
        info: None,
        source: None,
    }
}

fn object(parts: Vec<ScenePart>) -> SceneObject {
    SceneObject {
        name: "tree".to_string(),
        info: Some(TerrainInfo::new(TerrainType::LodTree)),
        lods: vec![Lod {
            name: "LOD0".to_string(),
            parts,
        }],
        extras: None,
    }
}

/// A triangle as its three corner positions (bits), rotated so the smallest comes first
/// (winding kept): equal for the same triangle in any vertex buffer.
fn corners(mesh: &Mesh, t: usize) -> [[u64; 3]; 3] {
    let k = mesh
        .triangle(t)
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]);
    let m = (0..3).min_by_key(|&i| k[i]).unwrap();
    [k[m], k[(m + 1) % 3], k[(m + 2) % 3]]
}

type Multiset = BTreeMap<[[u64; 3]; 3], usize>;

fn multiset<'a>(meshes: impl IntoIterator<Item = &'a Mesh>) -> Multiset {
    let mut out = Multiset::new();
    for m in meshes {
        for t in 0..m.triangle_count() {
            *out.entry(corners(m, t)).or_default() += 1;
        }
    }
    out
}

fn wood_set(split: &TreeSplit) -> Multiset {
    multiset(split.wood.iter().map(|w| &w.mesh))
}

fn leaf_set(split: &TreeSplit) -> Multiset {
    multiset(split.leaves.iter().map(|l| &l.mesh))
}

fn union(mut a: Multiset, b: &Multiset) -> Multiset {
    for (k, v) in b {
        *a.entry(*k).or_default() += v;
    }
    a
}

/// Undirected edges (by corner positions) of every triangle with an area.
fn edge_keys(mesh: &Mesh) -> Vec<([u64; 3], [u64; 3])> {
    let mut out = Vec::new();
    for t in 0..mesh.triangle_count() {
        let k = mesh
            .triangle(t)
            .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]);
        if k[0] == k[1] || k[1] == k[2] || k[0] == k[2] {
            continue;
        }
        for i in 0..3 {
            let (a, b) = (k[i], k[(i + 1) % 3]);
            out.push((a.min(b), a.max(b)));
        }
    }
    out
}

/// No edge is shared by two pieces of the same kind: components were never cut.
fn check_not_cut<'a>(label: &str, pieces: impl IntoIterator<Item = &'a Mesh>) {
    let mut owner: HashMap<([u64; 3], [u64; 3]), usize> = HashMap::new();
    for (i, m) in pieces.into_iter().enumerate() {
        for e in edge_keys(m) {
            let o = *owner.entry(e).or_insert(i);
            assert_eq!(o, i, "{label}: an edge is shared by pieces {o} and {i}");
        }
    }
}

/// Triangle conservation and the not-cut property of a split of `input`.
fn check_split(label: &str, input: &[&Mesh], split: &TreeSplit) {
    let total: usize = input.iter().map(|m| m.triangle_count()).sum();
    assert_eq!(
        split.wood_triangles + split.leaf_triangles,
        total,
        "{label}"
    );
    assert_eq!(split.triangles(), total, "{label}");
    let c = split.classified;
    assert_eq!(c.by_info + c.by_name + c.by_shape, total, "{label}");
    let (wood, leaves) = (wood_set(split), leaf_set(split));
    assert_eq!(
        wood.values().sum::<usize>(),
        split.wood_triangles,
        "{label}"
    );
    assert_eq!(
        leaves.values().sum::<usize>(),
        split.leaf_triangles,
        "{label}"
    );
    assert_eq!(
        union(wood, &leaves),
        multiset(input.iter().copied()),
        "{label}: triangles changed"
    );
    for l in &split.leaves {
        assert_eq!(l.triangles, l.mesh.triangle_count(), "{label}");
        assert!(
            l.components >= 1 && l.triangles >= 1,
            "{label}: empty cluster"
        );
        l.mesh.validate().unwrap();
    }
    for w in &split.wood {
        assert!(w.mesh.triangle_count() > 0, "{label}: empty wood part");
        assert!(
            (w.axis.length() - 1.0).abs() < 1e-9,
            "{label}: axis not unit"
        );
        w.mesh.validate().unwrap();
    }
    check_not_cut(label, split.leaves.iter().map(|l| &l.mesh));
    check_not_cut(label, split.wood.iter().map(|w| &w.mesh));
}

/// An open cylinder along +Y from `base`: `segments` around, `rings` bands.
fn cylinder(base: DVec3, radius: f64, height: f64, segments: u32, rings: u32) -> Mesh {
    let mut positions = Vec::new();
    for r in 0..=rings {
        let y = height * f64::from(r) / f64::from(rings);
        for s in 0..segments {
            let a = std::f64::consts::TAU * f64::from(s) / f64::from(segments);
            positions.push(base + DVec3::new(radius * a.cos(), y, radius * a.sin()));
        }
    }
    let mut indices = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let i = |r: u32, s: u32| r * segments + s % segments;
            let (a, b, c, d) = (i(r, s), i(r, s + 1), i(r + 1, s + 1), i(r + 1, s));
            indices.push([a, c, b]);
            indices.push([a, d, c]);
        }
    }
    Mesh::new(positions, indices)
}

/// A square leaf card (two triangles) centred at `c`, spanned by unit `u`, `v`, side `size`.
fn card(c: DVec3, u: DVec3, v: DVec3, size: f64) -> Mesh {
    let h = 0.5 * size;
    Mesh::new(
        vec![
            c - u * h - v * h,
            c + u * h - v * h,
            c + u * h + v * h,
            c - u * h + v * h,
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

fn merged(meshes: &[Mesh]) -> Mesh {
    let mut out = Mesh::default();
    for m in meshes {
        out.append(m);
    }
    out
}

/// A synthetic tree: a trunk and `n` cards around the crown, one mesh.
fn synthetic_tree(n: usize, seed: u64) -> Mesh {
    let mut rng = shardfall::math::rng::Rng::new(seed);
    let mut meshes = vec![cylinder(DVec3::ZERO, 0.3, 6.0, 8, 4)];
    for _ in 0..n {
        let c = DVec3::new(0.0, 5.0, 0.0) + rng.in_unit_ball() * 3.0 + DVec3::X * 0.5;
        let q = rng.rotation();
        meshes.push(card(c, q * DVec3::X, q * DVec3::Y, 0.4));
    }
    merged(&meshes)
}

// ---------------------------------------------------------------- real trees

/// A real tree's file and what it splits into with the default options, as looked at:
/// triangles, wood triangles, leaf triangles, wood parts, leaf clusters, leaf components,
/// and whether shape (rather than names) decided.
type Expected = (&'static str, usize, usize, usize, usize, usize, usize, bool);

const REAL: [Expected; 9] = [
    // eztree: nodes `branches` (material bark) and `leaves` (material leaf, 2-triangle cards).
    (
        "eztree_ash_medium.glb",
        20000,
        9120,
        10880,
        27,
        32,
        5440,
        false,
    ),
    (
        "eztree_aspen_small.glb",
        3616,
        2496,
        1120,
        20,
        32,
        560,
        false,
    ),
    ("eztree_bush_1.glb", 13872, 8880, 4992, 72, 32, 2496, false),
    (
        "eztree_oak_medium.glb",
        13806,
        3166,
        10640,
        76,
        32,
        5320,
        false,
    ),
    (
        "eztree_pine_medium.glb",
        19872,
        10032,
        9840,
        56,
        32,
        4920,
        false,
    ),
    // One material `color_main`: closed round canopy volumes (leaves), an open trunk and
    // branch stubs (wood).
    ("tree_beech_lowpoly.glb", 166, 18, 148, 2, 1, 1, true),
    ("tree_lime_lowpoly.glb", 919, 23, 896, 3, 7, 7, true),
    ("tree_spruce_lowpoly.glb", 225, 23, 202, 1, 3, 3, true),
    // Two unnamed primitives: a trunk with 28 branches (material_0, with 120 zero-area
    // slivers on them) and 446 flat cards (material_1).
    (
        "tree_cc0_trunk_leafcards.glb",
        2076,
        1184,
        892,
        17,
        32,
        446,
        true,
    ),
];

#[test]
fn real_trees_split_into_wood_and_leaves() {
    let Some(dir) = data_dir() else {
        eprintln!("skipping real trees: shared data not found (set SHARDFALL_DATA or place shared/ beside the clone)");
        return;
    };
    let dir = dir.join("trees");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".glb"))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    if names.is_empty() {
        eprintln!("skipping real trees: no .glb in {}", dir.display());
        return;
    }
    for name in &names {
        let nodes = io::load(&dir.join(name)).unwrap();
        let parts: Vec<ScenePart> = nodes.into_iter().map(|n| part(&n.name, n.mesh)).collect();
        let obj = object(parts.clone());
        let split = split_tree(&obj, &TreeOptions::default()).unwrap();
        let input: Vec<&Mesh> = parts.iter().map(|p| &p.mesh).collect();
        check_split(name, &input, &split);
        eprintln!(
            "{name}: {} triangles, {} wood in {} parts, {} leaf in {} clusters",
            split.triangles(),
            split.wood_triangles,
            split.wood.len(),
            split.leaf_triangles,
            split.leaves.len()
        );

        // The leaves are exactly the triangles known to be leaves.
        let known_leaves: Multiset = if name.starts_with("eztree_") {
            multiset(parts.iter().filter(|p| p.name == "leaves").map(|p| &p.mesh))
        } else if name.contains("cc0") {
            let m = &parts[0].mesh;
            let leaf = m.materials.iter().position(|n| n == "material_1").unwrap() as u32;
            let mut s = Multiset::new();
            for t in 0..m.triangle_count() {
                if m.surfaces[t].0 == leaf {
                    *s.entry(corners(m, t)).or_default() += 1;
                }
            }
            s
        } else {
            leaf_set(&split) // low-poly: pinned by the counts below
        };
        assert_eq!(leaf_set(&split), known_leaves, "{name}: leaf triangles");

        let Some(&(_, tris, wood, leaf, parts_n, clusters, comps, by_shape)) =
            REAL.iter().find(|r| r.0 == name)
        else {
            // A tree added to the folder later: the invariants above hold, no counts pinned.
            assert!(!split.wood.is_empty() && !split.leaves.is_empty(), "{name}");
            continue;
        };
        assert_eq!(split.triangles(), tris, "{name}");
        assert_eq!(
            (split.wood_triangles, split.leaf_triangles),
            (wood, leaf),
            "{name}"
        );
        assert_eq!(split.wood.len(), parts_n, "{name}: wood parts");
        assert_eq!(split.leaves.len(), clusters, "{name}: leaf clusters");
        let components: usize = split.leaves.iter().map(|l| l.components).sum();
        assert_eq!(components, comps, "{name}: leaf components");
        if by_shape {
            assert_eq!(split.classified.by_shape, tris, "{name}");
        } else {
            assert_eq!(split.classified.by_name, tris, "{name}");
        }
        // The largest wood part is the trunk, and it stands up.
        assert!(
            split.wood[0].axis.y > 0.85,
            "{name}: trunk axis {:?}",
            split.wood[0].axis
        );

        // Size-driven clusters: at most 4 m of centroid spread each.
        let by_size = split_tree(
            &obj,
            &TreeOptions::default()
                .with_leaf_clusters(100_000)
                .with_leaf_cluster_size(4.0),
        )
        .unwrap();
        check_split(name, &input, &by_size);
        assert!(
            by_size.leaves.len() >= split.leaves.len().min(comps) / 4,
            "{name}"
        );
    }
}

// ---------------------------------------------------------------- LOD pick

fn lod(name: &str, cards: usize, seed: u64) -> Lod {
    Lod {
        name: name.to_string(),
        parts: vec![part(name, synthetic_tree(cards, seed))],
    }
}

#[test]
fn only_the_most_detailed_level_is_kept() {
    let mut obj = object(Vec::new());
    obj.lods = vec![
        lod("Oak_LOD2", 5, 3),
        lod("Oak_LOD0", 40, 1),
        lod("Oak_LOD1", 20, 2),
    ];
    assert_eq!(select_lod(&obj), 1);
    let split = split_tree(&obj, &TreeOptions::default()).unwrap();
    assert_eq!(split.lod, 1);
    let lod0 = &obj.lods[1].parts[0].mesh;
    check_split("LOD0", &[lod0], &split);
    assert_eq!(split.triangles(), lod0.triangle_count());

    // Names win over triangle counts and order.
    obj.lods = vec![lod("oak-lod1", 40, 1), lod("oak-lod0", 5, 2)];
    assert_eq!(select_lod(&obj), 1);
    // Without suffixes: the most triangles; ties: the first.
    obj.lods = vec![lod("far", 5, 1), lod("near", 40, 2), lod("mid", 20, 3)];
    assert_eq!(select_lod(&obj), 1);
    obj.lods = vec![lod("a", 5, 1), lod("b", 5, 1)];
    assert_eq!(select_lod(&obj), 0);
    // Suffixed levels beat unsuffixed ones; equal numbers go by triangles.
    obj.lods = vec![lod("big", 60, 1), lod("T_LOD0", 5, 2), lod("U_LOD0", 9, 3)];
    assert_eq!(select_lod(&obj), 2);

    assert_eq!(lod_suffix("Oak_LOD1"), Some(("Oak", 1)));
    assert_eq!(lod_suffix("Oak.lod12"), Some(("Oak", 12)));
    assert_eq!(lod_suffix("Oak"), None);
}

// ---------------------------------------------------------------- cache

/// An instance of a two-part tree kind (trunk key 10, cards key 11) placed by `to_world`.
fn instance(trunk: &Mesh, cards: &Mesh, to_world: DAffine3, keys: bool) -> SceneObject {
    let place = |m: &Mesh| {
        let mut m = m.clone();
        for p in &mut m.positions {
            *p = to_world.transform_point3(*p);
        }
        m
    };
    let source = |key| keys.then_some(SourceMesh { key, to_world });
    object(vec![
        ScenePart {
            source: source(10),
            ..part("bark", place(trunk))
        },
        ScenePart {
            source: source(11),
            ..part("leaves", place(cards))
        },
    ])
}

fn close(a: &Mesh, b: &Mesh, tol: f64) -> bool {
    a.indices == b.indices
        && a.positions.len() == b.positions.len()
        && a.positions
            .iter()
            .zip(&b.positions)
            .all(|(p, q)| p.distance(*q) <= tol)
}

fn trunk_and_cards() -> (Mesh, Mesh) {
    let trunk = cylinder(DVec3::ZERO, 0.3, 6.0, 8, 4);
    let tree = synthetic_tree(60, 9);
    let mut cards = tree.clone();
    // The cards are everything after the trunk's triangles.
    let skip = trunk.triangle_count();
    cards.indices.drain(..skip);
    cards.surfaces.drain(..skip);
    (trunk, cards)
}

#[test]
fn the_second_tree_of_a_kind_is_a_lookup() {
    let (trunk, cards) = trunk_and_cards();
    let t1 = DAffine3::from_rotation_translation(
        DQuat::from_rotation_y(0.7),
        DVec3::new(512_000.0, 40.0, -6_100_000.0),
    );
    let t2 = DAffine3::from_scale_rotation_translation(
        DVec3::splat(1.3),
        DQuat::from_rotation_y(-2.1),
        DVec3::new(512_030.0, 41.0, -6_100_020.0),
    );
    let options = TreeOptions::default().with_leaf_clusters(8);
    let mut cache = TreeCache::new();
    let first = cache
        .split(&instance(&trunk, &cards, t1, true), &options)
        .unwrap();
    assert!(!first.hit);
    assert_eq!(first.to_world, t1);
    let second = cache
        .split(&instance(&trunk, &cards, t2, true), &options)
        .unwrap();
    assert!(second.hit);
    assert_eq!(second.to_world, t2);
    assert!(std::sync::Arc::ptr_eq(&first.split, &second.split));
    assert_eq!((cache.len(), cache.hits(), cache.misses()), (1, 1, 1));

    // Placed for the second instance = the first's world pieces moved by t2 · t1⁻¹, and
    // = the uncached split of the second instance.
    let world1 = first.split.placed(first.to_world);
    let world2 = second.split.placed(second.to_world);
    let direct2 = split_tree(&instance(&trunk, &cards, t2, true), &options).unwrap();
    let relative = t2 * t1.inverse();
    assert_eq!(world1.wood.len(), world2.wood.len());
    for ((a, b), c) in world1.wood.iter().zip(&world2.wood).zip(&direct2.wood) {
        let moved = a.mesh_in_world(relative);
        assert!(close(&moved, &b.mesh, 1e-6), "wood part moved");
        assert!(close(&c.mesh, &b.mesh, 1e-6), "wood part = direct split");
        assert!(a.axis_in_world(relative).dot(b.axis) > 1.0 - 1e-9);
        assert!(b.axis.dot(c.axis).abs() > 1.0 - 1e-6);
    }
    // Leaf clusters are made in the source frame (median splits along its axes), so
    // only their triangles, not their grouping, match a split made in another frame.
    assert_eq!(world2.leaf_triangles, direct2.leaf_triangles);
    for (a, b) in world1.leaves.iter().zip(&world2.leaves) {
        assert!(
            close(&a.mesh_in_world(relative), &b.mesh, 1e-6),
            "cluster moved"
        );
    }
    // The entry does not depend on which instance came first.
    let mut other_order = TreeCache::new();
    let later = other_order
        .split(&instance(&trunk, &cards, t2, true), &options)
        .unwrap();
    for (a, b) in later.split.leaves.iter().zip(&first.split.leaves) {
        assert!(
            close(&a.mesh, &b.mesh, 1e-6),
            "entry depends on the first instance"
        );
    }

    // Other options are another entry.
    let other = cache
        .split(
            &instance(&trunk, &cards, t2, true),
            &options.with_leaf_clusters(3),
        )
        .unwrap();
    assert!(!other.hit);
    assert_eq!(other.split.leaves.len(), 3);
    assert_eq!((cache.len(), cache.hits(), cache.misses()), (2, 1, 2));
    cache.clear();
    assert!(cache.is_empty());
    assert!(
        !cache
            .split(&instance(&trunk, &cards, t2, true), &options)
            .unwrap()
            .hit
    );
}

#[test]
fn translated_copies_without_a_source_hit_by_content() {
    let (trunk, cards) = trunk_and_cards();
    let options = TreeOptions::default();
    let mut cache = TreeCache::new();
    let a = DAffine3::from_translation(DVec3::new(100.0, 0.0, 50.0));
    let b = DAffine3::from_translation(DVec3::new(-4_321.5, 12.25, 987.0));
    let first = cache
        .split(&instance(&trunk, &cards, a, false), &options)
        .unwrap();
    let copy = cache
        .split(&instance(&trunk, &cards, b, false), &options)
        .unwrap();
    assert!(!first.hit && copy.hit);
    let direct = split_tree(&instance(&trunk, &cards, b, false), &options).unwrap();
    let placed = copy.split.placed(copy.to_world);
    for (p, d) in placed.leaves.iter().zip(&direct.leaves) {
        assert!(close(&p.mesh, &d.mesh, 1e-9));
    }
    for (p, d) in placed.wood.iter().zip(&direct.wood) {
        assert!(close(&p.mesh, &d.mesh, 1e-9));
    }

    // A rotated copy without source keys misses (documented); a different tree misses.
    let turned = DAffine3::from_rotation_y(0.5);
    assert!(
        !cache
            .split(&instance(&trunk, &cards, turned, false), &options)
            .unwrap()
            .hit
    );
    let other = object(vec![part("tree", synthetic_tree(61, 4))]);
    assert!(!cache.split(&other, &options).unwrap().hit);
    assert!(cache.split(&other, &options).unwrap().hit);
    assert_eq!((cache.len(), cache.hits(), cache.misses()), (3, 2, 3));
}

#[test]
fn mirrored_placement_keeps_faces_outward() {
    let trunk =
        shardfall::mesh::primitives::box_at(DVec3::new(-0.2, 0.0, -0.2), DVec3::new(0.2, 3.0, 0.2));
    let split = split_tree(&object(vec![part("trunk", trunk)]), &TreeOptions::default()).unwrap();
    let mirror = DAffine3::from_scale(DVec3::new(-1.0, 1.0, 1.0));
    let placed = split.placed(mirror);
    assert!(split.wood[0].mesh.signed_volume() > 0.0);
    assert!(placed.wood[0].mesh.signed_volume() > 0.0);
}

// ---------------------------------------------------------------- grain

#[test]
fn grain_follows_the_wood() {
    // An L: a vertical post and a horizontal beam.
    let post = cylinder(DVec3::ZERO, 0.2, 4.0, 10, 8);
    let mut beam = cylinder(DVec3::ZERO, 0.2, 3.0, 10, 6);
    for p in &mut beam.positions {
        *p = DVec3::new(p.y, 4.5 + p.x, p.z);
    }
    let l = merged(&[post.clone(), beam]);
    assert!(grain_axis(&post).dot(DVec3::Y) > 0.999);
    assert!(grain_axis_near(&l, DVec3::new(0.0, 1.0, 0.0), 1.0).dot(DVec3::Y) > 0.99);
    assert!(grain_axis_near(&l, DVec3::new(2.5, 4.5, 0.0), 0.8).dot(DVec3::X) > 0.99);
    // A blast radius much smaller than a thick trunk: the normals still tell the axis.
    let thick = cylinder(DVec3::ZERO, 2.0, 10.0, 32, 40);
    let near = grain_axis_near(&thick, DVec3::new(2.0, 5.0, 0.0), 0.6);
    assert!(near.dot(DVec3::Y) > 0.99, "{near:?}");
    // Nothing in reach, bad input: the whole mesh's axis, no panic.
    assert_eq!(
        grain_axis_near(&post, DVec3::splat(100.0), 1.0),
        grain_axis(&post)
    );
    assert_eq!(grain_axis_near(&post, DVec3::NAN, 1.0), grain_axis(&post));
    assert_eq!(
        grain_axis_near(&post, DVec3::ZERO, f64::NAN),
        grain_axis(&post)
    );
    assert_eq!(grain_axis(&Mesh::default()), DVec3::Y);
}

// ---------------------------------------------------------------- property test

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn synthetic_trees_conserve_triangles_and_keep_leaves_whole(
        cards in 0usize..120,
        seed in any::<u64>(),
        clusters in 1usize..40,
        named in any::<bool>(),
    ) {
        let tree = synthetic_tree(cards, seed);
        let trunk_tris = cylinder(DVec3::ZERO, 0.3, 6.0, 8, 4).triangle_count();
        let name = if named { "OakLeaves" } else { "tree" };
        let obj = object(vec![part(name, tree.clone())]);
        let options = TreeOptions::default().with_leaf_clusters(clusters);
        if named {
            // The part name says leaves: everything is a leaf, nothing is wood.
            let split = split_tree(&obj, &options).unwrap();
            check_split("named", &[&tree], &split);
            prop_assert_eq!(split.leaf_triangles, tree.triangle_count());
            prop_assert_eq!(split.classified.by_name, tree.triangle_count());
            return Ok(());
        }
        let split = split_tree(&obj, &options).unwrap();
        check_split("synthetic", &[&tree], &split);
        prop_assert_eq!(split.wood_triangles, trunk_tris);
        prop_assert_eq!(split.leaf_triangles, 2 * cards);
        prop_assert_eq!(split.leaves.len(), clusters.min(cards));
        prop_assert!(split.wood.len() == 1 && split.wood[0].axis.y > 0.999);
        // Each card's two triangles are in the same cluster.
        let mut cluster_of: HashMap<[[u64; 3]; 3], usize> = HashMap::new();
        for (i, l) in split.leaves.iter().enumerate() {
            for t in 0..l.mesh.triangle_count() {
                cluster_of.insert(corners(&l.mesh, t), i);
            }
        }
        for c in 0..cards {
            let first = trunk_tris + 2 * c;
            let a = cluster_of[&corners(&tree, first)];
            let b = cluster_of[&corners(&tree, first + 1)];
            prop_assert_eq!(a, b, "card {} split across clusters", c);
        }
    }
}

// ---------------------------------------------------------------- errors

#[test]
fn bad_input_is_an_error() {
    let options = TreeOptions::default();
    let mut cache = TreeCache::new();
    let mut none = object(Vec::new());
    none.lods.clear();
    assert_eq!(split_tree(&none, &options), Err(TreeError::NoLods));
    assert!(matches!(
        cache.split(&none, &options),
        Err(TreeError::NoLods)
    ));

    let empty = object(vec![part("tree", Mesh::default())]);
    assert_eq!(
        split_tree(&empty, &options),
        Err(TreeError::NoTriangles { lod: 0 })
    );
    assert!(matches!(
        cache.split(&empty, &options),
        Err(TreeError::NoTriangles { lod: 0 })
    ));

    let mut nan = synthetic_tree(3, 1);
    nan.positions[5].y = f64::NAN;
    let nan = object(vec![
        part(
            "tree",
            Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 2]]),
        ),
        part("bad", nan),
    ]);
    assert!(matches!(
        split_tree(&nan, &options),
        Err(TreeError::InvalidMesh { part: 1, .. })
    ));
    assert!(matches!(
        cache.split(&nan, &options),
        Err(TreeError::InvalidMesh { part: 1, .. })
    ));

    let mut out_of_range = synthetic_tree(3, 1);
    out_of_range.indices[0][1] = 10_000;
    let out_of_range = object(vec![part("tree", out_of_range)]);
    assert!(matches!(
        split_tree(&out_of_range, &options),
        Err(TreeError::InvalidMesh { part: 0, .. })
    ));
    assert!(matches!(
        cache.split(&out_of_range, &options),
        Err(TreeError::InvalidMesh { part: 0, .. })
    ));

    let mut singular = object(vec![part("tree", synthetic_tree(3, 1))]);
    singular.lods[0].parts[0].source = Some(SourceMesh {
        key: 1,
        to_world: DAffine3::from_scale(DVec3::new(1.0, 0.0, 1.0)),
    });
    assert!(matches!(
        cache.split(&singular, &options),
        Err(TreeError::InvalidTransform { part: 0 })
    ));
    singular.lods[0].parts[0].source = Some(SourceMesh {
        key: 1,
        to_world: DAffine3::from_translation(DVec3::new(f64::INFINITY, 0.0, 0.0)),
    });
    assert!(matches!(
        cache.split(&singular, &options),
        Err(TreeError::InvalidTransform { part: 0 })
    ));

    let tree = object(vec![part("tree", synthetic_tree(3, 1))]);
    for bad in [
        options.with_leaf_clusters(0),
        options.with_leaf_cluster_size(f64::NAN),
        options.with_min_wood_fraction(2.0),
        options.with_sheet_flatness(-1.0),
        options.with_blob_elongation(0.5),
        options.with_content_quantum(0.0),
    ] {
        assert!(matches!(
            split_tree(&tree, &bad),
            Err(TreeError::InvalidOption { .. })
        ));
        assert!(matches!(
            cache.split(&tree, &bad),
            Err(TreeError::InvalidOption { .. })
        ));
    }
    assert!(cache.is_empty());
    // Messages name the problem.
    let e = split_tree(&tree, &options.with_leaf_clusters(0)).unwrap_err();
    assert!(e.to_string().contains("leaf_clusters"));
}
