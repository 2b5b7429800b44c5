//! From surface triangles and caps to fragments: group by cell and mesh component, split
//! into connected pieces, attach attributes, compute mass properties and bonds.

use super::caps::{CapScratch, Caps};
use super::cut::{Attr, Cut, FxMap, CLIPPED, MAX_TRIANGLES, WHOLE_BIT};
use super::{FractureError, FractureStats};
use crate::fragment::mass::{volume_is_rounding, MassSums};
use crate::fragment::{Bond, Fragment, FragmentSet, MassProperties};
use crate::math::union_find::find;
use crate::mesh::{plane_axes, Mesh, SurfaceId};
use glam::{DVec2, DVec3, Vec2, Vec3};

impl Cut<'_> {
    /// Builds the caps, then the fragments and their bonds.
    pub(crate) fn finish(
        mut self,
        scratch: &mut Scratch,
        buffers: &mut super::cut::Buffers,
    ) -> Result<(FragmentSet, FractureStats), FractureError> {
        let tc = std::time::Instant::now();
        // Surface triangles (whole ones and clipped pieces) grouped by (cell, comp): a
        // counting sort by cell in triangle order (a clipped triangle's pieces in the order
        // they were made), then a stable sort by component inside each cell (one linear
        // pass for the usual one-component mesh). An entry is a whole triangle's index with
        // `WHOLE_BIT` set, or a piece's index in `surf`.
        if self.surf.len() >= MAX_TRIANGLES {
            return Err(FractureError::TooLarge {
                triangles: self.surf.len(),
                limit: MAX_TRIANGLES,
            });
        }
        let ncells = self.cx.cells.len();
        let tri_cell = &self.tri_cell;
        let mut cell_start = vec![0u32; ncells + 1];
        {
            // Four histograms, triangle `t` counted in the `t % 4`-th (slot `ncells` takes
            // the triangles that are not whole): neighbouring triangles mostly share a
            // cell, and one histogram would wait on its last add each time.
            let mut hist = vec![0u32; 4 * (ncells + 1)];
            let slot = |c: u32| (c as usize).min(ncells);
            let mut quads = tri_cell.chunks_exact(4);
            for q in &mut quads {
                for (k, &c) in q.iter().enumerate() {
                    hist[k * (ncells + 1) + slot(c)] += 1;
                }
            }
            for &c in quads.remainder() {
                hist[slot(c)] += 1;
            }
            for c in 0..ncells {
                cell_start[c + 1] = (0..4).map(|k| hist[k * (ncells + 1) + c]).sum();
            }
        }
        for t in &self.surf {
            cell_start[t.cell as usize + 1] += 1;
        }
        for c in 0..ncells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut order = vec![0u32; cell_start[ncells] as usize];
        {
            let mut fill = cell_start.clone();
            let mut piece = 0usize;
            // The fill position of cell `cur` is held in `pos` (as the counts above).
            let (mut cur, mut pos) = (u32::MAX, 0u32);
            for (t, &c) in tri_cell.iter().enumerate() {
                if (c as usize) < ncells {
                    if c != cur {
                        if let Some(f) = fill.get_mut(cur as usize) {
                            *f = pos;
                        }
                        (cur, pos) = (c, fill[c as usize]);
                    }
                    order[pos as usize] = t as u32 | WHOLE_BIT;
                    pos += 1;
                } else if c == CLIPPED {
                    if let Some(f) = fill.get_mut(cur as usize) {
                        *f = pos;
                    }
                    cur = u32::MAX;
                    while let Some(p) = self.surf.get(piece).filter(|p| p.source == t as u32) {
                        order[fill[p.cell as usize] as usize] = piece as u32;
                        fill[p.cell as usize] += 1;
                        piece += 1;
                    }
                }
            }
        }
        let key = |e: u32| -> (u32, u32) {
            if e & WHOLE_BIT != 0 {
                let t = (e & !WHOLE_BIT) as usize;
                (tri_cell[t], self.comp_of_tri[t])
            } else {
                let p = &self.surf[e as usize];
                (p.cell, p.comp)
            }
        };
        if self.comps > 1 {
            for c in 0..ncells {
                let slice = &mut order[cell_start[c] as usize..cell_start[c + 1] as usize];
                if slice.len() > 1 {
                    slice.sort_by_key(|&e| key(e).1);
                }
            }
        }
        // (cell, comp) of every group with a surface triangle, ascending, and its range.
        let mut touched: Vec<(u32, u32)> = Vec::with_capacity(ncells * self.comps.min(4));
        let mut ranges: Vec<(u32, u32)> = Vec::with_capacity(ncells * self.comps.min(4));
        if self.comps == 1 {
            // One component: a group per cell with a triangle.
            for c in 0..ncells {
                let (r0, r1) = (cell_start[c], cell_start[c + 1]);
                if r1 > r0 {
                    touched.push((c as u32, key(order[r0 as usize]).1));
                    ranges.push((r0, r1));
                }
            }
        } else {
            for (i, &e) in order.iter().enumerate() {
                let k = key(e);
                if touched.last() != Some(&k) {
                    touched.push(k);
                    ranges.push((i as u32, i as u32));
                }
                if let Some(r) = ranges.last_mut() {
                    r.1 += 1;
                }
            }
        }
        let tc0 = std::time::Instant::now();
        let caps = self.build_caps(&touched, &mut scratch.caps)?;
        let tc1 = std::time::Instant::now();
        let Caps {
            caps,
            full_cells,
            fallbacks,
            failures,
        } = caps;
        // Every group: touched, or wholly inside the solid (no surface triangle).
        let mut groups: Vec<((u32, u32), (u32, u32))> = touched
            .iter()
            .copied()
            .zip(ranges.iter().copied())
            .collect();
        groups.extend(full_cells.iter().map(|&k| (k, (0, 0))));
        groups.sort_unstable_by_key(|g| g.0);
        // The cap sides each group takes, in cap order; `cap_base` numbers cap triangles.
        let mut sides: Vec<((u32, u32), u32, bool)> = Vec::with_capacity(2 * caps.len());
        let mut cap_base = Vec::with_capacity(caps.len() + 1);
        cap_base.push(0u32);
        for (ci, cap) in caps.iter().enumerate() {
            let face = &self.cx.faces[cap.face as usize];
            for (cell, rev) in [(face.front, false), (face.back, true)] {
                if groups
                    .binary_search_by_key(&(cell, cap.comp), |g| g.0)
                    .is_ok()
                {
                    sides.push(((cell, cap.comp), ci as u32, rev));
                }
            }
            cap_base.push(cap_base[ci] + cap.tris.len() as u32);
        }
        sides.sort_by_key(|s| s.0);
        let cap_tris = *cap_base.last().unwrap_or(&0) as usize;
        // Fragment of every cap triangle, per side, for the bonds.
        let mut owner = [vec![u32::MAX; cap_tris], vec![u32::MAX; cap_tris]];
        let mut fragments = Vec::with_capacity(groups.len());
        let mut dust = 0usize;
        // Each group's cap sides (a range of `sides`, which is sorted by group).
        let mut group_sides = Vec::with_capacity(groups.len());
        let mut next_side = 0;
        for &(key, _) in &groups {
            while next_side < sides.len() && sides[next_side].0 < key {
                next_side += 1;
            }
            let first_side = next_side;
            while next_side < sides.len() && sides[next_side].0 == key {
                next_side += 1;
            }
            group_sides.push(first_side..next_side);
        }
        let built = self.build_groups(&groups, &group_sides, &sides, &order, &caps, scratch);
        let tc2 = std::time::Instant::now();
        for (g, out) in built.into_iter().enumerate() {
            let cell = groups[g].0 .0;
            let group_sides = &sides[group_sides[g].clone()];
            // Cap triangles of the group, in group order: (side of `owner`, cap triangle).
            let mut cap_refs = Vec::new();
            if out.cap_piece.is_some() {
                for &(_, ci, rev) in group_sides {
                    let base = cap_base[ci as usize];
                    for t in 0..caps[ci as usize].tris.len() as u32 {
                        cap_refs.push((usize::from(rev), (base + t) as usize));
                    }
                }
            }
            for (p, piece) in out.pieces.into_iter().enumerate() {
                let index = fragments.len() as u32;
                let Some(mass) = piece.mass else {
                    dust += 1;
                    continue;
                };
                let mut uncut = piece.uncut;
                match &out.cap_piece {
                    // One piece: every cap side of the group is its.
                    None => {
                        for &(_, ci, rev) in group_sides {
                            let base = cap_base[ci as usize] as usize;
                            let n = caps[ci as usize].tris.len();
                            owner[usize::from(rev)][base..base + n].fill(index);
                        }
                    }
                    Some(cap_piece) => {
                        for (&(side, k), &q) in cap_refs.iter().zip(cap_piece) {
                            if q as usize == p {
                                owner[side][k] = index;
                                uncut = false;
                            }
                        }
                    }
                }
                fragments.push(Fragment {
                    cell,
                    mesh: piece.mesh,
                    mass,
                    bounds: piece.bounds,
                    uncut,
                });
            }
        }
        if self.profile {
            eprintln!(
                "  sort {:.3} caps {:.3} groups {:.3} fragments {:.3}",
                (tc0 - tc).as_secs_f64() * 1e3,
                (tc1 - tc0).as_secs_f64() * 1e3,
                (tc2 - tc1).as_secs_f64() * 1e3,
                tc2.elapsed().as_secs_f64() * 1e3
            );
        }
        // Bond areas, summed per pair in cap-triangle order: the areas in that order, in
        // runs of one pair (a cap side is mostly one fragment's), the runs sorted stably by
        // pair and summed in turn.
        let mut areas: Vec<f64> = Vec::with_capacity(cap_tris);
        let mut runs: Vec<((u32, u32), u32, u32)> = Vec::with_capacity(2 * caps.len());
        for (ci, cap) in caps.iter().enumerate() {
            for (ti, t) in cap.tris.iter().enumerate() {
                let k = (cap_base[ci] as usize) + ti;
                let (a, b) = (owner[0][k], owner[1][k]);
                if a == u32::MAX || b == u32::MAX || a == b {
                    continue;
                }
                let p = t.map(|v| self.pool.pos[v as usize]);
                let pair = (a.min(b), a.max(b));
                let at = areas.len() as u32;
                areas.push((p[1] - p[0]).cross(p[2] - p[0]).length() * 0.5);
                match runs.last_mut() {
                    Some(run) if run.0 == pair && run.2 == at => run.2 = at + 1,
                    _ => runs.push((pair, at, at + 1)),
                }
            }
        }
        runs.sort_by_key(|r| r.0);
        let mut bonds: Vec<Bond> = Vec::with_capacity(runs.len());
        for ((a, b), from, to) in runs {
            if !matches!(bonds.last(), Some(last) if (last.a, last.b) == (a, b)) {
                bonds.push(Bond { a, b, area: 0.0 });
            }
            // Areas are never negative, so `0.0 + first` is the first area's bits.
            if let Some(last) = bonds.last_mut() {
                for &area in &areas[from as usize..to as usize] {
                    last.area += area;
                }
            }
        }
        let mut cells_touched = 0;
        for (i, f) in fragments.iter().enumerate() {
            if i == 0 || fragments[i - 1].cell != f.cell {
                cells_touched += 1;
            }
        }
        self.give_back(buffers);
        let stats = FractureStats {
            cells_touched,
            triangles_whole: self.whole,
            triangles_clipped: self.clipped,
            caps: caps.len(),
            cap_fallbacks: fallbacks,
            cap_failures: failures,
            degenerate_dropped: self.degenerate,
            reversed_pairs_dropped: self.reversed_dropped,
            dust_dropped: dust,
        };
        Ok((FragmentSet { fragments, bonds }, stats))
    }

    /// The fragments of every group (see [`Cut::build_group`]), in group order: on this
    /// thread, or with [`FractureOptions::parallel`](super::FractureOptions::parallel) in
    /// contiguous runs of groups on rayon's threads, each with its own scratch.
    fn build_groups(
        &self,
        groups: &[GroupKey],
        group_sides: &[std::ops::Range<usize>],
        sides: &[CapSide],
        order: &[u32],
        caps: &[super::caps::Cap],
        scratch: &mut Scratch,
    ) -> Vec<GroupOut> {
        let pool = self.pool.pos.len();
        let orig = self.mesh.positions.len();
        let one = |sc: &mut Scratch, g: usize| {
            let ((_, _), (r0, r1)) = groups[g];
            self.build_group(
                &order[r0 as usize..r1 as usize],
                &sides[group_sides[g].clone()],
                caps,
                sc,
            )
        };
        let members = self.crew.members();
        let runs = parallel_runs(groups, group_sides, sides, caps, members);
        if runs.len() > 1 {
            // One scratch per thread of the crew (its arrays stay warm in that thread's
            // cache), taken by the runs that thread executes.
            let mut spare = std::mem::take(&mut scratch.spare);
            spare.resize_with(members, Default::default);
            let outs: Vec<Vec<GroupOut>> = self.crew.map(runs, |member, run| {
                let mut sc = spare[member].lock().unwrap_or_else(|e| e.into_inner());
                sc.prepare(pool, orig);
                run.map(|g| one(&mut sc, g)).collect()
            });
            scratch.spare = spare;
            return outs.into_iter().flatten().collect();
        }
        scratch.prepare(pool, orig);
        (0..groups.len()).map(|g| one(scratch, g)).collect()
    }

    /// One group's fragments: its mesh (surface triangles, then cap sides) split into
    /// connected pieces, cavity walls joined to their hosts, each with its mass
    /// properties (`None`: dust).
    fn build_group(
        &self,
        surf_ids: &[u32],
        group_sides: &[CapSide],
        caps: &[super::caps::Cap],
        scratch: &mut Scratch,
    ) -> GroupOut {
        // The group's triangles, surface ones first (in `order`), then the cap sides
        // in cap order, as one mesh whose vertices are numbered by first use; its
        // connected pieces come with it.
        let group = self.group_mesh(surf_ids, group_sides, caps, scratch);
        let n_surf = surf_ids.len();
        if group.pieces == 1 {
            // One piece (the usual case): the group's mesh is the fragment's, and its
            // mass integral was summed as it was built.
            let uncut = group.indices.len() == n_surf;
            let summed = group.mass.finish(group.origin, self.options.density);
            let (mesh, bounds) = group.into_mesh(self.mesh);
            let size = (bounds.1 - bounds.0).length();
            // A volume that may be rounding is decided as for several pieces, about the
            // bounds centre, with that sum's own error bound.
            let mass = if summed.volume.abs() < DUST * size * size * size {
                self.piece_mass(&mesh, bounds, scratch)
            } else {
                Some(summed)
            };
            return GroupOut {
                pieces: vec![PieceOut {
                    mesh,
                    bounds,
                    mass,
                    uncut,
                }],
                cap_piece: None,
            };
        }
        if group.indices.is_empty() {
            return GroupOut {
                pieces: Vec::new(),
                cap_piece: None,
            };
        }
        // Several pieces: numbered by first triangle, cavity walls joined to their
        // hosts, then each piece's triangles (in group order) and vertices (numbered
        // by first use among them) taken out of the group's mesh.
        let nv = group.positions.len();
        let mut root_piece = vec![u32::MAX; nv];
        let mut piece_of = Vec::with_capacity(group.indices.len());
        let mut pieces = 0u32;
        for t in &group.indices {
            let r = find(&mut scratch.uf, t[0]) as usize;
            if root_piece[r] == u32::MAX {
                root_piece[r] = pieces;
                pieces += 1;
            }
            piece_of.push(root_piece[r]);
        }
        if pieces > 1 {
            pieces = merge_cavities(&group.indices, &mut piece_of, pieces, &group.positions);
        }
        let split = group.split(&piece_of, pieces as usize, self.mesh);
        let pieces = split
            .into_iter()
            .map(|(mesh, bounds)| {
                let mass = self.piece_mass(&mesh, bounds, scratch);
                PieceOut {
                    mesh,
                    bounds,
                    mass,
                    uncut: true,
                }
            })
            .collect();
        piece_of.drain(..n_surf);
        GroupOut {
            pieces,
            cap_piece: Some(piece_of),
        }
    }

    /// Mass properties of a piece about its bounds centre, or `None` for a closed piece
    /// with no volume beyond rounding (both sides of a cut through self-overlapping
    /// input, coinciding): it has no orientation, mass or use, and is dropped.
    fn piece_mass(
        &self,
        mesh: &Mesh,
        bounds: (DVec3, DVec3),
        sc: &mut Scratch,
    ) -> Option<MassProperties> {
        let centre = (bounds.0 + bounds.1) * 0.5;
        let mass = MassProperties::of_triangles_in(
            &mesh.positions,
            &mesh.indices,
            centre,
            self.options.density,
            &mut sc.mass_local,
        );
        let size = (bounds.1 - bounds.0).length();
        if mass.volume.abs() < DUST * size * size * size
            && volume_is_rounding(&mesh.positions, &mesh.indices, centre, mass.volume)
        {
            return None;
        }
        Some(mass)
    }

    /// The surface triangles `surf_ids` then the cap triangles of `sides` of one group as
    /// one mesh: vertices numbered by first use, attributes attached, and the triangles'
    /// connectivity through shared pool vertices (union–find over the output vertices in
    /// `sc.uf`, a pool vertex's variants joined when they are made).
    // Out of line (one call per group): no cost, and profiles see it.
    #[inline(never)]
    fn group_mesh(
        &self,
        surf_ids: &[u32],
        sides: &[((u32, u32), u32, bool)],
        caps: &[super::caps::Cap],
        sc: &mut Scratch,
    ) -> GroupMesh {
        let src = self.mesh;
        let has_normals = src.normals.is_some();
        let n_cap = sides
            .iter()
            .map(|s| caps[s.1 as usize].tris.len())
            .sum::<usize>();
        let n = surf_ids.len() + n_cap;
        // Vertices: a closed surface has about half as many as triangles, the clipped
        // ones along the cut a few more (two thirds is enough for the groups measured);
        // a cap's are all its own (its variant), a few more than its triangles.
        let expect = surf_ids.len() * 2 / 3 + n_cap + 3 * sides.len() + 16;
        sc.reserve_stamps(1);
        let stamp = sc.next_stamp();
        let mut g = GroupMesh {
            stamp,
            positions: Vec::with_capacity(expect),
            normals: Vec::with_capacity(if has_normals { expect } else { 0 }),
            uvs: Vec::with_capacity(expect),
            indices: Vec::with_capacity(n),
            surfaces: Vec::with_capacity(n),
            has_normals,
            lo: DVec3::INFINITY,
            hi: DVec3::NEG_INFINITY,
            pieces: 0,
            origin: DVec3::ZERO,
            mass: MassSums::default(),
        };
        sc.uf.clear();
        sc.seams.clear();
        sc.mass_local.clear();
        // Out of the scratch while the surface is built, so that the compiler sees the
        // vertex pushes cannot move it (no reload per corner).
        let mut orig_ids = std::mem::take(&mut sc.orig);
        let topo = self.topo;
        for &e in surf_ids {
            let (tri, source) = if e & WHOLE_BIT != 0 {
                // A triangle copied whole: original corners only (welded vertices are
                // their own pool vertices).
                let t = (e & !WHOLE_BIT) as usize;
                let orig = self.corners[t];
                let v = topo.triangles[t];
                let (src_ids, src_v) = (&orig, &v);
                let mut corner =
                    |k: usize| self.whole_corner(&mut g, sc, &mut orig_ids, src_ids[k], src_v[k]);
                // Built in registers, not as an array in memory written a corner at a
                // time (which the whole-array reads after would stall on).
                let (a, b, c) = (corner(0), corner(1), corner(2));
                ([a, b, c], t)
            } else {
                let t = &self.surf[e as usize];
                (
                    self.clipped_corners(&mut g, sc, &mut orig_ids, t),
                    t.source as usize,
                )
            };
            g.triangle(sc, tri, src.surfaces[source]);
        }
        sc.orig = orig_ids;
        let uv_scale = self.options.uv_scale;
        for &(_, c, rev) in sides {
            let cap = &caps[c as usize];
            let normal = if rev { -cap.normal } else { cap.normal };
            let (u, w) = plane_axes(normal);
            let variant = (3u64 << 62) | (u64::from(c) << 1) | u64::from(rev);
            for t in &cap.tris {
                let v = if rev { [t[0], t[2], t[1]] } else { *t };
                let mut tri = [0u32; 3];
                for k in 0..3 {
                    // `planar_uv(pos, normal)` with the axes computed once per cap side.
                    tri[k] = g.variant_vertex(sc, &self.pool.pos, v[k], variant, |pos| {
                        (
                            normal.as_vec3(),
                            (DVec2::new(pos.dot(u), pos.dot(w)) / uv_scale).as_vec2(),
                        )
                    });
                }
                g.triangle(sc, tri, SurfaceId::INTERIOR);
            }
        }
        g
    }

    /// The output vertex of a whole triangle's corner: input vertex `o`, pool vertex
    /// `pool` (see [`Cut::group_mesh`]).
    #[inline(always)]
    fn whole_corner(
        &self,
        g: &mut GroupMesh,
        sc: &mut Scratch,
        orig_ids: &mut [[u32; 2]],
        o: u32,
        pool: u32,
    ) -> u32 {
        let o = o as usize;
        let [seen, idx] = orig_ids[o];
        if seen == g.stamp {
            return idx;
        }
        let src = self.mesh;
        let normal = src.normals.as_deref().map(|n| n[o].normalize_or(Vec3::Y));
        let uv = src.uvs.as_deref().map_or(Vec2::ZERO, |u| u[o]);
        let id = g.vertex(sc, pool, self.pool.pos[pool as usize], normal, uv);
        orig_ids[o] = [g.stamp, id];
        id
    }

    /// The output vertices of a clipped piece's corners (see [`Cut::group_mesh`]).
    // Out of line: keeps the loop over whole triangles small.
    #[inline(never)]
    fn clipped_corners(
        &self,
        g: &mut GroupMesh,
        sc: &mut Scratch,
        orig_ids: &mut [[u32; 2]],
        t: &super::cut::SurfTri,
    ) -> [u32; 3] {
        let src = self.mesh;
        let stamp = g.stamp;
        let attrs = self.surf_attrs[t.attr as usize];
        // The source triangle's corners, which `Attr::Bary` weighs.
        let corners = self.corners[t.source as usize];
        let mut tri = [0u32; 3];
        for k in 0..3 {
            let pool = t.v[k];
            let attr = attrs[k];
            if let Attr::Orig(o) = attr {
                // An original corner: its own output vertex, keyed by the input vertex
                // (which fixes the pool vertex too).
                let o = o as usize;
                let [seen, idx] = orig_ids[o];
                tri[k] = if seen == stamp {
                    idx
                } else {
                    let normal = g.has_normals.then(|| interp_normal(src, attr, corners));
                    let uv = interp_uv(src, attr, corners);
                    let id = g.vertex(sc, pool, self.pool.pos[pool as usize], normal, uv);
                    orig_ids[o] = [stamp, id];
                    id
                };
                continue;
            }
            let variant = match attr {
                Attr::Lerp(a, b, _) => {
                    (1u64 << 62) | (u64::from(a.min(b)) << 31) | u64::from(a.max(b))
                }
                _ => (2u64 << 62) | u64::from(t.source),
            };
            tri[k] = g.variant_vertex(sc, &self.pool.pos, pool, variant, |_| {
                (
                    interp_normal(src, attr, corners),
                    interp_uv(src, attr, corners),
                )
            });
        }
        tri
    }
}

