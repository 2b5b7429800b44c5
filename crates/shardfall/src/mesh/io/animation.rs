//! glTF animation for the `.glb` writer: keyframed rigid motion of written nodes, so a
//! simulation plays back in any glTF viewer.
//!
//! The convention, and the glTF node TRS it becomes, are documented on [`NodeTrack`].

use std::path::Path;

use glam::{DQuat, DVec3};
use serde_json::json;

use super::glb_write::Document;
use super::{IoError, OutputNode};

const FLOAT: u32 = 5126;

/// Keyframes of one node's rigid motion, applied to the node's mesh as written at rest.
///
/// Key `k` is the pose `p' = rotations[k]·p + translations[k]` (rest frame → world, as
/// [`crate::backend::Pose`]) at `times[k]`, with the piece scaled by `scales[k]` about the
/// centre of its bounds. All four vectors have one entry per key. To record a
/// simulation, push each step's `Pose::translation` and `Pose::rotation` as they are.
///
/// # Convention and TRS formula
/// A piece's mesh ([`OutputNode::mesh`]) is given in its *rest frame*: world coordinates at
/// rest. Its pose at key `k` maps rest → world as `p' = R_k·p + T_k`, the runtime's
/// [`crate::backend::Pose`] (`rotation` = `R`, `translation` = `T`), and a uniform scale
/// `s_k` shrinks the piece about its bounds centre `c`:
///
/// ```text
/// world(p) = R_k·(c + s_k·(p − c)) + T_k
/// ```
///
/// The writer stores vertices relative to `c` (`v = p − c`, the node's rest
/// `translation` is `c`), and glTF places a vertex at `T_n + R_n·S_n·v`. Matching the two:
///
/// ```text
/// R_n = R_k,   S_n = (s_k, s_k, s_k),   T_n = R_k·c + T_k
/// ```
///
/// `c` is the centre of the mesh's bounds rounded to `f32`, exactly the point the stored
/// vertices are relative to (the origin for a node without geometry). `T_n` is computed
/// in `f64` and written as `f32`. The node's static TRS stays its rest placement, which
/// viewers that do not play animations show. With `s_k = 0` every vertex lands on
/// `R_k·c + T_k`, where the centre of the piece is at that moment: the piece vanishes in
/// place (expiry). Between keys glTF interpolates `LINEAR` (slerp for rotations).
#[derive(Clone, Debug, PartialEq)]
pub struct NodeTrack {
    /// Index of the animated node in the `nodes` slice given to [`glb_bytes_animated`].
    pub node: usize,
    /// Key times in seconds: finite, non-negative, strictly increasing, at least one.
    pub times: Vec<f32>,
    /// The pose translation `T` at each key, metres (`Pose::translation`).
    pub translations: Vec<DVec3>,
    /// The pose rotation `R` at each key (`Pose::rotation`); normalised before writing,
    /// and consecutive keys are sign-flipped as needed so each interpolates the short way.
    pub rotations: Vec<DQuat>,
    /// Uniform scale about the mesh's bounds centre at each key: `1` is the rest size, `0`
    /// hides the piece (expiry). Finite and non-negative.
    pub scales: Vec<f64>,
}

/// One glTF animation: a track per animated node. Nodes without a track keep their rest
/// placement.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Animation {
    /// The animation's name in the file.
    pub name: String,
    /// At most one track per node, in any order (written sorted by node index).
    pub tracks: Vec<NodeTrack>,
    /// When true, each animated node's static TRS is its *last* key instead of its rest
    /// placement, so a viewer that does not play animations shows the end of the run
    /// (pieces where they came to rest, expired ones at scale 0).
    pub end_state: bool,
}

