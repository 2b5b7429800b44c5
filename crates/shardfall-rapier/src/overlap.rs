//! Pairs of bodies whose colliders overlap when they are made, kept out of contact until
//! they have moved apart.
//!
//! A piece's collider is its convex hull (or a decomposition), which covers more than the
//! piece: the hull of a wall piece spans the room behind it, the hull of a tower's top spans
//! the dents of its broken underside. Pieces cut from one solid share faces, so their hulls
//! overlap, sometimes by metres. Left to the solver, every such overlap is a deep contact
//! pushed apart at Rapier's corrective speed: the pieces jam (a tower's top stays up on the
//! pieces that were blown out under it) or fly apart. What the pieces really do is separate:
//! so a pair whose colliders penetrate by more than [`SLOP`] when one of them is added
//! has no contact until it penetrates less (it has come apart), then collides as usual.
//! Ground tiles are never part of such a pair: a piece in the ground is pushed out of it.

use std::collections::BTreeSet;

use rapier3d_f64::parry::query;
use rapier3d_f64::parry::shape::Shape;
use rapier3d_f64::prelude::{
    ColliderSet, PairFilterContext, PhysicsHooks, Pose as RapierPose, RigidBodyHandle,
    RigidBodySet, SolverFlags,
};

/// Penetration, metres, below which an overlap is an ordinary contact (resting pieces
/// touch by millimetres; pieces that shared a face start at zero).
pub(crate) const SLOP: f64 = 0.01;

/// The pairs (by piece id, lower first) kept out of contact.
#[derive(Clone, Debug, Default)]
pub(crate) struct Overlaps {
    pairs: BTreeSet<(u32, u32)>,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

impl Overlaps {
    pub(crate) fn insert(&mut self, a: u32, b: u32) {
        if a != b {
            self.pairs.insert(key(a, b));
        }
    }

    pub(crate) fn contains(&self, a: u32, b: u32) -> bool {
        self.pairs.contains(&key(a, b))
    }

    pub(crate) fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Forgets every pair with `id`.
    pub(crate) fn forget(&mut self, id: u32) {
        self.pairs.retain(|&(a, b)| a != id && b != id);
    }

    /// Keeps the pairs for which `still` is true.
    pub(crate) fn retain(&mut self, mut still: impl FnMut(u32, u32) -> bool) {
        self.pairs.retain(|&(a, b)| still(a, b));
    }
}

/// The hook Rapier calls for every candidate contact pair of a collider that asks for it.
pub(crate) struct Filter<'a> {
    pub(crate) overlaps: &'a Overlaps,
}

impl PhysicsHooks for Filter<'_> {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        let id = |handle: Option<RigidBodyHandle>| {
            handle
                .and_then(|h| context.bodies.get(h))
                .and_then(|b| u32::try_from(b.user_data).ok())
        };
        match (id(context.rigid_body1), id(context.rigid_body2)) {
            (Some(a), Some(b)) if self.overlaps.contains(a, b) => None,
            _ => Some(SolverFlags::COMPUTE_RIGID_IMPULSES),
        }
    }
}

/// How deep two placed shapes penetrate (positive), `None` when apart or when Parry has
/// no query for the pair (two composite shapes). Parry's contact query can give up on a
/// deep penetration of two convex shapes (its EPA does not converge); an intersection test
/// then says whether they overlap, and an overlap of unknown depth counts as deep.
pub(crate) fn penetration(
    pos1: &RapierPose,
    shape1: &dyn Shape,
    pos2: &RapierPose,
    shape2: &dyn Shape,
) -> Option<f64> {
    match query::contact(pos1, shape1, pos2, shape2, 0.0) {
        Ok(Some(c)) if c.dist < 0.0 => Some(-c.dist),
        Ok(Some(_)) => None,
        _ => query::intersection_test(pos1, shape1, pos2, shape2)
            .ok()
            .filter(|i| i.intersecting)
            .map(|_| f64::INFINITY),
    }
}

/// The placed collider shapes of a body (world pose and shape), by the body's colliders.
pub(crate) fn placed<'a>(
    bodies: &'a RigidBodySet,
    colliders: &'a ColliderSet,
    handle: RigidBodyHandle,
) -> Vec<(RapierPose, &'a dyn Shape)> {
    bodies.get(handle).map_or_else(Vec::new, |body| {
        body.colliders()
            .iter()
            .filter_map(|&c| colliders.get(c))
            .map(|c| (*c.position(), c.shape()))
            .collect()
    })
}

/// Deepest penetration between two bodies' colliders.
pub(crate) fn deepest(a: &[(RapierPose, &dyn Shape)], b: &[(RapierPose, &dyn Shape)]) -> f64 {
    let mut deepest = 0.0_f64;
    for (p1, s1) in a {
        for (p2, s2) in b {
            if let Some(d) = penetration(p1, *s1, p2, *s2) {
                deepest = deepest.max(d);
            }
        }
    }
    deepest
}

/// World bounds of every collider of a body, merged.
pub(crate) fn body_aabb(
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    handle: RigidBodyHandle,
) -> Option<rapier3d_f64::parry::bounding_volume::Aabb> {
    use rapier3d_f64::parry::bounding_volume::BoundingVolume;
    let body = bodies.get(handle)?;
    body.colliders()
        .iter()
        .filter_map(|&c| colliders.get(c))
        .map(|c| c.compute_aabb())
        .reduce(|a, b| a.merged(&b))
}
