//! Classification files (name patterns → [`TerrainInfo`]), node-extras tags and the glob
//! matcher both use.

use std::path::Path;

use serde::Serialize;
use serde_json::{Map, Value};

use super::{SceneError, TerrainInfo, TerrainType};
use crate::pattern::Material;

/// The largest density accepted, kg/m³: a little above osmium (22 590), so any real
/// material passes and a unit mistake (g/m³, a mass in place of a density) does not.
pub const MAX_DENSITY: f64 = 25_000.0;

/// Rules that say what the untagged nodes of a scene are, by node and material name.
///
/// Read from a JSON document:
///
/// ```json
/// {
///   "format": "shardfall-classes",
///   "version": 1,
///   "rules": [
///     {"node": "Building/*", "terrain": "building", "material": "concrete", "density": 2400},
///     {"mesh_material": "leaf*", "terrain": "tree_leaf"}
///   ]
/// }
/// ```
///
/// A rule matches with `node` (a pattern for the node name) and/or `mesh_material` (a
/// pattern for the glTF material names of the node's primitives; it matches when any
/// primitive's material does); at least one of the two is required. Patterns are globs,
/// case-insensitive: `*` is any run of characters (`/` included), `?` one character,
/// anything else itself ([`glob_match`]). It gives `terrain` (required), `material` (the
/// destruction [`Material`], default [`TerrainType::default_material`]) and `density`
/// (kg/m³, default [`TerrainType::default_density`]). The first matching rule wins, and a
/// tag in a node's extras wins over every rule.
///
/// ```
/// use shardfall::scene::{Classification, TerrainType};
///
/// let classes = Classification::from_json(r#"{"format": "shardfall-classes", "version": 1,
///     "rules": [{"node": "Road/*", "terrain": "ground"},
///               {"mesh_material": "bark", "terrain": "tree_wood"}]}"#).unwrap();
/// let (rule, info) = classes.classify("road/17", &["asphalt"]).unwrap();
/// assert_eq!((rule, info.terrain), (0, TerrainType::Ground));
/// assert_eq!(classes.classify("trunk", &["Bark"]).unwrap().1.terrain, TerrainType::TreeWood);
/// assert!(classes.classify("lamp", &["metal"]).is_none());
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Classification {
    /// The rules, in the order they are tried.
    pub rules: Vec<ClassRule>,
}

/// One rule of a [`Classification`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassRule {
    /// Pattern for the node name; `None` matches any node.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// Pattern for a primitive's material name; `None` matches any node, with or without
    /// a mesh.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh_material: Option<String>,
    /// What a matching node is.
    #[serde(flatten)]
    pub info: TerrainInfo,
}

impl ClassRule {
    /// True when the rule matches a node named `node` whose primitive has the material
    /// `material` (`None`: a node without primitives, which a `mesh_material` rule never
    /// matches).
    #[must_use]
    pub fn matches(&self, node: &str, material: Option<&str>) -> bool {
        let node_ok = self.node.as_deref().is_none_or(|p| glob_match(p, node));
        let material_ok = match (&self.mesh_material, material) {
            (None, _) => true,
            (Some(p), Some(m)) => glob_match(p, m),
            (Some(_), None) => false,
        };
        node_ok && material_ok
    }
}

impl Classification {
    /// The `format` value of a classification document.
    pub const FORMAT: &'static str = "shardfall-classes";
    /// The document version this crate reads and writes.
    pub const VERSION: u64 = 1;

