//! Reading glTF 2.0 (`.glb`, `.gltf`), OBJ, PLY, STL and CityJSON (`.city.json`) into
//! [`Mesh`]es, and writing fragments back out as `.glb`.
//!
//! Every loader returns one [`LoadedNode`] per object in the file (a glTF node, an OBJ
//! `o`, a CityJSON city object), its mesh in world coordinates and in `f64`, validated
//! with [`Mesh::validate`].
//! Malformed input is an [`IoError`], never a panic: counts in headers are checked
//! against the bytes actually present before anything is allocated.
//!
//! ```
//! use shardfall::mesh::io::{glb_bytes, load_bytes, Format, OutputNode};
//! use shardfall::mesh::primitives::cuboid;
//!
//! let node = OutputNode {
//!     name: "crate".into(),
//!     mesh: cuboid(glam::DVec3::splat(0.5)),
//!     extras: serde_json::Value::Null,
//!     attributes: Default::default(),
//! };
//! let bytes = glb_bytes(&[node]).unwrap();
//! let back = load_bytes(&bytes, Format::Glb, "crate").unwrap();
//! assert_eq!(back[0].mesh.triangle_count(), 12);
//! ```

mod animation;
mod cityjson;
mod glb_write;
mod gltf_read;
mod obj;
mod ply;
mod stl;
mod text;

pub use animation::{glb_bytes_animated, write_glb_animated, Animation, NodeTrack};
pub use cityjson::CityJsonStats;
pub use glb_write::{glb_bytes, write_glb, OutputNode};
pub use gltf_read::{GltfHierarchy, GltfNode};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Custom per-vertex float attributes of a glTF mesh, by name: glTF's application-specific
/// semantics, which must start with `_` (e.g. `_SHARDFALL_DISPLACEMENT`), one `SCALAR`
/// value per vertex. Read from and written to `.glb`; other formats have none. An empty map
/// writes nothing, so files without them are byte for byte what they were before.
pub type VertexAttributes = BTreeMap<String, Vec<f32>>;

use super::{Mesh, MeshError};

/// A file format this module reads (all) or writes (`Glb`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// Binary glTF 2.0.
    Glb,
    /// JSON glTF 2.0, with embedded (`data:`) or external buffers.
    Gltf,
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY (ASCII or binary, either byte order).
    Ply,
    /// STL (ASCII or binary).
    Stl,
    /// CityJSON 1.0 to 2.0 (`.city.json`, `.cityjson`): one node per city object, in
    /// metres, Y-up, relative to a whole-metre origin stored in the node's extras.
    CityJson,
}

impl Format {
    /// The format named by the file extension (case-insensitive), if it is one of ours.
    /// Names ending in `.city.json` or `.cityjson` are CityJSON; any other `.json` is not
    /// a mesh format (it is a fracture pattern file).
    #[must_use]
    pub fn from_path(path: &Path) -> Option<Format> {
        let file_name = path.file_name()?.to_str()?.to_ascii_lowercase();
        if file_name.ends_with(".city.json") || file_name.ends_with(".cityjson") {
            return Some(Format::CityJson);
        }
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "glb" => Format::Glb,
            "gltf" => Format::Gltf,
            "obj" => Format::Obj,
            "ply" => Format::Ply,
            "stl" => Format::Stl,
            _ => return None,
        })
    }

    /// Short lower-case name used in error messages.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Format::Glb => "glb",
            Format::Gltf => "gltf",
            Format::Obj => "obj",
            Format::Ply => "ply",
            Format::Stl => "stl",
            Format::CityJson => "cityjson",
        }
    }
}

