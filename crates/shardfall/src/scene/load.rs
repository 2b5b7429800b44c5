//! Building a [`Scene`] from a file's node hierarchy: tags, inheritance, LODs.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use super::classify::tag_from_extras;
use super::{
    Classification, Lod, Scene, SceneError, SceneObject, ScenePart, SourceMesh, TerrainInfo,
    TerrainType,
};
use crate::mesh::io::{self, Format, GltfHierarchy, GltfNode};
use crate::mesh::{Mesh, SurfaceId};
use crate::tree::lod_suffix;

/// Reads the scene at `path` and classifies its objects (see the [module
/// docs](super) for the rules). glTF (`.glb`, `.gltf`) keeps its node hierarchy; the other
/// formats [`mesh::io`](crate::mesh::io) reads are a flat list of root nodes (a CityJSON
/// object is named `"<type>/<id>"`, so a classification can still match it).
///
/// # Errors
/// [`SceneError::Io`] when the file cannot be read or parsed, [`SceneError::BadExtras`]
/// naming a node with a malformed `extras.shardfall`.
pub fn load(path: &Path, classes: Option<&Classification>) -> Result<Scene, SceneError> {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
    let hierarchy = match Format::from_path(path) {
        Some(Format::Glb | Format::Gltf) => io::load_gltf_hierarchy(path)?,
        _ => {
            let bytes = std::fs::read(path).map_err(|source| io::IoError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            GltfHierarchy::flat(io::load(path)?, &bytes)
        }
    };
    from_hierarchy(&hierarchy, stem, classes)
}

/// [`load`] for bytes in memory, in the given format; `name_hint` names a tree assembled
/// from parts at the file's root when the scene has no name (see the module docs).
///
/// # Errors
/// As [`load`].
pub fn from_bytes(
    bytes: &[u8],
    format: Format,
    name_hint: &str,
    classes: Option<&Classification>,
) -> Result<Scene, SceneError> {
    let hierarchy = match format {
        Format::Glb | Format::Gltf => io::read_gltf_hierarchy(bytes)?,
        _ => GltfHierarchy::flat(io::load_bytes(bytes, format, name_hint)?, bytes),
    };
    from_hierarchy(&hierarchy, name_hint, classes)
}

/// Builds the scene of a hierarchy already read (see the module docs for the rules).
///
/// # Errors
/// [`SceneError::BadExtras`] naming a node with a malformed `extras.shardfall`;
/// [`SceneError::BadRule`] when `classes` was built in code with an invalid rule.
pub fn from_hierarchy(
    hierarchy: &GltfHierarchy,
    name_hint: &str,
    classes: Option<&Classification>,
) -> Result<Scene, SceneError> {
    if let Some(classes) = classes {
        classes.validate()?;
    }
    let tags = hierarchy
        .nodes
        .iter()
        .map(|n| tag_from_extras(&n.name, n.extras.as_ref()))
        .collect::<Result<Vec<_>, _>>()?;
    let as_level: HashSet<usize> = hierarchy
        .nodes
        .iter()
        .flat_map(|n| n.lods.iter().copied())
        .collect();
    let mut builder = Builder {
        h: hierarchy,
        classes,
        tags,
        as_level,
        built: Vec::new(),
        orphans: BTreeMap::new(),
    };
    builder.run();
    Ok(builder.finish(name_hint))
}

/// The outermost call of a hierarchy walk.
enum Work {
    /// A node outside every object.
    Top(usize),
    /// A node that starts an object (with this info, `None` for scenery with LODs).
    Root(usize, Option<TerrainInfo>),
}

/// An object and where it came from, for ordering and sibling-LOD grouping.
struct Built {
    /// Pre-order position of its first node.
    order: usize,
    /// Set on objects of one node eligible for grouping with siblings: (parent,
    /// lower-case prefix, level).
    sibling_lod: Option<(Option<usize>, String, u32, String)>,
    object: SceneObject,
}

struct Builder<'a> {
    h: &'a GltfHierarchy,
    classes: Option<&'a Classification>,
    /// Extras tag per node position.
    tags: Vec<Option<TerrainInfo>>,
    /// Nodes some `MSFT_lod` names: reached only as levels of that node.
    as_level: HashSet<usize>,
    built: Vec<Built>,
    /// Tree parts outside every object, by parent index (`None`: the scene root).
    orphans: BTreeMap<Option<usize>, Vec<usize>>,
}

