//! The prepared ground: tiles, their spatial grid, the per-vertex state, and the crater.
//!
//! One crater runs in three steps, all local to the triangles near it:
//!
//! 1. **Refine.** Triangles meeting the lip disc whose longest edge exceeds the target
//!    mark that edge; every triangle (of any tile) holding a marked edge splits it, by the
//!    patterns of [`refine::split`]. Edges are keyed by the welded positions of their ends,
//!    so the two sides of a tile seam (or of a UV seam) always split together. Rounds repeat
//!    until no edge in the disc is too long, then the target halves while fewer than the
//!    paper's `radius × multiplier` vertices lie in the radius. When an edge would take a
//!    tile past its vertex budget it is not split; edges are tried longest and nearest the
//!    centre first.
//! 2. **Displace.** Each welded vertex within the lip radius gets one displacement
//!    (applied to all its copies): the bowl lowers whatever is there; the lip raises by
//!    `min(lip, clamp − displacement)` and never lowers, so lips of overlapping craters
//!    never lift ground more than the largest clamp above its undisturbed height.
//! 3. **Normals** of every vertex next to a moved one are recomputed (area-weighted, across
//!    welded copies).

use glam::{DVec2, DVec3, Vec3};

use super::grid::{Grid, TriRef};
use super::refine::{self, bounds2, longest_edge, meets_disc};
use super::stamp::{DenseSet, Stamped};
use super::weld::Weld;
use super::{CraterError, CraterOptions, UpAxis, MAX_RADIUS};
use crate::clip::FxMap;
use crate::mesh::{Mesh, MeshError};

/// One ground mesh and its crater state.
///
/// Cloning keeps the spare capacity [`Ground::new`] reserved, so a clone's first crater
/// does not reallocate the buffers either.
#[derive(Debug, PartialEq)]
pub struct GroundTile {
    /// The mesh, in world coordinates.
    pub mesh: Mesh,
    /// Per vertex: its height above the undisturbed ground along the up axis, in metres
    /// (negative in a bowl). All zero for ground no crater has touched. Stored in files as
    /// the vertex attribute [`DISPLACEMENT_ATTRIBUTE`](super::DISPLACEMENT_ATTRIBUTE).
    pub displacement: Vec<f64>,
}

impl GroundTile {
    /// Undisturbed ground.
    #[must_use]
    pub fn new(mesh: Mesh) -> Self {
        let displacement = vec![0.0; mesh.positions.len()];
        GroundTile { mesh, displacement }
    }

    /// Ground with the state a previous crater left (one value per vertex).
    #[must_use]
    pub fn with_displacement(mesh: Mesh, displacement: Vec<f64>) -> Self {
        GroundTile { mesh, displacement }
    }

    /// Room for `vertices` more vertices and `triangles` more triangles in every buffer
    /// refinement grows.
    fn reserve(&mut self, vertices: usize, triangles: usize) {
        let m = &mut self.mesh;
        m.positions.reserve(vertices);
        if let Some(n) = &mut m.normals {
            n.reserve(vertices);
        }
        if let Some(uv) = &mut m.uvs {
            uv.reserve(vertices);
        }
        self.displacement.reserve(vertices);
        m.indices.reserve(triangles);
        m.surfaces.reserve(triangles);
    }
}

impl Clone for GroundTile {
    fn clone(&self) -> Self {
        let mut t = GroundTile {
            mesh: self.mesh.clone(),
            displacement: self.displacement.clone(),
        };
        let m = &self.mesh;
        t.reserve(
            m.positions.capacity() - m.positions.len(),
            m.indices.capacity() - m.indices.len(),
        );
        t
    }
}

/// Vertices (and twice as many triangles) of spare capacity [`Ground::new`] gives every
/// tile (at most its own size) on top of a sixteenth of its size: a crater of the default
/// refinement adds about a hundred vertices per metre of radius, and a tile's first
/// crater would otherwise copy all its buffers (milliseconds on a 100k-vertex tile) to
/// grow them.
const HEADROOM: usize = 4096;

/// How the ground is prepared.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct GroundOptions {
    /// The up axis. Default +Y (glTF).
    pub up: UpAxis,
    /// Vertices closer than this (in every coordinate) are the same point, across tiles:
    /// seams are refined and moved identically. Default `1e-7 ×` the diagonal of all tiles
    /// (3 mm on a 30 km tile). Each crater also caps it at a thousandth of its edge target.
    pub weld_tolerance: Option<f64>,
}

impl Default for GroundOptions {
    fn default() -> Self {
        GroundOptions {
            up: UpAxis::PosY,
            weld_tolerance: None,
        }
    }
}

impl GroundOptions {
    /// The options with another up axis.
    #[must_use]
    pub fn with_up(mut self, up: UpAxis) -> Self {
        self.up = up;
        self
    }

    /// The options with an explicit weld tolerance.
    #[must_use]
    pub fn with_weld_tolerance(mut self, tol: f64) -> Self {
        self.weld_tolerance = Some(tol);
        self
    }
}

