//! The open-mesh path (`shardfall::object::fracture_object`: repair, winding numbers where
//! needed, fracture, fragment checks) against the closed path (`Fracturer::fracture` on
//! closed meshes of the same size), 64 concrete cells, fixed seeds, on the shared data
//! (skipped when absent):
//!
//! - `bunny`: `problem/stanford_bunny_scan_holes_69k.obj` (open: five holes) through
//!   the open path; the closed path on the same bunny once repaired (closed, the same
//!   triangles plus the hole patches) and on `meshes/stanford-bunny-closed.obj`.
//! - `delft`: one blast of radius 40 m over the Delft tile (`city/delft_lod1_tile.glb`);
//!   every `Building/` node whose bounds meet it is an object (LoD1 buildings, open at
//!   the bottom); the closed path fractures the same buildings repaired beforehand.
//! - `teapot` (`problem/teapot_open.stl`) and `overlapping`
//!   (`problem/boolean_overlapping.glb`, its 28 nodes as one object): closed parts that
//!   cross, united before the cut (`repair::union`); the closed path cuts that union
//!   (computed beforehand).
//!
//! Before the criterion groups, each case is also run 11 times and the median share of
//! each stage (from `ObjectReport::timings_ms`) is printed.
//!
//! Run: `cargo bench -p shardfall --bench object`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::Criterion;
use glam::DVec3;
use shardfall::clip::{FractureOptions, Fracturer};
use shardfall::mesh::{io, Mesh};
use shardfall::object::{fracture_object, ObjectOptions, ObjectTimings};
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;
use shardfall::repair::union::union_crossing_components;
use shardfall::repair::{repair_object, RepairOptions};

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SHARDFALL_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

/// One benchmark case: named objects, one placement.
struct Case {
    name: &'static str,
    objects: Vec<(String, Mesh)>,
    placement: Placement,
}

