//! Scene loading and classification (`shardfall::scene`).
//!
//! Invariants guarded here:
//! - a tagged node and its untagged descendants are one object whose parts inherit its
//!   info (`part.info == None`); extras tags on descendants make tree parts
//!   (`info: Some`) or objects of their own; untagged mesh nodes are scenery;
//! - LODs come most detailed first whatever the file order: `_LOD<n>` children,
//!   `MSFT_lod` (coarser levels placed under the node's parent), sibling `_LOD<n>` objects;
//! - nodes instancing one glTF mesh share `SourceMesh::key` and differ in `to_world`,
//!   and `part.mesh` is the source geometry moved by `to_world`;
//! - rules apply by node and primitive-material name, first match wins, extras win;
//! - malformed extras and classification files are typed errors naming the node or rule;
//! - the glob matcher agrees with a naive recursive reference;
//! - real data (shared folder, skipped when absent): the Delft tile's object counts per
//!   terrain type, and the ez-tree trees as one tree each with wood and leaf parts.
//!
//! Index: `hierarchy_*` (the glTF reader), `objects_*` (scene rules on a file built
//! here), `delft_*` and `eztree_*` (real data), `bad_*` (errors), `glob_*`.

use std::f64::consts::FRAC_1_SQRT_2;
use std::path::PathBuf;

use glam::{DAffine3, DVec3};
use proptest::prelude::*;
use serde_json::{json, Value};
use shardfall::mesh::io::{read_gltf_hierarchy, Format};
use shardfall::pattern::Material;
use shardfall::scene::{
    self, glob_match, Classification, Scene, SceneError, SceneObject, TerrainType,
};
use shardfall_testkit::require_data;

/// A minimal GLB writer: unit tetrahedra as primitives, nodes given as JSON.
#[derive(Default)]
struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<String>,
}

impl GlbBuilder {
    fn view(&mut self, data: &[u8]) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": data.len()}));
        self.bin.extend_from_slice(data);
        self.views.len() - 1
    }

    /// A mesh with one tetrahedron primitive per `(material, offset)`.
    fn mesh(&mut self, primitives: &[(&str, [f32; 3])]) -> usize {
        let mut prims = Vec::new();
        for &(material, o) in primitives {
            let corners = [
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ];
            let positions: Vec<f32> = corners
                .iter()
                .flat_map(|c: &[f32; 3]| [c[0] + o[0], c[1] + o[1], c[2] + o[2]])
                .collect();
            let bytes: Vec<u8> = positions.iter().flat_map(|v| v.to_le_bytes()).collect();
            let view = self.view(&bytes);
            self.accessors.push(json!({
                "bufferView": view, "componentType": 5126, "count": 4, "type": "VEC3",
                "min": [o[0], o[1], o[2]], "max": [o[0] + 1.0, o[1] + 1.0, o[2] + 1.0],
            }));
            let pos = self.accessors.len() - 1;
            let indices: [u32; 12] = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];
            let bytes: Vec<u8> = indices.iter().flat_map(|v| v.to_le_bytes()).collect();
            let view = self.view(&bytes);
            self.accessors.push(json!({
                "bufferView": view, "componentType": 5125, "count": 12, "type": "SCALAR",
            }));
            let idx = self.accessors.len() - 1;
            let m = match self.materials.iter().position(|m| m == material) {
                Some(m) => m,
                None => {
                    self.materials.push(material.to_string());
                    self.materials.len() - 1
                }
            };
            prims.push(json!({"attributes": {"POSITION": pos}, "indices": idx, "material": m}));
        }
        self.meshes.push(json!({"primitives": prims}));
        self.meshes.len() - 1
    }

    fn glb(&self, nodes: &[Value], roots: &[usize]) -> Vec<u8> {
        let mut bin = self.bin.clone();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let doc = json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": roots}],
            "nodes": nodes,
            "meshes": self.meshes,
            "materials": self.materials.iter().map(|m| json!({"name": m})).collect::<Vec<_>>(),
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": bin.len()}],
        });
        let mut text = serde_json::to_vec(&doc).unwrap();
        while text.len() % 4 != 0 {
            text.push(b' ');
        }
        let total = 12 + 8 + text.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(text.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&text);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