/// What one crater did to one tile.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TileOutcome {
    /// Index of the tile.
    pub tile: usize,
    /// Vertices before the crater.
    pub vertices_before: usize,
    /// Vertices after refinement.
    pub vertices_after: usize,
    /// Triangles before the crater.
    pub triangles_before: usize,
    /// Triangles after refinement.
    pub triangles_after: usize,
    /// Vertices of this tile within the radius (horizontally) after refinement.
    pub vertices_in_radius: usize,
    /// Vertices that moved.
    pub vertices_moved: usize,
    /// True when the vertex budget stopped an edge of this tile from being split.
    pub budget_reached: bool,
}

/// What one crater did.
#[derive(Clone, Debug, PartialEq)]
pub struct CraterOutcome {
    /// The tiles the crater's lip disc meets, in tile order (empty: the crater missed).
    pub tiles: Vec<TileOutcome>,
    /// Distinct (welded) vertices within the radius, over all tiles.
    pub vertices_in_radius: usize,
    /// Vertices the paper's rule asks for: `ceil(radius × vertex_multiplier)`.
    pub vertices_required: usize,
    /// The edge target refinement ended with (`radius × max_edge_fraction`, halved per
    /// extra level the vertex count needed).
    pub max_edge: f64,
    /// Refinement rounds (one bisection of every marked edge each).
    pub rounds: usize,
    /// True when the budget bound in any tile.
    pub budget_reached: bool,
}

/// Per-crater working memory, kept between craters.
#[derive(Default, Clone)]
struct Scratch {
    weld: Weld,
    /// `(tile, vertex)` → weld id.
    vweld: Stamped,
    /// Triangles looked at by this crater, with their index in `known_list`.
    known: Stamped,
    known_list: Vec<TriRef>,
    /// Welded edge → the known triangles that have it.
    edges: EdgeIndex,
    /// Edges whose triangles were all found by a grid query.
    queried: FxMap<u64, ()>,
    children: Vec<[u32; 3]>,
    /// Per-round working sets, kept for their capacity.
    marked: FxMap<u64, ()>,
    /// Per accepted `(tile, vertex, vertex)` edge of this round: its midpoint, once made.
    mids: Vec<u32>,
    found: Vec<TriRef>,
    /// Triangles per tile when the crater began: later ones are this crater's, all known.
    first_new: Vec<u32>,
    /// Per known triangle (by its place in `known_list`): the edges it splits this round,
    /// and the triangles with a non-zero entry.
    kmask: Vec<u8>,
    /// Per known triangle and edge with its `kmask` bit: the edge's place in `mids`.
    kpair: Vec<[u32; 3]>,
    masked: Vec<TriRef>,
    /// The known triangles of one marked edge.
    tris: Vec<TriRef>,
    /// Weld ids counted (vertices in the radius).
    wset: DenseSet,
    /// Per weld id: its displacement, once `wdone` holds it.
    wdelta: Vec<f64>,
    wdone: DenseSet,
    /// `(tile, vertex)` already displaced.
    vseen: Stamped,
    /// Per weld id: its normal sum, once `nset` holds it (`nlist` in insertion order).
    nsum: Vec<DVec3>,
    nset: DenseSet,
    nlist: Vec<u32>,
}

/// Ground tiles prepared for craters: the spatial grid and the per-vertex state.
///
/// Preparation is linear in the number of triangles; a crater then costs time in
/// proportion to the triangles near it (and those it creates), not to the tile size.
#[derive(Clone)]
pub struct Ground {
    tiles: Vec<GroundTile>,
    up: UpAxis,
    tol: f64,
    grid: Grid,
    scratch: Scratch,
}

/// The known triangles having one welded edge: two on a manifold edge (or across a tile
/// seam), kept inline up to three; more (non-manifold edges) go to a boxed overflow, so
/// an entry of the edge map stays at 48 bytes.
#[derive(Clone, Default)]
struct EdgeTris {
    n: u8,
    inline: [TriRef; 3],
    // Boxed on purpose: a thin pointer keeps the common (inline) entry small.
    #[allow(clippy::box_collection)]
    more: Option<Box<Vec<TriRef>>>,
}

impl EdgeTris {
    fn push(&mut self, t: TriRef) {
        if usize::from(self.n) < self.inline.len() {
            self.inline[usize::from(self.n)] = t;
            self.n += 1;
        } else {
            self.more.get_or_insert_with(Box::default).push(t);
        }
    }

    /// Removes every occurrence of `t`, keeping the order of the others.
    fn remove(&mut self, t: TriRef) {
        if self.more.is_none() {
            let n = usize::from(self.n);
            let mut k = 0;
            for i in 0..n {
                if self.inline[i] != t {
                    self.inline[k] = self.inline[i];
                    k += 1;
                }
            }
            self.n = k as u8;
            return;
        }
        let rest: Vec<TriRef> = self.iter().filter(|&x| x != t).collect();
        if rest.len() == self.iter().count() {
            return;
        }
        *self = EdgeTris::default();
        for x in rest {
            self.push(x);
        }
    }

    fn iter(&self) -> impl Iterator<Item = TriRef> + '_ {
        self.inline[..usize::from(self.n)]
            .iter()
            .chain(self.more.iter().flat_map(|m| m.iter()))
            .copied()
    }
}

