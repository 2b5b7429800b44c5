//! A library of patterns per material, from which a blast picks one at random.
//!
//! The paper stores several diagrams per destruction material and picks one per blast;
//! the diagrams do not differ in severity, the placement scales them to the munition.

use std::path::Path;
use std::sync::OnceLock;

use super::file::{check_header, pattern_from_json, read_file, write_file, write_pattern};
use super::json::{self, Json};
use super::{Material, Pattern, PatternError, SitePacking};
use crate::math::rng::Rng;

/// The `format` string of a library file.
pub const LIBRARY_FORMAT: &str = "shardfall-pattern-library";

/// Patterns in the built-in library of each material, and their cells.
const BUILTIN_COUNT: usize = 4;
const BUILTIN_CELLS: usize = 32;
/// Fixed forever: changing it changes every program's fractures.
const BUILTIN_SEED: u64 = 0x5AD_FA11;

/// Several patterns per material, kept in the order they were added.
///
/// ```
/// use shardfall::pattern::{Material, PatternLibrary};
/// let lib = PatternLibrary::generate(Material::Concrete, 3, 16, 42).unwrap();
/// let p = lib.pick(Material::Concrete, 7).unwrap();
/// assert_eq!(p.len(), 16);
/// assert!(lib.pick(Material::Wood, 7).is_none());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PatternLibrary {
    /// One entry per material, in order of first appearance.
    groups: Vec<(Material, Vec<Pattern>)>,
}

impl PatternLibrary {
    /// An empty library.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// `count_per_material` patterns of `material` with `cells` cells each (concrete:
    /// uniform packing; wood: `3 · ceil(cells / 3)` cells). Pattern `k` gets the `k`-th
    /// output of a generator seeded with `seed`, so a longer library starts with the
    /// patterns of a shorter one.
    ///
    /// # Errors
    /// As [`Pattern::concrete`] and [`Pattern::wood`].
    pub fn generate(
        material: Material,
        count_per_material: usize,
        cells: usize,
        seed: u64,
    ) -> Result<Self, PatternError> {
        let mut seeds = Rng::new(seed);
        let mut lib = PatternLibrary::new();
        for _ in 0..count_per_material {
            let s = seeds.next_u64();
            lib.add(match material {
                Material::Concrete => Pattern::concrete(cells, s, SitePacking::Uniform)?,
                Material::Wood => Pattern::wood(cells, s)?,
            });
        }
        Ok(lib)
    }

    /// The built-in library of `material`: 4 patterns of 32 cells (wood: 33) with fixed
    /// seeds, generated on first use and shared afterwards.
    #[must_use]
    pub fn builtin(material: Material) -> &'static PatternLibrary {
        static CONCRETE: OnceLock<PatternLibrary> = OnceLock::new();
        static WOOD: OnceLock<PatternLibrary> = OnceLock::new();
        let cell = match material {
            Material::Concrete => &CONCRETE,
            Material::Wood => &WOOD,
        };
        cell.get_or_init(|| {
            PatternLibrary::generate(material, BUILTIN_COUNT, BUILTIN_CELLS, BUILTIN_SEED)
                .expect("the built-in parameters are within the generators' limits")
        })
    }

    /// Adds a pattern under its own material. It is not validated here: patterns from
    /// the generators and from [`Pattern::from_json`] already are.
    pub fn add(&mut self, pattern: Pattern) {
        match self.groups.iter_mut().find(|(m, _)| *m == pattern.material) {
            Some((_, list)) => list.push(pattern),
            None => self.groups.push((pattern.material, vec![pattern])),
        }
    }

    /// The patterns of `material`, in the order they were added (empty if none).
    #[must_use]
    pub fn patterns(&self, material: Material) -> &[Pattern] {
        self.groups
            .iter()
            .find(|(m, _)| *m == material)
            .map_or(&[], |(_, l)| l.as_slice())
    }

    /// A pattern of `material` chosen uniformly from `seed`, or `None` if there is none.
    #[must_use]
    pub fn pick(&self, material: Material, seed: u64) -> Option<&Pattern> {
        let list = self.patterns(material);
        if list.is_empty() {
            return None;
        }
        list.get(Rng::new(seed).below(list.len() as u64) as usize)
    }

    /// Every pattern, grouped by material.
    pub fn iter(&self) -> impl Iterator<Item = &Pattern> {
        self.groups.iter().flat_map(|(_, l)| l.iter())
    }

    /// Number of patterns over all materials.
    #[must_use]
    pub fn len(&self) -> usize {
        self.groups.iter().map(|(_, l)| l.len()).sum()
    }

    /// True when the library holds no pattern.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The library as JSON:
    /// `{"format": "shardfall-pattern-library", "version": 1, "patterns": [...]}`, each
    /// entry a pattern object as written by [`Pattern::to_json`]. Deterministic.
    #[must_use]
    pub fn to_json(&self) -> String {
        let mut out = format!(
            "{{\"format\": \"{LIBRARY_FORMAT}\", \"version\": {}, \"patterns\": [",
            super::file::PATTERN_VERSION
        );
        for (k, p) in self.iter().enumerate() {
            out.push_str(if k == 0 { "\n" } else { ",\n" });
            write_pattern(&mut out, p);
        }
        out.push_str("\n]}\n");
        out
    }

    /// Reads a library and validates every pattern.
    ///
    /// # Errors
    /// [`PatternError::Json`], [`PatternError::Format`] or [`PatternError::Version`] for
    /// the library itself; [`PatternError::Library`] wrapping the error of a pattern.
    pub fn from_json(text: &str) -> Result<Self, PatternError> {
        let doc = json::parse(text).map_err(|message| PatternError::Json { message })?;
        check_header(&doc, LIBRARY_FORMAT)?;
        let Some(Json::Arr(items)) = doc.get("patterns") else {
            return Err(PatternError::Format {
                message: "patterns must be an array".into(),
            });
        };
        let mut lib = PatternLibrary::new();
        for (index, item) in items.iter().enumerate() {
            let wrap = |e| PatternError::Library {
                index,
                source: Box::new(e),
            };
            let p = pattern_from_json(item).map_err(wrap)?;
            p.validate().map_err(wrap)?;
            lib.add(p);
        }
        Ok(lib)
    }

    /// Reads and validates a library file.
    ///
    /// # Errors
    /// [`PatternError::Io`] when the file cannot be read, else as
    /// [`PatternLibrary::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, PatternError> {
        PatternLibrary::from_json(&read_file(path.as_ref())?)
    }

    /// Writes [`PatternLibrary::to_json`] to a file.
    ///
    /// # Errors
    /// [`PatternError::Io`] when the file cannot be written.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), PatternError> {
        write_file(path.as_ref(), &self.to_json())
    }
}
