//! What the checks report, as it is stored in a plan file's `checks` section: the closest pairs,
//! the interference events, the tolerances. Plain data ([`crate::check`] computes it), so that the
//! plan, the checks and the errors can share it without depending on each other.

use serde::{Deserialize, Serialize};

/// Tolerances of the check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CheckOptions {
    /// Two shapes closer than this (or overlapping less) touch; only deeper overlap interferes.
    /// Exactly tangent shapes are touching, not interfering.
    pub tolerance_m: f64,
    /// How deep a semi-ball may press into the object at its contact (m).
    pub contact_depth_m: f64,
    /// The reported minima hold over the continuous motion to within this (m).
    pub resolution_m: f64,
    /// How many of the closest pairs to report.
    pub closest_pairs: usize,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            tolerance_m: 1e-9,
            contact_depth_m: 5e-4,
            resolution_m: 1e-4,
            closest_pairs: 12,
        }
    }
}

/// The closest approach of one pair over the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairClearance {
    /// First body (`index.link3`, `thumb.tip`, `palm`, `object`).
    pub a: String,
    /// Second body.
    pub b: String,
    /// The smallest distance between their surfaces (m; negative: overlap depth).
    pub min_distance_m: f64,
    /// When (s).
    pub t: f64,
    /// In which phase.
    pub phase: String,
}

/// One interfering pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterferenceEvent {
    /// First body.
    pub a: String,
    /// Second body.
    pub b: String,
    /// The deepest overlap (m, positive).
    pub depth_m: f64,
    /// When the overlap is deepest (s).
    pub t: f64,
    /// In which phase.
    pub phase: String,
    /// When it first starts (s).
    pub first_t: f64,
}

/// The result of a check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckReport {
    /// No interference anywhere.
    pub clean: bool,
    /// The smallest distance over all pairs that must not touch (m).
    pub min_clearance_m: f64,
    /// The closest pairs, closest first.
    pub pairs: Vec<PairClearance>,
    /// Every interfering pair.
    pub interference: Vec<InterferenceEvent>,
    /// The expected contacts' deepest penetration (m; 0 when none press in).
    pub max_contact_depth_m: f64,
    /// The tolerances used.
    pub options: CheckOptions,
    /// How many distance queries were made (after culling), and how many intervals were split.
    pub queries: usize,
    /// Intervals split for soundness.
    pub refinements: usize,
}

impl CheckReport {
    /// The deepest interference, if any.
    pub fn deepest(&self) -> Option<&InterferenceEvent> {
        self.interference
            .iter()
            .max_by(|a, b| a.depth_m.total_cmp(&b.depth_m))
    }

    /// Joins the report of another check of the same plan (the arm and the world's, say) into
    /// this one: clean when both are, the smaller clearance, the closest pairs of both.
    pub fn merge(&mut self, other: CheckReport) {
        self.clean &= other.clean;
        self.min_clearance_m = self.min_clearance_m.min(other.min_clearance_m);
        self.pairs.extend(other.pairs);
        self.pairs
            .sort_by(|x, y| x.min_distance_m.total_cmp(&y.min_distance_m));
        self.pairs.truncate(self.options.closest_pairs);
        self.interference.extend(other.interference);
        self.max_contact_depth_m = self.max_contact_depth_m.max(other.max_contact_depth_m);
        self.queries += other.queries;
        self.refinements += other.refinements;
    }
}
