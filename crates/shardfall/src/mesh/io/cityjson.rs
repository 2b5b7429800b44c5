//! CityJSON reader (versions 1.0 to 2.0, `.city.json` / `.cityjson`): one [`LoadedNode`]
//! per city object that has surface geometry, in file order.
//!
//! - Vertices are decompressed with the `transform` (integers × `scale` + `translate`);
//!   files without one (CityJSON 1.0) hold real coordinates. An origin is subtracted so
//!   the output stays precise in `f32`: the transform's `translate` rounded down to whole
//!   metres, or the minimum of the vertices rounded down when there is no transform. It
//!   is recorded in each node's extras as `{"cityjson": {"origin": [x, y, z]}}`, in the
//!   file's own axes and units.
//! - Output axes are the project's (glTF Y-up): x = east (CityJSON x), y = up (CityJSON
//!   z), z = −north (−CityJSON y). This is a rotation, so windings are kept.
//! - Per object, only the geometry of the highest LoD is read (ties: the first). Surface
//!   types are read (`MultiSurface`, `CompositeSurface`, `Solid` with its inner shells,
//!   `MultiSolid`, `CompositeSolid`); `MultiPoint` and `MultiLineString` are ignored; a
//!   `GeometryInstance` is resolved through `"geometry-templates"` (row-major
//!   `transformationMatrix` applied to the template vertices, then the reference point
//!   added) and skipped, counted, when the file has no templates.
//! - Every surface is a polygon with optional holes, triangulated on its best-fit (Newell)
//!   plane by the project's constrained Delaunay triangulation, facing the way its outer
//!   ring turns (counter-clockwise seen from outside). Rings with fewer than 3 distinct
//!   points, no area or non-finite coordinates, and holes outside their polygon, are
//!   skipped and counted ([`CityJsonStats`]).
//! - With `semantics`, each triangle's [`SurfaceId`] names its semantic surface type
//!   (`RoofSurface`, `WallSurface`, …) in [`Mesh::materials`]; surfaces without one, and
//!   geometries without semantics, use the object type as material.
//!
//! Textures, materials of the `appearance` and the other LoDs are not read.

use std::collections::{HashMap, HashSet};
use std::fmt;

use glam::{DMat3, DMat4, DVec2, DVec3};
use serde::de::{Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use serde_json::{Map, Value};

use super::{IoError, LoadedNode, VertexAttributes};
use crate::clip::triangulate::triangulate;
use crate::mesh::{Mesh, SurfaceId};

/// What the CityJSON reader counted on a file: objects read, and what it skipped or had to
/// work around. Returned by [`read_cityjson`](super::read_cityjson).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CityJsonStats {
    /// City objects in the file.
    pub objects: usize,
    /// Nodes returned: objects whose chosen geometry gave at least one triangle.
    pub nodes: usize,
    /// Rings skipped: fewer than 3 distinct points, zero area, non-finite coordinates
    /// (a skipped outer ring takes its holes with it, all counted), holes lying outside
    /// their polygon, empty surfaces, and the rings of polygons over 1024 points that
    /// visit a point twice.
    pub skipped_rings: usize,
    /// `GeometryInstance` geometries skipped because the file has no
    /// `"geometry-templates"`.
    pub skipped_instances: usize,
    /// Polygons the constrained Delaunay triangulation could not take (self-touching or
    /// crossing rings), triangulated by ear clipping instead.
    pub triangulation_fallbacks: usize,
}

/// The members of the root object this reader uses; `CityObjects` keeps the file order.
#[derive(Deserialize)]
struct Document {
    #[serde(rename = "type")]
    kind: Option<Value>,
    #[serde(rename = "CityObjects")]
    city_objects: Option<Objects>,
    vertices: Option<Value>,
    transform: Option<Value>,
    #[serde(rename = "geometry-templates")]
    templates: Option<Value>,
}

/// `CityObjects` in file order (`serde_json::Map` would sort the ids).
enum Objects {
    Ordered(Vec<(String, Value)>),
    NotAnObject,
}

impl<'de> Deserialize<'de> for Objects {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ObjectsVisitor)
    }
}

struct ObjectsVisitor;

