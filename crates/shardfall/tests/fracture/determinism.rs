//! Determinism: the same mesh, pattern and placement give bit-identical output buffers,
//! whichever `Fracturer` runs them, however often, whatever it cut before (its cached
//! complex), on any thread. One digest is pinned as a regression value.

use super::properties::Solid;
use super::support::{check_set, fracture, options, set_digest};
use glam::DVec3;
use shardfall::mesh::primitives::cuboid;
use shardfall::prelude::*;

fn case() -> (Mesh, Pattern, Placement) {
    let mesh = Solid::Torus(0.35, 10, 16).mesh();
    let pattern = Pattern::concrete(48, 17, SitePacking::Centered { strength: 1.0 }).unwrap();
    let placement = Placement::random(17, DVec3::new(0.7, 0.05, 0.2), 0.9);
    (mesh, pattern, placement)
}

#[test]
fn same_output_across_instances_calls_and_threads() {
    let (mesh, pattern, placement) = case();
    let reference = set_digest(&fracture("first", &mesh, &pattern, &placement).unwrap());

    // Repeated calls on one instance, which reuses its cached complex.
    let mut f = Fracturer::new();
    f.prepare(&pattern).unwrap();
    for call in 0..3 {
        let set = f.fracture(&mesh, &pattern, &placement, &options()).unwrap();
        assert_eq!(set_digest(&set), reference, "call {call} on one instance");
    }
    // After another pattern and another mesh went through the same instance.
    let other = Pattern::wood(20, 3).unwrap();
    f.fracture(&cuboid(DVec3::splat(0.4)), &other, &placement, &options())
        .unwrap();
    let set = f.fracture(&mesh, &pattern, &placement, &options()).unwrap();
    assert_eq!(set_digest(&set), reference, "after another pattern");

    // A clone of the pattern (equal contents, another allocation) hits the same cache.
    let set = f
        .fracture(&mesh, &pattern.clone(), &placement, &options())
        .unwrap();
    assert_eq!(set_digest(&set), reference, "with a cloned pattern");

    // On other threads.
    let digests: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|_| {
                s.spawn(|| set_digest(&fracture("thread", &mesh, &pattern, &placement).unwrap()))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for d in digests {
        assert_eq!(d, reference, "on another thread");
    }
}

/// The density changes mass and inertia, nothing else.
#[test]
fn density_scales_mass_only() {
    let (mesh, pattern, placement) = case();
    let a = fracture("density 1", &mesh, &pattern, &placement).unwrap();
    let b = Fracturer::new()
        .fracture(&mesh, &pattern, &placement, &options().with_density(2500.0))
        .unwrap();
    assert_eq!(a.fragments.len(), b.fragments.len());
    for (fa, fb) in a.fragments.iter().zip(&b.fragments) {
        assert_eq!(fa.mesh, fb.mesh);
        assert_eq!(fa.mass.volume, fb.mass.volume);
        assert!((fb.mass.mass - 2500.0 * fa.mass.volume).abs() <= 1e-12 * fb.mass.mass);
        let (ia, ib) = (
            fa.mass.inertia.to_cols_array(),
            fb.mass.inertia.to_cols_array(),
        );
        let scale = ia.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in ia.iter().zip(&ib) {
            assert!((y - 2500.0 * x).abs() <= 1e-9 * 2500.0 * scale);
        }
    }
    assert_eq!(a.bonds, b.bonds);
}

/// The digest of one fixed fracture of the unit cube.
///
/// A regression value: it changes whenever the cutter's output changes in any bit
/// (positions, triangulation, vertex order, fragment order, bonds, mass properties). When
/// a change to the cutter is intended, check the other tests pass and update the value.
const CUBE_DIGEST: &str = "7eae047af1a885f144419aaeb46ed751cd7d438f64b78ed02ccbab7e976981f9";

#[test]
fn pinned_digest_of_a_cube() {
    let mesh = cuboid(DVec3::splat(0.5));
    let pattern = Pattern::concrete(16, 7, SitePacking::Uniform).unwrap();
    let placement = Placement::random(7, DVec3::new(0.1, 0.0, -0.2), 0.8);
    let set = fracture("cube", &mesh, &pattern, &placement).unwrap();
    check_set(&mesh, &pattern, &placement, &set).unwrap();
    assert_eq!(
        set_digest(&set),
        CUBE_DIGEST,
        "{} fragments",
        set.fragments.len()
    );
}
