//! A small offline renderer for fractured `.glb` output: a CPU z-buffer rasterizer that
//! writes a PNG, so pictures of real fragments can be made by code in this repository.
//!
//! ```text
//! cargo run --release -p shardfall-cli --example render -- fragments.glb --out shot.png \
//!     [--width 1200 --height 800] [--explode 0.15] [--azimuth 35 --elevation 25]
//! ```
//!
//! Every node of the file gets its own stable colour (a hash of the node index); fracture
//! caps (the `interior` material, [`SurfaceId::INTERIOR`]) are drawn in a darker stone tone
//! of that colour so the cuts read clearly. `--explode` pushes each node away from the
//! scene centre by `explode × (node centre − scene centre)` so the cracks open up. The
//! camera frames the scene bounds automatically; lighting is flat Lambert (one key light,
//! a fill, hemispherical ambient and a little rim) over a gradient background with a soft
//! ground shadow. The image is rendered supersampled and box-filtered down.
//!
//! The output depends only on the input and the options: threads own disjoint bands of
//! rows and every band walks the triangles in the same order.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Parser;
use glam::{DVec3, Vec3};
use shardfall::mesh::io;
use shardfall::mesh::SurfaceId;

/// Render a `.glb` of fragments (or any mesh file shardfall reads) to a PNG.
#[derive(Parser, Debug)]
#[command(name = "render")]
struct Args {
    /// Input mesh file (.glb, .gltf, .obj, .ply, .stl).
    input: PathBuf,
    /// Output PNG.
    #[arg(long, default_value = "render.png")]
    out: PathBuf,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1200)]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 800)]
    height: u32,
    /// Move each node away from the scene centre by this fraction of its offset from it.
    #[arg(long, default_value_t = 0.0)]
    explode: f64,
    /// Camera azimuth around the up axis, degrees (0 = looking from +Z).
    #[arg(long, default_value_t = 35.0, allow_hyphen_values = true)]
    azimuth: f64,
    /// Camera elevation above the horizon, degrees.
    #[arg(long, default_value_t = 25.0, allow_hyphen_values = true)]
    elevation: f64,
    /// Vertical field of view, degrees (the framing zooms to fit; this sets perspective).
    #[arg(long, default_value_t = 30.0)]
    fov: f64,
    /// Supersampling factor per axis.
    #[arg(long, default_value_t = 2)]
    ssaa: u32,
    /// Treat +Z as up instead of glTF's +Y.
    #[arg(long)]
    z_up: bool,
    /// No ground shadow.
    #[arg(long)]
    no_shadow: bool,
    /// No dark outline where fragments meet.
    #[arg(long)]
    no_outline: bool,
}

/// Fraction of the image left empty around the framed scene, per side.
const MARGIN: f64 = 0.07;
/// Sentinel triangle index for an empty sample.
const EMPTY: u32 = u32::MAX;

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if args.width == 0 || args.height == 0 || args.width > 16384 || args.height > 16384 {
        bail!("--width and --height must be between 1 and 16384");
    }
    if !(1..=8).contains(&args.ssaa) {
        bail!("--ssaa must be between 1 and 8");
    }
    if !(1.0..=120.0).contains(&args.fov) {
        bail!("--fov must be between 1 and 120 degrees");
    }

    let t0 = Instant::now();
    let nodes =
        io::load(&args.input).with_context(|| format!("cannot load {}", args.input.display()))?;
    let load_s = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let scene = Scene::build(&nodes, &args);
    let camera = Camera::frame(&scene, &args);
    let (ws, hs) = (args.width * args.ssaa, args.height * args.ssaa);
    let tris = scene.project(&camera, args.ssaa as f32);
    let shades = scene.shade(&camera);
    let (depth, ids) = rasterize(&tris, ws as usize, hs as usize);
    let ground = if args.no_shadow {
        None
    } else {
        Some(GroundShadow::build(&scene, &camera))
    };
    let rgb = resolve(
        &args,
        &scene,
        &camera,
        &shades,
        &ids,
        &depth,
        ground.as_ref(),
    );
    let render_s = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    write_png(&args.out, args.width, args.height, &rgb)?;
    let write_s = t2.elapsed().as_secs_f64();

    let caps = scene.surfaces.iter().filter(|s| s.is_interior()).count();
    let covered = ids.iter().filter(|&&i| i != EMPTY).count();
    println!(
        "rendered {}: {} nodes, {} triangles ({} caps) at {}x{} ({}x supersampled, {:.0}% covered)",
        args.input.display(),
        nodes.len(),
        scene.surfaces.len(),
        caps,
        args.width,
        args.height,
        args.ssaa,
        100.0 * covered as f64 / ids.len() as f64,
    );
    println!(
        "time: load {:.0} ms, render {:.0} ms, png {:.0} ms, total {:.0} ms -> {}",
        load_s * 1e3,
        render_s * 1e3,
        write_s * 1e3,
        t0.elapsed().as_secs_f64() * 1e3,
        args.out.display()
    );
    Ok(())
}

