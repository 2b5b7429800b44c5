//! Union of crossing closed components (`repair::union`): the result is closed, outward,
//! and encloses the union's volume (exactly for boxes, by the winding number's sampling
//! for curved parts); degenerate contacts give a typed error.

use glam::{DQuat, DVec3};
use proptest::prelude::*;
use shardfall::mesh::{primitives, Mesh};
use shardfall::repair::union::{union_crossing_components, UnionError};
use shardfall::winding::{solid_volume_by_sampling, WindingNumber};
use shardfall_testkit::{check_closed_manifold, check_oriented_outward, volume};

/// Meshes appended, with the component of every triangle.
fn parts(meshes: &[Mesh]) -> (Mesh, Vec<u32>) {
    let mut all = meshes[0].clone();
    let mut comps = vec![0u32; meshes[0].triangle_count()];
    for (i, m) in meshes.iter().enumerate().skip(1) {
        all.append(m);
        comps.extend(std::iter::repeat_n(i as u32, m.triangle_count()));
    }
    (all, comps)
}

fn transformed(mut m: Mesh, rotation: DQuat, offset: DVec3) -> Mesh {
    for p in &mut m.positions {
        *p = rotation * *p + offset;
    }
    m
}

fn check(mesh: &Mesh) {
    check_closed_manifold(mesh).unwrap();
    check_oriented_outward(mesh).unwrap();
}

#[test]
fn two_crossing_boxes_give_the_union_exactly() {
    let a = primitives::box_at(DVec3::ZERO, DVec3::splat(2.0));
    let b = primitives::box_at(DVec3::new(1.0, 0.7, 0.4), DVec3::new(3.0, 2.9, 2.6));
    let (m, comps) = parts(&[a, b]);
    let u = union_crossing_components(&m, &comps)
        .unwrap()
        .expect("they cross");
    check(&u.mesh);
    // 8 + 9.68 − the overlap 1 × 1.3 × 1.6.
    let v = volume(&u.mesh);
    assert!((v - 15.6).abs() < 1e-9, "{v}");
    assert!(u.report.crossing_pairs > 0 && u.report.triangles_split > 0);
    assert!(u.report.triangles_dropped > 0);
    assert_eq!(u.report.components, 2);
}

#[test]
fn a_part_inside_another_is_dropped_and_disjoint_parts_are_left_alone() {
    let outer = primitives::box_at(DVec3::ZERO, DVec3::splat(4.0));
    let inner = transformed(
        primitives::icosphere(2, 1.0),
        DQuat::IDENTITY,
        DVec3::splat(2.0),
    );
    let (m, comps) = parts(&[outer.clone(), inner]);
    let u = union_crossing_components(&m, &comps)
        .unwrap()
        .expect("nested");
    assert_eq!(u.report.components_inside, 1);
    assert_eq!(u.mesh.triangle_count(), outer.triangle_count());
    assert!((volume(&u.mesh) - 64.0).abs() < 1e-9);

    let far = primitives::box_at(DVec3::splat(10.0), DVec3::splat(11.0));
    let (m, comps) = parts(&[outer, far]);
    assert!(union_crossing_components(&m, &comps).unwrap().is_none());
}

#[test]
fn coplanar_contact_is_put_in_general_position() {
    // A box inside another, sharing the plane x = 2 over a patch: coplanar faces, so each
    // part is moved by a tiny offset and the union is the outer box.
    let a = primitives::box_at(DVec3::ZERO, DVec3::splat(2.0));
    let b = primitives::box_at(DVec3::new(1.0, 0.5, 0.5), DVec3::new(2.0, 1.5, 1.5));
    let (m, comps) = parts(&[a, b]);
    let u = union_crossing_components(&m, &comps)
        .unwrap()
        .expect("united");
    check(&u.mesh);
    assert!(u.report.perturbation > 0.0, "{:?}", u.report);
    // The offsets move the parts by 1e-6 of the size at most 1e-4; the union differs
    // from the outer box by the slab the inner one pokes out.
    assert!((volume(&u.mesh) - 8.0).abs() < 1e-3, "{}", volume(&u.mesh));
}