fn tag(terrain: &str) -> Value {
    json!({"shardfall": {"terrain": terrain}})
}

/// The test file: see the node comments for what each one exercises.
fn test_scene() -> Vec<u8> {
    let mut b = GlbBuilder::default();
    let brick = b.mesh(&[("brick", [0.0; 3])]);
    let tile = b.mesh(&[("tile", [0.0, 3.0, 0.0])]);
    let mixed = b.mesh(&[("bark", [0.0; 3]), ("leaf_a", [0.0, 2.0, 0.0])]);
    let bark = b.mesh(&[("bark", [0.0; 3])]);
    let leaf = b.mesh(&[("Leaf", [0.0, 2.0, 0.0])]);
    let rock = b.mesh(&[("stone", [0.0; 3])]);
    let pebble = b.mesh(&[("stone", [0.5, 0.0, 0.0])]);
    let crate_ = b.mesh(&[("wood", [0.0; 3])]);
    let nodes = vec![
        // 0: a building tagged in extras, translated; children inherit.
        json!({"name": "House", "translation": [10.0, 0.0, 0.0], "children": [1, 2, 3],
               "extras": {"shardfall": {"terrain": "building", "density": 2000}, "id": 7}}),
        json!({"name": "walls", "mesh": brick}),
        // 2: a building inside the building: its own object.
        json!({"name": "annex", "mesh": brick, "translation": [0.0, 0.0, 4.0],
               "extras": {"shardfall": {"terrain": "building", "material": "wood"}}}),
        json!({"name": "roof", "children": [4]}),
        json!({"name": "tiles", "mesh": tile}),
        // 5: a tree whose LOD children come coarse first in the file.
        json!({"name": "Oak", "extras": tag("lod_tree"), "children": [6, 7]}),
        json!({"name": "Oak_LOD1", "mesh": mixed}),
        json!({"name": "oak-lod0", "children": [8, 9]}),
        json!({"name": "trunk", "mesh": bark}),
        // 9: tagged leaves with an untagged child that inherits the tag (not the rule).
        json!({"name": "crown", "mesh": leaf, "extras": tag("tree_leaf"), "children": [10]}),
        json!({"name": "twig", "mesh": bark}),
        // 11: untagged: scenery.
        json!({"name": "Statue", "mesh": brick, "translation": [0.0, 5.0, 0.0]}),
        // 12: MSFT_lod: 13 and 14 are coarser levels, not in the scene.
        json!({"name": "Rock", "mesh": rock, "translation": [0.0, 0.0, 20.0],
               "extras": tag("ground"), "extensions": {"MSFT_lod": {"ids": [13, 14]}}}),
        json!({"name": "Rock_mid", "mesh": rock, "translation": [0.0, 0.0, 30.0]}),
        json!({"name": "Rock_far", "mesh": pebble}),
        // 15, 16: one mesh instanced twice.
        json!({"name": "Crate_a", "mesh": crate_, "translation": [0.0, 0.0, 5.0],
               "extras": tag("building")}),
        json!({"name": "Crate_b", "mesh": crate_, "rotation": [0.0, 0.0, FRAC_1_SQRT_2, FRAC_1_SQRT_2],
               "extras": tag("building")}),
        // 17: an untagged group whose children a rule marks lod_tree: one object.
        json!({"name": "Props", "children": [18, 19]}),
        json!({"name": "Pine_LOD1", "mesh": bark}),
        json!({"name": "Pine_LOD0", "mesh": mixed}),
    ];
    b.glb(&nodes, &[0, 5, 11, 12, 15, 16, 17])
}

fn tree_rules() -> Classification {
    Classification::from_json(
        &json!({"format": "shardfall-classes", "version": 1, "rules": [
            {"node": "pine_lod*", "terrain": "lod_tree"},
            {"mesh_material": "bark", "terrain": "tree_wood"},
            {"mesh_material": "leaf*", "terrain": "tree_leaf"},
        ]})
        .to_string(),
    )
    .unwrap()
}

fn object<'a>(scene: &'a Scene, name: &str) -> &'a SceneObject {
    scene
        .objects
        .iter()
        .find(|o| o.name == name)
        .unwrap_or_else(|| panic!("no object {name}"))
}

fn part_names(o: &SceneObject, lod: usize) -> Vec<&str> {
    o.lods[lod].parts.iter().map(|p| p.name.as_str()).collect()
}