fn cases(dir: &std::path::Path) -> Vec<Case> {
    let mut out = Vec::new();
    match io::load_merged(&dir.join("problem/stanford_bunny_scan_holes_69k.obj")) {
        Ok(bunny) => {
            let (lo, hi) = bunny.bounds().unwrap();
            out.push(Case {
                name: "bunny",
                placement: Placement::random(7, (lo + hi) * 0.5, 0.3 * (hi - lo).length()),
                objects: vec![("bunny".to_string(), bunny)],
            });
        }
        Err(e) => eprintln!("skipping bunny: {e}"),
    }
    match io::load(&dir.join("city/delft_lod1_tile.glb")) {
        Ok(nodes) => {
            let at = DVec3::new(300.0, 5.0, -130.0);
            let radius = 40.0;
            let objects: Vec<(String, Mesh)> = nodes
                .into_iter()
                .filter(|n| n.name.starts_with("Building/"))
                .filter(|n| {
                    n.mesh.bounds().is_some_and(|(lo, hi)| {
                        at.clamp(lo, hi).distance_squared(at) <= radius * radius
                    })
                })
                .map(|n| (n.name, n.mesh))
                .collect();
            eprintln!("delft: {} buildings in the blast", objects.len());
            out.push(Case {
                name: "delft",
                placement: Placement::random(7, at, radius),
                objects,
            });
        }
        Err(e) => eprintln!("skipping delft: {e}"),
    }
    for (name, file) in [
        ("teapot", "problem/teapot_open.stl"),
        ("overlapping", "problem/boolean_overlapping.glb"),
    ] {
        match io::load_merged(&dir.join(file)) {
            Ok(mesh) => {
                let (lo, hi) = mesh.bounds().unwrap();
                out.push(Case {
                    name,
                    placement: Placement::random(7, (lo + hi) * 0.5, 0.3 * (hi - lo).length()),
                    objects: vec![(name.to_string(), mesh)],
                });
            }
            Err(e) => eprintln!("skipping {name}: {e}"),
        }
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(5))
        .configure_from_args();
    let Some(dir) = data_dir() else {
        eprintln!("shared data not found: object benchmarks skipped");
        return;
    };
    let pattern = Pattern::concrete(64, 7, SitePacking::Uniform).unwrap();
    let options = ObjectOptions::default();
    for case in cases(&dir) {
        // The closed meshes of the same size: the objects repaired beforehand.
        let closed: Vec<Mesh> = case
            .objects
            .iter()
            .map(|(name, m)| {
                let r = repair_object(name, m, &RepairOptions::default()).unwrap();
                // Crossing parts: their union, the closed solid the open path cuts.
                match union_crossing_components(&r.mesh, &r.triangle_components) {
                    Ok(Some(u)) => u.mesh,
                    _ => r.mesh,
                }
            })
            .collect();
        let triangles: usize = case.objects.iter().map(|o| o.1.triangle_count()).sum();
        let mut fracturer = Fracturer::new();
        fracturer.prepare(&pattern).unwrap();
        // Stage shares, medians of 11 runs.
        let mut runs: Vec<ObjectTimings> = Vec::new();
        let mut paths = Vec::new();
        for _ in 0..11 {
            let mut sum = ObjectTimings::default();
            paths.clear();
            for (name, m) in &case.objects {
                let r =
                    fracture_object(&mut fracturer, name, m, &pattern, &case.placement, &options)
                        .unwrap();
                let t = r.report.timings_ms;
                sum.repair += t.repair;
                sum.winding += t.winding;
                sum.union += t.union;
                sum.shell += t.shell;
                sum.fracture += t.fracture;
                sum.check += t.check;
                sum.total += t.total;
                paths.push(format!("{:?}", r.report.path));
            }
            runs.push(sum);
        }
        let total = median(runs.iter().map(|t| t.total).collect());
        let share = |f: fn(&ObjectTimings) -> f64| median(runs.iter().map(f).collect()) / total;
        paths.sort();
        paths.dedup();
        eprintln!(
            "{}: {} objects, {triangles} triangles; open path median {total:.2} ms: repair {:.1} %, winding {:.1} %, union {:.1} %, shell {:.1} %, cut {:.1} %, checks {:.1} %; paths {paths:?}",
            case.name,
            case.objects.len(),
            100.0 * share(|t| t.repair),
            100.0 * share(|t| t.winding),
            100.0 * share(|t| t.union),
            100.0 * share(|t| t.shell),
            100.0 * share(|t| t.fracture),
            100.0 * share(|t| t.check),
        );

        let mut group = c.benchmark_group(case.name);
        group.bench_function("open_path", |b| {
            b.iter(|| {
                for (name, m) in &case.objects {
                    let r = fracture_object(
                        &mut fracturer,
                        name,
                        m,
                        &pattern,
                        &case.placement,
                        &options,
                    )
                    .unwrap();
                    std::hint::black_box(r);
                }
            })
        });
        group.bench_function("closed_path", |b| {
            b.iter(|| {
                for m in &closed {
                    let set = fracturer
                        .fracture(m, &pattern, &case.placement, &FractureOptions::default())
                        .unwrap();
                    std::hint::black_box(set);
                }
            })
        });
        if case.name == "bunny" {
            if let Ok(reference) = io::load_merged(&dir.join("meshes/stanford-bunny-closed.obj")) {
                let (lo, hi) = reference.bounds().unwrap();
                let placement = Placement::random(7, (lo + hi) * 0.5, 0.3 * (hi - lo).length());
                eprintln!(
                    "closed reference bunny: {} triangles",
                    reference.triangle_count()
                );
                group.bench_function("closed_reference_bunny", |b| {
                    b.iter(|| {
                        fracturer
                            .fracture(
                                &reference,
                                &pattern,
                                &placement,
                                &FractureOptions::default(),
                            )
                            .unwrap()
                    })
                });
            }
        }
        group.finish();
    }
    c.final_summary();
}
