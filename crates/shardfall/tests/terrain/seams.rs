//! A crater spanning several tiles deforms them all, and where tiles share a border the
//! border is split and moved identically on both sides: the union of the tiles gains no
//! open edge (a crack or a T-junction on a seam would be one).

use glam::DVec3;
use shardfall::terrain::{CraterOptions, Ground, GroundOptions};

use crate::support::*;

/// Four tiles meeting at node (10, 10), with different diagonals on each side.
fn four_tiles(height: &dyn Fn(f64, f64) -> f64) -> Vec<shardfall::mesh::Mesh> {
    vec![
        grid_tile((0, 10), (0, 10), 12.0, height, &no_flip),
        grid_tile((10, 20), (0, 10), 12.0, height, &checker),
        grid_tile((0, 10), (10, 20), 12.0, height, &checker),
        grid_tile((10, 20), (10, 20), 12.0, height, &|i, j| {
            (i * 7 + j * 3) % 5 < 2
        }),
    ]
}

#[test]
fn a_crater_on_a_four_tile_corner_keeps_every_seam_closed() {
    let tiles = four_tiles(&hills);
    let before = merged(&tiles);
    let mut ground = Ground::from_meshes(tiles, &GroundOptions::default()).unwrap();
    let centre = DVec3::new(121.0, 0.0, 118.5);
    let out = ground
        .crater(centre, 9.0, &CraterOptions::default())
        .unwrap();
    assert_eq!(out.tiles.len(), 4, "{out:?}");
    assert!(out
        .tiles
        .iter()
        .all(|t| t.vertices_moved > 0 && t.vertices_after > t.vertices_before));
    let after = merged(
        &ground
            .tiles()
            .iter()
            .map(|t| t.mesh.clone())
            .collect::<Vec<_>>(),
    );
    assert_no_new_open_edges(&before, &after, 1e-9);
    let check = check_profile(
        &before,
        &after,
        centre,
        9.0,
        &CraterOptions::default().profile,
    );
    assert!(check.samples > 200);
}

#[test]
fn seams_stay_closed_over_many_craters() {
    let tiles = four_tiles(&flat);
    let before = merged(&tiles);
    let mut ground = Ground::from_meshes(tiles, &GroundOptions::default()).unwrap();
    for (k, (x, z, r)) in [
        (120.0, 60.0, 6.0),
        (125.0, 125.0, 14.0),
        (60.0, 121.0, 3.0),
        (119.0, 130.0, 7.5),
    ]
    .into_iter()
    .enumerate()
    {
        ground
            .crater(DVec3::new(x, 5.0, z), r, &CraterOptions::default())
            .unwrap_or_else(|e| panic!("crater {k}: {e}"));
        let after = merged(
            &ground
                .tiles()
                .iter()
                .map(|t| t.mesh.clone())
                .collect::<Vec<_>>(),
        );
        assert_no_new_open_edges(&before, &after, 1e-9);
    }
}

#[test]
fn near_duplicate_seam_vertices_are_welded() {
    // The right tile's border moved by 1e-9 m (photogrammetry seams are not bit-exact).
    let mut tiles = vec![
        grid_tile((0, 10), (0, 10), 12.0, &flat, &no_flip),
        grid_tile((10, 20), (0, 10), 12.0, &flat, &checker),
    ];
    for p in &mut tiles[1].positions {
        if p.x == 120.0 {
            p.z += 1e-9;
        }
    }
    let mut ground = Ground::from_meshes(tiles, &GroundOptions::default()).unwrap();
    ground
        .crater(DVec3::new(120.0, 0.0, 60.0), 8.0, &CraterOptions::default())
        .unwrap();
    let seam = |t: usize| {
        let mut v: Vec<(i64, i64)> = ground.tiles()[t]
            .mesh
            .positions
            .iter()
            .filter(|p| (p.x - 120.0).abs() < 1e-6)
            .map(|p| ((p.z * 1e6).round() as i64, (p.y * 1e6).round() as i64))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let (a, b) = (seam(0), seam(1));
    assert!(a.len() > 11 + 20, "seam was refined: {}", a.len());
    assert_eq!(
        a, b,
        "both sides of the seam have the same vertices at the same heights"
    );
}