fn terrain(o: &SceneObject, lod: usize, part: &str) -> Option<TerrainType> {
    o.lods[lod]
        .parts
        .iter()
        .find(|p| p.name == part)
        .unwrap_or_else(|| panic!("no part {part}"))
        .info
        .map(|i| i.terrain)
}

#[test]
fn hierarchy_keeps_every_node_with_parents_transforms_and_lods() {
    let h = read_gltf_hierarchy(&test_scene()).unwrap();
    assert_eq!(h.nodes.len(), 20);
    let roof = h.node(3).unwrap();
    assert_eq!(
        (roof.name.as_str(), roof.parent, roof.mesh_index),
        ("roof", Some(0), None)
    );
    assert_eq!(h.node(0).unwrap().children, vec![1, 2, 3]);
    let tiles = h.node(4).unwrap();
    assert_eq!(tiles.world.translation, DVec3::new(10.0, 0.0, 0.0));
    // The mesh is in world coordinates: the source's first vertex (0, 3, 0) moved.
    assert_eq!(
        tiles.mesh.as_ref().unwrap().positions[0],
        DVec3::new(10.0, 3.0, 0.0)
    );
    assert_eq!(h.node(0).unwrap().extras.as_ref().unwrap()["id"], 7);
    let rock = h.node(12).unwrap();
    assert_eq!(rock.lods, vec![13, 14]);
    let mid = h.node(13).unwrap();
    assert_eq!((mid.lod_of, mid.parent), (Some(12), None));
    // A level replaces its node under the node's parent: the root, so its own translation.
    assert_eq!(mid.world.translation, DVec3::new(0.0, 0.0, 30.0));
    // Pre-order: a node before its children, levels after the node's subtree.
    let order: Vec<usize> = h.nodes.iter().map(|n| n.index).collect();
    assert_eq!(order, (0..20).collect::<Vec<_>>());
}

#[test]
fn hierarchy_meshes_are_what_load_flattens() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/tests");
    for file in ["hierarchy_embedded.gltf", "hierarchy_external.gltf"] {
        let path = dir.join(file);
        let flat = shardfall::mesh::io::load(&path).unwrap();
        let h = shardfall::mesh::io::load_gltf_hierarchy(&path).unwrap();
        let with_mesh: Vec<_> = h.nodes.iter().filter(|n| n.mesh.is_some()).collect();
        assert_eq!(with_mesh.len(), flat.len(), "{file}");
        for (n, f) in with_mesh.iter().zip(&flat) {
            assert_eq!(
                (&n.name, n.mesh.as_ref().unwrap()),
                (&f.name, &f.mesh),
                "{file}"
            );
            assert_eq!(n.extras, f.extras);
        }
        assert!(
            h.nodes.len() > flat.len(),
            "{file}: the mesh-less root is kept"
        );
    }
}

#[test]
fn hierarchy_rejects_msft_lod_naming_a_missing_node() {
    let mut b = GlbBuilder::default();
    let m = b.mesh(&[("a", [0.0; 3])]);
    let nodes = [json!({"name": "x", "mesh": m, "extensions": {"MSFT_lod": {"ids": [5]}}})];
    let err = read_gltf_hierarchy(&b.glb(&nodes, &[0])).unwrap_err();
    assert!(err.to_string().contains("MSFT_lod"), "{err}");
}

#[test]
fn objects_inherit_from_the_tagged_ancestor() {
    let scene = scene::from_bytes(&test_scene(), Format::Glb, "test", None).unwrap();
    let house = object(&scene, "House");
    let info = house.info.unwrap();
    assert_eq!(
        (info.terrain, info.material, info.density),
        (TerrainType::Building, Material::Concrete, 2000.0)
    );
    assert_eq!(house.lods.len(), 1);
    assert_eq!(part_names(house, 0), ["walls", "tiles"]);
    assert!(house.lods[0].parts.iter().all(|p| p.info.is_none()));
    assert_eq!(house.extras.as_ref().unwrap()["id"], 7);
    // The tagged descendant is an object of its own, with its own material.
    let annex = object(&scene, "annex");
    assert_eq!(annex.info.unwrap().material, Material::Wood);
    assert_eq!(
        annex.info.unwrap().density,
        TerrainType::Building.default_density()
    );
    assert_eq!(part_names(annex, 0), ["annex"]);
    // Untagged: scenery, one object per node.
    let statue = object(&scene, "Statue");
    assert_eq!(statue.info, None);
    assert_eq!(statue.bounds().unwrap().0, DVec3::new(0.0, 5.0, 0.0));
    // File order of the first node.
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "House",
            "annex",
            "Oak",
            "Statue",
            "Rock",
            "Crate_a",
            "Crate_b",
            "Pine_LOD1",
            "Pine_LOD0"
        ]
    );
    // Without a classification the Pine levels are untagged scenery, not grouped.
    assert_eq!(object(&scene, "Pine_LOD0").info, None);
}