/// All triangles of the file, flattened, exploded, relative to the scene centre.
struct Scene {
    /// Vertex positions relative to the scene bounds centre (f64 so far-away scenes keep precision).
    positions: Vec<DVec3>,
    /// Triangles into `positions`.
    indices: Vec<[u32; 3]>,
    /// Surface of each triangle.
    surfaces: Vec<SurfaceId>,
    /// Node index of each triangle.
    node_of: Vec<u32>,
    /// Bounds of each node before explode, relative to the scene bounds centre.
    node_bounds: Vec<(DVec3, DVec3)>,
    /// Bounds of `positions` (after explode).
    lo: DVec3,
    hi: DVec3,
    /// The up axis.
    up: DVec3,
}

impl Scene {
    fn build(nodes: &[io::LoadedNode], args: &Args) -> Scene {
        let bounds: Vec<(DVec3, DVec3)> = nodes
            .iter()
            .map(|n| n.mesh.bounds().unwrap_or_default())
            .collect();
        let (slo, shi) = bounds.iter().fold(
            (DVec3::INFINITY, DVec3::NEG_INFINITY),
            |(a, b), &(lo, hi)| (a.min(lo), b.max(hi)),
        );
        let origin = (slo + shi) * 0.5;
        let mut s = Scene {
            positions: Vec::new(),
            indices: Vec::new(),
            surfaces: Vec::new(),
            node_of: Vec::new(),
            node_bounds: bounds
                .iter()
                .map(|&(lo, hi)| (lo - origin, hi - origin))
                .collect(),
            lo: DVec3::INFINITY,
            hi: DVec3::NEG_INFINITY,
            up: if args.z_up { DVec3::Z } else { DVec3::Y },
        };
        for (i, (node, &(lo, hi))) in nodes.iter().zip(&bounds).enumerate() {
            let centre = (lo + hi) * 0.5;
            let shift = (centre - origin) * args.explode - origin;
            let base = s.positions.len() as u32;
            for p in &node.mesh.positions {
                let q = *p + shift;
                s.lo = s.lo.min(q);
                s.hi = s.hi.max(q);
                s.positions.push(q);
            }
            s.indices.extend(
                node.mesh
                    .indices
                    .iter()
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
            s.surfaces.extend_from_slice(&node.mesh.surfaces);
            s.node_of
                .extend(std::iter::repeat_n(i as u32, node.mesh.indices.len()));
        }
        s
    }

    /// Screen-space triangles `[x, y, 1/z]` per corner, in supersampled pixels.
    fn project(&self, cam: &Camera, scale: f32) -> Vec<[[f32; 3]; 3]> {
        let verts: Vec<[f32; 3]> = self
            .positions
            .iter()
            .map(|&p| {
                let (x, y, w) = cam.to_screen(p);
                [x as f32 * scale, y as f32 * scale, w as f32]
            })
            .collect();
        self.indices
            .iter()
            .map(|t| {
                [
                    verts[t[0] as usize],
                    verts[t[1] as usize],
                    verts[t[2] as usize],
                ]
            })
            .collect()
    }

    /// Linear RGB of every triangle: flat Lambert with key, fill, ambient and rim.
    fn shade(&self, cam: &Camera) -> Vec<Vec3> {
        let key = cam.key_light;
        let fill = (cam.right * 0.8 + cam.back * 0.5 - self.up * 0.1).normalize();
        let palette = node_palette(&self.node_bounds);
        self.indices
            .iter()
            .zip(&self.surfaces)
            .zip(&self.node_of)
            .map(|((t, s), &node)| {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                let mut n = (b - a).cross(c - a).normalize_or_zero();
                let v = (cam.eye - (a + b + c) / 3.0).normalize_or_zero();
                if n.dot(v) < 0.0 {
                    n = -n; // two-sided: open input meshes still shade sensibly
                }
                let (exterior, cap) = palette[node as usize];
                let base = if s.is_interior() { cap } else { exterior };
                let diffuse = n.dot(key).max(0.0) as f32;
                let fill_d = n.dot(fill).max(0.0) as f32;
                let hemi = (0.5 + 0.5 * n.dot(self.up)) as f32;
                let ambient = 0.16 + 0.14 * hemi;
                let rim = (1.0 - n.dot(v).clamp(0.0, 1.0) as f32).powf(3.0) * 0.22;
                base * (ambient + 0.82 * diffuse + 0.16 * fill_d)
                    + Vec3::splat(rim) * Vec3::new(0.95, 0.97, 1.0)
            })
            .collect()
    }
}

/// A perspective camera with an off-centre image plane fitted to the scene.
struct Camera {
    eye: DVec3,
    right: DVec3,
    up: DVec3,
    forward: DVec3,
    /// Unit vector from the target towards the camera.
    back: DVec3,
    /// Focal length in output pixels and the image position of the optical axis.
    focal: f64,
    cx: f64,
    cy: f64,
    /// Unit vector towards the key light.
    key_light: DVec3,
}

impl Camera {
    fn frame(scene: &Scene, args: &Args) -> Camera {
        let (az, el) = (
            args.azimuth.to_radians(),
            args.elevation.clamp(-89.0, 89.0).to_radians(),
        );
        let world_up = scene.up;
        let back = if args.z_up {
            DVec3::new(az.sin() * el.cos(), -az.cos() * el.cos(), el.sin())
        } else {
            DVec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos())
        };
        let forward = -back;
        let right = forward.cross(world_up).normalize();
        let up = right.cross(forward);
        let centre = (scene.lo + scene.hi) * 0.5;
        let radius = ((scene.hi - scene.lo).length() * 0.5).max(1e-9);
        let half_fov = args.fov.to_radians() * 0.5;
        let distance = radius / half_fov.sin() * 1.05;
        let eye = centre + back * distance;
        let key_light = (-right * 0.55 + world_up * 1.0 + back * 0.45).normalize();
        let mut cam = Camera {
            eye,
            right,
            up,
            forward,
            back,
            focal: 1.0,
            cx: 0.0,
            cy: 0.0,
            key_light,
        };

