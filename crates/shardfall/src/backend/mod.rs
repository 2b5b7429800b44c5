//! The physics trait the blast runtime drives, and a small reference implementation.
//!
//! The core never depends on a physics engine. [`crate::blast::World`] tells a
//! [`PhysicsBackend`] which pieces exist (static or dynamic), pushes blast impulses, steps
//! it, and reads poses back. `shardfall-rapier` implements the trait on Rapier;
//! [`BallisticBackend`] here is a dependency-free stand-in (gravity and a floor, no
//! contacts between pieces) that the runtime's tests run on.
//!
//! A piece's geometry is kept in its *rest frame*: world coordinates at the moment it was
//! made. A [`Pose`] maps the rest frame to where the piece is now, `p' = rotation·p +
//! translation`, so a piece that has not moved has [`Pose::IDENTITY`].

mod ballistic;

pub use ballistic::BallisticBackend;

use glam::{DMat3, DQuat, DVec3};

use crate::mesh::Mesh;

/// A rigid transform from a piece's rest frame to the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation (unit quaternion).
    pub rotation: DQuat,
    /// Translation, metres.
    pub translation: DVec3,
}

impl Pose {
    /// The rest pose.
    pub const IDENTITY: Pose = Pose {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// Rest frame → world.
    #[must_use]
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// The pose that keeps the point `rest_centre` at `centre` and rotates about it.
    #[must_use]
    pub fn about(rest_centre: DVec3, centre: DVec3, rotation: DQuat) -> Pose {
        Pose {
            rotation,
            translation: centre - rotation * rest_centre,
        }
    }

    /// `self` after `other`: first `other`, then `self`.
    #[must_use]
    pub fn then(&self, after: &Pose) -> Pose {
        Pose {
            rotation: (after.rotation * self.rotation).normalize(),
            translation: after.rotation * self.translation + after.translation,
        }
    }

    /// The mesh moved by this pose (positions and normals).
    #[must_use]
    pub fn mesh(&self, mesh: &Mesh) -> Mesh {
        let mut out = mesh.clone();
        if *self == Pose::IDENTITY {
            return out;
        }
        for p in &mut out.positions {
            *p = self.apply(*p);
        }
        if let Some(normals) = &mut out.normals {
            let r = self.rotation.as_quat();
            for n in normals {
                *n = r * *n;
            }
        }
        out
    }
}

/// A dynamic body to create: the piece's rest-frame geometry and mass properties.
#[derive(Clone, Copy, Debug)]
pub struct DynamicBody<'a> {
    /// The piece.
    pub id: u32,
    /// Closed surface in the rest frame (for a collider: hull or decomposition).
    pub mesh: &'a Mesh,
    /// Mass in kg (> 0).
    pub mass: f64,
    /// Centre of mass in the rest frame.
    pub centre_of_mass: DVec3,
    /// Inertia tensor about the centre of mass, rest-frame axes, kg·m².
    pub inertia: DMat3,
    /// Where the piece is now.
    pub pose: Pose,
    /// Linear velocity of the centre of mass, m/s.
    pub linear_velocity: DVec3,
    /// Angular velocity, rad/s.
    pub angular_velocity: DVec3,
    /// Short-lived debris (leaves, pieces broken for the lifecycle budget): a backend may
    /// give it a cheaper collider, or let debris pass through other debris.
    pub debris: bool,
}

/// A physics engine as the runtime sees it. Ids are the runtime's piece ids; an id is
/// never reused after [`PhysicsBackend::remove`].
pub trait PhysicsBackend {
    /// Adds a fixed body (ground, a static piece, an intact object) at `pose`.
    fn add_static(&mut self, id: u32, mesh: &Mesh, pose: Pose);
    /// Adds a ground tile: a fixed body that is solid *below* its surface, so nothing
    /// pressed into it ends up underneath. `mesh` is usually an open sheet (a terrain
    /// tile, craters included) facing up. The default treats it as any fixed body.
    fn add_ground(&mut self, id: u32, mesh: &Mesh, pose: Pose) {
        self.add_static(id, mesh, pose);
    }
    /// Adds a dynamic body.
    fn add_dynamic(&mut self, body: DynamicBody<'_>);
    /// Removes a body; unknown ids are ignored.
    fn remove(&mut self, id: u32);
    /// Moves a body to `pose` at once (a teleport: velocities are kept, a dynamic body is
    /// woken); unknown ids and non-finite poses are ignored. The runtime uses it to lift
    /// pieces out of ground that a crater raised under them.
    fn set_pose(&mut self, id: u32, pose: Pose);
    /// Adds an impulse (N·s) at a world point to a dynamic body, waking it.
    fn apply_impulse(&mut self, id: u32, impulse: DVec3, point: DVec3);
    /// Advances the simulation by `dt` seconds.
    fn step(&mut self, dt: f64);
    /// The body's pose, `None` for unknown ids.
    fn pose(&self, id: u32) -> Option<Pose>;
    /// Linear and angular velocity of a dynamic body.
    fn velocity(&self, id: u32) -> Option<(DVec3, DVec3)>;
    /// True when a dynamic body is asleep (at rest, not simulated until woken).
    fn is_sleeping(&self, id: u32) -> bool;
}