/// Relative volume (of the bounds diagonal cubed) below which a piece's volume is checked
/// against its own rounding error (see [`Cut::piece_mass`]).
const DUST: f64 = 1e-9;

/// A group: `(cell, comp)` and its range of the surface order.
type GroupKey = ((u32, u32), (u32, u32));

/// A cap side a group takes: the group, the cap, reversed (the back cell's side).
type CapSide = ((u32, u32), u32, bool);

/// A group's fragments (see [`Cut::build_group`]).
struct GroupOut {
    pieces: Vec<PieceOut>,
    /// With several pieces: the piece of each of the group's cap triangles (in the order
    /// of its cap sides); `None` when the one piece takes them all.
    cap_piece: Option<Vec<u32>>,
}

/// A connected piece of a group.
struct PieceOut {
    mesh: Mesh,
    bounds: (DVec3, DVec3),
    /// `None`: no volume beyond rounding (dropped as dust).
    mass: Option<MassProperties>,
    /// No cap triangle (set for one piece; several pieces are decided by `cap_piece`).
    uncut: bool,
}

/// Contiguous runs of groups of about equal work (their triangles), a few per thread of
/// the crew (`threads`); a single run when there is too little to share.
fn parallel_runs(
    groups: &[GroupKey],
    group_sides: &[std::ops::Range<usize>],
    sides: &[CapSide],
    caps: &[super::caps::Cap],
    threads: usize,
) -> Vec<std::ops::Range<usize>> {
    /// Least work worth a second thread, in triangles.
    const MIN_WORK: u64 = 400;
    let work: Vec<u64> = groups
        .iter()
        .zip(group_sides)
        .map(|(&(_, (r0, r1)), sr)| {
            let cap_tris: usize = sides[sr.clone()]
                .iter()
                .map(|s| caps[s.1 as usize].tris.len())
                .sum();
            u64::from(r1 - r0) + cap_tris as u64 + 8
        })
        .collect();
    let total: u64 = work.iter().sum();
    if threads < 2 || groups.len() < 2 || total < MIN_WORK {
        return std::iter::once(0..groups.len()).collect();
    }
    super::cut::balanced_runs(&work, threads * super::cut::RUNS_PER_THREAD)
}

