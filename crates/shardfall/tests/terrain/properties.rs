//! Property tests over random terrains (jittered grids with random diagonals and heights,
//! split into tiles) and random craters: the profile bound, no new open edge across all
//! tiles, the budget, and the lip clamp hold for every case.

use glam::DVec3;
use proptest::prelude::*;
use shardfall::mesh::Mesh;
use shardfall::terrain::{CraterOptions, Ground, GroundOptions};

use crate::support::*;

/// A random height field sampled on a grid, cut into `tiles_x` tiles along x.
fn terrain(seed: u64, n: i64, cell: f64, tiles_x: i64) -> Vec<Mesh> {
    let s = seed as f64;
    let height = move |x: f64, z: f64| {
        4.0 * ((x * 0.031 + s).sin() * (z * 0.027 - s * 0.7).cos())
            + 0.5 * ((x + z) * 0.2 + s).sin()
    };
    let flip = move |i: i64, j: i64| (i * 31 + j * 17 + seed as i64) % 3 == 0;
    let step = n / tiles_x;
    (0..tiles_x)
        .map(|t| {
            let i1 = if t == tiles_x - 1 { n } else { (t + 1) * step };
            grid_tile((t * step, i1), (0, n), cell, &height, &flip)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_craters_on_random_tiled_terrain(
        seed in 0u64..1000,
        cell in 2.0f64..40.0,
        tiles_x in 1i64..4,
        fx in 0.1f64..0.9,
        fz in 0.1f64..0.9,
        r in 0.5f64..15.0,
        extra_budget in prop::option::of(0usize..400),
    ) {
        let n = 12;
        let tiles = terrain(seed, n, cell, tiles_x);
        let before = merged(&tiles);
        let sizes: Vec<usize> = tiles.iter().map(|t| t.positions.len()).collect();
        let extent = n as f64 * cell;
        let centre = DVec3::new(fx * extent, 0.0, fz * extent);
        let mut options = CraterOptions::default();
        if let Some(extra) = extra_budget {
            options = options.with_max_vertices(sizes.iter().max().unwrap() + extra);
        }
        let mut ground = Ground::from_meshes(tiles, &GroundOptions::default()).unwrap();
        let out = ground.crater(centre, r, &options).unwrap();
        for t in ground.tiles() {
            prop_assert!(t.mesh.positions.len() <= options.max_vertices);
            prop_assert!(t.displacement.iter().all(|d| *d <= options.profile.lip_clamp(r) + 1e-12));
        }
        let after = merged(&ground.tiles().iter().map(|t| t.mesh.clone()).collect::<Vec<_>>());
        assert_no_new_open_edges(&before, &after, 1e-9);
        // The Lipschitz bound holds whatever the budget allowed.
        check_profile(&before, &after, centre, r, &options.profile);
        if !out.budget_reached {
            let longest = longest_edge_near(&after, centre, options.profile.lip_radius(r));
            prop_assert!(longest <= r * options.max_edge_fraction * (1.0 + 1e-9));
            prop_assert!(out.vertices_in_radius >= out.vertices_required);
        }
    }
}