/// Welded edge → the known triangles that have it, without hashing: the edges of each
/// weld id (as the lower end of `edge_key`) chain from `head`, and a vertex has only a
/// few edges, so a look-up walks a short list of the per-crater, dense weld ids.
#[derive(Clone, Default)]
struct EdgeIndex {
    /// Per weld id: the first edge whose lower end it is.
    head: Vec<u32>,
    /// Per edge: the next edge of the same lower end, the upper end, the triangles.
    next: Vec<u32>,
    upper: Vec<u32>,
    tris: Vec<EdgeTris>,
}

impl EdgeIndex {
    fn clear(&mut self) {
        self.head.clear();
        self.next.clear();
        self.upper.clear();
        self.tris.clear();
    }

    fn reserve(&mut self, edges: usize, welds: usize) {
        self.head.reserve(welds);
        self.next.reserve(edges);
        self.upper.reserve(edges);
        self.tris.reserve(edges);
    }

    fn ends(key: u64) -> (usize, u32) {
        ((key >> 32) as usize, (key & 0xffff_ffff) as u32)
    }

    fn find(&self, key: u64) -> Option<usize> {
        let (lo, hi) = Self::ends(key);
        let mut e = *self.head.get(lo)?;
        while e != u32::MAX {
            if self.upper[e as usize] == hi {
                return Some(e as usize);
            }
            e = self.next[e as usize];
        }
        None
    }

    fn get(&self, key: u64) -> Option<&EdgeTris> {
        self.find(key).map(|e| &self.tris[e])
    }

    fn get_mut(&mut self, key: u64) -> Option<&mut EdgeTris> {
        self.find(key).map(|e| &mut self.tris[e])
    }

    /// The entry of `key`, created empty if absent.
    fn entry(&mut self, key: u64) -> &mut EdgeTris {
        let e = match self.find(key) {
            Some(e) => e,
            None => {
                let (lo, hi) = Self::ends(key);
                if self.head.len() <= lo {
                    self.head.resize(lo + 1, u32::MAX);
                }
                let e = self.tris.len();
                self.next.push(self.head[lo]);
                self.upper.push(hi);
                self.tris.push(EdgeTris::default());
                self.head[lo] = e as u32;
                e
            }
        };
        &mut self.tris[e]
    }
}

const MAX_ROUNDS: usize = 400;
const MAX_LEVELS: usize = 8;

fn edge_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    (u64::from(lo) << 32) | u64::from(hi)
}

fn vkey(tile: u32, v: u32) -> u64 {
    (u64::from(tile) << 32) | u64::from(v)
}

