//! Objects as they come: fracture any mesh node (closed, open, broken, non-manifold, a
//! sheet) into closed fragments, in `solid` or `shell` mode.
//!
//! [`Fracturer::fracture`] needs a closed, consistently oriented surface. Real terrain
//! objects rarely are one, so [`fracture_object`] goes down a ladder of paths and takes
//! the first that gives closed fragments. Every fragment it returns has been checked
//! (closed, consistently oriented, one fan per vertex, no repeated reversed triangle,
//! positive finite volume); one that is not is never returned.
//!
//! **Solid mode** (the paper's: the object is filled):
//! 1. *Direct*: the input as it is. For closed input this is exactly
//!    [`Fracturer::fracture`], same fragments, same bytes.
//! 2. *Repaired*: [`repair`](crate::repair): weld, drop degenerate and duplicate
//!    triangles, glue and orient, fill the holes that can be filled. When the result is
//!    closed it is fractured as one mesh.
//! 3. *Parts*: what repair leaves open is taken component by component:
//!    - closed components are fractured on their own;
//!    - open components that enclose volume (the generalized winding number, see
//!      [`winding`](crate::winding), exceeds ½ somewhere around them) are replaced by the
//!      closed surface of the solid the winding number defines
//!      ([`crate::mesh::isosurface`], to within a grid cell), then fractured;
//!    - open components that enclose nothing (sheets: leaf cards, single walls, roofs
//!      as loose polygons) become plates of the object's thickness
//!      ([`shell`](crate::shell)) so they do not vanish;
//!    - a part whose fragments still come out open (a self-intersecting component, a
//!      plate that folds) falls back to the winding-number closure (solids) or to one
//!      prism per triangle (sheets).
//!
//! **Shell mode** (hollow objects with a wall thickness, the paper's future work): the
//! repaired surface (holes left open: window openings stay openings) is thickened
//! inward by the wall thickness, closed components become hollow shells, sheets become
//! plates; then fractured, with the same per-part fallbacks.
//!
//! Fragments of several parts are concatenated in part order (each part's fragments
//! ordered by cell); bonds are kept within parts.

use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use crate::clip::{FractureError, FractureOptions, Fracturer};
use crate::fragment::{Bond, Fragment, FragmentSet};
use crate::mesh::isosurface::{self, Grid};
use crate::mesh::{Mesh, MeshError, Topology};
use crate::pattern::Pattern;
use crate::placement::Placement;
use crate::repair::union::{union_crossing_components, UnionReport};
use crate::repair::{repair_object, RepairError, RepairOptions, RepairReport};
use crate::shell::{thicken, ShellError, ShellOptions, ShellSide};
use crate::winding::WindingNumber;

/// How an object's volume is understood.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The surface bounds a filled solid (default; buildings, rocks, trunks).
    #[default]
    Solid,
    /// The surface is a wall of the object's thickness (hollow buildings).
    Shell,
}

impl Mode {
    /// `"solid"` or `"shell"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Mode::Solid => "solid",
            Mode::Shell => "shell",
        }
    }
}

/// Options of [`fracture_object`].
#[derive(Clone, Debug)]
pub struct ObjectOptions {
    /// Solid or shell.
    pub mode: Mode,
    /// Wall thickness in shell mode and plate thickness of sheets in both modes, in
    /// metres. `None`: 5 % of the object's mean edge length (thin next to its features,
    /// so the offset does not fold), at least 1e-6 of its size.
    pub thickness: Option<f64>,
    /// Repair open and broken input (on by default). Off: solid mode needs closed input
    /// (else [`ObjectError::NotClosed`]) and shell mode thickens the input as it is.
    pub repair: bool,
    /// Options of the repair. Shell mode never fills holes.
    pub repair_options: RepairOptions,
    /// Grid cells along the longest side of the winding-number closure.
    pub closure_resolution: usize,
    /// Unite crossing closed parts of input that is closed as it comes (off by default,
    /// so closed input gives exactly [`Fracturer::fracture`]'s fragments). Input that
    /// repair closed is always united.
    pub unite_closed_input: bool,
    /// Options of each fracture.
    pub fracture: FractureOptions,
}

impl Default for ObjectOptions {
    fn default() -> Self {
        ObjectOptions {
            mode: Mode::Solid,
            thickness: None,
            repair: true,
            repair_options: RepairOptions::default(),
            closure_resolution: 64,
            unite_closed_input: false,
            fracture: FractureOptions::default(),
        }
    }
}