/// The mesh of one group under construction (see [`Cut::group_mesh`]).
struct GroupMesh {
    /// The group's stamp in the [`Scratch`].
    stamp: u32,
    positions: Vec<DVec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    indices: Vec<[u32; 3]>,
    surfaces: Vec<SurfaceId>,
    has_normals: bool,
    /// Bounds of `positions`, in their order.
    lo: DVec3,
    hi: DVec3,
    /// Connected pieces so far: vertices made (less those joined to an earlier variant of
    /// their pool vertex) minus successful unions.
    pieces: u32,
    /// The mass integral over the triangles so far, about `origin` (the first vertex: on
    /// the group, so no precision is lost to far coordinates); the vertices' terms are in
    /// the scratch's `mass_local`, by output vertex.
    origin: DVec3,
    mass: MassSums,
}

impl GroupMesh {
    /// A new output vertex at pool vertex `pool`, joined to the pool vertex's first
    /// variant in this group if it has one.
    #[inline(always)]
    fn vertex(
        &mut self,
        sc: &mut Scratch,
        pool: u32,
        pos: DVec3,
        normal: Option<Vec3>,
        uv: Vec2,
    ) -> u32 {
        let id = self.positions.len() as u32;
        if id == 0 {
            self.origin = pos;
        }
        sc.mass_local.push(MassSums::terms(pos, self.origin));
        self.positions.push(pos);
        self.lo = self.lo.min(pos);
        self.hi = self.hi.max(pos);
        if let Some(n) = normal {
            self.normals.push(n);
        }
        self.uvs.push(uv);
        let p = pool as usize;
        let stamp = self.stamp;
        let [seen, first] = sc.link[p];
        if seen == stamp {
            let root = find(&mut sc.uf, first);
            sc.uf.push(root);
        } else {
            sc.link[p] = [stamp, id];
            sc.uf.push(id);
            self.pieces += 1;
        }
        id
    }

