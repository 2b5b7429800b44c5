//! Stanford PLY reader: `ascii`, `binary_little_endian` and `binary_big_endian`.
//!
//! Reads the `vertex` element (`x`, `y`, `z` of any numeric type; optional `nx ny nz`;
//! UVs as `u v`, `s t` or `texture_u texture_v`) and the `face` element (`vertex_indices`
//! or `vertex_index` list, polygons fan-triangulated). Every other element and property
//! is read and discarded, so it must still be well-formed.

use glam::{DVec3, Vec2, Vec3};

use super::{fan, IoError};
use crate::mesh::Mesh;

const FORMAT: &str = "ply";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

impl Element {
    fn find(&self, names: &[&str]) -> Option<usize> {
        names
            .iter()
            .find_map(|n| self.properties.iter().position(|p| p.name == *n))
    }

    /// The fewest bytes one binary record can take (lists assumed empty).
    fn min_record_size(&self) -> usize {
        self.properties
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(s) => s.size(),
                Kind::List { count, .. } => count.size(),
            })
            .sum()
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    /// Byte offset where the body starts.
    body: usize,
    /// Number of header lines, so ASCII body errors carry file line numbers.
    lines: usize,
}

fn header_error(line: usize, message: impl Into<String>) -> IoError {
    IoError::parse(FORMAT, Some(line), message)
}

fn parse_header(bytes: &[u8]) -> Result<Header, IoError> {
    if !bytes.starts_with(b"ply") {
        return Err(header_error(1, "expected the magic line \"ply\""));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut offset = 0;
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        // The body offset counts raw bytes (CR included), not the decoded text.
        offset += raw.len() + 1;
        let line_no = i + 1;
        let line = String::from_utf8_lossy(raw);
        let mut tokens = line.split_whitespace();
        let keyword = tokens.next().unwrap_or("");
        match keyword {
            "ply" if line_no == 1 => {}
            "" | "comment" | "obj_info" => {}
            "format" => {
                encoding = Some(match tokens.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    other => {
                        return Err(header_error(
                            line_no,
                            format!("expected ascii, binary_little_endian or binary_big_endian, found {other:?}"),
                        ))
                    }
                });
            }
            "element" => {
                let name = tokens
                    .next()
                    .ok_or_else(|| header_error(line_no, "element without a name"))?;
                let count = tokens
                    .next()
                    .and_then(|c| c.parse::<usize>().ok())
                    .ok_or_else(|| {
                        header_error(
                            line_no,
                            format!("element {name:?} needs a non-negative count"),
                        )
                    })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            "property" => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| header_error(line_no, "property before any element"))?;
                let first = tokens.next().unwrap_or("");
                let kind = if first == "list" {
                    let count = tokens.next().and_then(Scalar::parse);
                    let item = tokens.next().and_then(Scalar::parse);
                    match (count, item) {
                        (Some(count), Some(item))
                            if !matches!(count, Scalar::F32 | Scalar::F64) =>
                        {
                            Kind::List { count, item }
                        }
                        _ => {
                            return Err(header_error(
                                line_no,
                                "expected \"property list <int type> <type> <name>\"",
                            ))
                        }
                    }
                } else {
                    Kind::Scalar(Scalar::parse(first).ok_or_else(|| {
                        header_error(line_no, format!("unknown property type {first:?}"))
                    })?)
                };
                let name = tokens
                    .next()
                    .ok_or_else(|| header_error(line_no, "property without a name"))?;
                element.properties.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            "end_header" => {
                let encoding = encoding
                    .ok_or_else(|| header_error(line_no, "no format line before end_header"))?;
                return Ok(Header {
                    encoding,
                    elements,
                    body: offset.min(bytes.len()),
                    lines: line_no,
                });
            }
            other => {
                return Err(header_error(
                    line_no,
                    format!("unexpected header keyword {other:?}"),
                ))
            }
        }
    }
    Err(IoError::parse(FORMAT, None, "file ends before end_header"))
}

/// Reads body values one at a time, in either encoding.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    encoding: Encoding,
    /// Current 1-based line for ASCII error messages.
    line: usize,
}

