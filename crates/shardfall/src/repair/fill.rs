//! Hole filling: one boundary loop in, a patch of triangles on its vertices out.
//!
//! - Three edges: one triangle.
//! - Near-planar loops (every point within [`PLANAR`] × the loop's radius of its
//!   best-fit plane): projected on that plane and triangulated by the cutter's cap
//!   triangulation (fan when strictly convex, else spade's constrained Delaunay
//!   triangulation, accepted only when its boundary is exactly the loop, i.e. when the
//!   projected polygon is simple).
//! - Otherwise, and when the projection is not simple: the minimal-area triangulation
//!   by dynamic programming over the loop (the area term of Liepa 2003), for loops of
//!   up to [`DP_MAX_EDGES`] edges; O(n³).
//! - Larger non-planar or non-simple loops: ear clipping on the best-fit-plane
//!   projection (adds no vertex; always closes the loop, may fold).
//!
//! Patch triangles run against the loop's half-edges, so they agree with the
//! surrounding orientation. Diagonals that already are edges of the mesh are avoided by
//! the dynamic programme (they would make the edge non-manifold).

use glam::{DVec2, DVec3};

use super::refine::{refine, NewVertex, NEW};
use super::surface::Surface;
use crate::clip::triangulate::triangulate;
use crate::mesh::plane_axes;

/// Largest loop (in edges) triangulated by the O(n³) minimal-area programme.
pub(crate) const DP_MAX_EDGES: usize = 400;

/// Loops whose points all lie within this fraction of the loop's radius from the
/// best-fit plane count as planar.
pub(crate) const PLANAR: f64 = 1e-2;

/// Patches whose normal, dotted with the summed normals of the triangles on the loop,
/// is below this fraction of the product of the magnitudes (the sum taken of the
/// normals' lengths) face against the surface: the loop bounds a sheet, not a hole.
const SHEET_COSINE: f64 = -0.9;

/// A filled hole.
pub(crate) struct Patch {
    /// Triangles on split vertices.
    pub triangles: Vec<[u32; 3]>,
    /// Component of the loop.
    pub component: u32,
    /// A kept triangle on the loop (the patch takes its surface id).
    pub surface_of: u32,
    /// The ear-clipping fallback was used.
    pub fallback: bool,
    /// New vertices, named `NEW | k` in [`Patch::triangles`]: the centre of a fan (when
    /// every triangulation on the loop's own vertices needed a diagonal that already is
    /// a mesh edge), and the interior vertices of a refined patch.
    pub extra: Vec<NewVertex>,
    /// The patch was refined (its loop is not planar): its new vertices are to be moved
    /// onto the ½ level of the open surface's winding number.
    pub fit: bool,
    /// The loop's radius (largest distance of a loop vertex from the loop's centroid).
    pub radius: f64,
    /// For a refined patch: its triangulation before refinement (on the loop's vertices
    /// and the first `coarse_new` new ones), used when it is not fitted after all.
    pub coarse: Vec<[u32; 3]>,
    /// New vertices `coarse` uses (a fan's centre: 1; else 0).
    pub coarse_new: usize,
    /// Area of the patch on its loop, and the loop's largest distance from its
    /// best-fit plane (together a cheap bound on how far the level can be).
    pub area: f64,
    pub off_plane: f64,
}

/// Loops whose points all lie within this fraction of the loop's radius from their
/// best-fit plane are planar to rounding: the flat patch already lies on the winding
/// number's ½ level, and is not refined.
const FLAT: f64 = 1e-9;

/// A refined patch's edges are at least the loop's radius over this.
const RESOLUTION: f64 = 12.0;

/// Why a loop was not filled.
pub(crate) enum Open {
    /// The patch would face against the surface around it.
    Sheet,
    /// No area.
    Degenerate,
}

fn area_vector(p: &[DVec3]) -> DVec3 {
    // Newell's formula about the first point (precision at large coordinates).
    let o = p[0];
    let n = p.len();
    (1..n.saturating_sub(1))
        .map(|k| (p[k] - o).cross(p[k + 1] - o))
        .sum::<DVec3>()
        * 0.5
}