impl ObjectOptions {
    /// With crossing closed parts of closed input united (see
    /// [`ObjectOptions::unite_closed_input`]).
    #[must_use]
    pub fn with_unite_closed_input(mut self, unite: bool) -> Self {
        self.unite_closed_input = unite;
        self
    }

    /// With this mode.
    #[must_use]
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self
    }

    /// With this wall / plate thickness (metres).
    #[must_use]
    pub fn with_thickness(mut self, thickness: f64) -> Self {
        self.thickness = Some(thickness);
        self
    }

    /// With repair on or off.
    #[must_use]
    pub fn with_repair(mut self, repair: bool) -> Self {
        self.repair = repair;
        self
    }

    /// With these repair options.
    #[must_use]
    pub fn with_repair_options(mut self, options: RepairOptions) -> Self {
        self.repair_options = options;
        self
    }

    /// With this closure grid resolution (cells along the longest side, 4 to 1024).
    #[must_use]
    pub fn with_closure_resolution(mut self, cells: usize) -> Self {
        self.closure_resolution = cells;
        self
    }

    /// With these fracture options.
    #[must_use]
    pub fn with_fracture(mut self, fracture: FractureOptions) -> Self {
        self.fracture = fracture;
        self
    }
}

/// Why an object could not be fractured. Every variant names the object.
#[derive(Debug, thiserror::Error)]
pub enum ObjectError {
    /// The buffers are unusable (empty, NaN, indices out of range).
    #[error("{object}: invalid mesh")]
    Mesh {
        /// The object.
        object: String,
        /// The validation error.
        #[source]
        source: MeshError,
    },
    /// Repair found nothing usable (no triangles left, empty input).
    #[error("{object}: cannot be repaired")]
    Repair {
        /// The object.
        object: String,
        /// Why.
        #[source]
        source: RepairError,
    },
    /// Solid mode without repair on input that is not closed.
    #[error("{object}: not closed and repair is off")]
    NotClosed {
        /// The object.
        object: String,
        /// The cutter's report.
        #[source]
        source: FractureError,
    },
    /// The fracture itself refused (bad placement or options, the object too large for
    /// the blast, a broken pattern).
    #[error("{object}: cannot be fractured")]
    Fracture {
        /// The object.
        object: String,
        /// The cutter's error.
        #[source]
        source: FractureError,
    },
    /// The thickness (given or derived) is not positive and finite.
    #[error("{object}: invalid thickness {value}: must be positive and finite")]
    InvalidThickness {
        /// The object.
        object: String,
        /// The value.
        value: f64,
    },
    /// An option is out of range.
    #[error("{object}: invalid option {name} = {value}")]
    InvalidOption {
        /// The object.
        object: String,
        /// Which option.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// Thickening failed for the whole object (no proper triangle).
    #[error("{object}: cannot be thickened")]
    Shell {
        /// The object.
        object: String,
        /// Why.
        #[source]
        source: ShellError,
    },
}

/// Which path of the ladder gave the fragments (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Path {
    /// The input as it is.
    Direct,
    /// The repaired mesh as one.
    Repaired,
    /// Shell mode: the thickened mesh as one.
    Shell,
    /// Component by component.
    Parts,
}

/// What became of the parts on the `Parts` path, and what was given up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PartCounts {
    /// Closed components fractured as they are (shell mode: thickened components).
    pub closed: usize,
    /// Open components that enclose a volume and closed when their remaining holes
    /// were filled whatever their size or look.
    pub refilled: usize,
    /// Open components replaced by their winding-number solid.
    pub enclosed: usize,
    /// Sheets fractured as plates.
    pub plates: usize,
    /// Parts whose fragments came out open and that were closed by the winding number.
    pub closure_fallbacks: usize,
    /// Parts fractured as one prism per triangle.
    pub prism_fallbacks: usize,
    /// Parts that gave no fragment inside the blast's cells.
    pub empty: usize,
    /// Fragments that were still not closed after every fallback, left out.
    pub open_fragments_dropped: usize,
    /// Parts that failed every path (their fragments left out).
    pub parts_dropped: usize,
}

