//! Invariants guarded here (glTF animation written by `glb_bytes_animated`):
//!
//! - The file is valid glTF with exactly one animation: per animated node one
//!   `translation`, one `rotation` and one `scale` channel, `LINEAR`, every sampler's input
//!   and output holding one value per key, the time accessor carrying `min`/`max`.
//! - The glTF node TRS at each key, applied to the local vertices read back from the file,
//!   puts every vertex where the pose `p' = R·p + T` (scaled by `s` about the bounds
//!   centre `c`: `R·(c + s·(p − c)) + T`) puts the rest vertex, within `f32` precision.
//! - Consecutive rotation keys are in the same hemisphere (interpolation turns the short
//!   way); scale 0 collapses a node to one point.
//! - No tracks gives the bytes of `glb_bytes`; the same input gives the same bytes
//!   whatever the order of the tracks.
//! - Unusable tracks are `IoError::InvalidAnimation` naming the track's node.
//!
//! Index: fixture · structure · TRS against the pose · short way · expiry ·
//! determinism · bad tracks.

#![cfg(feature = "io")]

use glam::{DQuat, DVec3, Quat, Vec3};
use shardfall::backend::Pose;
use shardfall::mesh::io::{
    glb_bytes, glb_bytes_animated, write_glb_animated, Animation, IoError, NodeTrack, OutputNode,
};
use shardfall::mesh::primitives::{cuboid, icosphere};
use shardfall::mesh::Mesh;

// ---- fixture ----

fn moved(mut mesh: Mesh, by: DVec3) -> Mesh {
    for p in &mut mesh.positions {
        *p += by;
    }
    mesh
}

fn node(name: &str, mesh: Mesh) -> OutputNode {
    OutputNode {
        name: name.into(),
        mesh,
        extras: serde_json::Value::Null,
        attributes: Default::default(),
    }
}

/// Three pieces away from the origin; the middle one never moves.
fn nodes() -> Vec<OutputNode> {
    vec![
        node(
            "slab",
            moved(
                cuboid(DVec3::new(1.0, 0.5, 0.25)),
                DVec3::new(120.0, 5.0, -80.0),
            ),
        ),
        node(
            "still",
            moved(cuboid(DVec3::splat(0.3)), DVec3::new(-3.0, 1.0, 2.0)),
        ),
        node(
            "ball",
            moved(icosphere(1, 0.7), DVec3::new(118.0, 6.5, -79.0)),
        ),
    ]
}

fn tumble(node: usize, rest_centre: DVec3) -> NodeTrack {
    let times = vec![0.0, 0.25, 0.5, 1.0, 2.0];
    let mut track = NodeTrack {
        node,
        times: times.clone(),
        translations: Vec::new(),
        rotations: Vec::new(),
        scales: Vec::new(),
    };
    for (k, t) in times.iter().enumerate() {
        let t = f64::from(*t);
        let rotation = DQuat::from_axis_angle(DVec3::new(0.3, 1.0, -0.5).normalize(), 2.1 * t)
            * DQuat::from_rotation_x(0.7 * t);
        // Alternate the sign of the stored quaternion: the same rotations, in the
        // opposite hemisphere every other key.
        let rotation = if k % 2 == 1 { -rotation } else { rotation };
        let centre = rest_centre + DVec3::new(4.0 * t, 3.0 * t - 4.9 * t * t, -1.5 * t);
        let pose = Pose::about(rest_centre, centre, rotation);
        track.translations.push(pose.translation);
        track.rotations.push(pose.rotation);
        track.scales.push(1.0);
    }
    track
}

fn bounds_centre(mesh: &Mesh) -> DVec3 {
    let (lo, hi) = mesh.bounds().unwrap();
    (lo + hi) * 0.5
}

fn animation(nodes: &[OutputNode]) -> Animation {
    let slab = tumble(0, bounds_centre(&nodes[0].mesh));
    let mut ball = tumble(2, bounds_centre(&nodes[2].mesh));
    // Shrinks, then vanishes at the last key.
    let n = ball.scales.len();
    ball.scales[n - 2] = 0.4;
    ball.scales[n - 1] = 0.0;
    Animation {
        name: "blast".into(),
        tracks: vec![ball, slab],
        end_state: false,
    }
}

/// Size of a node's mesh: its bounds diagonal.
fn size(mesh: &Mesh) -> f64 {
    let (lo, hi) = mesh.bounds().unwrap();
    (hi - lo).length()
}