impl<'de> Visitor<'de> for ObjectsVisitor {
    type Value = Objects;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("the CityObjects object")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Objects, A::Error> {
        let mut out = Vec::new();
        while let Some(entry) = map.next_entry::<String, Value>()? {
            out.push(entry);
        }
        Ok(Objects::Ordered(out))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Objects, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Objects::NotAnObject)
    }

    fn visit_bool<E>(self, _: bool) -> Result<Objects, E> {
        Ok(Objects::NotAnObject)
    }

    fn visit_i64<E>(self, _: i64) -> Result<Objects, E> {
        Ok(Objects::NotAnObject)
    }

    fn visit_u64<E>(self, _: u64) -> Result<Objects, E> {
        Ok(Objects::NotAnObject)
    }

    fn visit_f64<E>(self, _: f64) -> Result<Objects, E> {
        Ok(Objects::NotAnObject)
    }

    fn visit_str<E>(self, _: &str) -> Result<Objects, E> {
        Ok(Objects::NotAnObject)
    }

    fn visit_unit<E>(self) -> Result<Objects, E> {
        Ok(Objects::NotAnObject)
    }
}

fn invalid(message: impl Into<String>) -> IoError {
    IoError::InvalidCityJson {
        message: message.into(),
    }
}

fn bad_transform(message: impl Into<String>) -> IoError {
    IoError::BadTransform {
        message: message.into(),
    }
}

fn malformed(object: &str, message: impl Into<String>) -> IoError {
    IoError::MalformedBoundaries {
        object: object.to_string(),
        message: message.into(),
    }
}

/// CityJSON axes (east, north, up) to the output's (east, up, −north).
fn to_output(p: DVec3) -> DVec3 {
    DVec3::new(p.x, p.z, -p.y)
}

/// Three numbers, or `None`.
fn triple(v: &Value) -> Option<DVec3> {
    match v.as_array()?.as_slice() {
        [x, y, z] => Some(DVec3::new(x.as_f64()?, y.as_f64()?, z.as_f64()?)),
        _ => None,
    }
}

/// `(scale, translate)`, checked.
fn parse_transform(t: &Value) -> Result<(DVec3, DVec3), IoError> {
    let t = t
        .as_object()
        .ok_or_else(|| bad_transform("transform is not an object"))?;
    let get = |key: &str| -> Result<DVec3, IoError> {
        let v = t
            .get(key)
            .ok_or_else(|| bad_transform(format!("transform has no {key:?}")))?;
        let p = triple(v)
            .ok_or_else(|| bad_transform(format!("transform {key:?} is not three numbers: {v}")))?;
        if !p.is_finite() {
            return Err(bad_transform(format!("transform {key:?} is not finite")));
        }
        Ok(p)
    };
    let scale = get("scale")?;
    let translate = get("translate")?;
    if scale.x == 0.0 || scale.y == 0.0 || scale.z == 0.0 {
        return Err(bad_transform(format!(
            "transform scale {:?} has a zero component",
            scale.to_array()
        )));
    }
    Ok((scale, translate))
}

fn parse_vertices(v: &Value, what: &str) -> Result<Vec<DVec3>, IoError> {
    let list = v
        .as_array()
        .ok_or_else(|| invalid(format!("{what} is not an array")))?;
    list.iter()
        .enumerate()
        .map(|(i, p)| {
            triple(p).ok_or_else(|| {
                invalid(format!("{what}[{i}] is not an array of three numbers: {p}"))
            })
        })
        .collect()
}

/// The templates of `"geometry-templates"`, their vertices in real coordinates.
struct Templates<'a> {
    geometries: &'a [Value],
    vertices: Vec<DVec3>,
}

fn parse_templates(t: &Value) -> Result<Templates<'_>, IoError> {
    let t = t
        .as_object()
        .ok_or_else(|| invalid("geometry-templates is not an object"))?;
    let geometries = t
        .get("templates")
        .and_then(Value::as_array)
        .ok_or_else(|| invalid("geometry-templates has no \"templates\" array"))?;
    let vertices = match t.get("vertices-templates") {
        Some(v) => parse_vertices(v, "vertices-templates")?,
        None => Vec::new(),
    };
    Ok(Templates {
        geometries,
        vertices,
    })
}