    /// Parses and validates a classification document.
    ///
    /// # Errors
    /// [`SceneError::BadClassification`] when the document is not JSON, its `format` or
    /// `version` is wrong, or `rules` is missing; [`SceneError::BadRule`] naming the first
    /// unusable rule.
    pub fn from_json(text: &str) -> Result<Self, SceneError> {
        let bad = |problem: String| SceneError::BadClassification { problem };
        let doc: Value = serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
        let Value::Object(doc) = doc else {
            return Err(bad("the document is not a JSON object".into()));
        };
        if let Some(key) = doc
            .keys()
            .find(|k| !matches!(k.as_str(), "format" | "version" | "rules"))
        {
            return Err(bad(format!(
                "unknown key {key:?} (expected format, version, rules)"
            )));
        }
        match doc.get("format") {
            Some(Value::String(f)) if f == Self::FORMAT => {}
            other => {
                return Err(bad(format!(
                    "format is {}, expected \"{}\"",
                    describe(other),
                    Self::FORMAT
                )))
            }
        }
        match doc.get("version") {
            Some(v) if v.as_u64() == Some(Self::VERSION) => {}
            other => {
                return Err(bad(format!(
                    "version is {}, this version of Shardfall reads version {}",
                    describe(other),
                    Self::VERSION
                )))
            }
        }
        let Some(Value::Array(raw)) = doc.get("rules") else {
            return Err(bad("rules is missing or not an array".into()));
        };
        let rules = raw
            .iter()
            .enumerate()
            .map(|(rule, value)| {
                parse_rule(value).map_err(|problem| SceneError::BadRule { rule, problem })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Classification { rules })
    }

    /// Reads and validates the classification file at `path`.
    ///
    /// # Errors
    /// [`SceneError::ClassificationIo`] when the file cannot be read, else as
    /// [`from_json`](Self::from_json).
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| SceneError::ClassificationIo {
                path: path.to_path_buf(),
                source,
            })?;
        Self::from_json(&text)
    }

    /// The document [`from_json`](Self::from_json) reads back to these rules.
    #[must_use]
    pub fn to_json(&self) -> String {
        let doc = serde_json::json!({
            "format": Self::FORMAT,
            "version": Self::VERSION,
            "rules": self.rules,
        });
        serde_json::to_string_pretty(&doc).unwrap_or_default()
    }

    /// Checks rules built in code as [`from_json`](Self::from_json) checks a file's.
    ///
    /// # Errors
    /// [`SceneError::BadRule`] naming the first unusable rule.
    pub fn validate(&self) -> Result<(), SceneError> {
        for (rule, r) in self.rules.iter().enumerate() {
            let problem = if r.node.is_none() && r.mesh_material.is_none() {
                Some(NO_PATTERN.to_string())
            } else {
                check_density(r.info.density).err()
            };
            if let Some(problem) = problem {
                return Err(SceneError::BadRule { rule, problem });
            }
        }
        Ok(())
    }

    /// The first rule matching a node named `node` with primitives of the given
    /// materials (empty for a node without a mesh), and what it says.
    #[must_use]
    pub fn classify(&self, node: &str, materials: &[&str]) -> Option<(usize, TerrainInfo)> {
        self.rules.iter().enumerate().find_map(|(i, r)| {
            let hit = if r.mesh_material.is_none() {
                r.matches(node, None)
            } else {
                materials.iter().any(|m| r.matches(node, Some(m)))
            };
            hit.then_some((i, r.info))
        })
    }

    /// The first rule matching one primitive (material `material`) of node `node`.
    #[must_use]
    pub fn classify_primitive(&self, node: &str, material: &str) -> Option<(usize, TerrainInfo)> {
        self.rules
            .iter()
            .enumerate()
            .find_map(|(i, r)| r.matches(node, Some(material)).then_some((i, r.info)))
    }
}

const NO_PATTERN: &str =
    "neither node nor mesh_material is given (use \"node\": \"*\" to match every node)";

fn describe(v: Option<&Value>) -> String {
    v.map_or_else(|| "missing".to_string(), |v| v.to_string())
}

fn parse_rule(value: &Value) -> Result<ClassRule, String> {
    let Value::Object(map) = value else {
        return Err(format!("not a JSON object: {value}"));
    };
    if let Some(key) = map.keys().find(|k| {
        !matches!(
            k.as_str(),
            "node" | "mesh_material" | "terrain" | "material" | "density"
        )
    }) {
        return Err(format!(
            "unknown key {key:?} (expected node, mesh_material, terrain, material, density)"
        ));
    }
    let pattern = |key: &str| -> Result<Option<String>, String> {
        match map.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(format!("{key} must be a string pattern, found {other}")),
        }
    };
    let node = pattern("node")?;
    let mesh_material = pattern("mesh_material")?;
    if node.is_none() && mesh_material.is_none() {
        return Err(NO_PATTERN.to_string());
    }
    let info = info_from_map(map).map_err(|problem| {
        if map.get("material").and_then(Value::as_str).is_some()
            && problem.starts_with("unknown material")
        {
            format!("{problem}; to match glTF material names use \"mesh_material\"")
        } else {
            problem
        }
    })?;
    Ok(ClassRule {
        node,
        mesh_material,
        info,
    })
}

