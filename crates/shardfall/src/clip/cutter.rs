//! The public face of the cutter: options, errors, the reusable [`Fracturer`].

use super::complex::{fingerprint, Complex};
use super::complex::{BOX_UNITS, GRID};
use super::crew::Crew;
use super::cut::Cut;
use crate::fragment::FragmentSet;
use crate::math::exact::Coord;
use crate::mesh::Topology;
use crate::mesh::{Mesh, MeshError};
use crate::pattern::{Pattern, PatternError};
use crate::placement::Placement;

/// Options of [`Fracturer::fracture`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct FractureOptions {
    /// Density in kg/m³ used for fragment mass and inertia. Default 1 (mass = volume).
    pub density: f64,
    /// Metres per UV unit of the planar projection on caps. Default 1.
    pub uv_scale: f64,
    /// Cut on rayon's thread pool: the triangles split in contiguous runs, the caps'
    /// triangulations and the fragments' assembly shared out, all merged in the
    /// sequential order, so the output is the same, bit for bit. Default `false` (the
    /// calling thread only: engines that schedule their own threads keep control).
    /// Without the `parallel` feature (default on) this is ignored.
    ///
    /// For the length of a call the pool's other threads stay awake. Called from a
    /// thread of the pool, the cut runs on it; called from outside, it is handed to a
    /// pool thread and the caller waits, which costs a wake-up on each side. A program
    /// that fractures from its main loop can make that thread one of the pool's with
    /// rayon's `ThreadPoolBuilder::use_current_thread` (as the `fracture_timing` example
    /// does).
    pub parallel: bool,
}

impl Default for FractureOptions {
    fn default() -> Self {
        FractureOptions {
            density: 1.0,
            uv_scale: 1.0,
            parallel: false,
        }
    }
}

impl FractureOptions {
    /// These options with another density.
    #[must_use]
    pub fn with_density(mut self, density: f64) -> Self {
        self.density = density;
        self
    }

    /// These options with the parallel cut on or off (see [`FractureOptions::parallel`]).
    #[must_use]
    pub fn with_parallel(mut self, parallel: bool) -> Self {
        self.parallel = parallel;
        self
    }
}

/// Counters of the last fracture, for reports and benchmarks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FractureStats {
    /// Cells that received at least one piece.
    pub cells_touched: usize,
    /// Triangles copied whole into one cell.
    pub triangles_whole: usize,
    /// Triangles that crossed cell faces and were clipped.
    pub triangles_clipped: usize,
    /// Cap faces built.
    pub caps: usize,
    /// Caps that needed the fallback triangulation.
    pub cap_fallbacks: usize,
    /// Caps whose boundary did not close (self-intersecting input); their fragments are
    /// reported as not closed.
    pub cap_failures: usize,
    /// Triangles with repeated corners dropped from the input.
    pub degenerate_dropped: usize,
    /// Triangles dropped because they come in exactly reversed pairs (a face and its
    /// reverse on the same vertices bound no volume).
    pub reversed_pairs_dropped: usize,
    /// Closed pieces dropped because their volume is below the rounding error of its own
    /// sum (both sides of a cut through self-overlapping input, coinciding): such a
    /// piece has no orientation or mass to hand out.
    pub dust_dropped: usize,
}

/// Why a fracture could not be done.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FractureError {
    /// The mesh failed validation (NaN, bad index, empty...).
    #[error("invalid mesh: {0}")]
    Mesh(#[from] MeshError),
    /// The mesh is not a closed 2-manifold, so it has no inside to fill the caps with.
    #[error(
        "mesh is not closed: {boundary_edges} boundary edges, {non_manifold_edges} non-manifold \
         edges, {inconsistent_edges} edges with inconsistent winding (repair it first)"
    )]
    NotClosed {
        /// Edges used by one triangle only.
        boundary_edges: usize,
        /// Edges used by more than two triangles.
        non_manifold_edges: usize,
        /// Edges whose two triangles run the same way.
        inconsistent_edges: usize,
    },
    /// The pattern failed validation.
    #[error("invalid pattern: {0}")]
    Pattern(#[from] PatternError),
    /// Scale not positive and finite, or rotation not a unit quaternion.
    #[error("invalid placement: scale {scale}, the scale must be positive and finite and the rotation a unit quaternion")]
    InvalidPlacement {
        /// The scale given.
        scale: f64,
    },
    /// Density or UV scale not positive and finite.
    #[error("invalid option {name} = {value}: must be positive and finite")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The mesh reaches further from the impact than the exact grid can hold.
    #[error(
        "mesh extends {extent:.3e} blast radii from the impact, more than the {limit:.1e} the \
         exact cutter supports; fracture a part of it or use a larger radius"
    )]
    ExtentTooLarge {
        /// Furthest vertex, in blast radii.
        extent: f64,
        /// The supported limit.
        limit: f64,
    },
    /// The blast radius is so large next to the mesh that the exact grid (its step is the
    /// radius / 2^24) merges the mesh's vertices: the mesh spans fewer than 2^10 steps.
    #[error(
        "blast radius {radius:.3e} is too large for this mesh ({size:.3e} across): the exact \
         grid's step (radius / 2^24 = {step:.3e}) merges its vertices; use a radius below \
         {limit:.3e}"
    )]
    RadiusTooLarge {
        /// The blast radius (the placement's scale).
        radius: f64,
        /// The mesh's bounding-box diagonal.
        size: f64,
        /// The grid step in mesh units.
        step: f64,
        /// The largest radius for which the mesh spans 2^10 grid steps.
        limit: f64,
    },
    /// A configuration the symbolic perturbation cannot break (e.g. four co-circular sites
    /// making three planes of one cell share a line). Pick another pattern or seed.
    #[error("degenerate pattern: {0}")]
    DegeneratePattern(String),
    /// More triangles (or clipped pieces) than one fracture numbers.
    #[error("{triangles} triangles, more than the {limit} one fracture handles; fracture the mesh in parts")]
    TooLarge {
        /// Triangles (or clipped pieces) found.
        triangles: usize,
        /// The supported limit.
        limit: usize,
    },
    /// A broken internal invariant: a bug, please report it with the input.
    #[error("internal error (a bug): {0}")]
    Internal(String),
}

