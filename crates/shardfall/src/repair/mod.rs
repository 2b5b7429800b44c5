//! Repair of real-world meshes (scans, city models, trees) before fracture: weld, drop
//! degenerate and duplicate triangles, make the surface manifold, orient it, fill holes.
//!
//! ```
//! use shardfall::repair::{repair, RepairOptions};
//!
//! // A box with one of its twelve triangles missing, and every vertex duplicated.
//! let cube = shardfall::mesh::primitives::cuboid(glam::DVec3::splat(0.5));
//! let mut soup = shardfall::mesh::Mesh::default();
//! for t in 1..cube.triangle_count() {
//!     let base = soup.positions.len() as u32;
//!     soup.positions.extend(cube.triangle(t));
//!     soup.indices.push([base, base + 1, base + 2]);
//!     soup.surfaces.push(cube.surfaces[t]);
//! }
//! let (fixed, report) = repair(&soup, &RepairOptions::default()).unwrap();
//! assert!(report.closed_after);
//! assert_eq!(report.holes_filled, 1);
//! assert!((fixed.signed_volume() - 1.0).abs() < 1e-12);
//! ```
//!
//! The stages, in order (each counted in the [`RepairReport`]):
//!
//! 1. **Validate** the buffers ([`Mesh::validate`]); a mesh that is already closed and
//!    consistently oriented (exact-position weld, [`Topology::closed_components`]) is
//!    returned unchanged, bit for bit, except that triangles with two corners at one
//!    position (which closedness ignores) are dropped.
//! 2. **Weld** positions within `weld_tolerance × bounding-box diagonal` (grid hashing,
//!    greedy clusters in vertex order: a vertex joins the lowest-numbered earlier cluster
//!    leader within the tolerance, and takes its position). Vertex indices, normals and
//!    UVs are kept; only positions are snapped, so UV seams survive.
//! 3. **Drop** triangles with a repeated welded corner or exactly zero area, and
//!    duplicates (same three welded corners). Two copies with opposite orientation are a
//!    zero-volume sheet (the shared wall of two boxes) and are both dropped.
//! 4. **Manifold**: on an edge with more than two triangles, the triangles are sorted by
//!    angle around the edge and glued in pairs of neighbours, preferring pairs that
//!    enclose a solid's interior between them (so two boxes sharing an edge become two
//!    closed boxes). Vertices are then split into one vertex per fan of glued triangles
//!    (bow-ties come apart). Positions are not moved: the split copies share the
//!    position, so the result is manifold *per component* ([`Repaired::triangle_components`]).
//! 5. **Orient** each component by a breadth-first walk over glued edges, keeping the
//!    input orientation of the majority; a glue that cannot be made consistent
//!    (non-orientable surfaces) is cut and counted.
//! 6. **Fill holes**: boundary loops are split at repeated positions into simple loops
//!    and each loop of up to `max_hole_edges` edges is triangulated on its own vertices
//!    (a fan around one new vertex when every such triangulation reuses a mesh edge; see
//!    [`RepairReport::holes_left_open`] for what stays open and why). Patches on curved
//!    loops are refined with interior vertices ([`RepairOptions::fit_holes`]).
//! 7. **Outward**: a component whose signed volume (after filling) is negative is
//!    flipped. Open components are judged the same way; one whose volume is negligible
//!    (a leaf card) keeps its majority orientation.
//! 8. **Fit**: refined patches are moved onto the ½ level of the open surface's
//!    generalized winding number, so that a filled hole bounds the solid the winding
//!    number defines rather than a flat lid over it (patches whose estimated volume
//!    against the level is negligible are left as they are; when the patches close the
//!    surface up the estimate needs only their own triangles, and the tree over the
//!    whole surface is built only for patches that are fitted).
//!
//! Linear time apart from sorting small groups and the bounded hole triangulation.

pub(crate) mod check;
mod fill;
mod orient;
mod pinch;
mod refine;
mod surface;
pub mod union;
mod weld;

use glam::{DVec3, Vec2, Vec3};
use serde::Serialize;

use crate::mesh::{Mesh, MeshError, SurfaceId, Topology};

/// Options of [`repair`]. Build with [`RepairOptions::default`] and the `with_*` methods.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct RepairOptions {
    /// Weld distance as a fraction of the mesh's bounding-box diagonal. Default `1e-6`
    /// (a micrometre on a 1 m object, a millimetre on a 1 km tile): absorbs exporter
    /// noise and float32 round trips without merging real features. Values below
    /// `1e-12` (and non-finite values) weld by exact position only.
    pub weld_tolerance: f64,
    /// Fill holes (default true). When false, the mesh is welded, cleaned, made manifold
    /// and oriented, and holes stay open.
    pub fill_holes: bool,
    /// Largest hole, in boundary edges, that is filled. Default 1000; `usize::MAX` fills
    /// every hole. Larger holes are left open (reported as `too_large`): on a scan
    /// they are usually the open base, on a terrain tile its outer border.
    pub max_hole_edges: usize,
    /// Also fill loops that look like the border of a sheet (the patch would face
    /// against the surface around it). Default false. Fracture turns it on for an open
    /// part whose winding number says it encloses a volume, where such a loop is a
    /// hole after all.
    pub fill_sheets: bool,
    /// Give patches on curved loops interior vertices and move them onto the ½ level of
    /// the open surface's generalized winding number (default true), so a filled hole
    /// bounds the solid the winding number defines, not a flat lid over it. Patches on
    /// planar loops are already on that level and stay as they are.
    pub fit_holes: bool,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions {
            weld_tolerance: 1e-6,
            fill_holes: true,
            max_hole_edges: 1000,
            fill_sheets: false,
            fit_holes: true,
        }
    }
}

impl RepairOptions {
    /// With this weld tolerance (relative to the bounding-box diagonal).
    #[must_use]
    pub fn with_weld_tolerance(mut self, weld_tolerance: f64) -> Self {
        self.weld_tolerance = weld_tolerance;
        self
    }

    /// With hole filling on or off.
    #[must_use]
    pub fn with_fill_holes(mut self, fill_holes: bool) -> Self {
        self.fill_holes = fill_holes;
        self
    }

