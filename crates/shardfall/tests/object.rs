//! Objects as they come ([`fracture_object`]): whatever the input, every fragment is a
//! closed, outward 2-manifold (checked by the testkit's own welding and edge counting),
//! the fragments add up to the solid that was fractured, closed input gives exactly the
//! core fracture, and open input the volume its winding number defines.
//!
//! Index: closed input (same bytes); open and broken shapes built here (holes, sheets,
//! self-intersecting and nested parts, shell mode); errors; property test (random
//! deletions); the real files of `../shared/data` (every file of `problem/`, `city/` and
//! `trees/`, each node its own object; skipped when absent); winding-number volume of
//! the open real files.

use glam::DVec3;
use proptest::prelude::*;
use shardfall::clip::{FractureOptions, Fracturer};
use shardfall::fragment::FragmentSet;
use shardfall::mesh::{io, primitives, Mesh};
use shardfall::object::{fracture_object, Mode, ObjectError, ObjectOptions, ObjectReport, Path};
use shardfall::pattern::{Pattern, SitePacking};
use shardfall::placement::Placement;
use shardfall::winding::{solid_volume_by_sampling, WindingNumber};
use shardfall_testkit::{
    check_closed_manifold, check_oriented_outward, data_dir, fixtures, signed_difference,
};

fn concrete() -> Pattern {
    Pattern::concrete(32, 7, SitePacking::Uniform).unwrap()
}

fn placement_at_centre(mesh: &Mesh) -> Placement {
    let (lo, hi) = mesh.bounds().unwrap();
    Placement::random(7, (lo + hi) * 0.5, 0.3 * (hi - lo).length())
}

/// Every fragment closed, outward, finite; the volumes add up to the solid fractured.
fn check_set(label: &str, set: &FragmentSet, report: &ObjectReport) {
    for f in &set.fragments {
        check_closed_manifold(&f.mesh).unwrap_or_else(|e| panic!("{label} cell {}: {e}", f.cell));
        check_oriented_outward(&f.mesh).unwrap_or_else(|e| panic!("{label} cell {}: {e}", f.cell));
        assert!(
            f.mesh.positions.iter().all(|p| p.is_finite()),
            "{label}: NaN position"
        );
        assert!(f.mass.volume > 0.0 && f.mass.volume.is_finite(), "{label}");
    }
    for b in &set.bonds {
        assert!(
            b.a < b.b && (b.b as usize) < set.fragments.len(),
            "{label}: bond"
        );
    }
    let total = set.total_volume();
    assert!(
        (total - report.solid_volume).abs() <= 1e-6 * report.solid_volume.abs().max(1e-300),
        "{label}: fragments {total} vs solid {}",
        report.solid_volume
    );
    assert_eq!(total, report.fragment_volume, "{label}");
}

fn run(mesh: &Mesh, options: &ObjectOptions) -> Result<(FragmentSet, ObjectReport), ObjectError> {
    let mut fracturer = Fracturer::new();
    let r = fracture_object(
        &mut fracturer,
        "test",
        mesh,
        &concrete(),
        &placement_at_centre(mesh),
        options,
    )?;
    check_set("test", &r.set, &r.report);
    Ok((r.set, r.report))
}

#[test]
fn closed_input_gives_the_core_fracture_bit_for_bit() {
    let meshes = [
        fixtures::unit_cube(),
        fixtures::l_shape(),
        fixtures::icosphere(3),
        fixtures::torus(0.3, 1.0, 24, 12),
        fixtures::two_cubes(),
    ];
    for (i, mesh) in meshes.iter().enumerate() {
        let pattern = concrete();
        let placement = placement_at_centre(mesh);
        let core = Fracturer::new()
            .fracture(mesh, &pattern, &placement, &FractureOptions::default())
            .unwrap();
        let obj = fracture_object(
            &mut Fracturer::new(),
            "closed",
            mesh,
            &pattern,
            &placement,
            &ObjectOptions::default(),
        )
        .unwrap();
        assert_eq!(obj.report.path, Path::Direct, "mesh {i}");
        assert!(obj.report.repair.is_none(), "mesh {i}: repair ran");
        assert_eq!(obj.set.fragments.len(), core.fragments.len(), "mesh {i}");
        for (a, b) in obj.set.fragments.iter().zip(&core.fragments) {
            assert_eq!(a.mesh, b.mesh, "mesh {i}: fragment differs");
            assert_eq!(a.cell, b.cell);
            assert_eq!(a.mass.volume.to_bits(), b.mass.volume.to_bits());
        }
        assert_eq!(obj.set.bonds.len(), core.bonds.len());
    }
}