        // Fit the projected extent of every vertex into the image, centred.
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &p in &scene.positions {
            let v = p - eye;
            let z = v.dot(forward);
            let (sx, sy) = (v.dot(right) / z, v.dot(up) / z);
            x0 = x0.min(sx);
            x1 = x1.max(sx);
            y0 = y0.min(sy);
            y1 = y1.max(sy);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
        }
        let (w, h) = (f64::from(args.width), f64::from(args.height));
        let usable = 1.0 - 2.0 * MARGIN;
        let fx = w * usable / (x1 - x0).max(1e-12);
        let fy = h * usable / (y1 - y0).max(1e-12);
        cam.focal = fx.min(fy);
        cam.cx = w * 0.5 - cam.focal * (x0 + x1) * 0.5;
        cam.cy = h * 0.5 + cam.focal * (y0 + y1) * 0.5;
        cam
    }

    /// Output-pixel coordinates and reciprocal depth of a scene point.
    fn to_screen(&self, p: DVec3) -> (f64, f64, f64) {
        let v = p - self.eye;
        let z = v.dot(self.forward).max(1e-9);
        let x = self.cx + self.focal * v.dot(self.right) / z;
        let y = self.cy - self.focal * v.dot(self.up) / z;
        (x, y, 1.0 / z)
    }