/// A node's keyed TRS read back from the file: per key (translation, rotation, scale).
struct Keys {
    times: Vec<f32>,
    translations: Vec<Vec3>,
    rotations: Vec<Quat>,
    scales: Vec<Vec3>,
}

fn read_keys(anim: &gltf::Animation, buffers: &[gltf::buffer::Data], node: usize) -> Option<Keys> {
    let mut keys = Keys {
        times: Vec::new(),
        translations: Vec::new(),
        rotations: Vec::new(),
        scales: Vec::new(),
    };
    let mut found = false;
    for channel in anim.channels() {
        if channel.target().node().index() != node {
            continue;
        }
        found = true;
        let reader = channel.reader(|b| Some(&buffers[b.index()]));
        keys.times = reader.read_inputs().unwrap().collect();
        match reader.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Translations(t) => {
                keys.translations = t.map(Vec3::from).collect();
            }
            gltf::animation::util::ReadOutputs::Rotations(r) => {
                keys.rotations = r.into_f32().map(Quat::from_array).collect();
            }
            gltf::animation::util::ReadOutputs::Scales(s) => {
                keys.scales = s.map(Vec3::from).collect();
            }
            gltf::animation::util::ReadOutputs::MorphTargetWeights(_) => panic!("morph weights"),
        }
    }
    found.then_some(keys)
}

/// The node's local vertices as stored in the file (all primitives share one accessor).
fn local_vertices(doc: &gltf::Document, buffers: &[gltf::buffer::Data], node: usize) -> Vec<Vec3> {
    let mesh = doc.nodes().nth(node).unwrap().mesh().unwrap();
    let primitive = mesh.primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    reader.read_positions().unwrap().map(Vec3::from).collect()
}

/// glTF world position of a local vertex under one keyed TRS (no parents here).
fn trs(t: Vec3, r: Quat, s: Vec3, v: Vec3) -> DVec3 {
    t.as_dvec3() + r.as_dquat() * (s.as_dvec3() * v.as_dvec3())
}

// ---- structure ----

/// The animated file of `nodes` and `anim`, read back by the `gltf` crate.
fn imported(nodes: &[OutputNode], anim: &Animation) -> (gltf::Document, Vec<gltf::buffer::Data>) {
    let bytes = glb_bytes_animated(nodes, anim).unwrap();
    let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
    (doc, buffers)
}

#[test]
fn one_animation_with_three_linear_channels_per_animated_node() {
    let nodes = nodes();
    let anim = animation(&nodes);
    let (doc, buffers) = imported(&nodes, &anim);
    assert_eq!(doc.animations().count(), 1);
    let a = doc.animations().next().unwrap();
    assert_eq!(a.name(), Some("blast"));
    assert_eq!(a.channels().count(), 6);
    for (node, track) in [(0usize, &anim.tracks[1]), (2, &anim.tracks[0])] {
        let mut paths: Vec<String> = a
            .channels()
            .filter(|c| c.target().node().index() == node)
            .map(|c| format!("{:?}", c.target().property()))
            .collect();
        paths.sort();
        assert_eq!(paths, ["Rotation", "Scale", "Translation"]);
        for channel in a.channels().filter(|c| c.target().node().index() == node) {
            let sampler = channel.sampler();
            assert_eq!(
                sampler.interpolation(),
                gltf::animation::Interpolation::Linear
            );
            let keys = track.times.len();
            assert_eq!(sampler.input().count(), keys);
            assert_eq!(sampler.output().count(), keys);
            let input = sampler.input();
            assert_eq!(input.min(), Some(serde_json::json!([0.0])));
            assert_eq!(input.max(), Some(serde_json::json!([2.0])));
        }
    }
    assert!(
        read_keys(&a, &buffers, 1).is_none(),
        "the still node has no channel"
    );
    // The still node keeps its rest placement: at its bounds centre, unrotated.
    let (t, r, s) = doc.nodes().nth(1).unwrap().transform().decomposed();
    let c = bounds_centre(&nodes[1].mesh).as_vec3();
    assert_eq!(t, c.to_array());
    assert_eq!(r, [0.0, 0.0, 0.0, 1.0]);
    assert_eq!(s, [1.0; 3]);
}

// ---- TRS against the pose ----

