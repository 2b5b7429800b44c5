//! Winding numbers: what [`WindingNumber`](shardfall::winding::WindingNumber) promises.
//!
//! The invariant: the exact winding number of a closed, outward mesh is 1 inside and 0
//! outside (to 1e-6); the fast one agrees with the exact one within [`FAST_TOL`]
//! everywhere (the documented far-field error for β = 2, order 2); on open meshes the
//! value is the complement of what the hole would add (½ on a planar hole); reversing
//! every triangle negates it; nothing is ever NaN, also on vertices, edges and faces and
//! with degenerate triangles. The sampled solid volume agrees with the mesh volume
//! within its standard error.
//!
//! Index: closed meshes; open meshes; soups and degenerate input; orientation; errors and
//! determinism; sampling volume; property tests (random points, random soups); the real
//! bunny scan with holes (skipped when `../shared/data` is absent).

use glam::DVec3;
use proptest::prelude::*;
use shardfall::math::rng::Rng;
use shardfall::mesh::{primitives, Mesh};
use shardfall::winding::{solid_volume_by_sampling, WindingError, WindingNumber, WindingOptions};
use shardfall_testkit::{fixtures, require_data};

/// Largest |fast − exact| allowed with the default options (β = 2, order 3), as
/// documented on `WindingNumber`. The measured maxima are printed by the tests (run with
/// `--nocapture`): about 1e-3 on the bunny scan and the open sphere, up to 3e-3 at
/// points just inside a closed icosphere.
const FAST_TOL: f64 = 5e-3;

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Random points in the box `lo..hi`.
fn points(seed: u64, n: usize, lo: DVec3, hi: DVec3) -> Vec<DVec3> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            DVec3::new(
                rng.range(lo.x, hi.x),
                rng.range(lo.y, hi.y),
                rng.range(lo.z, hi.z),
            )
        })
        .collect()
}

/// Max |fast − exact| over `pts`; asserts both are finite.
fn max_fast_error(wn: &WindingNumber, pts: &[DVec3]) -> f64 {
    let fast = wn.at_many(pts);
    let mut worst: f64 = 0.0;
    for (p, f) in pts.iter().zip(&fast) {
        let e = wn.exact_at(*p);
        assert!(f.is_finite() && e.is_finite(), "NaN at {p}");
        worst = worst.max((f - e).abs());
    }
    worst
}

fn reversed(mesh: &Mesh) -> Mesh {
    let mut m = mesh.clone();
    m.indices.iter_mut().for_each(|t| t.swap(1, 2));
    m
}

/// Every triangle with its own three vertices (no sharing): a soup of the same surface.
fn soup_of(mesh: &Mesh) -> Mesh {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for t in 0..mesh.triangle_count() {
        let base = positions.len() as u32;
        positions.extend(mesh.triangle(t));
        indices.push([base, base + 1, base + 2]);
    }
    Mesh::new(positions, indices)
}

/// An icosphere (radius 1) with the triangles above `z = 0.7` removed and the hole's
/// boundary vertices moved onto the plane `z = 0.7`, so the hole is a planar polygon.
/// Returns the open mesh and the removed cap (also with its boundary on the plane).
fn sphere_with_planar_hole(subdivisions: u32) -> (Mesh, Mesh) {
    let sphere = primitives::icosphere(subdivisions, 1.0);
    let h = 0.7;
    let mut open = sphere.clone();
    let mut cap = sphere.clone();
    let removed: Vec<bool> = (0..sphere.triangle_count())
        .map(|t| {
            let [a, b, c] = sphere.triangle(t);
            (a.z + b.z + c.z) / 3.0 > h
        })
        .collect();
    let mut on_boundary = vec![false; sphere.positions.len()];
    let mut kept_uses = vec![false; sphere.positions.len()];
    let mut removed_uses = vec![false; sphere.positions.len()];
    for (t, tri) in sphere.indices.iter().enumerate() {
        for &v in tri {
            if removed[t] {
                removed_uses[v as usize] = true;
            } else {
                kept_uses[v as usize] = true;
            }
        }
    }
    for v in 0..on_boundary.len() {
        on_boundary[v] = kept_uses[v] && removed_uses[v];
    }
    for m in [&mut open, &mut cap] {
        for (v, p) in m.positions.iter_mut().enumerate() {
            if on_boundary[v] {
                p.z = h;
            }
        }
    }
    let keep = |m: &mut Mesh, want_removed: bool| {
        let idx: Vec<[u32; 3]> = m
            .indices
            .iter()
            .zip(&removed)
            .filter(|(_, &r)| r == want_removed)
            .map(|(t, _)| *t)
            .collect();
        m.surfaces.truncate(idx.len());
        m.indices = idx;
    };
    keep(&mut open, false);
    keep(&mut cap, true);
    (open, cap)
}

