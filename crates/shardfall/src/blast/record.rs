//! [`Recorder`]: a run's motion as glTF animation, for playback in any viewer.

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};
use serde_json::Value;

use super::world::{PieceState, World};
use crate::backend::{PhysicsBackend, Pose};
use crate::mesh::io::{Animation, NodeTrack, OutputNode};

/// Gap between a hidden key and the key that shows a node (or the reverse), seconds.
const EDGE: f64 = 1e-3;

/// One recorded node: an intact object's part or a piece.
struct Node {
    node: OutputNode,
    /// `(time, pose, scale)` keys, in time order.
    keys: Vec<(f64, Pose, f64)>,
    /// Last pose sampled, and whether the piece was dynamic then.
    last: Pose,
    moving: bool,
    /// Still in the world at the last frame.
    alive: bool,
    /// Last `released` value written into the extras (pieces).
    released: Value,
}

impl Node {
    fn new(node: OutputNode, time: f64) -> Node {
        let mut keys = Vec::new();
        if time > 0.0 {
            // Hidden until it appears.
            keys.push(((time - EDGE).max(0.0), Pose::IDENTITY, 0.0));
        }
        keys.push((time, Pose::IDENTITY, 1.0));
        let released = node.extras["shardfall"]["released"].clone();
        Node {
            node,
            keys,
            last: Pose::IDENTITY,
            moving: false,
            alive: true,
            released,
        }
    }

    fn key(&mut self, time: f64, pose: Pose, scale: f64) {
        match self.keys.last_mut() {
            Some(last) if time <= last.0 + 1e-9 => *last = (last.0, pose, scale),
            _ => self.keys.push((time, pose, scale)),
        }
    }
}

/// Records a run: every object and piece that ever existed becomes a node; pieces are
/// keyed at their pose while dynamic; a node is shown (scale 1) from the moment it
/// appears and hidden (scale 0) from the moment it is gone (fractured, broken or
/// expired), so the animation replays the run. Call [`Recorder::frame`] after each step
/// (it samples at most `keys_per_second` times a second, and always at appearances and
/// disappearances), then [`Recorder::finish`].
///
/// Nodes that never move, appear or disappear (untouched objects, the ground) get no
/// track. The ground's craters are in its final mesh (the animation does not morph it).
pub struct Recorder {
    nodes: Vec<Node>,
    /// Object id → its nodes, while intact.
    objects: BTreeMap<u32, Vec<usize>>,
    /// Piece id → its node.
    pieces: BTreeMap<u32, usize>,
    every: f64,
    last_sample: f64,
}

impl Recorder {
    /// Starts recording `world` as it is now (its intact objects and pieces at rest).
    /// `keys_per_second` is clamped to 1..=1000.
    #[must_use]
    pub fn new(world: &World, keys_per_second: f64) -> Recorder {
        let mut r = Recorder {
            nodes: Vec::new(),
            objects: BTreeMap::new(),
            pieces: BTreeMap::new(),
            every: 1.0 / keys_per_second.clamp(1.0, 1000.0),
            last_sample: f64::NEG_INFINITY,
        };
        let time = world.time();
        for o in world.objects().iter().filter(|o| o.intact) {
            let mut list = Vec::new();
            for node in world.object_nodes(o) {
                list.push(r.nodes.len());
                r.nodes.push(Node::new(node, 0.0_f64.min(time)));
            }
            r.objects.insert(o.id, list);
        }
        for p in world.pieces() {
            r.pieces.insert(p.id, r.nodes.len());
            r.nodes
                .push(Node::new(world.piece_node(p), 0.0_f64.min(time)));
        }
        r
    }

