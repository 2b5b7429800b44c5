//! STL reader, binary and ASCII. Three fresh vertices per triangle (STL has no sharing;
//! [`Topology`](crate::mesh::Topology) welds by position). Facet normals are ignored:
//! they are often zero or stale, and the winding is what the rest of the crate trusts.

use glam::DVec3;

use super::text::{lines, number};
use super::IoError;
use crate::mesh::Mesh;

const FORMAT: &str = "stl";

pub(super) fn read(bytes: &[u8]) -> Result<Mesh, IoError> {
    let binary_size_matches =
        binary_triangle_count(bytes).is_some_and(|n| 84 + 50 * n as u64 == bytes.len() as u64);
    // Many binary files also start with "solid" in their 80-byte header, so "solid" only
    // means ASCII if the text actually parses.
    if bytes.trim_ascii_start().starts_with(b"solid") {
        match read_ascii(bytes) {
            Ok(mesh) => return Ok(mesh),
            Err(e) if !binary_size_matches => return Err(e),
            Err(_) => {}
        }
    }
    read_binary(bytes)
}

fn binary_triangle_count(bytes: &[u8]) -> Option<u32> {
    let b = bytes.get(80..84)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

fn read_binary(bytes: &[u8]) -> Result<Mesh, IoError> {
    let n = binary_triangle_count(bytes).ok_or_else(|| {
        IoError::parse(
            FORMAT,
            None,
            format!(
                "binary STL needs an 84-byte header, file has {} bytes",
                bytes.len()
            ),
        )
    })?;
    let expected = 84 + 50 * u64::from(n);
    if expected != bytes.len() as u64 {
        return Err(IoError::parse(
            FORMAT,
            None,
            format!(
                "binary STL header declares {n} triangles, i.e. {expected} bytes, but the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    let n = n as usize;
    let mut positions = Vec::with_capacity(n * 3);
    for record in bytes[84..].chunks_exact(50) {
        for corner in 0..3 {
            let at = 12 + corner * 12;
            let f = |k: usize| {
                let b = &record[at + 4 * k..at + 4 * k + 4];
                f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            };
            positions.push(DVec3::new(f(0), f(1), f(2)));
        }
    }
    Ok(soup(positions))
}

fn soup(positions: Vec<DVec3>) -> Mesh {
    let indices = (0..positions.len() as u32 / 3)
        .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
        .collect();
    Mesh::new(positions, indices)
}

fn read_ascii(bytes: &[u8]) -> Result<Mesh, IoError> {
    let err = |line: usize, message: String| IoError::parse(FORMAT, Some(line), message);
    let mut positions: Vec<DVec3> = Vec::new();
    // Corners seen since the current `facet`, or None outside a facet.
    let mut facet: Option<usize> = None;
    let mut in_solid = false;
    let mut last_line = 0;
    for (line_no, line) in lines(bytes) {
        last_line = line_no;
        let mut tokens = line.split_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        match (keyword, in_solid, facet) {
            ("solid", false, _) => in_solid = true,
            ("endsolid", true, None) => in_solid = false,
            ("facet", true, None) => facet = Some(0),
            ("outer" | "endloop", true, Some(_)) => {}
            ("vertex", true, Some(k)) => {
                if k == 3 {
                    return Err(err(line_no, "a facet has more than 3 vertices".into()));
                }
                let x = number(FORMAT, line_no, tokens.next(), "vertex x")?;
                let y = number(FORMAT, line_no, tokens.next(), "vertex y")?;
                let z = number(FORMAT, line_no, tokens.next(), "vertex z")?;
                positions.push(DVec3::new(x, y, z));
                facet = Some(k + 1);
            }
            ("endfacet", true, Some(k)) => {
                if k != 3 {
                    return Err(err(
                        line_no,
                        format!("a facet needs exactly 3 vertices, found {k}"),
                    ));
                }
                facet = None;
            }
            (other, _, _) => {
                let expected = match (in_solid, facet) {
                    (false, _) => "solid",
                    (true, None) => "facet or endsolid",
                    (true, Some(3)) => "endloop or endfacet",
                    (true, Some(_)) => "outer loop, vertex or endloop",
                };
                return Err(err(
                    line_no,
                    format!("expected {expected}, found {other:?}"),
                ));
            }
        }
    }
    if in_solid || facet.is_some() {
        return Err(err(
            last_line,
            "file ends inside a solid (missing endsolid; truncated?)".into(),
        ));
    }
    Ok(soup(positions))
}