#[test]
fn gltf_trs_at_each_key_matches_the_pose_applied_to_the_rest_mesh() {
    let nodes = nodes();
    let anim = animation(&nodes);
    let (doc, buffers) = imported(&nodes, &anim);
    let a = doc.animations().next().unwrap();
    for track in &anim.tracks {
        let rest = &nodes[track.node].mesh;
        let c = bounds_centre(rest);
        let tol = 1e-4 * size(rest);
        let keys = read_keys(&a, &buffers, track.node).unwrap();
        let local = local_vertices(&doc, &buffers, track.node);
        assert_eq!(local.len(), rest.positions.len());
        assert_eq!(keys.times, track.times);
        for k in 0..track.times.len() {
            let pose = Pose {
                rotation: track.rotations[k],
                translation: track.translations[k],
            };
            let s = track.scales[k];
            let mut worst = 0.0f64;
            for (v, p) in local.iter().zip(&rest.positions) {
                let expected = pose.apply(c + s * (*p - c));
                let got = trs(keys.translations[k], keys.rotations[k], keys.scales[k], *v);
                worst = worst.max((got - expected).length());
            }
            assert!(
                worst <= tol,
                "node {} key {k}: off by {worst} m (tolerance {tol})",
                track.node
            );
        }
    }
}

// ---- short way ----

#[test]
fn consecutive_rotation_keys_take_the_short_way() {
    let nodes = nodes();
    let anim = animation(&nodes);
    let (doc, buffers) = imported(&nodes, &anim);
    let a = doc.animations().next().unwrap();
    for track in &anim.tracks {
        let keys = read_keys(&a, &buffers, track.node).unwrap();
        for (k, q) in keys.rotations.iter().enumerate() {
            assert!(
                (q.length() - 1.0).abs() < 1e-6,
                "key {k} is a unit quaternion"
            );
            let given = track.rotations[k].normalize().as_quat();
            assert!(
                q.dot(given).abs() > 1.0 - 1e-6,
                "key {k} is ± the given rotation"
            );
        }
        for w in keys.rotations.windows(2) {
            assert!(w[0].dot(w[1]) >= 0.0, "{:?} then {:?}", w[0], w[1]);
        }
    }
}

// ---- expiry ----

#[test]
fn scale_zero_collapses_the_node_to_one_point() {
    let nodes = nodes();
    let anim = animation(&nodes);
    let (doc, buffers) = imported(&nodes, &anim);
    let a = doc.animations().next().unwrap();
    let ball = &anim.tracks[0];
    let keys = read_keys(&a, &buffers, ball.node).unwrap();
    let last = keys.times.len() - 1;
    assert_eq!(keys.scales[last], Vec3::ZERO);
    let local = local_vertices(&doc, &buffers, ball.node);
    let points: Vec<DVec3> = local
        .iter()
        .map(|v| {
            trs(
                keys.translations[last],
                keys.rotations[last],
                keys.scales[last],
                *v,
            )
        })
        .collect();
    assert!(points.iter().all(|p| *p == points[0]));
    // The point is where the pose takes the piece's centre.
    let pose = Pose {
        rotation: ball.rotations[last],
        translation: ball.translations[last],
    };
    let expected = pose.apply(bounds_centre(&nodes[ball.node].mesh));
    assert!((points[0] - expected).length() < 1e-4 * size(&nodes[ball.node].mesh));
}

// ---- determinism ----

#[test]
fn no_tracks_writes_the_bytes_of_glb_bytes() {
    let nodes = nodes();
    let empty = Animation {
        name: "nothing".into(),
        tracks: Vec::new(),
        end_state: false,
    };
    assert_eq!(
        glb_bytes_animated(&nodes, &empty).unwrap(),
        glb_bytes(&nodes).unwrap()
    );
}