    /// With loops that bound sheets filled too (see [`RepairOptions::fill_sheets`]).
    #[must_use]
    pub fn with_fill_sheets(mut self, fill_sheets: bool) -> Self {
        self.fill_sheets = fill_sheets;
        self
    }

    /// With patches on curved loops fitted to the winding number or left on the loop
    /// (see [`RepairOptions::fit_holes`]).
    #[must_use]
    pub fn with_fit_holes(mut self, fit_holes: bool) -> Self {
        self.fit_holes = fit_holes;
        self
    }

    /// With this largest filled hole (boundary edges; `usize::MAX` for all).
    #[must_use]
    pub fn with_max_hole_edges(mut self, max_hole_edges: usize) -> Self {
        self.max_hole_edges = max_hole_edges;
        self
    }
}

/// Why a mesh cannot be repaired into anything usable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RepairError {
    /// The object has no triangles or no vertices. Check that the right file or node
    /// was loaded.
    #[error("{object}: mesh is empty (no triangles or no vertices)")]
    Empty {
        /// The object's name.
        object: String,
    },
    /// Nothing is left after welding and dropping degenerate and duplicate triangles.
    /// `reason` says which stage removed the last triangle; check the units (a weld
    /// tolerance larger than the object) and the index buffer.
    #[error("{object}: no triangles left after repair: {reason}")]
    NoTrianglesLeft {
        /// The object's name.
        object: String,
        /// What removed the triangles.
        reason: String,
    },
    /// The buffers are unusable (NaN or infinite positions, indices out of range,
    /// attribute lengths). Fix the exporter or the transform.
    #[error("{object}: invalid mesh")]
    Mesh {
        /// The object's name.
        object: String,
        /// The validation error.
        #[source]
        source: MeshError,
    },
}

/// Holes that stay open, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct OpenHoles {
    /// More boundary edges than [`RepairOptions::max_hole_edges`].
    pub too_large: usize,
    /// The loop bounds a sheet rather than a hole: the patch would face against the
    /// surface around it (a leaf card, a single wall, the border of a terrain tile).
    /// Filling it would make a zero-volume double sheet; shell mode thickens these.
    pub sheet: usize,
    /// The loop has no area to fill (its points are collinear or coincide).
    pub degenerate: usize,
    /// Hole filling was switched off ([`RepairOptions::fill_holes`]).
    pub not_requested: usize,
    /// The boundary could not be followed into a loop (left over from a non-manifold
    /// configuration the pairing could not resolve).
    pub broken: usize,
}

impl OpenHoles {
    /// Total number of holes left open.
    #[must_use]
    pub fn total(&self) -> usize {
        self.too_large + self.sheet + self.degenerate + self.not_requested + self.broken
    }
}

/// What [`repair`] did, in counts. Serialized into the `prepare` and `fracture` reports.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RepairReport {
    /// The object's name.
    pub object: String,
    /// Triangles in the input.
    pub triangles_in: usize,
    /// Vertices in the input.
    pub vertices_in: usize,
    /// Triangles in the output.
    pub triangles_out: usize,
    /// Vertices in the output.
    pub vertices_out: usize,
    /// The input was already closed and consistently oriented and was returned
    /// unchanged, bit for bit (every other count is then zero). Closed input with
    /// triangles that repeat a position loses only those (`degenerate_dropped`).
    pub unchanged: bool,
    /// The input was already closed and consistently oriented: nothing but triangles
    /// with repeated positions was touched (collinear slivers that take part in the
    /// closed surface are kept), and components that were inside out (negative volume,
    /// inside no other component) were reversed (`components_flipped`).
    pub already_closed: bool,
    /// The absolute weld distance used (tolerance × bounding-box diagonal).
    pub weld_distance: f64,
    /// Distinct positions snapped onto another one within the weld distance.
    pub vertices_welded: usize,
    /// Triangles with a repeated welded corner or zero area, dropped.
    pub degenerate_dropped: usize,
    /// Extra copies of a triangle (same welded corners and orientation), dropped.
    pub duplicates_dropped: usize,
    /// Pairs of oppositely oriented copies (zero-volume sheets), both dropped.
    pub opposite_pairs_dropped: usize,
    /// Edges with more than two triangles before repair; each was split into pairs.
    pub non_manifold_edges_found: usize,
    /// Extra vertex copies made so that every vertex has one fan of triangles
    /// (non-manifold edges and bow-tie vertices split).
    pub vertices_split: usize,
    /// Connected components of the repaired surface.
    pub components: usize,
    /// Triangles whose orientation was reversed to agree with their component.
    pub triangles_flipped: usize,
    /// Components reversed as a whole to face outward (closed input: those inside out,
    /// see [`RepairReport::already_closed`]).
    pub components_flipped: usize,
    /// Glued edges that could not be made consistent (non-orientable surfaces) and were
    /// cut open instead.
    pub non_orientable_edges: usize,
    /// Boundary loops found (after splitting figure-eight loops at repeated positions).
    pub holes_found: usize,
    /// Holes filled.
    pub holes_filled: usize,
    /// Triangles added by filling holes.
    pub fill_triangles: usize,
    /// Holes filled by the fallback (ear clipping on the best-fit plane) because the
    /// loop was too large for the minimal-area triangulation and its projection was not
    /// simple: closed, but the patch may fold.
    pub fallback_fills: usize,
    /// Vertices added inside patches (fan centres, and the interior vertices of patches
    /// on curved loops refined for fitting).
    pub fill_vertices: usize,
    /// Patch vertices moved onto the ½ level of the open surface's winding number.
    pub fill_vertices_fitted: usize,
    /// Refined patches left where they were because fitting would have folded them.
    pub fits_rejected: usize,
    /// Holes left open, by reason.
    pub holes_left_open: OpenHoles,
    /// Triangles dropped because they would have used an edge a second time in the same
    /// direction, or a third time, within their component: one of two triangles whose
    /// glue was cut on a non-orientable surface, a side left over at a non-manifold
    /// edge, a fallback patch triangle on an existing edge.
    pub conflicts_dropped: usize,
    /// Boundary edges (used by one triangle, by position) before repair.
    pub boundary_edges_before: usize,
    /// Boundary edges after repair.
    pub boundary_edges_after: usize,
    /// Edges with more than two triangles (by position) after repair: they join
    /// components that touch along an edge and are manifold on their own.
    pub non_manifold_edges_after: usize,
    /// Components that are closed, oriented 2-manifolds on their own.
    pub components_closed: usize,
    /// The whole output is a closed, consistently oriented 2-manifold (by position:
    /// every edge used once in each direction, every vertex one fan), as fracture needs.
    pub closed_after: bool,
    /// Passes run: a second (and third) pass fills the holes that dropping conflicting
    /// triangles opened. `conflicts_dropped` is then the last pass's count, the other
    /// counts are summed over passes.
    pub passes: usize,
    /// Vertex copies made where the surface touched itself at a point (several fans
    /// at one position): each extra fan's copy is moved a little into its fan (twice
    /// the weld distance, at least 1e-6 of the size) so the output is manifold.
    pub pinches_separated: usize,
}