    /// The output vertex of pool vertex `pool` with attribute variant `variant`, made
    /// (attributes from `attrs` at its position) on first use.
    #[inline(always)]
    fn variant_vertex(
        &mut self,
        sc: &mut Scratch,
        pool_pos: &[DVec3],
        pool: u32,
        variant: u64,
        attrs: impl FnOnce(DVec3) -> (Vec3, Vec2),
    ) -> u32 {
        let stamp = self.stamp;
        let p = pool as usize;
        let [s0, s1] = sc.slots[p];
        let existing = if s0.stamp != stamp {
            None
        } else if s0.variant == variant {
            Some(s0.idx)
        } else if s1.stamp != stamp {
            None
        } else if s1.variant == variant {
            Some(s1.idx)
        } else {
            sc.seams.get(&(pool, variant)).copied()
        };
        if let Some(id) = existing {
            return id;
        }
        let pos = pool_pos[p];
        let (normal, uv) = attrs(pos);
        let has_normals = self.has_normals;
        let id = self.vertex(sc, pool, pos, has_normals.then_some(normal), uv);
        let slot = Slot {
            stamp,
            idx: id,
            variant,
        };
        if s0.stamp != stamp {
            sc.slots[p][0] = slot;
        } else if s1.stamp != stamp {
            sc.slots[p][1] = slot;
        } else {
            sc.seams.insert((pool, variant), id);
        }
        id
    }

