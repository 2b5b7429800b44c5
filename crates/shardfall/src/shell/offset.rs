//! Vertex normals per fan, the two offset copies, and the bands along open borders.

use std::collections::HashMap;

use glam::{DVec3, Vec2, Vec3};

use super::surface::Surface;
use super::{ShellOptions, ShellSide, ShellStats};
use crate::mesh::Mesh;

/// How far coinciding copies are moved apart: this fraction of the thickness, at most
/// [`NUDGE_EDGE`] of the shortest incident edge. Large enough to survive a later weld
/// on a fine grid (the cutter's is 2⁻²⁴ blast radii), small enough not to show.
const NUDGE: f64 = 1e-3;
/// Upper bound of the move as a fraction of the shortest incident edge.
const NUDGE_EDGE: f64 = 1e-2;

/// Appends a vertex (position, normal, UV) to the output mesh and returns its index.
type PushVertex<'a> = dyn FnMut(&mut Mesh, DVec3, DVec3, Option<Vec2>) -> u32 + 'a;

/// Bits of a position, `-0.0` read as `0.0` (the weld key of the output).
fn key(p: DVec3) -> [u64; 3] {
    [
        (p.x + 0.0).to_bits(),
        (p.y + 0.0).to_bits(),
        (p.z + 0.0).to_bits(),
    ]
}

