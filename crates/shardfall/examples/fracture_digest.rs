//! Prints one digest line per fracture case (every output buffer's bits, the bonds, the
//! stats or the error), for checking that a change to the cutter keeps its output
//! byte-identical: run it on two builds and `diff` the outputs.
//!
//! `cargo run --release --example fracture_digest -p shardfall [-- DATA_DIR]`
//! (`DATA_DIR` defaults to `../shared/data`; meshes that are missing are skipped, and
//! `QUICK=1` runs the small cases only). Each case also runs through a fresh `Fracturer`
//! and with `FractureOptions::parallel`, and [`Fracturer::fracture_prepared`] runs
//! beside the one-shot call on the prepared mesh's own copy (`PreparedMesh::mesh`, its
//! triangles in a spatial order); a line starting with `MISMATCH` means those disagree.

use glam::{DVec3, Vec2};
use sha2::{Digest, Sha256};
use shardfall::clip::{FractureOptions, Fracturer, PreparedMesh};
use shardfall::fragment::FragmentSet;
use shardfall::mesh::{io, primitives, Mesh, SurfaceId};
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;

fn digest(set: &FragmentSet) -> String {
    let mut h = Sha256::new();
    let mut put = |x: u64| h.update(x.to_le_bytes());
    put(set.fragments.len() as u64);
    for f in &set.fragments {
        let m = &f.mesh;
        put(u64::from(f.cell));
        put(u64::from(f.uncut));
        put(m.positions.len() as u64);
        put(m.indices.len() as u64);
        for p in &m.positions {
            p.to_array().iter().for_each(|v| put(v.to_bits()));
        }
        for t in &m.indices {
            t.iter().for_each(|&i| put(u64::from(i)));
        }
        for s in &m.surfaces {
            put(u64::from(s.0));
        }
        put(u64::from(m.normals.is_some()));
        for n in m.normals.iter().flatten() {
            n.to_array()
                .iter()
                .for_each(|v| put(u64::from(v.to_bits())));
        }
        put(u64::from(m.uvs.is_some()));
        for uv in m.uvs.iter().flatten() {
            uv.to_array()
                .iter()
                .for_each(|v| put(u64::from(v.to_bits())));
        }
        put(m.materials.len() as u64);
        for name in &m.materials {
            put(name.len() as u64);
            name.bytes().for_each(|b| put(u64::from(b)));
        }
        put(f.mass.volume.to_bits());
        put(f.mass.mass.to_bits());
        f.mass
            .centroid
            .to_array()
            .iter()
            .for_each(|v| put(v.to_bits()));
        f.mass
            .inertia
            .to_cols_array()
            .iter()
            .for_each(|v| put(v.to_bits()));
        f.bounds.0.to_array().iter().for_each(|v| put(v.to_bits()));
        f.bounds.1.to_array().iter().for_each(|v| put(v.to_bits()));
    }
    put(set.bonds.len() as u64);
    for b in &set.bonds {
        put(u64::from(b.a));
        put(u64::from(b.b));
        put(b.area.to_bits());
    }
    h.finalize()
        .iter()
        .take(12)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A UV-mapped, multi-material copy: spherical UVs, a surface id per octant.
fn with_uvs(mut mesh: Mesh) -> Mesh {
    let c = mesh
        .bounds()
        .map_or(DVec3::ZERO, |(lo, hi)| (lo + hi) * 0.5);
    mesh.uvs = Some(
        mesh.positions
            .iter()
            .map(|p| {
                let d = (*p - c).normalize_or(DVec3::Y);
                Vec2::new(d.z.atan2(d.x) as f32, d.y.acos() as f32)
            })
            .collect(),
    );
    let surfaces = mesh
        .indices
        .iter()
        .map(|t| {
            let p = mesh.positions[t[0] as usize] - c;
            SurfaceId(u32::from(p.x > 0.0) + 2 * u32::from(p.y > 0.0))
        })
        .collect();
    mesh.surfaces = surfaces;
    mesh.materials = ["a", "b", "c", "d"].map(String::from).to_vec();
    mesh
}

/// A hollow box: an outer box and an inward-facing inner one (a cavity).
fn hollow_box() -> Mesh {
    let outer = primitives::box_at(DVec3::splat(-1.0), DVec3::splat(1.0));
    let mut inner = primitives::box_at(DVec3::splat(-0.6), DVec3::new(0.5, 0.7, 0.55));
    for t in &mut inner.indices {
        t.swap(1, 2);
    }
    primitives::union_of_disjoint(&[outer, inner])
}

/// A closed solid with a reversed pair of triangles added (dropped by the cutter).
fn with_reversed_pair(mut mesh: Mesh) -> Mesh {
    let n = mesh.positions.len() as u32;
    mesh.positions.extend([
        DVec3::new(0.1, 0.2, 0.3),
        DVec3::new(0.4, -0.1, 0.2),
        DVec3::new(-0.2, 0.3, -0.1),
    ]);
    if let Some(normals) = &mut mesh.normals {
        normals.extend([glam::Vec3::Y; 3]);
    }
    let t = [n, n + 1, n + 2];
    mesh.indices.push(t);
    mesh.indices.push([t[0], t[2], t[1]]);
    mesh.surfaces.push(SurfaceId(0));
    mesh.surfaces.push(SurfaceId(0));
    mesh
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "../shared/data".into());
    let quick = std::env::var_os("QUICK").is_some();
    let mut meshes: Vec<(String, Mesh)> = vec![
        ("ico2".into(), primitives::icosphere(2, 1.0)),
        ("ico3".into(), primitives::icosphere(3, 1.3)),
        ("ico4uv".into(), with_uvs(primitives::icosphere(4, 0.8))),
        ("box".into(), primitives::cuboid(DVec3::new(0.7, 0.4, 0.5))),
        ("hollow".into(), hollow_box()),
        (
            "two_boxes".into(),
            primitives::union_of_disjoint(&[
                primitives::box_at(DVec3::splat(-1.0), DVec3::splat(0.0)),
                primitives::box_at(DVec3::splat(0.2), DVec3::splat(0.9)),
            ]),
        ),
        (
            "revpair".into(),
            with_reversed_pair(primitives::icosphere(3, 1.0)),
        ),
    ];
    if !quick {
        meshes.push(("ico5".into(), primitives::icosphere(5, 2.0)));
        for name in [
            "icosphere_s5.ply",
            "icosphere_s6.ply",
            "stanford-bunny-closed.obj",
            "building.ply",
            "spot_5856.obj",
            "torus_8700.stl",
            "dragon_15k.glb",
            "cad_featuretype.stl",
            "koala_7k.obj",
        ] {
            let path = std::path::Path::new(&data).join("meshes").join(name);
            match io::load_merged(&path) {
                Ok(m) => {
                    meshes.push((name.to_string(), m.clone()));
                    if name == "building.ply" || name == "spot_5856.obj" {
                        meshes.push((format!("{name}+uv"), with_uvs(m)));
                    }
                }
                Err(e) => eprintln!("skipped {name}: {e}"),
            }
        }
    }
    // Open and invalid input: the errors must stay the same.
    let mut open = primitives::icosphere(2, 1.0);
    open.indices.pop();
    open.surfaces.pop();
    meshes.push(("open".into(), open));
    let mut nan = primitives::cuboid(DVec3::ONE);
    nan.positions[0].x = f64::NAN;
    meshes.push(("nan".into(), nan));

    let mut patterns: Vec<(String, Pattern)> = Vec::new();
    for cells in [16, 64, 256] {
        patterns.push((
            format!("c{cells}"),
            Pattern::concrete(cells, 7, SitePacking::Uniform)?,
        ));
    }
    patterns.push((
        "c48s3".into(),
        Pattern::concrete(48, 3, SitePacking::Centered { strength: 1.0 })?,
    ));
    patterns.push(("w48".into(), Pattern::wood(48, 11)?));

    let options = [
        FractureOptions::default(),
        FractureOptions::default().with_density(2500.0),
    ];
    let mut shared = Fracturer::new();
    let mut prepared_cutter = Fracturer::new();
    for (mname, mesh) in &meshes {
        // The prepared path must give the same bytes (and errors) as the one-shot one.
        let prepared = PreparedMesh::new(mesh);
        let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ONE));
        let centre = (lo + hi) * 0.5;
        let diag = (hi - lo).length();
        let placements = [
            ("centre", Placement::random(7, centre, 0.25 * diag)),
            (
                "offset",
                Placement::random(3, lo + (hi - lo) * 0.3, 0.4 * diag),
            ),
            ("small", Placement::random(11, centre, 0.08 * diag)),
            (
                "grain",
                Placement::with_grain(5, centre, 0.3 * diag, DVec3::new(0.2, 1.0, 0.1)),
            ),
        ];
        for (pname, pattern) in &patterns {
            if pattern.cells.len() >= 256 && mesh.triangle_count() > 30_000 {
                continue;
            }
            for (lname, placement) in &placements {
                for (oi, opt) in options.iter().enumerate() {
                    if oi == 1 && *lname != "centre" {
                        continue;
                    }
                    let result = shared.fracture(mesh, pattern, placement, opt);
                    let line = match &result {
                        Ok(set) => format!("{} {:?}", digest(set), shared.last_stats()),
                        Err(e) => format!("error {e:?}"),
                    };
                    println!("{mname} {pname} {lname} o{oi}: {line}");
                    // The prepared path gives the one-shot bytes of its own (spatially
                    // ordered) copy of the mesh.
                    let (via_prepared, reordered) = match &prepared {
                        Ok(p) => {
                            let reordered = match shared.fracture(p.mesh(), pattern, placement, opt)
                            {
                                Ok(set) => format!("{} {:?}", digest(&set), shared.last_stats()),
                                Err(e) => format!("error {e:?}"),
                            };
                            let via = match prepared_cutter
                                .fracture_prepared(p, pattern, placement, opt)
                            {
                                Ok(set) => {
                                    format!("{} {:?}", digest(&set), prepared_cutter.last_stats())
                                }
                                Err(e) => format!("error {e:?}"),
                            };
                            (via, reordered)
                        }
                        Err(e) => (format!("error {e:?}"), format!("error {e:?}")),
                    };
                    // So must the parallel cut.
                    let parallel = opt.clone().with_parallel(true);
                    let via_parallel = match shared.fracture(mesh, pattern, placement, &parallel) {
                        Ok(set) => format!("{} {:?}", digest(&set), shared.last_stats()),
                        Err(e) => format!("error {e:?}"),
                    };
                    if via_parallel != line {
                        println!("MISMATCH parallel {mname} {pname} {lname} o{oi}: {via_parallel}");
                    }
                    if via_prepared != reordered {
                        println!("MISMATCH prepared {mname} {pname} {lname} o{oi}: {via_prepared}");
                    }
                    // A fresh cutter must agree with the reused one.
                    if *lname == "offset" {
                        let mut own = Fracturer::new();
                        let fresh = own.fracture(mesh, pattern, placement, opt);
                        let again = match &fresh {
                            Ok(set) => format!("{} {:?}", digest(set), own.last_stats()),
                            Err(e) => format!("error {e:?}"),
                        };
                        if again != line {
                            println!("MISMATCH fresh cutter {mname} {pname} {lname}");
                        }
                    }
                }
            }
        }
    }
    Ok(())
}