impl std::fmt::Display for RepairReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state = if self.closed_after {
            "closed"
        } else if self.components_closed == self.components {
            "closed per component"
        } else {
            "open"
        };
        writeln!(
            f,
            "{}: {} → {} triangles, {} → {} vertices, {state}",
            self.object, self.triangles_in, self.triangles_out, self.vertices_in, self.vertices_out
        )?;
        if self.unchanged {
            return writeln!(f, "  already closed and oriented: unchanged");
        }
        if self.already_closed {
            return writeln!(
                f,
                "  already closed: {} triangles with repeated positions dropped, {} inside-out components reversed",
                self.degenerate_dropped, self.components_flipped
            );
        }
        writeln!(
            f,
            "  welded {} positions (distance {:.3e}); dropped {} degenerate, {} duplicate, {} opposite pairs",
            self.vertices_welded,
            self.weld_distance,
            self.degenerate_dropped,
            self.duplicates_dropped,
            self.opposite_pairs_dropped
        )?;
        writeln!(
            f,
            "  {} non-manifold edges split ({} vertex copies); {} components, {} triangles and {} components flipped, {} non-orientable edges cut",
            self.non_manifold_edges_found,
            self.vertices_split,
            self.components,
            self.triangles_flipped,
            self.components_flipped,
            self.non_orientable_edges
        )?;
        let open = &self.holes_left_open;
        writeln!(
            f,
            "  holes: {} found, {} filled ({} triangles, {} by fallback, {} new vertices, {} fitted to the winding number, {} fits rejected), {} open ({} too large, {} sheets, {} degenerate, {} not requested, {} broken); {} conflicting triangles dropped",
            self.holes_found,
            self.holes_filled,
            self.fill_triangles,
            self.fallback_fills,
            self.fill_vertices,
            self.fill_vertices_fitted,
            self.fits_rejected,
            open.total(),
            open.too_large,
            open.sheet,
            open.degenerate,
            open.not_requested,
            open.broken,
            self.conflicts_dropped
        )?;
        writeln!(
            f,
            "  boundary edges {} → {}; non-manifold edges after {}; {} pinch points separated; {} of {} components closed; {} pass(es)",
            self.boundary_edges_before,
            self.boundary_edges_after,
            self.non_manifold_edges_after,
            self.pinches_separated,
            self.components_closed,
            self.components,
            self.passes
        )
    }
}

/// The result of [`repair_object`]: the mesh, what was done, and its components.
#[derive(Clone, Debug, PartialEq)]
pub struct Repaired {
    /// The repaired mesh. Kept triangles are in input order (some reversed), fill
    /// triangles follow; unused vertices are removed, the others keep their attributes
    /// (positions snapped by the weld).
    pub mesh: Mesh,
    /// What was done.
    pub report: RepairReport,
    /// The component of every triangle of `mesh` (0-based, by lowest triangle). Each
    /// component is manifold on its own even where components touch along an edge or
    /// at a vertex, so a component whose report says closed can be fractured alone.
    pub triangle_components: Vec<u32>,
}

impl Repaired {
    /// One mesh per component (in component order), each with the attributes and
    /// materials of the whole.
    #[must_use]
    pub fn component_meshes(&self) -> Vec<Mesh> {
        split_by_group(&self.mesh, &self.triangle_components)
    }
}

/// One mesh per group of triangles (`group[t]` for triangle `t`, groups `0..=max`), each
/// with the attributes and materials of the whole and its vertices in order of first use.
/// Linear in the mesh size however many groups there are (a tree's leaf cards are
/// hundreds).
pub(crate) fn split_by_group(m: &Mesh, group: &[u32]) -> Vec<Mesh> {
    let count = group.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let mut out: Vec<Mesh> = (0..count)
        .map(|_| Mesh {
            positions: Vec::new(),
            normals: m.normals.as_ref().map(|_| Vec::new()),
            uvs: m.uvs.as_ref().map(|_| Vec::new()),
            indices: Vec::new(),
            surfaces: Vec::new(),
            materials: m.materials.clone(),
        })
        .collect();
    // Triangles grouped (counting sort, stable), so that each group's vertex numbering
    // is settled before the next one starts.
    let mut start = vec![0usize; count + 1];
    for &c in group {
        start[c as usize + 1] += 1;
    }
    for c in 0..count {
        start[c + 1] += start[c];
    }
    let mut order = vec![0usize; group.len()];
    for (t, &c) in group.iter().enumerate() {
        order[start[c as usize]] = t;
        start[c as usize] += 1;
    }
    let mut local = vec![(u32::MAX, 0u32); m.positions.len()];
    for t in order {
        let c = group[t];
        let part = &mut out[c as usize];
        let tri = m.indices[t].map(|v| {
            let slot = &mut local[v as usize];
            if slot.0 != c {
                *slot = (c, part.positions.len() as u32);
                part.positions.push(m.positions[v as usize]);
                if let (Some(dst), Some(src)) = (part.normals.as_mut(), m.normals.as_ref()) {
                    dst.push(src[v as usize]);
                }
                if let (Some(dst), Some(src)) = (part.uvs.as_mut(), m.uvs.as_ref()) {
                    dst.push(src[v as usize]);
                }
            }
            slot.1
        });
        part.indices.push(tri);
        part.surfaces.push(m.surfaces[t]);
    }
    out
}