/// A closed mesh wound inside out (negative volume) is reversed by repair and fractured
/// as the solid it bounds, not taken for an open surface.
#[test]
fn closed_input_inside_out_is_reversed_and_fractured_whole() {
    for mesh in [fixtures::icosphere(3), fixtures::torus(0.3, 1.0, 24, 12)] {
        let volume = mesh.signed_volume();
        let mut inverted = mesh.clone();
        inverted.indices.iter_mut().for_each(|t| t.swap(1, 2));
        let (set, report) = run(&inverted, &ObjectOptions::default()).unwrap();
        assert_eq!(report.path, Path::Repaired);
        assert_eq!(report.repair.as_ref().unwrap().components_flipped, 1);
        assert!(
            (set.total_volume() - volume).abs() <= 1e-9 * volume,
            "{} vs {volume}",
            set.total_volume()
        );
        assert!(set.fragments.len() > 1);
    }
}

/// A box with its bottom face removed: repair fills it and the whole box fractures.
#[test]
fn box_without_floor_is_filled_and_fractured_whole() {
    let mut b = primitives::box_at(DVec3::ZERO, DVec3::new(4.0, 3.0, 5.0));
    // Drop the two triangles facing -Y (the floor, glTF Y up).
    let keep: Vec<usize> = (0..b.triangle_count())
        .filter(|&t| {
            let [p, q, r] = b.triangle(t);
            (q - p).cross(r - p).y >= 0.0 || p.y != q.y || q.y != r.y
        })
        .collect();
    b.indices = keep.iter().map(|&t| b.indices[t]).collect();
    b.surfaces = keep.iter().map(|&t| b.surfaces[t]).collect();
    let (set, report) = run(&b, &ObjectOptions::default()).unwrap();
    assert_eq!(report.path, Path::Repaired);
    assert!(
        (set.total_volume() - 60.0).abs() < 1e-9,
        "{}",
        set.total_volume()
    );
    let r = report.repair.unwrap();
    assert_eq!(r.holes_filled, 1);
}

/// A single flat card must not vanish: it becomes a plate of the given thickness.
#[test]
fn a_card_becomes_a_plate_in_both_modes() {
    let card = Mesh::new(
        vec![
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 1.0),
            DVec3::new(0.0, 0.0, 1.0),
        ],
        vec![[0, 2, 1], [0, 3, 2]],
    );
    for mode in [Mode::Solid, Mode::Shell] {
        let options = ObjectOptions::default()
            .with_mode(mode)
            .with_thickness(0.05);
        let (set, report) = run(&card, &options).unwrap();
        assert!(!set.fragments.is_empty(), "{mode:?}");
        assert!(
            (set.total_volume() - 2.0 * 0.05).abs() < 1e-9,
            "{mode:?}: {}",
            set.total_volume()
        );
        assert_eq!(report.thickness, Some(0.05));
    }
}

/// Shell mode on a closed box: a hollow box with walls of the given thickness.
#[test]
fn shell_mode_hollows_a_closed_box() {
    let b = primitives::box_at(DVec3::ZERO, DVec3::splat(10.0));
    let options = ObjectOptions::default()
        .with_mode(Mode::Shell)
        .with_thickness(0.3);
    let (set, report) = run(&b, &options).unwrap();
    assert_eq!(report.path, Path::Shell);
    let expected = 1000.0 - 9.4f64.powi(3);
    assert!(
        (set.total_volume() - expected).abs() < 1e-9,
        "{}",
        set.total_volume()
    );
}

