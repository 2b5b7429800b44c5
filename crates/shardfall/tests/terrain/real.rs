//! The shared terrain data (skipped with a message when `../shared/data` is absent): the
//! Jacksboro DEM at three resolutions, the Mars photogrammetry tiles (open, non-manifold,
//! degenerate and duplicate triangles, duplicated seam vertices) and the 16-bit heightmap.

use glam::DVec3;
use shardfall::mesh::{io, Mesh};
use shardfall::terrain::{CraterOptions, Ground, GroundOptions, Heightfield};
use shardfall_testkit::require_data;

use crate::support::*;

fn load(name: &str) -> Option<Vec<Mesh>> {
    let path = require_data(name)?;
    Some(
        io::load(&path)
            .unwrap()
            .into_iter()
            .map(|n| n.mesh)
            .collect(),
    )
}

fn centre_of(mesh: &Mesh) -> DVec3 {
    let (lo, hi) = mesh.bounds().unwrap();
    (lo + hi) * 0.5
}

#[test]
fn dem_tiles_get_the_profile_at_every_resolution() {
    for (file, r) in [
        ("terrain/jacksboro_dem_coarse_stride32.glb", 8.0),
        ("terrain/jacksboro_dem_coarse_stride8.glb", 30.0),
        ("terrain/jacksboro_dem_tile64.glb", 8.0),
        ("terrain/jacksboro_dem_tile64.glb", 150.0),
    ] {
        let Some(tiles) = load(file) else { return };
        let before = merged(&tiles);
        let centre = centre_of(&before) + DVec3::new(13.0, 0.0, -7.0);
        let mut ground = Ground::from_meshes(tiles, &GroundOptions::default()).unwrap();
        let options = CraterOptions::default();
        let out = ground.crater(centre, r, &options).unwrap();
        assert!(!out.budget_reached, "{file}");
        assert!(
            out.vertices_in_radius >= out.vertices_required,
            "{file}: {out:?}"
        );
        let after = merged(
            &ground
                .tiles()
                .iter()
                .map(|t| t.mesh.clone())
                .collect::<Vec<_>>(),
        );
        assert_no_new_open_edges(&before, &after, 1e-6);
        let check = check_profile(&before, &after, centre, r, &options.profile);
        assert!(check.bowl_samples > 50, "{file}: {check:?}");
        let longest = longest_edge_near(&after, centre, options.profile.lip_radius(r));
        assert!(longest <= r / 8.0 * (1.0 + 1e-9), "{file}: {longest}");
    }
}

#[test]
fn mars_photogrammetry_tiles_stay_closed_at_their_seams() {
    let Some(tiles) = load("terrain/mars_landform_q0_fullres.glb") else {
        return;
    };
    assert!(tiles.len() > 10);
    // A vertex that two tiles share: a seam.
    let mut seam = None;
    'outer: for (a, ta) in tiles.iter().enumerate() {
        let keys: std::collections::HashSet<[u64; 3]> = ta
            .positions
            .iter()
            .map(|p| p.to_array().map(f64::to_bits))
            .collect();
        for tb in &tiles[a + 1..] {
            if let Some(p) = tb
                .positions
                .iter()
                .find(|p| keys.contains(&p.to_array().map(f64::to_bits)))
            {
                seam = Some(*p);
                break 'outer;
            }
        }
    }
    let centre = seam.expect("the Mars tiles share border vertices");
    let before = merged(&tiles);
    let mut ground = Ground::from_meshes(tiles, &GroundOptions::default()).unwrap();
    let options = CraterOptions::default();
    for (k, r) in [4.0, 1.5, 6.0].into_iter().enumerate() {
        let at = centre + DVec3::new(k as f64 * 1.3, 0.0, -(k as f64) * 0.7);
        let out = ground.crater(at, r, &options).unwrap();
        assert!(out.tiles.len() >= 2, "crater {k} spans tiles: {out:?}");
        assert!(out.tiles.iter().all(|t| t.vertices_after <= 65_534));
    }
    let after = merged(
        &ground
            .tiles()
            .iter()
            .map(|t| t.mesh.clone())
            .collect::<Vec<_>>(),
    );
    after.validate().unwrap();
    assert_no_new_open_edges(&before, &after, 1e-6);
    for t in ground.tiles() {
        assert!(t
            .displacement
            .iter()
            .all(|d| *d <= options.profile.lip_clamp(6.0) + 1e-12));
    }
}

#[test]
fn the_shared_heightmap_deforms_at_grid_resolution() {
    let Some(path) = require_data("terrain/jacksboro_dem_heightmap_u16_dm.png") else {
        return;
    };
    let mut hf = Heightfield::load(&path).unwrap();
    assert_eq!((hf.cols, hf.rows), (403, 344));
    let (c, r) = (200, 150);
    let before = hf.position(c, r);
    let out = hf
        .crater(before, 300.0, &shardfall::terrain::CraterProfile::default())
        .unwrap();
    assert!(out.nodes_in_radius >= 30, "{out:?}");
    assert!((hf.position(c, r).y - (before.y - 300.0)).abs() < 1e-9);
    let mesh = hf.to_mesh();
    assert_eq!(mesh.triangle_count(), 402 * 343 * 2);
    let (bytes, side) = hf.encode().unwrap();
    let back = Heightfield::from_bytes(&bytes, &side.to_string(), &path).unwrap();
    assert!((back.position(c, r).y - hf.position(c, r).y).abs() <= 0.05 + 1e-9);
}
