//! The deformed surface matches the paper's profile (sampled inside triangles, not only
//! at vertices), and the crater is resolved: no edge near it longer than the target.

use glam::DVec3;
use shardfall::terrain::{CraterOptions, CraterProfile, Ground, GroundOptions};

use crate::support::*;

fn dig(mesh: shardfall::mesh::Mesh, centre: DVec3, r: f64, options: &CraterOptions) {
    let original = mesh.clone();
    let mut ground = Ground::from_meshes(vec![mesh], &GroundOptions::default()).unwrap();
    let outcome = ground.crater(centre, r, options).unwrap();
    assert!(!outcome.budget_reached);
    let after = &ground.tiles()[0].mesh;
    let check = check_profile(&original, after, centre, r, &options.profile);
    assert!(check.samples > 100 && check.bowl_samples > 20, "{check:?}");
    let target = r * options.max_edge_fraction;
    let longest = longest_edge_near(after, centre, options.profile.lip_radius(r));
    assert!(
        longest <= target * (1.0 + 1e-9),
        "edge {longest} > target {target}"
    );
    assert!(outcome.vertices_in_radius >= outcome.vertices_required);
}

#[test]
fn flat_coarse_grid_gets_the_paper_profile() {
    // 20 m cells, an 8 m crater: everything inside comes from refinement.
    let mesh = grid_tile((0, 10), (0, 10), 20.0, &flat, &no_flip);
    dig(
        mesh,
        DVec3::new(101.0, 0.0, 97.0),
        8.0,
        &CraterOptions::default(),
    );
}

#[test]
fn hills_with_a_fine_target_and_a_custom_profile() {
    let mesh = grid_tile((0, 30), (0, 30), 5.0, &hills, &checker);
    let profile = CraterProfile::default()
        .with_depth_ratio(0.5)
        .with_lip_radius_ratio(1.5)
        .with_lip_height_ratio(0.3)
        .with_lip_clamp_ratio(0.8);
    let options = CraterOptions::default()
        .with_profile(profile)
        .with_max_edge_fraction(0.05);
    dig(mesh, DVec3::new(70.0, 0.0, 80.0), 12.0, &options);
}

#[test]
fn the_centre_reaches_full_depth_and_the_lip_its_clamp() {
    let mesh = grid_tile((0, 10), (0, 10), 10.0, &flat, &no_flip);
    let mut ground = Ground::from_meshes(vec![mesh], &GroundOptions::default()).unwrap();
    let options = CraterOptions::default().with_max_edge_fraction(0.02);
    ground
        .crater(DVec3::new(50.0, 0.0, 50.0), 10.0, &options)
        .unwrap();
    let ys = ground.tiles()[0].mesh.positions.iter().map(|p| p.y);
    let (lo, hi) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
    assert!((lo + 10.0).abs() < 1e-9, "deepest {lo}");
    // Clamp: 0.5 × 0.15 × depth = 0.75 m; the lip plateau is wide enough to be hit.
    assert!((hi - 0.75).abs() < 1e-9, "highest {hi}");
}

#[test]
fn profile_values_are_the_papers() {
    let p = CraterProfile::default();
    assert_eq!(p.bowl(4.0, 0.0), 4.0);
    assert!((p.bowl(4.0, 2.0) - 4.0 * (std::f64::consts::FRAC_PI_4).sin()).abs() < 1e-12);
    assert_eq!(p.bowl(4.0, 4.5), 0.0);
    // Lip: 0.15 · 4 · sin(π (d − r) / 0.8), clamped at 0.3.
    assert!((p.lip(4.0, 4.1) - 0.6 * (std::f64::consts::PI * 0.125).sin()).abs() < 1e-12);
    assert_eq!(p.lip(4.0, 4.4), 0.3);
    assert_eq!(p.lip(4.0, 4.8), 0.0);
    assert_eq!(p.lip_clamp(4.0), 0.3);
}
