//! [`RapierBackend`]: [`PhysicsBackend`] on a Rapier world.

use std::collections::BTreeMap;
use std::time::Duration;

use glam::{DMat3, DVec3};
use rapier3d_f64::math::Vector;
use rapier3d_f64::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d_f64::parry::mass_properties::MassProperties as RapierMass;
use rapier3d_f64::parry::shape::SharedShape;
use rapier3d_f64::prelude::{
    ActiveHooks, ColliderBuilder, Group, InteractionGroups, InteractionTestMode, PhysicsWorld,
    Pose as RapierPose, RigidBodyBuilder, RigidBodyHandle, RigidBodyType,
};
use shardfall::backend::{DynamicBody, PhysicsBackend, Pose};
use shardfall::mesh::Mesh;

use crate::overlap::{self, Overlaps};
use crate::shape::{self, ShapeKind};
use crate::RapierOptions;

/// Density, kg/m³, of a body whose given mass is not usable (zero, negative or NaN): its
/// mass is then taken from its collider's volume at this density (concrete).
pub const FALLBACK_DENSITY: f64 = 2400.0;

/// Rapier's per-step sleep threshold, m/s, of a body that has stayed in place for
/// `time_until_sleep` (see `RapierBackend::settle`): high enough that jitter in place does not
/// count as motion.
const CALM_THRESHOLD: f64 = 1.0e3;

/// How much farther a debris body may wander and still count as in place once it has been
/// awake for [`RapierOptions::debris_settle_time`] (see `RapierBackend::settle`).
const DEADLINE_REACH_FACTOR: f64 = 10.0;

/// Speed, m/s (farthest point), under which a large piece awake past
/// [`RapierOptions::settle_time`] counts as creeping and is settled like late debris.
const CREEP_SPEED: f64 = 0.5;

/// How far, in metres (farthest point, rotation included), a body may move and still count
/// as still for [`RapierOptions::freeze_after`]: the creep and jitter of a piece in a pile
/// (centimetres a second, back and forth) is still; a piece sliding or rolling away is not.
const FREEZE_REACH: f64 = 0.1;

/// Speed, m/s, above which a body touching a frozen one thaws it (an impact).
const THAW_SPEED: f64 = 2.0;

/// Linear and angular damping, 1/s, of a debris body past its settle time that touches
/// something (see `RapierBackend::settle`): it stops its rocking within a few steps.
const SETTLE_DAMPING: f64 = 20.0;

/// Collision groups of a debris collider: its own group, and every group but its own, so
/// debris touches the ground, static pieces and large pieces but not other debris.
const DEBRIS_GROUPS: InteractionGroups = InteractionGroups::new(
    Group::GROUP_2,
    Group::ALL.difference(Group::GROUP_2),
    InteractionTestMode::And,
);

/// What a [`RapierBackend`] holds and what its last step cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct RapierCounters {
    /// Rigid bodies in the world (fixed and dynamic).
    pub bodies: usize,
    /// Dynamic bodies.
    pub dynamic_bodies: usize,
    /// Dynamic bodies awake (simulated) after the last step.
    pub awake_bodies: usize,
    /// Colliders in the world.
    pub colliders: usize,
    /// Dynamic bodies with a single convex hull (live count).
    pub hulls: usize,
    /// Dynamic bodies with a convex decomposition (live count).
    pub decompositions: usize,
    /// Dynamic bodies whose points spanned no volume and got their bounding box (live count).
    pub box_fallbacks: usize,
    /// Bodies without a collider: fixed ones whose mesh made no valid triangle mesh, dynamic
    /// ones with no finite vertex (live count). Their poses are kept; nothing touches them.
    pub without_collider: usize,
    /// Dynamic bodies whose given mass or inertia was unusable and was taken from their
    /// collider instead (live count).
    pub mass_fallbacks: usize,
    /// Pairs of bodies kept out of contact because their colliders overlapped when they
    /// were made (hulls of pieces that shared faces), until they come apart.
    pub overlapping_pairs: usize,
    /// Dynamic bodies at rest that are fixed until something disturbs them (live count).
    pub frozen_bodies: usize,
    /// Times a body was frozen, and thawed, so far.
    pub freezes: u64,
    /// See [`Self::freezes`].
    pub thaws: u64,
    /// Calls to [`PhysicsBackend::step`] so far.
    pub steps: u64,
    /// Wall-clock time of the last [`PhysicsBackend::step`] call (zero on targets without
    /// a clock, such as `wasm32-unknown-unknown`).
    pub last_step: Duration,
}

