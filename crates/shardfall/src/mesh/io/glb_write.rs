//! Binary glTF 2.0 writer for fragments and scenes.
//!
//! Each node is placed at the centre of its bounds and its vertices are stored as `f32`
//! relative to that centre, so a fragment 30 km from the origin keeps millimetre detail.
//! One primitive per [`SurfaceId`] (ascending, caps last), materials shared by name across
//! the file. The output depends only on the input: no hash-map order reaches the bytes.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DVec3, Vec3};
use serde_json::{json, Value};

use super::{IoError, VertexAttributes};
use crate::mesh::{Mesh, MeshError, SurfaceId};

/// One node to write: a named mesh in world coordinates with optional extras.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputNode {
    /// The node name.
    pub name: String,
    /// The geometry, in world coordinates.
    pub mesh: Mesh,
    /// Written verbatim as the node's `extras`; `Value::Null` writes none.
    pub extras: Value,
    /// Custom `SCALAR` float vertex attributes, one value per vertex; names must start
    /// with `_`. Empty writes none.
    pub attributes: VertexAttributes,
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// Base colours: a light stone for exterior surfaces, a darker grey for fracture caps so
/// the cuts read clearly in any viewer.
const EXTERIOR_COLOR: [f64; 4] = [0.8, 0.78, 0.74, 1.0];
const INTERIOR_COLOR: [f64; 4] = [0.32, 0.31, 0.3, 1.0];