impl Ground {
    /// Prepares `tiles` for craters.
    ///
    /// # Errors
    /// [`CraterError::EmptyMesh`] for no tiles or an empty tile, [`CraterError::InvalidMesh`]
    /// for unusable buffers, [`CraterError::InvalidDisplacement`] for a state of the wrong
    /// length or with non-finite values, [`CraterError::InvalidOption`] for a bad weld
    /// tolerance.
    pub fn new(mut tiles: Vec<GroundTile>, options: &GroundOptions) -> Result<Ground, CraterError> {
        if tiles.is_empty() {
            return Err(CraterError::EmptyMesh { tile: 0 });
        }
        let up = options.up;
        let (mut lo3, mut hi3) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for (i, t) in tiles.iter().enumerate() {
            match t.mesh.validate() {
                Ok(_) | Err(MeshError::NoTrianglesLeft) => {}
                Err(MeshError::Empty) => return Err(CraterError::EmptyMesh { tile: i }),
                Err(source) => return Err(CraterError::InvalidMesh { tile: i, source }),
            }
            if t.displacement.len() != t.mesh.positions.len() {
                return Err(CraterError::InvalidDisplacement {
                    tile: i,
                    problem: format!(
                        "{} values for {} vertices",
                        t.displacement.len(),
                        t.mesh.positions.len()
                    ),
                });
            }
            if let Some(v) = t.displacement.iter().position(|d| !d.is_finite()) {
                return Err(CraterError::InvalidDisplacement {
                    tile: i,
                    problem: format!("vertex {v} has a non-finite value"),
                });
            }
            if let Some((a, b)) = t.mesh.bounds() {
                lo3 = lo3.min(a);
                hi3 = hi3.max(b);
            }
        }
        let tol = match options.weld_tolerance {
            Some(t) if t.is_finite() && t > 0.0 => t,
            Some(t) => {
                return Err(CraterError::InvalidOption {
                    name: "weld_tolerance",
                    value: t,
                    expected: "positive and finite",
                })
            }
            None => ((hi3 - lo3).length() * 1e-7).max(1e-12),
        };
        for t in &mut tiles {
            let (v, f) = (t.mesh.positions.len(), t.mesh.indices.len());
            t.reserve(HEADROOM.min(v) + v / 16, (2 * HEADROOM).min(f) + f / 16);
        }
        let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
        for t in &tiles {
            let m = &t.mesh;
            for tri in &m.indices {
                for &i in tri {
                    let p = up.horizontal(m.positions[i as usize]);
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
        }
        let counts: Vec<usize> = tiles.iter().map(|t| t.mesh.indices.len()).collect();
        let grid = Grid::build(lo, hi, &counts, |tile, k| {
            let m = &tiles[tile].mesh;
            m.indices[k].map(|i| up.horizontal(m.positions[i as usize]))
        });
        Ok(Ground {
            tiles,
            up,
            tol,
            grid,
            scratch: Scratch::default(),
        })
    }

    /// Prepares undisturbed meshes (all displacements zero).
    ///
    /// # Errors
    /// As [`Ground::new`].
    pub fn from_meshes(meshes: Vec<Mesh>, options: &GroundOptions) -> Result<Ground, CraterError> {
        Ground::new(meshes.into_iter().map(GroundTile::new).collect(), options)
    }

    /// The tiles, with the craters so far.
    #[must_use]
    pub fn tiles(&self) -> &[GroundTile] {
        &self.tiles
    }

    /// The tiles, giving up the prepared grid.
    #[must_use]
    pub fn into_tiles(self) -> Vec<GroundTile> {
        self.tiles
    }

    /// The up axis.
    #[must_use]
    pub fn up(&self) -> UpAxis {
        self.up
    }

    /// The weld tolerance in use (before the per-crater cap).
    #[must_use]
    pub fn weld_tolerance(&self) -> f64 {
        self.tol
    }

    /// The height (along the up axis) of the highest ground surface at `p`'s horizontal
    /// position, craters included; `None` where no tile lies under or over it. A look-up
    /// in the triangle grid, then an exact containment test per listed triangle.
    #[must_use]
    pub fn height_at(&self, p: DVec3) -> Option<f64> {
        let q = self.up.horizontal(p);
        let mut best: Option<f64> = None;
        self.grid.for_each(q, q, |t| {
            let Some(mesh) = self.tiles.get(t.tile as usize).map(|tile| &tile.mesh) else {
                return;
            };
            let Some(&[a, b, c]) = mesh.indices.get(t.tri as usize) else {
                return;
            };
            let corners = [a, b, c].map(|i| mesh.positions[i as usize]);
            let [pa, pb, pc] = corners.map(|v| self.up.horizontal(v));
            let area = (pb - pa).perp_dot(pc - pa);
            if area == 0.0 {
                return;
            }
            let wa = (pb - q).perp_dot(pc - q) / area;
            let wb = (pc - q).perp_dot(pa - q) / area;
            let wc = 1.0 - wa - wb;
            if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                return;
            }
            let [ha, hb, hc] = corners.map(|v| self.up.height(v));
            let h = wa * ha + wb * hb + wc * hc;
            best = Some(best.map_or(h, |b: f64| b.max(h)));
        });
        best
    }

    fn pos(&self, v: u64) -> DVec3 {
        self.tiles[(v >> 32) as usize].mesh.positions[(v & 0xffff_ffff) as usize]
    }

    fn corners(&self, t: TriRef) -> [u32; 3] {
        self.tiles[t.tile as usize].mesh.indices[t.tri as usize]
    }

    fn tri_pos(&self, t: TriRef) -> [DVec3; 3] {
        let m = &self.tiles[t.tile as usize].mesh;
        m.indices[t.tri as usize].map(|i| m.positions[i as usize])
    }

    fn tri_2d(&self, t: TriRef) -> [DVec2; 3] {
        self.tri_pos(t).map(|p| self.up.horizontal(p))
    }

    fn weld_of(&mut self, tile: u32, v: u32) -> u32 {
        if let Some(w) = self.scratch.vweld.get(tile, v) {
            return w;
        }
        let p = self.tiles[tile as usize].mesh.positions[v as usize];
        let w = self.scratch.weld.id(p);
        self.scratch.vweld.insert(tile, v, w);
        w
    }

    fn tri_weld(&mut self, t: TriRef) -> [u32; 3] {
        let c = self.corners(t);
        c.map(|v| self.weld_of(t.tile, v))
    }

    fn tri_keys(&mut self, t: TriRef) -> [u64; 3] {
        let w = self.tri_weld(t);
        [0, 1, 2].map(|i| edge_key(w[i], w[(i + 1) % 3]))
    }

    fn index_edges(&mut self, t: TriRef) {
        let w = self.tri_weld(t);
        for i in 0..3 {
            let (a, b) = (w[i], w[(i + 1) % 3]);
            if a != b {
                self.scratch.edges.entry(edge_key(a, b)).push(t);
            }
        }
    }

    /// Moves slot `t` in the edge lists from the edges `old` to its current edges.
    fn reindex_edges(&mut self, t: TriRef, old: [u64; 3]) {
        let w = self.tri_weld(t);
        let new = [0, 1, 2].map(|i| edge_key(w[i], w[(i + 1) % 3]));
        let distinct = |k: [u64; 3]| k[0] != k[1] && k[1] != k[2] && k[0] != k[2];
        // A welded-away edge (both ends one weld id) has key `edge_key(a, a)`, never
        // indexed; with repeated or such keys, fall back to removing and re-adding.
        let proper = |k: [u64; 3]| k.iter().all(|&k| k >> 32 != k & 0xffff_ffff);
        if distinct(old) && distinct(new) && proper(old) && proper(new) {
            for key in old {
                if !new.contains(&key) {
                    if let Some(list) = self.scratch.edges.get_mut(key) {
                        list.remove(t);
                    }
                }
            }
            for key in new {
                if !old.contains(&key) {
                    self.scratch.edges.entry(key).push(t);
                }
            }
        } else {
            for key in old {
                if let Some(list) = self.scratch.edges.get_mut(key) {
                    list.remove(t);
                }
            }
            self.index_edges(t);
        }
    }

    fn add_known(&mut self, t: TriRef) {
        if self.scratch.known.contains(t.tile, t.tri) {
            return;
        }
        let n = self.scratch.known_list.len() as u32;
        self.scratch.known.insert(t.tile, t.tri, n);
        self.scratch.known_list.push(t);
        self.index_edges(t);
    }

    /// Makes sure every triangle having edge `key` (ends at `a`, `b`) is known.
    fn complete_edge(&mut self, key: u64, a: DVec2, b: DVec2, square: (DVec2, DVec2)) {
        let (lo, hi) = (a.min(b), a.max(b));
        let inside =
            lo.x <= square.1.x && hi.x >= square.0.x && lo.y <= square.1.y && hi.y >= square.0.y;
        if inside || self.scratch.queried.contains_key(&key) {
            return;
        }
        self.scratch.queried.insert(key, ());
        let mid = (a + b) * 0.5;
        let mut found = std::mem::take(&mut self.scratch.found);
        found.clear();
        self.grid.for_each(mid, mid, |t| found.push(t));
        for &t in &found {
            let new = t.tri >= self.scratch.first_new[t.tile as usize];
            if new || self.scratch.known.contains(t.tile, t.tri) {
                continue;
            }
            if self.tri_keys(t).contains(&key) {
                self.add_known(t);
            }
        }
        self.scratch.found = found;
    }

    /// Digs a crater of `radius` whose centre is `centre` (the blast point; only its
    /// horizontal position matters, distances are measured across the up axis).
    ///
    /// # Errors
    /// [`CraterError::NonFiniteCentre`], [`CraterError::InvalidRadius`],
    /// [`CraterError::InvalidOption`]. A crater that meets no tile is not an error: its
    /// outcome lists no tiles.
    pub fn crater(
        &mut self,
        centre: DVec3,
        radius: f64,
        options: &CraterOptions,
    ) -> Result<CraterOutcome, CraterError> {
        if !centre.is_finite() {
            return Err(CraterError::NonFiniteCentre(centre.to_array()));
        }
        if !(radius.is_finite() && radius > 0.0 && radius <= MAX_RADIUS) {
            return Err(CraterError::InvalidRadius(radius));
        }
        options.validate()?;
        let profile = options.profile;
        let r = radius;
        let outer = profile.lip_radius(r);
        let c = self.up.horizontal(centre);
        let mut target = r * options.max_edge_fraction;
        let square = (c - DVec2::splat(outer), c + DVec2::splat(outer));

        let s = &mut self.scratch;
        s.weld.reset(self.tol.min(target * 1e-3));
        s.vweld.clear();
        s.known.clear();
        s.known_list.clear();
        s.edges.clear();
        s.queried.clear();
        // About 20 triangles per (lip radius / edge target)² (the disc at the target and
        // the graded ring around it): reserved so the maps do not rehash as they fill.
        let expected = (20.0 * (outer / target).powi(2)).min(1.0e6) as usize;
        s.edges.reserve(expected * 3 / 2, expected / 2);
        s.known_list.reserve(expected);
        s.weld.reserve(expected / 2);

        let before: Vec<(usize, usize)> = self
            .tiles
            .iter()
            .map(|t| (t.mesh.positions.len(), t.mesh.indices.len()))
            .collect();
        self.scratch.first_new = before.iter().map(|b| b.1 as u32).collect();
        let mut found = Vec::new();
        self.grid.for_each(square.0, square.1, |t| found.push(t));
        found.sort_unstable();
        found.dedup();
        for t in found {
            let (a, b) = bounds2(self.tri_2d(t));
            if a.x <= square.1.x && b.x >= square.0.x && a.y <= square.1.y && b.y >= square.0.y {
                self.add_known(t);
            }
        }

        // Refinement.
        let required = (r * options.vertex_multiplier).ceil() as usize;
        let mut budget_hit = vec![false; self.tiles.len()];
        let mut rounds = 0;
        let mut disc = outer;
        let mut level = 0;
        loop {
            let mut active = self.active(c, disc, target);
            while !active.is_empty() && rounds < MAX_ROUNDS {
                active = self.round(&active, c, disc, target, options, &mut budget_hit, square);
                rounds += 1;
            }
            let missed = self.scratch.known_list.is_empty();
            if missed || required == 0 || level >= MAX_LEVELS || rounds >= MAX_ROUNDS {
                break;
            }
            if self.welded_within(c, r) >= required || budget_hit.iter().any(|&b| b) {
                break;
            }
            // Not enough vertices in the radius (the paper's rule): halve the target there.
            level += 1;
            target *= 0.5;
            disc = r;
        }

        // Displacement, one value per welded vertex.
        let up = self.up.vector();
        let clamp = profile.lip_clamp(r);
        let mut in_radius = vec![0usize; self.tiles.len()];
        let mut moved = vec![0usize; self.tiles.len()];
        let mut touched = vec![false; self.tiles.len()];
        let mut welded_in = 0;
        let list = std::mem::take(&mut self.scratch.known_list);
        let mut deltas = std::mem::take(&mut self.scratch.wdelta);
        let mut done = std::mem::take(&mut self.scratch.wdone);
        let mut seen = std::mem::take(&mut self.scratch.vseen);
        let mut counted = std::mem::take(&mut self.scratch.wset);
        deltas.clear();
        deltas.resize(self.scratch.weld.reps.len(), 0.0);
        done.clear();
        seen.clear();
        counted.clear();
        for &t in &list {
            if !meets_disc(self.tri_2d(t), c, outer) {
                continue;
            }
            touched[t.tile as usize] = true;
            for v in self.corners(t) {
                if seen.get(t.tile, v).is_some() {
                    continue;
                }
                seen.insert(t.tile, v, 0);
                let w = self.weld_of(t.tile, v);
                if deltas.len() <= w as usize {
                    deltas.resize(w as usize + 1, 0.0);
                }
                let p = self.pos(vkey(t.tile, v));
                let tile = &mut self.tiles[t.tile as usize];
                let disp = tile.displacement[v as usize];
                let d = (self.up.horizontal(p) - c).length();
                if done.insert(w) {
                    deltas[w as usize] = if d <= r {
                        -profile.bowl(r, d)
                    } else if d < outer {
                        profile.lip(r, d).min(clamp - disp).max(0.0)
                    } else {
                        0.0
                    };
                }
                let delta = deltas[w as usize];
                if d <= r {
                    in_radius[t.tile as usize] += 1;
                    if counted.insert(w) {
                        welded_in += 1;
                    }
                }
                if delta != 0.0 {
                    tile.mesh.positions[v as usize] = p + up * delta;
                    tile.displacement[v as usize] = disp + delta;
                    moved[t.tile as usize] += 1;
                }
            }
        }
        self.scratch.known_list = list;
        self.scratch.wdone = done;
        self.scratch.vseen = seen;
        self.scratch.wset = counted;
        self.recompute_normals(&deltas, square);
        self.scratch.wdelta = deltas;

        let tiles = (0..self.tiles.len())
            .filter(|&i| touched[i])
            .map(|i| TileOutcome {
                tile: i,
                vertices_before: before[i].0,
                vertices_after: self.tiles[i].mesh.positions.len(),
                triangles_before: before[i].1,
                triangles_after: self.tiles[i].mesh.indices.len(),
                vertices_in_radius: in_radius[i],
                vertices_moved: moved[i],
                budget_reached: budget_hit[i],
            })
            .collect();
        Ok(CraterOutcome {
            tiles,
            vertices_in_radius: welded_in,
            vertices_required: required,
            max_edge: target,
            rounds,
            budget_reached: budget_hit.iter().any(|&b| b),
        })
    }

    /// Known triangles meeting the disc whose longest edge is above `target`.
    fn active(&self, c: DVec2, disc: f64, target: f64) -> Vec<TriRef> {
        self.scratch
            .known_list
            .iter()
            .copied()
            .filter(|&t| self.is_active(t, c, disc, target))
            .collect()
    }

    fn is_active(&self, t: TriRef, c: DVec2, disc: f64, target: f64) -> bool {
        let p = self.tri_pos(t);
        // The length `longest_edge` finds (its tie-break picks an edge, not a length).
        let mut best = -1.0;
        for i in 0..3 {
            let l = (p[(i + 1) % 3] - p[i]).length_squared();
            if l > best {
                best = l;
            }
        }
        best.sqrt() > target && meets_disc(p.map(|q| self.up.horizontal(q)), c, disc)
    }

    /// Distinct welded vertices of known triangles within `r` of `c`.
    fn welded_within(&mut self, c: DVec2, r: f64) -> usize {
        let mut set = std::mem::take(&mut self.scratch.wset);
        set.clear();
        let list = std::mem::take(&mut self.scratch.known_list);
        let mut n = 0;
        for &t in &list {
            let v = self.corners(t);
            for (k, p) in self.tri_pos(t).into_iter().enumerate() {
                if (self.up.horizontal(p) - c).length() <= r
                    && set.insert(self.weld_of(t.tile, v[k]))
                {
                    n += 1;
                }
            }
        }
        self.scratch.known_list = list;
        self.scratch.wset = set;
        n
    }

    /// One refinement round: marks the longest edge of every active triangle, splits every
    /// marked edge the budget allows on all triangles having it, returns the children
    /// still active.
    #[allow(clippy::too_many_arguments)]
    fn round(
        &mut self,
        active: &[TriRef],
        c: DVec2,
        disc: f64,
        target: f64,
        options: &CraterOptions,
        budget_hit: &mut [bool],
        square: (DVec2, DVec2),
    ) -> Vec<TriRef> {
        // Marks: (priority, key, ends).
        let mut marks: Vec<(f64, u64, DVec2, DVec2)> = Vec::with_capacity(active.len());
        let mut marked = std::mem::take(&mut self.scratch.marked);
        marked.clear();
        let outer = disc.max(1e-300);
        for &t in active {
            let p = self.tri_pos(t);
            let keys = self.tri_keys(t);
            let (i, len) = longest_edge(p, keys);
            if marked.insert(keys[i], ()).is_some() {
                continue;
            }
            let (a, b) = (self.up.horizontal(p[i]), self.up.horizontal(p[(i + 1) % 3]));
            let d = (((a + b) * 0.5) - c).length();
            // Longest and nearest first when the budget binds.
            let priority = len * (1.0 - d / (outer * 4.0)).max(0.05);
            marks.push((priority, keys[i], a, b));
        }
        marks.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        self.scratch.marked = marked;

        // Accept marks within the budget; record which edges of which triangle split.
        let mut mids = std::mem::take(&mut self.scratch.mids);
        mids.clear();
        let mut kpair = std::mem::take(&mut self.scratch.kpair);
        kpair.resize(self.scratch.known_list.len(), [u32::MAX; 3]);
        let mut kmask = std::mem::take(&mut self.scratch.kmask);
        kmask.resize(self.scratch.known_list.len(), 0);
        let mut masked = std::mem::take(&mut self.scratch.masked);
        masked.clear();
        let mut tris = std::mem::take(&mut self.scratch.tris);
        let mut pending = vec![0usize; self.tiles.len()];
        let mut cost: Vec<(u32, usize)> = Vec::new();
        let mut slots: Vec<(TriRef, usize, (u32, u32, u32))> = Vec::new();
        let mut ids: Vec<u32> = Vec::new();
        for &(_, key, a, b) in &marks {
            self.complete_edge(key, a, b, square);
            tris.clear();
            if let Some(list) = self.scratch.edges.get(key) {
                tris.extend(list.iter());
            }
            // complete_edge may have made more triangles known.
            kmask.resize(self.scratch.known_list.len(), 0);
            kpair.resize(self.scratch.known_list.len(), [u32::MAX; 3]);
            cost.clear();
            slots.clear();
            for &t in &tris {
                let keys = self.tri_keys(t);
                let Some(j) = keys.iter().position(|&k| k == key) else {
                    continue;
                };
                let v = self.corners(t);
                let (ia, ib) = (v[j].min(v[(j + 1) % 3]), v[j].max(v[(j + 1) % 3]));
                let pair = (t.tile, ia, ib);
                // Marks have distinct welded keys, and a vertex pair has one welded key:
                // only this mark's earlier slots can hold the same pair.
                let fresh = !slots.iter().any(|s| s.2 == pair);
                if fresh {
                    match cost.iter_mut().find(|e| e.0 == t.tile) {
                        Some(e) => e.1 += 1,
                        None => cost.push((t.tile, 1)),
                    }
                }
                slots.push((t, j, pair));
            }
            let mut over = false;
            for &(tile, n) in &cost {
                if self.tiles[tile as usize].mesh.positions.len() + pending[tile as usize] + n
                    > options.max_vertices
                {
                    budget_hit[tile as usize] = true;
                    over = true;
                }
            }
            if over {
                continue;
            }
            for &(tile, n) in &cost {
                pending[tile as usize] += n;
            }
            // Each distinct pair of this mark gets a place in `mids`.
            ids.clear();
            for (n, s) in slots.iter().enumerate() {
                let id = match slots[..n].iter().position(|x| x.2 == s.2) {
                    Some(p) => ids[p],
                    None => {
                        mids.push(u32::MAX);
                        (mids.len() - 1) as u32
                    }
                };
                ids.push(id);
            }
            for (&(t, j, _), &id) in slots.iter().zip(&ids) {
                let Some(k) = self.scratch.known.get(t.tile, t.tri) else {
                    continue;
                };
                let m = &mut kmask[k as usize];
                if *m == 0 {
                    masked.push(t);
                }
                *m |= 1 << j;
                kpair[k as usize][j] = id;
            }
        }

        // Split, in triangle order.
        masked.sort_unstable();
        let mut order: Vec<(TriRef, u8, [u32; 3])> = Vec::with_capacity(masked.len());
        for &t in &masked {
            if let Some(k) = self.scratch.known.get(t.tile, t.tri) {
                let k = k as usize;
                order.push((t, std::mem::take(&mut kmask[k]), kpair[k]));
            }
        }
        self.scratch.kmask = kmask;
        self.scratch.kpair = kpair;
        self.scratch.masked = masked;
        self.scratch.tris = tris;
        let mut next = Vec::new();
        let mut children = std::mem::take(&mut self.scratch.children);
        for (t, mask, place) in order {
            // The parent's edges; child 0 takes over its slot, and the edge lists of the
            // edges the two share are left alone (the lists' order does not matter).
            let old = self.tri_keys(t);
            let v = self.corners(t);
            let mut mid = [None; 3];
            for (j, slot) in mid.iter_mut().enumerate() {
                if mask >> j & 1 == 0 {
                    continue;
                }
                let (a, b) = (v[j], v[(j + 1) % 3]);
                let id = place[j] as usize;
                if mids[id] == u32::MAX {
                    mids[id] = self.midpoint(t.tile, a, b);
                }
                *slot = Some(mids[id]);
            }
            let tile = &self.tiles[t.tile as usize];
            refine::split(v, mid, |i| tile.mesh.positions[i as usize], &mut children);
            let surface = tile.mesh.surfaces[t.tri as usize];
            for (k, &child) in children.iter().enumerate() {
                let r = if k == 0 {
                    self.tiles[t.tile as usize].mesh.indices[t.tri as usize] = child;
                    self.reindex_edges(t, old);
                    t
                } else {
                    let m = &mut self.tiles[t.tile as usize].mesh;
                    let r = TriRef {
                        tile: t.tile,
                        tri: m.indices.len() as u32,
                    };
                    m.indices.push(child);
                    m.surfaces.push(surface);
                    let (lo, hi) = bounds2(self.tri_2d(r));
                    self.grid.insert(r, lo, hi);
                    self.add_known(r);
                    r
                };
                if self.is_active(r, c, disc, target) {
                    next.push(r);
                }
            }
        }
        self.scratch.children = children;
        self.scratch.mids = mids;
        next
    }

    /// A new vertex of `tile` halfway between `a` and `b`, attributes interpolated.
    fn midpoint(&mut self, tile: u32, a: u32, b: u32) -> u32 {
        let t = &mut self.tiles[tile as usize];
        let m = &mut t.mesh;
        let (a, b) = (a as usize, b as usize);
        // (pa + pb) / 2 is symmetric in IEEE arithmetic: both sides of a seam agree.
        let p = (m.positions[a] + m.positions[b]) * 0.5;
        let i = m.positions.len() as u32;
        m.positions.push(p);
        if let Some(n) = &mut m.normals {
            let s = n[a] + n[b];
            n.push(s.try_normalize().unwrap_or(n[a]));
        }
        if let Some(uv) = &mut m.uvs {
            uv.push((uv[a] + uv[b]) * 0.5);
        }
        t.displacement
            .push((t.displacement[a] + t.displacement[b]) * 0.5);
        let w = self.scratch.weld.id(p);
        self.scratch.vweld.insert(tile, i, w);
        i
    }

    /// Area-weighted normals, across welded copies, for every vertex of a triangle that
    /// has a moved vertex.
    fn recompute_normals(&mut self, deltas: &[f64], square: (DVec2, DVec2)) {
        if self.tiles.iter().all(|t| t.mesh.normals.is_none()) {
            return;
        }
        let moved = |w: &u32| deltas.get(*w as usize).is_some_and(|&d| d != 0.0);
        let list = std::mem::take(&mut self.scratch.known_list);
        let mut sums = std::mem::take(&mut self.scratch.nsum);
        let mut has = std::mem::take(&mut self.scratch.nset);
        let mut keys = std::mem::take(&mut self.scratch.nlist);
        has.clear();
        keys.clear();
        let mut members: Vec<(u32, u32, u32)> = Vec::new();
        for &t in &list {
            let w = self.tri_weld(t);
            if w.iter().any(moved) {
                let v = self.corners(t);
                for (k, &wk) in w.iter().enumerate() {
                    if has.insert(wk) {
                        if sums.len() <= wk as usize {
                            sums.resize(wk as usize + 1, DVec3::ZERO);
                        }
                        sums[wk as usize] = DVec3::ZERO;
                        keys.push(wk);
                    }
                    members.push((t.tile, v[k], wk));
                }
            }
        }
        if keys.is_empty() {
            self.scratch.known_list = list;
            self.scratch.nsum = sums;
            self.scratch.nset = has;
            self.scratch.nlist = keys;
            return;
        }
        let face = |p: [DVec3; 3]| (p[1] - p[0]).cross(p[2] - p[0]);
        for &t in &list {
            let w = self.tri_weld(t);
            if w.iter().any(|&x| has.contains(x)) {
                let n = face(self.tri_pos(t));
                for wk in w {
                    if has.contains(wk) {
                        sums[wk as usize] += n;
                    }
                }
            }
        }
        self.scratch.known_list = list;
        // Vertices outside the query square may have triangles this crater never saw.
        let mut outside: Vec<u32> = keys
            .iter()
            .copied()
            .filter(|&w| {
                let p = self.up.horizontal(self.scratch.weld.reps[w as usize]);
                p.x < square.0.x || p.y < square.0.y || p.x > square.1.x || p.y > square.1.y
            })
            .collect();
        outside.sort_unstable();
        for w in outside {
            let p = self.up.horizontal(self.scratch.weld.reps[w as usize]);
            let mut found = Vec::new();
            self.grid.for_each(p, p, |t| found.push(t));
            found.sort_unstable();
            found.dedup();
            for t in found {
                if self.scratch.known.contains(t.tile, t.tri) {
                    continue;
                }
                let tw = self.tri_weld(t);
                if let Some(k) = tw.iter().position(|&x| x == w) {
                    sums[w as usize] += face(self.tri_pos(t));
                    members.push((t.tile, self.corners(t)[k], w));
                }
            }
        }
        for &(tile, v, w) in &members {
            let n = sums[w as usize];
            if let Some(normals) = &mut self.tiles[tile as usize].mesh.normals {
                if let Some(unit) = n.try_normalize() {
                    normals[v as usize] = unit.as_vec3();
                } else if normals[v as usize] == Vec3::ZERO {
                    normals[v as usize] = self.up.vector().as_vec3();
                }
            }
        }
        self.scratch.nsum = sums;
        self.scratch.nset = has;
        self.scratch.nlist = keys;
    }
}