/// One body of the backend.
#[derive(Clone, Copy, Debug)]
struct Entry {
    handle: RigidBodyHandle,
    /// Where the Rapier body frame's origin lies in the rest frame: the centre of mass of a
    /// dynamic body, the bounds centre of a fixed one. The body frame has rest-frame axes.
    offset: DVec3,
    dynamic: bool,
    shape: Option<ShapeKind>,
    mass_fallback: bool,
    /// Radius of the sphere about the body origin that holds the piece.
    radius: f64,
    /// Where the body was when it last left its neighbourhood, and the seconds since (see
    /// `RapierBackend::settle`).
    anchor: Option<(RapierPose, f64)>,
    /// Seconds awake without a break.
    awake_for: f64,
    /// Whether it was added as debris.
    debris: bool,
    /// A ground tile (never kept out of contact, see [`crate::overlap`]).
    ground: bool,
    /// A dynamic piece at rest turned into a fixed body (see `RapierBackend::freeze`): its
    /// bounds then.
    frozen: Option<Aabb>,
    /// Where the body was when it last moved [`FREEZE_REACH`] away, and the seconds since.
    still: Option<(RapierPose, f64)>,
    /// Value of `RapierBackend::substeps` when the body was last seen awake.
    awake_at: u64,
}

/// A [`PhysicsBackend`] on Rapier (`rapier3d-f64`): fixed bodies with triangle-mesh
/// colliders, dynamic bodies with convex hulls (or V-HACD decompositions of concave pieces),
/// mass properties taken from the core, islands that sleep.
///
/// # Pose convention
///
/// A Rapier body sits at its *centre of mass* with the axes of the piece's rest frame:
/// body translation = `pose.apply(centre_of_mass)`, body rotation = `pose.rotation`, and
/// the collider is the rest-frame mesh minus the centre of mass. [`PhysicsBackend::pose`]
/// turns that back into rest frame → world, `translation = body − rotation·centre_of_mass`,
/// so a body added at [`Pose::IDENTITY`] reads back as the identity before any step. Fixed
/// bodies use the centre of their mesh's bounds the same way. The world is `f64`, so there is
/// no origin shift: the offsets alone keep collider coordinates small at UTM/ECEF scales.
///
/// # Determinism
///
/// Single-threaded (Rapier's `parallel` feature is off) with ids kept in a `BTreeMap`:
/// the same calls in the same order give bit-identical poses.
pub struct RapierBackend {
    world: PhysicsWorld,
    /// The normalized up axis.
    up: DVec3,
    options: RapierOptions,
    entries: BTreeMap<u32, Entry>,
    counters: RapierCounters,
    /// Rapier steps taken so far.
    substeps: u64,
    /// Pairs whose colliders overlapped when made, kept out of contact until apart.
    overlaps: Overlaps,
    /// Dynamic bodies added since the last step, to test for such overlaps.
    pending: Vec<u32>,
    /// Bodies frozen now (see `RapierBackend::freeze`).
    frozen: usize,
}

impl std::fmt::Debug for RapierBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierBackend")
            .field("options", &self.options)
            .field("counters", &self.counters())
            .finish_non_exhaustive()
    }
}

impl Default for RapierBackend {
    fn default() -> Self {
        Self::new(RapierOptions::default())
    }
}

