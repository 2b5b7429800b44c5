//! The split cache: the second tree of a kind is a lookup.

use std::collections::HashMap;
use std::sync::Arc;

use glam::DAffine3;

use super::classify::{class_of_info, class_of_name, Class};
use super::place::transform_mesh;
use super::split::split_parts;
use super::{select_lod, TreeError, TreeOptions, TreeSplit};
use crate::mesh::MeshError;
use crate::scene::ScenePart;

/// What [`TreeCache::split`] found: the split in its source frame, and how to place it.
#[derive(Clone, Debug)]
pub struct TreeLookup {
    /// The split, in the source frame of the tree kind (shared by every instance).
    pub split: Arc<TreeSplit>,
    /// True when the split came from the cache, false when it was computed now.
    pub hit: bool,
    /// Source frame → world for this instance: `split.placed(to_world)` (or
    /// [`WoodPart::mesh_in_world`](super::WoodPart::mesh_in_world) on the parts a blast
    /// touches) gives this instance's pieces in world coordinates.
    pub to_world: DAffine3,
}

struct Entry {
    split: Arc<TreeSplit>,
    triangles: usize,
}

/// Remembers tree splits by kind, so that the second tree of a kind is a lookup (the
/// paper: 62 ms uncached, 3.3 ms cached).
///
/// The key of an object is built from its kept level of detail:
///
/// - When every part has a [`SourceMesh`](crate::scene::SourceMesh), the key is the
///   parts' source keys, their transforms relative to the first part's, their terrain
///   types and the classes their names give, and the options. Instances of the same glTF
///   meshes anywhere, turned any way, share it. The split is stored in the first part's
///   source frame, and `to_world` is that part's `SourceMesh::to_world`. Computing the
///   key reads no vertex: a hit costs the same for a tree of ten or of a million triangles.
/// - Otherwise the key hashes the geometry itself, invariant under translation: triangle
///   and vertex counts, indices, surfaces, material names, normals and UVs, and positions
///   relative to the first vertex, quantised at
///   [`content_quantum`](TreeOptions::content_quantum). The split is stored with the first
///   vertex at the origin and `to_world` is the translation to it. Copies that are rotated
///   or scaled (rather than only moved) miss: give their parts a source key to share the split.
///
/// Entries are kept until [`clear`](Self::clear); the cache does not bound its size.
#[derive(Default)]
pub struct TreeCache {
    entries: HashMap<u64, Entry>,
    hits: u64,
    misses: u64,
}

impl std::fmt::Debug for TreeCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TreeCache")
            .field("entries", &self.entries.len())
            .field("hits", &self.hits)
            .field("misses", &self.misses)
            .finish()
    }
}

/// A fast 64-bit word hasher (multiply–rotate, as rustc's FxHash) with a final mix.
struct KeyHasher(u64);