/// A geometry's LoD for comparison (`"2.2"` or, in 1.0, `2.2`); missing or unreadable is
/// lowest.
fn lod_rank(g: &Map<String, Value>) -> f64 {
    let lod = match g.get("lod") {
        Some(Value::String(s)) => s.trim().parse::<f64>().ok(),
        Some(Value::Number(n)) => n.as_f64(),
        _ => None,
    };
    lod.filter(|l| l.is_finite()).unwrap_or(f64::NEG_INFINITY)
}

/// The LoD as written, for the extras.
fn lod_label(g: &Map<String, Value>) -> Value {
    match g.get("lod") {
        Some(Value::String(s)) => Value::String(s.clone()),
        Some(Value::Number(n)) => Value::String(n.to_string()),
        _ => Value::Null,
    }
}

/// Array levels above the surfaces in a geometry's `boundaries`, for the surface types.
fn surface_levels(kind: &str) -> Option<u32> {
    match kind {
        "MultiSurface" | "CompositeSurface" => Some(1),
        "Solid" => Some(2),
        "MultiSolid" | "CompositeSolid" => Some(3),
        _ => None,
    }
}

/// Where the vertex indices of the chosen geometry point.
enum Points<'a> {
    /// The document's `vertices`, relative to the origin, CityJSON axes.
    Main(&'a [DVec3]),
    /// Template vertices (real coordinates) placed by an instance: `matrix · v + reference`
    /// (the reference relative to the origin).
    Instance {
        vertices: &'a [DVec3],
        matrix: DMat4,
        reference: DVec3,
    },
}

impl Points<'_> {
    fn count(&self) -> usize {
        match self {
            Points::Main(v) => v.len(),
            Points::Instance { vertices, .. } => vertices.len(),
        }
    }

    /// Output position of vertex `i` (checked against [`Points::count`] by the caller).
    fn get(&self, i: usize) -> DVec3 {
        match self {
            Points::Main(v) => to_output(v[i]),
            Points::Instance {
                vertices,
                matrix,
                reference,
            } => to_output(matrix.transform_point3(vertices[i]) + *reference),
        }
    }
}

/// The geometry chosen for an object.
struct Chosen<'a> {
    geometry: &'a Map<String, Value>,
    lod: f64,
    /// Set for a `GeometryInstance`: the template's label and the placement.
    instance: Option<(String, DMat4, DVec3)>,
}

/// One object's mesh being assembled.
struct Builder {
    positions: Vec<DVec3>,
    index_of: HashMap<u64, u32>,
    indices: Vec<[u32; 3]>,
    surfaces: Vec<SurfaceId>,
    materials: Vec<String>,
}

impl Builder {
    fn new() -> Builder {
        Builder {
            positions: Vec::new(),
            index_of: HashMap::new(),
            indices: Vec::new(),
            surfaces: Vec::new(),
            materials: Vec::new(),
        }
    }

    fn material(&mut self, name: &str) -> SurfaceId {
        super::intern_material(&mut self.materials, name)
    }

    fn vertex(&mut self, id: u64, p: DVec3) -> u32 {
        let next = self.positions.len() as u32;
        let index = *self.index_of.entry(id).or_insert(next);
        if index == next {
            self.positions.push(p);
        }
        index
    }