    /// Direction of the ray through output pixel position `(px, py)`.
    fn ray(&self, px: f64, py: f64) -> DVec3 {
        let sx = (px - self.cx) / self.focal;
        let sy = -(py - self.cy) / self.focal;
        self.forward + self.right * sx + self.up * sy
    }
}

/// A band of rows to rasterize: first row, its depth and triangle-index samples.
type Band<'a> = (usize, &'a mut [f32], &'a mut [u32]);

/// Rasterizes into a reciprocal-depth buffer and a triangle-index buffer, `w × h` samples,
/// rows split into bands across threads.
fn rasterize(tris: &[[[f32; 3]; 3]], w: usize, h: usize) -> (Vec<f32>, Vec<u32>) {
    let mut depth = vec![0.0f32; w * h];
    let mut ids = vec![EMPTY; w * h];
    let threads = std::thread::available_parallelism()
        .map_or(4, |n| n.get())
        .clamp(1, 64);
    let band = h.div_ceil(threads * 4).max(16);
    std::thread::scope(|scope| {
        let mut jobs: Vec<Band<'_>> = depth
            .chunks_mut(band * w)
            .zip(ids.chunks_mut(band * w))
            .enumerate()
            .map(|(i, (d, id))| (i * band, d, id))
            .collect();
        // Interleave bands over workers so busy and empty parts of the image spread out.
        let mut per_worker: Vec<Vec<Band<'_>>> = (0..threads).map(|_| Vec::new()).collect();
        for (k, job) in jobs.drain(..).enumerate() {
            per_worker[k % threads].push(job);
        }
        for work in per_worker {
            scope.spawn(move || {
                for (y0, d, id) in work {
                    let rows = d.len() / w;
                    raster_band(tris, w, y0, rows, d, id);
                }
            });
        }
    });
    (depth, ids)
}

/// Sub-sample precision of snapped vertex coordinates: 8 bits.
const SUBPIXEL: f32 = 256.0;

/// A triangle corner snapped to the sub-sample grid, with its reciprocal depth.
#[derive(Clone, Copy)]
struct Snapped {
    x: i64,
    y: i64,
    w: f32,
}