impl RapierBackend {
    /// An empty world with these options.
    #[must_use]
    pub fn new(options: RapierOptions) -> Self {
        let mut world = PhysicsWorld::new();
        let up = if options.up.is_finite() {
            options.up.normalize_or(DVec3::Y)
        } else {
            DVec3::Y
        };
        world.gravity = shape::vec_in(-up * options.gravity);
        world.integration_parameters.num_solver_iterations = options.solver_iterations.max(1);
        // Twice Rapier's stiffness against fixed bodies: under a pile, its default lets the
        // bottom pieces sink 2 cm into the ground.
        let params = &mut world.integration_parameters;
        params.static_contact_softness.natural_frequency *= 2.0;
        RapierBackend {
            world,
            up,
            options,
            entries: BTreeMap::new(),
            counters: RapierCounters::default(),
            substeps: 0,
            overlaps: Overlaps::default(),
            frozen: 0,
            pending: Vec::new(),
        }
    }

    /// The options this backend was made with.
    #[must_use]
    pub fn options(&self) -> &RapierOptions {
        &self.options
    }

    /// Body and collider counts and the cost of the last step.
    #[must_use]
    pub fn counters(&self) -> RapierCounters {
        let mut c = self.counters;
        c.bodies = self.world.bodies.len();
        c.colliders = self.world.colliders.len();
        c.awake_bodies = self
            .world
            .islands
            .active_bodies()
            .filter(|&h| self.world.bodies.get(h).is_some_and(|b| b.is_dynamic()))
            .count();
        c.overlapping_pairs = self.overlaps.len();
        c.dynamic_bodies = 0;
        c.hulls = 0;
        c.decompositions = 0;
        c.box_fallbacks = 0;
        c.without_collider = 0;
        c.mass_fallbacks = 0;
        c.frozen_bodies = 0;
        for e in self.entries.values() {
            c.dynamic_bodies += usize::from(e.dynamic);
            c.frozen_bodies += usize::from(e.frozen.is_some());
            c.mass_fallbacks += usize::from(e.mass_fallback);
            match e.shape {
                Some(ShapeKind::Hull) => c.hulls += 1,
                Some(ShapeKind::Decomposition) => c.decompositions += 1,
                Some(ShapeKind::BoxFallback) => c.box_fallbacks += 1,
                Some(ShapeKind::TriMesh | ShapeKind::StaticHull | ShapeKind::GroundPrisms) => {}
                None => c.without_collider += 1,
            }
        }
        c
    }