fn is_tree_part(t: TerrainType) -> bool {
    matches!(t, TerrainType::TreeWood | TerrainType::TreeLeaf)
}

impl<'a> Builder<'a> {
    fn node(&self, pos: usize) -> &'a GltfNode {
        &self.h.nodes[pos]
    }

    /// Positions of a node's children, skipping nodes that are `MSFT_lod` levels.
    fn children(&self, pos: usize) -> Vec<usize> {
        self.node(pos)
            .children
            .iter()
            .filter(|c| !self.as_level.contains(c))
            .filter_map(|&c| self.h.position(c))
            .collect()
    }

    /// The extras tag, else (outside objects only) the first matching rule.
    fn top_tag(&self, pos: usize) -> Option<TerrainInfo> {
        if let Some(tag) = self.tags[pos] {
            return Some(tag);
        }
        let classes = self.classes?;
        let node = self.node(pos);
        let materials: Vec<&str> = node
            .mesh
            .as_ref()
            .map(|m| used_materials(m).into_iter().map(|(_, n)| n).collect())
            .unwrap_or_default();
        classes
            .classify(&node.name, &materials)
            .map(|(_, info)| info)
    }

    fn run(&mut self) {
        let mut work: Vec<Work> = self
            .h
            .roots
            .iter()
            .rev()
            .filter(|r| !self.as_level.contains(r))
            .filter_map(|&r| self.h.position(r))
            .map(Work::Top)
            .collect();
        while let Some(item) = work.pop() {
            match item {
                Work::Top(pos) => match self.top_tag(pos) {
                    Some(info) if is_tree_part(info.terrain) => {
                        let parent = self.node(pos).parent;
                        self.orphans.entry(parent).or_default().push(pos);
                    }
                    Some(info) => work.push(Work::Root(pos, Some(info))),
                    None if !self.node(pos).lods.is_empty() => work.push(Work::Root(pos, None)),
                    None => {
                        if let Some(part) = self.own_parts(pos, None, false).into_iter().next() {
                            let node = self.node(pos);
                            self.built.push(Built {
                                order: pos,
                                sibling_lod: None,
                                object: SceneObject {
                                    name: node.name.clone(),
                                    info: None,
                                    lods: vec![Lod {
                                        name: "LOD0".to_string(),
                                        parts: vec![part],
                                    }],
                                    extras: node.extras.clone(),
                                },
                            });
                        }
                        for c in self.children(pos).into_iter().rev() {
                            work.push(Work::Top(c));
                        }
                    }
                },
                Work::Root(pos, info) => {
                    let nested = self.build_object(pos, info);
                    work.extend(nested);
                }
            }
        }
    }

    /// Builds the object rooted at `pos`; returns the objects nested in it.
    fn build_object(&mut self, pos: usize, info: Option<TerrainInfo>) -> Vec<Work> {
        let tree = info.is_some_and(|i| i.terrain == TerrainType::LodTree);
        let mut nested = Vec::new();
        // The root's own mesh and children without a LOD suffix are in every level, as
        // a renderer would show them; `<x>_LOD<n>` children are the levels.
        let mut shared = self.own_parts(pos, None, tree);
        let mut levels: Vec<(u32, String, Vec<ScenePart>)> = Vec::new();
        for c in self.children(pos) {
            if let Some(w) = self.starts_object(c, info) {
                nested.push(w);
                continue;
            }
            let parts = self.collect(c, None, info, tree, &mut nested);
            match lod_suffix(&self.node(c).name) {
                Some((_, level)) => levels.push((level, self.node(c).name.clone(), parts)),
                None => shared.extend(parts),
            }
        }
        let mut lods = assemble_levels(shared, levels);
        let node = self.node(pos);
        // MSFT_lod: this node is the finest level, its `ids` the coarser ones.
        for &id in &node.lods {
            let Some(p) = self.h.position(id) else {
                continue;
            };
            let parts = self.collect(p, None, info, tree, &mut nested);
            lods.push(Lod {
                name: self.node(p).name.clone(),
                parts,
            });
        }
        if !node.lods.is_empty() && lods[0].name == "LOD0" {
            lods[0].name.clone_from(&node.name);
        }
        lods.retain(|l| !l.parts.is_empty());
        let sibling_lod = match (info, node.lods.is_empty(), lods.len()) {
            (Some(_), true, 1) => lod_suffix(&node.name).map(|(prefix, level)| {
                (
                    node.parent,
                    prefix.to_lowercase(),
                    level,
                    prefix.to_string(),
                )
            }),
            _ => None,
        };
        if !lods.is_empty() {
            self.built.push(Built {
                order: pos,
                sibling_lod,
                object: SceneObject {
                    name: node.name.clone(),
                    info,
                    lods,
                    extras: node.extras.clone(),
                },
            });
        }
        nested
    }

    /// `Some` when node `pos`, met inside an object of info `outer`, starts its own: an
    /// extras tag that is not a tree part, or an `MSFT_lod` (levels are per object).
    fn starts_object(&self, pos: usize, outer: Option<TerrainInfo>) -> Option<Work> {
        match self.tags[pos] {
            Some(tag) if !is_tree_part(tag.terrain) => Some(Work::Root(pos, Some(tag))),
            Some(_) => None,
            None if !self.node(pos).lods.is_empty() => Some(Work::Root(pos, outer)),
            None => None,
        }
    }

    /// The parts of node `start` and its descendants inside an object; descendants that
    /// start objects of their own go to `nested`. `tag` is `start`'s classification by a
    /// rule (extras are looked up here); `object` is the object's info, only used for
    /// nested `MSFT_lod` objects.
    fn collect(
        &self,
        start: usize,
        tag: Option<TerrainInfo>,
        object: Option<TerrainInfo>,
        tree: bool,
        nested: &mut Vec<Work>,
    ) -> Vec<ScenePart> {
        let mut parts = Vec::new();
        // (node, info inherited from the nearest tagged ancestor inside the object, and
        // whether that tag is from extras, which no rule overrides)
        let mut stack = vec![(start, tag, false)];
        while let Some((pos, inherited, explicit)) = stack.pop() {
            let (here, explicit) = match self.tags[pos] {
                Some(tag) => (Some(tag), true),
                None => (inherited, explicit),
            };
            parts.extend(self.own_parts(pos, here, tree && !explicit));
            for c in self.children(pos).into_iter().rev() {
                match self.starts_object(c, object) {
                    Some(w) => nested.push(w),
                    None => stack.push((c, here, explicit)),
                }
            }
        }
        parts
    }

    /// The parts of node `pos`'s own mesh, with `info`. With `split` (a tree part no
    /// extras classify), the primitives are classified by material: when they fall into
    /// different tree-part types, each material becomes its own part, `<node>/<material>`.
    fn own_parts(&self, pos: usize, info: Option<TerrainInfo>, split: bool) -> Vec<ScenePart> {
        let node = self.node(pos);
        let (Some(mesh), Some(mesh_index)) = (&node.mesh, node.mesh_index) else {
            return Vec::new();
        };
        let source = SourceMesh {
            key: self.h.mesh_key(mesh_index),
            to_world: node.world,
        };
        let whole = |info| ScenePart {
            name: node.name.clone(),
            mesh: mesh.clone(),
            info,
            source: Some(source),
        };
        let classes = match (split, self.classes) {
            (true, Some(c)) => c,
            _ => return vec![whole(info)],
        };
        let materials = used_materials(mesh);
        let per: Vec<Option<TerrainInfo>> = materials
            .iter()
            .map(|(_, m)| {
                classes
                    .rules
                    .iter()
                    .find(|r| is_tree_part(r.info.terrain) && r.matches(&node.name, Some(m)))
                    .map(|r| r.info)
                    .or(info)
            })
            .collect();
        if per.iter().all(|i| *i == per[0]) {
            return vec![whole(per.first().copied().flatten())];
        }
        materials
            .iter()
            .zip(per)
            .map(|((surface, name), info)| ScenePart {
                name: format!("{}/{name}", node.name),
                mesh: submesh(mesh, *surface),
                info,
                source: Some(SourceMesh {
                    key: fnv1a(source.key, name.as_bytes()),
                    to_world: node.world,
                }),
            })
            .collect()
    }

    fn finish(mut self, name_hint: &str) -> Scene {
        // Tree parts outside any object: the parts under one parent are one tree.
        let orphans = std::mem::take(&mut self.orphans);
        for (parent, members) in orphans {
            let mut nested = Vec::new();
            let mut shared = Vec::new();
            let mut levels = Vec::new();
            for &m in &members {
                let parts = self.collect(m, self.top_tag(m), None, true, &mut nested);
                match lod_suffix(&self.node(m).name) {
                    Some((_, level)) => levels.push((level, self.node(m).name.clone(), parts)),
                    None => shared.extend(parts),
                }
            }
            let parent_node = parent.and_then(|p| self.h.node(p));
            let name = parent_node.map_or_else(
                || {
                    self.h
                        .scene_name
                        .clone()
                        .unwrap_or_else(|| name_hint.to_string())
                },
                |p| p.name.clone(),
            );
            let mut lods = assemble_levels(shared, levels);
            lods.retain(|l| !l.parts.is_empty());
            if !lods.is_empty() {
                self.built.push(Built {
                    order: members[0],
                    sibling_lod: None,
                    object: SceneObject {
                        name,
                        info: Some(TerrainInfo::new(TerrainType::LodTree)),
                        lods,
                        extras: parent_node.and_then(|p| p.extras.clone()),
                    },
                });
            }
            // Objects tagged inside tree parts are still objects.
            let mut work = nested;
            while let Some(w) = work.pop() {
                if let Work::Root(pos, info) = w {
                    work.extend(self.build_object(pos, info));
                }
            }
        }
        self.built.sort_by_key(|b| b.order);
        Scene {
            objects: group_sibling_lods(self.built),
        }
    }
}