    /// Triangulates one polygon (`rings[0]` outer, the rest holes; `(vertex id,
    /// position)` per corner) onto `surface`. `flip` reverses every ring first.
    fn polygon(
        &mut self,
        rings: Vec<Vec<(u64, DVec3)>>,
        surface: SurfaceId,
        flip: bool,
        stats: &mut CityJsonStats,
    ) {
        let rings: Vec<Vec<(u64, DVec3)>> = rings.into_iter().map(|r| clean(r, flip)).collect();
        let Some(outer) = rings.first() else {
            stats.skipped_rings += 1;
            return;
        };
        let finite = |r: &[(u64, DVec3)]| r.iter().all(|(_, p)| p.is_finite());
        if outer.len() < 3 || !finite(outer) {
            stats.skipped_rings += rings.len();
            return;
        }
        let normal = newell(outer);
        let o = outer[0].1;
        let extent2 = outer
            .iter()
            .map(|(_, p)| (*p - o).length_squared())
            .fold(0.0, f64::max);
        let tiny = 1e-12 * extent2;
        // Written so that NaN and infinities fail too.
        let length = normal.length();
        if !(length.is_finite() && length > tiny) {
            stats.skipped_rings += rings.len();
            return;
        }
        // A right-handed basis (u, v, n): the outer ring turns counter-clockwise in 2D.
        let n = normal.normalize();
        let u = n.any_orthonormal_vector();
        let v = n.cross(u);
        let project = |p: DVec3| DVec2::new((p - o).dot(u), (p - o).dot(v));

        let mut pts: Vec<DVec2> = Vec::new();
        let mut corners: Vec<(u64, DVec3)> = Vec::new();
        let mut loops: Vec<Vec<u32>> = Vec::new();
        let outer2: Vec<DVec2> = outer.iter().map(|(_, p)| project(*p)).collect();
        loops.push((0..outer.len() as u32).collect());
        pts.extend_from_slice(&outer2);
        corners.extend_from_slice(outer);
        for hole in &rings[1..] {
            if hole.len() < 3 || !finite(hole) {
                stats.skipped_rings += 1;
                continue;
            }
            let mut hole2: Vec<DVec2> = hole.iter().map(|(_, p)| project(*p)).collect();
            let area = signed_area(&hole2);
            let inside = hole2.iter().any(|&p| winding(&outer2, p) != 0);
            if !(area.is_finite() && area.abs() > tiny && inside) {
                stats.skipped_rings += 1;
                continue;
            }
            let mut hole = hole.clone();
            if area > 0.0 {
                // Holes turn clockwise; some writers give them the outer ring's turn.
                hole.reverse();
                hole2.reverse();
            }
            let start = pts.len() as u32;
            loops.push((start..start + hole.len() as u32).collect());
            pts.extend_from_slice(&hole2);
            corners.extend_from_slice(&hole);
        }
        if has_repeated_point(&pts) {
            if pts.len() > MAX_REPEATING_POINTS {
                // Splitting is quadratic; such rings are not real building geometry.
                stats.skipped_rings += loops.len();
                return;
            }
            // A ring that touches itself (or a hole touching its outer ring) shares points:
            // give each point one slot and split the rings where they revisit one, so the
            // constrained Delaunay triangulation sees simple loops meeting at vertices.
            (pts, corners, loops) = split_pinches(&pts, &corners, &loops);
        }
        let mut tris = Vec::new();
        if triangulate(&pts, &loops, &mut tris) {
            stats.triangulation_fallbacks += 1;
        }
        for t in tris {
            let [a, b, c] = t.map(|k| corners[k as usize]);
            if a.0 == b.0 || b.0 == c.0 || a.0 == c.0 || (b.1 - a.1).cross(c.1 - a.1) == DVec3::ZERO
            {
                continue;
            }
            let tri = [a, b, c].map(|(id, p)| self.vertex(id, p));
            self.indices.push(tri);
            self.surfaces.push(surface);
        }
    }

    fn into_mesh(self) -> Mesh {
        Mesh {
            positions: self.positions,
            normals: None,
            uvs: None,
            indices: self.indices,
            surfaces: self.surfaces,
            materials: self.materials,
        }
    }
}

/// Polygons with more points than this that visit a point twice are skipped and counted
/// (splitting them into simple loops is quadratic). Real rings that touch themselves are
/// far smaller.
const MAX_REPEATING_POINTS: usize = 1024;

/// A polygon ready to triangulate: 2D points, their `(vertex id, position)`, loops.
type PolygonLoops = (Vec<DVec2>, Vec<(u64, DVec3)>, Vec<Vec<u32>>);

