//! [`World`]: the objects of a scene, the pieces made from them, their support graph.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::{DMat3, DVec3};
use serde_json::{json, Value};

use super::{BlastError, Bvh, Event, Release, WorldOptions};
use crate::backend::{DynamicBody, PhysicsBackend, Pose};
use crate::clip::Fracturer;
use crate::fragment::MassProperties;
use crate::graph::SupportGraph;
use crate::mesh::io::OutputNode;
use crate::mesh::Mesh;
use crate::pattern::{Material, Pattern, PatternLibrary};
use crate::scene::{Scene, SceneObject, TerrainInfo, TerrainType};
use crate::terrain::{Ground, GroundOptions};
use crate::tree::{select_lod, TreeCache};

/// Thickness given to leaf cards for their mass, metres.
pub(super) const LEAF_THICKNESS: f64 = 0.002;

/// An object of the scene as the world keeps it.
#[derive(Clone, Debug)]
pub struct WorldObject {
    /// Its id (objects have ids `0..objects`; pieces follow).
    pub id: u32,
    /// The scene object.
    pub object: SceneObject,
    /// False once a blast replaced it by pieces (ground stays intact: it craters).
    pub intact: bool,
    /// Height of its lowest point along the up axis: pieces resting there are anchored.
    pub base: f64,
    /// For ground: its tile in the world's [`Ground`].
    pub(super) tile: Option<usize>,
}

impl WorldObject {
    /// What the object is (`None`: static scenery).
    #[must_use]
    pub fn info(&self) -> Option<TerrainInfo> {
        self.object.info
    }
}

/// Static pieces hold the structure; dynamic ones are simulated by the backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PieceState {
    /// Fixed, in the support graph.
    Static,
    /// A rigid body of the backend.
    Dynamic,
}

/// What a piece is, for the lifecycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PieceKind {
    /// A fragment or an uncut part of an object.
    Solid,
    /// A cluster of leaves: never cut, short-lived.
    Leaf,
    /// A small piece of a large one broken for the budget: short-lived.
    Debris,
}

/// A piece made by a blast.
#[derive(Clone, Debug)]
pub struct Piece {
    /// Id (never reused).
    pub id: u32,
    /// The original node name.
    pub source: String,
    /// Terrain type (a building's fragments are `building`, a tree's wood `tree_wood`).
    pub terrain: TerrainType,
    /// Destruction material.
    pub material: Material,
    /// Density, kg/m³.
    pub density: f64,
    /// Closed surface in its rest frame (world coordinates when it was made).
    pub mesh: Arc<Mesh>,
    /// Mass properties for its density, rest frame.
    pub mass: MassProperties,
    /// Rest-frame bounds.
    pub bounds: (DVec3, DVec3),
    /// The pattern cell it was cut by, `None` for uncut parts and leaves.
    pub cell: Option<u32>,
    /// Solid, leaf or debris.
    pub kind: PieceKind,
    /// Static or dynamic.
    pub state: PieceState,
    /// Why it became dynamic (`None` while static; pieces of a dynamic piece inherit it).
    pub released: Option<Release>,
    /// World time when it became dynamic.
    pub released_at: Option<f64>,
    /// World time when the lifecycle removes it.
    pub expires_at: Option<f64>,
    /// Its object's base height along the up axis.
    pub base: f64,
    /// Cross-section for the impulse law, m².
    pub cross_section: f64,
}

impl Piece {
    /// True for a dynamic solid piece at or above the small-volume threshold.
    #[must_use]
    pub fn is_large(&self, small_volume: f64) -> bool {
        self.state == PieceState::Dynamic
            && self.kind == PieceKind::Solid
            && self.mass.volume >= small_volume
    }
}

/// The state of a destructible scene: intact objects, pieces, support graph, ground.
///
/// Drive it with a [`PhysicsBackend`]: [`World::attach`] once, then
/// [`World::blast`] and [`World::step`]; read [`World::drain_events`].
pub struct World {
    pub(super) options: WorldOptions,
    pub(super) up: DVec3,
    pub(super) objects: Vec<WorldObject>,
    /// Intact destructible objects and ground, by bounds.
    pub(super) object_bvh: Bvh,
    pub(super) pieces: BTreeMap<u32, Piece>,
    pub(super) next_id: u32,
    pub(super) graph: SupportGraph,
    pub(super) ground: Option<Ground>,
    pub(super) trees: TreeCache,
    pub(super) fracturer: Fracturer,
    pub(super) events: Vec<Event>,
    pub(super) time: f64,
    pub(super) blasts: u64,
    pub(super) break_pattern: Option<Pattern>,
    /// The lowest point of the scene along `up` (`None` for an empty scene).
    pub(super) lowest: Option<f64>,
}

