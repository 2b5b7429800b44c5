//! glTF 2.0 reader (`.glb` and `.gltf`), one [`LoadedNode`] per node with a mesh.
//!
//! Only the `gltf` crate's JSON types (serde) are used: the GLB container, the scene
//! graph, buffers and accessors are read here with every index, offset, stride and count
//! checked, because the crate's validator and readers index unchecked and panic on some
//! invalid files (a POSITION pointing at a missing accessor, a GLB length below 12).
//! Images are never decoded.

use std::collections::HashMap;
use std::path::Path;

use glam::{DAffine3, DMat3, DMat4, DQuat, DVec3, Vec2, Vec3};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use gltf::json::Root;

use super::{IoError, LoadedNode, VertexAttributes};
use crate::mesh::{Mesh, SurfaceId};

fn err(message: impl Into<String>) -> IoError {
    IoError::Gltf(message.into())
}

/// Accessors without a buffer view are all zeros; a count above this is a lying file.
const MAX_ZERO_ACCESSOR: usize = 1 << 20;

/// Splits a GLB container into its JSON and optional BIN chunk; anything not starting
/// with the GLB magic is taken to be JSON.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), IoError> {
    if !bytes.starts_with(b"glTF") {
        return Ok((bytes, None));
    }
    let u32_at = |i: usize| {
        bytes
            .get(i..i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let short = || err(format!("GLB container truncated ({} bytes)", bytes.len()));
    let version = u32_at(4).ok_or_else(short)?;
    if version != 2 {
        return Err(err(format!(
            "GLB version {version}, only version 2 is supported"
        )));
    }
    let length = u32_at(8).ok_or_else(short)?;
    if length > bytes.len() || length < 20 {
        return Err(err(format!(
            "GLB header declares {length} bytes, the file has {}",
            bytes.len()
        )));
    }
    let data = &bytes[..length];
    let chunk = |at: usize| -> Option<(&[u8], &[u8])> {
        let len = u32_at(at)?;
        let kind = data.get(at + 4..at + 8)?;
        Some((kind, data.get(at + 8..(at + 8).checked_add(len)?)?))
    };
    let (kind, json) =
        chunk(12).ok_or_else(|| err("GLB JSON chunk runs past the end of the file"))?;
    if kind != b"JSON" {
        return Err(err("the first GLB chunk is not JSON"));
    }
    // The BIN chunk, when present, directly follows the JSON chunk.
    let bin = chunk(20 + json.len()).and_then(|(kind, bin)| (kind == b"BIN\0").then_some(bin));
    Ok((json, bin))
}

/// Required extensions that change how geometry is stored, which this reader does not
/// decode: without them the accessors hold no usable data (the glTF specification asks a
/// loader to refuse such a file).
const UNSUPPORTED_REQUIRED: &[&str] = &[
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
];

/// The glTF JSON, parsed, refusing files whose geometry needs an extension this reader
/// does not decode.
fn parse_root(json: &[u8]) -> Result<Root, IoError> {
    let root = Root::from_slice(json).map_err(|e| err(format!("invalid glTF JSON: {e}")))?;
    if let Some(x) = root
        .extensions_required
        .iter()
        .find(|x| UNSUPPORTED_REQUIRED.contains(&x.as_str()))
    {
        return Err(err(format!(
            "the file requires the extension {x} (compressed geometry), which is not \
             supported: decode it first (for example with glTF-Transform)"
        )));
    }
    Ok(root)
}

pub(super) fn read(bytes: &[u8], base: Option<&Path>) -> Result<Vec<LoadedNode>, IoError> {
    let (json, blob) = split_glb(bytes)?;
    let root = parse_root(json)?;
    let buffers = load_buffers(&root, base, blob)?;
    let reader = Accessors {
        root: &root,
        buffers: &buffers,
    };

    let roots = scene_roots(&root)?;

    let mut visited = vec![false; root.nodes.len()];
    let mut out = Vec::new();
    // Depth-first, pre-order, children in file order; `visited` guards against cycles and
    // nodes listed by several scenes, which an unvalidated hierarchy can contain.
    let mut stack: Vec<(usize, DMat4)> =
        roots.iter().rev().map(|&i| (i, DMat4::IDENTITY)).collect();
    while let Some((i, parent)) = stack.pop() {
        let node = root
            .nodes
            .get(i)
            .ok_or_else(|| err(format!("node {i} does not exist")))?;
        if std::mem::replace(&mut visited[i], true) {
            continue;
        }
        let world = parent * local_transform(node);
        for c in node.children.iter().flatten().rev() {
            stack.push((c.value(), world));
        }
        let Some(mesh_index) = node.mesh else {
            continue;
        };
        if hidden(world) {
            continue;
        }
        let gmesh = root.meshes.get(mesh_index.value()).ok_or_else(|| {
            err(format!(
                "node {i} uses mesh {} which does not exist",
                mesh_index.value()
            ))
        })?;
        let (mut mesh, attributes) = read_mesh(&reader, mesh_index.value(), gmesh)?;
        transform_mesh(&mut mesh, world);
        let name = node
            .name
            .as_ref()
            .or(gmesh.name.as_ref())
            .map_or_else(|| format!("node_{i}"), Clone::clone);
        let extras = node
            .extras
            .as_ref()
            .and_then(|raw| serde_json::from_str(raw.get()).ok());
        out.push(LoadedNode {
            name,
            mesh,
            extras,
            attributes,
        });
    }
    Ok(out)
}

/// One node of a glTF scene graph, with or without a mesh, as
/// [`read_gltf_hierarchy`](super::read_gltf_hierarchy) returns it.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct GltfNode {
    /// The node's index in the file's `nodes` array.
    pub index: usize,
    /// The node name, else its mesh's name, else `node_<index>` (as [`LoadedNode::name`]).
    pub name: String,
    /// The parent node's index; `None` for a scene root. A coarser level of detail
    /// ([`lod_of`](Self::lod_of)) has the parent of the node it stands in for.
    pub parent: Option<usize>,
    /// Child node indices, in file order (only children that are part of the hierarchy).
    pub children: Vec<usize>,
    /// Node frame → world: the product of the local transforms from the scene root.
    pub world: DAffine3,
    /// The node's extras, parsed.
    pub extras: Option<serde_json::Value>,
    /// The glTF mesh the node instances; several nodes may share one.
    pub mesh_index: Option<usize>,
    /// That mesh's triangles in world coordinates (`world` applied, validated); `None`
    /// without a mesh or when the mesh has no triangles.
    pub mesh: Option<Mesh>,
    /// Custom `SCALAR` float vertex attributes of `mesh` (as [`LoadedNode::attributes`]).
    pub attributes: VertexAttributes,
    /// `extensions.MSFT_lod.ids`: the nodes holding coarser levels of detail of this
    /// node, most detailed first (this node is the finest level).
    pub lods: Vec<usize>,
    /// Set on a node reached only as a coarser level of detail of another node (listed
    /// in that node's `MSFT_lod` and not placed in the scene): that node's index.
    pub lod_of: Option<usize>,
}