/// Milliseconds per stage of [`fracture_object`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ObjectTimings {
    /// Repair.
    pub repair: f64,
    /// Winding numbers (closure and the sheet test).
    pub winding: f64,
    /// Uniting crossing closed parts.
    pub union: f64,
    /// Thickening.
    pub shell: f64,
    /// Cutting.
    pub fracture: f64,
    /// Checking the fragments.
    pub check: f64,
    /// All of it.
    pub total: f64,
}

/// What [`fracture_object`] did.
#[derive(Clone, Debug, Serialize)]
pub struct ObjectReport {
    /// The object.
    pub object: String,
    /// The mode.
    pub mode: Mode,
    /// The path that gave the fragments.
    pub path: Path,
    /// The plate / wall thickness used (metres), where one was needed.
    pub thickness: Option<f64>,
    /// The repair, when it ran.
    pub repair: Option<RepairReport>,
    /// Parts on the `Parts` path.
    pub parts: PartCounts,
    /// The union of closed parts that cross each other, when it was formed (solid mode,
    /// after repair closed the object).
    pub union: Option<UnionReport>,
    /// Why crossing closed parts were not united (each then counts on its own).
    pub union_skipped: Option<String>,
    /// Volume of the solid that was fractured (what the fragments add up to).
    pub solid_volume: f64,
    /// Sum of the fragment volumes.
    pub fragment_volume: f64,
    /// Stage times.
    pub timings_ms: ObjectTimings,
}

/// Fragments of one object and the report.
#[derive(Clone, Debug)]
pub struct ObjectFracture {
    /// The fragments (each checked closed and oriented) and their bonds.
    pub set: FragmentSet,
    /// What was done.
    pub report: ObjectReport,
}

/// Fractures the object `name` whatever its surface (see the module docs).
///
/// # Errors
/// [`ObjectError`], each naming the object: unusable buffers, nothing left after
/// repair, solid mode without repair on open input, bad thickness or options, and the
/// cutter's own refusals (placement, options, size against the blast).
pub fn fracture_object(
    fracturer: &mut Fracturer,
    name: &str,
    mesh: &Mesh,
    pattern: &Pattern,
    placement: &Placement,
    options: &ObjectOptions,
) -> Result<ObjectFracture, ObjectError> {
    let start = Instant::now();
    let object = name.to_string();
    if !(4..=1024).contains(&options.closure_resolution) {
        return Err(ObjectError::InvalidOption {
            object,
            name: "closure_resolution",
            value: options.closure_resolution as f64,
        });
    }
    if let Some(t) = options.thickness {
        if !(t.is_finite() && t > 0.0) {
            return Err(ObjectError::InvalidThickness { object, value: t });
        }
    }
    mesh.validate().map_err(|source| ObjectError::Mesh {
        object: object.clone(),
        source,
    })?;
    let mut run = Run {
        fracturer,
        pattern,
        placement,
        options,
        timings: ObjectTimings::default(),
        parts: PartCounts::default(),
        thickness: None,
    };
    let mut report = ObjectReport {
        object: object.clone(),
        mode: options.mode,
        path: Path::Direct,
        thickness: None,
        repair: None,
        parts: PartCounts::default(),
        union: None,
        union_skipped: None,
        solid_volume: 0.0,
        fragment_volume: 0.0,
        timings_ms: ObjectTimings::default(),
    };
    let set = match options.mode {
        Mode::Solid => run.solid(&object, mesh, &mut report)?,
        Mode::Shell => run.shell(&object, mesh, &mut report)?,
    };
    report.parts = run.parts;
    report.thickness = run.thickness;
    report.fragment_volume = set.total_volume();
    run.timings.total = ms(start);
    report.timings_ms = run.timings;
    Ok(ObjectFracture { set, report })
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// Outcome of fracturing one closed candidate.
enum Attempt {
    /// Every fragment closed.
    Closed(FragmentSet, f64),
    /// Some fragment open (or cap failures): try the next path.
    Open,
}

struct Run<'a> {
    fracturer: &'a mut Fracturer,
    pattern: &'a Pattern,
    placement: &'a Placement,
    options: &'a ObjectOptions,
    timings: ObjectTimings,
    parts: PartCounts,
    thickness: Option<f64>,
}