#[test]
fn same_input_same_bytes_whatever_the_track_order() {
    let nodes = nodes();
    let anim = animation(&nodes);
    let first = glb_bytes_animated(&nodes, &anim).unwrap();
    assert_eq!(first, glb_bytes_animated(&nodes, &anim).unwrap());
    let mut reversed = anim.clone();
    reversed.tracks.reverse();
    assert_eq!(first, glb_bytes_animated(&nodes, &reversed).unwrap());
    assert_ne!(first, glb_bytes(&nodes).unwrap());

    let dir = std::env::temp_dir().join(format!("shardfall-anim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("blast.glb");
    write_glb_animated(&path, &nodes, &anim).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), first);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_animated_node_without_geometry_is_written() {
    let nodes = vec![node("empty", Mesh::default())];
    let mut track = tumble(0, DVec3::ZERO);
    track.times.truncate(2);
    track.translations.truncate(2);
    track.rotations.truncate(2);
    track.scales.truncate(2);
    let anim = Animation {
        name: "a".into(),
        tracks: vec![track],
        end_state: false,
    };
    let bytes = glb_bytes_animated(&nodes, &anim).unwrap();
    let (doc, _, _) = gltf::import_slice(&bytes).unwrap();
    assert_eq!(doc.animations().next().unwrap().channels().count(), 3);
}

// ---- bad tracks ----

#[test]
fn unusable_tracks_are_invalid_animation() {
    let nodes = nodes();
    let good = animation(&nodes).tracks[1].clone();
    assert_eq!(good.node, 0);
    type Breaker = fn(&mut NodeTrack);
    let cases: [(&str, Breaker, usize); 11] = [
        ("node out of range", |t| t.node = 3, 3),
        (
            "no keys",
            |t| {
                t.times.clear();
                t.translations.clear();
                t.rotations.clear();
                t.scales.clear();
            },
            0,
        ),
        ("times not increasing", |t| t.times[2] = t.times[1], 0),
        ("times decreasing", |t| t.times.swap(1, 2), 0),
        ("time NaN", |t| t.times[0] = f32::NAN, 0),
        ("negative time", |t| t.times[0] = -1.0, 0),
        (
            "lengths differ",
            |t| {
                t.scales.pop();
            },
            0,
        ),
        (
            "translation not finite",
            |t| t.translations[1].y = f64::INFINITY,
            0,
        ),
        (
            "zero quaternion",
            |t| t.rotations[3] = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0),
            0,
        ),
        ("negative scale", |t| t.scales[2] = -0.5, 0),
        ("scale NaN", |t| t.scales[2] = f64::NAN, 0),
    ];
    for (what, breaker, expected_node) in cases {
        let mut track = good.clone();
        breaker(&mut track);
        let anim = Animation {
            name: "bad".into(),
            tracks: vec![track],
            end_state: false,
        };
        match glb_bytes_animated(&nodes, &anim) {
            Err(IoError::InvalidAnimation { node, problem }) => {
                assert_eq!(node, expected_node, "{what}: {problem}");
            }
            other => panic!("{what}: expected InvalidAnimation, got {other:?}"),
        }
    }
    let twice = Animation {
        name: "twice".into(),
        tracks: vec![good.clone(), good],
        end_state: false,
    };
    assert!(matches!(
        glb_bytes_animated(&nodes, &twice),
        Err(IoError::InvalidAnimation { node: 0, .. })
    ));
}

/// With `end_state`, an animated node's static transform is its last key: a viewer that
/// does not play shows the end of the run (here: the ball gone, at scale 0).
#[test]
fn end_state_puts_the_last_key_in_the_static_transform() {
    let nodes = nodes();
    let mut anim = animation(&nodes);
    anim.end_state = true;
    let bytes = glb_bytes_animated(&nodes, &anim).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    for track in &anim.tracks {
        let node = gltf.nodes().nth(track.node).unwrap();
        let (t, r, s) = node.transform().decomposed();
        let k = track.times.len() - 1;
        assert_eq!(s, [track.scales[k] as f32; 3]);
        let q = glam::DQuat::from_array(r.map(f64::from));
        assert!(q.dot(track.rotations[k].normalize()).abs() > 1.0 - 1e-6);
        let (lo, hi) = nodes[track.node].mesh.bounds().unwrap();
        let c = ((lo + hi) * 0.5).as_vec3().as_dvec3();
        let expected = track.rotations[k].normalize() * c + track.translations[k];
        let got = glam::DVec3::from_array(t.map(f64::from));
        assert!(
            (got - expected).length() < 1e-3 * (1.0 + expected.length()),
            "{got} vs {expected}"
        );
    }
    // Without it, the same tracks leave the rest placement.
    let rest =
        gltf::Gltf::from_slice(&glb_bytes_animated(&nodes, &animation(&nodes)).unwrap()).unwrap();
    let (_, _, s) = rest.nodes().next().unwrap().transform().decomposed();
    assert_eq!(s, [1.0; 3]);
}
