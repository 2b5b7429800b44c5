//! Closed components turned inside out (every triangle wound clockwise seen from
//! outside, as some exporters write them), found and reversed.
//!
//! A closed component of negative volume is either the inner wall of a hollow solid (a
//! cavity: the cutter joins it to the component around it) or a solid turned inside out.
//! It is a cavity when it has a host, by the rule the cutter uses
//! ([`Components::host`]: a component of larger positive volume with winding number 1
//! at a point of it); otherwise it is reversed, and so is a component of positive volume that
//! lies within it (the inner wall of a hollow solid turned inside out as a whole). Normals
//! are reversed with their component's triangles when they clearly agreed with its
//! winding.
//! Components of positive volume are otherwise left as they are, so closed parts that
//! cross each other (not nested) keep their orientation.

use glam::DVec3;

use crate::mesh::Mesh;
use crate::winding::nesting::Components;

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
    let c = Components::of(&mesh.indices, &mesh.positions, comps, count);
    let volume = &c.six_volume;
    let (lo, hi) = (&c.lo, &c.hi);
    let negative: Vec<usize> = (0..count)
        .filter(|&k| {
            let size = (hi[k] - lo[k]).length();
            c.first[k] != usize::MAX && volume[k] < -FLAT * size * size * size
        })
        .collect();
    let mut flip = vec![false; count];
    for &k in &negative {
        flip[k] = c.host(k).is_none();
    }
    // A hollow solid turned inside out has its inner wall facing into the hollow: a
    // component of positive volume within the bounds of one just reversed, where that one
    // (as given) has winding number -1, is that wall, and becomes its cavity.
    let reversed: Vec<usize> = negative.iter().copied().filter(|&k| flip[k]).collect();
    if reversed.is_empty() {
        return flip;
    }
    for k in (0..count).filter(|&k| volume[k] > 0.0) {
        let p = c.point(k);
        flip[k] = reversed.iter().any(|&h| {
            -volume[h] > volume[k]
                && lo[k].cmpge(lo[h]).all()
                && hi[k].cmple(hi[h]).all()
                && (c.winding(h, p) + 1.0).abs() < 0.5
        });
    }
    flip
}