/// `terrain`, `material` and `density` of a rule or an extras tag.
fn info_from_map(map: &Map<String, Value>) -> Result<TerrainInfo, String> {
    let terrain = match map.get("terrain") {
        None => return Err("terrain is missing".into()),
        Some(Value::String(s)) => TerrainType::parse(s).ok_or_else(|| {
            let names: Vec<&str> = TerrainType::ALL.iter().map(|t| t.name()).collect();
            format!(
                "unknown terrain {s:?} (expected one of {})",
                names.join(", ")
            )
        })?,
        Some(other) => return Err(format!("terrain must be a string, found {other}")),
    };
    let mut info = TerrainInfo::new(terrain);
    match map.get("material") {
        None => {}
        Some(Value::String(s)) => {
            let material: Material = s
                .parse()
                .map_err(|_| format!("unknown material {s:?} (expected concrete or wood)"))?;
            info.material = material;
        }
        Some(other) => return Err(format!("material must be a string, found {other}")),
    }
    match map.get("density") {
        None => {}
        Some(Value::Number(n)) => {
            info.density = check_density(n.as_f64().unwrap_or(f64::NAN))?;
        }
        Some(other) => return Err(format!("density must be a number, found {other}")),
    }
    Ok(info)
}

fn check_density(d: f64) -> Result<f64, String> {
    if d.is_finite() && d > 0.0 && d <= MAX_DENSITY {
        Ok(d)
    } else {
        Err(format!(
            "density {d} is outside (0, {MAX_DENSITY}] kg/m³ (is it in kg/m³?)"
        ))
    }
}

/// The tag in a node's extras (`{"shardfall": {"terrain": …, "material": …, "density":
/// …}}`), `None` when the extras have no `shardfall` key.
///
/// # Errors
/// [`SceneError::BadExtras`] naming `node` when the tag is malformed.
pub fn tag_from_extras(
    node: &str,
    extras: Option<&Value>,
) -> Result<Option<TerrainInfo>, SceneError> {
    let Some(tag) = extras.and_then(|e| e.get("shardfall")) else {
        return Ok(None);
    };
    let bad = |problem: String| SceneError::BadExtras {
        node: node.to_string(),
        problem,
    };
    let Value::Object(map) = tag else {
        return Err(bad(format!("not a JSON object: {tag}")));
    };
    if let Some(key) = map
        .keys()
        .find(|k| !matches!(k.as_str(), "terrain" | "material" | "density"))
    {
        return Err(bad(format!(
            "unknown key {key:?} (expected terrain, material, density)"
        )));
    }
    info_from_map(map).map(Some).map_err(bad)
}

/// Glob match, case-insensitive: `*` matches any run of characters (including none and
/// including `/`), `?` exactly one character, every other character itself.
///
/// ```
/// use shardfall::scene::glob_match;
/// assert!(glob_match("Building/*", "building/b110"));
/// assert!(glob_match("leaf?", "LEAF2"));
/// assert!(!glob_match("leaf?", "leaf"));
/// ```
#[must_use]
pub fn glob_match(pattern: &str, text: &str) -> bool {
    let p: Vec<char> = pattern.chars().flat_map(char::to_lowercase).collect();
    let t: Vec<char> = text.chars().flat_map(char::to_lowercase).collect();
    // Greedy with one backtrack point, the last `*`: O(|p|·|t|) at worst, no recursion.
    let (mut pi, mut ti) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while ti < t.len() {
        if p.get(pi) == Some(&'*') {
            star = Some((pi, ti));
            pi += 1;
        } else if p.get(pi).is_some_and(|&c| c == '?' || c == t[ti]) {
            pi += 1;
            ti += 1;
        } else if let Some((sp, st)) = star {
            // Let the last `*` swallow one more character and retry.
            pi = sp + 1;
            ti = st + 1;
            star = Some((sp, st + 1));
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}