/// Two boxes that cross each other (a self-intersecting object), united on request:
/// their union is fractured, so the overlap counts once. The boxes' corners lie exactly on each other's
/// face diagonals, so the union moves each part by a tiny offset first.
#[test]
fn intersecting_parts_are_united_before_fracture() {
    let mut m = primitives::box_at(DVec3::ZERO, DVec3::splat(2.0));
    m.append(&primitives::box_at(DVec3::splat(1.0), DVec3::splat(3.0)));
    let options = ObjectOptions::default().with_unite_closed_input(true);
    let (set, report) = run(&m, &options).unwrap();
    assert!(!set.fragments.is_empty());
    let union = report.union.as_ref().expect("united");
    assert!(
        union.perturbation > 0.0 && union.perturbation < 1e-4,
        "{union:?}"
    );
    // 8 + 8 − 1, up to the offsets' effect on the overlap.
    assert!((set.total_volume() - 15.0).abs() < 1e-3, "{report:?}");
}

/// A closed file of crossing parts: as it comes, the core fracture bit for bit (parts
/// overlap); with `unite_closed_input`, their union, whose volume is the whole file's
/// winding-number solid.
#[test]
fn closed_crossing_parts_are_united_on_request() {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: shared data not found (set SHARDFALL_DATA)");
        return;
    };
    let path = dir.join("problem/rabbit_intersecting_parts.obj");
    if !path.exists() {
        eprintln!("skipping: {} not found", path.display());
        return;
    }
    let mesh = io::load_merged(&path).unwrap();
    let (pattern, placement) = (concrete(), placement_at_centre(&mesh));
    let core = Fracturer::new()
        .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
        .unwrap();
    let mut fracturer = Fracturer::new();
    let plain = fracture_object(
        &mut fracturer,
        "rabbit",
        &mesh,
        &pattern,
        &placement,
        &ObjectOptions::default(),
    )
    .unwrap();
    assert_eq!(plain.report.path, Path::Direct);
    assert!(plain.report.union.is_none());
    assert_eq!(plain.set.fragments.len(), core.fragments.len());
    for (a, b) in plain.set.fragments.iter().zip(&core.fragments) {
        assert_eq!(a.mesh, b.mesh);
    }
    let united = fracture_object(
        &mut fracturer,
        "rabbit",
        &mesh,
        &pattern,
        &placement,
        &ObjectOptions::default().with_unite_closed_input(true),
    )
    .unwrap();
    check_set("rabbit", &united.set, &united.report);
    assert!(
        united.report.union.is_some(),
        "{:?}",
        united.report.union_skipped
    );
    let wn = WindingNumber::new(&mesh).unwrap();
    let (lo, hi) = mesh.bounds().unwrap();
    let pad = (hi - lo) * 0.01;
    let (v, err) = solid_volume_by_sampling(&wn, (lo - pad, hi + pad), 1_000_000, 11);
    let total = united.set.total_volume();
    assert!(
        (total - v).abs() <= 1e-3 * v + 3.0 * err,
        "{total} vs {v} ± {err}"
    );
    assert!(
        plain.set.total_volume() > total + 1e-3 * v,
        "the overlap counts once"
    );
}

/// Mesh of `mesh`'s triangles for which `keep` holds.
fn keep_triangles(mesh: &Mesh, keep: impl Fn([DVec3; 3]) -> bool) -> Mesh {
    let k: Vec<usize> = (0..mesh.triangle_count())
        .filter(|&t| keep(mesh.triangle(t)))
        .collect();
    let mut open = mesh.clone();
    open.indices = k.iter().map(|&t| mesh.indices[t]).collect();
    open.surfaces = k.iter().map(|&t| mesh.surfaces[t]).collect();
    open.compact();
    open
}