/// Why a file could not be read or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system refused to read or write `path` (missing file, permissions).
    #[error("cannot access {}: {source}", path.display())]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The extension of `path` is not one of `.glb`, `.gltf`, `.obj`, `.ply`, `.stl`,
    /// `.city.json`, `.cityjson`. Rename the file or call [`load_bytes`] with an explicit
    /// [`Format`].
    #[error("unknown mesh format for {} (expected .glb, .gltf, .obj, .ply, .stl, .city.json or .cityjson)", path.display())]
    UnknownFormat {
        /// The file involved.
        path: PathBuf,
    },
    /// The file is not valid in its format (truncated, malformed numbers, lying counts).
    /// `line` is the 1-based line for text formats; the message names what was expected.
    #[error("{format} parse error{}: {message}", line.map(|l| format!(" at line {l}")).unwrap_or_default())]
    Parse {
        /// The format being parsed (`"obj"`, `"ply"`, `"stl"`, `"gltf"`).
        format: &'static str,
        /// 1-based line number, for text formats.
        line: Option<usize>,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The glTF document itself is invalid (reported by the `gltf` crate or by the
    /// accessor reader: bad JSON, dangling references, out-of-bounds accessors).
    #[error("invalid glTF: {0}")]
    Gltf(String),
    /// A mesh was read but its buffers are unusable (NaN positions, bad indices).
    #[error("invalid mesh: {0}")]
    Mesh(#[from] MeshError),
    /// CityJSON: the bytes are not JSON at all (`message` is the JSON parser's, with the
    /// line and column).
    #[error("CityJSON: not JSON: {message}")]
    NotJson {
        /// What the JSON parser reported.
        message: String,
    },
    /// CityJSON: valid JSON, but not a CityJSON object: not a JSON object, or its `type`
    /// is missing or is not `"CityJSON"` (`found` is the `type` given, if any; a
    /// `"CityJSONFeature"` line of a `.city.jsonl` stream is not read).
    #[error("CityJSON: not a CityJSON document (type is {}, expected \"CityJSON\")", found.as_deref().map_or_else(|| "missing".to_string(), |t| format!("{t:?}")))]
    NotCityJson {
        /// The document's `type`, when it has a string one.
        found: Option<String>,
    },
    /// CityJSON: a geometry refers to a vertex that does not exist (`vertices`, or
    /// `vertices-templates` for a template).
    #[error("CityJSON: vertex index {index} in {object} is out of range ({count} vertices)")]
    VertexIndexOutOfRange {
        /// The city object (`"<type>/<id>"`) or template (`"template <i>"`) involved.
        object: String,
        /// The index found.
        index: u64,
        /// Number of vertices it indexes into.
        count: usize,
    },
    /// CityJSON: a geometry's `boundaries` do not have the nesting its `type` requires
    /// (arrays where indices belong or the reverse) or hold something other than
    /// non-negative integers.
    #[error("CityJSON: malformed boundaries in {object}: {message}")]
    MalformedBoundaries {
        /// The city object (`"<type>/<id>"`) or template involved.
        object: String,
        /// What was found and what was expected.
        message: String,
    },
    /// CityJSON: the `transform` is unusable: not three finite numbers for `scale` and
    /// `translate`, or a zero scale.
    #[error("CityJSON: bad transform: {message}")]
    BadTransform {
        /// What was wrong.
        message: String,
    },
    /// CityJSON: another part of the document has the wrong shape (`CityObjects` not an
    /// object, a vertex that is not three numbers, an unknown geometry type, a
    /// `GeometryInstance` naming a template that does not exist, a bad matrix).
    #[error("CityJSON: invalid document: {message}")]
    InvalidCityJson {
        /// What was wrong and where.
        message: String,
    },
    /// An [`Animation`] given to [`glb_bytes_animated`] has an unusable [`NodeTrack`]: its
    /// `node` is not an index into the nodes, another track animates the same node, it has
    /// no keys, its vectors differ in length, a time is not finite, negative or not
    /// strictly greater than the one before, or a translation, rotation (zero or non-finite
    /// quaternion) or scale (negative or non-finite) is unusable. Fix the track; nothing
    /// was written.
    #[error("invalid animation track for node {node}: {problem}")]
    InvalidAnimation {
        /// The track's `node` index.
        node: usize,
        /// What was wrong, naming the key.
        problem: String,
    },
    /// The file parsed but holds no triangles (only points/lines, or no geometry at all).
    #[error("no triangle meshes in {}", path.display())]
    NoMeshes {
        /// The file involved (the name hint for [`load_bytes`]).
        path: PathBuf,
    },
}

impl IoError {
    fn parse(format: &'static str, line: Option<usize>, message: impl Into<String>) -> IoError {
        IoError::Parse {
            format,
            line,
            message: message.into(),
        }
    }
}

/// One object read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedNode {
    /// The node or object name (glTF node name, else mesh name, else `node_<i>`; OBJ `o`
    /// name; CityJSON `"<type>/<id>"`; otherwise the file stem).
    pub name: String,
    /// The geometry, in world coordinates.
    pub mesh: Mesh,
    /// glTF node extras, parsed; for CityJSON `{"cityjson": {"type", "id", "lod",
    /// "origin"}}` plus the object's attributes; `None` for other formats or when absent.
    pub extras: Option<serde_json::Value>,
    /// Custom `SCALAR` float vertex attributes (glTF only), one value per vertex of `mesh`;
    /// vertices of primitives without an attribute get 0.
    pub attributes: VertexAttributes,
}

/// Reads every mesh node of the file at `path`, the format chosen by extension. glTF
/// nodes whose world transform is singular (scaled to zero: hidden, e.g. expired pieces
/// in an animated run) are skipped.
///
/// # Errors
/// [`IoError::UnknownFormat`] for an unknown extension, [`IoError::Io`] when the file
/// (or an external glTF buffer) cannot be read, parse errors, invalid meshes, and
/// [`IoError::NoMeshes`] when the file holds no triangles.
pub fn load(path: &Path) -> Result<Vec<LoadedNode>, IoError> {
    let format = Format::from_path(path).ok_or_else(|| IoError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    let bytes = std::fs::read(path).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("mesh");
    // External glTF buffers are resolved next to the file.
    let base = path.parent().map(|p| {
        if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        }
    });
    load_impl(&bytes, format, stem, base, path)
}

/// Reads every mesh node from bytes already in memory. `name_hint` names the node of
/// single-object formats and appears in errors. glTF files with external buffers cannot
/// be read this way (there is no directory to resolve them in); use [`load`].
///
/// # Errors
/// As [`load`], without the file-system errors.
pub fn load_bytes(
    bytes: &[u8],
    format: Format,
    name_hint: &str,
) -> Result<Vec<LoadedNode>, IoError> {
    load_impl(bytes, format, name_hint, None, Path::new(name_hint))
}

/// Reads the file at `path` and appends all its nodes into one mesh (world coordinates,
/// materials merged by name).
///
/// # Errors
/// As [`load`].
pub fn load_merged(path: &Path) -> Result<Mesh, IoError> {
    let mut mesh = Mesh::default();
    for node in load(path)? {
        mesh.append(&node.mesh);
    }
    Ok(mesh)
}

/// Reads a CityJSON document from bytes, as [`load_bytes`] with [`Format::CityJson`]
/// does, and also returns what the reader skipped on the way ([`CityJsonStats`]).
///
/// # Errors
/// As [`load_bytes`]: the CityJSON variants of [`IoError`], invalid meshes, and
/// [`IoError::NoMeshes`] when no city object has surface geometry.
pub fn read_cityjson(bytes: &[u8]) -> Result<(Vec<LoadedNode>, CityJsonStats), IoError> {
    let (nodes, stats) = cityjson::read(bytes)?;
    Ok((finish(nodes, Path::new("cityjson"))?, stats))
}

/// Reads the scene graph of the glTF file (`.glb` or `.gltf`) at `path`: every node,
/// with or without a mesh, with its parent, world transform, extras and `MSFT_lod`
/// levels ([`GltfHierarchy`]). [`load`] flattens the same file to its mesh nodes.
///
/// # Errors
/// [`IoError::UnknownFormat`] when the extension is not `.glb` or `.gltf`,
/// [`IoError::Io`] when the file or an external buffer cannot be read, [`IoError::Gltf`]
/// for an invalid document (including an `MSFT_lod` naming a missing node), and
/// [`IoError::Mesh`] for unusable geometry. A file without meshes is not an error.
pub fn load_gltf_hierarchy(path: &Path) -> Result<GltfHierarchy, IoError> {
    if !matches!(Format::from_path(path), Some(Format::Glb | Format::Gltf)) {
        return Err(IoError::UnknownFormat {
            path: path.to_path_buf(),
        });
    }
    let bytes = std::fs::read(path).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let base = path.parent().map(|p| {
        if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        }
    });
    gltf_read::read_hierarchy(&bytes, base)
}