    /// Adds triangle `tri` (of output vertices) with its surface: to the mesh, the mass
    /// integral and the connectivity.
    #[inline(always)]
    fn triangle(&mut self, sc: &mut Scratch, tri: [u32; 3], surface: SurfaceId) {
        // The corners as three values throughout (no array in memory: a corner stored
        // alone and read back with its neighbours stalls the read).
        let [a, b, c] = tri;
        self.indices.push([a, b, c]);
        self.surfaces.push(surface);
        let local = &sc.mass_local;
        self.mass
            .add(local[a as usize], local[b as usize], local[c as usize]);
        self.join(&mut sc.uf, a, b, c);
    }

    /// Unites the triangle's three vertices.
    #[inline(always)]
    fn join(&mut self, uf: &mut [u32], a: u32, b: u32, c: u32) {
        // Usually all three already hang from one root: nothing to unite.
        let (pa, pb, pc) = (uf[a as usize], uf[b as usize], uf[c as usize]);
        if pa == pb && pb == pc && uf[pa as usize] == pa {
            return;
        }
        // Next most often: two corners hang from one root and the third from another
        // (a corner new to the group is its own root): one union of the two roots, as the
        // finds below would make it.
        for (p, q, x) in [(pa, pb, pc), (pb, pc, pa), (pc, pa, pb)] {
            if p == q && uf[p as usize] == p && uf[x as usize] == x {
                let (lo, hi) = (p.min(x), p.max(x));
                uf[hi as usize] = lo;
                self.pieces -= 1;
                return;
            }
        }
        let mut r0 = find(uf, a);
        for x in [b, c] {
            let r = find(uf, x);
            if r != r0 {
                let (lo, hi) = (r.min(r0), r.max(r0));
                uf[hi as usize] = lo;
                r0 = lo;
                self.pieces -= 1;
            }
        }
    }