/// Sibling objects `<x>_LOD0`, `<x>_LOD1`, … (same parent, same prefix ignoring case,
/// same info) become one object `<x>` whose levels are theirs, most detailed first.
fn group_sibling_lods(built: Vec<Built>) -> Vec<SceneObject> {
    type Key = (Option<usize>, String, u64, u64, u64);
    let key = |b: &Built| -> Option<Key> {
        let (parent, prefix, _, _) = b.sibling_lod.as_ref()?;
        let info = b.object.info?;
        Some((
            *parent,
            prefix.clone(),
            info.terrain as u64,
            info.material as u64,
            info.density.to_bits(),
        ))
    };
    let mut count: BTreeMap<Key, usize> = BTreeMap::new();
    for b in &built {
        if let Some(k) = key(b) {
            *count.entry(k).or_default() += 1;
        }
    }
    let mut out: Vec<SceneObject> = Vec::new();
    // Where each group's object sits in `out`, and its members' levels.
    let mut groups: BTreeMap<Key, (usize, Vec<(u32, Lod)>)> = BTreeMap::new();
    for b in built {
        let k = key(&b).filter(|k| count[k] > 1);
        let Some(k) = k else {
            out.push(b.object);
            continue;
        };
        let (_, _, level, prefix) = b.sibling_lod.clone().unwrap_or_default();
        let mut object = b.object;
        let mut lod = object.lods.swap_remove(0);
        lod.name.clone_from(&object.name);
        match groups.get_mut(&k) {
            Some((_, levels)) => levels.push((level, lod)),
            None => {
                object.name = prefix.trim_end_matches(['_', '-', ' ']).to_string();
                groups.insert(k, (out.len(), vec![(level, lod)]));
                out.push(object);
            }
        }
    }
    for (_, (at, mut levels)) in groups {
        levels.sort_by_key(|(level, _)| *level);
        out[at].lods = levels.into_iter().map(|(_, l)| l).collect();
    }
    out
}