/// The scene graph of a glTF file: every node reachable from the scene roots or as an
/// `MSFT_lod` level, in depth-first pre-order (a node before its children, children in
/// file order, coarser levels of detail after the node's children).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct GltfHierarchy {
    /// The nodes, in pre-order.
    pub nodes: Vec<GltfNode>,
    /// The scene root node indices, in order.
    pub roots: Vec<usize>,
    /// The default scene's name (else the only scene's), when it has one.
    pub scene_name: Option<String>,
    /// A 64-bit FNV-1a hash of the JSON and every buffer: equal for equal content.
    pub content_hash: u64,
    position: HashMap<usize, usize>,
}

impl GltfHierarchy {
    /// The node with glTF index `index`, if it is part of the hierarchy.
    #[must_use]
    pub fn node(&self, index: usize) -> Option<&GltfNode> {
        self.position.get(&index).map(|&p| &self.nodes[p])
    }

    /// The position in [`nodes`](Self::nodes) of the node with glTF index `index`.
    #[must_use]
    pub fn position(&self, index: usize) -> Option<usize> {
        self.position.get(&index).copied()
    }

    /// Identifies glTF mesh `mesh_index` of this file: a hash of the content hash and
    /// the index, so nodes instancing one mesh get one key and equal files equal keys.
    #[must_use]
    pub fn mesh_key(&self, mesh_index: usize) -> u64 {
        fnv1a(
            fnv1a(FNV_OFFSET, &self.content_hash.to_le_bytes()),
            &(mesh_index as u64).to_le_bytes(),
        )
    }
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

fn fnv1a(mut hash: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// Just `nodes[i].extensions.MSFT_lod.ids`: the `gltf` crate drops extensions it does
/// not know unless its `extensions` feature is on, so they are read here.
#[derive(serde::Deserialize)]
struct LodDoc {
    #[serde(default)]
    nodes: Vec<LodNode>,
}

#[derive(serde::Deserialize)]
struct LodNode {
    #[serde(default)]
    extensions: Option<LodExtensions>,
}

#[derive(serde::Deserialize)]
struct LodExtensions {
    #[serde(rename = "MSFT_lod", default)]
    msft_lod: Option<MsftLod>,
}

#[derive(serde::Deserialize)]
struct MsftLod {
    #[serde(default)]
    ids: Vec<usize>,
}

/// `MSFT_lod` ids per node (empty when the file does not mention the extension).
fn msft_lods(json: &[u8], count: usize) -> Result<Vec<Vec<usize>>, IoError> {
    if !json.windows(8).any(|w| w == b"MSFT_lod") {
        return Ok(vec![Vec::new(); count]);
    }
    let doc: LodDoc = serde_json::from_slice(json)
        .map_err(|e| err(format!("invalid MSFT_lod extension: {e}")))?;
    let mut out: Vec<Vec<usize>> = doc
        .nodes
        .into_iter()
        .map(|n| {
            n.extensions
                .and_then(|e| e.msft_lod)
                .map_or_else(Vec::new, |l| l.ids)
        })
        .collect();
    out.resize(count, Vec::new());
    for (i, ids) in out.iter().enumerate() {
        if let Some(&bad) = ids.iter().find(|&&id| id >= count || id == i) {
            return Err(err(format!(
                "node {i}: MSFT_lod names node {bad}, which is not another node of the file"
            )));
        }
    }
    Ok(out)
}

pub(super) fn read_hierarchy(bytes: &[u8], base: Option<&Path>) -> Result<GltfHierarchy, IoError> {
    let (json, blob) = split_glb(bytes)?;
    let root = parse_root(json)?;
    let buffers = load_buffers(&root, base, blob)?;
    let lods = msft_lods(json, root.nodes.len())?;
    let reader = Accessors {
        root: &root,
        buffers: &buffers,
    };
    let roots = scene_roots(&root)?;
    let scene_name = match root.scene {
        Some(s) => root.scenes.get(s.value()).and_then(|s| s.name.clone()),
        None if root.scenes.len() == 1 => root.scenes[0].name.clone(),
        None => None,
    };
    let mut content_hash = fnv1a(FNV_OFFSET, json);
    for buffer in &buffers {
        content_hash = fnv1a(content_hash, buffer);
    }

    // Each mesh is read once, however many nodes instance it.
    let mut meshes: HashMap<usize, (Mesh, VertexAttributes)> = HashMap::new();
    let mut visited = vec![false; root.nodes.len()];
    let mut nodes: Vec<GltfNode> = Vec::new();
    let mut position = HashMap::new();
    // (node, parent, parent's world, lod_of); the same traversal as `read`, plus the
    // MSFT_lod levels, which take the place of their node under its parent.
    let mut stack: Vec<(usize, Option<usize>, DMat4, Option<usize>)> = roots
        .iter()
        .rev()
        .map(|&i| (i, None, DMat4::IDENTITY, None))
        .collect();
    while let Some((i, parent, parent_world, lod_of)) = stack.pop() {
        let node = root
            .nodes
            .get(i)
            .ok_or_else(|| err(format!("node {i} does not exist")))?;
        if std::mem::replace(&mut visited[i], true) {
            continue;
        }
        let world = parent_world * local_transform(node);
        for &l in lods[i].iter().rev() {
            stack.push((l, parent, parent_world, Some(i)));
        }
        for c in node.children.iter().flatten().rev() {
            stack.push((c.value(), Some(i), world, None));
        }
        let mut mesh = None;
        let mut attributes = VertexAttributes::new();
        let mut mesh_name = None;
        if let Some(mesh_index) = node.mesh {
            let m = mesh_index.value();
            let gmesh = root
                .meshes
                .get(m)
                .ok_or_else(|| err(format!("node {i} uses mesh {m} which does not exist")))?;
            mesh_name = gmesh.name.clone();
            let (source, attrs) = match meshes.entry(m) {
                std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(read_mesh(&reader, m, gmesh)?)
                }
            };
            if !source.indices.is_empty() && !hidden(world) {
                let mut placed = source.clone();
                transform_mesh(&mut placed, world);
                placed.validate()?;
                mesh = Some(placed);
                attributes = attrs.clone();
            }
        }
        let name = node
            .name
            .clone()
            .or(mesh_name)
            .unwrap_or_else(|| format!("node_{i}"));
        let extras = node
            .extras
            .as_ref()
            .and_then(|raw| serde_json::from_str(raw.get()).ok());
        position.insert(i, nodes.len());
        nodes.push(GltfNode {
            index: i,
            name,
            parent,
            children: Vec::new(),
            world: DAffine3::from_mat4(world),
            extras,
            mesh_index: node.mesh.map(|m| m.value()),
            mesh,
            attributes,
            lods: lods[i].clone(),
            lod_of,
        });
    }
    // Children lists: only nodes actually placed under this parent (a node listed by two
    // parents belongs to the first one reached).
    for p in 0..nodes.len() {
        if nodes[p].lod_of.is_some() {
            continue;
        }
        if let Some(parent) = nodes[p].parent {
            let index = nodes[p].index;
            if let Some(&q) = position.get(&parent) {
                nodes[q].children.push(index);
            }
        }
    }
    Ok(GltfHierarchy {
        nodes,
        roots,
        scene_name,
        content_hash,
        position,
    })
}

/// Roots: the default scene, else every scene, else every node that is nobody's child.
fn scene_roots(root: &Root) -> Result<Vec<usize>, IoError> {
    Ok(match root.scene {
        Some(scene) => {
            let scene = root
                .scenes
                .get(scene.value())
                .ok_or_else(|| err("the default scene does not exist"))?;
            scene.nodes.iter().map(|n| n.value()).collect()
        }
        None if !root.scenes.is_empty() => root
            .scenes
            .iter()
            .flat_map(|s| s.nodes.iter().map(|n| n.value()))
            .collect(),
        None => {
            let mut is_child = vec![false; root.nodes.len()];
            for c in root.nodes.iter().flat_map(|n| n.children.iter().flatten()) {
                if let Some(flag) = is_child.get_mut(c.value()) {
                    *flag = true;
                }
            }
            (0..is_child.len()).filter(|&i| !is_child[i]).collect()
        }
    })
}

fn local_transform(node: &gltf::json::Node) -> DMat4 {
    if let Some(m) = node.matrix {
        return DMat4::from_cols_array(&m.map(f64::from));
    }
    let t = node
        .translation
        .map_or(DVec3::ZERO, |t| DVec3::from_array(t.map(f64::from)));
    let s = node
        .scale
        .map_or(DVec3::ONE, |s| DVec3::from_array(s.map(f64::from)));
    let r = node
        .rotation
        .map_or(DQuat::IDENTITY, |r| DQuat::from_array(r.0.map(f64::from)));
    // Rotations stored in f32 are slightly off unit length; a zero or non-finite one is
    // invalid and treated as none.
    let r = if r.is_finite() && r.length_squared() > 0.0 {
        r.normalize()
    } else {
        DQuat::IDENTITY
    };
    DMat4::from_scale_rotation_translation(s, r, t)
}

/// Applies a node's world transform: positions in `f64`, normals by the inverse
/// transpose, and a mirroring transform flips the winding so triangles stay outward.
/// True for a node scaled to nothing (a glTF way to hide it: Shardfall's animated output
/// leaves expired pieces at scale 0). Its mesh is not read: it would be all degenerate.
fn hidden(world: DMat4) -> bool {
    let d = world.determinant();
    // Non-finite transforms are not hidden: they reach validation and its typed error.
    d.is_finite() && d.abs() <= 1e-300
}

fn transform_mesh(mesh: &mut Mesh, world: DMat4) {
    let linear = DMat3::from_mat4(world);
    let det = linear.determinant();
    if world != DMat4::IDENTITY {
        for p in &mut mesh.positions {
            *p = world.transform_point3(*p);
        }
    }
    if let Some(normals) = &mut mesh.normals {
        let normal_matrix = if det != 0.0 {
            linear.inverse().transpose()
        } else {
            linear
        };
        // Renormalised even without a transform: some files store non-unit normals.
        for n in normals {
            *n = (normal_matrix * n.as_dvec3()).normalize_or_zero().as_vec3();
        }
    }
    if det < 0.0 {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
    }
}

/// The accessors of POSITION, NORMAL, TEXCOORD_0 and the custom attributes.
type VertexKey = (usize, Option<usize>, Option<usize>, Vec<(String, usize)>);

/// Reads every triangle primitive of mesh `m` into one mesh in the mesh's own frame, with
/// its custom `SCALAR` float attributes (names starting with `_`).
fn read_mesh(
    reader: &Accessors,
    m: usize,
    gmesh: &gltf::json::Mesh,
) -> Result<(Mesh, VertexAttributes), IoError> {
    let mut mesh = Mesh::default();
    let mut custom = VertexAttributes::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut uvs: Vec<Vec2> = Vec::new();
    let (mut any_normal, mut any_uv) = (false, false);
    // Primitives that share their vertex accessors (one per material is common) share
    // the vertices too, so the mesh stays indexed as in the file.
    let mut vertex_base: HashMap<VertexKey, (u32, usize)> = HashMap::new();
    for (p, prim) in gmesh.primitives.iter().enumerate() {
        let what = |s: &str| err(format!("mesh {m} primitive {p}: {s}"));
        let Checked::Valid(mode @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) =
            prim.mode
        else {
            continue;
        };
        let attribute = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let Some(pos) = attribute(Semantic::Positions) else {
            continue;
        };
        let (nrm, uv) = (
            attribute(Semantic::Normals),
            attribute(Semantic::TexCoords(0)),
        );
        let mut extra: Vec<(String, usize)> = prim
            .attributes
            .iter()
            .filter_map(|(s, a)| match s {
                Checked::Valid(Semantic::Extras(name)) => Some((format!("_{name}"), a.value())),
                _ => None,
            })
            .collect();
        extra.sort();
        let key = (pos, nrm, uv, extra.clone());
        let (base, count) = match vertex_base.get(&key) {
            Some(&v) => v,
            None => {
                let positions = reader.read(pos, &[Type::Vec3])?;
                let count = positions.len() / 3;
                if mesh.positions.len() + count > u32::MAX as usize {
                    return Err(what("more than 2^32 vertices in one mesh"));
                }
                let base = mesh.positions.len() as u32;
                mesh.positions.extend(
                    positions
                        .chunks_exact(3)
                        .map(|c| DVec3::new(c[0], c[1], c[2])),
                );
                let read_attr =
                    |index: Option<usize>, ty: Type, name: &str| -> Result<Vec<f64>, IoError> {
                        let dims = ty.multiplicity();
                        let Some(index) = index else {
                            return Ok(vec![0.0; count * dims]);
                        };
                        let values = reader.read(index, &[ty])?;
                        if values.len() != count * dims {
                            let found = values.len() / dims;
                            return Err(what(&format!(
                                "{name} has {found} entries, POSITION has {count}"
                            )));
                        }
                        Ok(values)
                    };
                let n = read_attr(nrm, Type::Vec3, "NORMAL")?;
                let t = read_attr(uv, Type::Vec2, "TEXCOORD_0")?;
                normals.extend(
                    n.chunks_exact(3)
                        .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)),
                );
                uvs.extend(
                    t.chunks_exact(2)
                        .map(|c| Vec2::new(c[0] as f32, c[1] as f32)),
                );
                any_normal |= nrm.is_some();
                any_uv |= uv.is_some();
                // Custom scalar float attributes; other types are not ours and are skipped.
                let before = base as usize;
                for (name, index) in &extra {
                    let is_float_scalar = reader.root.accessors.get(*index).is_some_and(|a| {
                        matches!(a.type_, Checked::Valid(Type::Scalar))
                            && matches!(a.component_type, Checked::Valid(c) if c.0 == ComponentType::F32)
                    });
                    if !is_float_scalar {
                        continue;
                    }
                    let values = read_attr(Some(*index), Type::Scalar, name)?;
                    let slot = custom.entry(name.clone()).or_default();
                    slot.resize(before, 0.0);
                    slot.extend(values.iter().map(|&v| v as f32));
                }
                for slot in custom.values_mut() {
                    slot.resize(before + count, 0.0);
                }
                vertex_base.insert(key, (base, count));
                (base, count)
            }
        };
        let order: Vec<u32> = match prim.indices {
            Some(acc) => {
                let values = reader.read(acc.value(), &[Type::Scalar])?;
                let mut order = Vec::with_capacity(values.len());
                for v in values {
                    if !(v >= 0.0 && v < count as f64 && v.fract() == 0.0) {
                        return Err(what(&format!(
                            "index {v} out of range for {count} vertices"
                        )));
                    }
                    order.push(v as u32);
                }
                order
            }
            None => (0..count as u32).collect(),
        };
        let first = mesh.indices.len();
        let n = order.len();
        match mode {
            Mode::TriangleStrip => {
                for i in 0..n.saturating_sub(2) {
                    // Every other strip triangle is reversed so all keep the same winding.
                    let (a, b) = if i % 2 == 0 {
                        (order[i], order[i + 1])
                    } else {
                        (order[i + 1], order[i])
                    };
                    mesh.indices.push([a, b, order[i + 2]]);
                }
            }
            Mode::TriangleFan => {
                for i in 1..n.saturating_sub(1) {
                    mesh.indices.push([order[0], order[i], order[i + 1]]);
                }
            }
            _ => mesh
                .indices
                .extend(order.chunks_exact(3).map(|c| [c[0], c[1], c[2]])),
        }
        for t in &mut mesh.indices[first..] {
            *t = t.map(|i| i + base);
        }
        let name = match prim.material {
            None => "default".to_string(),
            Some(i) => {
                let material = reader
                    .root
                    .materials
                    .get(i.value())
                    .ok_or_else(|| what("material does not exist"))?;
                material
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("material_{}", i.value()))
            }
        };
        let surface = surface_named(&mut mesh.materials, &name);
        mesh.surfaces.resize(mesh.indices.len(), surface);
    }
    if any_normal {
        mesh.normals = Some(normals);
    }
    if any_uv {
        mesh.uvs = Some(uvs);
    }
    Ok((mesh, custom))
}