/// Most complexes a [`Fracturer`] keeps (a pattern library's worth).
const COMPLEX_CACHE: usize = 16;

/// A reusable cutter: keeps the exact cell complexes of the patterns it used last (up to
/// 16, least recently used dropped first) and its scratch buffers between calls (like
/// lyon's tessellators).
///
/// Two entry points give the same output: [`Fracturer::fracture`] takes a plain mesh and
/// validates and analyses it on every call; [`Fracturer::fracture_prepared`] takes a
/// [`PreparedMesh`] that did that work once (the mesh-side counterpart of
/// [`Fracturer::prepare`], which does the pattern side).
#[derive(Default)]
pub struct Fracturer {
    stats: FractureStats,
    /// Most recently used last.
    complexes: Vec<std::sync::Arc<Complex>>,
    /// Cutting and assembly buffers, reused between calls.
    buffers: super::cut::Buffers,
    assembly: super::assemble::Scratch,
    /// Skip the edge report of a `NotClosed` error (its counts are then zero): callers
    /// that only test closedness on the way to repairing (`object`) do not pay for it.
    pub(crate) quiet_not_closed: bool,
    /// After a quiet `NotClosed` refusal whose grid weld merged only vertices at equal
    /// positions: that weld, which is then exactly [`Topology::new`]'s (same ids in order
    /// of first appearance, positions with −0 as +0), so repair need not weld again.
    pub(crate) refused: Option<Topology>,
}