#[test]
fn objects_lods_from_suffixed_children_come_most_detailed_first() {
    let scene = scene::from_bytes(&test_scene(), Format::Glb, "test", None).unwrap();
    let oak = object(&scene, "Oak");
    assert_eq!(oak.info.unwrap().terrain, TerrainType::LodTree);
    let lods: Vec<&str> = oak.lods.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(lods, ["oak-lod0", "Oak_LOD1"]);
    assert_eq!(part_names(oak, 0), ["trunk", "crown", "twig"]);
    assert_eq!(terrain(oak, 0, "trunk"), None);
    assert_eq!(terrain(oak, 0, "crown"), Some(TerrainType::TreeLeaf));
    assert_eq!(terrain(oak, 0, "twig"), Some(TerrainType::TreeLeaf));
    // No rules: the mixed level stays one part.
    assert_eq!(part_names(oak, 1), ["Oak_LOD1"]);
}

#[test]
fn objects_tree_primitives_are_classified_by_material() {
    let classes = tree_rules();
    let scene = scene::from_bytes(&test_scene(), Format::Glb, "test", Some(&classes)).unwrap();
    let oak = object(&scene, "Oak");
    assert_eq!(terrain(oak, 0, "trunk"), Some(TerrainType::TreeWood));
    // The extras tag inherited from `crown` wins over the bark rule.
    assert_eq!(terrain(oak, 0, "twig"), Some(TerrainType::TreeLeaf));
    assert_eq!(part_names(oak, 1), ["Oak_LOD1/bark", "Oak_LOD1/leaf_a"]);
    assert_eq!(
        terrain(oak, 1, "Oak_LOD1/bark"),
        Some(TerrainType::TreeWood)
    );
    assert_eq!(
        terrain(oak, 1, "Oak_LOD1/leaf_a"),
        Some(TerrainType::TreeLeaf)
    );
    let split = &oak.lods[1].parts;
    assert_eq!(split[0].mesh.triangle_count(), 4);
    assert_eq!(split[0].mesh.materials, ["bark"]);
    assert_ne!(split[0].source.unwrap().key, split[1].source.unwrap().key);
    // Rules do not reach inside objects otherwise: the House's parts stay untagged.
    assert!(object(&scene, "House").lods[0]
        .parts
        .iter()
        .all(|p| p.info.is_none()));
}

#[test]
fn objects_sibling_lods_marked_by_a_rule_group_into_one_tree() {
    let classes = tree_rules();
    let scene = scene::from_bytes(&test_scene(), Format::Glb, "test", Some(&classes)).unwrap();
    let pine = object(&scene, "Pine");
    assert_eq!(pine.info.unwrap().terrain, TerrainType::LodTree);
    let lods: Vec<&str> = pine.lods.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(lods, ["Pine_LOD0", "Pine_LOD1"]);
    assert_eq!(part_names(pine, 0), ["Pine_LOD0/bark", "Pine_LOD0/leaf_a"]);
    assert_eq!(part_names(pine, 1), ["Pine_LOD1"]);
    assert_eq!(terrain(pine, 1, "Pine_LOD1"), Some(TerrainType::TreeWood));
    assert!(!scene.objects.iter().any(|o| o.name.starts_with("Pine_")));
}