/// Repairs `mesh` (named `"mesh"` in errors); see [`repair_object`].
///
/// # Errors
/// As [`repair_object`].
pub fn repair(mesh: &Mesh, opts: &RepairOptions) -> Result<(Mesh, RepairReport), RepairError> {
    let r = repair_object("mesh", mesh, opts)?;
    Ok((r.mesh, r.report))
}

/// Repairs the object `name`: weld, clean, make manifold, orient, fill holes (see the
/// module docs). Never panics on caller data. Vertices are added only inside hole
/// patches (fan centres, the interior vertices of fitted patches), with the mean
/// normal and UV of the vertices they were made from.
///
/// # Errors
/// [`RepairError::Empty`] for a mesh without triangles or vertices,
/// [`RepairError::Mesh`] for unusable buffers (NaN, bad indices, attribute lengths),
/// [`RepairError::NoTrianglesLeft`] when every triangle is degenerate or a duplicate.
pub fn repair_object(
    name: &str,
    mesh: &Mesh,
    opts: &RepairOptions,
) -> Result<Repaired, RepairError> {
    repair_object_checked(name, mesh, opts, Given::Unchecked)
}

/// What is known of a mesh handed to the repair.
enum Given {
    /// Nothing: it is validated first.
    Unchecked,
    /// It passed [`Mesh::validate`]; with its [`Topology::new`] when that is already
    /// known not to be closed (a refused direct attempt made it), so it is not welded again.
    Valid(Option<Topology>),
}

/// [`repair_object`] of a mesh that already passed [`Mesh::validate`] (the object
/// ladder validates first): the same result without validating it again, and without
/// welding it again when `open` is its [`Topology::new`], known not to be closed.
pub(crate) fn repair_valid_object(
    name: &str,
    mesh: &Mesh,
    opts: &RepairOptions,
    open: Option<Topology>,
) -> Result<Repaired, RepairError> {
    repair_object_checked(name, mesh, opts, Given::Valid(open))
}

fn repair_object_checked(
    name: &str,
    mesh: &Mesh,
    opts: &RepairOptions,
    given: Given,
) -> Result<Repaired, RepairError> {
    let mut r = repair_pass(name, mesh, opts, given)?;
    // Triangles dropped as conflicts open new, small holes: another pass fills them
    // (at most two more, each kept only when it leaves fewer boundary edges).
    while r.report.passes < 3
        && opts.fill_holes
        && !r.report.closed_after
        && r.report.conflicts_dropped > 0
        && r.report.boundary_edges_after > 0
    {
        let Ok(next) = repair_pass(name, &r.mesh, opts, Given::Unchecked) else {
            break;
        };
        if next.report.boundary_edges_after >= r.report.boundary_edges_after {
            break;
        }
        let (a, b) = (&mut r.report, &next.report);
        a.passes += 1;
        a.triangles_out = b.triangles_out;
        a.vertices_out = b.vertices_out;
        a.vertices_welded += b.vertices_welded;
        a.degenerate_dropped += b.degenerate_dropped;
        a.duplicates_dropped += b.duplicates_dropped;
        a.opposite_pairs_dropped += b.opposite_pairs_dropped;
        a.vertices_split += b.vertices_split;
        a.triangles_flipped += b.triangles_flipped;
        a.components_flipped += b.components_flipped;
        a.non_orientable_edges += b.non_orientable_edges;
        a.holes_found += b.holes_found;
        a.holes_filled += b.holes_filled;
        a.fill_triangles += b.fill_triangles;
        a.fallback_fills += b.fallback_fills;
        a.fill_vertices += b.fill_vertices;
        a.fill_vertices_fitted += b.fill_vertices_fitted;
        a.fits_rejected += b.fits_rejected;
        a.holes_left_open = b.holes_left_open;
        a.conflicts_dropped = b.conflicts_dropped;
        a.boundary_edges_after = b.boundary_edges_after;
        a.non_manifold_edges_after = b.non_manifold_edges_after;
        a.components = b.components;
        a.components_closed = b.components_closed;
        a.closed_after = b.closed_after;
        r.mesh = next.mesh;
        r.triangle_components = next.triangle_components;
    }
    Ok(r)
}

/// What [`fit_patches`] reads of a repair pass.
struct FitInput<'a> {
    patches: &'a [fill::Patch],
    /// Each patch's range in the candidate triangles.
    patch_range: &'a [std::ops::Range<usize>],
    alive: &'a [bool],
    cand_w: &'a [[u32; 3]],
    cand_comp: &'a [u32],
    comp_flip: &'a [bool],
    renumber: &'a [u32],
    /// Six times each component's signed volume, and its size.
    volume: &'a [f64],
    size: &'a [f64],
    /// Welded positions, the new vertices after `base_w`.
    wpos: &'a [DVec3],
    base_w: u32,
    first_new: &'a [u32],
    /// Candidates before the patches: the kept input triangles.
    kept_triangles: usize,
}

