//! The crater's shape: the paper's bowl and clamped lip, as functions of the horizontal
//! distance from the centre.

use super::CraterError;

/// The shape of a crater relative to its radius `r`. The defaults are the paper's
/// (Nam et al. 2020, "Craters"): depth `r`, a lip out to `1.2 r` of height `0.15 · depth`
/// clamped at half of that height.
///
/// At horizontal distance `d` from the centre:
/// - bowl (`d ≤ r`): the ground is lowered by `depth · sin(π/2 · (1 − d/r))`;
/// - lip (`r < d < lip_radius`): it rises by
///   `min(lip_height · sin(π (d − r)/(lip_radius − r)), clamp)` with
///   `clamp = lip_clamp_ratio · lip_height`, and never past `clamp` above the undisturbed
///   ground (see [`Ground`](super::Ground) for the state that makes this hold across craters).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct CraterProfile {
    /// Depth at the centre as a multiple of the radius. Default 1.0 (depth = radius).
    pub depth_ratio: f64,
    /// Outer radius of the lip as a multiple of the radius; at least 1. Default 1.2.
    pub lip_radius_ratio: f64,
    /// Unclamped lip height as a multiple of the depth. Default 0.15.
    pub lip_height_ratio: f64,
    /// The lip's clamp as a multiple of the lip height, in `[0, 1]`. Default 0.5.
    pub lip_clamp_ratio: f64,
}

impl Default for CraterProfile {
    fn default() -> Self {
        CraterProfile {
            depth_ratio: 1.0,
            lip_radius_ratio: 1.2,
            lip_height_ratio: 0.15,
            lip_clamp_ratio: 0.5,
        }
    }
}

impl CraterProfile {
    /// The profile with another depth ratio.
    #[must_use]
    pub fn with_depth_ratio(mut self, v: f64) -> Self {
        self.depth_ratio = v;
        self
    }

    /// The profile with another lip radius ratio.
    #[must_use]
    pub fn with_lip_radius_ratio(mut self, v: f64) -> Self {
        self.lip_radius_ratio = v;
        self
    }

    /// The profile with another lip height ratio.
    #[must_use]
    pub fn with_lip_height_ratio(mut self, v: f64) -> Self {
        self.lip_height_ratio = v;
        self
    }

    /// The profile with another lip clamp ratio.
    #[must_use]
    pub fn with_lip_clamp_ratio(mut self, v: f64) -> Self {
        self.lip_clamp_ratio = v;
        self
    }

    /// Checks every ratio against its documented range.
    ///
    /// # Errors
    /// [`CraterError::InvalidOption`] naming the first bad field.
    pub fn validate(&self) -> Result<(), CraterError> {
        let check = |name, value: f64, ok: bool, expected| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(CraterError::InvalidOption {
                    name,
                    value,
                    expected,
                })
            }
        };
        check(
            "depth_ratio",
            self.depth_ratio,
            (0.0..=100.0).contains(&self.depth_ratio),
            "between 0 and 100",
        )?;
        check(
            "lip_radius_ratio",
            self.lip_radius_ratio,
            (1.0..=100.0).contains(&self.lip_radius_ratio),
            "between 1 and 100",
        )?;
        check(
            "lip_height_ratio",
            self.lip_height_ratio,
            (0.0..=100.0).contains(&self.lip_height_ratio),
            "between 0 and 100",
        )?;
        check(
            "lip_clamp_ratio",
            self.lip_clamp_ratio,
            (0.0..=1.0).contains(&self.lip_clamp_ratio),
            "between 0 and 1",
        )
    }

    /// Depth at the centre of a crater of radius `r`.
    #[must_use]
    pub fn depth(&self, r: f64) -> f64 {
        self.depth_ratio * r
    }

    /// Outer radius of the lip.
    #[must_use]
    pub fn lip_radius(&self, r: f64) -> f64 {
        self.lip_radius_ratio * r
    }

    /// The highest a lip may lift ground above its undisturbed height.
    #[must_use]
    pub fn lip_clamp(&self, r: f64) -> f64 {
        self.lip_clamp_ratio * self.lip_height_ratio * self.depth(r)
    }

    /// How far the bowl lowers ground at distance `d` (0 outside the radius).
    #[must_use]
    pub fn bowl(&self, r: f64, d: f64) -> f64 {
        if d > r {
            return 0.0;
        }
        self.depth(r) * (std::f64::consts::FRAC_PI_2 * (1.0 - d / r)).sin()
    }

    /// How far the lip lifts undisturbed ground at distance `d`, clamped (0 inside the
    /// radius and beyond the lip radius).
    #[must_use]
    pub fn lip(&self, r: f64, d: f64) -> f64 {
        let outer = self.lip_radius(r);
        if d <= r || d >= outer {
            return 0.0;
        }
        let raw = self.lip_height_ratio
            * self.depth(r)
            * (std::f64::consts::PI * (d - r) / (outer - r)).sin();
        raw.min(self.lip_clamp(r))
    }

    /// The displacement of undisturbed ground by one crater: `lip − bowl`.
    #[must_use]
    pub fn displacement(&self, r: f64, d: f64) -> f64 {
        self.lip(r, d) - self.bowl(r, d)
    }

    /// A Lipschitz constant of [`displacement`](Self::displacement) in `d`: the steepest
    /// slope of the bowl or the lip. The linear interpolation of the profile over a
    /// triangle with longest edge `h` is within `lipschitz · h` of it.
    #[must_use]
    pub fn lipschitz(&self, r: f64) -> f64 {
        let bowl = self.depth(r) * std::f64::consts::FRAC_PI_2 / r;
        let width = self.lip_radius(r) - r;
        let lip = if width > 0.0 {
            self.lip_height_ratio * self.depth(r) * std::f64::consts::PI / width
        } else {
            0.0
        };
        bowl.max(lip)
    }

    /// A bound on the second derivative of the bowl (as a function of the horizontal
    /// position): inside the radius the interpolation error over a triangle with longest
    /// edge `h` is at most `bowl_curvature · h² / 2`.
    #[must_use]
    pub fn bowl_curvature(&self, r: f64) -> f64 {
        self.depth(r) * (std::f64::consts::FRAC_PI_2 / r).powi(2)
    }
}
