//! Bad input gets a typed [`CraterError`] naming the problem, never a panic; the crater
//! state survives a `.glb` round trip; meshes without custom attributes write the same bytes.

use std::path::Path;

use glam::DVec3;
use shardfall::mesh::io::{self, Format, OutputNode};
use shardfall::mesh::Mesh;
use shardfall::terrain::{
    CraterError, CraterOptions, CraterProfile, Ground, GroundOptions, GroundTile, Heightfield,
    DISPLACEMENT_ATTRIBUTE,
};

use crate::support::*;

fn ground() -> Ground {
    Ground::from_meshes(
        vec![grid_tile((0, 4), (0, 4), 10.0, &flat, &no_flip)],
        &GroundOptions::default(),
    )
    .unwrap()
}

#[test]
fn bad_craters_are_typed_errors() {
    let mut g = ground();
    let o = CraterOptions::default();
    let c = DVec3::new(20.0, 0.0, 20.0);
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e9] {
        assert!(
            matches!(g.crater(c, r, &o), Err(CraterError::InvalidRadius(_))),
            "{r}"
        );
    }
    assert!(matches!(
        g.crater(DVec3::new(f64::NAN, 0.0, 0.0), 1.0, &o),
        Err(CraterError::NonFiniteCentre(_))
    ));
    let bad = [
        o.with_max_edge_fraction(0.0),
        o.with_max_edge_fraction(f64::NAN),
        o.with_vertex_multiplier(-1.0),
        o.with_max_vertices(2),
        o.with_profile(CraterProfile::default().with_lip_radius_ratio(0.9)),
        o.with_profile(CraterProfile::default().with_lip_clamp_ratio(1.5)),
        o.with_profile(CraterProfile::default().with_depth_ratio(f64::NAN)),
    ];
    for b in bad {
        let e = g.crater(c, 1.0, &b).unwrap_err();
        assert!(matches!(e, CraterError::InvalidOption { .. }), "{e}");
    }
    // A crater that misses every tile is a non-event.
    let out = g.crater(DVec3::new(1e4, 0.0, 1e4), 3.0, &o).unwrap();
    assert!(out.tiles.is_empty());
}

#[test]
fn bad_ground_is_a_typed_error() {
    let opts = GroundOptions::default();
    assert!(matches!(
        Ground::new(vec![], &opts),
        Err(CraterError::EmptyMesh { tile: 0 })
    ));
    let good = grid_tile((0, 2), (0, 2), 1.0, &flat, &no_flip);
    let r = Ground::new(
        vec![
            GroundTile::new(good.clone()),
            GroundTile::new(Mesh::default()),
        ],
        &opts,
    );
    assert!(matches!(r, Err(CraterError::EmptyMesh { tile: 1 })));
    let mut nan = good.clone();
    nan.positions[3].y = f64::NAN;
    assert!(matches!(
        Ground::from_meshes(vec![nan], &opts),
        Err(CraterError::InvalidMesh { tile: 0, .. })
    ));
    let short = GroundTile::with_displacement(good.clone(), vec![0.0; 2]);
    assert!(matches!(
        Ground::new(vec![short], &opts),
        Err(CraterError::InvalidDisplacement { .. })
    ));
    let r = Ground::from_meshes(vec![good], &opts.with_weld_tolerance(-1.0));
    assert!(matches!(
        r,
        Err(CraterError::InvalidOption {
            name: "weld_tolerance",
            ..
        })
    ));
}

#[test]
fn malformed_heightfields_are_typed_errors() {
    let name = Path::new("h.png");
    let side = r#"{"rows": 2, "cols": 2, "value_scale": 0.1, "cell_size_m": [1, 1]}"#;
    let e = Heightfield::from_bytes(b"not a png", side, name).unwrap_err();
    assert!(e.to_string().contains("malformed PNG"), "{e}");
    let png = encode_u16(2, 2, &[1, 2, 3, 4]);
    assert!(Heightfield::from_bytes(&png, side, name).is_ok());
    for bad in [
        "{",
        r#"{"rows": 3, "cols": 2, "cell_size_m": [1, 1]}"#,
        r#"{"rows": 2, "cols": 2}"#,
    ] {
        assert!(
            matches!(
                Heightfield::from_bytes(&png, bad, name),
                Err(CraterError::Heightfield { .. })
            ),
            "{bad}"
        );
    }
    let e = Heightfield::load(Path::new("/nonexistent/h.png")).unwrap_err();
    assert!(matches!(e, CraterError::Heightfield { .. }));
}

