//! From surface triangles and caps to fragments: group by cell and mesh component, split
//! into connected pieces, attach attributes, compute mass properties and bonds.

use super::caps::Caps;
use super::cut::{Attr, Cut, FxMap, WHOLE};
use super::{FractureError, FractureStats};
use crate::fragment::mass::volume_is_rounding;
use crate::fragment::{Bond, Fragment, FragmentSet, MassProperties};
use crate::math::union_find::find;
use crate::mesh::{plane_axes, Mesh, SurfaceId};
use glam::{DVec2, DVec3, Vec2, Vec3};

#[derive(Clone, Copy)]
enum Src {
    Surf(u32),
    /// Cap index, triangle index, used reversed (by the back cell).
    Cap(u32, u32, bool),
}

impl Cut<'_> {
    /// Builds the caps, then the fragments and their bonds.
    pub(crate) fn finish(
        mut self,
        scratch: &mut Scratch,
        buffers: &mut super::cut::Buffers,
    ) -> Result<(FragmentSet, FractureStats), FractureError> {
        let tc = std::time::Instant::now();
        // Surface triangles grouped by (cell, comp): a counting sort by cell (stable, so a
        // group keeps triangle order), then a stable sort by component inside each cell
        // (one linear pass for the usual one-component mesh).
        let ncells = self.cx.cells.len();
        let mut cell_start = vec![0u32; ncells + 1];
        for t in &self.surf {
            cell_start[t.cell as usize + 1] += 1;
        }
        for c in 0..ncells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut order = vec![0u32; self.surf.len()];
        {
            let mut fill = cell_start.clone();
            for (i, t) in self.surf.iter().enumerate() {
                order[fill[t.cell as usize] as usize] = i as u32;
                fill[t.cell as usize] += 1;
            }
        }
        if self.comps > 1 {
            for c in 0..ncells {
                let slice = &mut order[cell_start[c] as usize..cell_start[c + 1] as usize];
                if slice.len() > 1 {
                    slice.sort_by_key(|&i| self.surf[i as usize].comp);
                }
            }
        }
        // (cell, comp) of every group with a surface triangle, ascending, and its range.
        let mut touched: Vec<(u32, u32)> = Vec::new();
        let mut ranges: Vec<(u32, u32)> = Vec::new();
        for (i, &si) in order.iter().enumerate() {
            let t = &self.surf[si as usize];
            if touched.last() != Some(&(t.cell, t.comp)) {
                touched.push((t.cell, t.comp));
                ranges.push((i as u32, i as u32));
            }
            if let Some(r) = ranges.last_mut() {
                r.1 += 1;
            }
        }
        let caps = self.build_caps(&touched)?;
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
        let mut fragments = Vec::new();
        let mut dust = 0usize;
        scratch.prepare(self.pool.pos.len(), self.mesh.positions.len());
        // Group buffers, kept by the scratch between calls (cleared before each use).
        let mut tris = std::mem::take(&mut scratch.tris);
        let mut piece_of = std::mem::take(&mut scratch.piece_of);
        let mut members = std::mem::take(&mut scratch.members);
        let mut piece_start = std::mem::take(&mut scratch.piece_start);
        let mut next_side = 0;
        for &((cell, comp), (r0, r1)) in &groups {
            tris.clear();
            for &si in &order[r0 as usize..r1 as usize] {
                tris.push((Src::Surf(si), self.surf[si as usize].v));
            }
            while next_side < sides.len() && sides[next_side].0 < (cell, comp) {
                next_side += 1;
            }
            while next_side < sides.len() && sides[next_side].0 == (cell, comp) {
                let (_, ci, rev) = sides[next_side];
                for (ti, t) in caps[ci as usize].tris.iter().enumerate() {
                    let v = if rev { [t[0], t[2], t[1]] } else { *t };
                    tris.push((Src::Cap(ci, ti as u32, rev), v));
                }
                next_side += 1;
            }
            // Pieces: triangles connected through shared vertices (union–find on pool ids).
            // Stamps: one for the union–find, one for the roots, one per piece (the most a
            // group takes is one per triangle plus two).
            scratch.reserve_stamps(tris.len() as u32 + 2);
            let g = scratch.next_stamp();
            for (_, v) in &tris {
                for &x in v {
                    if scratch.stamp[x as usize] != g {
                        scratch.stamp[x as usize] = g;
                        scratch.parent[x as usize] = x;
                    }
                }
                let r0 = find(&mut scratch.parent, v[0]);
                for &x in &v[1..] {
                    let r = find(&mut scratch.parent, x);
                    if r != r0 {
                        let (lo, hi) = (r.min(r0), r.max(r0));
                        scratch.parent[hi as usize] = lo;
                    }
                }
            }
            // Pieces numbered by first triangle; `stamp` now marks roots seen (serial g + 1
            // is unused by any other vertex until the next group).
            let seen = scratch.next_stamp();
            piece_of.clear();
            let mut pieces = 0u32;
            for (_, v) in &tris {
                let r = find(&mut scratch.parent, v[0]) as usize;
                if scratch.stamp[r] != seen {
                    scratch.stamp[r] = seen;
                    scratch.piece[r] = pieces;
                    pieces += 1;
                }
                piece_of.push(scratch.piece[r]);
            }
            if pieces > 1 {
                pieces = merge_cavities(&tris, &mut piece_of, pieces, &self.pool.pos);
            }
            // Triangles by piece (counting sort, stable; nothing to sort for one piece).
            piece_start.clear();
            members.clear();
            if pieces == 1 {
                piece_start.extend([0, tris.len() as u32]);
                members.extend(0..tris.len() as u32);
            } else {
                piece_start.resize(pieces as usize + 1, 0);
                for &p in &piece_of {
                    piece_start[p as usize + 1] += 1;
                }
                for p in 0..pieces as usize {
                    piece_start[p + 1] += piece_start[p];
                }
                members.resize(tris.len(), 0);
                let mut fill = piece_start.clone();
                for (i, &p) in piece_of.iter().enumerate() {
                    members[fill[p as usize] as usize] = i as u32;
                    fill[p as usize] += 1;
                }
            }
            for p in 0..pieces as usize {
                let members = &members[piece_start[p] as usize..piece_start[p + 1] as usize];
                let index = fragments.len() as u32;
                let (mesh, bounds) = self.piece_mesh(&tris, members, &caps, scratch);
                let centre = (bounds.0 + bounds.1) * 0.5;
                let mass = MassProperties::of_triangles(
                    &mesh.positions,
                    &mesh.indices,
                    centre,
                    self.options.density,
                );
                // A closed piece with no volume beyond rounding (both sides of a cut
                // through self-overlapping input, coinciding) has no orientation, mass
                // or use; it is dropped, and its caps bond nothing.
                let size = (bounds.1 - bounds.0).length();
                if mass.volume.abs() < 1e-9 * size * size * size
                    && volume_is_rounding(&mesh.positions, &mesh.indices, centre, mass.volume)
                {
                    dust += 1;
                    continue;
                }
                let mut uncut = true;
                for &m in members {
                    if let Src::Cap(c, t, rev) = tris[m as usize].0 {
                        owner[usize::from(rev)][(cap_base[c as usize] + t) as usize] = index;
                        uncut = false;
                    }
                }
                fragments.push(Fragment {
                    cell,
                    mesh,
                    mass,
                    bounds,
                    uncut,
                });
            }
        }
        scratch.tris = tris;
        scratch.piece_of = piece_of;
        scratch.members = members;
        scratch.piece_start = piece_start;
        if std::env::var_os("SHARDFALL_PROFILE").is_some() {
            eprintln!(
                "  caps {:.2} pieces {:.2}",
                (tc1 - tc).as_secs_f64() * 1e3,
                tc1.elapsed().as_secs_f64() * 1e3
            );
        }
        // Bond areas, summed per pair in cap-triangle order.
        let mut shared: Vec<((u32, u32), f64)> = Vec::new();
        for (ci, cap) in caps.iter().enumerate() {
            for (ti, t) in cap.tris.iter().enumerate() {
                let k = (cap_base[ci] as usize) + ti;
                let (a, b) = (owner[0][k], owner[1][k]);
                if a == u32::MAX || b == u32::MAX || a == b {
                    continue;
                }
                let p = t.map(|v| self.pool.pos[v as usize]);
                let area = (p[1] - p[0]).cross(p[2] - p[0]).length() * 0.5;
                shared.push(((a.min(b), a.max(b)), area));
            }
        }
        shared.sort_by_key(|s| s.0);
        let mut bonds: Vec<Bond> = Vec::new();
        for ((a, b), area) in shared {
            match bonds.last_mut() {
                Some(last) if (last.a, last.b) == (a, b) => last.area += area,
                _ => bonds.push(Bond { a, b, area }),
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

    /// The mesh of one piece and its bounds.
    // Out of line (one call per piece / per fracture): no cost, and profiles see it.
    #[inline(never)]
    fn piece_mesh(
        &self,
        tris: &[(Src, [u32; 3])],
        members: &[u32],
        caps: &[super::caps::Cap],
        sc: &mut Scratch,
    ) -> (Mesh, (DVec3, DVec3)) {
        let src = self.mesh;
        let has_normals = src.normals.is_some();
        let mut out = Mesh {
            materials: src.materials.clone(),
            ..Mesh::default()
        };
        out.indices.reserve(members.len());
        out.surfaces.reserve(members.len());
        let expect = members.len() / 2 + 8;
        out.positions.reserve(expect);
        let mut normals: Vec<Vec3> = Vec::with_capacity(if has_normals { expect } else { 0 });
        let mut uvs: Vec<Vec2> = Vec::with_capacity(expect);
        // A pool vertex on a cap's rim has two attribute variants in one piece (the
        // surface's and the cap's), which the scratch holds; a third (a UV seam on a cut
        // edge, or a cell edge where two caps meet) goes through the map.
        let mut seams: FxMap<(u32, u64), u32> = FxMap::default();
        let stamp = sc.next_stamp();
        let uv_scale = self.options.uv_scale;
        let src_normals = src.normals.as_deref();
        let src_uvs = src.uvs.as_deref();
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        // Planar UV axes of the cap side last seen (a cap's triangles come together).
        let mut cap_axes: Option<CapSide> = None;
        for &m in members {
            let (s, v) = tris[m as usize];
            let mut tri = [0u32; 3];
            if let Src::Surf(i) = s {
                let t = &self.surf[i as usize];
                if t.attr == WHOLE {
                    // A triangle copied whole: original corners only (the general path
                    // below, without its per-corner dispatch).
                    let orig = src.indices[t.source as usize];
                    for k in 0..3 {
                        let o = orig[k] as usize;
                        tri[k] = if sc.orig_stamp[o] == stamp {
                            sc.orig_idx[o]
                        } else {
                            let pos = self.pool.pos[v[k] as usize];
                            out.positions.push(pos);
                            lo = lo.min(pos);
                            hi = hi.max(pos);
                            if let Some(n) = src_normals {
                                normals.push(n[o].normalize_or(Vec3::Y));
                            }
                            uvs.push(src_uvs.map_or(Vec2::ZERO, |u| u[o]));
                            let id = (out.positions.len() - 1) as u32;
                            sc.orig_stamp[o] = stamp;
                            sc.orig_idx[o] = id;
                            id
                        };
                    }
                    out.indices.push(tri);
                    out.surfaces.push(src.surfaces[t.source as usize]);
                    continue;
                }
            }
            for k in 0..3 {
                let pool = v[k];
                let (variant, attr) = match s {
                    Src::Surf(i) => {
                        let t = &self.surf[i as usize];
                        let attr = match t.attr {
                            WHOLE => Attr::Orig(src.indices[t.source as usize][k]),
                            a => self.surf_attrs[a as usize][k],
                        };
                        if let Attr::Orig(o) = attr {
                            // An original corner: its own output vertex, keyed by the input
                            // vertex (which fixes the pool vertex too).
                            let o = o as usize;
                            tri[k] = if sc.orig_stamp[o] == stamp {
                                sc.orig_idx[o]
                            } else {
                                let pos = self.pool.pos[pool as usize];
                                out.positions.push(pos);
                                lo = lo.min(pos);
                                hi = hi.max(pos);
                                if has_normals {
                                    normals.push(interp_normal(src, attr));
                                }
                                uvs.push(interp_uv(src, attr));
                                let id = (out.positions.len() - 1) as u32;
                                sc.orig_stamp[o] = stamp;
                                sc.orig_idx[o] = id;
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
                        (variant, Some(attr))
                    }
                    Src::Cap(c, _, rev) => {
                        ((3u64 << 62) | (u64::from(c) << 1) | u64::from(rev), None)
                    }
                };
                let p = pool as usize;
                let existing = if sc.out_stamp[p] != stamp {
                    None
                } else if sc.out_variant[p] == variant {
                    Some(sc.out_idx[p])
                } else if sc.out_stamp2[p] != stamp {
                    None
                } else if sc.out_variant2[p] == variant {
                    Some(sc.out_idx2[p])
                } else {
                    seams.get(&(pool, variant)).copied()
                };
                let id = match existing {
                    Some(id) => id,
                    None => {
                        let pos = self.pool.pos[p];
                        let (normal, uv) = match (s, attr) {
                            (Src::Surf(_), Some(attr)) => {
                                (interp_normal(src, attr), interp_uv(src, attr))
                            }
                            (Src::Cap(c, _, rev), _) => {
                                let side = match cap_axes {
                                    Some(side) if side.key == (c, rev) => side,
                                    _ => {
                                        let cap = &caps[c as usize];
                                        let normal = if rev { -cap.normal } else { cap.normal };
                                        let side = CapSide {
                                            key: (c, rev),
                                            normal,
                                            axes: plane_axes(normal),
                                        };
                                        cap_axes = Some(side);
                                        side
                                    }
                                };
                                let (n, (u, w)) = (side.normal, side.axes);
                                // `planar_uv(pos, n)` with the axes computed once per cap side.
                                (
                                    n.as_vec3(),
                                    (DVec2::new(pos.dot(u), pos.dot(w)) / uv_scale).as_vec2(),
                                )
                            }
                            _ => (Vec3::Y, Vec2::ZERO),
                        };
                        out.positions.push(pos);
                        lo = lo.min(pos);
                        hi = hi.max(pos);
                        if has_normals {
                            normals.push(normal);
                        }
                        uvs.push(uv);
                        let id = (out.positions.len() - 1) as u32;
                        if sc.out_stamp[p] != stamp {
                            sc.out_stamp[p] = stamp;
                            sc.out_variant[p] = variant;
                            sc.out_idx[p] = id;
                        } else if sc.out_stamp2[p] != stamp {
                            sc.out_stamp2[p] = stamp;
                            sc.out_variant2[p] = variant;
                            sc.out_idx2[p] = id;
                        } else {
                            seams.insert((pool, variant), id);
                        }
                        id
                    }
                };
                tri[k] = id;
            }
            out.indices.push(tri);
            out.surfaces.push(match s {
                Src::Surf(i) => src.surfaces[self.surf[i as usize].source as usize],
                Src::Cap(..) => SurfaceId::INTERIOR,
            });
        }
        if has_normals {
            out.normals = Some(normals);
        }
        out.uvs = Some(uvs);
        (out, (lo, hi))
    }
}

/// A cap seen from one side: `(cap, reversed)`, its outward normal and UV axes.
#[derive(Clone, Copy)]
struct CapSide {
    key: (u32, bool),
    normal: DVec3,
    axes: (DVec3, DVec3),
}

/// Reusable arrays indexed by pool vertex, valid where their stamp matches. Kept by the
/// [`Fracturer`](super::Fracturer) between calls: stamps only grow, so nothing needs
/// clearing.
#[derive(Default)]
pub(crate) struct Scratch {
    parent: Vec<u32>,
    stamp: Vec<u32>,
    /// Piece of a union–find root.
    piece: Vec<u32>,
    out_idx: Vec<u32>,
    out_stamp: Vec<u32>,
    out_variant: Vec<u64>,
    /// A second variant of the same pool vertex.
    out_idx2: Vec<u32>,
    out_stamp2: Vec<u32>,
    out_variant2: Vec<u64>,
    /// Output vertex of an input mesh vertex used with its own attributes.
    orig_stamp: Vec<u32>,
    orig_idx: Vec<u32>,
    serial: u32,
    /// The triangles of one group, their pieces, and the triangles by piece.
    tris: Vec<(Src, [u32; 3])>,
    piece_of: Vec<u32>,
    members: Vec<u32>,
    piece_start: Vec<u32>,
}

impl Scratch {
    /// Room for `pool` pool vertices and `orig` input vertices.
    fn prepare(&mut self, pool: usize, orig: usize) {
        if self.stamp.len() < pool {
            // New entries get stamp 0, which `next_stamp` never hands out.
            self.parent.resize(pool, 0);
            self.stamp.resize(pool, 0);
            self.piece.resize(pool, 0);
            self.out_idx.resize(pool, 0);
            self.out_stamp.resize(pool, 0);
            self.out_variant.resize(pool, 0);
            self.out_idx2.resize(pool, 0);
            self.out_stamp2.resize(pool, 0);
            self.out_variant2.resize(pool, 0);
        }
        if self.orig_stamp.len() < orig {
            self.orig_stamp.resize(orig, 0);
            self.orig_idx.resize(orig, 0);
        }
    }

    /// Makes sure `n` more stamps can be handed out before the serial wraps, resetting
    /// every stamp when it would.
    fn reserve_stamps(&mut self, n: u32) {
        if self.serial.checked_add(n).is_none() {
            self.stamp.fill(0);
            self.out_stamp.fill(0);
            self.out_stamp2.fill(0);
            self.orig_stamp.fill(0);
            self.serial = 0;
        }
    }

    fn next_stamp(&mut self) -> u32 {
        self.serial += 1;
        self.serial
    }
}

fn interp_normal(mesh: &Mesh, attr: Attr) -> Vec3 {
    let Some(n) = &mesh.normals else {
        return Vec3::Y;
    };
    let v = match attr {
        Attr::Orig(o) => n[o as usize],
        Attr::Lerp(a, b, t) => n[a as usize].lerp(n[b as usize], t as f32),
        Attr::Bary(c, w) => {
            n[c[0] as usize] * w[0] as f32
                + n[c[1] as usize] * w[1] as f32
                + n[c[2] as usize] * w[2] as f32
        }
    };
    v.normalize_or(Vec3::Y)
}

fn interp_uv(mesh: &Mesh, attr: Attr) -> Vec2 {
    let Some(u) = &mesh.uvs else {
        return Vec2::ZERO;
    };
    match attr {
        Attr::Orig(o) => u[o as usize],
        Attr::Lerp(a, b, t) => u[a as usize].lerp(u[b as usize], t as f32),
        Attr::Bary(c, w) => {
            u[c[0] as usize] * w[0] as f32
                + u[c[1] as usize] * w[1] as f32
                + u[c[2] as usize] * w[2] as f32
        }
    }
}

/// Joins each piece of negative volume (the wall of a cavity that lies inside the cell
/// without touching its faces) to the smallest piece of positive volume around it, so a
/// fragment with a hollow is one fragment. Pieces are renumbered by first triangle; the
/// new count is returned. Pieces that are all positive cost one volume pass.
fn merge_cavities<S>(
    tris: &[(S, [u32; 3])],
    piece_of: &mut [u32],
    pieces: u32,
    pos: &[DVec3],
) -> u32 {
    let n = pieces as usize;
    let mut origin: Vec<Option<DVec3>> = vec![None; n];
    let mut volume = vec![0.0f64; n];
    let mut first = vec![usize::MAX; n];
    for (i, (_, v)) in tris.iter().enumerate() {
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
        for (i, (_, v)) in tris.iter().enumerate() {
            if piece_of[i] as usize == k {
                let [a, b, c] = v.map(|x| pos[x as usize]);
                sum += crate::winding::solid_angle(a, b, c, p);
            }
        }
        sum / (4.0 * std::f64::consts::PI)
    };
    let mut target: Vec<u32> = (0..pieces).collect();
    for cav in (0..n).filter(|&k| volume[k] < 0.0) {
        let [a, b, c] = tris[first[cav]].1.map(|x| pos[x as usize]);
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