/// One slot per distinct point, and every loop split where it revisits a slot into
/// sub-loops of at least 3 slots (shorter ones are spikes without area).
fn split_pinches(pts: &[DVec2], corners: &[(u64, DVec3)], loops: &[Vec<u32>]) -> PolygonLoops {
    let mut slot_of: HashMap<(u64, u64), u32> = HashMap::new();
    let mut new_pts = Vec::new();
    let mut new_corners = Vec::new();
    let slot: Vec<u32> = pts
        .iter()
        .zip(corners)
        .map(|(p, c)| {
            let key = ((p.x + 0.0).to_bits(), (p.y + 0.0).to_bits());
            *slot_of.entry(key).or_insert_with(|| {
                new_pts.push(*p);
                new_corners.push(*c);
                new_pts.len() as u32 - 1
            })
        })
        .collect();
    let mut new_loops = Vec::new();
    for l in loops {
        let mut stack: Vec<u32> = Vec::with_capacity(l.len());
        for &k in l {
            let s = slot[k as usize];
            if let Some(j) = stack.iter().position(|&x| x == s) {
                let sub: Vec<u32> = stack.drain(j..).collect();
                stack.push(s);
                if sub.len() >= 3 {
                    new_loops.push(sub);
                }
            } else {
                stack.push(s);
            }
        }
        if stack.len() >= 3 {
            new_loops.push(stack);
        }
    }
    (new_pts, new_corners, new_loops)
}

/// True when two of `pts` are the same point.
fn has_repeated_point(pts: &[DVec2]) -> bool {
    let mut seen = HashSet::with_capacity(pts.len());
    // `+ 0.0` makes -0 and +0 one key.
    !pts.iter()
        .all(|p| seen.insert(((p.x + 0.0).to_bits(), (p.y + 0.0).to_bits())))
}

/// Drops repeated consecutive positions (and a closing repeat of the first); reverses
/// when `flip`.
fn clean(ring: Vec<(u64, DVec3)>, flip: bool) -> Vec<(u64, DVec3)> {
    let mut out: Vec<(u64, DVec3)> = Vec::with_capacity(ring.len());
    for c in ring {
        if out.last().is_none_or(|l| l.1 != c.1) {
            out.push(c);
        }
    }
    while out.len() > 1 && out.first().map(|f| f.1) == out.last().map(|l| l.1) {
        out.pop();
    }
    if flip {
        out.reverse();
    }
    out
}

/// Newell's normal of a ring: twice its vector area, pointing the way it turns.
fn newell(ring: &[(u64, DVec3)]) -> DVec3 {
    let o = ring[0].1;
    let mut n = DVec3::ZERO;
    for k in 0..ring.len() {
        let a = ring[k].1 - o;
        let b = ring[(k + 1) % ring.len()].1 - o;
        n += a.cross(b);
    }
    n
}

fn signed_area(ring: &[DVec2]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|k| ring[k].perp_dot(ring[(k + 1) % n]))
        .sum::<f64>()
        * 0.5
}

/// Winding number of `ring` around `p` (0 outside, ±1 inside a simple ring).
fn winding(ring: &[DVec2], p: DVec2) -> i32 {
    let mut w = 0;
    let n = ring.len();
    for k in 0..n {
        let (a, b) = (ring[k], ring[(k + 1) % n]);
        let side = (b - a).perp_dot(p - a);
        if a.y <= p.y {
            if b.y > p.y && side > 0.0 {
                w += 1;
            }
        } else if b.y <= p.y && side < 0.0 {
            w -= 1;
        }
    }
    w
}

/// A surface found in `boundaries`, with its semantic surface index.
struct Surface<'a> {
    rings: &'a Value,
    semantic: Option<u64>,
}

/// Collects the surfaces `levels` array levels below `node`, following the semantic
/// `values` alongside (missing or `null` values mean no semantics).
fn collect_surfaces<'a>(
    node: &'a Value,
    values: Option<&'a Value>,
    levels: u32,
    kind: &str,
    object: &str,
    out: &mut Vec<Surface<'a>>,
) -> Result<(), IoError> {
    if levels == 0 {
        out.push(Surface {
            rings: node,
            semantic: values.and_then(Value::as_u64),
        });
        return Ok(());
    }
    let list = node.as_array().ok_or_else(|| {
        malformed(
            object,
            format!("expected an array at nesting level {levels} above the surfaces of a {kind}, found {}", short(node)),
        )
    })?;
    let values = values.and_then(Value::as_array);
    for (k, child) in list.iter().enumerate() {
        let v = values.and_then(|v| v.get(k));
        collect_surfaces(child, v, levels - 1, kind, object, out)?;
    }
    Ok(())
}

