//! Real closed meshes from `../shared/data` (skipped with a notice when absent): every
//! file listed as closed in `SOURCES.md`, fractured by 64 concrete cells (and 48 wood
//! cells for a few), the blast near the bounds centre with a radius of a quarter of the
//! bounds diagonal. Every invariant of [`check_set`], including the crack check.
//!
//! `dragon_15k`, `dragon_2k`, `wingnut_6k` and `rabbit_intersecting_parts` are closed
//! but self-intersecting: the cutter still promises closed fragments whose volumes add
//! up to the input's signed volume (the divergence theorem does not care about crossings).

use super::support::{centre_and_diagonal, check_set, fracture, options};
use glam::DVec3;
use shardfall::mesh::io::load_merged;
use shardfall::mesh::Mesh;
use shardfall::prelude::*;
use shardfall_testkit as tk;

fn load(name: &str) -> Option<Mesh> {
    let path = tk::require_data(name)?;
    Some(load_merged(&path).unwrap_or_else(|e| panic!("{name}: {e}")))
}

/// The blast for `mesh`: near the bounds centre (offset by a few percent so that no
/// symmetry of the mesh lines up with the pattern), radius a quarter of the diagonal.
fn blast(mesh: &Mesh) -> (DVec3, f64) {
    let (c, diag) = centre_and_diagonal(mesh);
    (c + DVec3::new(0.031, -0.017, 0.023) * diag, 0.25 * diag)
}

fn concrete(name: &str, cells: usize, seed: u64) {
    let Some(mesh) = load(name) else { return };
    let (at, radius) = blast(&mesh);
    let pattern = Pattern::concrete(cells, seed, SitePacking::Uniform).unwrap();
    let placement = Placement::random(seed, at, radius);
    let set = fracture(name, &mesh, &pattern, &placement).unwrap_or_else(|e| panic!("{e}"));
    let m = check_set(&mesh, &pattern, &placement, &set)
        .unwrap_or_else(|e| panic!("{name}, concrete {cells} seed {seed}: {e}"));
    assert!(set.fragments.len() > 1, "{name}: the blast cut nothing");
    stored_planes(name, &pattern, &placement, &set);
    eprintln!(
        "{name}: {} fragments, {} bonds, volume error {:.1e}, worst outside {:.3} grid units",
        set.fragments.len(),
        set.bonds.len(),
        m.volume_error,
        m.worst_outside
    );
}

fn wood(name: &str, cells: usize, seed: u64, grain: DVec3) {
    let Some(mesh) = load(name) else { return };
    let (at, radius) = blast(&mesh);
    let pattern = Pattern::wood(cells, seed).unwrap();
    let placement = Placement::with_grain(seed, at, radius, grain);
    let set = Fracturer::new()
        .fracture(&mesh, &pattern, &placement, &options())
        .unwrap_or_else(|e| panic!("{name}, wood: {e}"));
    check_set(&mesh, &pattern, &placement, &set)
        .unwrap_or_else(|e| panic!("{name}, wood {cells} seed {seed} grain {grain}: {e}"));
    assert!(set.fragments.len() > 1, "{name}: the blast cut nothing");
    stored_planes(name, &pattern, &placement, &set);
}

/// Containment against the pattern's stored planes too (testkit's check), which differ
/// from the cutter's snapped bisectors by ~1e-7 radii near the blast.
fn stored_planes(name: &str, pattern: &Pattern, placement: &Placement, set: &FragmentSet) {
    for (i, f) in set.fragments.iter().enumerate() {
        tk::check_inside_cell(f, pattern, placement, 1e-6)
            .unwrap_or_else(|e| panic!("{name}: fragment {i}: {e}"));
    }
}

macro_rules! concrete_cases {
    ($($test:ident: $file:expr;)*) => {$(
        #[test]
        fn $test() {
            concrete($file, 64, 7);
        }
    )*};
}

concrete_cases! {
    armadillo_29k: "meshes/armadillo_29k.obj";
    armadillo_86k: "meshes/armadillo_86k.obj";
    boat_32k: "meshes/boat_32k.obj";
    building: "meshes/building.ply";
    cad_featuretype: "meshes/cad_featuretype.stl";
    dragon_15k_self_intersecting: "meshes/dragon_15k.glb";
    dragon_2k_self_intersecting: "meshes/dragon_2k.glb";
    goathead_5k: "meshes/goathead_5k.obj";
    hammer_60k: "meshes/hammer_60k.obj";
    icosphere_s5: "meshes/icosphere_s5.ply";
    icosphere_s6: "meshes/icosphere_s6.ply";
    koala_7k: "meshes/koala_7k.obj";
    penguin_7k: "meshes/penguin_7k.obj";
    skull_10k: "meshes/skull_10k.obj";
    spot_5856: "meshes/spot_5856.obj";
    stanford_bunny_closed: "meshes/stanford-bunny-closed.obj";
    torus_8700: "meshes/torus_8700.stl";
    wingnut_6k_self_intersecting: "meshes/wingnut_6k.obj";
    rabbit_intersecting_parts: "problem/rabbit_intersecting_parts.obj";
}

#[test]
fn wood_on_real_meshes() {
    wood("meshes/stanford-bunny-closed.obj", 48, 11, DVec3::Y);
    wood("meshes/building.ply", 48, 12, DVec3::new(0.2, 1.0, 0.1));
    wood("meshes/hammer_60k.obj", 48, 13, DVec3::Z);
    wood("meshes/torus_8700.stl", 48, 14, DVec3::new(1.0, 0.3, -0.5));
    wood("meshes/spot_5856.obj", 48, 15, DVec3::X);
}

/// Other seeds, cell counts and a centred packing on three small meshes.
#[test]
fn more_seeds_on_small_meshes() {
    for (name, seed) in [
        ("meshes/building.ply", 21),
        ("meshes/cad_featuretype.stl", 22),
        ("meshes/dragon_2k.glb", 23),
    ] {
        let Some(mesh) = load(name) else { return };
        let (at, radius) = blast(&mesh);
        for (cells, packing) in [
            (17, SitePacking::Uniform),
            (96, SitePacking::Centered { strength: 2.0 }),
        ] {
            let pattern = Pattern::concrete(cells, seed, packing).unwrap();
            let placement = Placement::random(seed, at, radius);
            let set = fracture(name, &mesh, &pattern, &placement).unwrap_or_else(|e| panic!("{e}"));
            check_set(&mesh, &pattern, &placement, &set)
                .unwrap_or_else(|e| panic!("{name}, {cells} cells {packing:?} seed {seed}: {e}"));
        }
    }
}
