//! Scenario files (what happens when) and report files (what it did).
//!
//! A scenario:
//!
//! ```json
//! {"seconds": 8, "fps": 60,
//!  "blasts": [{"time": 0.5, "at": [0, 2, 0], "radius": 4, "power": 1}],
//!  "lifecycle": {"enabled": true, "small_volume": 0.02, "ttl": 4, "max_large": 150}}
//! ```
//!
//! `power` defaults to 1, `lifecycle` to [`LifecycleOptions::default`] (missing fields
//! too), an optional `seed` overrides the world's. [`run_scenario`] steps the world at
//! `fps` for `seconds`, firing each blast at the first frame at or after its time, and
//! returns a [`RunReport`]: per blast `objects_hit`, `cratered`, `fractured`,
//! `fragments`, `released_by_blast`, `released_by_support`, `leaves_released`,
//! `tree_cache_hits` (plus stage timings and failures), and per run the frame count and
//! the cost of a step.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{Blast, BlastError, World};
use crate::backend::PhysicsBackend;
use crate::lifecycle::{LifecycleError, LifecycleOptions};

/// Longest scenario, seconds.
pub const MAX_SECONDS: f64 = 3_600.0;
/// Highest frame rate.
pub const MAX_FPS: f64 = 1_000.0;

/// One blast of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioBlast {
    /// When, seconds from the start.
    pub time: f64,
    /// The centre.
    pub at: [f64; 3],
    /// Radius, metres.
    pub radius: f64,
    /// Strength (default 1).
    #[serde(default = "one")]
    pub power: f64,
}

fn one() -> f64 {
    1.0
}

impl ScenarioBlast {
    /// The blast.
    #[must_use]
    pub fn blast(&self) -> Blast {
        Blast {
            at: self.at.into(),
            radius: self.radius,
            power: self.power,
        }
    }
}

/// What happens when: a duration, a frame rate, blasts and the lifecycle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Duration, seconds.
    pub seconds: f64,
    /// Frames per second (the fixed step is `1 / fps`).
    pub fps: f64,
    /// The blasts, any order (run in time order, ties in file order).
    pub blasts: Vec<ScenarioBlast>,
    /// Debris rules.
    #[serde(default)]
    pub lifecycle: LifecycleOptions,
    /// Overrides the world's seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// Why a scenario was refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Not valid JSON of this shape.
    #[error("scenario is not valid: {0}")]
    Parse(#[from] serde_json::Error),
    /// `seconds` or `fps` out of range.
    #[error("scenario `{field}` = {value} is out of range ({expected})")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A blast is invalid.
    #[error("scenario blast {index}: {source}")]
    Blast {
        /// Its index in `blasts`.
        index: usize,
        /// Why.
        #[source]
        source: BlastError,
    },
    /// A blast's time is outside the scenario.
    #[error("scenario blast {index} at t = {time} s is outside 0..{seconds} s")]
    BlastTime {
        /// Its index in `blasts`.
        index: usize,
        /// Its time.
        time: f64,
        /// The scenario's length.
        seconds: f64,
    },
    /// The lifecycle options are out of range.
    #[error(transparent)]
    Lifecycle(#[from] LifecycleError),
}

impl Scenario {
    /// Parses and validates a scenario.
    ///
    /// # Errors
    /// [`ScenarioError::Parse`] for malformed JSON or unknown fields, else as [`Scenario::validate`].
    pub fn from_json(text: &str) -> Result<Scenario, ScenarioError> {
        let s: Scenario = serde_json::from_str(text)?;
        s.validate()?;
        Ok(s)
    }

    /// Checks `0 < seconds ≤ 3600`, `0 < fps ≤ 1000`, every blast valid and inside the
    /// duration, the lifecycle in range.
    ///
    /// # Errors
    /// The first problem found, as a [`ScenarioError`].
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if !(self.seconds.is_finite() && self.seconds > 0.0 && self.seconds <= MAX_SECONDS) {
            return Err(ScenarioError::OutOfRange {
                field: "seconds",
                value: self.seconds,
                expected: "0 < seconds <= 3600",
            });
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= MAX_FPS) {
            return Err(ScenarioError::OutOfRange {
                field: "fps",
                value: self.fps,
                expected: "0 < fps <= 1000",
            });
        }
        for (index, b) in self.blasts.iter().enumerate() {
            b.blast()
                .validate()
                .map_err(|source| ScenarioError::Blast { index, source })?;
            if !(b.time.is_finite() && b.time >= 0.0 && b.time <= self.seconds) {
                return Err(ScenarioError::BlastTime {
                    index,
                    time: b.time,
                    seconds: self.seconds,
                });
            }
        }
        self.lifecycle.validate()?;
        Ok(())
    }

    /// Number of frames: `round(seconds × fps)`, at least 1.
    #[must_use]
    pub fn frames(&self) -> usize {
        ((self.seconds * self.fps).round() as usize).max(1)
    }
}

/// An object or piece the blast could not cut (it stayed as it was).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BlastFailure {
    /// The object (or `"<source> (piece <id>)"`).
    pub object: String,
    /// The error chain.
    pub error: String,
}