/// Fractures `open` with every hole left to the winding-number part path (repair fills
/// at most 3-edge holes first), and returns the fragments' total and the volume by which
/// their solid differs from the winding-number solid of `open` (sampled in `near`, the
/// box around the holes; elsewhere both solids are bounded by the same triangles).
fn refilled_difference(open: &Mesh, near: (DVec3, DVec3), fit: bool) -> (f64, f64, f64) {
    let repair = shardfall::repair::RepairOptions::default()
        .with_max_hole_edges(3)
        .with_fit_holes(fit);
    let options = ObjectOptions::default().with_repair_options(repair);
    let (set, report) = run(open, &options).unwrap();
    assert_eq!(report.path, Path::Parts);
    assert_eq!(report.parts.refilled, 1, "{:?}", report.parts);
    let mut all = Mesh::default();
    for f in &set.fragments {
        all.append(&f.mesh);
    }
    let frag = WindingNumber::new(&all).unwrap();
    let wn = WindingNumber::new(open).unwrap();
    let (d, err) = signed_difference(&frag, &wn, near, 80, 3);
    (set.total_volume(), d, err)
}

/// Spheres and a torus with large holes on curved surfaces, too large for the repair
/// options: each open part encloses volume by its winding number, so its holes are
/// filled after all, and the patches (refined, moved onto the winding number's ½ level)
/// bound the solid the winding number defines to 1e-3 of the volume. Left as flat lids
/// on their loops they differ by several times that (checked too, so the test can
/// tell the two apart).
#[test]
fn open_shapes_with_large_curved_holes_keep_the_winding_number_volume() {
    let sphere = fixtures::icosphere(4);
    let torus = fixtures::torus(0.35, 1.0, 96, 48);
    // (name, open mesh, box around the holes)
    let cases = [
        (
            "sphere, a tenth of its height off",
            keep_triangles(&sphere, |t| t.iter().all(|p| p.y < 0.8)),
            (DVec3::new(-0.7, 0.5, -0.7), DVec3::new(0.7, 1.05, 0.7)),
        ),
        (
            "sphere, a quarter off",
            keep_triangles(&sphere, |t| t.iter().all(|p| p.y < 0.5)),
            (DVec3::new(-0.95, 0.1, -0.95), DVec3::new(0.95, 1.05, 0.95)),
        ),
        (
            "sphere, a tilted cap and a side hole",
            keep_triangles(&sphere, |t| {
                t.iter()
                    .all(|p| p.dot(DVec3::new(0.3, 0.9, 0.2).normalize()) < 0.75)
                    && t.iter().all(|p| p.x > -0.8)
            }),
            (DVec3::splat(-1.05), DVec3::splat(1.05)),
        ),
        (
            "torus, a hole across its outer rim",
            keep_triangles(&torus, |t| {
                t.iter().all(|p| !(p.x > 0.9 && p.z.abs() < 0.3))
            }),
            (DVec3::new(0.5, -0.4, -0.6), DVec3::new(1.4, 0.4, 0.6)),
        ),
    ];
    for (name, open, near) in &cases {
        let (total, d, err) = refilled_difference(open, *near, true);
        let (_, flat, _) = refilled_difference(open, *near, false);
        eprintln!(
            "{name}: fragments {total:.6}, differ from the winding solid by {:.2e} ± {:.1e} \
             (flat lids: {:.2e})",
            d / total,
            err / total,
            flat / total
        );
        assert!(
            d.abs() <= 1e-3 * total + 3.0 * err,
            "{name}: differs by {d} ± {err} of {total}"
        );
        assert!(
            flat.abs() > d.abs() + 3.0 * err,
            "{name}: the flat lids differ by {flat}, the fitted by {d}"
        );
    }
}

/// A closed box folded through itself (a top corner pulled below the floor): the cutter
/// cannot cap it consistently, so it is replaced by its winding-number solid.
#[test]
fn self_intersecting_closed_part_is_closed_by_its_winding_number() {
    let mut b = primitives::box_at(DVec3::ZERO, DVec3::splat(2.0));
    for p in &mut b.positions {
        if *p == DVec3::splat(2.0) {
            *p = DVec3::new(2.0, -1.5, 2.0);
        }
    }
    let (set, report) = run(&b, &ObjectOptions::default()).unwrap();
    assert_eq!(report.path, Path::Parts);
    assert_eq!(report.parts.closure_fallbacks, 1, "{:?}", report.parts);
    assert!(!set.fragments.is_empty());
}