impl Run<'_> {
    /// Fractures `mesh` and checks every fragment independently of the cutter (a
    /// surface repair calls closed can still touch or cross itself geometrically, and
    /// then the cutter's guarantee does not hold). `Err` only for the cutter's refusals
    /// that no other path can fix.
    fn attempt(&mut self, object: &str, mesh: &Mesh) -> Result<Attempt, ObjectError> {
        let t = Instant::now();
        self.fracturer.quiet_not_closed = true;
        let result =
            self.fracturer
                .fracture(mesh, self.pattern, self.placement, &self.options.fracture);
        self.fracturer.quiet_not_closed = false;
        self.fracturer.refused = None;
        self.timings.fracture += ms(t);
        let set = match result {
            Ok(set) => set,
            Err(FractureError::NotClosed { .. } | FractureError::Mesh(_)) => {
                return Ok(Attempt::Open)
            }
            Err(e) => {
                return Err(ObjectError::Fracture {
                    object: object.to_string(),
                    source: e,
                })
            }
        };
        let t = Instant::now();
        let ok =
            self.fracturer.last_stats().cap_failures == 0 && set.fragments.iter().all(is_sound);
        self.timings.check += ms(t);
        if ok {
            Ok(Attempt::Closed(set, mesh.signed_volume()))
        } else {
            Ok(Attempt::Open)
        }
    }

    /// The union of `mesh`'s crossing closed parts (`comps`: the part of every triangle),
    /// fractured; `None` when no parts cross or the union or its fragments failed (the
    /// reason goes into the report).
    fn united(
        &mut self,
        object: &str,
        mesh: &Mesh,
        comps: &[u32],
        report: &mut ObjectReport,
    ) -> Result<Option<FragmentSet>, ObjectError> {
        let t = Instant::now();
        let united = union_crossing_components(mesh, comps);
        self.timings.union += ms(t);
        match united {
            Ok(Some(u)) => {
                if let Attempt::Closed(set, volume) = self.attempt(object, &u.mesh)? {
                    report.solid_volume = volume;
                    report.union = Some(u.report);
                    report.union_skipped = None;
                    return Ok(Some(set));
                }
                report.union_skipped = Some("the union's fragments did not come out closed".into());
            }
            Ok(None) => {}
            Err(e) => report.union_skipped = Some(e.to_string()),
        }
        Ok(None)
    }

    fn thickness_of(&mut self, object: &str, mesh: &Mesh) -> Result<f64, ObjectError> {
        let t = match self.options.thickness {
            Some(t) => t,
            None => auto_thickness(mesh),
        };
        if !(t.is_finite() && t > 0.0) {
            return Err(ObjectError::InvalidThickness {
                object: object.to_string(),
                value: t,
            });
        }
        self.thickness = Some(t);
        Ok(t)
    }

    fn repair(
        &mut self,
        object: &str,
        mesh: &Mesh,
        fill: bool,
        report: &mut ObjectReport,
        open: Option<Topology>,
    ) -> Result<crate::repair::Repaired, ObjectError> {
        let t = Instant::now();
        let mut opts = self.options.repair_options.clone();
        if !fill {
            opts = opts.with_fill_holes(false);
        }
        // Only ever the object's own mesh, which `fracture_object` validated (and `open`,
        // when given, its weld from the direct attempt's refusal).
        let repaired =
            crate::repair::repair_valid_object(object, mesh, &opts, open).map_err(|source| {
                ObjectError::Repair {
                    object: object.to_string(),
                    source,
                }
            })?;
        self.timings.repair += ms(t);
        report.repair = Some(repaired.report.clone());
        Ok(repaired)
    }

    fn solid(
        &mut self,
        object: &str,
        mesh: &Mesh,
        report: &mut ObjectReport,
    ) -> Result<FragmentSet, ObjectError> {
        // 0. On request, closed parts that cross each other: their union, so the overlap
        // counts once (a closed mesh whose parts do not cross goes on as it is).
        if self.options.unite_closed_input {
            if let Some((count, comps)) = Topology::new(mesh).closed_components() {
                if count > 1 {
                    if let Some(set) = self.united(object, mesh, &comps, report)? {
                        report.path = Path::Direct;
                        return Ok(set);
                    }
                }
            }
        }
        // 1. Direct. When repair follows a refusal, the refusal's edge report is not
        // needed. Input of negative volume (wound inside out) would give negative
        // fragments: it goes straight to repair, which reverses it.
        let inside_out = self.options.repair && mesh.signed_volume() < 0.0;
        let t = Instant::now();
        self.fracturer.quiet_not_closed = self.options.repair;
        let direct = (!inside_out).then(|| {
            self.fracturer
                .fracture(mesh, self.pattern, self.placement, &self.options.fracture)
        });
        self.fracturer.quiet_not_closed = false;
        // The refusal's weld of this mesh, for the repair below.
        let open = self.fracturer.refused.take();
        self.timings.fracture += ms(t);
        match direct {
            None => {}
            Some(Ok(set)) => {
                let t = Instant::now();
                let ok = self.fracturer.last_stats().cap_failures == 0
                    && set.fragments.iter().all(is_sound);
                self.timings.check += ms(t);
                if ok {
                    report.path = Path::Direct;
                    report.solid_volume = mesh.signed_volume();
                    return Ok(set);
                }
            }
            Some(Err(e @ FractureError::NotClosed { .. })) if !self.options.repair => {
                return Err(ObjectError::NotClosed {
                    object: object.to_string(),
                    source: e,
                });
            }
            Some(Err(FractureError::NotClosed { .. })) => {}
            Some(Err(e)) => {
                return Err(ObjectError::Fracture {
                    object: object.to_string(),
                    source: e,
                })
            }
        }
        if !self.options.repair {
            // Closed to the cutter but its fragments are not (self-intersection): the
            // parts ladder below still needs the components.
            return self.parts_solid(object, vec![mesh.clone()], report);
        }
        // 2. Repaired, as one.
        let repaired = self.repair(object, mesh, true, report, open)?;
        // The cutter's test of closedness (by position, on its grid) decides: repair's
        // own `closed_after` also asks one fan per vertex, which cutting does not need.
        if repaired.report.boundary_edges_after == 0 && !repaired.report.unchanged {
            if repaired.report.components > 1 {
                let comps = &repaired.triangle_components;
                if let Some(set) = self.united(object, &repaired.mesh, comps, report)? {
                    report.path = Path::Repaired;
                    return Ok(set);
                }
            }
            if let Attempt::Closed(set, volume) = self.attempt(object, &repaired.mesh)? {
                report.path = Path::Repaired;
                report.solid_volume = volume;
                return Ok(set);
            }
        }
        // 3. Parts.
        self.parts_solid(object, repaired.component_meshes(), report)
    }

    fn parts_solid(
        &mut self,
        object: &str,
        components: Vec<Mesh>,
        report: &mut ObjectReport,
    ) -> Result<FragmentSet, ObjectError> {
        report.path = Path::Parts;
        let mut out = Collect::default();
        for comp in components {
            if comp.triangle_count() == 0 {
                continue;
            }
            if Topology::new(&comp).closed_analysis().is_some() {
                if let Attempt::Closed(set, v) = self.attempt(object, &comp)? {
                    self.parts.closed += 1;
                    out.add(set, v, &mut self.parts);
                    continue;
                }
                // Self-intersecting or otherwise uncuttable: its winding-number solid,
                // else (flat: a zero-volume pillow) a plate.
                if let Some((set, v)) = self.closure(object, &comp)? {
                    self.parts.closure_fallbacks += 1;
                    out.add(set, v, &mut self.parts);
                    continue;
                }
                self.plate(object, &comp, ShellSide::Centered, &mut out)?;
                continue;
            }
            // Open: solid or sheet?
            if self.encloses_volume(&comp) {
                // A hole after all: filled whatever its size or look, when that closes it.
                let t = Instant::now();
                let opts = self
                    .options
                    .repair_options
                    .clone()
                    .with_fill_holes(true)
                    .with_fill_sheets(true)
                    .with_max_hole_edges(usize::MAX);
                let refilled = repair_object(object, &comp, &opts);
                self.timings.repair += ms(t);
                if let Ok(r) = refilled {
                    if r.report.boundary_edges_after == 0 {
                        if let Attempt::Closed(set, v) = self.attempt(object, &r.mesh)? {
                            self.parts.refilled += 1;
                            out.add(set, v, &mut self.parts);
                            continue;
                        }
                    }
                }
                if let Some((set, v)) = self.closure(object, &comp)? {
                    self.parts.enclosed += 1;
                    out.add(set, v, &mut self.parts);
                    continue;
                }
            }
            self.plate(object, &comp, ShellSide::Centered, &mut out)?;
        }
        report.solid_volume = out.volume;
        Ok(out.set)
    }

    fn shell(
        &mut self,
        object: &str,
        mesh: &Mesh,
        report: &mut ObjectReport,
    ) -> Result<FragmentSet, ObjectError> {
        let (surface, components) = if self.options.repair {
            let r = self.repair(object, mesh, false, report, None)?;
            let components = r.component_meshes();
            (r.mesh, components)
        } else {
            (mesh.clone(), vec![mesh.clone()])
        };
        let thickness = self.thickness_of(object, &surface)?;
        let opts = ShellOptions::default().with_side(ShellSide::Inward);
        let t = Instant::now();
        let thick = thicken(&surface, thickness, &opts);
        self.timings.shell += ms(t);
        match thick {
            Ok(thick) => {
                if let Attempt::Closed(set, v) = self.attempt(object, &thick)? {
                    report.path = Path::Shell;
                    report.solid_volume = v;
                    return Ok(set);
                }
            }
            Err(ShellError::NoSurface) => {
                return Err(ObjectError::Shell {
                    object: object.to_string(),
                    source: ShellError::NoSurface,
                })
            }
            Err(_) => {}
        }
        report.path = Path::Parts;
        let mut out = Collect::default();
        for comp in components {
            if comp.triangle_count() == 0 {
                continue;
            }
            self.plate(object, &comp, ShellSide::Inward, &mut out)?;
        }
        report.solid_volume = out.volume;
        Ok(out.set)
    }

    /// A sheet (or a shell-mode component) thickened and fractured; one prism per
    /// triangle when the plate's fragments come out open.
    fn plate(
        &mut self,
        object: &str,
        comp: &Mesh,
        side: ShellSide,
        out: &mut Collect,
    ) -> Result<(), ObjectError> {
        let thickness = self.thickness_of(object, comp)?;
        let opts = ShellOptions::default().with_side(side);
        let t = Instant::now();
        let thick = thicken(comp, thickness, &opts);
        self.timings.shell += ms(t);
        if let Ok(thick) = thick {
            if let Attempt::Closed(set, v) = self.attempt(object, &thick)? {
                if side == ShellSide::Inward && self.options.mode == Mode::Shell {
                    self.parts.closed += 1;
                } else {
                    self.parts.plates += 1;
                }
                out.add(set, v, &mut self.parts);
                return Ok(());
            }
        }
        // One prism per triangle: each closed and convex, so it always cuts cleanly.
        self.parts.prism_fallbacks += 1;
        let mut any = false;
        for t in 0..comp.triangle_count() {
            let tri = single_triangle(comp, t);
            let s = Instant::now();
            let prism = thicken(&tri, thickness, &opts);
            self.timings.shell += ms(s);
            let Ok(prism) = prism else { continue };
            match self.attempt(object, &prism)? {
                Attempt::Closed(set, v) => {
                    any = true;
                    out.add(set, v, &mut self.parts);
                }
                Attempt::Open => self.parts.open_fragments_dropped += 1,
            }
        }
        if !any {
            self.parts.parts_dropped += 1;
        }
        Ok(())
    }

    /// True when `comp` wraps a volume: just behind and just in front of its triangles
    /// (at up to 64 of them, spread over the mesh) the winding number is near 1 on one
    /// side and 0 on the other, as for a scan with a hole; for a sheet (a leaf card, a
    /// wall) it is near ±½ on both. The jump across the surface is 1 either way; the
    /// side that reaches 1 is what tells them apart.
    fn encloses_volume(&mut self, comp: &Mesh) -> bool {
        let t = Instant::now();
        let result = (|| {
            let wn = WindingNumber::new(comp).ok()?;
            let (lo, hi) = comp.bounds()?;
            let eps = 1e-4 * (hi - lo).length();
            let n = comp.triangle_count();
            let stride = n.div_ceil(64).max(1);
            let mut points = Vec::new();
            for tri in (0..n).step_by(stride) {
                let [a, b, c] = comp.triangle(tri);
                let normal = (b - a).cross(c - a);
                let len = normal.length();
                if !(len > 0.0 && len.is_finite()) {
                    continue;
                }
                let centre = (a + b + c) / 3.0;
                let offset = normal / len * eps;
                points.push(centre - offset);
                points.push(centre + offset);
            }
            if points.is_empty() {
                return Some(false);
            }
            let values = wn.at_many(&points);
            let wrapped = values
                .chunks_exact(2)
                .filter(|w| w[0].abs().max(w[1].abs()) > 0.75)
                .count();
            Some(2 * wrapped >= values.len() / 2)
        })()
        .unwrap_or(false);
        self.timings.winding += ms(t);
        result
    }

    /// The closed surface of the solid `comp`'s winding number defines, fractured.
    /// `None` when that solid is empty at the grid's resolution or its fragments are
    /// not closed either.
    fn closure(
        &mut self,
        object: &str,
        comp: &Mesh,
    ) -> Result<Option<(FragmentSet, f64)>, ObjectError> {
        let t = Instant::now();
        let closed = (|| {
            let wn = WindingNumber::new(comp).ok()?;
            let (lo, hi) = comp.bounds()?;
            let grid = Grid::around(lo, hi, self.options.closure_resolution);
            let values = wn.at_many(&grid_points(&grid));
            let surface = isosurface::extract(&grid, &values, 0.5);
            (surface.triangle_count() > 0).then_some(surface)
        })();
        self.timings.winding += ms(t);
        let Some(surface) = closed else {
            return Ok(None);
        };

        match self.attempt(object, &surface)? {
            Attempt::Closed(set, v) => Ok(Some((set, v))),
            Attempt::Open => Ok(None),
        }
    }
}