    /// Ids of all bodies, ascending.
    pub fn ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.entries.keys().copied()
    }

    /// The Rapier world, for queries the trait does not cover (ray casts, contacts).
    #[must_use]
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The Rapier handle of a body.
    #[must_use]
    pub fn handle(&self, id: u32) -> Option<RigidBodyHandle> {
        self.entries.get(&id).map(|e| e.handle)
    }

    fn collider(&self, shape: SharedShape) -> ColliderBuilder {
        // Density 0: the body's mass comes from the core, not from the collider's volume.
        ColliderBuilder::new(shape)
            .density(0.0)
            .friction(self.options.friction)
            .restitution(self.options.restitution)
    }

    /// Sets Rapier's prediction distance for the coming step: what the fastest awake body
    /// travels in it (gravity included) plus 10 %, within
    /// [`RapierOptions::prediction_distance`] and [`RapierOptions::max_prediction_distance`].
    fn adapt_prediction(&mut self, dt: f64) {
        let base = positive_or(self.options.prediction_distance, 0.02);
        let cap = positive_or(self.options.max_prediction_distance, base).max(base);
        let g = self.world.gravity.length() * dt;
        let fastest = self
            .world
            .islands
            .active_bodies()
            .filter_map(|h| self.world.bodies.get(h))
            .map(|b| b.linvel().length())
            .fold(0.0, f64::max);
        let travel = (fastest + g) * dt * 1.1;
        // Rapier's length unit stays 1 m, so the normalized distance is in metres.
        self.world
            .integration_parameters
            .normalized_prediction_distance = travel.clamp(base, cap);
    }

    /// Lets calm bodies fall asleep even while their island's contacts still jitter.
    ///
    /// Rapier puts a whole island (bodies connected by contacts) to sleep at once, when every
    /// body has stayed below its sleep threshold for `time_until_sleep`, and it measures that
    /// on each body's pose change *per step*. In a pile of fracture pieces a few slivers
    /// pressed between heavy neighbours keep jittering in place (solver position corrections
    /// and contact points popping in and out, a few millimetres back and forth), so the pile,
    /// often the whole debris field as one island, never sleeps. Here a body that has stayed
    /// within `sleep_linear_threshold · time_until_sleep` of where it was (farthest point,
    /// rotation included) for `time_until_sleep` no longer holds its island awake: Rapier's
    /// per-step threshold is lifted for it until it leaves that neighbourhood. A debris body
    /// awake for [`RapierOptions::debris_settle_time`] may wander ten times as far, and while
    /// it touches anything it is damped ([`SETTLE_DAMPING`]), so pieces that keep rocking or
    /// spinning in a pile come to rest too; debris in flight is never damped. A large piece
    /// awake for [`RapierOptions::settle_time`] gets the same once it only creeps (slower
    /// than [`CREEP_SPEED`]).
    fn settle(&mut self, dt: f64) {
        let linear = self.options.sleep_linear_threshold;
        let time = self.options.time_until_sleep;
        if !(linear >= 0.0 && time.is_finite() && time >= 0.0) {
            return;
        }
        let reach = linear * time;
        let freeze_after = if self.options.freeze_after.is_finite() {
            self.options.freeze_after
        } else {
            0.0
        };
        let frozen_any = self.frozen > 0;
        let mut to_freeze = Vec::new();
        let mut to_thaw = Vec::new();
        let debris_deadline = self.options.debris_settle_time;
        let large_deadline = self.options.settle_time;
        let now = self.substeps;
        let active: Vec<_> = self.world.islands.active_bodies().collect();
        for handle in active {
            let Some(body) = self.world.bodies.get(handle) else {
                continue;
            };
            let Ok(id) = u32::try_from(body.user_data) else {
                continue;
            };
            let Some(entry) = self.entries.get_mut(&id).filter(|e| e.dynamic) else {
                continue;
            };
            let position = *body.position();
            if entry.awake_at + 1 != now {
                entry.awake_for = 0.0;
            }
            entry.awake_for += dt;
            let deadline = if entry.debris {
                debris_deadline
            } else {
                large_deadline
            };
            let late = entry.awake_for >= deadline;
            // Past its deadline a large piece still moving at speed (sliding off a pile,
            // rolling down a slope) is left alone; one that only creeps is settled.
            let creeping = entry.debris
                || body.linvel().length() + body.angvel().length() * entry.radius < CREEP_SPEED;
            let reach = if late && creeping {
                reach * DEADLINE_REACH_FACTOR
            } else {
                reach
            };
            let (anchor, since) = match entry.anchor {
                // Just woken, new, or out of its neighbourhood: a new anchor.
                Some((anchor, since))
                    if entry.awake_at + 1 == now && {
                        let moved = (position.translation - anchor.translation).length()
                            + position.rotation.angle_between(anchor.rotation) * entry.radius;
                        moved <= reach
                    } =>
                {
                    (anchor, since + dt)
                }
                _ => (position, 0.0),
            };
            entry.anchor = Some((anchor, since));
            entry.awake_at = now;
            entry.still = match entry.still {
                Some((at, for_s))
                    if (position.translation - at.translation).length()
                        + position.rotation.angle_between(at.rotation) * entry.radius
                        <= FREEZE_REACH =>
                {
                    Some((at, for_s + dt))
                }
                _ => Some((position, 0.0)),
            };
            let still_for = entry.still.map_or(0.0, |(_, t)| t);
            if freeze_after > 0.0 && still_for >= freeze_after {
                to_freeze.push(id);
                continue;
            }
            let fast = body.linvel().length() > THAW_SPEED;
            if fast && frozen_any {
                let narrow_phase = &self.world.narrow_phase;
                for &c in body.colliders() {
                    for pair in narrow_phase.contact_pairs_with(c) {
                        if !pair.has_any_active_contact() {
                            continue;
                        }
                        let other = if pair.collider1 == c {
                            pair.collider2
                        } else {
                            pair.collider1
                        };
                        if let Some(h) = self.world.colliders.get(other).and_then(|c| c.parent()) {
                            to_thaw.push(h);
                        }
                    }
                }
            }
            let in_place = since >= time;
            let threshold = if in_place { CALM_THRESHOLD } else { linear };
            // Past its settle time, a debris body resting on something (not one in flight) is
            // damped still.
            let settling = late && creeping && {
                let narrow_phase = &self.world.narrow_phase;
                body.colliders().iter().any(|&c| {
                    narrow_phase
                        .contact_pairs_with(c)
                        .any(|pair| pair.has_any_active_contact())
                })
            };
            let damping = if settling { SETTLE_DAMPING } else { 0.0 };
            let changed = body.activation().normalized_linear_threshold != threshold
                || body.linear_damping() != damping
                || body.angular_damping() != damping;
            if changed {
                if let Some(body) = self.world.bodies.get_mut(handle) {
                    if body.activation().normalized_linear_threshold != threshold {
                        body.activation_mut().normalized_linear_threshold = threshold;
                    }
                    body.set_linear_damping(damping);
                    body.set_angular_damping(damping);
                }
            }
        }
        for id in to_freeze {
            self.freeze(id);
        }
        for handle in to_thaw {
            if let Ok(id) = self
                .world
                .bodies
                .get(handle)
                .map_or(Err(()), |b| u32::try_from(b.user_data).map_err(|_| ()))
            {
                self.thaw(id);
            }
        }
    }

    /// Turns a dynamic body that has been still (within [`FREEZE_REACH`] of one spot) for
    /// [`RapierOptions::freeze_after`]
    /// into a fixed one: it costs nothing until something disturbs it ([`Self::thaw`]).
    /// Rapier sleeps whole islands only, and in a pile of fracture pieces some body of the
    /// island always jitters, so without this the rubble of 25 buildings stayed awake.
    fn freeze(&mut self, id: u32) {
        let Some(entry) = self.entries.get_mut(&id) else {
            return;
        };
        let aabb = overlap::body_aabb(&self.world.bodies, &self.world.colliders, entry.handle);
        if let (Some(body), Some(aabb)) = (self.world.bodies.get_mut(entry.handle), aabb) {
            body.set_linear_damping(0.0);
            body.set_angular_damping(0.0);
            body.set_body_type(RigidBodyType::Fixed, false);
            self.counters.freezes += 1;
            self.frozen += 1;
            entry.frozen = Some(aabb);
            entry.anchor = None;
            entry.awake_for = 0.0;
            entry.still = None;
        }
    }

    /// Makes a frozen body dynamic again, at rest; a no-op for others.
    fn thaw(&mut self, id: u32) {
        let Some(entry) = self.entries.get_mut(&id).filter(|e| e.frozen.is_some()) else {
            return;
        };
        entry.frozen = None;
        self.counters.thaws += 1;
        self.frozen -= 1;
        entry.anchor = None;
        entry.awake_for = 0.0;
        entry.still = None;
        if let Some(body) = self.world.bodies.get_mut(entry.handle) {
            body.set_body_type(RigidBodyType::Dynamic, true);
            body.set_linvel(Vector::ZERO, true);
            body.set_angvel(Vector::ZERO, true);
        }
    }

    /// Thaws the frozen bodies whose bounds come within 5 cm of `handle`'s (it is about to
    /// go or move: what rests on it must be free to fall).
    fn thaw_around(&mut self, handle: RigidBodyHandle) {
        if self.frozen == 0 {
            return;
        }
        let (bodies, colliders) = (&self.world.bodies, &self.world.colliders);
        let Some(aabb) = overlap::body_aabb(bodies, colliders, handle) else {
            return;
        };
        let aabb = aabb.loosened(0.05);
        let near: Vec<u32> = self
            .entries
            .iter()
            .filter(|(_, e)| e.handle != handle)
            .filter(|(_, e)| e.frozen.is_some_and(|b| b.intersects(&aabb)))
            .map(|(&id, _)| id)
            .collect();
        for id in near {
            self.thaw(id);
        }
    }

    /// Records the pairs that bodies added since the last step make with overlapping
    /// colliders (see [`crate::overlap`]): every other non-ground body whose bounds meet
    /// theirs and whose colliders penetrate theirs by more than [`overlap::SLOP`].
    fn collect_overlaps(&mut self) {
        if !self.options.ignore_initial_overlaps {
            self.pending.clear();
        }
        if self.pending.is_empty() {
            return;
        }
        let pending = std::mem::take(&mut self.pending);
        let (bodies, colliders) = (&self.world.bodies, &self.world.colliders);
        let boxes: Vec<_> = self
            .entries
            .iter()
            .filter(|(_, e)| !e.ground)
            .filter_map(|(&id, e)| {
                overlap::body_aabb(bodies, colliders, e.handle).map(|b| (id, e.handle, b))
            })
            .collect();
        for id in pending {
            let Some(&(_, handle, aabb)) = boxes.iter().find(|(i, _, _)| *i == id) else {
                continue;
            };
            let mine = overlap::placed(bodies, colliders, handle);
            for &(other, other_handle, other_aabb) in &boxes {
                if other == id || !aabb.intersects(&other_aabb) {
                    continue;
                }
                let theirs = overlap::placed(bodies, colliders, other_handle);
                if overlap::deepest(&mine, &theirs) > overlap::SLOP {
                    self.overlaps.insert(id, other);
                }
            }
        }
    }

    /// Lets the pairs that have come apart collide again.
    fn prune_overlaps(&mut self) {
        let (bodies, colliders, entries) =
            (&self.world.bodies, &self.world.colliders, &self.entries);
        self.overlaps.retain(|a, b| {
            let (Some(ea), Some(eb)) = (entries.get(&a), entries.get(&b)) else {
                return false;
            };
            let pa = overlap::placed(bodies, colliders, ea.handle);
            let pb = overlap::placed(bodies, colliders, eb.handle);
            overlap::deepest(&pa, &pb) > overlap::SLOP
        });
    }

    fn apply_sleep_thresholds(&mut self, handle: RigidBodyHandle) {
        if let Some(body) = self.world.bodies.get_mut(handle) {
            let activation = body.activation_mut();
            activation.normalized_linear_threshold = self.options.sleep_linear_threshold;
            activation.angular_threshold = self.options.sleep_angular_threshold;
            activation.time_until_sleep = self.options.time_until_sleep;
        }
    }
}