/// The surface for a material name. `interior` is what [`glb_bytes`](super::glb_bytes)
/// writes for caps, so it reads back as [`SurfaceId::INTERIOR`].
fn surface_named(materials: &mut Vec<String>, name: &str) -> SurfaceId {
    if name == "interior" {
        return SurfaceId::INTERIOR;
    }
    let i = materials.iter().position(|m| m == name).unwrap_or_else(|| {
        materials.push(name.to_string());
        materials.len() - 1
    });
    SurfaceId::exterior(i as u32)
}

fn load_buffers(
    root: &Root,
    base: Option<&Path>,
    blob: Option<&[u8]>,
) -> Result<Vec<Vec<u8>>, IoError> {
    let mut blob = blob;
    let mut out = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        let data = match buffer.uri.as_deref() {
            None => blob
                .take()
                .ok_or_else(|| err(format!("buffer {i} refers to a missing GLB BIN chunk")))?
                .to_vec(),
            Some(uri) if uri.starts_with("data:") => {
                let (_, payload) = uri.split_once(";base64,").ok_or_else(|| {
                    err(format!("buffer {i}: only base64 data URIs are supported"))
                })?;
                base64_decode(payload)
                    .ok_or_else(|| err(format!("buffer {i}: invalid base64 data")))?
            }
            Some(uri) => {
                let base = base.ok_or_else(|| {
                    err(format!("buffer {i} is the external file {uri:?}; load the .gltf from a path to resolve it"))
                })?;
                if uri.contains(':') {
                    return Err(err(format!(
                        "buffer {i}: unsupported URI scheme in {uri:?}"
                    )));
                }
                let rel = percent_decode(uri)
                    .ok_or_else(|| err(format!("buffer {i}: invalid URI {uri:?}")))?;
                let path = base.join(rel);
                std::fs::read(&path).map_err(|source| IoError::Io { path, source })?
            }
        };
        let declared = buffer.byte_length.0;
        if (data.len() as u64) < declared {
            return Err(err(format!(
                "buffer {i} declares {declared} bytes but holds {}",
                data.len()
            )));
        }
        out.push(data);
    }
    Ok(out)
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Standard base64 (RFC 4648, `=` padding optional). `None` on any invalid character.
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in s.trim_end_matches('=').bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// Reads accessors from the JSON and the loaded buffers, with every range checked.
struct Accessors<'a> {
    root: &'a Root,
    buffers: &'a [Vec<u8>],
}