    /// The group as one fragment mesh, with its bounds.
    fn into_mesh(self, src: &Mesh) -> (Mesh, (DVec3, DVec3)) {
        let mesh = Mesh {
            positions: self.positions,
            normals: self.has_normals.then_some(self.normals),
            uvs: Some(self.uvs),
            indices: self.indices,
            surfaces: self.surfaces,
            materials: src.materials.clone(),
        };
        (mesh, (self.lo, self.hi))
    }

    /// The meshes (and bounds) of pieces `0..pieces`, triangle `i` going to piece
    /// `piece_of[i]`: each piece keeps its triangles in group order and numbers its
    /// vertices by first use among them, as if it had been built alone.
    fn split(&self, piece_of: &[u32], pieces: usize, src: &Mesh) -> Vec<(Mesh, (DVec3, DVec3))> {
        // Each vertex's number in its piece, and the pieces' sizes, first: every piece's
        // arrays are then made once at their size (growing them would reallocate, which
        // with glibc's allocator can wait on another thread's arena).
        let nv = self.positions.len();
        let mut remap = vec![u32::MAX; nv];
        // The piece of each vertex: its triangles' (connected through it, so one piece).
        let mut vpiece = vec![0u32; nv];
        let mut sizes = vec![(0u32, 0u32); pieces];
        for (t, &p) in self.indices.iter().zip(piece_of) {
            let size = &mut sizes[p as usize];
            size.1 += 1;
            for &x in t {
                if remap[x as usize] == u32::MAX {
                    remap[x as usize] = size.0;
                    vpiece[x as usize] = p;
                    size.0 += 1;
                }
            }
        }
        let mut out: Vec<(Mesh, (DVec3, DVec3))> = sizes
            .iter()
            .map(|&(nv, nt)| {
                let (nv, nt) = (nv as usize, nt as usize);
                let mesh = Mesh {
                    positions: vec![DVec3::ZERO; nv],
                    normals: self.has_normals.then(|| vec![Vec3::ZERO; nv]),
                    uvs: Some(vec![Vec2::ZERO; nv]),
                    indices: Vec::with_capacity(nt),
                    surfaces: Vec::with_capacity(nt),
                    materials: src.materials.clone(),
                };
                (mesh, (DVec3::INFINITY, DVec3::NEG_INFINITY))
            })
            .collect();
        // Each used vertex once, then the triangles.
        for (x, (&v, &p)) in remap.iter().zip(&vpiece).enumerate() {
            if v == u32::MAX {
                continue;
            }
            let (mesh, (lo, hi)) = &mut out[p as usize];
            let (v, pos) = (v as usize, self.positions[x]);
            mesh.positions[v] = pos;
            *lo = lo.min(pos);
            *hi = hi.max(pos);
            if let Some(n) = &mut mesh.normals {
                n[v] = self.normals[x];
            }
            if let Some(u) = &mut mesh.uvs {
                u[v] = self.uvs[x];
            }
        }
        for ((t, &p), &surface) in self.indices.iter().zip(piece_of).zip(&self.surfaces) {
            let mesh = &mut out[p as usize].0;
            mesh.indices.push(t.map(|x| remap[x as usize]));
            mesh.surfaces.push(surface);
        }
        out
    }
}

