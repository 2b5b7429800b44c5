//! From surface triangles and caps to fragments: group by cell and mesh component, split
//! into connected pieces, attach attributes, compute mass properties and bonds.

use super::caps::Caps;
use super::cut::{Attr, Cut, FxMap};
use super::{FractureError, FractureStats};
use crate::fragment::{Bond, Fragment, FragmentSet, MassProperties};
use crate::mesh::{planar_uv, Mesh, SurfaceId};
use glam::{DVec3, Vec2, Vec3};
use std::collections::BTreeMap;

#[derive(Clone, Copy)]
enum Src {
    Surf(u32),
    /// Cap index, triangle index, used reversed (by the back cell).
    Cap(u32, u32, bool),
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

impl Cut<'_> {
    /// Builds the caps, then the fragments and their bonds.
    pub(crate) fn finish(mut self) -> Result<(FragmentSet, FractureStats), FractureError> {
        let tc = std::time::Instant::now();
        let caps = self.build_caps()?;
        let tc1 = std::time::Instant::now();
        let Caps { caps, full_cells, fallbacks, failures } = caps;
        let mut groups: BTreeMap<(u32, u32), Vec<(Src, [u32; 3])>> = BTreeMap::new();
        for (i, t) in self.surf.iter().enumerate() {
            groups.entry((t.cell, t.comp)).or_default().push((Src::Surf(i as u32), t.v));
        }
        let wanted: std::collections::BTreeSet<(u32, u32)> =
            groups.keys().copied().chain(full_cells.iter().copied()).collect();
        for (ci, cap) in caps.iter().enumerate() {
            let face = &self.cx.faces[cap.face as usize];
            for (cell, rev) in [(face.front, false), (face.back, true)] {
                if !wanted.contains(&(cell, cap.comp)) {
                    continue;
                }
                let g = groups.entry((cell, cap.comp)).or_default();
                for (ti, t) in cap.tris.iter().enumerate() {
                    let v = if rev { [t[0], t[2], t[1]] } else { *t };
                    g.push((Src::Cap(ci as u32, ti as u32, rev), v));
                }
            }
        }
        let mut fragments = Vec::new();
        // (cap, triangle, reversed) → fragment, for the bonds.
        let mut cap_owner: FxMap<(u32, u32, bool), u32> = FxMap::default();
        let mut cells_touched = std::collections::BTreeSet::new();
        let np = self.pool.pos.len();
        let mut scratch = Scratch {
            parent: vec![0; np],
            stamp: vec![0; np],
            out_idx: vec![0; np],
            out_stamp: vec![0; np],
            out_variant: vec![0; np],
            serial: 0,
        };
        for ((cell, _comp), tris) in &groups {
            // Pieces: triangles connected through shared vertices (union–find on pool ids).
            scratch.serial += 1;
            let g = scratch.serial;
            for (_, v) in tris {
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
            let mut roots: Vec<u32> = Vec::new();
            let mut members: Vec<Vec<usize>> = Vec::new();
            for (i, (_, v)) in tris.iter().enumerate() {
                let r = find(&mut scratch.parent, v[0]);
                let k = match roots.iter().position(|&x| x == r) {
                    Some(k) => k,
                    None => {
                        roots.push(r);
                        members.push(Vec::new());
                        roots.len() - 1
                    }
                };
                members[k].push(i);
            }
            for members in &members {
                let index = fragments.len() as u32;
                let mesh = self.piece_mesh(tris, members, &caps, &mut scratch);
                for &m in members {
                    if let Src::Cap(c, t, rev) = tris[m].0 {
                        cap_owner.insert((c, t, rev), index);
                    }
                }
                let uncut = members.iter().all(|&m| matches!(tris[m].0, Src::Surf(_)));
                let mass = MassProperties::of_mesh(&mesh, self.options.density);
                let bounds = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
                cells_touched.insert(*cell);
                fragments.push(Fragment { cell: *cell, mesh, mass, bounds, uncut });
            }
        }
        if std::env::var_os("SHARDFALL_PROFILE").is_some() {
            eprintln!("  caps {:.2} pieces {:.2}", (tc1 - tc).as_secs_f64() * 1e3, tc1.elapsed().as_secs_f64() * 1e3);
        }
        let mut bond_area: BTreeMap<(u32, u32), f64> = BTreeMap::new();
        for (ci, cap) in caps.iter().enumerate() {
            for (ti, t) in cap.tris.iter().enumerate() {
                let (Some(&a), Some(&b)) = (
                    cap_owner.get(&(ci as u32, ti as u32, false)),
                    cap_owner.get(&(ci as u32, ti as u32, true)),
                ) else {
                    continue;
                };
                if a == b {
                    continue;
                }
                let p = t.map(|v| self.pool.pos[v as usize]);
                let area = (p[1] - p[0]).cross(p[2] - p[0]).length() * 0.5;
                *bond_area.entry((a.min(b), a.max(b))).or_default() += area;
            }
        }
        let bonds = bond_area.into_iter().map(|((a, b), area)| Bond { a, b, area }).collect();
        let stats = FractureStats {
            cells_touched: cells_touched.len(),
            triangles_whole: self.whole,
            triangles_clipped: self.clipped,
            caps: caps.len(),
            cap_fallbacks: fallbacks,
            cap_failures: failures,
            degenerate_dropped: self.degenerate,
        };
        Ok((FragmentSet { fragments, bonds }, stats))
    }

    fn piece_mesh(
        &self,
        tris: &[(Src, [u32; 3])],
        members: &[usize],
        caps: &[super::caps::Cap],
        sc: &mut Scratch,
    ) -> Mesh {
        let src = self.mesh;
        let has_normals = src.normals.is_some();
        let mut out = Mesh { materials: src.materials.clone(), ..Mesh::default() };
        out.indices.reserve(members.len());
        out.surfaces.reserve(members.len());
        let expect = members.len() / 2 + 8;
        out.positions.reserve(expect);
        let mut normals: Vec<Vec3> = Vec::with_capacity(if has_normals { expect } else { 0 });
        let mut uvs: Vec<Vec2> = Vec::with_capacity(expect);
        // A pool vertex rarely has two attribute variants in one piece (a UV seam on a cut
        // edge); those go through the map.
        let mut seams: FxMap<(u32, u64), u32> = FxMap::default();
        sc.serial += 1;
        let stamp = sc.serial;
        let uv_scale = self.options.uv_scale;
        for &m in members {
            let (s, v) = tris[m];
            let mut tri = [0u32; 3];
            for k in 0..3 {
                let pool = v[k];
                let (variant, attr) = match s {
                    Src::Surf(i) => {
                        let t = &self.surf[i as usize];
                        let attr = t.attr[k];
                        let variant = match attr {
                            Attr::Orig(o) => u64::from(o),
                            Attr::Lerp(a, b, _) => (1u64 << 62) | (u64::from(a.min(b)) << 31) | u64::from(a.max(b)),
                            Attr::Bary(..) => (2u64 << 62) | u64::from(t.source),
                        };
                        (variant, Some(attr))
                    }
                    Src::Cap(c, _, rev) => ((3u64 << 62) | (u64::from(c) << 1) | u64::from(rev), None),
                };
                let p = pool as usize;
                let existing = if sc.out_stamp[p] == stamp {
                    if sc.out_variant[p] == variant {
                        Some(sc.out_idx[p])
                    } else {
                        seams.get(&(pool, variant)).copied()
                    }
                } else {
                    None
                };
                let id = match existing {
                    Some(id) => id,
                    None => {
                        let pos = self.pool.pos[p];
                        let (normal, uv) = match (s, attr) {
                            (Src::Surf(_), Some(attr)) => (interp_normal(src, attr), interp_uv(src, attr)),
                            (Src::Cap(c, _, rev), _) => {
                                let cap = &caps[c as usize];
                                let n = if rev { -cap.normal } else { cap.normal };
                                (n.as_vec3(), (planar_uv(pos, n) / uv_scale).as_vec2())
                            }
                            _ => (Vec3::Y, Vec2::ZERO),
                        };
                        out.positions.push(pos);
                        if has_normals {
                            normals.push(normal);
                        }
                        uvs.push(uv);
                        let id = (out.positions.len() - 1) as u32;
                        if sc.out_stamp[p] == stamp {
                            seams.insert((pool, variant), id);
                        } else {
                            sc.out_stamp[p] = stamp;
                            sc.out_variant[p] = variant;
                            sc.out_idx[p] = id;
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
        out
    }
}

/// Reusable arrays indexed by pool vertex, valid where their stamp matches.
struct Scratch {
    parent: Vec<u32>,
    stamp: Vec<u32>,
    out_idx: Vec<u32>,
    out_stamp: Vec<u32>,
    out_variant: Vec<u64>,
    serial: u32,
}

fn interp_normal(mesh: &Mesh, attr: Attr) -> Vec3 {
    let Some(n) = &mesh.normals else { return Vec3::Y };
    let v = match attr {
        Attr::Orig(o) => n[o as usize],
        Attr::Lerp(a, b, t) => n[a as usize].lerp(n[b as usize], t as f32),
        Attr::Bary(c, w) => {
            n[c[0] as usize] * w[0] as f32 + n[c[1] as usize] * w[1] as f32 + n[c[2] as usize] * w[2] as f32
        }
    };
    v.normalize_or(Vec3::Y)
}

fn interp_uv(mesh: &Mesh, attr: Attr) -> Vec2 {
    let Some(u) = &mesh.uvs else { return Vec2::ZERO };
    match attr {
        Attr::Orig(o) => u[o as usize],
        Attr::Lerp(a, b, t) => u[a as usize].lerp(u[b as usize], t as f32),
        Attr::Bary(c, w) => u[c[0] as usize] * w[0] as f32 + u[c[1] as usize] * w[1] as f32 + u[c[2] as usize] * w[2] as f32,
    }
}
