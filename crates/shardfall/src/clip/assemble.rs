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

#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum VKey {
    Surf(u32, u8, u32, u32),
    Cap(u32, u32),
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
        let caps = self.build_caps()?;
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
        for ((cell, _comp), tris) in &groups {
            let n = tris.len() as u32;
            let mut parent: Vec<u32> = (0..n).collect();
            let mut edge_owner: FxMap<(u32, u32), u32> = FxMap::default();
            for (i, (_, v)) in tris.iter().enumerate() {
                for k in 0..3 {
                    let (a, b) = (v[k], v[(k + 1) % 3]);
                    let key = (a.min(b), a.max(b));
                    match edge_owner.get(&key) {
                        Some(&j) => {
                            let (ra, rb) = (find(&mut parent, i as u32), find(&mut parent, j));
                            if ra != rb {
                                parent[ra.max(rb) as usize] = ra.min(rb);
                            }
                        }
                        None => {
                            edge_owner.insert(key, i as u32);
                        }
                    }
                }
            }
            let mut pieces: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
            for i in 0..n {
                let r = find(&mut parent, i);
                pieces.entry(r).or_default().push(i as usize);
            }
            for members in pieces.values() {
                let index = fragments.len() as u32;
                let mesh = self.piece_mesh(tris, members, &caps);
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

    fn piece_mesh(&self, tris: &[(Src, [u32; 3])], members: &[usize], caps: &[super::caps::Cap]) -> Mesh {
        let src = self.mesh;
        let has_normals = src.normals.is_some();
        let mut out = Mesh { materials: src.materials.clone(), ..Mesh::default() };
        let mut normals: Vec<Vec3> = Vec::new();
        let mut uvs: Vec<Vec2> = Vec::new();
        let mut index: FxMap<VKey, u32> = FxMap::default();
        let uv_scale = self.options.uv_scale;
        for &m in members {
            let (s, v) = tris[m];
            let mut tri = [0u32; 3];
            for k in 0..3 {
                let pool = v[k];
                let pos = self.pool.pos[pool as usize];
                let (key, normal, uv) = match s {
                    Src::Surf(i) => {
                        let t = &self.surf[i as usize];
                        // The k-th corner of the stored triangle is v[k] (surface triangles
                        // are not reordered).
                        let attr = t.attr[k];
                        let key = match attr {
                            Attr::Orig(o) => VKey::Surf(pool, 0, o, 0),
                            Attr::Lerp(a, b, _) => VKey::Surf(pool, 1, a.min(b), a.max(b)),
                            Attr::Bary(..) => VKey::Surf(pool, 2, t.source, 0),
                        };
                        (key, interp_normal(src, attr), interp_uv(src, attr))
                    }
                    Src::Cap(c, _, rev) => {
                        let cap = &caps[c as usize];
                        let n = if rev { -cap.normal } else { cap.normal };
                        let uv = planar_uv(pos, n) / uv_scale;
                        (VKey::Cap(pool, (c << 1) | u32::from(rev)), n.as_vec3(), uv.as_vec2())
                    }
                };
                let id = *index.entry(key).or_insert_with(|| {
                    out.positions.push(pos);
                    normals.push(normal);
                    uvs.push(uv);
                    (out.positions.len() - 1) as u32
                });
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