/// An output vertex of a pool vertex with one attribute variant, valid in the group of
/// its stamp.
#[derive(Clone, Copy, Default)]
struct Slot {
    stamp: u32,
    idx: u32,
    variant: u64,
}

/// Reusable arrays indexed by pool vertex (or input vertex), valid where their stamp
/// matches (one stamp per group). Kept by the [`Fracturer`](super::Fracturer) between
/// calls: stamps only grow, so nothing needs clearing.
#[derive(Default)]
pub(crate) struct Scratch {
    /// `[stamp, id]`: the first output vertex of a pool vertex in the group (its other
    /// variants are joined to it in the union–find).
    link: Vec<[u32; 2]>,
    /// Output vertices of a pool vertex's first two variants (a third goes to a map).
    slots: Vec<[Slot; 2]>,
    /// `[stamp, id]`: the output vertex of an input mesh vertex used with its own
    /// attributes.
    orig: Vec<[u32; 2]>,
    serial: u32,
    /// Union–find parents over the output vertices of one group.
    uf: Vec<u32>,
    /// The mass integral's per-vertex terms (see [`MassProperties::of_triangles_in`]).
    mass_local: Vec<crate::fragment::mass::MassTerms>,
    /// A pool vertex on a cap's rim has two attribute variants in one group (the
    /// surface's and the cap's), which `slots` hold; a third (a UV seam on a cut edge, or
    /// a cell edge where two caps meet) goes through this map (cleared for each group).
    seams: FxMap<(u32, u64), u32>,
    /// The parallel assembly's scratch, one per thread of the crew.
    spare: Vec<std::sync::Mutex<Scratch>>,
    /// The cap stage's (see [`CapScratch`]).
    caps: CapScratch,
}