impl World {
    /// A world over `scene`: ground objects are prepared for craters (one
    /// [`Ground`] of all of them), the others are indexed by their bounds.
    ///
    /// # Errors
    /// [`BlastError::InvalidObject`] for geometry with NaN or bad indices,
    /// [`BlastError::Ground`] when the ground cannot be prepared,
    /// [`BlastError::Lifecycle`] / [`BlastError::InvalidOption`] for bad options.
    pub fn new(scene: Scene, options: WorldOptions) -> Result<World, BlastError> {
        options.lifecycle.validate()?;
        for (field, v) in [
            ("anchor_tolerance", options.anchor_tolerance),
            ("contact_tolerance", options.contact_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(BlastError::InvalidOption {
                    field,
                    message: format!("{v} is not a finite distance >= 0"),
                });
            }
        }
        let imp = options.impulse;
        if !(imp.impulse_per_area.is_finite()
            && imp.impulse_per_area >= 0.0
            && imp.lift.is_finite())
        {
            return Err(BlastError::InvalidOption {
                field: "impulse",
                message: format!("{imp:?} must be finite, impulse_per_area >= 0"),
            });
        }
        let up = options.up.vector();
        let mut objects = Vec::with_capacity(scene.objects.len());
        let mut ground_meshes = Vec::new();
        let mut items = Vec::new();
        for (i, object) in scene.objects.into_iter().enumerate() {
            for part in object.lods.iter().flat_map(|l| &l.parts) {
                part.mesh
                    .validate()
                    .map_err(|e| BlastError::InvalidObject {
                        object: object.name.clone(),
                        message: format!("part `{}`: {e}", part.name),
                    })?;
            }
            let id = u32::try_from(i).map_err(|_| BlastError::InvalidOption {
                field: "scene",
                message: "more than 2^32 objects".into(),
            })?;
            let bounds = object.bounds();
            let base = bounds.map_or(0.0, |(lo, hi)| lowest(lo, hi, up));
            let mut tile = None;
            if let Some(info) = object.info {
                if info.terrain == TerrainType::Ground {
                    tile = Some(ground_meshes.len());
                    ground_meshes.push(object.mesh());
                }
                if let Some((lo, hi)) = bounds {
                    items.push((id, lo, hi));
                }
            }
            objects.push(WorldObject {
                id,
                object,
                intact: true,
                base,
                tile,
            });
        }
        let ground = if ground_meshes.is_empty() {
            None
        } else {
            Some(Ground::from_meshes(
                ground_meshes,
                &GroundOptions::default().with_up(options.up),
            )?)
        };
        let next_id = objects.len() as u32;
        let lowest = items
            .iter()
            .flat_map(|&(_, lo, hi)| {
                (0..8).map(move |i| {
                    DVec3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    )
                })
            })
            .map(|c| c.dot(up))
            .filter(|h| h.is_finite())
            .reduce(f64::min);
        Ok(World {
            options,
            up,
            objects,
            object_bvh: Bvh::build(items),
            pieces: BTreeMap::new(),
            next_id,
            graph: SupportGraph::new(),
            ground,
            trees: TreeCache::new(),
            fracturer: Fracturer::new(),
            events: Vec::new(),
            time: 0.0,
            blasts: 0,
            break_pattern: None,
            lowest,
        })
    }

    /// Builds the exact cell complex of every pattern in the library ahead of time (the
    /// cutter keeps 16), so the first blasts cost what later ones do. Optional.
    ///
    /// # Errors
    /// [`BlastError::InvalidOption`] when a library pattern is degenerate.
    pub fn prepare(&mut self) -> Result<(), BlastError> {
        for material in [Material::Concrete, Material::Wood] {
            let library = match &self.options.patterns {
                Some(l) if !l.patterns(material).is_empty() => l,
                _ => PatternLibrary::builtin(material),
            };
            for pattern in library.patterns(material) {
                self.fracturer
                    .prepare(pattern)
                    .map_err(|e| BlastError::InvalidOption {
                        field: "patterns",
                        message: e.to_string(),
                    })?;
            }
        }
        Ok(())
    }

    /// Adds every object (intact ones, ground, scenery) and every static piece to the
    /// backend as fixed bodies, and every dynamic piece as a body at its rest pose.
    pub fn attach(&self, backend: &mut dyn PhysicsBackend) {
        for o in &self.objects {
            if o.tile.is_some() {
                backend.add_ground(o.id, &self.object_mesh(o), Pose::IDENTITY);
            } else if o.intact {
                backend.add_static(o.id, &self.object_mesh(o), Pose::IDENTITY);
            }
        }
        for p in self.pieces.values() {
            match p.state {
                PieceState::Static => backend.add_static(p.id, &p.mesh, Pose::IDENTITY),
                PieceState::Dynamic => backend.add_dynamic(body(p, DVec3::ZERO, DVec3::ZERO)),
            }
        }
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> &WorldOptions {
        &self.options
    }

    /// World time in seconds (advanced by [`World::step`]).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The scene's objects, by id.
    #[must_use]
    pub fn objects(&self) -> &[WorldObject] {
        &self.objects
    }

    /// The live pieces, ascending id.
    pub fn pieces(&self) -> impl Iterator<Item = &Piece> {
        self.pieces.values()
    }

    /// A live piece.
    #[must_use]
    pub fn piece(&self, id: u32) -> Option<&Piece> {
        self.pieces.get(&id)
    }

    /// The support graph of the static pieces.
    #[must_use]
    pub fn support_graph(&self) -> &SupportGraph {
        &self.graph
    }

    /// The tree split cache.
    #[must_use]
    pub fn tree_cache(&self) -> &TreeCache {
        &self.trees
    }

    /// Large dynamic pieces now (the lifecycle's budget counts these).
    #[must_use]
    pub fn large_dynamic_count(&self) -> usize {
        let small = self.options.lifecycle.small_volume;
        self.pieces.values().filter(|p| p.is_large(small)).count()
    }

    /// Height of the ground surface (craters included) at `p`'s horizontal position,
    /// `None` off the ground tiles or without ground.
    #[must_use]
    pub fn ground_height_at(&self, p: DVec3) -> Option<f64> {
        self.ground.as_ref()?.height_at(p)
    }

    /// Takes the events since the last call, in the order they happened.
    pub fn drain_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// The current geometry of an object: the ground tile after its craters, else the
    /// kept LOD merged.
    #[must_use]
    pub fn object_mesh(&self, object: &WorldObject) -> Mesh {
        match (object.tile, &self.ground) {
            (Some(t), Some(g)) => g.tiles()[t].mesh.clone(),
            _ => object
                .object
                .lods
                .get(select_lod(&object.object))
                .map_or_else(Mesh::default, |lod| {
                    let mut m = Mesh::default();
                    for p in &lod.parts {
                        m.append(&p.mesh);
                    }
                    m
                }),
        }
    }

    /// The world as glTF nodes: intact objects (every part of every LOD, ground with its
    /// craters), then the pieces where the backend has them. Every node carries
    /// `{"shardfall": {"source", "terrain", "released", "volume"}}` (and `cell` on cut
    /// pieces); an object's other extras are kept.
    #[must_use]
    pub fn output_nodes(&self, backend: &dyn PhysicsBackend) -> Vec<OutputNode> {
        let mut out = Vec::new();
        for o in self.objects.iter().filter(|o| o.intact) {
            out.extend(self.object_nodes(o));
        }
        for p in self.pieces.values() {
            let pose = match p.state {
                PieceState::Static => Pose::IDENTITY,
                PieceState::Dynamic => backend.pose(p.id).unwrap_or(Pose::IDENTITY),
            };
            let mut node = self.piece_node(p);
            node.mesh = pose.mesh(&p.mesh);
            out.push(node);
        }
        out
    }

    /// The nodes of an object as it is now: every part of every LOD (one node named after
    /// the object when it has a single part), the ground tile with its craters.
    #[must_use]
    pub fn object_nodes(&self, o: &WorldObject) -> Vec<OutputNode> {
        let mut out = Vec::new();
        let terrain = o.info().map(|i| Value::from(i.terrain.name()));
        let mut node = |name: String, mesh: Mesh| {
            let volume = mesh.signed_volume();
            let mut extras = o.object.extras.clone().unwrap_or_else(|| json!({}));
            if !extras.is_object() {
                extras = json!({ "extras": extras });
            }
            extras["shardfall"] = json!({
                "source": o.object.name,
                "terrain": terrain.clone().unwrap_or(Value::Null),
                "released": Value::Null,
                "volume": volume,
            });
            out.push(OutputNode {
                name,
                mesh,
                extras,
                attributes: Default::default(),
            });
        };
        if o.tile.is_some() {
            node(o.object.name.clone(), self.object_mesh(o));
            return out;
        }
        let single = o.object.lods.len() == 1 && o.object.lods[0].parts.len() == 1;
        for lod in &o.object.lods {
            for part in &lod.parts {
                let name = if single {
                    o.object.name.clone()
                } else {
                    format!("{}/{}", o.object.name, part.name)
                };
                node(name, part.mesh.clone());
            }
        }
        out
    }

    /// A piece's node at rest (its rest-frame mesh), named `<source>/fragment_<id>` (leaves:
    /// `<source>/leaves_<id>`), with its `shardfall` extras as they are now.
    #[must_use]
    pub fn piece_node(&self, p: &Piece) -> OutputNode {
        let mut info = json!({
            "source": p.source,
            "terrain": p.terrain.name(),
            "released": p.released.map(Release::name),
            "volume": p.mass.volume,
        });
        if let Some(cell) = p.cell {
            info["cell"] = json!(cell);
        }
        let kind = if p.kind == PieceKind::Leaf {
            "leaves"
        } else {
            "fragment"
        };
        OutputNode {
            name: format!("{}/{kind}_{}", p.source, p.id),
            mesh: (*p.mesh).clone(),
            extras: json!({ "shardfall": info }),
            attributes: Default::default(),
        }
    }

    /// A new piece id.
    pub(super) fn allocate(&mut self) -> u32 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// Makes a static piece dynamic (or adds a new dynamic one), with this velocity.
    pub(super) fn make_dynamic(
        &mut self,
        id: u32,
        cause: Release,
        velocity: (DVec3, DVec3),
        backend: &mut dyn PhysicsBackend,
        was_static: bool,
    ) {
        let time = self.time;
        let lifecycle = self.options.lifecycle;
        let Some(p) = self.pieces.get_mut(&id) else {
            return;
        };
        if was_static {
            backend.remove(id);
        }
        p.state = PieceState::Dynamic;
        if p.released.is_none() {
            p.released = Some(cause);
        }
        p.released_at = Some(time);
        if lifecycle.enabled {
            p.expires_at = match p.kind {
                PieceKind::Leaf => Some(time + lifecycle.leaf_ttl),
                PieceKind::Debris => Some(time + lifecycle.ttl),
                PieceKind::Solid if p.mass.volume < lifecycle.small_volume => {
                    Some(time + lifecycle.ttl)
                }
                PieceKind::Solid => None,
            };
        }
        backend.add_dynamic(body(p, velocity.0, velocity.1));
    }
}