impl std::fmt::Debug for Fracturer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fracturer")
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl Fracturer {
    /// A new cutter with empty caches.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters of the last call.
    #[must_use]
    pub fn last_stats(&self) -> &FractureStats {
        &self.stats
    }

    /// Builds (or takes from the cache) the exact complex of `pattern`. Fracturing calls
    /// this itself; call it ahead of time to keep the first blast as fast as the others.
    pub fn prepare(&mut self, pattern: &Pattern) -> Result<(), FractureError> {
        self.complex_for(pattern).map(|_| ())
    }

    fn complex_for(&mut self, pattern: &Pattern) -> Result<std::sync::Arc<Complex>, FractureError> {
        let fp = fingerprint(pattern);
        if let Some(i) = self.complexes.iter().position(|c| c.fingerprint == fp) {
            let c = self.complexes.remove(i);
            self.complexes.push(c.clone());
            return Ok(c);
        }
        let c = std::sync::Arc::new(Complex::build(pattern)?);
        if self.complexes.len() >= COMPLEX_CACHE {
            self.complexes.remove(0);
        }
        self.complexes.push(c.clone());
        Ok(c)
    }

    /// Cuts `mesh` by every cell of `pattern` (placed by `placement`) that it touches.
    ///
    /// The mesh must be a closed, consistently oriented 2-manifold once vertices are welded
    /// by position. Each fragment is one connected piece of the mesh's volume inside one
    /// cell; together they fill the mesh exactly, and neighbours share their cut vertices
    /// bit for bit. Orientation is taken as given: a component wound inside out (negative
    /// volume, inside no other) gives fragments of negative volume;
    /// [`repair_object`](crate::repair::repair_object) (and so
    /// [`fracture_object`](crate::object::fracture_object)) reverses such components first.
    ///
    /// This is the one-shot cut: it validates the mesh and analyses its topology on every
    /// call. To blast one mesh many times, prepare it once with [`PreparedMesh::new`] and
    /// call [`Fracturer::fracture_prepared`], which gives the same output without that work.
    pub fn fracture(
        &mut self,
        mesh: &Mesh,
        pattern: &Pattern,
        placement: &Placement,
        options: &FractureOptions,
    ) -> Result<FragmentSet, FractureError> {
        super::crew::awake(options.parallel, |crew| {
            self.fracture_here(mesh, pattern, placement, options, crew)
        })
    }

    /// [`Fracturer::fracture`] on this thread, its stages shared with `crew`.
    fn fracture_here(
        &mut self,
        mesh: &Mesh,
        pattern: &Pattern,
        placement: &Placement,
        options: &FractureOptions,
        crew: &Crew,
    ) -> Result<FragmentSet, FractureError> {
        check_inputs(placement, options)?;
        let t0 = std::time::Instant::now();
        mesh.validate()?;
        let t1 = std::time::Instant::now();
        self.refused = None;
        let (grid, topo) = weld_on_grid(mesh, placement)?;
        check_resolution(mesh, &topo, placement)?;
        // The one-pass test; the full report (slower) only to explain a failure.
        let Some(analysis) = topo.closed_analysis() else {
            if self.quiet_not_closed {
                let exact = mesh
                    .positions
                    .iter()
                    .zip(&topo.weld)
                    .all(|(p, &w)| topo.welded_positions[w as usize] == *p);
                if exact {
                    let mut topo = topo;
                    for p in &mut topo.welded_positions {
                        *p += glam::DVec3::ZERO;
                    }
                    self.refused = Some(topo);
                }
                return Err(FractureError::NotClosed {
                    boundary_edges: 0,
                    non_manifold_edges: 0,
                    inconsistent_edges: 0,
                });
            }
            let report = topo.edge_report();
            return Err(FractureError::NotClosed {
                boundary_edges: report.boundary_edges,
                non_manifold_edges: report.non_manifold_edges,
                inconsistent_edges: report.inconsistent_edges,
            });
        };
        let t2 = std::time::Instant::now();
        let complex = self.complex_for(pattern)?;
        let closed = Closed::of(mesh, &topo, analysis);
        self.cut(
            &complex,
            mesh,
            &topo,
            &closed,
            grid,
            placement,
            options,
            crew,
            [t0, t1, t2],
        )
    }

    /// [`Fracturer::fracture`] of a prepared mesh's copy ([`PreparedMesh::mesh`]): the
    /// same fragments, bonds and stats, bit for bit, without validating the mesh or
    /// analysing its closedness again.
    ///
    /// What remains per call is what depends on the placement: the snapping to the exact
    /// grid (and a check that it welds no vertices that differ in position), the cut, the
    /// caps and the assembly. When the snapping does weld distinct positions (vertices
    /// closer than 2^-24 blast radii), or the mesh was not closed by exact position, or the
    /// mesh reaches too far, the call does what [`Fracturer::fracture`] does on
    /// [`PreparedMesh::mesh`], errors included.
    pub fn fracture_prepared(
        &mut self,
        prepared: &PreparedMesh,
        pattern: &Pattern,
        placement: &Placement,
        options: &FractureOptions,
    ) -> Result<FragmentSet, FractureError> {
        super::crew::awake(options.parallel, |crew| {
            self.fracture_prepared_here(prepared, pattern, placement, options, crew)
        })
    }

    /// [`Fracturer::fracture_prepared`] on this thread, its stages shared with `crew`.
    fn fracture_prepared_here(
        &mut self,
        prepared: &PreparedMesh,
        pattern: &Pattern,
        placement: &Placement,
        options: &FractureOptions,
        crew: &Crew,
    ) -> Result<FragmentSet, FractureError> {
        check_inputs(placement, options)?;
        let t0 = std::time::Instant::now();
        // Vertices this far apart in grid units cannot round to one grid point (each moves
        // by at most √3/2 < 1).
        let apart = prepared.separation / placement.scale * GRID >= 4.0;
        let Some((closed, grid)) = prepared.closed.as_ref().and_then(|closed| {
            snap_welded(&prepared.topo.welded_positions, placement, apart, crew)
                .map(|grid| (closed, grid))
        }) else {
            return self.fracture_here(&prepared.mesh, pattern, placement, options, crew);
        };
        let t1 = std::time::Instant::now();
        let complex = self.complex_for(pattern)?;
        self.cut(
            &complex,
            &prepared.mesh,
            &prepared.topo,
            closed,
            grid,
            placement,
            options,
            crew,
            [t0, t0, t1],
        )
    }

    /// The cut proper, shared by both entry points: the mesh is valid and closed on the
    /// grid, `topo` is its weld on the grid.
    #[allow(clippy::too_many_arguments)]
    fn cut(
        &mut self,
        complex: &Complex,
        mesh: &Mesh,
        topo: &Topology,
        closed: &Closed,
        grid: Vec<Coord>,
        placement: &Placement,
        options: &FractureOptions,
        crew: &Crew,
        [t0, t1, t2]: [std::time::Instant; 3],
    ) -> Result<FragmentSet, FractureError> {
        let corners = closed.corners.as_deref().unwrap_or(&mesh.indices);
        let components = (closed.count, &closed.comp_of_tri[..], corners);
        let mut cut = Cut::new(
            complex,
            mesh,
            topo,
            components,
            grid,
            placement,
            options,
            crew,
            &mut self.buffers,
        )?;
        cut.reversed_dropped = closed.reversed;
        let t3 = std::time::Instant::now();
        cut.run()?;
        let t4 = std::time::Instant::now();
        let profile = cut.profile;
        let (set, stats) = cut.finish(&mut self.assembly, &mut self.buffers)?;
        if profile {
            let ms = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f64() * 1e3;
            let t5 = std::time::Instant::now();
            eprintln!(
                "validate {:.2} topo {:.2} setup {:.2} cut {:.2} caps+assemble {:.2}",
                ms(t0, t1),
                ms(t1, t2),
                ms(t2, t3),
                ms(t3, t4),
                ms(t4, t5)
            );
        }
        self.stats = stats;
        Ok(set)
    }
}

/// Fewest grid steps a mesh whose grid weld merges distinct positions must span: below
/// that the radius, not the mesh, is at fault (see [`FractureError::RadiusTooLarge`]).
const MIN_GRID_SPAN: f64 = 1024.0;