/// Levels from parts in every level (`shared`) and per-level parts (`levels`, sorted
/// here by level, file order kept for equal levels). No levels: one level, `LOD0`.
fn assemble_levels(
    shared: Vec<ScenePart>,
    mut levels: Vec<(u32, String, Vec<ScenePart>)>,
) -> Vec<Lod> {
    if levels.is_empty() {
        return vec![Lod {
            name: "LOD0".to_string(),
            parts: shared,
        }];
    }
    levels.sort_by_key(|(level, _, _)| *level);
    let mut out: Vec<(u32, Lod)> = Vec::new();
    for (level, name, parts) in levels {
        match out.last_mut() {
            Some((l, lod)) if *l == level => {
                lod.name = format!("LOD{level}");
                lod.parts.extend(parts);
            }
            _ => out.push((level, Lod { name, parts })),
        }
    }
    out.into_iter()
        .map(|(_, mut lod)| {
            lod.parts.extend(shared.iter().cloned());
            lod
        })
        .collect()
}

/// The surfaces a mesh's triangles use, in first-use order, with their material names.
fn used_materials(mesh: &Mesh) -> Vec<(SurfaceId, &str)> {
    let mut out: Vec<(SurfaceId, &str)> = Vec::new();
    for &s in &mesh.surfaces {
        if out.iter().all(|(u, _)| *u != s) {
            let name = if s.is_interior() {
                "interior"
            } else {
                mesh.materials
                    .get(s.0 as usize)
                    .map_or("default", String::as_str)
            };
            out.push((s, name));
        }
    }
    out
}