/// A JSON value described briefly, for error messages.
fn short(v: &Value) -> String {
    match v {
        Value::Array(_) => "an array".to_string(),
        Value::Object(_) => "an object".to_string(),
        other => {
            let mut s = other.to_string();
            if s.len() > 40 {
                let mut cut = 40;
                while !s.is_char_boundary(cut) {
                    cut -= 1;
                }
                s.truncate(cut);
                s.push('…');
            }
            s
        }
    }
}

/// The rings of one surface as `(vertex id, position)` lists, indices checked.
fn surface_rings(
    surface: &Value,
    points: &Points<'_>,
    kind: &str,
    object: &str,
) -> Result<Vec<Vec<(u64, DVec3)>>, IoError> {
    let rings = surface.as_array().ok_or_else(|| {
        malformed(
            object,
            format!(
                "expected a surface (an array of rings) in a {kind}, found {} (nesting too shallow)",
                short(surface)
            ),
        )
    })?;
    let count = points.count();
    rings
        .iter()
        .map(|ring| {
            let ring = ring.as_array().ok_or_else(|| {
                malformed(
                    object,
                    format!(
                        "expected a ring (an array of vertex indices) in a {kind}, found {} (nesting too shallow)",
                        short(ring)
                    ),
                )
            })?;
            ring.iter()
                .map(|i| {
                    let index = match i {
                        Value::Array(_) => {
                            return Err(malformed(
                                object,
                                format!("expected a vertex index in a {kind}, found an array (nesting too deep)"),
                            ))
                        }
                        Value::Number(n) => n.as_u64().ok_or_else(|| {
                            malformed(
                                object,
                                format!("vertex index {n} is not a non-negative integer"),
                            )
                        })?,
                        other => {
                            return Err(malformed(
                                object,
                                format!("expected a vertex index, found {}", short(other)),
                            ))
                        }
                    };
                    if index >= count as u64 {
                        return Err(IoError::VertexIndexOutOfRange {
                            object: object.to_string(),
                            index,
                            count,
                        });
                    }
                    Ok((index, points.get(index as usize)))
                })
                .collect()
        })
        .collect()
}