/// `value` when finite and positive, else `fallback`.
fn positive_or(value: f64, fallback: f64) -> f64 {
    if value.is_finite() && value > 0.0 {
        value
    } else {
        fallback
    }
}

/// The core's mass properties in the body frame (origin at the centre of mass, rest-frame
/// axes): Rapier diagonalizes the inertia tensor into principal moments and their frame.
/// `None` when mass or inertia is unusable (not finite, not positive).
fn core_mass(mass: f64, inertia: DMat3) -> Option<RapierMass> {
    if !(mass.is_finite() && mass > 0.0 && inertia.is_finite()) {
        return None;
    }
    let symmetric = (inertia + inertia.transpose()) * 0.5;
    let props = RapierMass::with_inertia_matrix(Vector::ZERO, mass, shape::mat_in(symmetric));
    let principal = props.principal_inertia();
    (principal.is_finite() && principal.min_element() > 0.0).then_some(props)
}

/// Mass properties from the collider when the core's are unusable: its volume at the given
/// mass, or at [`FALLBACK_DENSITY`].
fn collider_mass(shape: Option<&SharedShape>, mass: f64) -> RapierMass {
    let Some(shape) = shape else {
        let m = if mass.is_finite() && mass > 0.0 {
            mass
        } else {
            1.0
        };
        return RapierMass::new(Vector::ZERO, m, Vector::splat(m * 1e-2));
    };
    let unit = shape.mass_properties(1.0);
    let volume = unit.mass();
    let density = if mass.is_finite() && mass > 0.0 && volume > 0.0 {
        mass / volume
    } else {
        FALLBACK_DENSITY
    };
    shape.mass_properties(density)
}