/// Every grid point, x fastest (the order [`isosurface::extract`] reads values in).
fn grid_points(grid: &Grid) -> Vec<DVec3> {
    let [nx, ny, nz] = grid.dims;
    let mut points = Vec::with_capacity(grid.len());
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                points.push(grid.point(i, j, k));
            }
        }
    }
    points
}

/// Triangle `t` of `mesh` as a mesh of its own, with its attributes.
fn single_triangle(mesh: &Mesh, t: usize) -> Mesh {
    let corners = mesh.indices[t].map(|i| i as usize);
    Mesh {
        positions: corners.iter().map(|&i| mesh.positions[i]).collect(),
        normals: mesh
            .normals
            .as_ref()
            .map(|n| corners.iter().map(|&i| n[i]).collect()),
        uvs: mesh
            .uvs
            .as_ref()
            .map(|u| corners.iter().map(|&i| u[i]).collect()),
        indices: vec![[0, 1, 2]],
        surfaces: vec![mesh.surfaces[t]],
        materials: mesh.materials.clone(),
    }
}

/// 5 % of the mean edge length, at least 1e-6 of the bounding box diagonal.
fn auto_thickness(mesh: &Mesh) -> f64 {
    let mut sum = 0.0;
    let mut count = 0usize;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle(t);
        sum += a.distance(b) + b.distance(c) + c.distance(a);
        count += 3;
    }
    let size = mesh
        .bounds()
        .map_or(0.0, |(lo, hi): (DVec3, DVec3)| (hi - lo).length());
    if count == 0 {
        return 1e-6 * size;
    }
    (0.05 * sum / count as f64).max(1e-6 * size)
}

/// A fragment fit to hand out: positive finite volume; by exact position, every edge
/// used once each way, every vertex one fan, no repeated corner, no pair of reversed
/// triangles.
fn is_sound(f: &Fragment) -> bool {
    if !(f.mass.volume.is_finite() && f.mass.volume > 0.0) {
        return false;
    }
    let topo = Topology::new(&f.mesh);
    // Closed, oriented, one fan per vertex, and no two triangles on the same corners.
    crate::repair::check::is_closed_manifold(&topo.triangles, topo.welded_positions.len())
}

/// Fragment sets of several parts, concatenated.
#[derive(Default)]
struct Collect {
    set: FragmentSet,
    volume: f64,
}

impl Collect {
    fn add(&mut self, set: FragmentSet, volume: f64, parts: &mut PartCounts) {
        if set.fragments.is_empty() {
            parts.empty += 1;
            return;
        }
        let base = self.set.fragments.len() as u32;
        self.volume += volume;
        self.set.fragments.extend(set.fragments);
        self.set.bonds.extend(set.bonds.into_iter().map(|b| Bond {
            a: b.a + base,
            b: b.b + base,
            area: b.area,
        }));
    }
}