/// Fills `hole` (boundary half-edges in loop order) of `surf`.
pub(crate) fn fill(
    hole: &[(u32, u32)],
    surf: &Surface,
    pos: &[DVec3],
    fill_sheets: bool,
    refined: bool,
) -> Result<Patch, Open> {
    // The patch polygon runs against the boundary: reversed loop.
    let poly: Vec<u32> = hole.iter().rev().map(|h| h.0).collect();
    let pts: Vec<DVec3> = poly
        .iter()
        .map(|&s| pos[surf.split_w[s as usize] as usize])
        .collect();
    let n = pts.len();
    let first_t = hole[0].1 / 3;
    let mut patch = Patch {
        triangles: Vec::new(),
        component: surf.component[first_t as usize],
        surface_of: first_t,
        fallback: false,
        extra: Vec::new(),
        fit: false,
        radius: 0.0,
        coarse: Vec::new(),
        coarse_new: 0,
        area: 0.0,
        off_plane: 0.0,
    };
    let normal = area_vector(&pts);
    // Surrounding orientation: area vectors of the triangles on the loop, compared with
    // the sum of their magnitudes, so that the walls of a tube (whose normals cancel)
    // never look like a sheet, while a flat card (all normals alike) does.
    let (around, weight) = hole.iter().fold((DVec3::ZERO, 0.0), |(sum, w), h| {
        let [a, b, c] = surf.oriented((h.1 / 3) as usize);
        let (pa, pb, pc) = (pos[a as usize], pos[b as usize], pos[c as usize]);
        let n = (pb - pa).cross(pc - pa);
        (sum + n, w + n.length())
    });
    let ln = normal.length();
    if !fill_sheets && ln > 0.0 && weight > 0.0 && normal.dot(around) < SHEET_COSINE * ln * weight {
        return Err(Open::Sheet);
    }
    if n == 3 {
        if ln == 0.0 || !ln.is_finite() {
            return Err(Open::Degenerate);
        }
        patch.triangles.push([poly[0], poly[1], poly[2]]);
        return Ok(patch);
    }
    let exists = |i: usize, k: usize| {
        surf.edges.exists(
            surf.split_w[poly[i] as usize],
            surf.split_w[poly[k] as usize],
        )
    };
    let centre = pts.iter().sum::<DVec3>() / n as f64;
    let radius = pts
        .iter()
        .map(|p| (*p - centre).length())
        .fold(0.0, f64::max);
    let off_plane = if ln > 0.0 {
        let unit = normal / ln;
        pts.iter()
            .map(|p| ((*p - centre).dot(unit)).abs())
            .fold(0.0, f64::max)
    } else {
        f64::INFINITY
    };
    let planar = off_plane <= PLANAR * radius;
    patch.radius = radius;
    patch.off_plane = off_plane.min(radius);
    let project = || -> Vec<DVec2> {
        let (u, v) = plane_axes(normal);
        pts.iter()
            .map(|p| DVec2::new((*p - centre).dot(u), (*p - centre).dot(v)))
            .collect()
    };
    let mut local: Vec<[u32; 3]> = Vec::new();
    // New vertices already in `local` (local ids from `n`): a fan's centre.
    let mut start: Vec<(DVec3, Vec<u32>, f64)> = Vec::new();
    if planar {
        let loops = vec![(0..n as u32).collect::<Vec<u32>>()];
        let fell = triangulate(&project(), &loops, &mut local);
        let clean = !fell && diagonals_ok(&local, n, &exists);
        if !clean {
            local.clear();
        }
    }
    if local.is_empty() && n <= DP_MAX_EDGES {
        if let Some(t) = min_area(&pts, &exists) {
            local = t;
        } else if let Some((c, fan)) = centre_fan(&pts) {
            // Every triangulation on the loop's vertices reuses a mesh edge (a loop
            // whose opposite corners are already joined elsewhere): a new vertex.
            local = fan;
            start.push((c, (0..n as u32).collect(), 0.0));
        }
    }
    if local.is_empty() {
        if !ln.is_finite() || ln == 0.0 {
            return Err(Open::Degenerate);
        }
        let loops = vec![(0..n as u32).collect::<Vec<u32>>()];
        triangulate(&project(), &loops, &mut local);
        // Unlike the paths above, this one may use diagonals that are mesh edges: its
        // triangles go through the conflict check.
        patch.fallback = true;
    }
    // Every patch triangle must have area (a loop with collinear stretches that no
    // triangulation can avoid stays open rather than gain zero-area triangles; a fan
    // was checked when it was made).
    let flat = start.is_empty()
        && local.iter().any(|t| {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            let n = (b - a).cross(c - a);
            n == DVec3::ZERO || !n.is_finite()
        });
    if flat {
        return Err(Open::Degenerate);
    }
    // Edge length of the surrounding mesh at each loop vertex: the mean of its two
    // loop edges.
    let sigma: Vec<f64> = (0..n)
        .map(|i| {
            0.5 * ((pts[i] - pts[(i + n - 1) % n]).length() + (pts[(i + 1) % n] - pts[i]).length())
        })
        .collect();
    if let Some(s) = start.first_mut() {
        s.2 = sigma.iter().sum::<f64>() / n as f64;
    }
    let curved = off_plane > FLAT * radius;
    let id = |i: u32| {
        if (i as usize) < n {
            poly[i as usize]
        } else {
            NEW | (i - n as u32)
        }
    };
    let (local, new) = if refined && curved && !patch.fallback {
        patch.coarse = local.iter().map(|t| t.map(id)).collect();
        patch.coarse_new = start.len();
        let at = |i: u32| {
            if (i as usize) < n {
                pts[i as usize]
            } else {
                start[i as usize - n].0
            }
        };
        patch.area = local
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(at);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        // The level surface curves on the scale of the hole, not of the mesh's edges:
        // the patch needs no edge shorter than a twelfth of the loop's radius.
        let r = refine(&pts, &sigma, radius / RESOLUTION, local, start, &exists);
        patch.fit = !r.positions.is_empty();
        let new: Vec<(DVec3, Vec<u32>, f64)> = r
            .positions
            .into_iter()
            .zip(r.parents)
            .zip(r.sigma)
            .map(|((p, par), s)| (p, par, s))
            .collect();
        (r.triangles, new)
    } else {
        (local, start)
    };
    patch.triangles = local.iter().map(|t| t.map(id)).collect();
    patch.extra = new
        .into_iter()
        .map(|(position, parents, sigma)| NewVertex {
            position,
            parents: parents.into_iter().map(id).collect(),
            sigma,
        })
        .collect();
    Ok(patch)
}