/// Rasterizes every triangle overlapping rows `y0 .. y0 + rows`.
///
/// Corners are snapped to fixed point and the edge functions are evaluated exactly in
/// integers with an inclusive test, so two triangles sharing an edge cover every sample
/// along it between them: no pinholes, however small the triangles.
fn raster_band(
    tris: &[[[f32; 3]; 3]],
    w: usize,
    y0: usize,
    rows: usize,
    depth: &mut [f32],
    ids: &mut [u32],
) {
    let (band_lo, band_hi) = (y0 as f32, (y0 + rows) as f32);
    let limit = 4.0 * (w.max(y0 + rows) as f32);
    let snap = |p: [f32; 3]| Snapped {
        x: (p[0] * SUBPIXEL).round() as i64,
        y: (p[1] * SUBPIXEL).round() as i64,
        w: p[2],
    };
    let step = SUBPIXEL as i64;
    let half = step / 2;
    for (t, tri) in tris.iter().enumerate() {
        let [fa, fb, fc] = *tri;
        let min_y = fa[1].min(fb[1]).min(fc[1]);
        let max_y = fa[1].max(fb[1]).max(fc[1]);
        if max_y < band_lo || min_y > band_hi {
            continue;
        }
        let min_x = fa[0].min(fb[0]).min(fc[0]);
        let max_x = fa[0].max(fb[0]).max(fc[0]);
        if max_x < 0.0 || min_x > w as f32 || fa[2] <= 0.0 || fb[2] <= 0.0 || fc[2] <= 0.0 {
            continue;
        }
        // Framing keeps the scene on screen; anything wildly off it is skipped, which also
        // keeps the integer products far from overflow.
        if !(min_x > -limit && max_x < limit && min_y > -limit && max_y < limit) {
            continue;
        }
        let (a, mut b, mut c) = (snap(fa), snap(fb), snap(fc));
        let mut area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        if area == 0 {
            continue;
        }
        if area < 0 {
            std::mem::swap(&mut b, &mut c);
            area = -area;
        }
        // Sample centres at +0.5; clamp the box to the band and the image.
        let xs = ((min_x - 0.5).ceil().max(0.0)) as usize;
        let xe = ((max_x - 0.5).floor().min(w as f32 - 1.0)) as i64;
        let ys = ((min_y - 0.5).ceil().max(band_lo)) as usize;
        let ye = ((max_y - 0.5).floor().min(band_hi - 1.0)) as i64;
        if xe < xs as i64 || ye < ys as i64 {
            continue;
        }
        // e(p, q) at sample (x, y): twice the signed area of (p, q, sample), positive inside.
        let edge = |p: Snapped, q: Snapped, x: i64, y: i64| {
            (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x)
        };
        let inv = 1.0 / area as f32;
        let (sx0, sy0) = (xs as i64 * step + half, ys as i64 * step + half);
        // Per-sample steps of each edge function along x and y.
        let dx = [
            -(c.y - b.y) * step,
            -(a.y - c.y) * step,
            -(b.y - a.y) * step,
        ];
        let dy = [(c.x - b.x) * step, (a.x - c.x) * step, (b.x - a.x) * step];
        let mut row_e = [
            edge(b, c, sx0, sy0),
            edge(c, a, sx0, sy0),
            edge(a, b, sx0, sy0),
        ];
        for y in ys..=ye as usize {
            let row = (y - y0) * w;
            let mut e = row_e;
            for x in xs..=xe as usize {
                if e[0] >= 0 && e[1] >= 0 && e[2] >= 0 {
                    let z = (e[0] as f32 * a.w + e[1] as f32 * b.w + e[2] as f32 * c.w) * inv;
                    let i = row + x;
                    if z > depth[i] {
                        depth[i] = z;
                        ids[i] = t as u32;
                    }
                }
                e[0] += dx[0];
                e[1] += dx[1];
                e[2] += dx[2];
            }
            row_e[0] += dy[0];
            row_e[1] += dy[1];
            row_e[2] += dy[2];
        }
    }
}

/// Soft shadows on a ground plane under the scene: coverage of the scene seen from the key
/// light (and, more faintly and wider, from straight above), blurred.
struct GroundShadow {
    height: f64,
    maps: Vec<ShadowMap>,
}

struct ShadowMap {
    a: DVec3,
    b: DVec3,
    u0: f64,
    v0: f64,
    cell: f64,
    n: usize,
    strength: f32,
    data: Vec<f32>,
}

impl GroundShadow {
    fn build(scene: &Scene, cam: &Camera) -> GroundShadow {
        let height = scene.lo.dot(scene.up).min(scene.hi.dot(scene.up));
        let height = scene
            .positions
            .iter()
            .map(|p| p.dot(scene.up))
            .fold(height, f64::min);
        let size = (scene.hi - scene.lo).length().max(1e-9);
        let maps = vec![
            ShadowMap::build(scene, cam.key_light, size * 0.018, 0.42),
            ShadowMap::build(scene, scene.up, size * 0.07, 0.30),
        ];
        GroundShadow { height, maps }
    }

    /// Darkening in `[0, 1)` at a ground point.
    fn at(&self, p: DVec3) -> f32 {
        let lit: f32 = self
            .maps
            .iter()
            .map(|m| 1.0 - m.strength * m.sample(p))
            .product();
        1.0 - lit
    }
}