fn encode_u16(w: u32, h: u32, values: &[u16]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    let mut wr = enc.write_header().unwrap();
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    wr.write_image_data(&data).unwrap();
    wr.finish().unwrap();
    out
}

#[test]
fn heightfield_state_round_trips_and_clamps_lips() {
    let mut values = vec![1000u16; 41 * 41];
    values[0] = 1001;
    let side = r#"{"rows": 41, "cols": 41, "value_scale": 0.01, "cell_size_m": [0.5, 0.5], "note": "kept"}"#;
    let png = encode_u16(41, 41, &values);
    let mut hf = Heightfield::from_bytes(&png, side, Path::new("t.png")).unwrap();
    let p = CraterProfile::default();
    let out = hf.crater(DVec3::new(10.0, 0.0, 10.0), 4.0, &p).unwrap();
    assert!(
        out.nodes_in_radius > 150 && out.nodes_moved > out.nodes_in_radius,
        "{out:?}"
    );
    assert!(
        (hf.position(20, 20).y - 6.0).abs() < 1e-9,
        "10 m − depth 4 m"
    );
    let (bytes, sidecar) = hf.encode().unwrap();
    assert_eq!(sidecar["note"], "kept");
    let mut back =
        Heightfield::from_bytes(&bytes, &sidecar.to_string(), Path::new("t.png")).unwrap();
    assert_eq!(back.displacement.len(), hf.displacement.len());
    let worst = back
        .displacement
        .iter()
        .zip(&hf.displacement)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "state changed by {worst} in the round trip");
    // A second crater whose lip overlaps the first's: the clamp holds across the round trip.
    back.crater(DVec3::new(19.0, 0.0, 10.0), 4.0, &p).unwrap();
    assert!(back
        .displacement
        .iter()
        .all(|d| *d <= p.lip_clamp(4.0) + 1e-12));
    assert!(back
        .displacement
        .iter()
        .any(|d| (*d - p.lip_clamp(4.0)).abs() < 1e-12));
}

#[test]
fn displacement_survives_a_glb_round_trip() {
    let mut g = ground();
    g.crater(DVec3::new(20.0, 0.0, 20.0), 5.0, &CraterOptions::default())
        .unwrap();
    let tile = &g.tiles()[0];
    let mut attributes = io::VertexAttributes::new();
    attributes.insert(
        DISPLACEMENT_ATTRIBUTE.into(),
        tile.displacement.iter().map(|d| *d as f32).collect(),
    );
    let node = OutputNode {
        name: "ground".into(),
        mesh: tile.mesh.clone(),
        extras: serde_json::Value::Null,
        attributes,
    };
    let bytes = io::glb_bytes(&[node]).unwrap();
    let back = io::load_bytes(&bytes, Format::Glb, "ground").unwrap();
    let read = &back[0].attributes[DISPLACEMENT_ATTRIBUTE];
    assert_eq!(read.len(), tile.displacement.len());
    for (a, b) in read.iter().zip(&tile.displacement) {
        assert!((f64::from(*a) - b).abs() < 1e-6);
    }
    assert!(read.iter().any(|d| *d < -1.0));
    // Bad attributes are refused when writing.
    let mut bad = io::VertexAttributes::new();
    bad.insert("NO_UNDERSCORE".into(), vec![0.0; tile.mesh.positions.len()]);
    let node = OutputNode {
        name: "g".into(),
        mesh: tile.mesh.clone(),
        extras: serde_json::Value::Null,
        attributes: bad,
    };
    assert!(io::glb_bytes(&[node]).is_err());
}