/// Milliseconds per stage of one blast.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct BlastTimings {
    /// Overlap query (BVH).
    pub query: f64,
    /// Craters.
    pub crater: f64,
    /// Tree LOD pick and split (or cache lookup) and placing the split.
    pub tree: f64,
    /// Repair, winding numbers and cutting of every object and piece hit.
    pub fracture: f64,
    /// Making pieces: static ones into the support graph, the others dynamic with impulses.
    pub response: f64,
    /// Releasing unsupported pieces.
    pub support: f64,
    /// The large-piece budget.
    pub lifecycle: f64,
    /// All of it.
    pub total: f64,
}

/// What one blast did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BlastReport {
    /// World time of the blast.
    pub time: f64,
    /// Centre.
    pub at: [f64; 3],
    /// Radius.
    pub radius: f64,
    /// Power.
    pub power: f64,
    /// Objects and pieces whose bounds meet the blast sphere.
    pub objects_hit: usize,
    /// Ground tiles cratered.
    pub cratered: usize,
    /// Objects and pieces cut (trees count once).
    pub fractured: usize,
    /// Pieces made by cutting.
    pub fragments: usize,
    /// Pieces made dynamic by the blast (leaves apart).
    pub released_by_blast: usize,
    /// Pieces released because they lost support.
    pub released_by_support: usize,
    /// Leaf clusters released.
    pub leaves_released: usize,
    /// Trees whose split was a cache lookup.
    pub tree_cache_hits: usize,
    /// What could not be cut.
    pub failed: Vec<BlastFailure>,
    /// Stage timings.
    pub timings_ms: BlastTimings,
}

/// Median, 95th percentile and maximum, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StepStats {
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

impl StepStats {
    /// Of a list of samples (any order).
    #[must_use]
    pub fn of(samples: &[f64]) -> StepStats {
        if samples.is_empty() {
            return StepStats::default();
        }
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
        StepStats {
            median: at(0.5),
            p95: at(0.95),
            max: s[s.len() - 1],
        }
    }
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunReport {
    /// Frames stepped.
    pub frames: usize,
    /// Per blast, in the order fired.
    pub blasts: Vec<BlastReport>,
    /// Pieces expired over the run.
    pub expired: usize,
    /// Large pieces broken for the budget.
    pub broken: usize,
    /// Most large dynamic pieces seen after any frame.
    pub max_large_seen: usize,
    /// Live pieces at the end.
    pub pieces: usize,
    /// Dynamic pieces at the end.
    pub dynamic: usize,
    /// Cost of a frame: blasts fired in it, physics step and lifecycle.
    pub step_ms: StepStats,
}

/// Runs `scenario` on `world` with `backend` (attached by the caller), calling
/// `after_frame(world, backend, frame, frames)` after every frame (progress, a
/// [`super::Recorder`]; it is not timed). The scenario's lifecycle (and seed,
/// when given) replace the world's.
///
/// # Errors
/// [`ScenarioError`]s for an invalid scenario; a blast's [`BlastError`] as
/// [`ScenarioError::Blast`].
pub fn run_scenario(
    world: &mut World,
    backend: &mut dyn PhysicsBackend,
    scenario: &Scenario,
    after_frame: &mut dyn FnMut(&World, &dyn PhysicsBackend, usize, usize),
) -> Result<RunReport, ScenarioError> {
    scenario.validate()?;
    world.options.lifecycle = scenario.lifecycle;
    if let Some(seed) = scenario.seed {
        world.options.seed = seed;
    }
    let mut order: Vec<usize> = (0..scenario.blasts.len()).collect();
    order.sort_by(|&a, &b| {
        scenario.blasts[a]
            .time
            .total_cmp(&scenario.blasts[b].time)
            .then(a.cmp(&b))
    });
    let frames = scenario.frames();
    let dt = 1.0 / scenario.fps;
    let mut report = RunReport {
        frames,
        ..RunReport::default()
    };
    let mut samples = Vec::with_capacity(frames);
    let mut next = 0;
    let start_time = world.time();
    for frame in 0..frames {
        let t = Instant::now();
        let now = frame as f64 * dt;
        while next < order.len() && scenario.blasts[order[next]].time <= now + dt * 1e-9 {
            let index = order[next];
            let r = world
                .blast(&scenario.blasts[index].blast(), backend)
                .map_err(|source| ScenarioError::Blast { index, source })?;
            report.blasts.push(r);
            next += 1;
        }
        let step = world.step(dt, backend);
        samples.push(t.elapsed().as_secs_f64() * 1e3);
        report.expired += step.expired;
        report.broken += step.broken;
        report.max_large_seen = report.max_large_seen.max(world.large_dynamic_count());
        after_frame(world, backend, frame + 1, frames);
    }
    let _ = start_time;
    report.pieces = world.pieces().count();
    report.dynamic = world
        .pieces()
        .filter(|p| p.state == super::PieceState::Dynamic)
        .count();
    report.step_ms = StepStats::of(&samples);
    Ok(report)
}