#[test]
fn objects_msft_lod_levels_follow_the_node() {
    let scene = scene::from_bytes(&test_scene(), Format::Glb, "test", None).unwrap();
    let rock = object(&scene, "Rock");
    assert_eq!(rock.info.unwrap().terrain, TerrainType::Ground);
    let lods: Vec<&str> = rock.lods.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(lods, ["Rock", "Rock_mid", "Rock_far"]);
    let mid = &rock.lods[1].parts[0];
    assert_eq!(
        mid.source.unwrap().to_world.translation,
        DVec3::new(0.0, 0.0, 30.0)
    );
    // The levels are not objects of their own.
    assert!(!scene.objects.iter().any(|o| o.name == "Rock_mid"));
    // Same mesh at two levels: same key.
    assert_eq!(
        rock.lods[0].parts[0].source.unwrap().key,
        mid.source.unwrap().key
    );
}

#[test]
fn objects_instances_share_the_source_key() {
    let scene = scene::from_bytes(&test_scene(), Format::Glb, "test", None).unwrap();
    let a = object(&scene, "Crate_a").lods[0].parts[0].clone();
    let b = object(&scene, "Crate_b").lods[0].parts[0].clone();
    let (sa, sb) = (a.source.unwrap(), b.source.unwrap());
    assert_eq!(sa.key, sb.key);
    assert_ne!(sa.to_world, sb.to_world);
    assert_eq!(
        sa.to_world,
        DAffine3::from_translation(DVec3::new(0.0, 0.0, 5.0))
    );
    // part.mesh = source geometry placed by to_world: undo one placement, apply the other.
    let back = sb.to_world * sa.to_world.inverse();
    for (pa, pb) in a.mesh.positions.iter().zip(&b.mesh.positions) {
        assert!((back.transform_point3(*pa) - *pb).length() < 1e-6);
    }
    // Every part of every object has a source.
    assert!(scene
        .objects
        .iter()
        .flat_map(|o| o.lods.iter().flat_map(|l| &l.parts))
        .all(|p| p.source.is_some()));
    // Another mesh, another key.
    let walls = &object(&scene, "House").lods[0].parts[0];
    assert_ne!(walls.source.unwrap().key, sa.key);
}

#[test]
fn objects_from_a_flat_format_are_roots() {
    let obj = "o cube\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no Building/x\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let classes = Classification::from_json(
        r#"{"format": "shardfall-classes", "version": 1, "rules": [{"node": "building/*", "terrain": "building"}]}"#,
    )
    .unwrap();
    let scene = scene::from_bytes(obj.as_bytes(), Format::Obj, "flat", Some(&classes)).unwrap();
    let infos: Vec<_> = scene
        .objects
        .iter()
        .map(|o| o.info.map(|i| i.terrain))
        .collect();
    assert_eq!(infos, [None, Some(TerrainType::Building)]);
}

fn classes_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/classes")
        .join(name)
}

fn count(scene: &Scene, terrain: Option<TerrainType>) -> usize {
    scene
        .objects
        .iter()
        .filter(|o| o.info.map(|i| i.terrain) == terrain)
        .count()
}

#[test]
fn delft_tile_counts_per_terrain_type() {
    let Some(path) = require_data("city/delft_lod1_tile.glb") else {
        return;
    };
    let classes = Classification::load(&classes_file("delft.json")).unwrap();
    let scene = scene::load(&path, Some(&classes)).unwrap();
    // 160 Building + 3 Bridge; 81 LandUse + 143 Road; 126 PlantCover + 3 WaterBody + 54
    // GenericCityObject. One node per city object, no hierarchy.
    assert_eq!(scene.objects.len(), 570);
    assert_eq!(count(&scene, Some(TerrainType::Building)), 163);
    assert_eq!(count(&scene, Some(TerrainType::Ground)), 224);
    assert_eq!(count(&scene, None), 183);
    let building = scene
        .objects
        .iter()
        .find(|o| o.name.starts_with("Building/"))
        .unwrap();
    let info = building.info.unwrap();
    assert_eq!((info.material, info.density), (Material::Concrete, 2400.0));
    // Without a classification the tile is all scenery.
    let bare = scene::load(&path, None).unwrap();
    assert_eq!(count(&bare, None), 570);
}

