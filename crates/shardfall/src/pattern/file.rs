//! The pattern file: JSON, format version 1.
//!
//! ```json
//! {"format": "shardfall-pattern", "version": 1, "material": "wood", "seed": 7,
//!  "grain": [0.0, 0.0, 1.0],
//!  "cells": [
//!   {"site": [x, y, z],
//!    "planes": [{"point": [x, y, z], "normal": [x, y, z], "neighbor": 4}, ...]},
//!   ...
//!  ]}
//! ```
//!
//! - `format`: always `"shardfall-pattern"`; `version`: `1`. Other versions are refused
//!   with [`PatternError::Version`].
//! - `material`: `"concrete"` or `"wood"`; `seed`: the generator seed (informational),
//!   an integer in `0..2^64`.
//! - `grain`: wood only, always `[0.0, 0.0, 1.0]`; absent for concrete.
//! - `cells[i].site`: the Voronoi site of cell `i` in the pattern frame (the blast is the
//!   unit ball).
//! - `cells[i].planes[k]`: a bounding plane, `normal` unit length and pointing out of
//!   the cell. `neighbor` is the cell across it, or `-1` for a split plane. A plane with
//!   `neighbor = j` is the perpendicular bisector of sites `i` and `j` (wood: of their
//!   `x, y`), stored bit-identically in `j` with the normal negated; the cutter
//!   recomputes it exactly from the two sites, so the stored point and normal are for
//!   other readers. Outer cells are unbounded: they have no plane on their open sides.
//!
//! Numbers are written with the shortest digits that read back to the same `f64`, so
//! `Pattern::from_json(&p.to_json()) == p` bit for bit, and the same pattern always
//! gives the same bytes. Unknown members are ignored. Reading validates the pattern
//! ([`Pattern::validate`]).
//!
//! A [`PatternLibrary`](super::PatternLibrary) file is
//! `{"format": "shardfall-pattern-library", "version": 1, "patterns": [...]}` with one
//! pattern object, as above, per entry.

use std::path::Path;

use glam::DVec3;

use super::json::{self, Json};
use super::{Cell, Material, Pattern, PatternError, PatternPlane};

/// The `format` string of a pattern file.
pub const PATTERN_FORMAT: &str = "shardfall-pattern";
/// The file format version this build writes and reads.
pub const PATTERN_VERSION: u64 = 1;

impl Pattern {
    /// The pattern as a JSON document (format version 1, described in
    /// [`pattern::file`](crate::pattern::file)); deterministic, one cell per line.
    #[must_use]
    pub fn to_json(&self) -> String {
        let mut out = String::new();
        write_pattern(&mut out, self);
        out.push('\n');
        out
    }

    /// Reads a pattern from JSON and validates it.
    ///
    /// # Errors
    /// [`PatternError::Json`] for text that is not JSON; [`PatternError::Format`] for a
    /// wrong format string, missing member, wrong type or array length (naming the cell
    /// and plane); [`PatternError::Version`]; [`PatternError::NonFinite`] for `null` or
    /// overflowing coordinates; [`PatternError::NeighborOutOfRange`]; then any error of
    /// [`Pattern::validate`].
    pub fn from_json(text: &str) -> Result<Pattern, PatternError> {
        let doc = json::parse(text).map_err(|message| PatternError::Json { message })?;
        let pattern = pattern_from_json(&doc)?;
        pattern.validate()?;
        Ok(pattern)
    }

    /// Reads and validates a pattern file.
    ///
    /// # Errors
    /// [`PatternError::Io`] when the file cannot be read, else as [`Pattern::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Pattern, PatternError> {
        Pattern::from_json(&read_file(path.as_ref())?)
    }

    /// Writes [`Pattern::to_json`] to a file.
    ///
    /// # Errors
    /// [`PatternError::Io`] when the file cannot be written.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), PatternError> {
        write_file(path.as_ref(), &self.to_json())
    }
}