#[test]
fn errors_name_the_object() {
    let mut fracturer = Fracturer::new();
    let pattern = concrete();
    let placement = Placement::random(1, DVec3::ZERO, 1.0);
    let empty = Mesh::new(Vec::new(), Vec::new());
    let e = fracture_object(
        &mut fracturer,
        "empty one",
        &empty,
        &pattern,
        &placement,
        &ObjectOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ObjectError::Mesh { .. }), "{e}");
    assert!(e.to_string().contains("empty one"));
    // Every triangle degenerate: nothing left after repair.
    let flat = Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0], vec![[0, 1, 2]]);
    let e = fracture_object(
        &mut fracturer,
        "sliver",
        &flat,
        &pattern,
        &placement,
        &ObjectOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("sliver"), "{e}");
    // Open input with repair off in solid mode.
    let card = Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 2]]);
    let e = fracture_object(
        &mut fracturer,
        "card",
        &card,
        &pattern,
        &placement,
        &ObjectOptions::default().with_repair(false),
    )
    .unwrap_err();
    assert!(matches!(e, ObjectError::NotClosed { .. }), "{e}");
    // Bad thickness and resolution.
    for options in [
        ObjectOptions::default().with_thickness(-1.0),
        ObjectOptions::default().with_thickness(f64::NAN),
        ObjectOptions::default().with_closure_resolution(0),
    ] {
        let e = fracture_object(
            &mut fracturer,
            "card",
            &card,
            &pattern,
            &placement,
            &options,
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                ObjectError::InvalidThickness { .. } | ObjectError::InvalidOption { .. }
            ),
            "{e}"
        );
    }
    // NaN position.
    let nan = Mesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::splat(f64::NAN)],
        vec![[0, 1, 2]],
    );
    let e = fracture_object(
        &mut fracturer,
        "nan",
        &nan,
        &pattern,
        &placement,
        &ObjectOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ObjectError::Mesh { .. }), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// A sphere with random triangles deleted and flipped: always closed fragments that
    /// add up to the solid fractured.
    #[test]
    fn prop_broken_spheres_give_closed_fragments(
        delete in proptest::collection::vec(0usize..320, 0..40),
        flip in proptest::collection::vec(0usize..320, 0..40),
        mode in prop_oneof![Just(Mode::Solid), Just(Mode::Shell)],
    ) {
        let mut s = fixtures::icosphere(2);
        for &t in &flip {
            let t = t % s.triangle_count();
            s.indices[t].swap(1, 2);
        }
        let mut dead = vec![false; s.triangle_count()];
        let n = dead.len();
        for &t in &delete {
            dead[t % n] = true;
        }
        let keep: Vec<usize> = (0..dead.len()).filter(|&t| !dead[t]).collect();
        let indices = keep.iter().map(|&t| s.indices[t]).collect();
        let surfaces = keep.iter().map(|&t| s.surfaces[t]).collect();
        s.indices = indices;
        s.surfaces = surfaces;
        let options = ObjectOptions::default().with_mode(mode).with_thickness(0.02);
        run(&s, &options).unwrap();
    }
}

/// Every mesh file of the shared data's problem, city and tree folders.
fn real_files() -> Vec<std::path::PathBuf> {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: shared data not found (set SHARDFALL_DATA)");
        return Vec::new();
    };
    let mut files = Vec::new();
    for sub in ["problem", "city", "trees"] {
        let Ok(entries) = std::fs::read_dir(dir.join(sub)) else {
            eprintln!("skipping {sub}/: not found");
            continue;
        };
        let mut f: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        f.sort();
        files.extend(f);
    }
    files
}