/// Moves refined patches onto the ½ level of the winding number of the kept input
/// triangles (oriented as they will be written), updating the new vertices' positions in
/// `added`; returns which patches were fitted (see the module docs and `refine.rs`).
fn fit_patches(
    input: FitInput<'_>,
    report: &mut RepairReport,
    added: &mut [(DVec3, Option<Vec3>, Option<Vec2>)],
) -> Vec<bool> {
    let FitInput {
        patches,
        patch_range,
        alive,
        cand_w,
        cand_comp,
        comp_flip,
        renumber,
        volume,
        size,
        wpos,
        base_w,
        first_new,
        kept_triangles,
    } = input;
    let ncomp = volume.len();
    // Refined patches onto the ½ level of the open surface's winding number (the kept
    // input triangles, oriented as they will be written).
    let mut fitted_patch = vec![false; patches.len()];
    // Cheap bound first: a patch's volume against the level is at most about its area
    // times its loop's distance from a plane (the zigzag the level bends to follow; a
    // planar loop's level is the flat patch). Components whose patches add up to less
    // than SKIP_FIT of their volume by this bound need no winding number at all.
    let mut bound = vec![0.0f64; ncomp];
    for p in patches.iter().filter(|p| p.fit) {
        bound[renumber[p.component as usize] as usize] += p.area * p.off_plane;
    }
    let needs_fit = |p: &fill::Patch| {
        let c = renumber[p.component as usize] as usize;
        p.fit && bound[c] >= SKIP_FIT * volume[c].abs() / 6.0
    };
    if !patches.iter().any(needs_fit) {
        return fitted_patch;
    }
    let oriented = |t: usize| {
        let mut w = cand_w[t];
        if comp_flip[renumber[cand_comp[t] as usize] as usize] {
            w.swap(1, 2);
        }
        w
    };
    // The tree over the open surface: the kept input triangles, oriented.
    let open_winding = || {
        let open = Mesh {
            positions: wpos[..base_w as usize].to_vec(),
            indices: (0..kept_triangles)
                .filter(|&t| alive[t])
                .map(oriented)
                .collect(),
            ..Default::default()
        };
        let open = Mesh {
            surfaces: vec![SurfaceId::exterior(0); open.indices.len()],
            ..open
        };
        crate::winding::WindingNumber::new(&open).ok()
    };
    let mut fitted: Vec<DVec3> = wpos.to_vec();
    // Each refined patch: its oriented triangles, new vertices and spacing.
    let jobs: Vec<FitJob> = patches
        .iter()
        .enumerate()
        .filter(|(_, p)| needs_fit(p))
        .map(|(pi, p)| {
            let tris_p: Vec<[u32; 3]> = patch_range[pi]
                .clone()
                .filter(|&t| alive[t])
                .map(oriented)
                .collect();
            let first = base_w as usize + first_new[pi] as usize;
            let sigma = p.extra.iter().map(|v| v.sigma).collect();
            (pi, tris_p, first..first + p.extra.len(), sigma)
        })
        .collect();
    // When every hole was patched and nothing dropped, the kept triangles and the
    // patches close up, and the estimates need only the patch triangles (see
    // `refine::Level::Closed`); otherwise the tree over the open surface.
    let closed_up = report.holes_filled == report.holes_found
        && report.holes_left_open.broken == 0
        && alive.iter().all(|&a| a);
    let patch_triangles: Vec<refine::PatchTriangles> = if closed_up {
        patch_range
            .iter()
            .map(|range| {
                refine::PatchTriangles::new(
                    range
                        .clone()
                        .map(|t| oriented(t).map(|i| fitted[i as usize]))
                        .collect(),
                )
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut wn = if closed_up { None } else { open_winding() };
    let Some(level) = (match &wn {
        Some(w) => Some(refine::Level::Tree(w)),
        None if closed_up => Some(refine::Level::Closed(&patch_triangles)),
        None => None,
    }) else {
        return fitted_patch;
    };
    // First-order volume against the level of each; per component, the patches whose
    // estimates add up to less than 3·10⁻⁴ of its volume (smallest first) are left as
    // they are.
    let mut est: Vec<(usize, Option<f64>)> = jobs
        .iter()
        .enumerate()
        .map(|(j, (pi, tris_p, range, sigma))| {
            let p = &patches[*pi];
            let e = refine::estimate(&level, &fitted, tris_p, range.clone(), sigma, p.radius);
            (j, e)
        })
        .collect();
    est.sort_by(|a, b| {
        let key = |e: &Option<f64>| e.map_or(f64::INFINITY, f64::abs);
        key(&a.1).total_cmp(&key(&b.1)).then(a.0.cmp(&b.0))
    });
    let mut skipped = vec![0.0f64; ncomp];
    let mut to_fit = Vec::new();
    for (j, e) in est {
        let (pi, ..) = &jobs[j];
        let p = &patches[*pi];
        let c = renumber[p.component as usize] as usize;
        let Some(e) = e else {
            report.fits_rejected += 1;
            continue;
        };
        // Components without volume (cards, pillows) keep their patches.
        if volume[c].abs() / 6.0 <= 1e-6 * size[c].powi(3) {
            continue;
        }
        if skipped[c] + e.abs() < SKIP_FIT * volume[c].abs() / 6.0 {
            skipped[c] += e.abs();
            continue;
        }
        to_fit.push(j);
    }
    if to_fit.is_empty() {
        return fitted_patch;
    }
    if wn.is_none() {
        wn = open_winding();
    }
    let Some(wn) = wn else {
        return fitted_patch;
    };
    for j in to_fit {
        let (pi, tris_p, range, sigma) = &jobs[j];
        let p = &patches[*pi];
        let c = renumber[p.component as usize] as usize;
        let before = six_volume(&fitted, tris_p);
        let saved: Vec<DVec3> = fitted[range.clone()].to_vec();
        match refine::fit(&wn, &mut fitted, tris_p, range.clone(), sigma, p.radius) {
            refine::Fit::Fitted(k) => {
                // The component keeps its sign and most of its volume (a fit that
                // changes it by half spans something else).
                let change = six_volume(&fitted, tris_p) - before;
                if change.abs() <= 0.5 * volume[c].abs() {
                    fitted_patch[*pi] = true;
                    report.fill_vertices_fitted += k;
                } else {
                    fitted[range.clone()].copy_from_slice(&saved);
                    report.fits_rejected += 1;
                }
            }
            refine::Fit::Rejected => report.fits_rejected += 1,
            refine::Fit::Close => {}
        }
    }
    for (k, a) in added.iter_mut().enumerate() {
        a.0 = fitted[base_w as usize + k];
    }
    fitted_patch
}

/// A refined patch to fit: its index, oriented triangles (welded ids, new vertices
/// included), the range of its new vertices and their spacing.
type FitJob = (usize, Vec<[u32; 3]>, std::ops::Range<usize>, Vec<f64>);

/// Six times the signed volume that `tris` on `pos` add (tetrahedra from the origin).
fn six_volume(pos: &[DVec3], tris: &[[u32; 3]]) -> f64 {
    tris.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pos[i as usize]);
            a.dot(b.cross(c))
        })
        .sum()
}

/// Per component, refined patches whose first-order volumes against the winding
/// number's ½ level add up to less than this fraction of the component's volume are not
/// fitted (smallest first): a third of the 10⁻³ the fracture of open input is held to.
const SKIP_FIT: f64 = 3e-4;