/// The file's text, or `Io`.
pub(super) fn read_file(path: &Path) -> Result<String, PatternError> {
    std::fs::read_to_string(path).map_err(|e| PatternError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Writes `text`, or `Io`.
pub(super) fn write_file(path: &Path, text: &str) -> Result<(), PatternError> {
    std::fs::write(path, text).map_err(|e| PatternError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// One number, shortest round-trip digits (serde_json writes NaN and infinities as
/// `null`, which reads back as [`PatternError::NonFinite`]).
fn write_num(out: &mut String, x: f64) {
    match serde_json::to_string(&x) {
        Ok(s) => out.push_str(&s),
        Err(_) => out.push_str("null"),
    }
}

fn write_vec(out: &mut String, v: DVec3) {
    out.push('[');
    write_num(out, v.x);
    out.push_str(", ");
    write_num(out, v.y);
    out.push_str(", ");
    write_num(out, v.z);
    out.push(']');
}

/// Writes one pattern object (no trailing newline).
pub(super) fn write_pattern(out: &mut String, p: &Pattern) {
    out.push_str(&format!(
        "{{\"format\": \"{PATTERN_FORMAT}\", \"version\": {PATTERN_VERSION}, \"material\": \"{}\", \"seed\": {}",
        p.material.name(),
        p.seed
    ));
    if let Some(g) = p.grain {
        out.push_str(", \"grain\": ");
        write_vec(out, g);
    }
    out.push_str(", \"cells\": [");
    for (i, cell) in p.cells.iter().enumerate() {
        out.push_str(if i == 0 { "\n" } else { ",\n" });
        out.push_str("{\"site\": ");
        write_vec(out, cell.site);
        out.push_str(", \"planes\": [");
        for (k, plane) in cell.planes.iter().enumerate() {
            if k > 0 {
                out.push_str(", ");
            }
            out.push_str("{\"point\": ");
            write_vec(out, plane.point);
            out.push_str(", \"normal\": ");
            write_vec(out, plane.normal);
            out.push_str(&format!(", \"neighbor\": {}}}", plane.neighbor));
        }
        out.push_str("]}");
    }
    out.push_str("\n]}");
}

fn format_err(message: String) -> PatternError {
    PatternError::Format { message }
}

/// The member `key` of `obj`, or a `Format` error saying what is missing.
pub(super) fn member<'a>(obj: &'a Json, key: &str, at: &str) -> Result<&'a Json, PatternError> {
    obj.get(key)
        .ok_or_else(|| format_err(format!("{at}: missing \"{key}\"")))
}

/// Checks `format` and `version` of a pattern or library object.
pub(super) fn check_header(doc: &Json, format: &str) -> Result<(), PatternError> {
    if !matches!(doc, Json::Obj(_)) {
        return Err(format_err(format!(
            "the document is {}, expected an object",
            doc.kind()
        )));
    }
    match member(doc, "format", "document")? {
        Json::Str(s) if s == format => {}
        Json::Str(s) => return Err(format_err(format!("format is {s:?}, expected {format:?}"))),
        other => {
            return Err(format_err(format!(
                "format is {}, expected a string",
                other.kind()
            )))
        }
    }
    let version = member(doc, "version", "document")?;
    match integer::<u64>(version) {
        Some(PATTERN_VERSION) => Ok(()),
        Some(found) => Err(PatternError::Version { found }),
        None => Err(format_err("version must be a non-negative integer".into())),
    }
}

/// An integer member, exactly as written (`1.0` or `1e0` are refused).
fn integer<T: std::str::FromStr>(v: &Json) -> Option<T> {
    match v {
        Json::Num(text) => text.parse().ok(),
        _ => None,
    }
}

/// Where a vector lives, for error messages.
fn place(cell: usize, plane: Option<usize>) -> String {
    match plane {
        Some(k) => format!("cell {cell} plane {k}"),
        None => format!("cell {cell}"),
    }
}

/// A three-number array.
fn vec3(v: &Json, what: &str, cell: usize, plane: Option<usize>) -> Result<DVec3, PatternError> {
    let items = match v {
        Json::Arr(items) if items.len() == 3 => items,
        Json::Arr(items) => {
            return Err(format_err(format!(
                "{}: {what} has {} numbers, expected 3",
                place(cell, plane),
                items.len()
            )))
        }
        other => {
            return Err(format_err(format!(
                "{}: {what} is {}, expected an array of 3 numbers",
                place(cell, plane),
                other.kind()
            )))
        }
    };
    let mut xyz = [0.0; 3];
    for (x, item) in xyz.iter_mut().zip(items) {
        *x = match item {
            // JSON has no NaN or infinity; writers (serde_json among them) put null there.
            Json::Null => return Err(PatternError::NonFinite { cell, plane }),
            Json::Num(text) => match text.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                _ => return Err(PatternError::NonFinite { cell, plane }),
            },
            other => {
                return Err(format_err(format!(
                    "{}: {what} holds {}, expected numbers",
                    place(cell, plane),
                    other.kind()
                )))
            }
        };
    }
    Ok(DVec3::from_array(xyz))
}

/// A pattern object (header included), not yet validated.
pub(super) fn pattern_from_json(doc: &Json) -> Result<Pattern, PatternError> {
    check_header(doc, PATTERN_FORMAT)?;
    let material: Material = match member(doc, "material", "document")? {
        Json::Str(s) => s.parse()?,
        other => {
            return Err(format_err(format!(
                "material is {}, expected a string",
                other.kind()
            )))
        }
    };
    let seed = integer::<u64>(member(doc, "seed", "document")?)
        .ok_or_else(|| format_err("seed must be an integer in 0..2^64".into()))?;
    let grain = match doc.get("grain") {
        None | Some(Json::Null) => None,
        Some(g) => Some(vec3(g, "grain", 0, None).map_err(|e| match e {
            PatternError::NonFinite { .. } => PatternError::Grain {
                message: "grain is not finite".into(),
            },
            PatternError::Format { message } => PatternError::Grain {
                message: message.replace("cell 0: ", ""),
            },
            other => other,
        })?),
    };
    let Json::Arr(items) = member(doc, "cells", "document")? else {
        return Err(format_err("cells must be an array".into()));
    };
    let mut cells = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        if !matches!(item, Json::Obj(_)) {
            return Err(format_err(format!(
                "cell {i} is {}, expected an object",
                item.kind()
            )));
        }
        let at = format!("cell {i}");
        let site = vec3(member(item, "site", &at)?, "site", i, None)?;
        let Json::Arr(plane_items) = member(item, "planes", &at)? else {
            return Err(format_err(format!("cell {i}: planes must be an array")));
        };
        let mut planes = Vec::with_capacity(plane_items.len());
        for (k, pv) in plane_items.iter().enumerate() {
            let at = format!("cell {i} plane {k}");
            if !matches!(pv, Json::Obj(_)) {
                return Err(format_err(format!(
                    "{at} is {}, expected an object",
                    pv.kind()
                )));
            }
            let point = vec3(member(pv, "point", &at)?, "point", i, Some(k))?;
            let normal = vec3(member(pv, "normal", &at)?, "normal", i, Some(k))?;
            let nb = member(pv, "neighbor", &at)?;
            let neighbor = integer::<i64>(nb).ok_or_else(|| {
                format_err(format!(
                    "{at}: neighbor must be an integer (-1 for a split plane)"
                ))
            })?;
            let in_range = neighbor >= -1 && neighbor < items.len() as i64 && neighbor != i as i64;
            let Some(neighbor) = i32::try_from(neighbor).ok().filter(|_| in_range) else {
                return Err(PatternError::NeighborOutOfRange {
                    cell: i,
                    plane: k,
                    neighbor,
                });
            };
            planes.push(PatternPlane {
                point,
                normal,
                neighbor,
            });
        }
        cells.push(Cell { site, planes });
    }
    Ok(Pattern {
        material,
        seed,
        grain,
        cells,
    })
}