impl RapierBackend {
    /// A fixed body at `pose` with the shape `build` makes from the mesh in the body frame.
    fn add_fixed(
        &mut self,
        id: u32,
        mesh: &Mesh,
        pose: Pose,
        ground: bool,
        build: impl FnOnce(&Mesh, DVec3) -> Option<(SharedShape, ShapeKind)>,
    ) {
        self.remove(id);
        let offset = mesh
            .bounds()
            .filter(|(lo, hi)| lo.is_finite() && hi.is_finite())
            .map_or(DVec3::ZERO, |(lo, hi)| (lo + hi) * 0.5);
        let body = RigidBodyBuilder::fixed()
            .pose(shape::pose_in(pose.rotation, pose.apply(offset)))
            .user_data(u128::from(id));
        let handle = self.world.insert_body(body);
        let shape = build(mesh, offset).map(|(s, kind)| {
            let collider = self.collider(s);
            self.world.insert_collider(collider, Some(handle));
            kind
        });
        self.entries.insert(
            id,
            Entry {
                handle,
                offset,
                dynamic: false,
                shape,
                mass_fallback: false,
                radius: 0.0,
                anchor: None,
                awake_at: 0,
                awake_for: 0.0,
                debris: false,
                ground,
                frozen: None,
                still: None,
            },
        );
    }
}