    /// Number of nodes recorded so far.
    #[must_use]
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True before anything was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Records the world after a step (or a blast).
    pub fn frame(&mut self, world: &World, backend: &dyn PhysicsBackend) {
        let time = world.time();
        // Objects replaced by pieces disappear.
        let gone: Vec<u32> = self
            .objects
            .keys()
            .copied()
            .filter(|&id| !world.objects()[id as usize].intact)
            .collect();
        for id in gone {
            for i in self.objects.remove(&id).unwrap_or_default() {
                let n = &mut self.nodes[i];
                let last = n.last;
                n.key((time - EDGE).max(0.0), last, 1.0);
                n.key(time, last, 0.0);
                n.alive = false;
            }
        }
        // Pieces that are gone disappear where they were last seen.
        let dead: Vec<u32> = self
            .pieces
            .iter()
            .filter(|(id, &i)| self.nodes[i].alive && world.piece(**id).is_none())
            .map(|(id, _)| *id)
            .collect();
        for id in dead {
            let n = &mut self.nodes[self.pieces[&id]];
            let last = n.last;
            n.key((time - EDGE).max(0.0), last, 1.0);
            n.key(time, last, 0.0);
            n.alive = false;
        }
        let sample = time - self.last_sample >= self.every - 1e-9;
        for p in world.pieces() {
            let i = match self.pieces.get(&p.id) {
                Some(&i) => i,
                None => {
                    let i = self.nodes.len();
                    self.nodes.push(Node::new(world.piece_node(p), time));
                    self.pieces.insert(p.id, i);
                    i
                }
            };
            let n = &mut self.nodes[i];
            let released = match p.released {
                Some(r) => Value::from(r.name()),
                None => Value::Null,
            };
            if released != n.released {
                n.node.extras["shardfall"]["released"] = released.clone();
                n.released = released;
            }
            if p.state != PieceState::Dynamic {
                continue;
            }
            let pose = backend.pose(p.id).unwrap_or(Pose::IDENTITY);
            if !n.moving {
                // Still at rest until this frame: hold the rest pose up to here.
                let last = n.last;
                n.key((time - EDGE).max(0.0), last, 1.0);
                n.moving = true;
                n.key(time, pose, 1.0);
            } else if sample {
                n.key(time, pose, 1.0);
            }
            n.last = pose;
        }
        if sample {
            self.last_sample = time;
        }
    }

    /// The recorded nodes (every object part and piece that ever existed, in the order
    /// they appeared, extras as last seen) and their animation. With `end_state`, each
    /// animated node's static transform is where it ended (gone ones at scale 0), so a
    /// viewer that does not play shows the end of the run.
    #[must_use]
    pub fn finish(
        mut self,
        world: &World,
        backend: &dyn PhysicsBackend,
        end_state: bool,
    ) -> (Vec<OutputNode>, Animation) {
        let time = world.time();
        // A final key at the end for everything that moved, so playback holds the pose.
        for p in world.pieces() {
            if let Some(&i) = self.pieces.get(&p.id) {
                let n = &mut self.nodes[i];
                if n.moving {
                    let pose = backend.pose(p.id).unwrap_or(n.last);
                    n.key(time, pose, 1.0);
                }
            }
        }
        let mut tracks = Vec::new();
        let mut nodes = Vec::with_capacity(self.nodes.len());
        for (index, n) in self.nodes.drain(..).enumerate() {
            let changes = n.keys.len() > 1 || !n.alive;
            if changes {
                let mut track = NodeTrack {
                    node: index,
                    times: Vec::with_capacity(n.keys.len()),
                    translations: Vec::with_capacity(n.keys.len()),
                    rotations: Vec::with_capacity(n.keys.len()),
                    scales: Vec::with_capacity(n.keys.len()),
                };
                let mut last_t = f32::NEG_INFINITY;
                for (t, pose, s) in &n.keys {
                    let t = *t as f32;
                    if t <= last_t {
                        // Keys closer than f32 resolves: the later one wins.
                        if let (Some(a), Some(b), Some(c)) = (
                            track.translations.last_mut(),
                            track.rotations.last_mut(),
                            track.scales.last_mut(),
                        ) {
                            *a = pose.translation;
                            *b = pose.rotation;
                            *c = *s;
                        }
                        continue;
                    }
                    last_t = t;
                    track.times.push(t);
                    track.translations.push(finite(pose.translation));
                    track.rotations.push(unit(pose.rotation));
                    track.scales.push(*s);
                }
                tracks.push(track);
            }
            nodes.push(n.node);
        }
        let animation = Animation {
            name: "shardfall".into(),
            tracks,
            end_state,
        };
        (nodes, animation)
    }
}

fn finite(v: DVec3) -> DVec3 {
    if v.is_finite() {
        v
    } else {
        DVec3::ZERO
    }
}

fn unit(q: DQuat) -> DQuat {
    if q.is_finite() && q.length_squared() > 0.0 {
        q.normalize()
    } else {
        DQuat::IDENTITY
    }
}