/// One pass of [`repair_object`].
fn repair_pass(
    name: &str,
    mesh: &Mesh,
    opts: &RepairOptions,
    given: Given,
) -> Result<Repaired, RepairError> {
    let object = name.to_string();
    let (valid, open) = match given {
        Given::Unchecked => (mesh.validate().map(|_| ()), None),
        Given::Valid(open) => (Ok(()), open),
    };
    match valid {
        Ok(()) => {}
        Err(MeshError::Empty) => return Err(RepairError::Empty { object }),
        Err(MeshError::NoTrianglesLeft) => {
            return Err(RepairError::NoTrianglesLeft {
                object,
                reason: "every triangle is degenerate (repeated or collinear corners)".into(),
            })
        }
        Err(source) => return Err(RepairError::Mesh { object, source }),
    }
    let mut report = RepairReport {
        object,
        triangles_in: mesh.triangle_count(),
        vertices_in: mesh.positions.len(),
        passes: 1,
        ..Default::default()
    };

    let known_open = open.is_some();
    let topo = open.unwrap_or_else(|| Topology::new(mesh));
    let closed = if known_open {
        None
    } else {
        topo.closed_components()
    };
    if let Some((count, ids)) = closed {
        // Closed input: returned as is, so repair never changes what fracture would do,
        // except for triangles with two corners at one position, which closedness
        // ignores (the components of the others do not change).
        let mut out = mesh.clone();
        let keep: Vec<bool> = topo
            .triangles
            .iter()
            .map(|&[a, b, c]| a != b && b != c && a != c)
            .collect();
        let mut components = Vec::with_capacity(ids.len());
        for (t, &k) in keep.iter().enumerate() {
            if k {
                components.push(ids[t]);
            }
        }
        report.degenerate_dropped = out.drop_degenerate();
        report.already_closed = true;
        report.unchanged = report.degenerate_dropped == 0;
        // Renumber the components (one per dropped triangle disappears).
        let mut renumber = vec![u32::MAX; count];
        let mut next = 0u32;
        for c in &mut components {
            if renumber[*c as usize] == u32::MAX {
                renumber[*c as usize] = next;
                next += 1;
            }
            *c = renumber[*c as usize];
        }
        // Components turned inside out (not cavities of another) face outward.
        if components.len() == out.indices.len() {
            report.components_flipped = orient::orient_closed(&mut out, &components, next as usize);
            report.unchanged &= report.components_flipped == 0;
        }
        report.triangles_out = out.triangle_count();
        report.vertices_out = out.positions.len();
        report.components = next as usize;
        report.components_closed = next as usize;
        report.closed_after = true;
        return Ok(Repaired {
            mesh: out,
            report,
            triangle_components: components,
        });
    }

    // 2. Weld.
    let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    let diag = (hi - lo).length();
    let distance = opts.weld_tolerance * diag;
    let distance = if opts.weld_tolerance >= 1e-12 && distance.is_finite() {
        distance
    } else {
        0.0
    };
    report.weld_distance = distance;
    let welded = weld::weld(&topo, distance);
    report.vertices_welded = topo.welded_positions.len() - welded.positions.len();
    let wpos = &welded.positions;
    let wid: Vec<u32> = topo
        .weld
        .iter()
        .map(|&e| welded.cluster[e as usize])
        .collect();
    let tri_w: Vec<[u32; 3]> = mesh
        .indices
        .iter()
        .map(|t| t.map(|i| wid[i as usize]))
        .collect();

    // 3. Degenerate and duplicate triangles.
    let mut keep: Vec<bool> = tri_w
        .iter()
        .map(|&[a, b, c]| {
            if a == b || b == c || a == c {
                return false;
            }
            let (pa, pb, pc) = (wpos[a as usize], wpos[b as usize], wpos[c as usize]);
            (pb - pa).cross(pc - pa) != DVec3::ZERO
        })
        .collect();
    report.degenerate_dropped = keep.iter().filter(|k| !**k).count();
    let dup = surface::drop_duplicates(&tri_w, &mut keep, wpos.len());
    report.duplicates_dropped = dup.same;
    report.opposite_pairs_dropped = dup.opposite_pairs;
    let kept: Vec<u32> = (0..tri_w.len() as u32)
        .filter(|&t| keep[t as usize])
        .collect();
    if kept.is_empty() {
        let reason = if dup.same + 2 * dup.opposite_pairs > 0 {
            "every triangle is degenerate or cancels against an oppositely oriented copy"
        } else {
            "every triangle is degenerate after welding"
        };
        return Err(RepairError::NoTrianglesLeft {
            object: report.object,
            reason: format!("{reason} (weld distance {distance:e})"),
        });
    }

    // 4.–5. Manifold gluing, orientation, split vertices.
    let tris: Vec<[u32; 3]> = kept.iter().map(|&t| tri_w[t as usize]).collect();
    let surf = surface::Surface::build(&tris, wpos);
    // Boundary edges by exact position: when the weld merged nothing and no triangle
    // was dropped, the surface's edges are the input's (ids renamed one to one).
    report.boundary_edges_before = if report.vertices_welded == 0 && kept.len() == tri_w.len() {
        surf.edges.single_sided()
    } else {
        topo.edge_report().boundary_edges
    };
    report.non_manifold_edges_found = surf.non_manifold_edges;
    report.non_orientable_edges = surf.non_orientable;
    report.triangles_flipped = surf.flip.iter().filter(|f| **f).count();
    report.vertices_split = surf.split_count;

    // 6. Holes.
    let loops = surf.boundary_loops();
    let mut patches: Vec<fill::Patch> = Vec::new();
    report.holes_found = loops.holes.len();
    report.holes_left_open.broken = loops.broken;
    for hole in &loops.holes {
        if !opts.fill_holes {
            report.holes_left_open.not_requested += 1;
            continue;
        }
        if hole.len() > opts.max_hole_edges {
            report.holes_left_open.too_large += 1;
            continue;
        }
        match fill::fill(hole, &surf, wpos, opts.fill_sheets, opts.fit_holes) {
            Ok(p) => {
                report.holes_filled += 1;
                report.fill_triangles += p.triangles.len();
                report.fill_vertices += p.extra.len();
                report.fallback_fills += usize::from(p.fallback);
                patches.push(p);
            }
            Err(fill::Open::Sheet) => report.holes_left_open.sheet += 1,
            Err(fill::Open::Degenerate) => report.holes_left_open.degenerate += 1,
        }
    }

    // New vertices (fan centres, refined patches' interior vertices), after the welded
    // positions (welded ids) and after the input's vertices (output indices), in patch
    // order; each takes the mean normal and UV of its parents.
    let base_w = wpos.len() as u32;
    let base_idx = mesh.positions.len() as u32;
    let mut added: Vec<(DVec3, Option<Vec3>, Option<Vec2>)> = Vec::new();
    let mut first_new: Vec<u32> = Vec::with_capacity(patches.len());
    for p in &patches {
        let first = added.len();
        first_new.push(first as u32);
        for v in &p.extra {
            let attr = |s: u32| -> (Option<Vec3>, Option<Vec2>) {
                if s & refine::NEW != 0 {
                    let a = &added[first + (s & !refine::NEW) as usize];
                    (a.1, a.2)
                } else {
                    let (tt, k) = surf.corner_of_split(s);
                    let i = mesh.indices[kept[tt as usize] as usize][k as usize] as usize;
                    (
                        mesh.normals.as_ref().map(|n| n[i]),
                        mesh.uvs.as_ref().map(|u| u[i]),
                    )
                }
            };
            let from: Vec<_> = v.parents.iter().map(|&s| attr(s)).collect();
            let normal = mesh.normals.as_ref().map(|_| {
                let s: Vec3 = from.iter().filter_map(|a| a.0).sum();
                s.normalize_or_zero()
            });
            let uv = mesh
                .uvs
                .as_ref()
                .map(|_| from.iter().filter_map(|a| a.1).sum::<Vec2>() / from.len().max(1) as f32);
            added.push((v.position, normal, uv));
        }
    }
    let wpos_all: Vec<DVec3>;
    let wpos: &[DVec3] = if added.is_empty() {
        wpos
    } else {
        wpos_all = wpos
            .iter()
            .copied()
            .chain(added.iter().map(|c| c.0))
            .collect();
        &wpos_all
    };

    // 7. Candidates: kept triangles as oriented by the walk, then the patches.
    let total = tris.len() + report.fill_triangles;
    let mut cand_w: Vec<[u32; 3]> = Vec::with_capacity(total);
    let mut cand_idx: Vec<[u32; 3]> = Vec::with_capacity(total);
    let mut cand_surface: Vec<SurfaceId> = Vec::with_capacity(total);
    let mut cand_comp: Vec<u32> = Vec::with_capacity(total);
    for (k, &t) in kept.iter().enumerate() {
        let [i0, i1, i2] = mesh.indices[t as usize];
        cand_w.push(surf.oriented(k));
        cand_idx.push(if surf.flip[k] {
            [i0, i2, i1]
        } else {
            [i0, i1, i2]
        });
        cand_surface.push(mesh.surfaces[t as usize]);
        cand_comp.push(surf.component[k]);
    }
    // Patch ids to welded ids and to output indices.
    let to_w = |pi: usize, s: u32| {
        if s & refine::NEW != 0 {
            base_w + first_new[pi] + (s & !refine::NEW)
        } else {
            surf.split_w[s as usize]
        }
    };
    let to_idx = |pi: usize, s: u32| {
        if s & refine::NEW != 0 {
            return base_idx + first_new[pi] + (s & !refine::NEW);
        }
        let (t, k) = surf.corner_of_split(s);
        mesh.indices[kept[t as usize] as usize][k as usize]
    };
    let mut patch_range: Vec<std::ops::Range<usize>> = Vec::with_capacity(patches.len());
    for (pi, p) in patches.iter().enumerate() {
        let surface = mesh.surfaces[kept[p.surface_of as usize] as usize];
        let start = cand_w.len();
        for tri in &p.triangles {
            cand_w.push(tri.map(|s| to_w(pi, s)));
            cand_idx.push(tri.map(|s| to_idx(pi, s)));
            cand_surface.push(surface);
            cand_comp.push(p.component);
        }
        patch_range.push(start..cand_w.len());
    }

    // What is left non-manifold within a component (a glue cut on a non-orientable
    // surface, a side left over at a non-manifold edge, a fallback patch on an existing
    // edge): triangles kept greedily in order, each directed edge once per component.
    let ncomp = surf.component_count;
    let mut alive = vec![true; cand_w.len()];
    // Only gluing cuts, non-manifold edges and fallback patches can leave conflicts.
    let suspect =
        surf.non_manifold_edges > 0 || surf.non_orientable > 0 || report.fallback_fills > 0;
    let conflicts = if suspect {
        check::check(&cand_w, Some((&cand_comp, ncomp)), wpos.len()).conflicts
    } else {
        Vec::new()
    };
    // A patch triangle on the (welded) corners of a kept triangle or of an earlier
    // patch triangle (its reverse, a zero-volume pillow, or the same triangle filled
    // from two loops through split copies of one vertex) is dropped, even where its
    // edges are free.
    // The patches' corner sets (few) go into the table and the kept triangles are looked
    // up in it, rather than the other way round.
    if !patches.is_empty() {
        let sorted = |t: usize| {
            let mut s = cand_w[t];
            s.sort_unstable();
            s
        };
        let mut sets: weld::GridMap<[u32; 3], u32> = weld::GridMap::default();
        for (t, live) in alive.iter_mut().enumerate().skip(tris.len()) {
            match sets.entry(sorted(t)) {
                // An earlier patch triangle has these corners.
                std::collections::hash_map::Entry::Occupied(_) => {
                    *live = false;
                    report.conflicts_dropped += 1;
                }
                std::collections::hash_map::Entry::Vacant(v) => {
                    v.insert(t as u32);
                }
            }
        }
        for t in 0..tris.len() {
            if let Some(&p) = sets.get(&sorted(t)) {
                if alive[p as usize] {
                    alive[p as usize] = false;
                    report.conflicts_dropped += 1;
                }
            }
        }
    }
    if !conflicts.is_empty() {
        let mut used: weld::GridMap<(u32, u32, u32), u8> = weld::GridMap::default();
        for &t in &conflicts {
            if !alive[t as usize] {
                continue;
            }
            let (c, tri) = (cand_comp[t as usize], cand_w[t as usize]);
            let sides = [0, 1, 2].map(|e| {
                let (a, b) = (tri[e], tri[(e + 1) % 3]);
                ((c, a.min(b), a.max(b)), if a < b { 1u8 } else { 2u8 })
            });
            if sides
                .iter()
                .all(|(key, bit)| used.get(key).copied().unwrap_or(0) & bit == 0)
            {
                for (key, bit) in sides {
                    *used.entry(key).or_default() |= bit;
                }
            } else {
                alive[t as usize] = false;
                report.conflicts_dropped += 1;
            }
        }
    }

    // Components renumbered by their first surviving triangle; outward orientation.
    let mut renumber = vec![u32::MAX; ncomp];
    let mut count = 0u32;
    for (t, &c) in cand_comp.iter().enumerate() {
        if alive[t] && renumber[c as usize] == u32::MAX {
            renumber[c as usize] = count;
            count += 1;
        }
    }
    let ncomp = count as usize;
    report.components = ncomp;
    let mut comp_flip = vec![false; ncomp];
    // Six times each component's signed volume, and its bounding-box diagonal.
    let mut volume = vec![0.0f64; ncomp];
    let mut size = vec![0.0f64; ncomp];
    {
        let mut origin = vec![None::<DVec3>; ncomp];
        let mut extent = vec![(DVec3::INFINITY, DVec3::NEG_INFINITY); ncomp];
        for (t, &[a, b, cc]) in cand_w.iter().enumerate() {
            if !alive[t] {
                continue;
            }
            let c = renumber[cand_comp[t] as usize] as usize;
            let (pa, pb, pc) = (wpos[a as usize], wpos[b as usize], wpos[cc as usize]);
            let o = *origin[c].get_or_insert(pa);
            volume[c] += (pa - o).dot((pb - o).cross(pc - o));
            let e = &mut extent[c];
            e.0 = e.0.min(pa).min(pb).min(pc);
            e.1 = e.1.max(pa).max(pb).max(pc);
        }
        for c in 0..ncomp {
            size[c] = (extent[c].1 - extent[c].0).length();
            // Negligible volume: a flat card or a sheet; keeps the majority orientation.
            comp_flip[c] = volume[c] < -1e-9 * size[c] * size[c] * size[c];
        }
    }
    report.components_flipped = comp_flip.iter().filter(|f| **f).count();

    // Refined patches onto the ½ level of the open surface's winding number.
    let fitted_patch = fit_patches(
        FitInput {
            patches: &patches,
            patch_range: &patch_range,
            alive: &alive,
            cand_w: &cand_w,
            cand_comp: &cand_comp,
            comp_flip: &comp_flip,
            renumber: &renumber,
            volume: &volume,
            size: &size,
            wpos,
            base_w,
            first_new: &first_new,
            kept_triangles: tris.len(),
        },
        &mut report,
        &mut added,
    );

    // Refined patches that were not fitted go back to their triangulation on the loop
    // (edge swaps moved the refined one off it); their interior vertices fall out with
    // `compact`. Only when none of the refined triangles was dropped as a conflict.
    for (pi, p) in patches.iter().enumerate() {
        if !p.fit || fitted_patch[pi] || !patch_range[pi].clone().all(|t| alive[t]) {
            continue;
        }
        let surface = cand_surface[patch_range[pi].start];
        for t in patch_range[pi].clone() {
            alive[t] = false;
        }
        for tri in &p.coarse {
            cand_w.push(tri.map(|s| to_w(pi, s)));
            cand_idx.push(tri.map(|s| to_idx(pi, s)));
            cand_surface.push(surface);
            cand_comp.push(p.component);
            alive.push(true);
        }
        report.fill_triangles = report.fill_triangles + p.coarse.len() - p.triangles.len();
        report.fill_vertices -= p.extra.len() - p.coarse_new;
    }

    let positions: Vec<DVec3> = (0..mesh.positions.len())
        .map(|i| {
            let e = topo.weld[i] as usize;
            if welded.leader[e] {
                mesh.positions[i]
            } else {
                wpos[wid[i] as usize]
            }
        })
        .chain(added.iter().map(|c| c.0))
        .collect();
    let mut normals = mesh.normals.clone();
    let mut uvs = mesh.uvs.clone();
    for c in &added {
        if let (Some(n), Some(cn)) = (normals.as_mut(), c.1) {
            n.push(cn);
        }
        if let (Some(u), Some(cu)) = (uvs.as_mut(), c.2) {
            u.push(cu);
        }
    }
    let mut out = Mesh {
        positions,
        normals,
        uvs,
        indices: Vec::with_capacity(total),
        surfaces: Vec::with_capacity(total),
        materials: mesh.materials.clone(),
    };
    let mut comps = Vec::with_capacity(total);
    let mut out_w = Vec::with_capacity(total);
    for t in 0..cand_w.len() {
        if !alive[t] {
            continue;
        }
        let c = renumber[cand_comp[t] as usize];
        let (mut idx, mut w) = (cand_idx[t], cand_w[t]);
        if comp_flip[c as usize] {
            idx.swap(1, 2);
            w.swap(1, 2);
        }
        out.indices.push(idx);
        out.surfaces.push(cand_surface[t]);
        out_w.push(w);
        comps.push(c);
    }
    out.compact();

    let mut whole = check::check(&out_w, None, wpos.len());
    let mut nw = wpos.len();
    if whole.global.fans > 0 {
        let diag = mesh.bounds().map_or(0.0, |(lo, hi)| (hi - lo).length());
        let distance = (2.0 * report.weld_distance).max(1e-6 * diag);
        let made = pinch::separate(&mut out, &mut out_w, nw, distance);
        report.pinches_separated = made;
        nw += made;
        whole = check::check(&out_w, None, nw);
    }
    let wpos_len = nw;
    // A closed whole has closed components; otherwise they are checked one by one.
    let closed_components = if whole.global.is_closed() {
        ncomp
    } else if ncomp == 1 {
        0
    } else {
        check::check(&out_w, Some((&comps, ncomp)), wpos_len).closed_components
    };
    report.boundary_edges_after = whole.global.boundary;
    report.non_manifold_edges_after = whole.global.non_manifold;
    report.closed_after = whole.global.is_closed();
    report.components_closed = closed_components;
    report.triangles_out = out.triangle_count();
    report.vertices_out = out.positions.len();
    Ok(Repaired {
        mesh: out,
        report,
        triangle_components: comps,
    })
}