/// A fan from the loop's centroid (local id `n`) to each of its edges, in loop order;
/// `None` when a fan triangle would have no area.
fn centre_fan(pts: &[DVec3]) -> Option<(DVec3, Vec<[u32; 3]>)> {
    let n = pts.len();
    let centre = pts.iter().sum::<DVec3>() / n as f64;
    let mut tris = Vec::with_capacity(n);
    for i in 0..n {
        let j = (i + 1) % n;
        let area = (pts[j] - pts[i]).cross(centre - pts[i]);
        if area == DVec3::ZERO || !area.is_finite() {
            return None;
        }
        tris.push([i as u32, j as u32, n as u32]);
    }
    Some((centre, tris))
}

/// True when no diagonal of the triangulation of the `n`-gon is already a mesh edge.
fn diagonals_ok(tris: &[[u32; 3]], n: usize, exists: &impl Fn(usize, usize) -> bool) -> bool {
    tris.iter().all(|t| {
        (0..3).all(|k| {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let side = (a + 1) % n == b || (b + 1) % n == a;
            side || !exists(a, b)
        })
    })
}

/// Minimal-area triangulation of the closed polygon `pts` (triangles `(i, m, k)` with
/// `i < m < k`, so they follow the polygon's order); diagonals for which `exists` holds
/// are not used. `None` when every triangulation needs one.
fn min_area(pts: &[DVec3], exists: &impl Fn(usize, usize) -> bool) -> Option<Vec<[u32; 3]>> {
    let n = pts.len();
    let at = |i: usize, k: usize| i * n + k;
    // Zero-area triangles only as a last resort: each costs more than any real patch.
    let scale = pts
        .iter()
        .map(|p| (*p - pts[0]).length_squared())
        .fold(0.0, f64::max);
    let penalty = scale * n as f64 * 1e3;
    let mut cost = vec![0.0f64; n * n];
    let mut choice = vec![u32::MAX; n * n];
    for len in 2..n {
        for i in 0..n - len {
            let k = i + len;
            if !(i == 0 && k == n - 1) && exists(i, k) {
                cost[at(i, k)] = f64::INFINITY;
                continue;
            }
            let mut best = f64::INFINITY;
            let mut arg = u32::MAX;
            for m in i + 1..k {
                let c = cost[at(i, m)] + cost[at(m, k)];
                if c >= best {
                    continue;
                }
                let area = (pts[m] - pts[i]).cross(pts[k] - pts[i]).length();
                let c = c + if area > 0.0 { area } else { penalty };
                if c < best {
                    best = c;
                    arg = m as u32;
                }
            }
            cost[at(i, k)] = best;
            choice[at(i, k)] = arg;
        }
    }
    if !cost[at(0, n - 1)].is_finite() {
        return None;
    }
    let mut out = Vec::with_capacity(n - 2);
    let mut stack = vec![(0usize, n - 1)];
    while let Some((i, k)) = stack.pop() {
        if k < i + 2 {
            continue;
        }
        let m = choice[at(i, k)];
        if m == u32::MAX {
            return None;
        }
        let m = m as usize;
        out.push([i as u32, m as u32, k as u32]);
        stack.push((i, m));
        stack.push((m, k));
    }
    Some(out)
}
