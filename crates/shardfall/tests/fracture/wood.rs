//! Wood: closed, conforming fragments for wood patterns with the grain along any axis.
//!
//! A column's side plane borders all three pieces of the neighbouring column, split at
//! other heights, so the cell faces meet in T-junctions; the cutter must make the complex
//! conforming, or neighbouring fragments would not share their cut vertices. The crack
//! check of [`check_set`] (shared-cap outlines identical edge for edge) catches that.

use super::properties::{arb_solid, Solid};
use super::support::{cases, centre_and_diagonal, check_set, fracture};
use glam::DVec3;
use proptest::prelude::*;
use shardfall::prelude::*;

fn grain_from(a: [f64; 2]) -> DVec3 {
    let z = 2.0 * a[0] - 1.0;
    let phi = std::f64::consts::TAU * a[1];
    let r = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Pieces at different levels of neighbouring columns that share cap area: the faces
/// that only exist because of a T-junction.
fn t_junction_bonds(set: &FragmentSet) -> usize {
    set.bonds
        .iter()
        .filter(|b| {
            let (ca, cb) = (
                set.fragments[b.a as usize].cell,
                set.fragments[b.b as usize].cell,
            );
            ca / 3 != cb / 3 && ca % 3 != cb % 3
        })
        .count()
}

#[test]
fn wood_box_along_its_axis_resolves_t_junctions() {
    let mesh = Solid::BoxAt(DVec3::new(-0.6, -0.6, -2.0), DVec3::new(1.2, 1.2, 4.0)).mesh();
    let pattern = Pattern::wood(30, 5).unwrap();
    let placement = Placement::with_grain(5, DVec3::new(0.01, -0.02, 0.03), 0.7, DVec3::Z);
    let set = fracture("wood box", &mesh, &pattern, &placement).unwrap();
    check_set(&mesh, &pattern, &placement, &set).unwrap();
    assert!(
        t_junction_bonds(&set) > 0,
        "no bond across a T-junction: the case is not exercised"
    );
}

#[test]
fn wood_many_seeds_and_axes() {
    let mesh = Solid::Icosphere(3, 1.0).mesh();
    let mut t_junctions = 0;
    for seed in 0..6u64 {
        let axis = grain_from([0.13 * seed as f64 % 1.0, 0.37 * seed as f64 % 1.0]);
        let pattern = Pattern::wood(12 + 9 * seed as usize, seed).unwrap();
        let placement = Placement::with_grain(seed, DVec3::new(0.1, 0.0, -0.05), 0.8, axis);
        let set = fracture("wood sphere", &mesh, &pattern, &placement).unwrap();
        check_set(&mesh, &pattern, &placement, &set)
            .unwrap_or_else(|e| panic!("seed {seed}, axis {axis}: {e}"));
        t_junctions += t_junction_bonds(&set);
    }
    assert!(t_junctions > 0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn wood_fragments_are_closed_and_conform(
        solid in arb_solid(),
        cells in 1usize..=60,
        seed in any::<u64>(),
        offset in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        log_radius in super::properties::LOG_RADIUS,
        axis in [0.0f64..1.0, 0.0f64..1.0],
    ) {
        let mesh = solid.mesh();
        let (c, diag) = centre_and_diagonal(&mesh);
        let at = c + DVec3::new(offset.0, offset.1, offset.2) * 0.75 * diag;
        let pattern = Pattern::wood(cells, seed).unwrap();
        let placement = Placement::with_grain(seed, at, diag * 10f64.powf(log_radius), grain_from(axis));
        let set = fracture("wood", &mesh, &pattern, &placement).map_err(TestCaseError::fail)?;
        check_set(&mesh, &pattern, &placement, &set).map_err(TestCaseError::fail)?;
    }
}