impl KeyHasher {
    fn new(tag: u64) -> Self {
        let mut h = KeyHasher(0);
        h.word(tag);
        h
    }
    fn word(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    fn bytes(&mut self, b: &[u8]) {
        self.word(b.len() as u64);
        let mut chunks = b.chunks_exact(8);
        for c in &mut chunks {
            self.word(u64::from_le_bytes([
                c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7],
            ]));
        }
        let mut last = [0u8; 8];
        last[..chunks.remainder().len()].copy_from_slice(chunks.remainder());
        self.word(u64::from_le_bytes(last));
    }
    fn finish(&self) -> u64 {
        // splitmix64 finaliser.
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

fn class_word(c: Option<Class>) -> u64 {
    c.map_or(2, |c| c as u64)
}

/// `x` quantised at `step` (saturating, so huge values cannot overflow).
fn quantise(x: f64, step: f64) -> u64 {
    ((x / step).round() as i64) as u64
}

fn is_usable(t: &DAffine3) -> bool {
    t.is_finite() && t.matrix3.determinant() != 0.0
}

impl TreeCache {
    /// An empty cache.
    #[must_use]
    pub fn new() -> Self {
        TreeCache::default()
    }

    /// The split of `object`'s most detailed level, from the cache when a tree of the same
    /// kind (see the type docs for what that means) was split before with the same options,
    /// else computed by [`split_tree`](super::split_tree) on the parts moved into the source
    /// frame, and remembered. The entry is thus the same whichever instance came first.
    ///
    /// # Errors
    /// As [`split_tree`](super::split_tree), and [`TreeError::InvalidTransform`] when a part's source
    /// transform is not finite or not invertible. A hit checks no vertex: its geometry is
    /// that of the instance the entry was computed from.
    pub fn split(
        &mut self,
        object: &crate::scene::SceneObject,
        options: &TreeOptions,
    ) -> Result<TreeLookup, TreeError> {
        options.validate()?;
        if object.lods.is_empty() {
            return Err(TreeError::NoLods);
        }
        let lod = select_lod(object);
        let parts = &object.lods[lod].parts;
        let triangles: usize = parts.iter().map(|p| p.mesh.triangle_count()).sum();
        if triangles == 0 {
            return Err(TreeError::NoTriangles { lod });
        }
        let (key, to_world) = if parts.iter().all(|p| p.source.is_some()) {
            source_key(parts, options)?
        } else {
            content_key(parts, options)?
        };
        if let Some(entry) = self.entries.get(&key) {
            if entry.triangles == triangles {
                self.hits += 1;
                return Ok(TreeLookup {
                    split: Arc::clone(&entry.split),
                    hit: true,
                    to_world,
                });
            }
        }
        // Split in the source frame, so the entry does not depend on which instance
        // came first (leaf clusters and twig merging look at axis-aligned extents).
        let to_source = to_world.inverse();
        for (i, p) in parts.iter().enumerate() {
            if !p.mesh.indices.is_empty() {
                p.mesh.validate().map_err(|source| TreeError::InvalidMesh {
                    part: i,
                    name: p.name.clone(),
                    source,
                })?;
            }
        }
        let local: Vec<ScenePart> = parts
            .iter()
            .map(|p| ScenePart {
                name: p.name.clone(),
                mesh: transform_mesh(&p.mesh, to_source),
                info: p.info,
                source: p.source,
            })
            .collect();
        let split = Arc::new(split_parts(&local, lod, options)?);
        self.misses += 1;
        self.entries.insert(
            key,
            Entry {
                split: Arc::clone(&split),
                triangles,
            },
        );
        Ok(TreeLookup {
            split,
            hit: false,
            to_world,
        })
    }

    /// Number of tree kinds remembered.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when nothing is remembered.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Forgets every split (the hit and miss counters are kept).
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// Lookups answered from the cache since it was made.
    #[must_use]
    pub fn hits(&self) -> u64 {
        self.hits
    }

    /// Lookups that had to split the tree since the cache was made.
    #[must_use]
    pub fn misses(&self) -> u64 {
        self.misses
    }
}

fn common_words(h: &mut KeyHasher, parts: &[ScenePart], options: &TreeOptions) {
    for w in options.key_words() {
        h.word(w);
    }
    h.word(parts.len() as u64);
    for p in parts {
        h.word(class_word(class_of_info(p.info.as_ref())));
        h.word(class_word(class_of_name(&p.name)));
        h.word(p.mesh.triangle_count() as u64);
    }
}

/// The key of parts that all have a source: O(parts), no vertex read.
fn source_key(parts: &[ScenePart], options: &TreeOptions) -> Result<(u64, DAffine3), TreeError> {
    let mut h = KeyHasher::new(1);
    common_words(&mut h, parts, options);
    let frame = parts[0].source.map_or(DAffine3::IDENTITY, |s| s.to_world);
    if !is_usable(&frame) {
        return Err(TreeError::InvalidTransform { part: 0 });
    }
    let inverse = frame.inverse();
    for (i, p) in parts.iter().enumerate() {
        let Some(source) = p.source else { continue };
        h.word(source.key);
        if i == 0 {
            continue;
        }
        if !is_usable(&source.to_world) {
            return Err(TreeError::InvalidTransform { part: i });
        }
        // Where this part sits relative to the first: equal for every instance of the kind.
        let relative = inverse * source.to_world;
        for x in relative.matrix3.to_cols_array() {
            h.word(quantise(x, 1e-9));
        }
        for x in relative.translation.to_array() {
            h.word(quantise(x, options.content_quantum));
        }
    }
    Ok((h.finish(), frame))
}

/// The translation-invariant content key of parts without (complete) source keys.
fn content_key(parts: &[ScenePart], options: &TreeOptions) -> Result<(u64, DAffine3), TreeError> {
    let mut h = KeyHasher::new(2);
    common_words(&mut h, parts, options);
    let origin = parts
        .iter()
        .find_map(|p| p.mesh.positions.first().copied())
        .unwrap_or_default();
    let q = options.content_quantum;
    for (i, p) in parts.iter().enumerate() {
        let m = &p.mesh;
        h.word(m.positions.len() as u64);
        for (vertex, &pos) in m.positions.iter().enumerate() {
            if !pos.is_finite() {
                return Err(TreeError::InvalidMesh {
                    part: i,
                    name: p.name.clone(),
                    source: MeshError::NonFinite { vertex },
                });
            }
            let r = pos - origin;
            h.word(quantise(r.x, q));
            h.word(quantise(r.y, q));
            h.word(quantise(r.z, q));
        }
        for tri in &m.indices {
            h.word(u64::from(tri[0]) | (u64::from(tri[1]) << 32));
            h.word(u64::from(tri[2]));
        }
        for s in &m.surfaces {
            h.word(u64::from(s.0));
        }
        for name in &m.materials {
            h.bytes(name.as_bytes());
        }
        match &m.normals {
            Some(ns) => {
                h.word(1);
                for n in ns {
                    h.word(u64::from(n.x.to_bits()) | (u64::from(n.y.to_bits()) << 32));
                    h.word(u64::from(n.z.to_bits()));
                }
            }
            None => h.word(0),
        }
        match &m.uvs {
            Some(uvs) => {
                h.word(1);
                for uv in uvs {
                    h.word(u64::from(uv.x.to_bits()) | (u64::from(uv.y.to_bits()) << 32));
                }
            }
            None => h.word(0),
        }
    }
    Ok((h.finish(), DAffine3::from_translation(origin)))
}