/// Refuses a blast radius so large that the grid weld (`topo`, of `mesh` under
/// `placement`) merged distinct positions of a mesh spanning fewer than
/// [`MIN_GRID_SPAN`] grid steps: what is left of it on the grid is not the mesh. (A
/// larger mesh whose close vertices merge goes on: its closedness on the grid decides.)
fn check_resolution(
    mesh: &Mesh,
    topo: &Topology,
    placement: &Placement,
) -> Result<(), FractureError> {
    let Some((lo, hi)) = mesh.bounds() else {
        return Ok(());
    };
    let size = (hi - lo).length();
    let step = placement.scale / GRID;
    if size >= MIN_GRID_SPAN * step {
        return Ok(());
    }
    let merged = mesh
        .positions
        .iter()
        .zip(&topo.weld)
        .any(|(p, &w)| topo.welded_positions[w as usize] != *p);
    if !merged {
        return Ok(());
    }
    Err(FractureError::RadiusTooLarge {
        radius: placement.scale,
        size,
        step,
        limit: size * GRID / MIN_GRID_SPAN,
    })
}

/// The placement and option checks both entry points start with.
fn check_inputs(placement: &Placement, options: &FractureOptions) -> Result<(), FractureError> {
    if !placement.is_valid() {
        return Err(FractureError::InvalidPlacement {
            scale: placement.scale,
        });
    }
    for (name, value) in [("density", options.density), ("uv_scale", options.uv_scale)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(FractureError::InvalidOption { name, value });
        }
    }
    Ok(())
}

/// The components of a closed welded mesh, as the cut takes them: cavities joined to
/// their hosts, one triangle of each reversed pair marked dropped.
#[derive(Clone)]
struct Closed {
    count: usize,
    comp_of_tri: Vec<u32>,
    reversed: usize,
    /// The triangles' corners with each input vertex replaced by the first one welded to
    /// it that carries the same attributes (see [`shared_corners`]); `None` when that
    /// changes nothing.
    corners: Option<Vec<[u32; 3]>>,
}

impl std::fmt::Debug for Closed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Closed")
            .field("components", &self.count)
            .field("reversed_pairs", &self.reversed)
            .finish_non_exhaustive()
    }
}

impl Closed {
    fn of(mesh: &Mesh, topo: &Topology, analysis: crate::mesh::ClosedAnalysis) -> Closed {
        let mut comp_of_tri = analysis.component;
        for &t in &analysis.reversed_pairs {
            comp_of_tri[t as usize] = super::cut::DROPPED;
        }
        let count = group_cavities(topo, &mut comp_of_tri, analysis.count);
        Closed {
            count,
            comp_of_tri,
            reversed: analysis.reversed_pairs.len(),
            corners: shared_corners(mesh, topo),
        }
    }
}

/// The triangles' corners with every input vertex replaced by the first input vertex
/// welded to it (its lowest index) when the two carry the same normal and UV bits, or
/// `None` when no corner changes. Such vertices are one point of the surface with one set
/// of attributes (an STL's three fresh vertices per triangle, say): the fragments then
/// share one output vertex there, as they share the input's own shared vertices.
fn shared_corners(mesh: &Mesh, topo: &Topology) -> Option<Vec<[u32; 3]>> {
    if topo.welded_positions.len() == mesh.positions.len() {
        return None;
    }
    let same =
        |a: usize, b: usize| {
            let normals = mesh.normals.as_deref().is_none_or(|n| {
                n[a].to_array().map(f32::to_bits) == n[b].to_array().map(f32::to_bits)
            });
            let uvs = mesh.uvs.as_deref().is_none_or(|u| {
                u[a].to_array().map(f32::to_bits) == u[b].to_array().map(f32::to_bits)
            });
            normals && uvs
        };
    let mut first = vec![u32::MAX; topo.welded_positions.len()];
    let mut changed = false;
    let canon: Vec<u32> = topo
        .weld
        .iter()
        .enumerate()
        .map(|(o, &w)| {
            let f = &mut first[w as usize];
            if *f == u32::MAX {
                *f = o as u32;
                o as u32
            } else if same(*f as usize, o) {
                changed = true;
                *f
            } else {
                o as u32
            }
        })
        .collect();
    changed.then(|| {
        mesh.indices
            .iter()
            .map(|t| t.map(|o| canon[o as usize]))
            .collect()
    })
}

/// A mesh made ready to be fractured many times (an object loaded once and blasted
/// again and again): validated, laid out for the cut, its vertices welded by exact
/// position, its closedness and components analysed.
///
/// Holds its own copy of the mesh ([`PreparedMesh::mesh`]), the same surface with its
/// triangles in a spatial (Morton) order and its vertices numbered by first use: the
/// cut's passes over a cell's triangles then walk memory in order, which is worth a
/// fifth of the time on a mesh whose own order jumps about.
///
/// [`Fracturer::fracture_prepared`] then does only the work that depends on the
/// placement and the pattern, and gives exactly the output of [`Fracturer::fracture`]
/// on that copy (the fragments of the mesh as given, with their triangles and vertices
/// in another order).
#[derive(Clone)]
pub struct PreparedMesh {
    mesh: Mesh,
    /// Welded by exact position (bits), positions as given, in order of first appearance.
    topo: Topology,
    /// `None` when the mesh is not closed by exact position (it may still be closed once
    /// snapped to the grid: such meshes take the one-shot path).
    closed: Option<Closed>,
    /// A lower bound on the distance between any two welded vertices (see
    /// [`separation`]): a placement whose grid is finer than it cannot snap two together.
    separation: f64,
}

