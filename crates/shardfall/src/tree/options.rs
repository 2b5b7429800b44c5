//! Options of the wood/leaf split and its cache.

use super::TreeError;

/// How a tree is split into wood parts and leaf clusters.
///
/// The shape thresholds only matter for triangles that neither their part's
/// [`TerrainInfo`](crate::scene::TerrainInfo) nor a material or part name classifies; see
/// the [module docs](super) for the rule they feed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct TreeOptions {
    /// Largest number of leaf clusters (default 32). Leaf components are grouped by
    /// repeated median splits of the cluster with the widest spread until there are this
    /// many clusters (or as many as there are components). At least 1.
    pub leaf_clusters: usize,
    /// A cluster whose component centroids span at most this many metres along every axis
    /// is not split further (default 0: split until [`leaf_clusters`](Self::leaf_clusters)
    /// is reached). Set it with a large `leaf_clusters` to cluster by size instead of by
    /// count. Finite, at least 0.
    pub leaf_cluster_size: f64,
    /// A wood component whose area is below this fraction of the largest wood component's
    /// area is merged into the nearest larger wood part instead of being a part of its own
    /// (default 0.02: twigs join their branch). In `[0, 1]`; 0 keeps every component.
    pub min_wood_fraction: f64,
    /// A component counts as a flat sheet (a leaf card) when the smallest principal spread
    /// of its surface is at most this fraction of the middle one (default 0.02). In `[0, 1]`.
    pub sheet_flatness: f64,
    /// A component counts as a bent sheet (a frond) when its area-weighted normals add up
    /// to at least this fraction of its area (default 0.5; a flat card has 1, any closed
    /// surface and any full tube about 0). In `[0, 1]`; above 1 disables the rule.
    pub sheet_coherence: f64,
    /// A closed component (see [`blob_opening`](Self::blob_opening)) whose longest
    /// principal spread is at most this many times its middle one is a canopy volume, a
    /// leaf (default 2.5; low-poly canopies measure 1.0–1.6, trunks and branches 4.8 and up).
    /// At least 1.
    pub blob_elongation: f64,
    /// A component is closed when the length of its boundary edges is at most this
    /// fraction of the square root of its area (default 0.25: a small hole is tolerated).
    /// At least 0.
    pub blob_opening: f64,
    /// Step, in metres, at which positions are quantised for the content key of parts
    /// without a [`SourceMesh`](crate::scene::SourceMesh) (default 1e-4). Positive, finite.
    pub content_quantum: f64,
}

impl Default for TreeOptions {
    fn default() -> Self {
        TreeOptions {
            leaf_clusters: 32,
            leaf_cluster_size: 0.0,
            min_wood_fraction: 0.02,
            sheet_flatness: 0.02,
            sheet_coherence: 0.5,
            blob_elongation: 2.5,
            blob_opening: 0.25,
            content_quantum: 1e-4,
        }
    }
}

impl TreeOptions {
    /// The same with another [`leaf_clusters`](Self::leaf_clusters).
    #[must_use]
    pub fn with_leaf_clusters(mut self, count: usize) -> Self {
        self.leaf_clusters = count;
        self
    }

    /// The same with another [`leaf_cluster_size`](Self::leaf_cluster_size).
    #[must_use]
    pub fn with_leaf_cluster_size(mut self, metres: f64) -> Self {
        self.leaf_cluster_size = metres;
        self
    }

    /// The same with another [`min_wood_fraction`](Self::min_wood_fraction).
    #[must_use]
    pub fn with_min_wood_fraction(mut self, fraction: f64) -> Self {
        self.min_wood_fraction = fraction;
        self
    }

    /// The same with another [`sheet_flatness`](Self::sheet_flatness).
    #[must_use]
    pub fn with_sheet_flatness(mut self, ratio: f64) -> Self {
        self.sheet_flatness = ratio;
        self
    }

    /// The same with another [`sheet_coherence`](Self::sheet_coherence).
    #[must_use]
    pub fn with_sheet_coherence(mut self, ratio: f64) -> Self {
        self.sheet_coherence = ratio;
        self
    }

    /// The same with another [`blob_elongation`](Self::blob_elongation).
    #[must_use]
    pub fn with_blob_elongation(mut self, ratio: f64) -> Self {
        self.blob_elongation = ratio;
        self
    }

    /// The same with another [`blob_opening`](Self::blob_opening).
    #[must_use]
    pub fn with_blob_opening(mut self, ratio: f64) -> Self {
        self.blob_opening = ratio;
        self
    }

    /// The same with another [`content_quantum`](Self::content_quantum).
    #[must_use]
    pub fn with_content_quantum(mut self, metres: f64) -> Self {
        self.content_quantum = metres;
        self
    }

    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`TreeError::InvalidOption`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), TreeError> {
        let bad = |name, value, expected| {
            Err(TreeError::InvalidOption {
                name,
                value,
                expected,
            })
        };
        if self.leaf_clusters == 0 {
            return bad("leaf_clusters", 0.0, "at least 1");
        }
        let checks: [(&'static str, f64, f64, f64, &'static str); 6] = [
            (
                "leaf_cluster_size",
                self.leaf_cluster_size,
                0.0,
                f64::MAX,
                "finite, at least 0",
            ),
            (
                "min_wood_fraction",
                self.min_wood_fraction,
                0.0,
                1.0,
                "in [0, 1]",
            ),
            ("sheet_flatness", self.sheet_flatness, 0.0, 1.0, "in [0, 1]"),
            (
                "sheet_coherence",
                self.sheet_coherence,
                0.0,
                f64::MAX,
                "finite, at least 0",
            ),
            (
                "blob_elongation",
                self.blob_elongation,
                1.0,
                f64::MAX,
                "finite, at least 1",
            ),
            (
                "blob_opening",
                self.blob_opening,
                0.0,
                f64::MAX,
                "finite, at least 0",
            ),
        ];
        for (name, value, lo, hi, expected) in checks {
            if !(value >= lo && value <= hi) {
                return bad(name, value, expected);
            }
        }
        if !(self.content_quantum > 0.0 && self.content_quantum.is_finite()) {
            return bad(
                "content_quantum",
                self.content_quantum,
                "positive and finite",
            );
        }
        Ok(())
    }

    /// Bits of every field, for cache keys (equal options give equal words).
    pub(crate) fn key_words(&self) -> [u64; 8] {
        [
            self.leaf_clusters as u64,
            self.leaf_cluster_size.to_bits(),
            self.min_wood_fraction.to_bits(),
            self.sheet_flatness.to_bits(),
            self.sheet_coherence.to_bits(),
            self.blob_elongation.to_bits(),
            self.blob_opening.to_bits(),
            self.content_quantum.to_bits(),
        ]
    }
}