/// The placement of a `GeometryInstance`: template index, matrix, reference point (output
/// origin-relative, CityJSON axes).
fn instance_placement(
    g: &Map<String, Value>,
    vertices: &[DVec3],
    object: &str,
) -> Result<(usize, DMat4, DVec3), IoError> {
    let template = g.get("template").and_then(Value::as_u64).ok_or_else(|| {
        invalid(format!(
            "GeometryInstance of {object} has no template index"
        ))
    })? as usize;
    let reference =
        match g
            .get("boundaries")
            .and_then(Value::as_array)
            .map(Vec::as_slice)
        {
            Some([Value::Number(n)]) => n.as_u64().ok_or_else(|| {
                malformed(
                    object,
                    format!("reference point index {n} is not a non-negative integer"),
                )
            })?,
            _ => return Err(malformed(
                object,
                "a GeometryInstance's boundaries must be one vertex index (the reference point)",
            )),
        };
    if reference >= vertices.len() as u64 {
        return Err(IoError::VertexIndexOutOfRange {
            object: object.to_string(),
            index: reference,
            count: vertices.len(),
        });
    }
    let matrix = match g.get("transformationMatrix") {
        None => DMat4::IDENTITY,
        Some(m) => {
            let values: Option<Vec<f64>> = m
                .as_array()
                .map(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
                .unwrap_or(None);
            match values.as_deref() {
                Some(v) if v.len() == 16 && v.iter().all(|x| x.is_finite()) => {
                    let mut cols = [0.0; 16];
                    cols.copy_from_slice(v);
                    // Row-major in the file.
                    DMat4::from_cols_array(&cols).transpose()
                }
                _ => {
                    return Err(invalid(format!(
                        "transformationMatrix of {object} is not 16 finite numbers"
                    )))
                }
            }
        }
    };
    Ok((template, matrix, vertices[reference as usize]))
}

pub(super) fn read(bytes: &[u8]) -> Result<(Vec<LoadedNode>, CityJsonStats), IoError> {
    let doc: Document = serde_json::from_slice(bytes).map_err(|e| match e.classify() {
        // Valid JSON of the wrong shape: the root is not an object.
        serde_json::error::Category::Data => IoError::NotCityJson { found: None },
        _ => IoError::NotJson {
            message: e.to_string(),
        },
    })?;
    let found = doc.kind.as_ref().and_then(Value::as_str);
    if found != Some("CityJSON") {
        return Err(IoError::NotCityJson {
            found: found.map(str::to_string),
        });
    }
    let objects = match doc.city_objects {
        Some(Objects::Ordered(o)) => o,
        Some(Objects::NotAnObject) => return Err(invalid("CityObjects is not an object")),
        None => return Err(invalid("the document has no CityObjects")),
    };
    let mut vertices = match &doc.vertices {
        Some(v) => parse_vertices(v, "vertices")?,
        None => return Err(invalid("the document has no vertices")),
    };
    let transform = match &doc.transform {
        None | Some(Value::Null) => None,
        Some(t) => Some(parse_transform(t)?),
    };
    // Vertices relative to the origin, in CityJSON axes; the offset of the translate from
    // the origin is applied before adding, so nothing large is ever rounded.
    let origin = match transform {
        Some((scale, translate)) => {
            let origin = translate.floor();
            let offset = translate - origin;
            for p in &mut vertices {
                *p = *p * scale + offset;
            }
            origin
        }
        None => {
            let min = vertices
                .iter()
                .copied()
                .reduce(DVec3::min)
                .unwrap_or(DVec3::ZERO)
                .floor();
            let min = if min.is_finite() { min } else { DVec3::ZERO };
            for p in &mut vertices {
                *p -= min;
            }
            min
        }
    };
    let templates = match &doc.templates {
        None | Some(Value::Null) => None,
        Some(t) => Some(parse_templates(t)?),
    };

    let mut stats = CityJsonStats {
        objects: objects.len(),
        ..CityJsonStats::default()
    };
    let mut out = Vec::new();
    for (id, object) in &objects {
        let object = object
            .as_object()
            .ok_or_else(|| invalid(format!("city object {id:?} is not an object")))?;
        let kind = object
            .get("type")
            .and_then(Value::as_str)
            .ok_or_else(|| invalid(format!("city object {id:?} has no type")))?;
        let name = format!("{kind}/{id}");
        let geometries = match object.get("geometry") {
            None | Some(Value::Null) => continue,
            Some(Value::Array(g)) => g,
            Some(_) => return Err(invalid(format!("the geometry of {name} is not an array"))),
        };

        let mut chosen: Option<Chosen<'_>> = None;
        for g in geometries {
            let g = g
                .as_object()
                .ok_or_else(|| invalid(format!("a geometry of {name} is not an object")))?;
            let gkind = g
                .get("type")
                .and_then(Value::as_str)
                .ok_or_else(|| invalid(format!("a geometry of {name} has no type")))?;
            let candidate = match gkind {
                "MultiSurface" | "CompositeSurface" | "Solid" | "MultiSolid" | "CompositeSolid" => {
                    Chosen {
                        geometry: g,
                        lod: lod_rank(g),
                        instance: None,
                    }
                }
                "GeometryInstance" => {
                    let Some(templates) = &templates else {
                        stats.skipped_instances += 1;
                        continue;
                    };
                    let (t, matrix, reference) = instance_placement(g, &vertices, &name)?;
                    let tg = templates
                        .geometries
                        .get(t)
                        .and_then(Value::as_object)
                        .ok_or_else(|| {
                            invalid(format!(
                                "{name} instances template {t}, which does not exist ({} templates)",
                                templates.geometries.len()
                            ))
                        })?;
                    let tkind = tg.get("type").and_then(Value::as_str).unwrap_or("");
                    if surface_levels(tkind).is_none() {
                        match tkind {
                            "MultiPoint" | "MultiLineString" => continue,
                            _ => {
                                return Err(invalid(format!(
                                    "template {t} has geometry type {tkind:?}, expected a surface or solid type"
                                )))
                            }
                        }
                    }
                    Chosen {
                        geometry: tg,
                        lod: lod_rank(tg),
                        instance: Some((
                            format!("template {t} (instanced by {name})"),
                            matrix,
                            reference,
                        )),
                    }
                }
                "MultiPoint" | "MultiLineString" => continue,
                other => {
                    return Err(invalid(format!(
                        "{name} has a geometry of unknown type {other:?}"
                    )))
                }
            };
            if chosen.as_ref().is_none_or(|c| candidate.lod > c.lod) {
                chosen = Some(candidate);
            }
        }
        let Some(chosen) = chosen else {
            continue;
        };

        let g = chosen.geometry;
        let gkind = g.get("type").and_then(Value::as_str).unwrap_or("");
        let levels = surface_levels(gkind).unwrap_or(1);
        let (label, points, flip) = match &chosen.instance {
            None => (name.clone(), Points::Main(&vertices), false),
            Some((label, matrix, reference)) => {
                let det = DMat3::from_mat4(*matrix).determinant();
                let tv = templates.as_ref().map_or(&[][..], |t| &t.vertices[..]);
                (
                    label.clone(),
                    Points::Instance {
                        vertices: tv,
                        matrix: *matrix,
                        reference: *reference,
                    },
                    det < 0.0,
                )
            }
        };
        let boundaries = g
            .get("boundaries")
            .ok_or_else(|| malformed(&label, format!("the {gkind} has no boundaries")))?;
        let semantics = g.get("semantics").and_then(Value::as_object);
        let semantic_types: Vec<Option<&str>> = semantics
            .and_then(|s| s.get("surfaces"))
            .and_then(Value::as_array)
            .map(|list| {
                list.iter()
                    .map(|s| s.get("type").and_then(Value::as_str))
                    .collect()
            })
            .unwrap_or_default();
        let values = semantics.and_then(|s| s.get("values"));
        let mut surfaces = Vec::new();
        collect_surfaces(boundaries, values, levels, gkind, &label, &mut surfaces)?;

        let mut builder = Builder::new();
        for s in surfaces {
            let rings = surface_rings(s.rings, &points, gkind, &label)?;
            let material = s
                .semantic
                .and_then(|i| semantic_types.get(usize::try_from(i).ok()?).copied())
                .flatten()
                .unwrap_or(kind);
            let surface = builder.material(material);
            builder.polygon(rings, surface, flip, &mut stats);
        }
        if builder.indices.is_empty() {
            continue;
        }
        let mut extras = Map::new();
        if let Some(Value::Object(attributes)) = object.get("attributes") {
            for (k, v) in attributes {
                if k != "cityjson" {
                    extras.insert(k.clone(), v.clone());
                }
            }
        }
        extras.insert(
            "cityjson".to_string(),
            serde_json::json!({
                "type": kind,
                "id": id,
                "lod": lod_label(g),
                "origin": origin.to_array(),
            }),
        );
        let mut mesh = builder.into_mesh();
        // Materials no triangle kept are dropped, renumbering the rest.
        compact_materials(&mut mesh);
        out.push(LoadedNode {
            name,
            mesh,
            extras: Some(Value::Object(extras)),
            attributes: VertexAttributes::new(),
        });
    }
    stats.nodes = out.len();
    Ok((out, stats))
}

/// Removes materials no triangle uses (their surfaces were all skipped).
fn compact_materials(mesh: &mut Mesh) {
    let mut used = vec![false; mesh.materials.len()];
    for s in &mesh.surfaces {
        if let Some(u) = used.get_mut(s.0 as usize) {
            *u = true;
        }
    }
    if used.iter().all(|&u| u) {
        return;
    }
    let mut new_index = vec![0u32; used.len()];
    let mut kept = Vec::new();
    for (i, name) in mesh.materials.drain(..).enumerate() {
        if used[i] {
            new_index[i] = kept.len() as u32;
            kept.push(name);
        }
    }
    mesh.materials = kept;
    for s in &mut mesh.surfaces {
        *s = SurfaceId::exterior(new_index[s.0 as usize]);
    }
}