impl std::fmt::Debug for PreparedMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreparedMesh")
            .field("triangles", &self.mesh.indices.len())
            .field("welded_vertices", &self.topo.welded_positions.len())
            .field("closed", &self.closed)
            .finish_non_exhaustive()
    }
}

impl PreparedMesh {
    /// Validates `mesh` and analyses its topology once.
    ///
    /// Fails with [`FractureError::Mesh`] on what [`Fracturer::fracture`] would reject in
    /// validation. A mesh that is not closed is accepted here: fracturing it reports
    /// [`FractureError::NotClosed`] exactly as the one-shot call does (closedness is
    /// decided on the placement's grid).
    pub fn new(mesh: &Mesh) -> Result<PreparedMesh, FractureError> {
        mesh.validate()?;
        let mesh = spatially_ordered(mesh);
        let topo = weld_exact(&mesh);
        let closed = topo.closed_analysis().map(|a| Closed::of(&mesh, &topo, a));
        let separation = separation(&topo.welded_positions);
        Ok(PreparedMesh {
            mesh,
            topo,
            closed,
            separation,
        })
    }

    /// The prepared copy of the mesh: the mesh as given, its triangles in Morton order of
    /// their centroids and its vertices numbered by first use among them (vertices no
    /// triangle uses last, in their order). Every triangle keeps its corners' order,
    /// attributes and surface.
    #[must_use]
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
}

/// Joins every cavity (a closed component of negative volume, such as the inner wall of
/// a hollow shell) to the smallest component of positive volume around it, so that caps
/// and the inside tests see the solid between them: the winding numbers of the two add
/// up to 1 in the wall and to 0 in the hollow. Components are renumbered densely by
/// lowest triangle; their count is returned. Meshes without a cavity are left as they
/// are (no work beyond one volume pass).
fn group_cavities(topo: &Topology, comp_of_tri: &mut [u32], count: usize) -> usize {
    use super::cut::DROPPED;
    if count < 2 {
        return count;
    }
    let comps = crate::winding::nesting::Components::of(
        &topo.triangles,
        &topo.welded_positions,
        comp_of_tri,
        count,
    );
    let cavities: Vec<usize> = (0..count)
        .filter(|&k| comps.six_volume[k] < 0.0 && comps.first[k] != usize::MAX)
        .collect();
    if cavities.is_empty() {
        return count;
    }
    let mut target: Vec<u32> = (0..count as u32).collect();
    for &cav in &cavities {
        if let Some(h) = comps.host(cav) {
            target[cav] = h as u32;
        }
    }
    // Dense renumbering by lowest triangle.
    let mut renumber = vec![u32::MAX; count];
    let mut next = 0u32;
    for k in comp_of_tri.iter_mut() {
        if *k == DROPPED {
            continue;
        }
        let g = target[*k as usize] as usize;
        if renumber[g] == u32::MAX {
            renumber[g] = next;
            next += 1;
        }
        *k = renumber[g];
    }
    next as usize
}

/// Brings the mesh into the pattern frame on the exact grid and welds vertices that land on
/// the same grid point (so "closed" means closed at the cutter's resolution, 2^-24 blast
/// radii, which also absorbs the ±1e-16 noise some exporters leave on shared corners).
///
/// Welded ids are given in order of first appearance. The lookup is an open-addressing
/// table at most half full (a general hash map is several times slower here).
fn weld_on_grid(
    mesh: &Mesh,
    placement: &Placement,
) -> Result<(Vec<Coord>, Topology), FractureError> {
    let mut extent: f64 = 0.0;
    let n = mesh.positions.len();
    let bits = (2 * n).max(16).next_power_of_two().trailing_zeros();
    let mask = (1usize << bits) - 1;
    let mut table = vec![u32::MAX; 1 << bits];
    let mut grid: Vec<Coord> = Vec::with_capacity(n);
    let mut weld = Vec::with_capacity(n);
    let mut welded_positions = Vec::with_capacity(n);
    for p in &mesh.positions {
        let q = placement.to_pattern(*p);
        extent = extent.max(q.abs().max_element());
        if extent.is_nan() || extent >= LIMIT {
            return Err(FractureError::ExtentTooLarge {
                extent,
                limit: LIMIT,
            });
        }
        let g = snap(q);
        let mut i = grid_slot(&g, bits);
        let id = loop {
            match table[i] {
                u32::MAX => {
                    let id = grid.len() as u32;
                    table[i] = id;
                    grid.push(g);
                    welded_positions.push(*p);
                    break id;
                }
                id if grid[id as usize] == g => break id,
                _ => i = (i + 1) & mask,
            }
        };
        weld.push(id);
    }
    let triangles = mesh
        .indices
        .iter()
        .map(|t| t.map(|i| weld[i as usize]))
        .collect();
    Ok((
        grid,
        Topology {
            weld,
            welded_positions,
            triangles,
        },
    ))
}

/// The grid point of a pattern-frame point inside the box: each coordinate times
/// [`GRID`], rounded half away from zero (`f64::round`, without its library call: the
/// fraction `x - trunc(x)` is exact below 2^52).
fn snap(q: glam::DVec3) -> Coord {
    // Without branches: the halves fall either way at random, which a branch predictor
    // would pay for.
    let round = |x: f64| {
        let i = x as i64;
        let f = x - i as f64;
        i + i64::from(f >= 0.5) - i64::from(f <= -0.5)
    };
    [round(q.x * GRID), round(q.y * GRID), round(q.z * GRID)]
}

