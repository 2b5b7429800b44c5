//! Wavefront OBJ reader: `v`, `vt`, `vn`, `f` (polygons, negative indices, `v/vt/vn`
//! forms), `o` (one node per object), `g` (names an unnamed object), `usemtl`.
//! Everything else (`mtllib`, `s`, `l`, `p`, free-form geometry) is ignored.

use std::collections::HashMap;

use glam::{DVec3, Vec2, Vec3};

use super::text::{lines, number};
use super::{fan, IoError, LoadedNode};
use crate::mesh::{Mesh, SurfaceId};

const FORMAT: &str = "obj";
const NONE: u32 = u32::MAX;

/// One `o` object being assembled. Its vertices are the distinct `(v, vt, vn)` triples
/// its faces use, so positions stay shared wherever the attributes agree.
struct Object {
    name: Option<String>,
    /// Set when the name came from `o`, which `g` must not override.
    named_by_o: bool,
    positions: Vec<DVec3>,
    uvs: Vec<Vec2>,
    normals: Vec<Vec3>,
    any_uv: bool,
    any_normal: bool,
    vertex_of: HashMap<[u32; 3], u32>,
    indices: Vec<[u32; 3]>,
    surfaces: Vec<SurfaceId>,
    materials: Vec<String>,
}

impl Object {
    fn new(name: Option<String>, named_by_o: bool) -> Object {
        Object {
            name,
            named_by_o,
            positions: Vec::new(),
            uvs: Vec::new(),
            normals: Vec::new(),
            any_uv: false,
            any_normal: false,
            vertex_of: HashMap::new(),
            indices: Vec::new(),
            surfaces: Vec::new(),
            materials: Vec::new(),
        }
    }

    fn material(&mut self, name: &str) -> SurfaceId {
        super::intern_material(&mut self.materials, name)
    }

    fn into_node(self, stem: &str) -> LoadedNode {
        let mut mesh = Mesh {
            positions: self.positions,
            normals: None,
            uvs: None,
            indices: self.indices,
            surfaces: self.surfaces,
            materials: self.materials,
        };
        // A vertex without `vt`/`vn` in an object where others have them gets zero.
        if self.any_uv {
            mesh.uvs = Some(self.uvs);
        }
        if self.any_normal {
            mesh.normals = Some(self.normals);
        }
        LoadedNode {
            name: self.name.unwrap_or_else(|| stem.to_string()),
            mesh,
            extras: None,
            attributes: super::VertexAttributes::new(),
        }
    }
}

/// Resolves a 1-based (or negative, relative) OBJ index against `count` items so far.
fn resolve(token: &str, count: usize, what: &str, line: usize) -> Result<u32, IoError> {
    let i: i64 = token.parse().map_err(|_| {
        IoError::parse(
            FORMAT,
            Some(line),
            format!("expected a {what} index (an integer), found {token:?}"),
        )
    })?;
    let resolved = if i > 0 { i - 1 } else { count as i64 + i };
    if i == 0 || resolved < 0 || resolved >= count as i64 {
        return Err(IoError::parse(
            FORMAT,
            Some(line),
            format!("{what} index {i} does not refer to one of the {count} {what}s defined so far"),
        ));
    }
    Ok(resolved as u32)
}