impl ShadowMap {
    fn build(scene: &Scene, dir: DVec3, blur: f64, strength: f32) -> ShadowMap {
        const N: usize = 512;
        let dir = dir.normalize();
        let helper = if dir.x.abs() < 0.9 {
            DVec3::X
        } else {
            DVec3::Y
        };
        let a = helper.cross(dir).normalize();
        let b = dir.cross(a);
        let (mut u0, mut u1, mut v0, mut v1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in &scene.positions {
            let (u, v) = (p.dot(a), p.dot(b));
            u0 = u0.min(u);
            u1 = u1.max(u);
            v0 = v0.min(v);
            v1 = v1.max(v);
        }
        let pad = blur * 3.0;
        let (u0, v0) = (u0 - pad, v0 - pad);
        let extent = (u1 + pad - u0).max(v1 + pad - v0).max(1e-9);
        let cell = extent / N as f64;
        let mut map = ShadowMap {
            a,
            b,
            u0,
            v0,
            cell,
            n: N,
            strength,
            data: vec![0.0; N * N],
        };
        // Coverage, 2×2 samples per cell.
        let sub = 2usize;
        let ns = N * sub;
        let mut cov = vec![false; ns * ns];
        let to = |p: DVec3| -> [f32; 2] {
            [
                ((p.dot(a) - u0) / cell * sub as f64) as f32,
                ((p.dot(b) - v0) / cell * sub as f64) as f32,
            ]
        };
        let verts: Vec<[f32; 2]> = scene.positions.iter().map(|&p| to(p)).collect();
        for t in &scene.indices {
            let [p, q, r] = t.map(|i| verts[i as usize]);
            let area = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
            if area.abs() < 1e-9 {
                continue;
            }
            let s = area.signum();
            let xs = (p[0].min(q[0]).min(r[0]) - 0.5).ceil().max(0.0) as usize;
            let xe = (p[0].max(q[0]).max(r[0]) - 0.5)
                .floor()
                .min(ns as f32 - 1.0) as i64;
            let ys = (p[1].min(q[1]).min(r[1]) - 0.5).ceil().max(0.0) as usize;
            let ye = (p[1].max(q[1]).max(r[1]) - 0.5)
                .floor()
                .min(ns as f32 - 1.0) as i64;
            let e = |m: [f32; 2], n: [f32; 2], x: f32, y: f32| {
                s * ((n[0] - m[0]) * (y - m[1]) - (n[1] - m[1]) * (x - m[0]))
            };
            for y in ys as i64..=ye {
                for x in xs as i64..=xe {
                    let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
                    if e(p, q, fx, fy) >= 0.0 && e(q, r, fx, fy) >= 0.0 && e(r, p, fx, fy) >= 0.0 {
                        cov[y as usize * ns + x as usize] = true;
                    }
                }
            }
        }
        for y in 0..ns {
            for x in 0..ns {
                if cov[y * ns + x] {
                    map.data[(y / sub) * N + x / sub] += 1.0 / (sub * sub) as f32;
                }
            }
        }
        let radius = (blur / cell).round().max(1.0) as usize;
        for _ in 0..3 {
            box_blur(&mut map.data, N, radius);
        }
        map
    }

    /// Blurred coverage at the ground point `p`, bilinear.
    fn sample(&self, p: DVec3) -> f32 {
        let u = (p.dot(self.a) - self.u0) / self.cell - 0.5;
        let v = (p.dot(self.b) - self.v0) / self.cell - 0.5;
        if u < 0.0 || v < 0.0 || u >= (self.n - 1) as f64 || v >= (self.n - 1) as f64 {
            return 0.0;
        }
        let (x, y) = (u.floor() as usize, v.floor() as usize);
        let (fx, fy) = ((u - x as f64) as f32, (v - y as f64) as f32);
        let at = |x: usize, y: usize| self.data[y * self.n + x];
        let top = at(x, y) * (1.0 - fx) + at(x + 1, y) * fx;
        let bottom = at(x, y + 1) * (1.0 - fx) + at(x + 1, y + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// One separable box-blur pass of radius `r` over an `n × n` map (edges clamp to zero).
fn box_blur(data: &mut [f32], n: usize, r: usize) {
    let norm = 1.0 / (2 * r + 1) as f32;
    let mut tmp = vec![0.0f32; n * n];
    for pass in 0..2 {
        for line in 0..n {
            let get = |i: usize| {
                if pass == 0 {
                    data[line * n + i]
                } else {
                    data[i * n + line]
                }
            };
            let mut acc: f32 = (0..=r.min(n - 1)).map(get).sum();
            for i in 0..n {
                let out = if pass == 0 {
                    line * n + i
                } else {
                    i * n + line
                };
                tmp[out] = acc * norm;
                if i + r + 1 < n {
                    acc += get(i + r + 1);
                }
                if i >= r {
                    acc -= get(i - r);
                }
            }
        }
        data.copy_from_slice(&tmp);
    }
}

/// Shades samples, draws the background, outlines and downsamples to 8-bit sRGB.
fn resolve(
    args: &Args,
    scene: &Scene,
    cam: &Camera,
    shades: &[Vec3],
    ids: &[u32],
    depth: &[f32],
    ground: Option<&GroundShadow>,
) -> Vec<u8> {
    let (w, h, s) = (
        args.width as usize,
        args.height as usize,
        args.ssaa as usize,
    );
    let ws = w * s;
    let top = srgb_to_linear(Vec3::new(0.80, 0.84, 0.89));
    let bottom = srgb_to_linear(Vec3::new(0.965, 0.955, 0.94));
    let node = |i: u32| {
        if i == EMPTY {
            u32::MAX
        } else {
            scene.node_of[i as usize]
        }
    };
    let mut out = vec![0u8; w * h * 3];
    let threads = std::thread::available_parallelism()
        .map_or(4, |n| n.get())
        .clamp(1, 64);
    let rows_per = h.div_ceil(threads).max(1);
    std::thread::scope(|scope| {
        for (chunk, rows) in out.chunks_mut(rows_per * w * 3).enumerate() {
            let node = &node;
            scope.spawn(move || {
                for (ry, row) in rows.chunks_mut(w * 3).enumerate() {
                    let y = chunk * rows_per + ry;
                    for x in 0..w {
                        // Background: vertical gradient, darkened by the ground shadow.
                        let t = ((y as f32 + 0.5) / h as f32).powf(1.2);
                        let mut bg = top.lerp(bottom, t);
                        if let Some(g) = ground {
                            let dir = cam.ray(x as f64 + 0.5, y as f64 + 0.5);
                            let denom = dir.dot(scene.up);
                            if denom < -1e-9 {
                                let tt = (g.height - cam.eye.dot(scene.up)) / denom;
                                if tt > 0.0 {
                                    bg *= 1.0 - g.at(cam.eye + dir * tt);
                                }
                            }
                        }
                        let mut acc = Vec3::ZERO;
                        for sy in 0..s {
                            for sx in 0..s {
                                let (xx, yy) = (x * s + sx, y * s + sy);
                                let i = yy * ws + xx;
                                let id = ids[i];
                                if id == EMPTY {
                                    acc += bg;
                                    continue;
                                }
                                let mut c = shades[id as usize];
                                if !args.no_outline {
                                    let me = node(id);
                                    let d = depth[i];
                                    // Darken where a neighbour belongs to another fragment
                                    // that lies behind this one or level with it (a closed
                                    // crack), or is background.
                                    let mut edge = false;
                                    for (dx, dy) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                                        let (nx, ny) = (xx as i64 + dx, yy as i64 + dy);
                                        if nx < 0
                                            || ny < 0
                                            || nx >= ws as i64
                                            || ny >= (h * s) as i64
                                        {
                                            continue;
                                        }
                                        let j = ny as usize * ws + nx as usize;
                                        if node(ids[j]) != me && depth[j] <= d * 1.0005 {
                                            edge = true;
                                        }
                                    }
                                    if edge {
                                        c *= 0.55;
                                    }
                                }
                                acc += c;
                            }
                        }
                        let c = linear_to_srgb(acc / (s * s) as f32);
                        row[x * 3..x * 3 + 3].copy_from_slice(&c);
                    }
                }
            });
        }
    });
    out
}

/// Exterior and cap colour of every node (linear RGB), in OKLCH at even lightness.
///
/// Hues are assigned greedily in node order: of 24 evenly spaced candidates (rotated by a
/// hash of the node index), each node takes the one farthest from the hues of its
/// neighbours already coloured, where neighbours are nodes whose bounds touch. Lightness
/// and chroma get a small hashed jitter. The cap colour is a darker, nearly grey stone tone
/// of the same hue. Everything depends only on the node order and bounds.
fn node_palette(bounds: &[(DVec3, DVec3)]) -> Vec<(Vec3, Vec3)> {
    const CANDIDATES: usize = 24;
    let size = bounds
        .iter()
        .fold(0.0f64, |m, (lo, hi)| m.max((*hi - *lo).max_element()));
    let slack = DVec3::splat(size * 1e-3);
    let touch = |a: &(DVec3, DVec3), b: &(DVec3, DVec3)| {
        (a.0 - slack).cmple(b.1).all() && (b.0 - slack).cmple(a.1).all()
    };
    let mut turns: Vec<f64> = Vec::with_capacity(bounds.len());
    let mut out = Vec::with_capacity(bounds.len());
    for (i, b) in bounds.iter().enumerate() {
        let h = splitmix(i as u64 ^ 0x5eed_f4a1);
        let unit = |shift: u32| ((h >> shift) & 0xffff) as f64 / 65535.0;
        let near: Vec<f64> = (0..i)
            .filter(|&j| touch(b, &bounds[j]))
            .map(|j| turns[j])
            .collect();
        let offset = unit(0);
        let mut best = (f64::NEG_INFINITY, 0.0);
        for k in 0..CANDIDATES {
            let turn = (offset + k as f64 / CANDIDATES as f64).fract();
            let gap = near
                .iter()
                .map(|&t| {
                    let d = (turn - t).abs();
                    d.min(1.0 - d)
                })
                .fold(1.0f64, f64::min);
            if gap > best.0 + 1e-12 {
                best = (gap, turn);
            }
        }
        turns.push(best.1);
        let hue = best.1 * std::f64::consts::TAU;
        let exterior = oklch(0.74 + 0.08 * unit(16), 0.085 + 0.045 * unit(32), hue);
        let cap = oklch(0.48 + 0.03 * unit(16), 0.022, hue);
        out.push((exterior, cap));
    }
    out
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// OKLCH to linear sRGB, clamped.
fn oklch(l: f64, c: f64, h: f64) -> Vec3 {
    let (a, b) = (c * h.cos(), c * h.sin());
    let l_ = l + 0.396_337_777_4 * a + 0.215_803_757_3 * b;
    let m_ = l - 0.105_561_345_8 * a - 0.063_854_172_8 * b;
    let s_ = l - 0.089_484_177_5 * a - 1.291_485_548_0 * b;
    let (l3, m3, s3) = (l_ * l_ * l_, m_ * m_ * m_, s_ * s_ * s_);
    let r = 4.076_741_662_1 * l3 - 3.307_711_591_3 * m3 + 0.230_969_929_2 * s3;
    let g = -1.268_438_004_6 * l3 + 2.609_757_401_1 * m3 - 0.341_319_396_5 * s3;
    let bl = -0.004_196_086_3 * l3 - 0.703_418_614_7 * m3 + 1.707_614_701_0 * s3;
    Vec3::new(r as f32, g as f32, bl as f32).clamp(Vec3::ZERO, Vec3::ONE)
}

fn srgb_to_linear(c: Vec3) -> Vec3 {
    let f = |v: f32| {
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    Vec3::new(f(c.x), f(c.y), f(c.z))
}

fn linear_to_srgb(c: Vec3) -> [u8; 3] {
    let f = |v: f32| {
        let v = v.clamp(0.0, 1.0);
        let s = if v <= 0.003_130_8 {
            v * 12.92
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0 + 0.5) as u8
    };
    [f(c.x), f(c.y), f(c.z)]
}

fn write_png(path: &std::path::Path, w: u32, h: u32, rgb: &[u8]) -> anyhow::Result<()> {
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Balanced);
    let mut writer = encoder
        .write_header()
        .context("cannot write the PNG header")?;
    writer
        .write_image_data(rgb)
        .context("cannot write the PNG data")?;
    writer.finish().context("cannot finish the PNG")?;
    Ok(())
}
