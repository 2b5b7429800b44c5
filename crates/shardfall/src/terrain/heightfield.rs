//! Regular height grids: a 16-bit greyscale PNG (value × `value_scale` = height in metres)
//! with a JSON sidecar of the same name, deformed at grid resolution.
//!
//! The grid lies in the glTF frame of the shared DEM tiles: column `c`, row `r` is the
//! point `(c · dx, height, r · dz)` (x east, y up, z south, origin at the north-west
//! corner), with `[dx, dz]` = the sidecar's `cell_size_m` (or `cell_size_m_approx`).
//! The crater state (displacement above the undisturbed ground) of touched nodes is kept
//! in the sidecar under `"shardfall": {"displacement": {"index": [...], "value_m": [...]}}`,
//! so the output of one run can be the input of the next. Every other sidecar key is
//! passed through unchanged.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::{DVec3, Vec2};
use serde_json::{json, Value};

use super::{CraterError, CraterProfile, MAX_RADIUS};
use crate::mesh::Mesh;

/// Largest grid accepted, in nodes (a 16k × 16k grid).
const MAX_NODES: usize = 1 << 28;

/// A regular height grid with its crater state.
#[derive(Clone, Debug, PartialEq)]
pub struct Heightfield {
    /// Nodes per row (west to east).
    pub cols: usize,
    /// Rows (north to south).
    pub rows: usize,
    /// Node spacing `[dx, dz]` in metres.
    pub cell_size: [f64; 2],
    /// Metres per PNG unit.
    pub value_scale: f64,
    /// Heights in metres, row-major.
    pub heights: Vec<f64>,
    /// Per node: height above the undisturbed ground (see [`GroundTile::displacement`](super::GroundTile::displacement)).
    pub displacement: Vec<f64>,
    /// The sidecar as read (written back with the `shardfall` key replaced).
    pub sidecar: Value,
}

/// What one crater did to a heightfield.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HeightfieldOutcome {
    /// Nodes within the radius.
    pub nodes_in_radius: usize,
    /// Nodes that moved.
    pub nodes_moved: usize,
}

fn hf_err(path: &Path, problem: impl Into<String>) -> CraterError {
    CraterError::Heightfield {
        path: path.display().to_string(),
        problem: problem.into(),
    }
}

/// The sidecar of `png`: the same path with the extension `.json`.
#[must_use]
pub fn sidecar_path(png: &Path) -> PathBuf {
    png.with_extension("json")
}

impl Heightfield {
    /// Reads `png` and its sidecar (`.json` beside it).
    ///
    /// # Errors
    /// [`CraterError::Heightfield`] when either file is missing or malformed.
    pub fn load(png: &Path) -> Result<Heightfield, CraterError> {
        let bytes = std::fs::read(png).map_err(|e| hf_err(png, format!("cannot read: {e}")))?;
        let side = sidecar_path(png);
        let text = std::fs::read_to_string(&side)
            .map_err(|e| hf_err(&side, format!("cannot read the JSON sidecar: {e}")))?;
        Heightfield::from_bytes(&bytes, &text, png)
    }