fn component_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

fn component(c: ComponentType, b: &[u8], normalized: bool) -> f64 {
    let v = match c {
        ComponentType::I8 => f64::from(b[0] as i8),
        ComponentType::U8 => f64::from(b[0]),
        ComponentType::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        ComponentType::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
        ComponentType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        ComponentType::F32 => return f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    };
    if !normalized {
        return v;
    }
    // The glTF normalisation rules (KHR_mesh_quantization uses them for positions).
    match c {
        ComponentType::I8 => (v / 127.0).max(-1.0),
        ComponentType::U8 => v / 255.0,
        ComponentType::I16 => (v / 32767.0).max(-1.0),
        ComponentType::U16 => v / 65535.0,
        _ => v,
    }
}

impl Accessors<'_> {
    /// The bytes of buffer view `view`, checked against its buffer.
    fn view(&self, view: usize) -> Result<(&[u8], Option<usize>), IoError> {
        let v = self
            .root
            .buffer_views
            .get(view)
            .ok_or_else(|| err(format!("buffer view {view} does not exist")))?;
        let buffer = self
            .buffers
            .get(v.buffer.value())
            .ok_or_else(|| err(format!("buffer view {view}: no buffer")))?;
        let start = v.byte_offset.map_or(0, |o| o.0);
        let end = start.checked_add(v.byte_length.0);
        let bytes = end
            .and_then(|end| buffer.get(usize::try_from(start).ok()?..usize::try_from(end).ok()?))
            .ok_or_else(|| {
                err(format!(
                    "buffer view {view} runs past the end of its buffer"
                ))
            })?;
        Ok((bytes, v.byte_stride.map(|s| s.0)))
    }

    /// All components of accessor `index` as `f64`, `count × components` long.
    fn read(&self, index: usize, allowed: &[Type]) -> Result<Vec<f64>, IoError> {
        let acc = self
            .root
            .accessors
            .get(index)
            .ok_or_else(|| err(format!("accessor {index} does not exist")))?;
        let what = |s: &str| err(format!("accessor {index}: {s}"));
        let (Checked::Valid(ty), Checked::Valid(gc)) = (acc.type_, acc.component_type) else {
            return Err(what("invalid type or component type"));
        };
        if !allowed.contains(&ty) {
            return Err(what(&format!("has type {ty:?}, expected {allowed:?}")));
        }
        let c = gc.0;
        let dims = ty.multiplicity();
        let csize = component_size(c);
        let elem = dims * csize;
        let count = usize::try_from(acc.count.0).map_err(|_| what("count too large"))?;
        let total = count
            .checked_mul(dims)
            .ok_or_else(|| what("count too large"))?;
        let mut out = match acc.buffer_view {
            None => {
                if count > MAX_ZERO_ACCESSOR {
                    return Err(what(&format!("{count} elements without a buffer view")));
                }
                vec![0.0; total]
            }
            Some(view) => {
                let (bytes, stride) = self.view(view.value())?;
                let stride = stride.unwrap_or(elem);
                if stride < elem {
                    return Err(what(&format!(
                        "byte stride {stride} is shorter than one element ({elem} bytes)"
                    )));
                }
                let offset = acc.byte_offset.map_or(0, |o| o.0 as usize);
                let needed = match count {
                    0 => Some(0),
                    n => (n - 1)
                        .checked_mul(stride)
                        .and_then(|s| s.checked_add(offset)?.checked_add(elem)),
                };
                if needed.is_none_or(|n| n > bytes.len()) {
                    return Err(what("runs past the end of its buffer view"));
                }
                let mut out = Vec::with_capacity(total);
                for i in 0..count {
                    let at = offset + i * stride;
                    for k in 0..dims {
                        out.push(component(c, &bytes[at + k * csize..], acc.normalized));
                    }
                }
                out
            }
        };
        if let Some(sparse) = &acc.sparse {
            let n = usize::try_from(sparse.count.0).map_err(|_| what("sparse count too large"))?;
            let Checked::Valid(ic) = sparse.indices.component_type else {
                return Err(what("invalid sparse index type"));
            };
            let (ibytes, _) = self.view(sparse.indices.buffer_view.value())?;
            let (vbytes, _) = self.view(sparse.values.buffer_view.value())?;
            let (ioff, voff) = (
                sparse.indices.byte_offset.0 as usize,
                sparse.values.byte_offset.0 as usize,
            );
            let isize = component_size(ic.0);
            let fits = |bytes: &[u8], off: usize, size: usize| {
                n.checked_mul(size)
                    .and_then(|s| s.checked_add(off))
                    .is_some_and(|end| end <= bytes.len())
            };
            if !fits(ibytes, ioff, isize) || !fits(vbytes, voff, elem) {
                return Err(what("sparse data runs past the end of its buffer view"));
            }
            for s in 0..n {
                let target = component(ic.0, &ibytes[ioff + s * isize..], false) as usize;
                if target >= count {
                    return Err(what(&format!(
                        "sparse index {target} out of range for {count} elements"
                    )));
                }
                for k in 0..dims {
                    out[target * dims + k] =
                        component(c, &vbytes[voff + s * elem + k * csize..], acc.normalized);
                }
            }
        }
        Ok(out)
    }
}

impl GltfHierarchy {
    /// A hierarchy of root nodes without children, one per node a flat format reader
    /// returned (meshes already in world coordinates; mesh index = position).
    pub(crate) fn flat(loaded: Vec<LoadedNode>, bytes: &[u8]) -> GltfHierarchy {
        let nodes: Vec<GltfNode> = loaded
            .into_iter()
            .enumerate()
            .map(|(i, n)| GltfNode {
                index: i,
                name: n.name,
                parent: None,
                children: Vec::new(),
                world: DAffine3::IDENTITY,
                extras: n.extras,
                mesh_index: Some(i),
                mesh: Some(n.mesh),
                attributes: n.attributes,
                lods: Vec::new(),
                lod_of: None,
            })
            .collect();
        GltfHierarchy {
            roots: (0..nodes.len()).collect(),
            position: (0..nodes.len()).map(|i| (i, i)).collect(),
            nodes,
            scene_name: None,
            content_hash: fnv1a(FNV_OFFSET, bytes),
        }
    }
}
