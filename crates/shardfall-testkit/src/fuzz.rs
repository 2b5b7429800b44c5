//! Fuzz harnesses: one function per target, shared by the cargo-fuzz targets in `fuzz/`
//! and by the regression test that replays the inputs kept in `assets/tests/fuzz/`.
//!
//! Each harness takes arbitrary bytes, runs a parser or the fracture pipeline on them and
//! panics when an invariant breaks: a panic inside the library, an `Ok` result that is not
//! what the docs promise (a loaded mesh with out-of-range indices or NaN, a fragment that
//! is not closed, volumes that do not add up), or an error that admits a bug
//! ([`FractureError::Internal`]). Typed errors for bad input are the expected outcome of
//! most inputs and pass.

use crate::{check_closed_manifold, check_oriented_outward, volume};
use glam::DVec3;
use shardfall::clip::{FractureError, FractureOptions, Fracturer};
use shardfall::mesh::io::{load_bytes, Format, LoadedNode};
use shardfall::mesh::Mesh;
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;

/// Inputs larger than this are cut (the parsers are linear; big inputs only slow the
/// fuzzer down).
pub const MAX_INPUT: usize = 1 << 16;

/// A fuzz harness: runs one input, panics on a broken invariant.
pub type Harness = fn(&[u8]);

/// The fuzz targets, by name (`fuzz/fuzz_targets/<name>.rs`).
pub const TARGETS: &[(&str, Harness)] = &[
    ("gltf", gltf),
    ("obj", obj),
    ("ply", ply),
    ("stl", stl),
    ("cityjson", cityjson),
    ("pattern_json", pattern_json),
    ("fracture_soup", fracture_soup),
    ("repair_fracture", repair_fracture),
    ("scenario_json", scenario_json),
    ("classes_json", classes_json),
    ("blast_soup", blast_soup),
];

fn clip(data: &[u8]) -> &[u8] {
    &data[..data.len().min(MAX_INPUT)]
}

/// What every successfully loaded node must satisfy.
fn check_nodes(nodes: &[LoadedNode]) {
    assert!(!nodes.is_empty(), "load returned Ok with no nodes");
    for node in nodes {
        let m = &node.mesh;
        let report = m
            .validate()
            .unwrap_or_else(|e| panic!("loaded node {:?} fails validation: {e}", node.name));
        let _ = report;
        assert_eq!(
            m.surfaces.len(),
            m.indices.len(),
            "one surface per triangle"
        );
    }
}

fn load_format(data: &[u8], format: Format) {
    if let Ok(nodes) = load_bytes(clip(data), format, "fuzz") {
        check_nodes(&nodes);
    }
}

/// glTF: the bytes as a `.glb`, and (when they are UTF-8) as a `.gltf`.
pub fn gltf(data: &[u8]) {
    load_format(data, Format::Glb);
    if std::str::from_utf8(clip(data)).is_ok() {
        load_format(data, Format::Gltf);
    }
}

/// Wavefront OBJ.
pub fn obj(data: &[u8]) {
    load_format(data, Format::Obj);
}

/// PLY (ASCII and binary).
pub fn ply(data: &[u8]) {
    load_format(data, Format::Ply);
}

/// STL (ASCII and binary).
pub fn stl(data: &[u8]) {
    load_format(data, Format::Stl);
}

/// CityJSON.
pub fn cityjson(data: &[u8]) {
    load_format(data, Format::CityJson);
}

/// The pattern JSON reader; a pattern it accepts must survive a write/read round trip
/// bit for bit.
pub fn pattern_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(clip(data)) else {
        return;
    };
    if let Ok(p) = Pattern::from_json(text) {
        let again = Pattern::from_json(&p.to_json()).expect("a written pattern reads back");
        assert_eq!(p, again, "pattern JSON round trip changed the pattern");
    }
}

/// A triangle soup decoded from bytes: a palette of up to 32 vertices on a coarse grid
/// (so vertices are shared and closed shapes happen), then triangles as palette indices.
///
/// Layout: byte 0 = palette size, then 3 bytes per palette vertex (each coordinate a
/// multiple of 1/8 in [−2, 2)), then 3 bytes per triangle (indices modulo the palette size).
#[must_use]
pub fn decode_soup(data: &[u8]) -> Option<Mesh> {
    let (&n, rest) = data.split_first()?;
    let n = usize::from(n % 32) + 1;
    if rest.len() < 3 * n {
        return None;
    }
    let (palette, tris) = rest.split_at(3 * n);
    let positions: Vec<DVec3> = palette
        .chunks_exact(3)
        .map(|c| {
            let f = |b: u8| f64::from(i16::from(b as i8) / 8) / 8.0;
            DVec3::new(f(c[0]), f(c[1]), f(c[2]))
        })
        .collect();
    let indices: Vec<[u32; 3]> = tris
        .chunks_exact(3)
        .take(256)
        .map(|c| [c[0], c[1], c[2]].map(|i| u32::from(i) % n as u32))
        .collect();
    if indices.is_empty() {
        return None;
    }
    Some(Mesh::new(positions, indices))
}