impl Scratch {
    /// Room for `pool` pool vertices and `orig` input vertices.
    fn prepare(&mut self, pool: usize, orig: usize) {
        // New entries get stamp 0, which `next_stamp` never hands out.
        if self.link.len() < pool {
            self.link.resize(pool, [0, 0]);
            self.slots.resize(pool, [Slot::default(); 2]);
        }
        if self.orig.len() < orig {
            self.orig.resize(orig, [0, 0]);
        }
    }

    /// Makes sure `n` more stamps can be handed out before the serial wraps, resetting
    /// every stamp when it would.
    fn reserve_stamps(&mut self, n: u32) {
        if self.serial.checked_add(n).is_none() {
            self.link.fill([0, 0]);
            self.slots.fill([Slot::default(); 2]);
            self.orig.fill([0, 0]);
            self.serial = 0;
        }
    }

    fn next_stamp(&mut self) -> u32 {
        self.serial += 1;
        self.serial
    }
}

/// The normal at a surface vertex: `corners` are its source triangle's (for
/// [`Attr::Bary`]).
fn interp_normal(mesh: &Mesh, attr: Attr, corners: [u32; 3]) -> Vec3 {
    let Some(n) = &mesh.normals else {
        return Vec3::Y;
    };
    let v = match attr {
        Attr::Orig(o) => n[o as usize],
        Attr::Lerp(a, b, t) => n[a as usize].lerp(n[b as usize], t),
        Attr::Bary(w) => {
            let [a, b, c] = corners.map(|k| n[k as usize]);
            a * w[0] + b * w[1] + c * w[2]
        }
    };
    v.normalize_or(Vec3::Y)
}

/// The UV at a surface vertex (see [`interp_normal`]).
fn interp_uv(mesh: &Mesh, attr: Attr, corners: [u32; 3]) -> Vec2 {
    let Some(u) = &mesh.uvs else {
        return Vec2::ZERO;
    };
    match attr {
        Attr::Orig(o) => u[o as usize],
        Attr::Lerp(a, b, t) => u[a as usize].lerp(u[b as usize], t),
        Attr::Bary(w) => {
            let [a, b, c] = corners.map(|k| u[k as usize]);
            a * w[0] + b * w[1] + c * w[2]
        }
    }
}

/// Joins each piece of negative volume (the wall of a cavity that lies inside the cell
/// without touching its faces) to the smallest piece of positive volume around it, so a
/// fragment with a hollow is one fragment. Pieces are renumbered by first triangle; the
/// new count is returned. Pieces that are all positive cost one volume pass.
fn merge_cavities(tris: &[[u32; 3]], piece_of: &mut [u32], pieces: u32, pos: &[DVec3]) -> u32 {
    let n = pieces as usize;
    let mut origin: Vec<Option<DVec3>> = vec![None; n];
    let mut volume = vec![0.0f64; n];
    let mut first = vec![usize::MAX; n];
    for (i, v) in tris.iter().enumerate() {
        let k = piece_of[i] as usize;
        let [a, b, c] = v.map(|x| pos[x as usize]);
        let o = *origin[k].get_or_insert(a);
        volume[k] += (a - o).dot((b - o).cross(c - o)) / 6.0;
        if first[k] == usize::MAX {
            first[k] = i;
        }
    }
    if volume.iter().all(|v| *v >= 0.0) {
        return pieces;
    }
    let winding = |k: usize, p: DVec3| -> f64 {
        let mut sum = 0.0;
        for (i, v) in tris.iter().enumerate() {
            if piece_of[i] as usize == k {
                let [a, b, c] = v.map(|x| pos[x as usize]);
                sum += crate::winding::solid_angle(a, b, c, p);
            }
        }
        sum / (4.0 * std::f64::consts::PI)
    };
    let mut target: Vec<u32> = (0..pieces).collect();
    for cav in (0..n).filter(|&k| volume[k] < 0.0) {
        let [a, b, c] = tris[first[cav]].map(|x| pos[x as usize]);
        let p = (a + b + c) / 3.0;
        let host = (0..n)
            .filter(|&k| volume[k] > -volume[cav])
            .filter(|&k| (winding(k, p) - 1.0).abs() < 0.5)
            .min_by(|&x, &y| volume[x].total_cmp(&volume[y]));
        if let Some(h) = host {
            target[cav] = h as u32;
        }
    }
    let mut renumber = vec![u32::MAX; n];
    let mut next = 0u32;
    for p in piece_of.iter_mut() {
        let g = target[*p as usize] as usize;
        if renumber[g] == u32::MAX {
            renumber[g] = next;
            next += 1;
        }
        *p = renumber[g];
    }
    next
}