/// [`load_gltf_hierarchy`] for bytes already in memory (GLB, or glTF JSON with embedded
/// buffers; external buffers need [`load_gltf_hierarchy`]).
///
/// # Errors
/// As [`load_gltf_hierarchy`], without the file-system errors.
pub fn read_gltf_hierarchy(bytes: &[u8]) -> Result<GltfHierarchy, IoError> {
    gltf_read::read_hierarchy(bytes, None)
}

fn load_impl(
    bytes: &[u8],
    format: Format,
    stem: &str,
    base: Option<&Path>,
    path: &Path,
) -> Result<Vec<LoadedNode>, IoError> {
    let nodes = match format {
        Format::Glb | Format::Gltf => gltf_read::read(bytes, base)?,
        Format::Obj => obj::read(bytes, stem)?,
        Format::Ply => vec![plain_node(stem, ply::read(bytes)?)],
        Format::Stl => vec![plain_node(stem, stl::read(bytes)?)],
        Format::CityJson => cityjson::read(bytes)?.0,
    };
    finish(nodes, path)
}

/// Drops empty nodes, then validates the rest; no node left is [`IoError::NoMeshes`].
fn finish(nodes: Vec<LoadedNode>, path: &Path) -> Result<Vec<LoadedNode>, IoError> {
    let nodes: Vec<LoadedNode> = nodes
        .into_iter()
        .filter(|n| !n.mesh.indices.is_empty())
        .collect();
    if nodes.is_empty() {
        return Err(IoError::NoMeshes {
            path: path.to_path_buf(),
        });
    }
    for node in &nodes {
        node.mesh.validate()?;
    }
    Ok(nodes)
}

fn plain_node(name: &str, mesh: Mesh) -> LoadedNode {
    LoadedNode {
        name: name.to_string(),
        mesh,
        extras: None,
        attributes: VertexAttributes::new(),
    }
}

/// Fan-triangulates a polygon given as vertex indices: `(p0, p_i, p_i+1)`.
fn fan(polygon: &[u32], out: &mut Vec<[u32; 3]>) {
    for i in 1..polygon.len().saturating_sub(1) {
        out.push([polygon[0], polygon[i], polygon[i + 1]]);
    }
}

/// The exterior surface id of material `name`, added to `materials` if new (readers
/// number materials in order of first use).
fn intern_material(materials: &mut Vec<String>, name: &str) -> crate::mesh::SurfaceId {
    let i = materials.iter().position(|m| m == name).unwrap_or_else(|| {
        materials.push(name.to_string());
        materials.len() - 1
    });
    crate::mesh::SurfaceId::exterior(i as u32)
}