/// `mesh` (valid) with its triangles in Morton order of their centroids and its vertices
/// numbered by first use among them (a vertex no triangle uses after those, in its
/// order): the same surface, laid out so that triangles near each other in space are
/// mostly near each other in memory. Each of the cut's passes over a cell's triangles
/// then walks its vertices' data in order; a mesh's own order may jump about (the
/// Stanford bunny's triangles change cell at three in four).
fn spatially_ordered(mesh: &Mesh) -> Mesh {
    let centroids: Vec<glam::DVec3> = mesh
        .indices
        .iter()
        .map(|t| {
            t.iter()
                .map(|&v| mesh.positions[v as usize])
                .sum::<glam::DVec3>()
                / 3.0
        })
        .collect();
    let triangles = spatial_order(&centroids);
    let n = mesh.positions.len();
    let mut new_id = vec![u32::MAX; n];
    let mut old_of_new: Vec<u32> = Vec::with_capacity(n);
    let indices: Vec<[u32; 3]> = triangles
        .iter()
        .map(|&t| {
            mesh.indices[t as usize].map(|v| {
                let slot = &mut new_id[v as usize];
                if *slot == u32::MAX {
                    *slot = old_of_new.len() as u32;
                    old_of_new.push(v);
                }
                *slot
            })
        })
        .collect();
    for (v, id) in new_id.iter().enumerate() {
        if *id == u32::MAX {
            old_of_new.push(v as u32);
        }
    }
    let take = |i: &u32| *i as usize;
    Mesh {
        positions: old_of_new.iter().map(|i| mesh.positions[take(i)]).collect(),
        normals: mesh
            .normals
            .as_ref()
            .map(|n| old_of_new.iter().map(|i| n[take(i)]).collect()),
        uvs: mesh
            .uvs
            .as_ref()
            .map(|u| old_of_new.iter().map(|i| u[take(i)]).collect()),
        indices,
        surfaces: triangles
            .iter()
            .map(|&t| mesh.surfaces[t as usize])
            .collect(),
        materials: mesh.materials.clone(),
    }
}