pub(super) fn build(
    mesh: &Mesh,
    s: &Surface,
    thickness: f64,
    options: &ShellOptions,
    stats: &mut ShellStats,
) -> Mesh {
    let nf = s.fans;
    let n = s.welded.len();
    let mut fan_vertex = vec![0u32; nf];
    let mut normal = vec![DVec3::ZERO; nf];
    let mut angle_sum = vec![0.0f64; nf];
    let mut min_edge = vec![f64::INFINITY; nf];
    let mut towards = vec![DVec3::ZERO; nf];
    let mut face_normal = Vec::with_capacity(n);
    let mut angles = Vec::with_capacity(n);
    for tri in &s.welded {
        let p = tri.map(|v| s.positions[v as usize]);
        let fnorm = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        face_normal.push(fnorm);
        let mut a = [0.0; 3];
        for i in 0..3 {
            let (u, w) = (p[(i + 1) % 3] - p[i], p[(i + 2) % 3] - p[i]);
            a[i] = u.cross(w).length().atan2(u.dot(w));
        }
        angles.push(a);
    }
    for k in 0..n {
        let p = s.welded[k].map(|v| s.positions[v as usize]);
        let centroid = (p[0] + p[1] + p[2]) / 3.0;
        for i in 0..3 {
            let f = s.fan[3 * k + i] as usize;
            fan_vertex[f] = s.welded[k][i];
            normal[f] += angles[k][i] * face_normal[k];
            if face_normal[k] != DVec3::ZERO {
                angle_sum[f] += angles[k][i];
            }
            let e = p[i]
                .distance(p[(i + 1) % 3])
                .min(p[i].distance(p[(i + 2) % 3]));
            min_edge[f] = min_edge[f].min(e);
            towards[f] += centroid - p[i];
        }
    }
    let mut normal: Vec<DVec3> = normal.iter().map(|v| v.normalize_or_zero()).collect();
    // Fans without a normal (only zero-area triangles, or normals that cancel) take their
    // neighbours' within the same triangles, spreading out a few rounds, then +Z.
    for _ in 0..16 {
        let mut changed = false;
        let mut add = vec![DVec3::ZERO; nf];
        for k in 0..n {
            for i in 0..3 {
                let f = s.fan[3 * k + i] as usize;
                if normal[f] == DVec3::ZERO {
                    for j in 1..3 {
                        add[f] += normal[s.fan[3 * k + (i + j) % 3] as usize];
                    }
                }
            }
        }
        for f in 0..nf {
            if normal[f] == DVec3::ZERO {
                normal[f] = add[f].normalize_or_zero();
                changed |= normal[f] != DVec3::ZERO;
            }
        }
        if !changed {
            break;
        }
    }
    for v in &mut normal {
        if *v == DVec3::ZERO {
            *v = DVec3::Z;
        }
    }
    // Stretch: mean cos between the vertex normal and its faces, angle-weighted.
    let mut cos_sum = vec![0.0f64; nf];
    for (k, (corner_angles, fnormal)) in angles.iter().zip(&face_normal).enumerate().take(n) {
        for (i, angle) in corner_angles.iter().enumerate() {
            let f = s.fan[3 * k + i] as usize;
            cos_sum[f] += angle * normal[f].dot(*fnormal);
        }
    }
    let (d_out, d_in) = match options.side {
        ShellSide::Centered => (0.5 * thickness, 0.5 * thickness),
        ShellSide::Inward => (0.0, thickness),
    };
    let mut outer = vec![DVec3::ZERO; nf];
    let mut inner = vec![DVec3::ZERO; nf];
    for f in 0..nf {
        let raw = if angle_sum[f] > 0.0 && cos_sum[f] > 0.0 {
            angle_sum[f] / cos_sum[f]
        } else if angle_sum[f] > 0.0 {
            f64::INFINITY
        } else {
            1.0
        };
        let mut stretch = raw.clamp(1.0, options.max_stretch);
        let mut clamped = raw > options.max_stretch;
        if let Some(ratio) = options.max_offset_edge_ratio {
            let cap = ratio * min_edge[f];
            if (d_out + d_in) * stretch > cap {
                stretch = cap / (d_out + d_in);
                clamped = true;
            }
        }
        if clamped {
            stats.clamped += 1;
        }
        let p = s.positions[fan_vertex[f] as usize];
        outer[f] = p + normal[f] * (d_out * stretch);
        inner[f] = p - normal[f] * (d_in * stretch);
    }
    // Copies that coincide (coplanar fans around a pinched vertex) are moved apart.
    let mut taken: HashMap<[u64; 3], u32> = HashMap::with_capacity(2 * nf);
    for f in 0..nf {
        for copy in [&mut outer, &mut inner] {
            let mut tries = 0;
            while taken.contains_key(&key(copy[f])) && tries < 8 {
                let dir = towards[f].normalize_or(normal[f].any_orthonormal_vector());
                let step = (NUDGE * thickness).min(NUDGE_EDGE * min_edge[f]);
                copy[f] += dir * (step * f64::from(1 << tries));
                tries += 1;
            }
            if tries > 0 {
                stats.nudged += 1;
            }
            taken.insert(key(copy[f]), f as u32);
        }
    }

    // Output: one outer and one inner vertex per (source vertex, fan).
    let mut out = Mesh {
        materials: mesh.materials.clone(),
        ..Mesh::default()
    };
    let src_normals = mesh.normals.as_ref();
    let src_uvs = mesh.uvs.as_ref();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut uvs: Vec<Vec2> = Vec::new();
    let mut push = |out: &mut Mesh, p: DVec3, nrm: DVec3, uv: Option<Vec2>| {
        out.positions.push(p);
        normals.push(nrm.as_vec3());
        if let Some(uv) = uv {
            uvs.push(uv);
        }
        (out.positions.len() - 1) as u32
    };
    let mut ids: HashMap<(u32, u32), u32> = HashMap::new();
    let mut vertex = |out: &mut Mesh, src: u32, f: u32, push: &mut PushVertex| {
        *ids.entry((src, f)).or_insert_with(|| {
            let fu = f as usize;
            let mut nrm = normal[fu];
            if let Some(sn) = src_normals {
                let sn = sn[src as usize].as_dvec3();
                if sn.length_squared() > 0.0 {
                    nrm = if sn.dot(nrm) >= 0.0 { sn } else { -sn };
                }
            }
            let uv = src_uvs.map(|u| u[src as usize]);
            let o = push(out, outer[fu], nrm, uv);
            push(out, inner[fu], -nrm, uv);
            o
        })
    };
    for k in 0..n {
        let v: [u32; 3] =
            std::array::from_fn(|i| vertex(&mut out, s.corners[k][i], s.fan[3 * k + i], &mut push));
        let surface = mesh.surfaces[s.source[k] as usize];
        out.indices.push(v);
        out.indices.push([v[0] + 1, v[2] + 1, v[1] + 1]);
        out.surfaces.push(surface);
        out.surfaces.push(surface);
    }
    for k in 0..n {
        for i in 0..3 {
            if !s.open[3 * k + i] {
                continue;
            }
            let j = (i + 1) % 3;
            let (fa, fb) = (s.fan[3 * k + i] as usize, s.fan[3 * k + j] as usize);
            let (pa, pb) = (
                s.positions[s.welded[k][i] as usize],
                s.positions[s.welded[k][j] as usize],
            );
            let band_normal = (pb - pa).cross(face_normal[k]).normalize_or_zero();
            let uv = |c: usize| src_uvs.map(|u| u[s.corners[k][c] as usize]);
            let a_o = push(&mut out, outer[fa], band_normal, uv(i));
            let b_o = push(&mut out, outer[fb], band_normal, uv(j));
            let a_i = push(&mut out, inner[fa], band_normal, uv(i));
            let b_i = push(&mut out, inner[fb], band_normal, uv(j));
            let surface = mesh.surfaces[s.source[k] as usize];
            out.indices.push([b_o, a_o, a_i]);
            out.indices.push([b_o, a_i, b_i]);
            out.surfaces.push(surface);
            out.surfaces.push(surface);
        }
    }
    if src_normals.is_some() {
        out.normals = Some(normals);
    }
    if src_uvs.is_some() {
        out.uvs = Some(uvs);
    }
    out
}
