//! The machine-readable fracture report.
//!
//! Keys come out sorted (serde_json's default map), numbers in shortest round-trip form,
//! so the same fracture gives the same bytes; only `timings_ms` varies between runs.

use glam::{DMat3, DVec3};
use serde_json::{json, Value};
use shardfall::fragment::{Fragment, FragmentSet};
use shardfall::mesh::Topology;
use shardfall::placement::Placement;

/// Wall-clock times of the stages, in milliseconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timings {
    /// Reading the input (and generating or reading the pattern).
    pub load: f64,
    /// The cut alone.
    pub fracture: f64,
    /// Building the pattern's exact cell complex (once per pattern).
    pub prepare: f64,
    /// Writing the outputs.
    pub write: f64,
}

fn vec3(v: DVec3) -> Value {
    json!([v.x, v.y, v.z])
}

/// A 3×3 matrix as rows (inertia tensors are symmetric, so rows equal columns).
fn mat3(m: DMat3) -> Value {
    let t = m.transpose();
    json!([vec3(t.x_axis), vec3(t.y_axis), vec3(t.z_axis)])
}

fn bounds(lo: DVec3, hi: DVec3) -> Value {
    json!({ "min": vec3(lo), "max": vec3(hi) })
}

/// The placement as `{scale, rotation: [x, y, z, w], translation}`.
pub fn placement(p: &Placement) -> Value {
    json!({
        "scale": p.scale,
        "rotation": [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w],
        "translation": vec3(p.translation),
    })
}

fn fragment(f: &Fragment) -> Value {
    json!({
        "cell": f.cell,
        "triangles": f.mesh.triangle_count(),
        "volume": f.mass.volume,
        "closed": Topology::new(&f.mesh).is_closed(),
        "uncut": f.uncut,
        "centroid": vec3(f.mass.centroid),
        "mass": f.mass.mass,
        "inertia": mat3(f.mass.inertia),
        "bounds": bounds(f.bounds.0, f.bounds.1),
    })
}

/// |Σ fragment volumes − input volume| / input volume.
pub fn volume_error(set: &FragmentSet, input_volume: f64) -> f64 {
    (set.total_volume() - input_volume).abs() / input_volume.abs()
}

/// The glb extras of a fragment: `{"shardfall": {"cell": i, "source": "<node>",
/// "terrain": "<type>", "released": null, "volume": v}}` (`source` when known). A
/// fragment written by `fracture` or `demo` has not been released: it rests where it was cut.
pub fn fragment_extras(f: &Fragment, source: Option<&str>, terrain: &str) -> Value {
    let mut v = json!({ "cell": f.cell, "terrain": terrain, "released": Value::Null, "volume": f.mass.volume });
    if let Some(s) = source {
        v["source"] = json!(s);
    }
    json!({ "shardfall": v })
}

/// The extras of a node written back unchanged: its own extras with
/// `{"shardfall": {"source": "<node>", "terrain": <type or null>, "released": null,
/// "volume": v}}` merged in (`volume` only for a closed mesh, else null).
pub fn untouched_extras(name: &str, extras: Option<Value>, volume: Option<f64>) -> Value {
    let mut extras = match extras {
        Some(Value::Object(m)) => Value::Object(m),
        Some(other) => json!({ "extras": other }),
        None => json!({}),
    };
    let terrain = terrain_of(Some(&extras)).map_or(Value::Null, |t| json!(t));
    let mut info = match extras.get("shardfall") {
        Some(Value::Object(m)) => Value::Object(m.clone()),
        _ => json!({}),
    };
    info["source"] = json!(name);
    info["terrain"] = terrain;
    info["released"] = Value::Null;
    info["volume"] = volume.map_or(Value::Null, |v| json!(v));
    extras["shardfall"] = info;
    extras
}

/// The terrain type a node's extras give (`shardfall.terrain`), if any.
pub fn terrain_of(extras: Option<&Value>) -> Option<String> {
    extras?
        .get("shardfall")?
        .get("terrain")?
        .as_str()
        .map(str::to_string)
}

/// What `fracture` knows about its objects, for [`fracture_objects`].
pub struct ObjectsInput<'a> {
    /// Triangles of the fractured nodes.
    pub triangles: usize,
    /// Volume of the solids fractured (what the fragments add up to).
    pub solid_volume: f64,
    /// Per fractured object: name, triangles, fragment range, the object report.
    pub objects: Vec<Value>,
    /// Nodes written unchanged (outside the blast, or left whole).
    pub untouched: Vec<String>,
    /// Nodes in the blast left whole: far smaller than its grid step
    /// (`FractureError::RadiusTooLarge`).
    pub left_whole: Vec<String>,
    /// Source node of every fragment.
    pub sources: &'a [String],
}

/// The report of a fracture over the nodes of a file: `input` (triangles and solid
/// volume of the fractured objects), `objects` (each with its repair and path),
/// `untouched`, `left_whole`, `fragments` (each with its `source`), global `bonds`, `volume_error`
/// (fragments against the solids fractured), `timings_ms`.
pub fn fracture_objects(
    input: ObjectsInput<'_>,
    pattern: Value,
    place: &Placement,
    set: &FragmentSet,
    timings: Timings,
    stages: &shardfall::object::ObjectTimings,
) -> Value {
    let fragments: Vec<Value> = set
        .fragments
        .iter()
        .zip(input.sources)
        .map(|(f, s)| {
            let mut v = fragment(f);
            v["source"] = json!(s);
            v
        })
        .collect();
    let error = if input.solid_volume == 0.0 {
        0.0
    } else {
        volume_error(set, input.solid_volume)
    };
    json!({
        "input": { "triangles": input.triangles, "volume": input.solid_volume },
        "pattern": pattern,
        "placement": placement(place),
        "objects": input.objects,
        "untouched": input.untouched,
        "left_whole": input.left_whole,
        "fragments": fragments,
        "bonds": set.bonds.iter().map(|b| json!({ "a": b.a, "b": b.b, "area": b.area })).collect::<Vec<_>>(),
        "volume_error": error,
        "timings_ms": {
            "load": timings.load,
            "fracture": timings.fracture,
            "prepare": timings.prepare,
            "write": timings.write,
            "repair": stages.repair,
            "winding": stages.winding,
            "shell": stages.shell,
            "cut": stages.fracture,
            "check": stages.check,
        },
    })
}