#[test]
fn real_data_every_node_fractures_into_closed_fragments() {
    let concrete = concrete();
    let wood = Pattern::wood(32, 7).unwrap();
    let mut fracturer = Fracturer::new();
    let mut paths = std::collections::BTreeMap::<String, usize>::new();
    for path in real_files() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let nodes = match io::load(&path) {
            Ok(n) => n,
            Err(e) if io::Format::from_path(&path).is_none() => {
                eprintln!("{name}: not a mesh file ({e}), skipped");
                continue;
            }
            Err(e) => panic!("{name}: {e}"),
        };
        let tree = path.parent().is_some_and(|p| p.ends_with("trees"));
        let (mut fragments, mut objects, mut errors) = (0usize, 0usize, 0usize);
        for node in &nodes {
            let label = format!("{name}/{}", node.name);
            let Some((lo, hi)) = node.mesh.bounds() else {
                continue;
            };
            let centre = (lo + hi) * 0.5;
            let radius = 0.3 * (hi - lo).length();
            let (pattern, placement) = if tree {
                (&wood, Placement::with_grain(7, centre, radius, DVec3::Y))
            } else {
                (&concrete, Placement::random(7, centre, radius))
            };
            let options = ObjectOptions::default();
            match fracture_object(
                &mut fracturer,
                &label,
                &node.mesh,
                pattern,
                &placement,
                &options,
            ) {
                Ok(r) => {
                    check_set(&label, &r.set, &r.report);
                    *paths.entry(format!("{:?}", r.report.path)).or_default() += 1;
                    fragments += r.set.fragments.len();
                    objects += 1;
                    let p = r.report.parts;
                    if p.parts_dropped + p.open_fragments_dropped > 0 {
                        eprintln!("{label}: gave up on parts {p:?}");
                    }
                }
                // Nothing usable: every triangle degenerate or duplicate.
                Err(ObjectError::Repair { source, .. }) => {
                    eprintln!("{label}: typed error: {source}");
                    errors += 1;
                }
                Err(e) => panic!("{label}: {e}"),
            }
        }
        eprintln!("{name}: {objects} objects → {fragments} fragments, {errors} unusable nodes");
    }
    eprintln!("paths: {paths:?}");
}

/// The open real files that enclose a volume: the fragments add up to the solid their
/// winding number defines (sampled on a jittered grid; 1e-3 relative plus three
/// standard errors of the estimate).
#[test]
fn open_real_meshes_keep_the_winding_number_volume() {
    let Some(dir) = data_dir() else {
        eprintln!("skipping: shared data not found (set SHARDFALL_DATA)");
        return;
    };
    let files = [
        "problem/stanford_bunny_scan_holes_69k.obj",
        "problem/teapot_open.stl",
        "problem/lionstatue_open_badwinding.obj",
        "problem/bunny_trimesh_defects.ply",
        "problem/capsule_degenerate.obj",
        "problem/boolean_overlapping.glb",
    ];
    let mut fracturer = Fracturer::new();
    for file in files {
        let path = dir.join(file);
        if !path.exists() {
            eprintln!("skipping {file}: not found");
            continue;
        }
        let mesh = io::load_merged(&path).unwrap();
        let r = fracture_object(
            &mut fracturer,
            file,
            &mesh,
            &concrete(),
            &placement_at_centre(&mesh),
            &ObjectOptions::default(),
        )
        .unwrap();
        check_set(file, &r.set, &r.report);
        // The winding number of the whole: where closed parts cross each other (the
        // teapot's spout and handle enter its body) the solid is their union, which
        // the fragments follow when the parts were united (`report.union`).
        let wn = WindingNumber::new(&mesh).unwrap();
        let (lo, hi) = mesh.bounds().unwrap();
        let pad = (hi - lo) * 0.01;
        let (v, e) = solid_volume_by_sampling(&wn, (lo - pad, hi + pad), 1_000_000, 11);
        let var = e * e;
        let err = var.sqrt();
        let total = r.set.total_volume();
        let rel = (total - v).abs() / v;
        eprintln!(
            "{file}: path {:?}, fragments {total:.6e}, winding solid {v:.6e} ± {err:.1e}, \
             relative difference {rel:.2e}; union {:?} ({:?}); parts {:?}; holes {} filled, \
             {:?} open",
            r.report.path,
            r.report.union,
            r.report.union_skipped,
            r.report.parts,
            r.report.repair.as_ref().map_or(0, |x| x.holes_filled),
            r.report.repair.as_ref().map(|x| x.holes_left_open),
        );
        assert!(
            (total - v).abs() <= 1e-3 * v + 3.0 * err,
            "{file}: fragments {total} vs winding-number solid {v} ± {err}"
        );
    }
}
