//! [`BallisticBackend`]: rigid bodies under gravity above a flat floor, nothing else.

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};

use super::{DynamicBody, PhysicsBackend, Pose};
use crate::mesh::Mesh;

/// Most hull points a body keeps for its floor test.
const MAX_POINTS: usize = 256;

/// A body of the ballistic backend.
#[derive(Clone, Debug)]
struct Body {
    /// Rest-frame points tested against the floor (a subset of the vertices).
    points: Vec<DVec3>,
    /// Centre of mass, rest frame.
    com: DVec3,
    pose: Pose,
    velocity: DVec3,
    spin: DVec3,
    mass: f64,
    asleep: bool,
    /// Steps in a row with a slow body touching the floor.
    quiet: u32,
}

/// A reference backend without contacts between bodies: each dynamic body falls under
/// gravity, bounces on the plane `up · p = floor` with restitution and friction, and
/// sleeps once it has been slow on the floor for half a second. Static bodies are
/// recorded (their pose is known) but nothing collides with them.
///
/// It is deterministic (bodies in id order, no hashing) and cheap, so the runtime's rules
/// can be tested without a physics engine; it is not a substitute for one.
#[derive(Clone, Debug)]
pub struct BallisticBackend {
    up: DVec3,
    gravity: f64,
    floor: f64,
    restitution: f64,
    friction: f64,
    bodies: BTreeMap<u32, Body>,
    statics: BTreeMap<u32, Pose>,
}

impl BallisticBackend {
    /// Gravity of 9.81 m/s² against `up`, a floor at height `floor` along `up`.
    #[must_use]
    pub fn new(up: DVec3, floor: f64) -> Self {
        BallisticBackend {
            up: up.normalize_or(DVec3::Y),
            gravity: 9.81,
            floor,
            restitution: 0.2,
            friction: 0.5,
            bodies: BTreeMap::new(),
            statics: BTreeMap::new(),
        }
    }

    /// Ids of the dynamic bodies, ascending.
    pub fn dynamic_ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.bodies.keys().copied()
    }

    /// Number of dynamic bodies.
    #[must_use]
    pub fn dynamic_count(&self) -> usize {
        self.bodies.len()
    }

    /// Number of static bodies.
    #[must_use]
    pub fn static_count(&self) -> usize {
        self.statics.len()
    }

    /// The floor height along the up axis.
    #[must_use]
    pub fn floor(&self) -> f64 {
        self.floor
    }
}

fn floor_points(mesh: &Mesh) -> Vec<DVec3> {
    let n = mesh.positions.len();
    if n <= MAX_POINTS {
        return mesh.positions.clone();
    }
    // Every k-th vertex plus the extremes along the six axis directions.
    let stride = n.div_ceil(MAX_POINTS - 6);
    let mut points: Vec<DVec3> = mesh.positions.iter().step_by(stride).copied().collect();
    for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
        for sign in [-1.0, 1.0] {
            let best = mesh
                .positions
                .iter()
                .copied()
                .max_by(|a, b| (a.dot(axis) * sign).total_cmp(&(b.dot(axis) * sign)));
            points.extend(best);
        }
    }
    points
}

impl PhysicsBackend for BallisticBackend {
    fn add_static(&mut self, id: u32, _mesh: &Mesh, pose: Pose) {
        self.statics.insert(id, pose);
    }

    fn add_dynamic(&mut self, body: DynamicBody<'_>) {
        self.bodies.insert(
            body.id,
            Body {
                points: floor_points(body.mesh),
                com: body.centre_of_mass,
                pose: body.pose,
                velocity: body.linear_velocity,
                spin: body.angular_velocity,
                mass: body.mass.max(f64::MIN_POSITIVE),
                asleep: false,
                quiet: 0,
            },
        );
    }

    fn remove(&mut self, id: u32) {
        self.bodies.remove(&id);
        self.statics.remove(&id);
    }

    fn set_pose(&mut self, id: u32, pose: Pose) {
        if !(pose.rotation.is_finite() && pose.translation.is_finite()) {
            return;
        }
        if let Some(b) = self.bodies.get_mut(&id) {
            b.pose = pose;
            b.asleep = false;
            b.quiet = 0;
        } else if let Some(s) = self.statics.get_mut(&id) {
            *s = pose;
        }
    }

    fn apply_impulse(&mut self, id: u32, impulse: DVec3, _point: DVec3) {
        if let Some(b) = self.bodies.get_mut(&id) {
            b.velocity += impulse / b.mass;
            b.asleep = false;
            b.quiet = 0;
        }
    }

    fn step(&mut self, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let up = self.up;
        let quiet_steps = (0.5 / dt).ceil() as u32;
        for b in self.bodies.values_mut() {
            if b.asleep {
                continue;
            }
            b.velocity -= up * (self.gravity * dt);
            let centre = b.pose.apply(b.com) + b.velocity * dt;
            let turn = DQuat::from_scaled_axis(b.spin * dt);
            let rotation = (turn * b.pose.rotation).normalize();
            b.pose = Pose::about(b.com, centre, rotation);
            // Floor contact: lift out of the floor, bounce and rub.
            let lowest = b
                .points
                .iter()
                .map(|&p| b.pose.apply(p).dot(up))
                .fold(f64::INFINITY, f64::min);
            if lowest < self.floor {
                b.pose.translation += up * (self.floor - lowest);
                let vn = b.velocity.dot(up);
                let tangential = b.velocity - up * vn;
                let vn = if vn < 0.0 { -vn * self.restitution } else { vn };
                b.velocity = tangential * (1.0 - self.friction) + up * vn;
                b.spin *= 1.0 - self.friction;
                if b.velocity.length() < 0.1 && b.spin.length() < 0.1 {
                    b.quiet += 1;
                    if b.quiet >= quiet_steps {
                        b.asleep = true;
                        b.velocity = DVec3::ZERO;
                        b.spin = DVec3::ZERO;
                    }
                } else {
                    b.quiet = 0;
                }
            }
        }
    }

    fn pose(&self, id: u32) -> Option<Pose> {
        self.bodies
            .get(&id)
            .map(|b| b.pose)
            .or_else(|| self.statics.get(&id).copied())
    }

    fn velocity(&self, id: u32) -> Option<(DVec3, DVec3)> {
        self.bodies.get(&id).map(|b| (b.velocity, b.spin))
    }

    fn is_sleeping(&self, id: u32) -> bool {
        self.bodies.get(&id).is_some_and(|b| b.asleep)
    }
}