// --- closed meshes -------------------------------------------------------------------

#[test]
fn closed_meshes_are_one_inside_and_zero_outside() {
    let mut worst: f64 = 0.0;
    for (name, mesh, inner, outer) in [
        ("icosphere", primitives::icosphere(4, 1.0), 0.95, 1.05),
        ("cube", fixtures::unit_cube(), 0.0, 0.0),
        ("torus", fixtures::torus(0.25, 1.0, 24, 48), 0.0, 0.0),
    ] {
        let wn = WindingNumber::new(&mesh).unwrap();
        let (lo, hi) = mesh.bounds().unwrap();
        let pad = (hi - lo) * 0.5;
        for p in points(1, 400, lo - pad, hi + pad) {
            // Classify by geometry, away from the surface.
            let expected = match name {
                "icosphere" if p.length() < inner => Some(1.0),
                "icosphere" if p.length() > outer => Some(0.0),
                "cube" => {
                    let c = p.abs().max_element();
                    (c < 0.49).then_some(1.0).or((c > 0.51).then_some(0.0))
                }
                "torus" => {
                    let ring = (DVec3::new(p.x, 0.0, p.z).length() - 1.0).hypot(p.y);
                    let alt = (DVec3::new(p.x, p.y, 0.0).length() - 1.0).hypot(p.z);
                    // The fixture's axis is not assumed: take the one the mesh matches.
                    let (lo, hi) = mesh.bounds().unwrap();
                    let d = if (hi.y - lo.y) < (hi.z - lo.z) {
                        ring
                    } else {
                        alt
                    };
                    (d < 0.23).then_some(1.0).or((d > 0.27).then_some(0.0))
                }
                _ => None,
            };
            let Some(expected) = expected else { continue };
            let exact = wn.exact_at(p);
            assert!(
                (exact - expected).abs() < 1e-6,
                "{name}: exact {exact} at {p}, want {expected}"
            );
            let fast = wn.at(p);
            assert!(
                (fast - expected).abs() < FAST_TOL,
                "{name}: fast {fast} at {p}, want {expected}"
            );
            assert_eq!(wn.inside(p), expected == 1.0, "{name} at {p}");
            worst = worst.max((fast - exact).abs());
        }
    }
    eprintln!("closed meshes: max |fast - exact| = {worst:.2e}");
}

#[test]
fn values_on_vertices_edges_and_faces_are_finite_and_principal() {
    let cube = primitives::box_at(DVec3::ZERO, DVec3::ONE);
    let wn = WindingNumber::new(&cube).unwrap();
    // Exactly on a face (the face plane holds the point exactly): the principal value ½.
    for p in [
        DVec3::new(0.5, 0.5, 0.0),
        DVec3::new(0.25, 1.0, 0.6),
        DVec3::new(1.0, 0.3, 0.3),
    ] {
        assert!(
            (wn.exact_at(p) - 0.5).abs() < 1e-12,
            "face {p}: {}",
            wn.exact_at(p)
        );
        assert!((wn.at(p) - 0.5).abs() < 1e-12, "face {p}: {}", wn.at(p));
    }
    // On an edge of the cube: the interior dihedral fraction ¼; on a corner ⅛.
    let edge = DVec3::new(0.5, 0.0, 0.0);
    assert!(
        (wn.exact_at(edge) - 0.25).abs() < 1e-12,
        "{}",
        wn.exact_at(edge)
    );
    let corner = DVec3::ZERO;
    assert!(
        (wn.exact_at(corner) - 0.125).abs() < 1e-12,
        "{}",
        wn.exact_at(corner)
    );
    // Every vertex, edge midpoint and face centroid of a curved mesh: finite.
    let sphere = primitives::icosphere(3, 1.0);
    let wn = WindingNumber::new(&sphere).unwrap();
    for t in 0..sphere.triangle_count() {
        let [a, b, c] = sphere.triangle(t);
        for p in [a, (a + b) * 0.5, (a + b + c) / 3.0] {
            let (f, e) = (wn.at(p), wn.exact_at(p));
            assert!(f.is_finite() && e.is_finite());
            assert!((-0.01..=1.01).contains(&e), "{e} at {p}");
        }
    }
}

// --- open meshes ---------------------------------------------------------------------