/// The indices of `points` (finite) in Morton order over their bounds: points next to
/// each other in the order are mostly next to each other in space.
fn spatial_order(points: &[glam::DVec3]) -> Vec<u32> {
    let (mut lo, mut hi) = (glam::DVec3::INFINITY, glam::DVec3::NEG_INFINITY);
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    /// Bits per axis of the codes.
    const BITS: u32 = 21;
    let top = f64::from((1u32 << BITS) - 1);
    let size = (hi - lo).max_element();
    let scale = if size > 0.0 && size.is_finite() {
        top / size
    } else {
        0.0
    };
    // Every other bit of the low 21 of `x` spread three apart (the Morton code's axis).
    let spread = |x: u64| {
        let mut x = x & 0x1f_ffff;
        x = (x | x << 32) & 0x1f_0000_0000_ffff;
        x = (x | x << 16) & 0x1f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        (x | x << 2) & 0x1249_2492_4924_9249
    };
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            // `as` saturates (and takes NaN to 0): any input gives some order.
            let q = ((p - lo) * scale)
                .to_array()
                .map(|c| (c.clamp(0.0, top)) as u64);
            (
                spread(q[0]) | spread(q[1]) << 1 | spread(q[2]) << 2,
                i as u32,
            )
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The direction of [`separation`]'s sweep (normalised there).
const SWEEP: glam::DVec3 = glam::DVec3::new(0.5773, 0.6396, -0.5076);

/// A lower bound on the distance between any two of `points` (distinct): pairs closer
/// than `h`, a millionth of the bounds' diagonal, are found by a sweep along a direction
/// no mesh is likely to be aligned with (projections on a unit vector are never further
/// apart than the points) and the least of their distances is the bound; with none, `h`
/// is. 0 (no bound) for fewer than two points, non-finite ones, or when many points
/// project close together: the sweep gives up rather than compare them all.
fn separation(points: &[glam::DVec3]) -> f64 {
    if points.len() < 2 {
        return 0.0;
    }
    let (mut lo, mut hi) = (points[0], points[0]);
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let h = (hi - lo).length() * 1e-6;
    if !h.is_finite() || h <= 0.0 {
        return 0.0;
    }
    let dir = SWEEP.normalize();
    let mut by_x: Vec<(f64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (p.dot(dir), i as u32))
        .collect();
    by_x.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    /// Comparisons per point before the sweep gives up.
    const CROWD: usize = 32;
    let mut best = h;
    for (i, &(x, a)) in by_x.iter().enumerate() {
        for (k, &(y, b)) in by_x[i + 1..].iter().enumerate() {
            if y - x >= best {
                break;
            }
            if k == CROWD {
                return 0.0;
            }
            best = best.min(points[a as usize].distance(points[b as usize]));
        }
    }
    // Rounding of the distances above: far below the margin the caller keeps.
    best * (1.0 - 1e-9)
}

/// How far from the impact (pattern units, per coordinate) a mesh vertex may lie: inside
/// the complex's box, with a margin.
const LIMIT: f64 = BOX_UNITS * 0.999;

/// The grid points of `welded` into `out` (as long), or false when one is not finite or
/// outside the grid's box. One loop over a run, so that the rotation's per-placement terms
/// are taken out of it.
#[inline(never)]
fn snap_run(welded: &[glam::DVec3], placement: &Placement, out: &mut [Coord]) -> bool {
    for (g, p) in out.iter_mut().zip(welded) {
        let q = placement.to_pattern(*p);
        // NaN fails this test too.
        if q.abs().max_element() < LIMIT {
            *g = snap(q);
        } else {
            return false;
        }
    }
    true
}

/// The grid points of a prepared mesh's welded vertices, when the grid welds none of
/// them together and the mesh fits the box; `None` otherwise (the caller falls back to
/// [`weld_on_grid`], which then finds the same weld or the same error). With `apart`
/// (the vertices are known to be further apart than the grid can merge) no table is
/// needed; then the points are computed in runs shared with `crew`.
fn snap_welded(
    welded: &[glam::DVec3],
    placement: &Placement,
    apart: bool,
    crew: &Crew,
) -> Option<Vec<Coord>> {
    if apart {
        let mut grid: Vec<Coord> = vec![[0; 3]; welded.len()];
        if crew.members() > 1 && welded.len() >= 4096 {
            const CHUNK: usize = 1024;
            let jobs: Vec<(&mut [Coord], &[glam::DVec3])> =
                grid.chunks_mut(CHUNK).zip(welded.chunks(CHUNK)).collect();
            let ok = crew
                .map(jobs, |_, (g, w)| snap_run(w, placement, g))
                .into_iter()
                .all(|ok| ok);
            return ok.then_some(grid);
        }
        return snap_run(welded, placement, &mut grid).then_some(grid);
    }
    let mut extent: f64 = 0.0;
    let n = welded.len();
    let bits = (2 * n).max(16).next_power_of_two().trailing_zeros();
    let mask = (1usize << bits) - 1;
    let mut table = vec![u32::MAX; 1 << bits];
    let mut grid: Vec<Coord> = Vec::with_capacity(n);
    for p in welded {
        let q = placement.to_pattern(*p);
        extent = extent.max(q.abs().max_element());
        if extent.is_nan() || extent >= LIMIT {
            return None;
        }
        let g = snap(q);
        let mut i = grid_slot(&g, bits);
        loop {
            match table[i] {
                u32::MAX => {
                    table[i] = grid.len() as u32;
                    grid.push(g);
                    break;
                }
                id if grid[id as usize] == g => return None,
                _ => i = (i + 1) & mask,
            }
        }
    }
    Some(grid)
}

/// The mesh's vertices welded by exact position (the bits of the coordinates), ids in
/// order of first appearance, positions kept as given: the weld [`weld_on_grid`] makes
/// whenever the grid welds no two distinct positions together.
fn weld_exact(mesh: &Mesh) -> Topology {
    let n = mesh.positions.len();
    let bits = (2 * n).max(16).next_power_of_two().trailing_zeros();
    let mask = (1usize << bits) - 1;
    let mut table = vec![u32::MAX; 1 << bits];
    let mut keys: Vec<[u64; 3]> = Vec::with_capacity(n);
    let mut weld = Vec::with_capacity(n);
    let mut welded_positions = Vec::with_capacity(n);
    for p in &mesh.positions {
        let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        let mut i = grid_slot(&key.map(|k| k as i64), bits);
        let id = loop {
            match table[i] {
                u32::MAX => {
                    let id = keys.len() as u32;
                    table[i] = id;
                    keys.push(key);
                    welded_positions.push(*p);
                    break id;
                }
                id if keys[id as usize] == key => break id,
                _ => i = (i + 1) & mask,
            }
        };
        weld.push(id);
    }
    let triangles = mesh
        .indices
        .iter()
        .map(|t| t.map(|i| weld[i as usize]))
        .collect();
    Topology {
        weld,
        welded_positions,
        triangles,
    }
}

/// Table slot of a grid point: multiply-xor mixing, top `bits` bits of the product.
fn grid_slot(g: &Coord, bits: u32) -> usize {
    let h = (g[0] as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (g[1] as u64)
            .rotate_left(21)
            .wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
        ^ (g[2] as u64)
            .rotate_left(42)
            .wrapping_mul(0x1656_67b1_9e37_79f9);
    ((h ^ (h >> 29)).wrapping_mul(0xbf58_476d_1ce4_e5b9) >> (64 - bits)) as usize
}

#[cfg(test)]
mod tests {
    use super::{separation, spatial_order};
    use glam::DVec3;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]
        /// Input vertices at one point with the same attributes give one output vertex: a
        /// triangle soup (three fresh vertices per triangle, as STL has it) fractures to
        /// exactly the fragments of the same surface with its vertices shared (numbered by
        /// first appearance, so that both weld to the same ids), one-shot and prepared.
        #[test]
        fn a_soup_fractures_as_its_shared_mesh(
            seed in 0u64..1_000_000,
            cells in 2usize..80,
            wood in proptest::bool::ANY,
            at in proptest::array::uniform3(-0.6f64..0.6),
            radius in 0.2f64..2.0,
        ) {
            use crate::clip::{FractureOptions, Fracturer, PreparedMesh};
            use crate::mesh::Mesh;
            let ico = crate::mesh::primitives::icosphere(3, 1.0);
            let corners: Vec<DVec3> =
                ico.indices.iter().flatten().map(|&i| ico.positions[i as usize]).collect();
            let soup = Mesh::new(
                corners.clone(),
                (0..ico.indices.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
            );
            let mut ids = std::collections::HashMap::new();
            let mut positions = Vec::new();
            let index: Vec<u32> = corners
                .iter()
                .map(|p| {
                    *ids.entry(p.to_array().map(f64::to_bits)).or_insert_with(|| {
                        positions.push(*p);
                        positions.len() as u32 - 1
                    })
                })
                .collect();
            let shared = Mesh::new(positions, index.chunks(3).map(|c| [c[0], c[1], c[2]]).collect());
            let (pattern, placement) = crate::clip::random_case(seed, cells, wood, at, radius);
            let options = FractureOptions::default();
            let cut = |m: &Mesh| {
                let one = Fracturer::new().fracture(m, &pattern, &placement, &options).unwrap();
                let prep = PreparedMesh::new(m).unwrap();
                let two = Fracturer::new()
                    .fracture_prepared(&prep, &pattern, &placement, &options)
                    .unwrap();
                (format!("{one:?}"), format!("{two:?}"))
            };
            let (a, b) = (cut(&soup), cut(&shared));
            proptest::prop_assert!(a.0 == b.0, "one-shot");
            proptest::prop_assert!(a.1 == b.1, "prepared");
        }
    }

    /// The Morton order is a permutation (for any input, NaN and a single point too) and
    /// follows the codes: on a 4 × 4 × 4 lattice, each octant's points come together,
    /// and the first eight are the corner cube at the origin.
    #[test]
    fn spatial_order_is_a_morton_permutation() {
        let lattice: Vec<DVec3> = (0..64)
            .rev()
            .map(|i| DVec3::new(f64::from(i % 4), f64::from(i / 4 % 4), f64::from(i / 16)))
            .collect();
        let order = spatial_order(&lattice);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..64).collect::<Vec<u32>>());
        for (k, octant) in order.chunks(8).enumerate() {
            let cube = |p: DVec3| {
                ((p.x >= 2.0) as usize)
                    | ((p.y >= 2.0) as usize) << 1
                    | ((p.z >= 2.0) as usize) << 2
            };
            for &i in octant {
                assert_eq!(cube(lattice[i as usize]), k, "point {i} in octant {k}");
            }
        }
        assert_eq!(lattice[order[0] as usize], DVec3::ZERO);
        for pts in [
            vec![],
            vec![DVec3::ONE],
            vec![
                DVec3::NAN,
                DVec3::ZERO,
                DVec3::splat(f64::INFINITY),
                DVec3::ONE,
            ],
        ] {
            let mut o = spatial_order(&pts);
            o.sort_unstable();
            assert_eq!(o, (0..pts.len() as u32).collect::<Vec<u32>>());
        }
    }

    /// The bound never exceeds the closest pair's distance, and finds it when it is below
    /// a millionth of the diagonal.
    #[test]
    fn separation_is_a_lower_bound() {
        let mut rng = crate::math::rng::Rng::new(5);
        for case in 0..50 {
            let n = 2 + case * 7;
            let mut pts: Vec<DVec3> = (0..n)
                .map(|_| DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 10.0)
                .collect();
            if case % 3 == 0 {
                // A pair far closer than the diagonal's millionth.
                let p = pts[0] + DVec3::new(3e-9, -2e-9, 1e-9);
                pts.push(p);
            }
            let mut closest = f64::INFINITY;
            for i in 0..pts.len() {
                for j in i + 1..pts.len() {
                    closest = closest.min(pts[i].distance(pts[j]));
                }
            }
            let s = separation(&pts);
            assert!(s > 0.0 && s <= closest, "case {case}: {s} > {closest}");
            if case % 3 == 0 {
                assert!(s >= closest * (1.0 - 1e-6), "case {case}: {s} vs {closest}");
            }
        }
    }

    /// Symmetric and grid meshes (many vertices sharing a coordinate) get a bound; many
    /// points projecting together (a crowd far finer than the bounds) none rather than a
    /// quadratic sweep; fewer than two points or a NaN: none either.
    #[test]
    fn separation_gives_up_on_crowds_and_bad_input() {
        let wall: Vec<DVec3> = (0..40)
            .flat_map(|i| (0..40).map(move |j| DVec3::new(1.0, f64::from(i), f64::from(j))))
            .collect();
        // No pair closer than the diagonal's millionth: that is the bound.
        let h = 39f64.hypot(39.0) * 1e-6;
        assert!((separation(&wall) - h).abs() < 1e-12);
        // Close points along a line: found, the bound is their spacing.
        let line: Vec<DVec3> = (0..100)
            .map(|i| DVec3::splat(f64::from(i) * 1e-9))
            .chain([DVec3::ONE])
            .collect();
        let s = separation(&line);
        assert!(s > 0.0 && s <= 3f64.sqrt() * 1e-9);
        // A grid in a plane across the sweep: every point projects alike.
        let d = super::SWEEP.normalize();
        let u = d.any_orthonormal_vector();
        let v = d.cross(u);
        let across: Vec<DVec3> = (0..40)
            .flat_map(|i| (0..40).map(move |j| u * f64::from(i) + v * f64::from(j)))
            .collect();
        assert_eq!(separation(&across), 0.0);
        assert_eq!(separation(&[DVec3::ONE]), 0.0);
        assert_eq!(separation(&[DVec3::ZERO, DVec3::splat(f64::NAN)]), 0.0);
        let icosphere = crate::mesh::primitives::icosphere(4, 1.0);
        assert!(separation(&icosphere.positions) > 0.0);
    }
}