#[test]
fn eztree_trees_are_one_tree_with_wood_and_leaf_parts() {
    let classes = Classification::load(&classes_file("trees.json")).unwrap();
    for name in [
        "ash_medium",
        "aspen_small",
        "bush_1",
        "oak_medium",
        "pine_medium",
    ] {
        let Some(path) = require_data(&format!("trees/eztree_{name}.glb")) else {
            return;
        };
        let scene = scene::load(&path, Some(&classes)).unwrap();
        assert_eq!(scene.objects.len(), 1, "{name}");
        let tree = &scene.objects[0];
        assert_eq!(tree.name, format!("eztree_{name}"));
        assert_eq!(tree.info.unwrap().terrain, TerrainType::LodTree);
        assert_eq!(tree.lods.len(), 1);
        assert_eq!(part_names(tree, 0), ["branches", "leaves"]);
        assert_eq!(terrain(tree, 0, "branches"), Some(TerrainType::TreeWood));
        assert_eq!(terrain(tree, 0, "leaves"), Some(TerrainType::TreeLeaf));
    }
    // A low-poly tree of one material is a tree by its node name, one untagged part.
    if let Some(path) = require_data("trees/tree_beech_lowpoly.glb") {
        let scene = scene::load(&path, Some(&classes)).unwrap();
        assert_eq!(scene.objects.len(), 1);
        assert_eq!(scene.objects[0].info.unwrap().terrain, TerrainType::LodTree);
        assert_eq!(terrain(&scene.objects[0], 0, "tree-beech"), None);
    }
    // No node or material names to go by: scenery.
    if let Some(path) = require_data("trees/tree_cc0_trunk_leafcards.glb") {
        let scene = scene::load(&path, Some(&classes)).unwrap();
        assert!(scene.objects.iter().all(|o| o.info.is_none()));
    }
}

fn one_node(extras: Value) -> Vec<u8> {
    let mut b = GlbBuilder::default();
    let m = b.mesh(&[("a", [0.0; 3])]);
    b.glb(
        &[json!({"name": "Tower", "mesh": m, "extras": extras})],
        &[0],
    )
}

#[test]
fn bad_extras_name_the_node() {
    let cases = [
        json!({"shardfall": {"terrain": "castle"}}),
        json!({"shardfall": {"material": "wood"}}),
        json!({"shardfall": {"terrain": "building", "material": "glass"}}),
        json!({"shardfall": {"terrain": "building", "density": -1}}),
        json!({"shardfall": {"terrain": "building", "density": 0}}),
        json!({"shardfall": {"terrain": "building", "density": 1e9}}),
        json!({"shardfall": {"terrain": "building", "density": "heavy"}}),
        json!({"shardfall": {"terrain": "building", "densty": 2400}}),
        json!({"shardfall": "building"}),
    ];
    for extras in cases {
        let err = scene::from_bytes(&one_node(extras.clone()), Format::Glb, "t", None).unwrap_err();
        match err {
            SceneError::BadExtras { node, .. } => assert_eq!(node, "Tower", "{extras}"),
            other => panic!("{extras}: {other}"),
        }
    }
    // Extras without a `shardfall` key are somebody else's: scenery, kept as read.
    let scene = scene::from_bytes(&one_node(json!({"x": 1})), Format::Glb, "t", None).unwrap();
    assert_eq!(scene.objects[0].info, None);
    assert_eq!(scene.objects[0].extras, Some(json!({"x": 1})));
}

fn rules(rules: Value) -> Result<Classification, SceneError> {
    Classification::from_json(
        &json!({"format": "shardfall-classes", "version": 1, "rules": rules}).to_string(),
    )
}

#[test]
fn bad_classification_documents() {
    for text in [
        "not json",
        r#"{"format": "shardfall-patterns", "version": 1, "rules": []}"#,
        r#"{"format": "shardfall-classes", "version": 2, "rules": []}"#,
        r#"{"format": "shardfall-classes", "rules": []}"#,
        r#"{"format": "shardfall-classes", "version": 1}"#,
        r#"{"format": "shardfall-classes", "version": 1, "rules": [], "extra": 1}"#,
    ] {
        let err = Classification::from_json(text).unwrap_err();
        assert!(
            matches!(err, SceneError::BadClassification { .. }),
            "{text}: {err}"
        );
    }
    let missing = Classification::load(&classes_file("no_such_file.json")).unwrap_err();
    assert!(matches!(missing, SceneError::ClassificationIo { .. }));
}