#[test]
fn open_sphere_is_the_closed_one_minus_its_hole() {
    let (open, cap) = sphere_with_planar_hole(4);
    let wn = WindingNumber::new(&open).unwrap();
    let wcap = WindingNumber::new(&cap).unwrap();
    // Inside: 1 minus what the missing cap would add, so still "inside".
    for p in points(2, 300, DVec3::splat(-0.6), DVec3::splat(0.6)) {
        if p.length() > 0.6 {
            continue;
        }
        let e = wn.exact_at(p);
        assert!((e + wcap.exact_at(p) - 1.0).abs() < 1e-9, "{e} at {p}");
        assert!(e > 0.6 && wn.inside(p), "{e} at {p}");
        assert!((wn.at(p) - e).abs() < FAST_TOL);
    }
    // On the hole's planar polygon: exactly ½ (the closing disk would add 0 in its plane).
    let mut rng = Rng::new(3);
    for _ in 0..100 {
        let d = rng.in_unit_disc() * 0.5;
        let p = DVec3::new(d.x, d.y, 0.7);
        let e = wn.exact_at(p);
        assert!((e - 0.5).abs() < 1e-9, "{e} at {p}");
        assert!((wn.at(p) - 0.5).abs() < FAST_TOL, "{} at {p}", wn.at(p));
    }
    // Far above the hole: outside.
    assert!(wn.exact_at(DVec3::new(0.0, 0.0, 3.0)).abs() < 0.1);
    assert!(!wn.inside(DVec3::new(0.0, 0.0, 3.0)));
}

#[test]
fn a_box_without_its_floor_still_has_an_inside() {
    // A building without a floor: five faces of the unit cube.
    let mut house = primitives::box_at(DVec3::ZERO, DVec3::ONE);
    let keep: Vec<[u32; 3]> = (0..house.triangle_count())
        .filter(|&t| house.triangle(t).iter().any(|p| p.y > 0.0))
        .map(|t| house.indices[t])
        .collect();
    assert_eq!(keep.len(), 10);
    house.indices = keep;
    house.surfaces.truncate(10);
    let wn = WindingNumber::new(&house).unwrap();
    assert!(wn.inside(DVec3::new(0.5, 0.5, 0.5)));
    assert!(wn.inside(DVec3::new(0.5, 0.1, 0.5)));
    assert!(!wn.inside(DVec3::new(0.5, -0.1, 0.5)));
    assert!((wn.exact_at(DVec3::new(0.5, 0.0, 0.5)) - 0.5).abs() < 1e-12);
}

// --- soups and degenerate input ------------------------------------------------------

#[test]
fn a_soup_of_a_closed_mesh_has_the_same_winding_number() {
    let sphere = primitives::icosphere(3, 1.0);
    let a = WindingNumber::new(&sphere).unwrap();
    let b = WindingNumber::new(&soup_of(&sphere)).unwrap();
    for p in points(4, 300, DVec3::splat(-1.5), DVec3::splat(1.5)) {
        assert!((a.exact_at(p) - b.exact_at(p)).abs() < 1e-12);
        assert!((a.at(p) - b.at(p)).abs() < 1e-12);
    }
}

#[test]
fn degenerate_triangles_contribute_nothing() {
    let cube = fixtures::unit_cube();
    let mut bad = cube.clone();
    let n = bad.positions.len() as u32;
    // Repeated index, coincident corners, collinear corners, and a far-away sliver.
    bad.positions.extend([
        DVec3::new(0.5, 0.5, 0.5),
        DVec3::new(0.5, 0.5, 0.5),
        DVec3::new(0.2, 0.2, 0.2),
        DVec3::new(0.4, 0.4, 0.4),
        DVec3::new(0.8, 0.8, 0.8),
    ]);
    bad.indices
        .extend([[0, 0, 1], [n, n + 1, 2], [n + 2, n + 3, n + 4]]);
    bad.surfaces.resize(bad.indices.len(), bad.surfaces[0]);
    let a = WindingNumber::new(&cube).unwrap();
    let b = WindingNumber::new(&bad).unwrap();
    assert_eq!(b.triangle_count(), 12);
    for p in points(5, 200, DVec3::splat(-0.5), DVec3::splat(1.5))
        .into_iter()
        .chain([
            DVec3::splat(0.5),
            DVec3::splat(0.3),
            DVec3::new(0.0, 0.0, 1.0),
        ])
    {
        assert_eq!(a.exact_at(p), b.exact_at(p), "{p}");
    }
    // A mesh of nothing but degenerate triangles: 0 everywhere, not an error.
    let mut only = Mesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0], vec![[0, 1, 2]]);
    only.positions[2] = DVec3::X * 2.0;
    let wn = WindingNumber::new(&only).unwrap();
    assert_eq!(wn.at(DVec3::ONE), 0.0);
    assert_eq!(wn.exact_at(DVec3::X), 0.0);
}