impl Body<'_> {
    fn eof(&self, what: &str) -> IoError {
        match self.encoding {
            Encoding::Ascii => IoError::parse(
                FORMAT,
                Some(self.line),
                format!("file ends while reading {what} (truncated?)"),
            ),
            _ => IoError::parse(
                FORMAT,
                None,
                format!(
                    "file ends at byte {} while reading {what} (truncated?)",
                    self.bytes.len()
                ),
            ),
        }
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }

    fn ascii_token(&mut self, what: &str) -> Result<&str, IoError> {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'\n' {
                self.line += 1;
            } else if !b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while self
            .bytes
            .get(self.pos)
            .is_some_and(|b| !b.is_ascii_whitespace())
        {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.eof(what));
        }
        std::str::from_utf8(&self.bytes[start..self.pos]).map_err(|_| {
            IoError::parse(
                FORMAT,
                Some(self.line),
                format!("expected {what}, found non-text bytes"),
            )
        })
    }

    fn value(&mut self, ty: Scalar, what: &str) -> Result<f64, IoError> {
        if self.encoding == Encoding::Ascii {
            let line = self.line;
            let token = self.ascii_token(what)?;
            let v: f64 = token.parse().map_err(|_| {
                IoError::parse(
                    FORMAT,
                    Some(line),
                    format!("expected {what} (a number), found {token:?}"),
                )
            })?;
            let integral = !matches!(ty, Scalar::F32 | Scalar::F64);
            if integral && v.fract() != 0.0 {
                return Err(IoError::parse(
                    FORMAT,
                    Some(line),
                    format!("expected {what} (an integer), found {token:?}"),
                ));
            }
            return Ok(v);
        }
        let n = ty.size();
        let raw = self
            .bytes
            .get(self.pos..self.pos + n)
            .ok_or_else(|| self.eof(what))?;
        self.pos += n;
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(raw);
        if self.encoding == Encoding::Big {
            b[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => f64::from(b[0] as i8),
            Scalar::U8 => f64::from(b[0]),
            Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }

    /// Reads a list's length, checking it is a count the rest of the file can hold.
    fn list_len(&mut self, count: Scalar, item: Scalar, what: &str) -> Result<usize, IoError> {
        let n = self.value(count, what)?;
        if n < 0.0 {
            return Err(self.bad(format!("{what} has negative length {n}")));
        }
        let n = n as usize;
        let min_bytes = if self.encoding == Encoding::Ascii {
            1
        } else {
            item.size()
        };
        if n.saturating_mul(min_bytes) > self.remaining() {
            return Err(self.eof(what));
        }
        Ok(n)
    }

    fn bad(&self, message: String) -> IoError {
        let line = (self.encoding == Encoding::Ascii).then_some(self.line);
        IoError::parse(FORMAT, line, message)
    }

    /// Reads and discards one property.
    fn skip(&mut self, property: &Property) -> Result<(), IoError> {
        match property.kind {
            Kind::Scalar(s) => {
                self.value(s, &property.name)?;
            }
            Kind::List { count, item } => {
                let n = self.list_len(count, item, &property.name)?;
                for _ in 0..n {
                    self.value(item, &property.name)?;
                }
            }
        }
        Ok(())
    }
}

/// Which output slot (0-2 position, 3-5 normal, 6-7 UV) each vertex property fills, and
/// whether normals and UVs are present.
fn vertex_slots(element: &Element) -> Result<(Vec<Option<usize>>, bool, bool), IoError> {
    let group = |names: &[&str]| -> Option<Vec<usize>> {
        names.iter().map(|n| element.find(&[n])).collect()
    };
    let xyz = group(&["x", "y", "z"]).ok_or_else(|| {
        IoError::parse(FORMAT, None, "vertex element needs x, y and z properties")
    })?;
    let normals = group(&["nx", "ny", "nz"]);
    let uvs = [["u", "v"], ["s", "t"], ["texture_u", "texture_v"]]
        .iter()
        .find_map(|pair| group(pair));
    let mut slots = vec![None; element.properties.len()];
    let groups = [(Some(&xyz), 0), (normals.as_ref(), 3), (uvs.as_ref(), 6)];
    for (found, base) in groups {
        for (k, &p) in found.into_iter().flatten().enumerate() {
            if matches!(element.properties[p].kind, Kind::List { .. }) {
                let name = &element.properties[p].name;
                return Err(IoError::parse(
                    FORMAT,
                    None,
                    format!("vertex property {name:?} must not be a list"),
                ));
            }
            slots[p] = Some(base + k);
        }
    }
    Ok((slots, normals.is_some(), uvs.is_some()))
}

pub(super) fn read(bytes: &[u8]) -> Result<Mesh, IoError> {
    let header = parse_header(bytes)?;
    let mut body = Body {
        bytes,
        pos: header.body,
        encoding: header.encoding,
        line: header.lines + 1,
    };
    let mut mesh = Mesh::default();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut uvs: Vec<Vec2> = Vec::new();
    let (mut has_normals, mut has_uvs) = (false, false);
    let mut polygon: Vec<u32> = Vec::new();

    for element in &header.elements {
        if element.properties.is_empty() {
            // Records without properties take no bytes; there is nothing to read.
            continue;
        }
        // A lying count must not drive a huge allocation or a long loop: no record is
        // shorter than this (ASCII: one character and a separator per value).
        let min_size = match header.encoding {
            Encoding::Ascii => 2 * element.properties.len(),
            _ => element.min_record_size().max(1),
        };
        if element.count.saturating_mul(min_size) > body.remaining().saturating_add(1) {
            return Err(body.eof(&format!(
                "{} {} elements declared in the header",
                element.count, element.name
            )));
        }
        match element.name.as_str() {
            "vertex" => {
                let (slots, n, u) = vertex_slots(element)?;
                (has_normals, has_uvs) = (n, u);
                mesh.positions.reserve(element.count);
                let mut values = [0.0f64; 8];
                for _ in 0..element.count {
                    for (p, slot) in element.properties.iter().zip(&slots) {
                        match (slot, p.kind) {
                            (Some(s), Kind::Scalar(ty)) => values[*s] = body.value(ty, &p.name)?,
                            _ => body.skip(p)?,
                        }
                    }
                    mesh.positions
                        .push(DVec3::new(values[0], values[1], values[2]));
                    if has_normals {
                        normals.push(Vec3::new(
                            values[3] as f32,
                            values[4] as f32,
                            values[5] as f32,
                        ));
                    }
                    if has_uvs {
                        uvs.push(Vec2::new(values[6] as f32, values[7] as f32));
                    }
                }
            }
            "face" => {
                let list = element
                    .find(&["vertex_indices", "vertex_index"])
                    .ok_or_else(|| {
                        IoError::parse(
                            FORMAT,
                            None,
                            "face element needs a vertex_indices (or vertex_index) list",
                        )
                    })?;
                let Kind::List { count, item } = element.properties[list].kind else {
                    return Err(IoError::parse(
                        FORMAT,
                        None,
                        "face vertex_indices must be a list",
                    ));
                };
                mesh.indices.reserve(element.count);
                for f in 0..element.count {
                    for (k, p) in element.properties.iter().enumerate() {
                        if k != list {
                            body.skip(p)?;
                            continue;
                        }
                        let n = body.list_len(count, item, "face vertex count")?;
                        if n < 3 {
                            return Err(body.bad(format!(
                                "face {f} has {n} vertices; a face needs at least 3"
                            )));
                        }
                        polygon.clear();
                        for _ in 0..n {
                            let i = body.value(item, "face vertex index")?;
                            if !(0.0..=f64::from(u32::MAX - 1)).contains(&i) {
                                return Err(body.bad(format!(
                                    "face {f} has vertex index {i}, outside 0..2^32-1"
                                )));
                            }
                            polygon.push(i as u32);
                        }
                        fan(&polygon, &mut mesh.indices);
                    }
                }
            }
            _ => {
                for _ in 0..element.count {
                    for p in &element.properties {
                        body.skip(p)?;
                    }
                }
            }
        }
    }
    mesh.surfaces = vec![crate::mesh::SurfaceId::exterior(0); mesh.indices.len()];
    if has_normals {
        mesh.normals = Some(normals);
    }
    if has_uvs {
        mesh.uvs = Some(uvs);
    }
    Ok(mesh)
}