#[test]
fn bad_rules_name_their_index() {
    let ok = json!({"node": "a*", "terrain": "ground"});
    let cases = [
        json!({"node": "x", "terrain": "castle"}),
        json!({"node": "x", "terrain": "building", "material": "glass"}),
        json!({"mesh_material": "x", "terrain": "building", "density": 0}),
        json!({"node": "x", "terrain": "building", "density": 30000}),
        json!({"node": "x", "terrain": "building", "density": -5}),
        json!({"node": "x"}),
        json!({"terrain": "building"}),
        json!({"node": 3, "terrain": "building"}),
        json!({"node": "x", "terrain": "building", "colour": "red"}),
        json!("Building/*"),
    ];
    for bad in cases {
        let err = rules(json!([ok, bad])).unwrap_err();
        match &err {
            SceneError::BadRule { rule, .. } => assert_eq!(*rule, 1, "{bad}: {err}"),
            other => panic!("{bad}: {other}"),
        }
    }
    // `material` is the destruction material; a glTF material pattern there gets a hint.
    let err =
        rules(json!([{"material": "leaf*", "node": "*", "terrain": "tree_leaf"}])).unwrap_err();
    assert!(err.to_string().contains("mesh_material"), "{err}");
    // Rules built in code are checked too.
    let mut classes = rules(json!([ok])).unwrap();
    classes.rules[0].info.density = f64::NAN;
    assert!(matches!(
        classes.validate(),
        Err(SceneError::BadRule { rule: 0, .. })
    ));
    let bytes = test_scene();
    assert!(matches!(
        scene::from_bytes(&bytes, Format::Glb, "t", Some(&classes)),
        Err(SceneError::BadRule { rule: 0, .. })
    ));
}

#[test]
fn classification_round_trips_and_first_rule_wins() {
    let classes = rules(json!([
        {"node": "Building/*", "terrain": "building", "material": "concrete", "density": 2400},
        {"node": "building/shed*", "terrain": "building", "material": "wood"},
        {"mesh_material": "leaf*", "terrain": "tree_leaf"},
    ]))
    .unwrap();
    let back = Classification::from_json(&classes.to_json()).unwrap();
    assert_eq!(back, classes);
    let (rule, info) = classes.classify("Building/shed_2", &[]).unwrap();
    assert_eq!((rule, info.material), (0, Material::Concrete));
    assert_eq!(
        classes.classify("hedge", &["stone", "LEAF_02"]).unwrap().0,
        2
    );
    assert!(classes.classify("hedge", &[]).is_none());
    for file in ["delft.json", "trees.json"] {
        Classification::load(&classes_file(file)).unwrap();
    }
}

/// The reference: the definition, recursively.
fn glob_reference(p: &[char], t: &[char]) -> bool {
    match (p.first(), t.first()) {
        (None, _) => t.is_empty(),
        (Some('*'), _) => {
            glob_reference(&p[1..], t) || (!t.is_empty() && glob_reference(p, &t[1..]))
        }
        (Some(_), None) => false,
        (Some('?'), Some(_)) => glob_reference(&p[1..], &t[1..]),
        (Some(a), Some(b)) => a == b && glob_reference(&p[1..], &t[1..]),
    }
}

#[test]
fn glob_known_cases() {
    for (p, t, want) in [
        ("Building/*", "Building/b1105d28c-00ba", true),
        ("building/*", "BUILDING/x", true),
        ("Building/*", "Bridge/x", false),
        ("*", "", true),
        ("", "", true),
        ("", "a", false),
        ("leaf?", "leaf", false),
        ("leaf?", "leaf1", true),
        ("*a*b", "xxaxxbxb", true),
        ("*a*b", "xxaxxbx", false),
        ("a**b", "ab", true),
        ("?", "é", true),
        ("*LOD?", "tree_lod1", true),
    ] {
        assert_eq!(glob_match(p, t), want, "{p:?} vs {t:?}");
    }
}

proptest! {
    #[test]
    fn glob_agrees_with_the_reference(p in "[ab*?]{0,8}", t in "[abAB]{0,10}") {
        let pc: Vec<char> = p.chars().collect();
        let tc: Vec<char> = t.to_lowercase().chars().collect();
        prop_assert_eq!(glob_match(&p, &t), glob_reference(&pc, &tc));
    }
}