// --- orientation ---------------------------------------------------------------------

#[test]
fn reversing_every_triangle_negates_the_winding_number() {
    let (open, _) = sphere_with_planar_hole(3);
    for mesh in [primitives::icosphere(3, 1.0), open] {
        let a = WindingNumber::new(&mesh).unwrap();
        let b = WindingNumber::new(&reversed(&mesh)).unwrap();
        for p in points(6, 300, DVec3::splat(-2.0), DVec3::splat(2.0)) {
            assert!((a.exact_at(p) + b.exact_at(p)).abs() < 1e-12);
            // Not to rounding: the reversed corners give centroids that differ in the last
            // bit, which can move a node across the β threshold.
            assert!((a.at(p) + b.at(p)).abs() < FAST_TOL);
        }
    }
}

// --- errors and determinism ----------------------------------------------------------

#[test]
fn bad_input_is_a_typed_error() {
    let cube = fixtures::unit_cube();
    for beta in [1.0, 0.5, f64::NAN, f64::INFINITY] {
        let r = WindingNumber::with_options(&cube, WindingOptions::default().with_beta(beta));
        assert!(matches!(r, Err(WindingError::InvalidBeta(_))), "{beta}");
    }
    for order in [0, 4] {
        let r = WindingNumber::with_options(&cube, WindingOptions::default().with_order(order));
        assert!(matches!(r, Err(WindingError::InvalidOrder(_))));
    }
    let mut nan = cube.clone();
    nan.positions[3].y = f64::NAN;
    assert!(matches!(
        WindingNumber::new(&nan),
        Err(WindingError::Mesh(_))
    ));
    assert!(matches!(
        WindingNumber::new(&Mesh::default()),
        Err(WindingError::Mesh(_))
    ));
    // NaN queries give NaN or a number but never panic.
    let wn = WindingNumber::new(&cube).unwrap();
    let _ = wn.at(DVec3::NAN);
}

#[test]
fn builds_are_deterministic_and_order_one_is_coarser() {
    let (open, _) = sphere_with_planar_hole(4);
    let a = WindingNumber::new(&open).unwrap();
    let b = WindingNumber::new(&open).unwrap();
    let pts = points(7, 500, DVec3::splat(-3.0), DVec3::splat(3.0));
    let (fa, fb) = (a.at_many(&pts), b.at_many(&pts));
    assert!(fa.iter().zip(&fb).all(|(x, y)| x.to_bits() == y.to_bits()));
    let order =
        |k| WindingNumber::with_options(&open, WindingOptions::default().with_order(k)).unwrap();
    let (e3, e2, e1) = (
        max_fast_error(&a, &pts),
        max_fast_error(&order(2), &pts),
        max_fast_error(&order(1), &pts),
    );
    eprintln!("open sphere: max error order 3 {e3:.2e}, order 2 {e2:.2e}, order 1 {e1:.2e}");
    assert!(e3 < e2 && e3 < e1);
    // A larger beta is more accurate.
    let b4 = WindingNumber::with_options(&open, WindingOptions::default().with_beta(4.0)).unwrap();
    let e = max_fast_error(&b4, &pts);
    eprintln!("open sphere: max error order 3, beta 4: {e:.2e}");
    assert!(e <= e3);
}

// --- sampling volume -----------------------------------------------------------------

#[test]
fn sampled_volume_matches_the_mesh_volume() {
    for (name, mesh) in [
        ("icosphere", primitives::icosphere(4, 1.0)),
        ("torus", fixtures::torus(0.25, 1.0, 24, 48)),
        ("l_shape", fixtures::l_shape()),
    ] {
        let wn = WindingNumber::new(&mesh).unwrap();
        let (lo, hi) = mesh.bounds().unwrap();
        let pad = (hi - lo) * 0.05;
        let (v, err) = solid_volume_by_sampling(&wn, (lo - pad, hi + pad), 200_000, 11);
        let truth = mesh.signed_volume();
        eprintln!("{name}: sampled {v:.6} ± {err:.1e}, mesh {truth:.6}");
        assert!(err > 0.0 && err < 5e-3 * truth, "{name}: error {err}");
        assert!(
            (v - truth).abs() < 4.0 * err,
            "{name}: {v} vs {truth} ± {err}"
        );
    }
    // Degenerate boxes give (0, 0).
    let wn = WindingNumber::new(&fixtures::unit_cube()).unwrap();
    assert_eq!(
        solid_volume_by_sampling(&wn, (DVec3::ONE, DVec3::ZERO), 100, 1),
        (0.0, 0.0)
    );
    assert_eq!(
        solid_volume_by_sampling(&wn, (DVec3::ZERO, DVec3::ONE), 0, 1),
        (0.0, 0.0)
    );
}