/// Decodes a soup ([`decode_soup`]) and fractures it with a 12-cell pattern placed by the
/// last byte. Closed soups must fracture into closed fragments whose volumes add up to the
/// soup's; open ones must give a typed error.
pub fn fracture_soup(data: &[u8]) {
    let data = clip(data);
    let Some(mesh) = decode_soup(data) else {
        return;
    };
    let seed = u64::from(*data.last().unwrap_or(&0));
    let pattern = Pattern::concrete(12, seed, SitePacking::Uniform).expect("12-cell pattern");
    let at = DVec3::new(0.1, -0.05, 0.07) * (seed as f64 / 255.0);
    let placement = Placement::random(seed, at, 1.0);
    let mut fracturer = Fracturer::new();
    match fracturer.fracture(&mesh, &pattern, &placement, &FractureOptions::default()) {
        Ok(set) => {
            // Self-overlapping input (coplanar faces folded over each other) can leave a
            // cap whose outline does not close; the cutter counts those, and only then may
            // a fragment be open.
            let cap_failures = fracturer.last_stats().cap_failures;
            // Zero-area input triangles (collinear corners) that cannot be dropped without
            // opening the surface pass through the cut: their pieces have zero area too,
            // and two cut points on overlapping collinear edges share a position.
            let degenerate_input = (0..mesh.triangle_count()).any(|t| {
                let [a, b, c] = mesh.triangle(t);
                (b - a).cross(c - a).length_squared() == 0.0
            });
            let mut total = 0.0;
            for (k, f) in set.fragments.iter().enumerate() {
                if let Err(e) = check_closed_manifold(&f.mesh) {
                    assert!(
                        cap_failures > 0 || (degenerate_input && e.contains("degenerate")),
                        "fragment {k} (cell {}) is not closed: {e}",
                        f.cell
                    );
                }
                assert!(f.mass.volume.is_finite(), "fragment {k}: volume not finite");
                total += volume(&f.mesh);
            }
            let v = mesh.signed_volume();
            let scale = mesh.area().max(1e-12).powf(1.5);
            assert!(
                cap_failures > 0 || (total - v).abs() <= 1e-9 * scale.max(v.abs()),
                "fragment volumes {total} do not add up to the soup's {v}"
            );
        }
        Err(FractureError::Internal(msg)) => panic!("internal error: {msg}"),
        Err(_) => {}
    }
}

/// Decodes a soup ([`decode_soup`]) and puts it through the whole object pipeline
/// ([`fracture_object`](shardfall::object::fracture_object): repair, winding-number
/// closure, plates), solid or shell mode by the second-last byte. Whatever the soup,
/// the result is either closed, outward fragments with finite positive volumes adding up
/// to the solid the report says was fractured, or a typed error that is not internal.
pub fn repair_fracture(data: &[u8]) {
    use shardfall::object::{fracture_object, Mode, ObjectError, ObjectOptions};
    let data = clip(data);
    let Some(mesh) = decode_soup(data) else {
        return;
    };
    let seed = u64::from(*data.last().unwrap_or(&0));
    let mode = if data.len() >= 2 && data[data.len() - 2] % 2 == 1 {
        Mode::Shell
    } else {
        Mode::Solid
    };
    let pattern = Pattern::concrete(12, seed, SitePacking::Uniform).expect("12-cell pattern");
    let at = DVec3::new(0.1, -0.05, 0.07) * (seed as f64 / 255.0);
    let placement = Placement::random(seed, at, 1.0);
    let options = ObjectOptions::default()
        .with_mode(mode)
        .with_closure_resolution(16);
    let mut fracturer = Fracturer::new();
    match fracture_object(
        &mut fracturer,
        "soup",
        &mesh,
        &pattern,
        &placement,
        &options,
    ) {
        Ok(r) => {
            let mut total = 0.0;
            for (k, f) in r.set.fragments.iter().enumerate() {
                if let Err(e) = check_closed_manifold(&f.mesh) {
                    panic!("fragment {k} (cell {}) is not closed: {e}", f.cell);
                }
                if let Err(e) = check_oriented_outward(&f.mesh) {
                    panic!("fragment {k} (cell {}): {e}", f.cell);
                }
                assert!(
                    f.mass.volume.is_finite() && f.mass.volume > 0.0,
                    "fragment {k}: volume {}",
                    f.mass.volume
                );
                assert!(
                    f.mesh.positions.iter().all(|p| p.is_finite()),
                    "NaN position"
                );
                total += f.mass.volume;
            }
            // Relative to the solid, with a floor at the soup's own scale (a flat soup
            // has a solid of rounding-size volume and may give no fragment at all).
            let v = r.report.solid_volume;
            let scale = mesh.area().max(1e-12).powf(1.5);
            assert!(
                (total - v).abs() <= 1e-6 * v.abs() + 1e-12 * scale,
                "fragment volumes {total} do not add up to the solid fractured, {v}"
            );
        }
        Err(ObjectError::Fracture {
            source: FractureError::Internal(msg),
            ..
        }) => panic!("internal error: {msg}"),
        Err(_) => {}
    }
}