/// Collects the BIN chunk, buffer views and accessors.
#[derive(Default)]
pub(super) struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends a 4-byte aligned buffer view and one accessor over it; returns the accessor.
    fn push(&mut self, data: &[u8], target: u32, accessor: Value) -> usize {
        self.push_view(data, Some(target), accessor)
    }

    /// As [`Builder::push`]; `target: None` leaves the view's `target` out, as glTF wants
    /// for data that is not vertex or index data (animation keys).
    pub(super) fn push_view(
        &mut self,
        data: &[u8],
        target: Option<u32>,
        mut accessor: Value,
    ) -> usize {
        while self.bin.len() & 3 != 0 {
            self.bin.push(0);
        }
        let mut view = json!({
            "buffer": 0,
            "byteOffset": self.bin.len(),
            "byteLength": data.len(),
        });
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.bin.extend_from_slice(data);
        accessor["bufferView"] = json!(self.views.len());
        self.views.push(view);
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn vec_f32<const N: usize>(&mut self, values: &[[f32; N]], with_bounds: bool) -> usize {
        let bytes: Vec<u8> = values
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let ty = match N {
            2 => "VEC2",
            3 => "VEC3",
            _ => "VEC4",
        };
        let mut accessor = json!({ "componentType": FLOAT, "count": values.len(), "type": ty });
        if with_bounds {
            let mut lo = [f32::INFINITY; N];
            let mut hi = [f32::NEG_INFINITY; N];
            for v in values {
                for k in 0..N {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
            accessor["min"] = json!(lo.map(f64::from).to_vec());
            accessor["max"] = json!(hi.map(f64::from).to_vec());
        }
        self.push(&bytes, ARRAY_BUFFER, accessor)
    }
}

/// Name of the material a surface is written with.
fn material_name(mesh: &Mesh, surface: SurfaceId) -> String {
    if surface.is_interior() {
        return "interior".to_string();
    }
    match mesh.materials.get(surface.0 as usize) {
        Some(name) => name.clone(),
        None if surface.0 == 0 => "exterior".to_string(),
        None => format!("exterior_{}", surface.0),
    }
}

/// The whole file as GLB bytes.
///
/// # Errors
/// [`IoError::Mesh`] when a node's mesh fails [`Mesh::validate`] (empty meshes are allowed
/// and written as nodes without geometry), [`IoError::Gltf`] when the output would exceed
/// the 4 GiB a GLB can address.
pub fn glb_bytes(nodes: &[OutputNode]) -> Result<Vec<u8>, IoError> {
    Document::build(nodes)?.into_glb()
}

/// A glTF document before it is framed: the JSON root without its buffer arrays, and the
/// binary data collected so far. Lets the animation writer add accessors to the same BIN
/// chunk before [`Document::into_glb`] closes it.
pub(super) struct Document {
    pub(super) root: Value,
    pub(super) builder: Builder,
    /// Per input node, the point its vertices are stored relative to (the `f32` bounds
    /// centre, which is also the node's `translation`); zero for nodes without geometry.
    pub(super) centres: Vec<DVec3>,
}

impl Document {
    /// Nodes, meshes and materials of `nodes`, as [`glb_bytes`] writes them.
    pub(super) fn build(nodes: &[OutputNode]) -> Result<Document, IoError> {
        let mut builder = Builder::default();
        let mut centres = Vec::with_capacity(nodes.len());
        let mut materials: Vec<String> = Vec::new();
        let mut json_nodes = Vec::with_capacity(nodes.len());
        let mut meshes = Vec::new();
        for node in nodes {
            let mesh = &node.mesh;
            let mut json_node = json!({ "name": node.name });
            if !node.extras.is_null() {
                json_node["extras"] = node.extras.clone();
            }
            match mesh.validate() {
                Ok(_) | Err(MeshError::NoTrianglesLeft) => {}
                Err(MeshError::Empty) => {
                    json_nodes.push(json_node);
                    centres.push(DVec3::ZERO);
                    continue;
                }
                Err(e) => return Err(e.into()),
            }
            let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
            // The stored translation is f32; positions are relative to exactly that value.
            let centre = ((lo + hi) * 0.5).as_vec3();
            let origin = centre.as_dvec3();
            centres.push(origin);
            let rel: Vec<[f32; 3]> = mesh
                .positions
                .iter()
                .map(|p| (*p - origin).as_vec3().to_array())
                .collect();
            let mut attributes = json!({ "POSITION": builder.vec_f32(&rel, true) });
            if let Some(normals) = &mesh.normals {
                let n: Vec<[f32; 3]> = normals.iter().map(|v| v.to_array()).collect();
                attributes["NORMAL"] = json!(builder.vec_f32(&n, false));
            }
            if let Some(uvs) = &mesh.uvs {
                let t: Vec<[f32; 2]> = uvs.iter().map(|v| v.to_array()).collect();
                attributes["TEXCOORD_0"] = json!(builder.vec_f32(&t, false));
            }
            for (name, values) in &node.attributes {
                if !name.starts_with('_') || name.len() < 2 {
                    return Err(IoError::Gltf(format!(
                        "node {:?}: custom attribute {name:?} must start with '_'",
                        node.name
                    )));
                }
                if values.len() != mesh.positions.len() {
                    return Err(IoError::Gltf(format!(
                        "node {:?}: attribute {name} has {} values for {} vertices",
                        node.name,
                        values.len(),
                        mesh.positions.len()
                    )));
                }
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    return Err(IoError::Gltf(format!(
                        "node {:?}: attribute {name} is not finite at vertex {i}",
                        node.name
                    )));
                }
                let bytes: Vec<u8> = values.iter().flat_map(|f| f.to_le_bytes()).collect();
                let accessor =
                    json!({ "componentType": FLOAT, "count": values.len(), "type": "SCALAR" });
                attributes[name.as_str()] = json!(builder.push(&bytes, ARRAY_BUFFER, accessor));
            }
            let mut by_surface: BTreeMap<SurfaceId, Vec<u8>> = BTreeMap::new();
            for (tri, surface) in mesh.indices.iter().zip(&mesh.surfaces) {
                by_surface
                    .entry(*surface)
                    .or_default()
                    .extend(tri.iter().flat_map(|i| i.to_le_bytes()));
            }
            let mut primitives = Vec::with_capacity(by_surface.len());
            for (surface, bytes) in &by_surface {
                let name = material_name(mesh, *surface);
                let material = materials
                    .iter()
                    .position(|m| *m == name)
                    .unwrap_or_else(|| {
                        materials.push(name);
                        materials.len() - 1
                    });
                let count = bytes.len() / 4;
                let accessor =
                    json!({ "componentType": UNSIGNED_INT, "count": count, "type": "SCALAR" });
                let indices = builder.push(bytes, ELEMENT_ARRAY_BUFFER, accessor);
                primitives.push(json!({
                    "attributes": attributes.clone(),
                    "indices": indices,
                    "material": material,
                    "mode": 4,
                }));
            }
            json_node["mesh"] = json!(meshes.len());
            json_node["translation"] = json!(Vec3::to_array(&centre).map(f64::from));
            meshes.push(json!({ "name": node.name, "primitives": primitives }));
            json_nodes.push(json_node);
        }

        let materials: Vec<Value> = materials
            .iter()
            .map(|name| {
                let color = if name == "interior" {
                    INTERIOR_COLOR
                } else {
                    EXTERIOR_COLOR
                };
                json!({
                    "name": name,
                    "pbrMetallicRoughness": {
                        "baseColorFactor": color,
                        "metallicFactor": 0.0,
                        "roughnessFactor": 0.9,
                    },
                    "doubleSided": false,
                })
            })
            .collect();
        let mut root = json!({
            "asset": { "version": "2.0", "generator": "shardfall" },
            "scene": 0,
            "scenes": [{ "nodes": (0..json_nodes.len()).collect::<Vec<_>>() }],
            "nodes": json_nodes,
        });
        if !meshes.is_empty() {
            root["meshes"] = json!(meshes);
            root["materials"] = json!(materials);
        }
        Ok(Document {
            root,
            builder,
            centres,
        })
    }

    /// Adds the buffer arrays (when there is binary data) and frames the GLB.
    pub(super) fn into_glb(self) -> Result<Vec<u8>, IoError> {
        let Document {
            mut root, builder, ..
        } = self;
        let with_bin = !builder.views.is_empty();
        if with_bin {
            root["accessors"] = json!(builder.accessors);
            root["bufferViews"] = json!(builder.views);
            root["buffers"] = json!([{ "byteLength": builder.bin.len() }]);
        }
        let json_bytes = serde_json::to_vec(&root)
            .map_err(|e| IoError::Gltf(format!("cannot encode JSON: {e}")))?;
        assemble(json_bytes, builder.bin, with_bin)
    }
}

/// Frames the JSON and BIN chunks into a GLB container.
fn assemble(mut json: Vec<u8>, mut bin: Vec<u8>, with_bin: bool) -> Result<Vec<u8>, IoError> {
    // JSON pads with spaces, BIN with zeros (glTF 2.0 §4.4.3).
    while json.len() & 3 != 0 {
        json.push(b' ');
    }
    while bin.len() & 3 != 0 {
        bin.push(0);
    }
    let bin_chunk = if with_bin { 8 + bin.len() } else { 0 };
    let total = u32::try_from(12 + 8 + json.len() + bin_chunk)
        .map_err(|_| IoError::Gltf("output exceeds the 4 GiB a GLB file can hold".into()))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if with_bin {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    Ok(out)
}

/// Writes [`glb_bytes`] to `path`.
///
/// # Errors
/// As [`glb_bytes`], and [`IoError::Io`] when the file cannot be written.
pub fn write_glb(path: &Path, nodes: &[OutputNode]) -> Result<(), IoError> {
    let bytes = glb_bytes(nodes)?;
    std::fs::write(path, bytes).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })
}