/// The backend description of a piece at its rest pose.
pub(super) fn body(p: &Piece, linear: DVec3, angular: DVec3) -> DynamicBody<'_> {
    DynamicBody {
        id: p.id,
        mesh: &p.mesh,
        mass: p.mass.mass,
        centre_of_mass: p.mass.centroid,
        inertia: p.mass.inertia,
        pose: Pose::IDENTITY,
        linear_velocity: linear,
        angular_velocity: angular,
        debris: p.kind != PieceKind::Solid,
    }
}

/// The lowest of the eight corners of a box along `up`.
pub(super) fn lowest(lo: DVec3, hi: DVec3, up: DVec3) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..8 {
        let c = DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        m = m.min(c.dot(up));
    }
    m
}

/// Mass properties of a leaf cluster: its cards as plates of [`LEAF_THICKNESS`], centred
/// at the area centroid, inertia of the bounding box.
pub(super) fn leaf_mass(mesh: &Mesh, density: f64) -> (MassProperties, f64) {
    let mut area = 0.0;
    let mut centre = DVec3::ZERO;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle(t);
        let at = (b - a).cross(c - a).length() * 0.5;
        area += at;
        centre += (a + b + c) * (at / 3.0);
    }
    let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    let centroid = if area > 0.0 {
        centre / area
    } else {
        (lo + hi) * 0.5
    };
    let volume = (area * LEAF_THICKNESS).max(1e-9);
    let mass = volume * density;
    let e = (hi - lo).max(DVec3::splat(LEAF_THICKNESS));
    let inertia = DMat3::from_diagonal(DVec3::new(
        e.y * e.y + e.z * e.z,
        e.x * e.x + e.z * e.z,
        e.x * e.x + e.y * e.y,
    )) * (mass / 12.0);
    (
        MassProperties {
            volume,
            centroid,
            mass,
            inertia,
        },
        (area * 0.5).max(1e-6),
    )
}