    /// Decodes PNG bytes and sidecar text; `name` appears in errors.
    ///
    /// # Errors
    /// [`CraterError::Heightfield`] naming the problem: not a PNG, not 16-bit greyscale,
    /// sidecar not JSON, missing or inconsistent `rows`/`cols`, bad scale or cell size,
    /// a displacement state that does not fit the grid.
    pub fn from_bytes(png: &[u8], sidecar: &str, name: &Path) -> Result<Heightfield, CraterError> {
        let side: Value = serde_json::from_str(sidecar)
            .map_err(|e| hf_err(name, format!("sidecar is not JSON: {e}")))?;
        let mut decoder = png::Decoder::new(Cursor::new(png));
        decoder.set_transformations(png::Transformations::IDENTITY);
        let mut reader = decoder
            .read_info()
            .map_err(|e| hf_err(name, format!("malformed PNG: {e}")))?;
        let (width, height, color, depth) = {
            let info = reader.info();
            (
                info.width as usize,
                info.height as usize,
                info.color_type,
                info.bit_depth,
            )
        };
        if color != png::ColorType::Grayscale || depth != png::BitDepth::Sixteen {
            return Err(hf_err(
                name,
                format!("expected a 16-bit greyscale PNG, found {color:?} at {depth:?} bits"),
            ));
        }
        if width < 2 || height < 2 || width.saturating_mul(height) > MAX_NODES {
            return Err(hf_err(
                name,
                format!("grid {width}×{height} is too small or too large"),
            ));
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| hf_err(name, "PNG too large"))?;
        let mut buf = vec![0u8; size];
        reader
            .next_frame(&mut buf)
            .map_err(|e| hf_err(name, format!("malformed PNG: {e}")))?;
        let get = |k: &str| side.get(k).and_then(Value::as_f64);
        let (rows, cols) = (get("rows"), get("cols"));
        if rows != Some(height as f64) || cols != Some(width as f64) {
            return Err(hf_err(
                name,
                format!("sidecar says rows {rows:?}, cols {cols:?}; the PNG is {height} rows × {width} cols"),
            ));
        }
        let value_scale = get("value_scale").unwrap_or(1.0);
        if !(value_scale.is_finite() && value_scale > 0.0) {
            return Err(hf_err(
                name,
                format!("value_scale {value_scale} must be positive"),
            ));
        }
        let cell = side
            .get("cell_size_m")
            .or_else(|| side.get("cell_size_m_approx"))
            .and_then(Value::as_array)
            .and_then(|a| Some([a.first()?.as_f64()?, a.get(1)?.as_f64()?]))
            .ok_or_else(|| {
                hf_err(
                    name,
                    "sidecar needs cell_size_m (or cell_size_m_approx) as [dx, dz] in metres",
                )
            })?;
        if !cell.iter().all(|c| c.is_finite() && *c > 0.0) {
            return Err(hf_err(name, format!("cell size {cell:?} must be positive")));
        }
        // Row stride: the PNG rows are `width` big-endian u16 values.
        let stride = size / height;
        if stride < width * 2 {
            return Err(hf_err(name, "PNG rows are shorter than the image width"));
        }
        let mut heights = Vec::with_capacity(width * height);
        for r in 0..height {
            let row = &buf[r * stride..r * stride + width * 2];
            heights.extend(
                row.chunks_exact(2)
                    .map(|b| f64::from(u16::from_be_bytes([b[0], b[1]])) * value_scale),
            );
        }
        let mut displacement = vec![0.0; width * height];
        if let Some(state) = side.get("shardfall").and_then(|s| s.get("displacement")) {
            let list = |k: &str| state.get(k).and_then(Value::as_array);
            let (Some(index), Some(value)) = (list("index"), list("value_m")) else {
                return Err(hf_err(
                    name,
                    "shardfall.displacement needs index and value_m arrays",
                ));
            };
            if index.len() != value.len() {
                return Err(hf_err(
                    name,
                    "shardfall.displacement index and value_m differ in length",
                ));
            }
            for (i, v) in index.iter().zip(value) {
                let (Some(i), Some(v)) = (i.as_u64(), v.as_f64()) else {
                    return Err(hf_err(name, "shardfall.displacement holds a non-number"));
                };
                let slot = displacement.get_mut(i as usize).ok_or_else(|| {
                    hf_err(name, format!("displacement index {i} is outside the grid"))
                })?;
                *slot = v;
            }
        }
        Ok(Heightfield {
            cols: width,
            rows: height,
            cell_size: cell,
            value_scale,
            heights,
            displacement,
            sidecar: side,
        })
    }

    /// The world position of node (`col`, `row`).
    #[must_use]
    pub fn position(&self, col: usize, row: usize) -> DVec3 {
        DVec3::new(
            col as f64 * self.cell_size[0],
            self.heights[row * self.cols + col],
            row as f64 * self.cell_size[1],
        )
    }

