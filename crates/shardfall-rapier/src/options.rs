//! [`RapierOptions`]: how [`crate::RapierBackend`] sets up its world.

use glam::DVec3;

/// Settings of a [`crate::RapierBackend`], fixed at construction.
///
/// Build it from [`RapierOptions::default`] and change the fields you need:
///
/// ```
/// let mut options = shardfall_rapier::RapierOptions::default();
/// options.up = glam::DVec3::Z;
/// options.substeps = 2;
/// let backend = shardfall_rapier::RapierBackend::new(options);
/// # let _ = backend;
/// ```
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct RapierOptions {
    /// The up axis; gravity pulls against it. Default `+Y` (glTF). Normalized on use; a
    /// zero or non-finite axis means `+Y`.
    pub up: DVec3,
    /// Gravitational acceleration, m/s², along `-up`. Default `9.81`.
    pub gravity: f64,
    /// Rapier steps per [`shardfall::backend::PhysicsBackend::step`] call, each of
    /// `dt / substeps`. Default `1`; raise it for tall stacks or fast debris.
    pub substeps: u32,
    /// Rapier solver iterations per step. Default `4` (Rapier's default).
    pub solver_iterations: usize,
    /// Friction coefficient of every collider. Default `0.7` (concrete on concrete).
    pub friction: f64,
    /// Restitution coefficient of every collider. Default `0.1`.
    pub restitution: f64,
    /// Linear speed, m/s, below which a body may fall asleep. Default `0.05` (Rapier's).
    ///
    /// Rapier puts a whole island (bodies linked by contacts) to sleep at once, when each
    /// has moved less than this per step (farthest point, solver corrections included) for
    /// [`Self::time_until_sleep`]. In a pile of fracture pieces a few slivers jitter in place
    /// for ever, so the backend also counts as at rest a body that has stayed within
    /// `sleep_linear_threshold · time_until_sleep` (2.5 cm by default) of one spot for
    /// `time_until_sleep`, and a debris body past [`Self::debris_settle_time`] within ten
    /// times that.
    pub sleep_linear_threshold: f64,
    /// Angular speed, rad/s, below which a body may fall asleep. Default `0.5` (Rapier's).
    /// Rapier 0.36 applies it only to bodies without a collider; the spin of the others
    /// counts through the motion of their farthest point.
    pub sleep_angular_threshold: f64,
    /// Seconds a body must stay below both thresholds before it sleeps. Default `0.5`.
    pub time_until_sleep: f64,
    /// Give a non-debris piece that is far from convex a convex decomposition (V-HACD)
    /// instead of its convex hull. Default `true`.
    pub decomposition: bool,
    /// A piece is "far from convex" when its hull volume exceeds its mesh volume by this
    /// factor. Default `1.5`.
    pub decomposition_hull_ratio: f64,
    /// V-HACD voxel resolution; its cost grows with the cube. Default `32`.
    pub decomposition_resolution: u32,
    /// Most convex parts a decomposition may produce. Default `16`.
    pub decomposition_max_parts: u32,
    /// Pieces with more triangles than this keep their hull (bounds the decomposition's
    /// cost). Default `4096`.
    pub decomposition_max_triangles: usize,
    /// Continuous collision detection for dynamic bodies whose bounding radius is below this,
    /// in metres (small fast debris tunnels through thin walls otherwise); `0` turns CCD off.
    /// It costs only while such a body moves fast. Default `0.25`.
    pub ccd_max_radius: f64,
    /// Least distance, in metres, at which Rapier starts making (speculative) contacts.
    /// Default `0.02` (Rapier's). Each step the backend raises it to what the fastest awake
    /// body travels in that step (gravity included, plus 10 %), up to
    /// [`Self::max_prediction_distance`]: a fast body gets its contacts before it reaches
    /// what it hits instead of sinking in (with a fixed `0.02`, a box dropped from 5 m sank
    /// 9 cm into the ground at 60 Hz), and resting or slow scenes pay only for `0.02` (a
    /// fixed `0.2` made every step of a debris pile about 2.8 times dearer).
    pub prediction_distance: f64,
    /// Most prediction distance, in metres, however fast bodies move. Default `0.2`: covers
    /// 12 m/s at 60 Hz per substep (a 7 m fall); faster bodies rely on CCD
    /// ([`Self::ccd_max_radius`]) or more [`Self::substeps`].
    pub max_prediction_distance: f64,
    /// Seconds after which a debris body that is still awake is settled: while it touches
    /// anything it is strongly damped (20/s, linear and angular), and it counts as at rest
    /// within ten times the usual sleep neighbourhood (see [`Self::sleep_linear_threshold`]),
    /// so a pile with a few pieces that keep rocking or spinning still falls asleep. Debris in
    /// flight is not damped; non-debris bodies never get this. Default `3.0`.
    pub debris_settle_time: f64,
    /// The same for the other (large) pieces, seconds: one awake this long that only
    /// creeps (farthest point slower than 0.5 m/s; a solver's creep in a pile of fracture
    /// pieces, a few centimetres a second for ever) is settled like late debris; one still
    /// sliding or rolling faster is left alone. Default `6.0`.
    pub settle_time: f64,
    /// Seconds a dynamic body must stay still (no point of it more than 10 cm from where it
    /// was) before it is frozen: made a fixed body until a
    /// blast pushes it, it is moved, a body near it is removed or moved, or a body touching
    /// it moves faster than 2 m/s (an impact). It still reads as a dynamic body asleep. Rapier sleeps
    /// whole islands, and a pile of fracture pieces always has a body that jitters, so
    /// piles otherwise stay awake. Default `2.0`; `0` turns freezing off.
    pub freeze_after: f64,
    /// How far, in metres, a ground tile's solid reaches below its surface (see
    /// [`shardfall::backend::PhysicsBackend::add_ground`]): each ground triangle becomes a
    /// prism this deep, so a piece pushed into the terrain is pushed back up instead of
    /// through. Default `2.0`; non-positive or non-finite means the default.
    pub ground_thickness: f64,
    /// Whether debris bodies ([`shardfall::backend::DynamicBody::debris`]: leaves, pieces
    /// broken for the lifecycle budget) collide with each other. Default `false`: they
    /// collide with the ground, static pieces and large pieces only, so a cloud of hundreds
    /// of short-lived pieces costs about what its contacts with the world cost, not the
    /// square of its size.
    pub debris_collides_with_debris: bool,
    /// Keep pairs whose colliders overlap when a body is added out of contact until they
    /// come apart (see the crate docs). Default `true`.
    pub ignore_initial_overlaps: bool,
}

impl Default for RapierOptions {
    fn default() -> Self {
        RapierOptions {
            up: DVec3::Y,
            gravity: 9.81,
            substeps: 1,
            solver_iterations: 4,
            friction: 0.7,
            restitution: 0.1,
            sleep_linear_threshold: 0.05,
            sleep_angular_threshold: 0.5,
            time_until_sleep: 0.5,
            decomposition: true,
            decomposition_hull_ratio: 1.5,
            decomposition_resolution: 32,
            decomposition_max_parts: 16,
            decomposition_max_triangles: 4096,
            ccd_max_radius: 0.25,
            prediction_distance: 0.02,
            max_prediction_distance: 0.2,
            debris_settle_time: 3.0,
            settle_time: 6.0,
            freeze_after: 2.0,
            ground_thickness: 2.0,
            debris_collides_with_debris: false,
            ignore_initial_overlaps: true,
        }
    }
}