impl PhysicsBackend for RapierBackend {
    fn add_static(&mut self, id: u32, mesh: &Mesh, pose: Pose) {
        self.add_fixed(id, mesh, pose, false, shape::static_shape);
    }

    fn add_ground(&mut self, id: u32, mesh: &Mesh, pose: Pose) {
        let (up, thickness) = (self.up, positive_or(self.options.ground_thickness, 2.0));
        self.add_fixed(id, mesh, pose, true, |mesh, offset| {
            shape::ground_shape(mesh, offset, up, thickness)
        });
    }

    fn add_dynamic(&mut self, body: DynamicBody<'_>) {
        self.remove(body.id);
        let offset = if body.centre_of_mass.is_finite() {
            body.centre_of_mass
        } else {
            body.mesh
                .bounds()
                .map_or(DVec3::ZERO, |(lo, hi)| (lo + hi) * 0.5)
        };
        let built = shape::dynamic_shape(body.mesh, offset, body.debris, &self.options);
        let core = core_mass(body.mass, body.inertia);
        let mass_fallback = core.is_none();
        let mass = core.unwrap_or_else(|| collider_mass(built.as_ref().map(|b| &b.0), body.mass));
        let radius = shape::bounding_radius(body.mesh, offset);
        let finite_or_zero = |v: DVec3| if v.is_finite() { v } else { DVec3::ZERO };
        let rigid = RigidBodyBuilder::dynamic()
            .pose(shape::pose_in(body.pose.rotation, body.pose.apply(offset)))
            .linvel(shape::vec_in(finite_or_zero(body.linear_velocity)))
            .angvel(shape::vec_in(finite_or_zero(body.angular_velocity)))
            .additional_mass_properties(mass)
            .ccd_enabled(radius < self.options.ccd_max_radius)
            .user_data(u128::from(body.id));
        let handle = self.world.insert_body(rigid);
        self.apply_sleep_thresholds(handle);
        let shape = built.map(|(s, kind)| {
            let mut collider = self
                .collider(s)
                .active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
            if body.debris && !self.options.debris_collides_with_debris {
                collider = collider.collision_groups(DEBRIS_GROUPS);
            }
            self.world.insert_collider(collider, Some(handle));
            kind
        });
        // Rapier would only fold the additional mass properties in at the next step; an
        // impulse before it would then see zero mass.
        if let Some(rigid) = self.world.bodies.get_mut(handle) {
            rigid.recompute_mass_properties_from_colliders(&self.world.colliders);
        }
        self.entries.insert(
            body.id,
            Entry {
                handle,
                offset,
                dynamic: true,
                shape,
                mass_fallback,
                radius,
                anchor: None,
                awake_at: 0,
                awake_for: 0.0,
                debris: body.debris,
                ground: false,
                frozen: None,
                still: None,
            },
        );
        self.pending.push(body.id);
    }