    /// Digs a crater at the horizontal position of `centre` (x, z; y is ignored), moving
    /// the grid nodes by the same rules as [`Ground::crater`](super::Ground::crater).
    ///
    /// # Errors
    /// [`CraterError::NonFiniteCentre`], [`CraterError::InvalidRadius`],
    /// [`CraterError::InvalidOption`].
    pub fn crater(
        &mut self,
        centre: DVec3,
        radius: f64,
        profile: &CraterProfile,
    ) -> Result<HeightfieldOutcome, CraterError> {
        if !centre.is_finite() {
            return Err(CraterError::NonFiniteCentre(centre.to_array()));
        }
        if !(radius.is_finite() && radius > 0.0 && radius <= MAX_RADIUS) {
            return Err(CraterError::InvalidRadius(radius));
        }
        profile.validate()?;
        let outer = profile.lip_radius(radius);
        let clamp = profile.lip_clamp(radius);
        let [dx, dz] = self.cell_size;
        let span = |c: f64, step: f64, n: usize| {
            let lo = ((c - outer) / step).floor().max(0.0);
            let hi = ((c + outer) / step).ceil().min(n as f64 - 1.0);
            (lo as usize, hi)
        };
        let (c0, c1) = span(centre.x, dx, self.cols);
        let (r0, r1) = span(centre.z, dz, self.rows);
        let mut out = HeightfieldOutcome {
            nodes_in_radius: 0,
            nodes_moved: 0,
        };
        if c1 < c0 as f64 || r1 < r0 as f64 {
            return Ok(out);
        }
        for row in r0..=r1 as usize {
            for col in c0..=c1 as usize {
                let d = ((col as f64 * dx - centre.x).powi(2)
                    + (row as f64 * dz - centre.z).powi(2))
                .sqrt();
                let i = row * self.cols + col;
                let delta = if d <= radius {
                    out.nodes_in_radius += 1;
                    -profile.bowl(radius, d)
                } else if d < outer {
                    profile
                        .lip(radius, d)
                        .min(clamp - self.displacement[i])
                        .max(0.0)
                } else {
                    0.0
                };
                if delta != 0.0 {
                    self.heights[i] += delta;
                    self.displacement[i] += delta;
                    out.nodes_moved += 1;
                }
            }
        }
        Ok(out)
    }

    /// The heights as a 16-bit greyscale PNG (rounded to the value scale, clamped to
    /// `0..=65535`) and the sidecar JSON with the crater state.
    ///
    /// # Errors
    /// [`CraterError::Heightfield`] if the PNG encoder fails.
    pub fn encode(&self) -> Result<(Vec<u8>, Value), CraterError> {
        let mut data = Vec::with_capacity(self.heights.len() * 2);
        for h in &self.heights {
            let v = (h / self.value_scale).round().clamp(0.0, 65535.0) as u16;
            data.extend_from_slice(&v.to_be_bytes());
        }
        let mut png_bytes = Vec::new();
        let fail = |e: png::EncodingError| {
            hf_err(Path::new("<output>"), format!("PNG encoding failed: {e}"))
        };
        {
            let mut enc = png::Encoder::new(&mut png_bytes, self.cols as u32, self.rows as u32);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Sixteen);
            let mut w = enc.write_header().map_err(fail)?;
            w.write_image_data(&data).map_err(fail)?;
            w.finish().map_err(fail)?;
        }
        let (index, value): (Vec<usize>, Vec<f64>) = self
            .displacement
            .iter()
            .enumerate()
            .filter(|(_, d)| **d != 0.0)
            .map(|(i, d)| (i, *d))
            .unzip();
        let mut side = self.sidecar.clone();
        if let Some(obj) = side.as_object_mut() {
            obj.insert(
                "shardfall".into(),
                json!({ "up": "+y", "displacement": { "index": index, "value_m": value } }),
            );
        }
        Ok((png_bytes, side))
    }

    /// Writes [`encode`](Self::encode) to `png` and its sidecar beside it.
    ///
    /// # Errors
    /// [`CraterError::Heightfield`] when a file cannot be written.
    pub fn save(&self, png: &Path) -> Result<(), CraterError> {
        let (bytes, side) = self.encode()?;
        std::fs::write(png, bytes).map_err(|e| hf_err(png, format!("cannot write: {e}")))?;
        let path = sidecar_path(png);
        let mut text = serde_json::to_string_pretty(&side)
            .map_err(|e| hf_err(&path, format!("cannot encode: {e}")))?;
        text.push('\n');
        std::fs::write(&path, text).map_err(|e| hf_err(&path, format!("cannot write: {e}")))
    }

    /// The grid as a mesh (two triangles per cell, facing +Y, UVs spanning the grid).
    #[must_use]
    pub fn to_mesh(&self) -> Mesh {
        let (w, h) = (self.cols, self.rows);
        let positions = (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .map(|(c, r)| self.position(c, r))
            .collect();
        let mut indices = Vec::with_capacity((w - 1) * (h - 1) * 2);
        let at = |c: usize, r: usize| (r * w + c) as u32;
        for r in 0..h - 1 {
            for c in 0..w - 1 {
                indices.push([at(c, r), at(c, r + 1), at(c + 1, r)]);
                indices.push([at(c, r + 1), at(c + 1, r + 1), at(c + 1, r)]);
            }
        }
        let mut mesh = Mesh::new(positions, indices);
        mesh.uvs = Some(
            (0..h)
                .flat_map(|r| (0..w).map(move |c| (c, r)))
                .map(|(c, r)| Vec2::new(c as f32 / (w - 1) as f32, r as f32 / (h - 1) as f32))
                .collect(),
        );
        mesh
    }
}
