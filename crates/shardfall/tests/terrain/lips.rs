//! Lips of overlapping craters do not add up: a vertex's rise above the undisturbed
//! ground never exceeds the clamp of the largest crater whose lip reaches it, and a later
//! bowl lowers whatever is there.

use glam::DVec3;
use shardfall::terrain::{CraterOptions, Ground, GroundOptions};

use crate::support::*;

fn max_clamp(p: DVec3, craters: &[(DVec3, f64)], options: &CraterOptions) -> f64 {
    craters
        .iter()
        .filter(|(c, r)| h2(p).distance(h2(*c)) < options.profile.lip_radius(*r))
        .map(|(_, r)| options.profile.lip_clamp(*r))
        .fold(0.0, f64::max)
}

#[test]
fn overlapping_lips_stay_clamped() {
    let mesh = grid_tile((0, 20), (0, 20), 5.0, &hills, &checker);
    let ground0: Vec<f64> = mesh.positions.iter().map(|p| p.y).collect();
    let mut ground = Ground::from_meshes(vec![mesh], &GroundOptions::default()).unwrap();
    let options = CraterOptions::default();
    // Two craters whose lips overlap fully along a band (centres 2.2 r apart), then a
    // third small one on the band.
    let craters = [
        (DVec3::new(40.0, 0.0, 50.0), 10.0),
        (DVec3::new(62.0, 0.0, 50.0), 10.0),
        (DVec3::new(51.0, 0.0, 50.0), 0.5),
    ];
    for (c, r) in craters {
        ground.crater(c, r, &options).unwrap();
    }
    let tile = &ground.tiles()[0];
    let mut on_band = 0;
    for (v, p) in tile.mesh.positions.iter().enumerate() {
        let rise = tile.displacement[v];
        let clamp = max_clamp(*p, &craters, &options);
        assert!(
            rise <= clamp + 1e-12,
            "vertex {v} rises {rise} > clamp {clamp}"
        );
        if v < ground0.len() {
            assert!(
                (p.y - ground0[v] - rise).abs() < 1e-9,
                "state out of step at {v}"
            );
        }
        // Where both big lips reach, the naive sum of lips would exceed the clamp.
        let lip = |c: DVec3| options.profile.lip(10.0, h2(*p).distance(h2(c)));
        if lip(craters[0].0) + lip(craters[1].0) > 0.75 + 1e-6 {
            on_band += 1;
            assert!(rise <= 0.75 + 1e-12);
        }
    }
    assert!(
        on_band > 10,
        "the test must exercise overlapping lips ({on_band})"
    );
}

#[test]
fn a_later_bowl_lowers_a_lip() {
    let mesh = grid_tile((0, 20), (0, 20), 5.0, &flat, &no_flip);
    let mut ground = Ground::from_meshes(vec![mesh], &GroundOptions::default()).unwrap();
    let options = CraterOptions::default();
    ground
        .crater(DVec3::new(50.0, 0.0, 50.0), 10.0, &options)
        .unwrap();
    // A point on the first lip's plateau, then a crater centred there.
    let at = DVec3::new(61.25, 0.0, 50.0);
    ground.crater(at, 3.0, &options).unwrap();
    let tile = &ground.tiles()[0];
    let centre = tile
        .mesh
        .positions
        .iter()
        .position(|p| h2(*p).distance(h2(at)) < 1e-9)
        .expect("a vertex at the second centre");
    // It was on the 0.75 m plateau, then lowered by the full depth 3 m.
    assert!((tile.mesh.positions[centre].y - (0.75 - 3.0)).abs() < 1e-9);
}