pub(super) fn read(bytes: &[u8], stem: &str) -> Result<Vec<LoadedNode>, IoError> {
    let mut v: Vec<DVec3> = Vec::new();
    let mut vt: Vec<Vec2> = Vec::new();
    let mut vn: Vec<Vec3> = Vec::new();
    let mut done: Vec<Object> = Vec::new();
    let mut current = Object::new(None, false);
    let mut material: Option<String> = None;
    let mut polygon: Vec<u32> = Vec::new();

    // A line ending in a backslash continues on the next one; errors report where the
    // logical line starts.
    let mut pending: Option<(usize, String)> = None;
    let logical = lines(bytes).filter_map(|(line_no, line)| {
        let (start, mut text) = pending.take().unwrap_or((line_no, String::new()));
        match line.trim_end().strip_suffix('\\') {
            Some(head) => {
                text.push_str(head);
                text.push(' ');
                pending = Some((start, text));
                None
            }
            None => {
                text.push_str(&line);
                Some((start, text))
            }
        }
    });
    for (line_no, line) in logical {
        let mut tokens = line.split_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let x = number(FORMAT, line_no, tokens.next(), "vertex x")?;
                let y = number(FORMAT, line_no, tokens.next(), "vertex y")?;
                let z = number(FORMAT, line_no, tokens.next(), "vertex z")?;
                v.push(DVec3::new(x, y, z));
            }
            "vt" => {
                let u = number(FORMAT, line_no, tokens.next(), "texture u")?;
                let t = match tokens.next() {
                    Some(tok) => number(FORMAT, line_no, Some(tok), "texture v")?,
                    None => 0.0,
                };
                vt.push(Vec2::new(u as f32, t as f32));
            }
            "vn" => {
                let x = number(FORMAT, line_no, tokens.next(), "normal x")?;
                let y = number(FORMAT, line_no, tokens.next(), "normal y")?;
                let z = number(FORMAT, line_no, tokens.next(), "normal z")?;
                vn.push(Vec3::new(x as f32, y as f32, z as f32));
            }
            "f" => {
                polygon.clear();
                for corner in tokens {
                    let mut parts = corner.split('/');
                    let pi = resolve(parts.next().unwrap_or(""), v.len(), "vertex", line_no)?;
                    let ti = match parts.next() {
                        Some("") | None => NONE,
                        Some(tok) => resolve(tok, vt.len(), "texture coordinate", line_no)?,
                    };
                    let ni = match parts.next() {
                        Some("") | None => NONE,
                        Some(tok) => resolve(tok, vn.len(), "normal", line_no)?,
                    };
                    if parts.next().is_some() {
                        return Err(IoError::parse(
                            FORMAT,
                            Some(line_no),
                            format!("face corner {corner:?} has more than three parts (expected v, v/vt, v//vn or v/vt/vn)"),
                        ));
                    }
                    let obj = &mut current;
                    let next = obj.positions.len() as u32;
                    let index = *obj.vertex_of.entry([pi, ti, ni]).or_insert(next);
                    if index == next {
                        obj.positions.push(v[pi as usize]);
                        obj.uvs.push(if ti == NONE {
                            Vec2::ZERO
                        } else {
                            vt[ti as usize]
                        });
                        obj.normals.push(if ni == NONE {
                            Vec3::ZERO
                        } else {
                            vn[ni as usize]
                        });
                        obj.any_uv |= ti != NONE;
                        obj.any_normal |= ni != NONE;
                    }
                    polygon.push(index);
                }
                if polygon.len() < 3 {
                    return Err(IoError::parse(
                        FORMAT,
                        Some(line_no),
                        format!("a face needs at least 3 corners, found {}", polygon.len()),
                    ));
                }
                let surface = current.material(material.as_deref().unwrap_or("default"));
                let before = current.indices.len();
                fan(&polygon, &mut current.indices);
                let added = current.indices.len() - before;
                current.surfaces.extend(std::iter::repeat_n(surface, added));
            }
            "o" | "g" => {
                let name: Vec<&str> = tokens.collect();
                let name = (!name.is_empty()).then(|| name.join(" "));
                if keyword == "o" {
                    if current.indices.is_empty() {
                        // An object without faces yet (or the implicit first one) is renamed.
                        current.name = name;
                        current.named_by_o = true;
                    } else {
                        done.push(std::mem::replace(&mut current, Object::new(name, true)));
                    }
                } else if !current.named_by_o
                    && current.name.is_none()
                    && current.indices.is_empty()
                {
                    // Groups only name an object that has no name yet; they never split it.
                    current.name = name;
                }
            }
            "usemtl" => {
                let name: Vec<&str> = tokens.collect();
                material = Some(if name.is_empty() {
                    "default".to_string()
                } else {
                    name.join(" ")
                });
            }
            _ => {}
        }
    }
    done.push(current);
    Ok(done
        .into_iter()
        .filter(|o| !o.indices.is_empty())
        .map(|o| o.into_node(stem))
        .collect())
}
