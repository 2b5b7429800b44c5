//! Placing a pattern at an impact: scale to the blast radius, a seeded rotation, the impact point.
//!
//! `world = translation + rotation · (scale · p)` for a point `p` of the pattern frame.

use crate::math::rng::Rng;
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// A similarity transform from the pattern frame to the world.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Uniform scale: the blast radius (the pattern's unit ball becomes the blast sphere).
    pub scale: f64,
    /// Rotation (unit quaternion).
    pub rotation: DQuat,
    /// The impact point.
    pub translation: DVec3,
}

impl Placement {
    /// No scale, rotation or translation.
    pub const IDENTITY: Placement = Placement {
        scale: 1.0,
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// A placement at `at` with the blast `radius` and a uniformly random rotation from `seed`.
    #[must_use]
    pub fn random(seed: u64, at: DVec3, radius: f64) -> Self {
        let mut rng = Rng::new(seed ^ 0x9e37_79b9_7f4a_7c15);
        Placement {
            scale: radius,
            rotation: rng.rotation(),
            translation: at,
        }
    }

    /// A placement whose pattern grain (`+Z`) follows `axis`, with a random spin about it.
    #[must_use]
    pub fn with_grain(seed: u64, at: DVec3, radius: f64, axis: DVec3) -> Self {
        let mut rng = Rng::new(seed ^ 0x51_7cc1_b727_220a);
        let axis = axis.normalize_or(DVec3::Y);
        let spin = DQuat::from_rotation_z(rng.next_f64() * std::f64::consts::TAU);
        let align = DQuat::from_rotation_arc(DVec3::Z, axis);
        Placement {
            scale: radius,
            rotation: (align * spin).normalize(),
            translation: at,
        }
    }

    /// Pattern frame → world.
    #[must_use]
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        self.translation + self.rotation * (p * self.scale)
    }

    /// World → pattern frame.
    // Inline: the fracture snaps every mesh vertex through it, and inlined the rotation's
    // per-placement terms are computed once (the same operations, so the same bits).
    #[inline]
    #[must_use]
    pub fn to_pattern(&self, w: DVec3) -> DVec3 {
        (self.rotation.inverse() * (w - self.translation)) / self.scale
    }

    /// A direction (not scaled) from the pattern frame to the world.
    #[must_use]
    pub fn direction_to_world(&self, d: DVec3) -> DVec3 {
        self.rotation * d
    }

    /// True when the scale is positive and finite and the rotation is a finite unit quaternion.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.scale.is_finite()
            && self.scale > 0.0
            && self.translation.is_finite()
            && self.rotation.is_finite()
            && (self.rotation.length() - 1.0).abs() < 1e-9
    }
}