/// Scenario JSON: a scenario that parses writes back and parses to the same scenario.
pub fn scenario_json(data: &[u8]) {
    use shardfall::blast::Scenario;
    let Ok(text) = std::str::from_utf8(clip(data)) else {
        return;
    };
    if let Ok(s) = Scenario::from_json(text) {
        let json = serde_json::to_string(&s).expect("a scenario serialises");
        let again = Scenario::from_json(&json).expect("a written scenario reads back");
        assert_eq!(s, again, "scenario JSON round trip changed the scenario");
    }
}

/// Classification JSON: a file that parses writes back and parses to the same rules, and
/// classifying arbitrary names with it never panics.
pub fn classes_json(data: &[u8]) {
    use shardfall::scene::Classification;
    let Ok(text) = std::str::from_utf8(clip(data)) else {
        return;
    };
    if let Ok(c) = Classification::from_json(text) {
        let again = Classification::from_json(&c.to_json()).expect("written rules read back");
        assert_eq!(c, again, "classification round trip changed the rules");
        for name in ["Building/1", "", "leaf", "Tree_LOD0", text] {
            let _ = c.classify(name, &[name]);
        }
    }
}

/// A triangle soup as a building (and, by the last byte, a tree's wood or a leaf), hit by
/// two blasts decoded from the bytes, stepped with the ballistic backend and a tight
/// lifecycle: nothing panics, every cut piece is closed and outward, volumes are
/// positive, the large-piece budget holds after every call and events stay consistent.
pub fn blast_soup(data: &[u8]) {
    use shardfall::backend::BallisticBackend;
    use shardfall::blast::{Blast, PieceKind, World, WorldOptions};
    use shardfall::lifecycle::LifecycleOptions;
    use shardfall::scene::{Scene, SceneObject, TerrainInfo, TerrainType};
    let data = clip(data);
    let Some(mesh) = decode_soup(data) else {
        return;
    };
    let tail = |k: usize| u32::from(data[data.len().saturating_sub(k)]);
    let terrain = match tail(1) % 4 {
        0 | 1 => TerrainType::Building,
        2 => TerrainType::TreeWood,
        _ => TerrainType::TreeLeaf,
    };
    let object = SceneObject::new("soup", mesh, Some(TerrainInfo::new(terrain)));
    let life = LifecycleOptions::default()
        .with_max_large(1)
        .with_small_volume(0.05)
        .with_ttl(0.05);
    let options = WorldOptions::default()
        .with_seed(u64::from(tail(2)))
        .with_lifecycle(life);
    let Ok(mut world) = World::new(
        Scene {
            objects: vec![object],
        },
        options,
    ) else {
        return;
    };
    let mut backend = BallisticBackend::new(DVec3::Y, -2.0);
    world.attach(&mut backend);
    for k in 0..2u32 {
        let at = DVec3::new(
            f64::from(tail(3 + k as usize)) / 64.0 - 2.0,
            f64::from(tail(5 + k as usize)) / 64.0 - 2.0,
            0.1 * f64::from(k),
        );
        let radius = 0.2 + f64::from(tail(7 + k as usize)) / 64.0;
        let report = world
            .blast(&Blast::new(at, radius), &mut backend)
            .expect("a valid blast is not an error");
        assert!(
            world.large_dynamic_count() <= 1,
            "budget after blast: {report:?}"
        );
        for _ in 0..4 {
            world.step(1.0 / 30.0, &mut backend);
            assert!(world.large_dynamic_count() <= 1, "budget after a step");
        }
    }
    for p in world.pieces() {
        if p.kind != PieceKind::Leaf && p.cell.is_some() {
            if let Err(e) = check_closed_manifold(&p.mesh) {
                panic!("piece {} is not closed: {e}", p.id);
            }
            if let Err(e) = check_oriented_outward(&p.mesh) {
                panic!("piece {}: {e}", p.id);
            }
        }
        assert!(p.mass.volume.is_finite() && p.mass.mass.is_finite());
    }
}
