//! The debris lifecycle: which dynamic pieces expire, and the budget of large ones.
//!
//! Destruction makes many bodies, and physics cost grows with them (the paper: 6 fps with
//! every piece kept, 57 fps with its lifecycle). The rules, applied by
//! [`World::step`](crate::blast::World::step) when [`LifecycleOptions::enabled`]:
//!
//! - A dynamic piece whose volume is under [`LifecycleOptions::small_volume`] is *small*:
//!   it expires [`LifecycleOptions::ttl`] seconds after it became dynamic.
//! - Leaves expire [`LifecycleOptions::leaf_ttl`] seconds after their release.
//! - The other dynamic pieces are *large*. When there are more than
//!   [`LifecycleOptions::max_large`], the excess, oldest release first, breaks into
//!   debris (a concrete pattern of [`LifecycleOptions::break_cells`] cells placed over the
//!   piece), which expires like any small piece, as the paper's large fragments
//!   "spontaneously break apart into small fragments". Small pieces are bounded too: past
//!   [`LifecycleOptions::max_debris`] small pieces alive (debris and small solids) the
//!   oldest expire early, and a large piece whose debris would pass it is removed whole
//!   instead of broken. Without that bound a big
//!   blast feeds the physics engine tens of thousands of bodies (25 Delft buildings make
//!   about 2,000 fragments; breaking 1,800 of them into 24 cells each gave 12,000 bodies
//!   and one-second frames). Both budgets are enforced after every blast and every step,
//!   so they are never exceeded between calls.
//! - Debris bodies are marked as such for the backend ([`crate::backend::DynamicBody`]):
//!   `shardfall-rapier` lets them collide with everything but other debris.
//! - A dynamic piece whose centre falls more than [`LifecycleOptions::fall_limit`] metres
//!   below the scene's lowest point has left the world (thrown off the edge of the
//!   terrain) and is removed.
//! - Static pieces never expire: they are still part of a standing structure.
//!
//! Pieces at rest may sleep; sleeping is the physics backend's and costs nothing here.

use serde::{Deserialize, Serialize};

/// Options of the lifecycle, with the scenario file's names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct LifecycleOptions {
    /// Apply the rules (default `true`); `false` keeps every piece forever.
    pub enabled: bool,
    /// Pieces under this volume (m³) are small and expire (default 0.02, a 27 cm cube).
    pub small_volume: f64,
    /// Seconds a small piece lives after it became dynamic (default 4).
    pub ttl: f64,
    /// Seconds a leaf lives after its release (default 4).
    pub leaf_ttl: f64,
    /// Most large dynamic pieces at once (default 150).
    pub max_large: usize,
    /// Cells of the pattern that breaks an excess large piece (default 8).
    pub break_cells: usize,
    /// Most small dynamic pieces (debris and small solids) at once: past it the oldest
    /// expire early, and an excess large piece is removed instead of broken (default 250).
    pub max_debris: usize,
    /// Metres below the scene's lowest point at which a falling piece is removed
    /// (default 50).
    pub fall_limit: f64,
}

impl Default for LifecycleOptions {
    fn default() -> Self {
        LifecycleOptions {
            enabled: true,
            small_volume: 0.02,
            ttl: 4.0,
            leaf_ttl: 4.0,
            max_large: 150,
            break_cells: 8,
            max_debris: 250,
            fall_limit: 50.0,
        }
    }
}

/// Why lifecycle options were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LifecycleError {
    /// A field is out of its range.
    #[error("lifecycle option `{field}` = {value} is out of range ({expected})")]
    OutOfRange {
        /// The option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
}

impl LifecycleOptions {
    /// Everything kept: no expiry, no budget.
    #[must_use]
    pub fn disabled() -> Self {
        LifecycleOptions {
            enabled: false,
            ..LifecycleOptions::default()
        }
    }

    /// With the rules on or off.
    #[must_use]
    pub fn with_enabled(mut self, enabled: bool) -> Self {
        self.enabled = enabled;
        self
    }

    /// With this small-piece volume threshold (m³).
    #[must_use]
    pub fn with_small_volume(mut self, v: f64) -> Self {
        self.small_volume = v;
        self
    }

    /// With this lifetime of small pieces and leaves (s).
    #[must_use]
    pub fn with_ttl(mut self, ttl: f64) -> Self {
        self.ttl = ttl;
        self.leaf_ttl = ttl;
        self
    }

    /// With this budget of small pieces that breaking may lead to.
    #[must_use]
    pub fn with_max_debris(mut self, n: usize) -> Self {
        self.max_debris = n;
        self
    }

    /// With this budget of large dynamic pieces.
    #[must_use]
    pub fn with_max_large(mut self, n: usize) -> Self {
        self.max_large = n;
        self
    }

    /// Checks the ranges: volumes and times finite and ≥ 0 (times ≤ one day), break
    /// cells in 2..=1024, the budgets at most 1,000,000.
    ///
    /// # Errors
    /// [`LifecycleError::OutOfRange`] naming the first bad field.
    pub fn validate(&self) -> Result<(), LifecycleError> {
        let check = |field, value: f64, ok: bool, expected| {
            if ok {
                Ok(())
            } else {
                Err(LifecycleError::OutOfRange {
                    field,
                    value,
                    expected,
                })
            }
        };
        let small = self.small_volume;
        check(
            "small_volume",
            small,
            small.is_finite() && small >= 0.0,
            "finite, >= 0",
        )?;
        check(
            "fall_limit",
            self.fall_limit,
            self.fall_limit.is_finite() && self.fall_limit >= 0.0,
            "finite, >= 0",
        )?;
        for (field, t) in [("ttl", self.ttl), ("leaf_ttl", self.leaf_ttl)] {
            check(
                field,
                t,
                t.is_finite() && (0.0..=86_400.0).contains(&t),
                "0 to 86400 s",
            )?;
        }
        check(
            "max_large",
            self.max_large as f64,
            self.max_large <= 1_000_000,
            "at most 1000000",
        )?;
        check(
            "max_debris",
            self.max_debris as f64,
            self.max_debris <= 1_000_000,
            "at most 1000000",
        )?;
        check(
            "break_cells",
            self.break_cells as f64,
            (2..=1024).contains(&self.break_cells),
            "2 to 1024",
        )
    }
}
