//! Refinement is conforming (no open edge appears, so no T-junction) and never takes a
//! mesh past its vertex budget; when the budget binds the outcome says so.

use glam::DVec3;
use shardfall::mesh::Mesh;
use shardfall::terrain::{CraterOptions, Ground, GroundOptions, GroundTile};

use crate::support::*;

#[test]
fn refinement_opens_no_edge_on_a_closed_interior() {
    let mesh = grid_tile((0, 12), (0, 12), 15.0, &hills, &checker);
    let before = mesh.clone();
    let mut ground = Ground::from_meshes(vec![mesh], &GroundOptions::default()).unwrap();
    let centre = DVec3::new(92.0, 0.0, 88.0);
    let out = ground
        .crater(centre, 9.0, &CraterOptions::default())
        .unwrap();
    assert!(out.tiles[0].vertices_after > out.tiles[0].vertices_before + 100);
    assert_no_new_open_edges(&before, &ground.tiles()[0].mesh, 1e-9);
}

#[test]
fn a_crater_on_the_open_border_splits_it_without_cracks() {
    let mesh = grid_tile((0, 6), (0, 6), 25.0, &flat, &no_flip);
    let before = mesh.clone();
    let mut ground = Ground::from_meshes(vec![mesh], &GroundOptions::default()).unwrap();
    ground
        .crater(DVec3::new(0.0, 0.0, 80.0), 10.0, &CraterOptions::default())
        .unwrap();
    let after = &ground.tiles()[0].mesh;
    assert!(open_edges(after).len() > open_edges(&before).len());
    assert_no_new_open_edges(&before, after, 1e-9);
}

#[test]
fn the_budget_is_never_exceeded_and_is_reported() {
    let mesh = grid_tile((0, 8), (0, 8), 30.0, &hills, &no_flip);
    let before = mesh.clone();
    let n = mesh.positions.len();
    for extra in [0usize, 1, 7, 60, 300] {
        let budget = n + extra;
        let mut ground =
            Ground::from_meshes(vec![mesh.clone()], &GroundOptions::default()).unwrap();
        let options = CraterOptions::default().with_max_vertices(budget);
        let out = ground
            .crater(DVec3::new(120.0, 0.0, 115.0), 8.0, &options)
            .unwrap();
        let after = &ground.tiles()[0].mesh;
        assert!(
            after.positions.len() <= budget,
            "{} > {budget}",
            after.positions.len()
        );
        assert!(out.budget_reached, "budget {budget} should bind");
        assert!(out.tiles[0].budget_reached);
        assert_no_new_open_edges(&before, after, 1e-9);
        if extra >= 60 {
            // What it could afford went to the middle: the centre has vertices near it.
            assert!(out.tiles[0].vertices_in_radius > 10, "{out:?}");
        }
    }
}

#[test]
fn a_tile_already_over_budget_only_moves() {
    let mesh = grid_tile((0, 8), (0, 8), 30.0, &flat, &no_flip);
    let n = mesh.positions.len();
    let mut ground = Ground::from_meshes(vec![mesh], &GroundOptions::default()).unwrap();
    let options = CraterOptions::default().with_max_vertices(n - 5);
    let out = ground
        .crater(DVec3::new(120.0, 0.0, 120.0), 40.0, &options)
        .unwrap();
    assert_eq!(ground.tiles()[0].mesh.positions.len(), n);
    assert!(out.budget_reached && out.tiles[0].vertices_moved > 0);
}

#[test]
fn degenerate_and_duplicate_triangles_are_refined_without_panic() {
    let mut mesh = grid_tile((0, 4), (0, 4), 20.0, &flat, &no_flip);
    let dup = mesh.indices[10];
    mesh.indices.push(dup); // a duplicate face
    mesh.indices.push([3, 3, 4]); // repeated index
    mesh.indices.push([0, 1, 2]); // collinear corners (one grid row)
    mesh.surfaces.resize(mesh.indices.len(), mesh.surfaces[0]);
    let before = mesh.clone();
    let mut ground = Ground::new(vec![GroundTile::new(mesh)], &GroundOptions::default()).unwrap();
    ground
        .crater(DVec3::new(30.0, 0.0, 10.0), 6.0, &CraterOptions::default())
        .unwrap();
    let after: &Mesh = &ground.tiles()[0].mesh;
    after.validate().unwrap();
    // The duplicate face stays a duplicate of refined faces: nothing opens in the middle.
    let interior = open_edges(after)
        .into_iter()
        .filter(|(a, b)| {
            let m = (h2(*a) + h2(*b)) * 0.5;
            m.x > 1.0 && m.x < 79.0 && m.y > 1.0 && m.y < 79.0
        })
        .count();
    let interior_before = open_edges(&before)
        .into_iter()
        .filter(|(a, b)| {
            let m = (h2(*a) + h2(*b)) * 0.5;
            m.x > 1.0 && m.x < 79.0 && m.y > 1.0 && m.y < 79.0
        })
        .count();
    assert!(
        interior <= interior_before,
        "{interior} > {interior_before}"
    );
}