/// The triangles of one surface, with only the vertices they use.
fn submesh(mesh: &Mesh, surface: SurfaceId) -> Mesh {
    let mut remap = vec![u32::MAX; mesh.positions.len()];
    let mut out = Mesh::default();
    let mut used: Vec<usize> = Vec::new();
    for (t, &s) in mesh.indices.iter().zip(&mesh.surfaces) {
        if s != surface {
            continue;
        }
        let tri = t.map(|v| {
            let v = v as usize;
            if remap[v] == u32::MAX {
                remap[v] = used.len() as u32;
                used.push(v);
            }
            remap[v]
        });
        out.indices.push(tri);
    }
    out.positions = used.iter().map(|&v| mesh.positions[v]).collect();
    out.normals = mesh
        .normals
        .as_ref()
        .map(|n| used.iter().map(|&v| n[v]).collect());
    out.uvs = mesh
        .uvs
        .as_ref()
        .map(|uv| used.iter().map(|&v| uv[v]).collect());
    if surface.is_interior() {
        out.surfaces = vec![SurfaceId::INTERIOR; out.indices.len()];
    } else {
        out.materials = mesh
            .materials
            .get(surface.0 as usize)
            .cloned()
            .into_iter()
            .collect();
        out.surfaces = vec![SurfaceId::exterior(0); out.indices.len()];
    }
    out
}

fn fnv1a(mut hash: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}