#[test]
fn sampled_volume_of_an_open_mesh_is_the_winding_solid() {
    // The open sphere's solid by winding number: the sphere below the hole's plane plus
    // the part of the cap region where the winding number still exceeds ½. With a
    // planar hole, w = ½ exactly on the hole and w > ½ just below it, so the solid is the
    // closed mesh formed by the open mesh and its flat hole: compare with that volume.
    let (open, cap) = sphere_with_planar_hole(4);
    let wn = WindingNumber::new(&open).unwrap();
    let (v, err) =
        solid_volume_by_sampling(&wn, (DVec3::splat(-1.05), DVec3::splat(1.05)), 200_000, 12);
    // Volume of (open ∪ flat disk): the sphere's volume minus the cap's dome above the plane.
    let closed = primitives::icosphere(4, 1.0);
    let mut closed_flat = closed.clone();
    // Move every removed vertex onto the plane: the cap becomes the flat disk.
    for t in 0..cap.triangle_count() {
        for &v in &cap.indices[t] {
            closed_flat.positions[v as usize].z = 0.7;
        }
    }
    let truth = closed_flat.signed_volume();
    eprintln!("open sphere: sampled {v:.6} ± {err:.1e}, flat-closed {truth:.6}");
    assert!((v - truth).abs() < 4.0 * err, "{v} vs {truth} ± {err}");
}

// --- property tests ------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(32), failure_persistence: None, ..ProptestConfig::default() })]

    /// Fast and exact agree within FAST_TOL at random points for open, closed and soup
    /// meshes, for random β in [2, 4].
    #[test]
    fn fast_agrees_with_exact(seed in any::<u64>(), which in 0usize..4, beta in 2.0f64..4.0) {
        let mesh = match which {
            0 => primitives::icosphere(3, 1.0),
            1 => sphere_with_planar_hole(3).0,
            2 => fixtures::torus(0.3, 1.0, 16, 32),
            _ => {
                let mut rng = Rng::new(seed);
                let mut positions = Vec::new();
                let mut indices = Vec::new();
                for t in 0..300u32 {
                    let c = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                    for _ in 0..3 {
                        positions.push(c + rng.in_unit_ball() * 0.2);
                    }
                    indices.push([3 * t, 3 * t + 1, 3 * t + 2]);
                }
                Mesh::new(positions, indices)
            }
        };
        let wn = WindingNumber::with_options(&mesh, WindingOptions::default().with_beta(beta)).unwrap();
        let pts = points(seed, 64, DVec3::splat(-2.0), DVec3::splat(2.0));
        let worst = max_fast_error(&wn, &pts);
        prop_assert!(worst < FAST_TOL, "max error {worst}");
    }
}

// --- real data -----------------------------------------------------------------------

#[test]
fn bunny_scan_with_holes() {
    let Some(path) = require_data("problem/stanford_bunny_scan_holes_69k.obj") else {
        return;
    };
    let mesh = shardfall::mesh::io::load_merged(&path).unwrap();
    let t0 = std::time::Instant::now();
    let wn = WindingNumber::new(&mesh).unwrap();
    let build = t0.elapsed();
    let (lo, hi) = mesh.bounds().unwrap();
    let pad = (hi - lo) * 0.2;
    let pts = points(8, 200, lo - pad, hi + pad);
    let worst = max_fast_error(&wn, &pts);
    // Points on the surface itself (vertices and face centroids).
    let on: Vec<DVec3> = (0..mesh.triangle_count())
        .step_by(997)
        .flat_map(|t| {
            let [a, b, c] = mesh.triangle(t);
            [a, (a + b + c) / 3.0]
        })
        .collect();
    let worst_on = max_fast_error(&wn, &on);
    eprintln!(
        "bunny 69k: build {:.1} ms, max |fast - exact| {worst:.2e} (off surface), {worst_on:.2e} (on)",
        build.as_secs_f64() * 1e3
    );
    assert!(worst < FAST_TOL && worst_on < FAST_TOL);
    // The scan's holes are small: the middle of the bunny is inside, the corners out.
    let centre = (lo + hi) * 0.5;
    assert!(wn.exact_at(centre) > 0.9, "{}", wn.exact_at(centre));
    assert!(!wn.inside(hi + pad));
}
