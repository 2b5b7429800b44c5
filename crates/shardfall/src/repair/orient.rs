//! Closed components turned inside out (every triangle wound clockwise seen from
//! outside, as some exporters write them), found and reversed.
//!
//! A closed component of negative volume is either the inner wall of a hollow solid (a
//! cavity: the cutter joins it to the component around it) or a solid turned inside out.
//! It is a cavity when a component of larger positive volume has winding number 1 at a
//! point of it; otherwise it is reversed, and so is a component of positive volume that
//! lies within it (the inner wall of a hollow solid turned inside out as a whole). Normals
//! are reversed with their component's triangles when they clearly agreed with its
//! winding.
//! Components of positive volume are otherwise left as they are, so closed parts that
//! cross each other (not nested) keep their orientation.

use glam::DVec3;

use crate::mesh::Mesh;

/// Relative volume (of the bounding-box diagonal cubed) below which a component is
/// flat, and keeps its orientation: a sheet or card, not a solid.
const FLAT: f64 = 1e-9;

/// Reverses every inside-out closed component of `mesh` (`comps`: the component of every
/// triangle, `count` of them) and returns how many it reversed.
pub(crate) fn orient_closed(mesh: &mut Mesh, comps: &[u32], count: usize) -> usize {
    let flip = inside_out(mesh, comps, count);
    let flipped = flip.iter().filter(|f| **f).count();
    if flipped == 0 {
        return 0;
    }
    // Normals: reversed with their component's triangles when they pointed the way the
    // inward winding did (clearly, over the component's corners: normals that do not
    // follow the surface at all, such as a constant placeholder, stay as they are).
    if let Some(normals) = mesh.normals.as_mut() {
        let mut agree = vec![0.0f64; count];
        let mut scale = vec![0.0f64; count];
        for (t, &[a, b, c]) in mesh.indices.iter().enumerate() {
            let k = comps[t] as usize;
            if !flip[k] {
                continue;
            }
            let [pa, pb, pc] = [a, b, c].map(|i| mesh.positions[i as usize]);
            let face = (pb - pa).cross(pc - pa);
            let sum = [a, b, c]
                .map(|i| normals[i as usize].as_dvec3())
                .iter()
                .sum::<DVec3>();
            agree[k] += face.dot(sum);
            scale[k] += face.length() * sum.length();
        }
        let mut done = vec![false; normals.len()];
        for (t, tri) in mesh.indices.iter().enumerate() {
            let k = comps[t] as usize;
            if !flip[k] || agree[k] <= 0.5 * scale[k] {
                continue;
            }
            for &i in tri {
                if !std::mem::replace(&mut done[i as usize], true) {
                    normals[i as usize] = -normals[i as usize];
                }
            }
        }
    }
    for (t, tri) in mesh.indices.iter_mut().enumerate() {
        if flip[comps[t] as usize] {
            tri.swap(1, 2);
        }
    }
    flipped
}

/// Per component, whether it is inside out (see the module documentation).
fn inside_out(mesh: &Mesh, comps: &[u32], count: usize) -> Vec<bool> {
    let pos = &mesh.positions;
    let mut origin: Vec<Option<DVec3>> = vec![None; count];
    // Six times the signed volume, about the component's first corner.
    let mut volume = vec![0.0f64; count];
    let mut lo = vec![DVec3::INFINITY; count];
    let mut hi = vec![DVec3::NEG_INFINITY; count];
    let mut first = vec![usize::MAX; count];
    for (t, &[a, b, c]) in mesh.indices.iter().enumerate() {
        let k = comps[t] as usize;
        let [pa, pb, pc] = [a, b, c].map(|i| pos[i as usize]);
        let o = *origin[k].get_or_insert(pa);
        volume[k] += (pa - o).dot((pb - o).cross(pc - o));
        lo[k] = lo[k].min(pa).min(pb).min(pc);
        hi[k] = hi[k].max(pa).max(pb).max(pc);
        if first[k] == usize::MAX {
            first[k] = t;
        }
    }
    let negative: Vec<usize> = (0..count)
        .filter(|&k| {
            let size = (hi[k] - lo[k]).length();
            first[k] != usize::MAX && volume[k] < -FLAT * size * size * size
        })
        .collect();
    let mut flip = vec![false; count];
    if negative.is_empty() {
        return flip;
    }
    // Each component's triangles, for the winding numbers below.
    let (start, by_comp) = crate::math::buckets::by_key(comps, count);
    // Winding number of component `k` at `p`, by solid angles (only components whose
    // bounds hold `p` pay this).
    let winding = |k: usize, p: DVec3| -> f64 {
        let mut sum = 0.0;
        for &t in &by_comp[start[k]..start[k + 1]] {
            let [pa, pb, pc] = mesh.indices[t as usize].map(|i| pos[i as usize]);
            sum += crate::winding::solid_angle(pa, pb, pc, p);
        }
        sum / (4.0 * std::f64::consts::PI)
    };
    // A point of component `k`: the centroid of its first triangle.
    let point = |k: usize| {
        let [a, b, c] = mesh.indices[first[k]];
        (pos[a as usize] + pos[b as usize] + pos[c as usize]) / 3.0
    };
    let inside = |p: DVec3, h: usize| p.cmpge(lo[h]).all() && p.cmple(hi[h]).all();
    let positive: Vec<usize> = (0..count).filter(|&h| volume[h] > 0.0).collect();
    for &k in &negative {
        let p = point(k);
        let hosted = positive
            .iter()
            .any(|&h| volume[h] > -volume[k] && inside(p, h) && (winding(h, p) - 1.0).abs() < 0.5);
        flip[k] = !hosted;
    }
    // A hollow solid turned inside out has its inner wall facing into the hollow: a
    // component of positive volume within the bounds of one just reversed, where that one
    // (as given) has winding number -1, is that wall, and becomes its cavity.
    let reversed: Vec<usize> = negative.iter().copied().filter(|&k| flip[k]).collect();
    if reversed.is_empty() {
        return flip;
    }
    for &k in &positive {
        let p = point(k);
        flip[k] = reversed.iter().any(|&h| {
            -volume[h] > volume[k]
                && lo[k].cmpge(lo[h]).all()
                && hi[k].cmple(hi[h]).all()
                && (winding(h, p) + 1.0).abs() < 0.5
        });
    }
    flip
}