    fn remove(&mut self, id: u32) {
        if let Some(handle) = self.entries.get(&id).map(|e| e.handle) {
            self.thaw_around(handle);
        }
        if let Some(entry) = self.entries.remove(&id) {
            self.frozen -= usize::from(entry.frozen.is_some());
            self.world.remove_body(entry.handle);
            self.overlaps.forget(id);
            self.pending.retain(|&p| p != id);
        }
    }

    fn set_pose(&mut self, id: u32, pose: Pose) {
        if !(pose.rotation.is_finite() && pose.translation.is_finite()) {
            return;
        }
        if let Some(handle) = self.entries.get(&id).map(|e| e.handle) {
            self.thaw_around(handle);
        }
        self.thaw(id);
        let Some(entry) = self.entries.get(&id) else {
            return;
        };
        let at = shape::pose_in(pose.rotation, pose.apply(entry.offset));
        if let Some(body) = self.world.bodies.get_mut(entry.handle) {
            body.set_position(at, true);
        }
    }

    fn apply_impulse(&mut self, id: u32, impulse: DVec3, point: DVec3) {
        if !(impulse.is_finite() && point.is_finite()) {
            return;
        }
        if !self.entries.get(&id).is_some_and(|e| e.dynamic) {
            return;
        }
        self.thaw(id);
        let Some(entry) = self.entries.get(&id) else {
            return;
        };
        if let Some(body) = self.world.bodies.get_mut(entry.handle) {
            body.apply_impulse_at_point(shape::vec_in(impulse), shape::vec_in(point), true);
        }
    }

    fn step(&mut self, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        #[cfg(not(target_arch = "wasm32"))]
        let start = std::time::Instant::now();
        let substeps = self.options.substeps.max(1);
        let dt_sub = dt / f64::from(substeps);
        self.world.integration_parameters.dt = dt_sub;
        self.collect_overlaps();
        for _ in 0..substeps {
            self.adapt_prediction(dt_sub);
            let hooks = overlap::Filter {
                overlaps: &self.overlaps,
            };
            self.world.step_with_events(&hooks, &());
            self.substeps += 1;
            self.settle(dt / f64::from(substeps));
        }
        self.prune_overlaps();
        self.counters.steps += 1;
        #[cfg(not(target_arch = "wasm32"))]
        {
            self.counters.last_step = start.elapsed();
        }
    }

    fn pose(&self, id: u32) -> Option<Pose> {
        let entry = self.entries.get(&id)?;
        let body = self.world.bodies.get(entry.handle)?;
        let position = body.position();
        let rotation = shape::rot_out(position.rotation);
        let translation = shape::vec_out(position.translation) - rotation * entry.offset;
        Some(Pose {
            rotation,
            translation,
        })
    }

    fn velocity(&self, id: u32) -> Option<(DVec3, DVec3)> {
        let entry = self.entries.get(&id).filter(|e| e.dynamic)?;
        let body = self.world.bodies.get(entry.handle)?;
        Some((shape::vec_out(body.linvel()), shape::vec_out(body.angvel())))
    }

    fn is_sleeping(&self, id: u32) -> bool {
        self.entries
            .get(&id)
            .filter(|e| e.dynamic)
            .is_some_and(|e| {
                e.frozen.is_some()
                    || self
                        .world
                        .bodies
                        .get(e.handle)
                        .is_some_and(|b| b.is_sleeping())
            })
    }
}