/// The nodes as [`super::glb_bytes`] writes them, plus `animation`: for each track a
/// `translation`, a `rotation` and a `scale` channel, `LINEAR`, sharing one time accessor.
/// With no tracks the bytes are exactly those of [`super::glb_bytes`].
///
/// # Errors
/// [`IoError::InvalidAnimation`] for a track that is unusable (see its docs); otherwise
/// as [`super::glb_bytes`].
pub fn glb_bytes_animated(nodes: &[OutputNode], animation: &Animation) -> Result<Vec<u8>, IoError> {
    let mut tracks: Vec<&NodeTrack> = animation.tracks.iter().collect();
    tracks.sort_by_key(|t| t.node);
    for (i, track) in tracks.iter().enumerate() {
        validate(track, nodes.len())?;
        if i > 0 && tracks[i - 1].node == track.node {
            return Err(invalid(track.node, "more than one track for this node"));
        }
    }
    let mut doc = Document::build(nodes)?;
    if tracks.is_empty() {
        return doc.into_glb();
    }
    let mut channels = Vec::with_capacity(3 * tracks.len());
    let mut samplers = Vec::with_capacity(3 * tracks.len());
    for track in tracks {
        let centre = doc.centres[track.node];
        let times = &track.times;
        let input = doc.builder.push_view(
            &le_bytes(times.iter().copied()),
            None,
            json!({
                "componentType": FLOAT,
                "count": times.len(),
                "type": "SCALAR",
                "min": [f64::from(times[0])],
                "max": [f64::from(times[times.len() - 1])],
            }),
        );
        let translations = track
            .rotations
            .iter()
            .zip(&track.translations)
            .flat_map(|(r, t)| (r.normalize() * centre + *t).as_vec3().to_array());
        let short = short_way(&track.rotations);
        if animation.end_state {
            let k = times.len() - 1;
            let r = short[k];
            let t = r * centre + track.translations[k];
            let s = track.scales[k] as f32;
            let node = &mut doc.root["nodes"][track.node];
            node["translation"] = json!(t.as_vec3().to_array().map(f64::from));
            node["rotation"] = json!(r.as_quat().to_array().map(f64::from));
            node["scale"] = json!([f64::from(s), f64::from(s), f64::from(s)]);
        }
        let rotations = short.into_iter().flat_map(|q| q.as_quat().to_array());
        let scales = track.scales.iter().flat_map(|s| [*s as f32; 3]);
        let outputs = [
            ("translation", "VEC3", le_bytes(translations)),
            ("rotation", "VEC4", le_bytes(rotations)),
            ("scale", "VEC3", le_bytes(scales)),
        ];
        for (path, ty, bytes) in outputs {
            let output = doc.builder.push_view(
                &bytes,
                None,
                json!({ "componentType": FLOAT, "count": times.len(), "type": ty }),
            );
            channels.push(json!({
                "sampler": samplers.len(),
                "target": { "node": track.node, "path": path },
            }));
            samplers.push(json!({ "input": input, "interpolation": "LINEAR", "output": output }));
        }
    }
    doc.root["animations"] = json!([{
        "name": animation.name,
        "channels": channels,
        "samplers": samplers,
    }]);
    doc.into_glb()
}

/// Writes [`glb_bytes_animated`] to `path`.
///
/// # Errors
/// As [`glb_bytes_animated`], and [`IoError::Io`] when the file cannot be written.
pub fn write_glb_animated(
    path: &Path,
    nodes: &[OutputNode],
    animation: &Animation,
) -> Result<(), IoError> {
    let bytes = glb_bytes_animated(nodes, animation)?;
    std::fs::write(path, bytes).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn invalid(node: usize, problem: impl Into<String>) -> IoError {
    IoError::InvalidAnimation {
        node,
        problem: problem.into(),
    }
}

fn validate(track: &NodeTrack, node_count: usize) -> Result<(), IoError> {
    let node = track.node;
    if node >= node_count {
        return Err(invalid(
            node,
            format!("node index out of range ({node_count} nodes)"),
        ));
    }
    let keys = track.times.len();
    if keys == 0 {
        return Err(invalid(node, "no keys"));
    }
    if track.translations.len() != keys
        || track.rotations.len() != keys
        || track.scales.len() != keys
    {
        return Err(invalid(
            node,
            format!(
                "{keys} times but {} translations, {} rotations, {} scales",
                track.translations.len(),
                track.rotations.len(),
                track.scales.len()
            ),
        ));
    }
    for (k, t) in track.times.iter().enumerate() {
        if !t.is_finite() || *t < 0.0 {
            return Err(invalid(
                node,
                format!("time {k} is {t}, not finite and >= 0"),
            ));
        }
        if k > 0 && *t <= track.times[k - 1] {
            return Err(invalid(node, format!("time {k} ({t}) does not increase")));
        }
    }
    for k in 0..keys {
        let t = track.translations[k];
        // Checked after the f32 cast too: a finite f64 beyond f32 range would write inf.
        if !t.is_finite() || !t.as_vec3().is_finite() {
            return Err(invalid(node, format!("translation {k} is not finite: {t}")));
        }
        let q = track.rotations[k];
        let len = q.length();
        if !q.is_finite() || len <= 1e-6 {
            return Err(invalid(
                node,
                format!("rotation {k} is not a finite non-zero quaternion: {q}"),
            ));
        }
        let s = track.scales[k];
        if !s.is_finite() || s < 0.0 || !(s as f32).is_finite() {
            return Err(invalid(
                node,
                format!("scale {k} is {s}, not finite and >= 0"),
            ));
        }
    }
    Ok(())
}

/// Normalised rotations, each key sign-flipped to the hemisphere of the previous one so
/// that interpolation between them turns the short way.
fn short_way(rotations: &[DQuat]) -> Vec<DQuat> {
    let mut out: Vec<DQuat> = Vec::with_capacity(rotations.len());
    for q in rotations {
        let mut q = q.normalize();
        if out.last().is_some_and(|prev| prev.dot(q) < 0.0) {
            q = -q;
        }
        out.push(q);
    }
    out
}

fn le_bytes(values: impl Iterator<Item = f32>) -> Vec<u8> {
    values.flat_map(f32::to_le_bytes).collect()
}