#[test]
fn bad_calls_give_typed_errors() {
    let a = primitives::box_at(DVec3::ZERO, DVec3::splat(2.0));
    let b = primitives::box_at(DVec3::new(1.0, 0.7, 0.4), DVec3::new(3.0, 2.9, 2.6));
    let (m, comps) = parts(&[a, b]);
    assert!(matches!(
        union_crossing_components(&m, &comps[1..]),
        Err(UnionError::ComponentCount { .. })
    ));
    // A hollow box (its inner wall a cavity, negative) crossed by another part.
    let outer = primitives::box_at(DVec3::ZERO, DVec3::splat(4.0));
    let mut cavity = primitives::box_at(DVec3::splat(1.0), DVec3::splat(3.0));
    for t in &mut cavity.indices {
        t.swap(1, 2);
    }
    let poke = primitives::box_at(DVec3::new(3.3, 1.1, 1.2), DVec3::new(5.0, 2.1, 2.3));
    let (m, comps) = parts(&[outer, cavity, poke]);
    assert!(matches!(
        union_crossing_components(&m, &comps),
        Err(UnionError::Degenerate(_))
    ));
}

#[test]
fn three_crossing_spheres_match_the_winding_number_of_the_whole() {
    let r = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, 0.7, 0.1);
    let spheres = [
        transformed(primitives::icosphere(3, 1.0), r, DVec3::ZERO),
        transformed(
            primitives::icosphere(3, 0.8),
            r.inverse(),
            DVec3::new(1.1, 0.13, 0.07),
        ),
        transformed(
            primitives::icosphere(3, 0.6),
            r * r,
            DVec3::new(0.4, 0.9, -0.31),
        ),
    ];
    let (m, comps) = parts(&spheres);
    let u = union_crossing_components(&m, &comps)
        .unwrap()
        .expect("they cross");
    check(&u.mesh);
    let wn = WindingNumber::new(&m).unwrap();
    let (lo, hi) = m.bounds().unwrap();
    let (v, err) = solid_volume_by_sampling(&wn, (lo, hi), 400_000, 3);
    let got = volume(&u.mesh);
    assert!(
        (got - v).abs() < 1e-3 * v + 3.0 * err,
        "{got} vs {v} ± {err}"
    );
    // Well below the sum of the parts (the overlaps count once).
    let sum: f64 = spheres.iter().map(volume).sum();
    assert!(got < sum - 0.1, "{got} vs {sum}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Two spheres at random offsets and rotations: the union is a typed error or a
    /// closed, outward mesh whose volume is between the larger part and the sum, and
    /// matches the winding number of the pair.
    #[test]
    fn prop_two_spheres_unite(
        dx in -1.6f64..1.6, dy in -1.6f64..1.6, dz in -1.6f64..1.6,
        ax in 0.0f64..3.0, ay in 0.0f64..3.0, r2 in 0.3f64..1.2,
    ) {
        let a = primitives::icosphere(2, 1.0);
        let b = transformed(
            primitives::icosphere(2, r2),
            DQuat::from_euler(glam::EulerRot::XYZ, ax, ay, 0.0),
            DVec3::new(dx, dy, dz),
        );
        let (va, vb) = (volume(&a), volume(&b));
        let (m, comps) = parts(&[a, b]);
        match union_crossing_components(&m, &comps) {
            Ok(Some(u)) => {
                check(&u.mesh);
                let v = volume(&u.mesh);
                prop_assert!(v <= va + vb + 1e-9 && v >= va.max(vb) - 1e-9, "{v}");
                let wn = WindingNumber::new(&m).unwrap();
                let (lo, hi) = m.bounds().unwrap();
                let (s, err) = solid_volume_by_sampling(&wn, (lo, hi), 100_000, 5);
                prop_assert!((v - s).abs() < 2e-3 * s + 4.0 * err, "{v} vs {s} ± {err}");
            }
            Ok(None) => {
                // Boxes apart: nothing to do.
            }
            Err(UnionError::Degenerate(_)) => {}
            Err(e) => prop_assert!(false, "{e}"),
        }
    }
}
