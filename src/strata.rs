//! Scores by difficulty: every scored window is tagged with the constant-velocity
//! rule's margin at its last step and with whether that rule (`cv-tta`) is right on
//! it, and a method's correct windows are counted per margin stratum and on the
//! *interactive* windows.
//!
//! - **Margin** `|TTA_A - TTA_B|` (seconds) at the window's last step, from the one
//!   time-to-arrival implementation ([`crate::nn::features::tta_difference_s`]: each
//!   vehicle's constant-velocity time to arrival, `+inf` for one that does not arrive,
//!   0 at or past the point). An infinite margin (one vehicle does not arrive) is
//!   stored as [`MARGIN_CAP_S`] (every value above 2 s falls in the same stratum); two
//!   vehicles that both never arrive are a tie, margin 0.
//! - **cv-tta right**: the rule's decision (`cv-tta` in `algorithms::physics`: A passes
//!   iff `TTA_B - TTA_A > 0`, a tie is yield) equals the label.
//! - **Strata** by margin: `< 0.5`, `0.5-1`, `1-2` and `>= 2` s ([`EDGES_S`]).
//! - **Interactive**: the windows on which `cv-tta` is wrong or whose margin is below
//!   the suite's `[benchmark] interactive_margin_s` (default
//!   [`DEFAULT_INTERACTIVE_MARGIN_S`]): the counterpart of the Waymo Open Motion
//!   Dataset's interactive split, the windows a predictor must know something about
//!   behaviour for.
use crate::nn::normalizer::Window;
use serde::{Deserialize, Serialize};

/// Upper edges of the margin strata, seconds (the last stratum is open).
pub const EDGES_S: [f64; 3] = [0.5, 1.0, 2.0];
/// Number of margin strata.
pub const N_STRATA: usize = EDGES_S.len() + 1;
/// Names of the strata, in order.
pub const STRATUM_NAMES: [&str; N_STRATA] = ["< 0.5 s", "0.5-1 s", "1-2 s", "> 2 s"];
/// Margin stored for a window where exactly one vehicle does not arrive, seconds.
pub const MARGIN_CAP_S: f64 = crate::nn::features::TTA_CAP_S;
/// Default margin below which a window is interactive, seconds.
pub const DEFAULT_INTERACTIVE_MARGIN_S: f64 = 1.0;
/// Version of the strata (bumped when their meaning changes, so stored results are
/// re-scored).
pub const STRATA_VERSION: u32 = 1;

/// The tag of one scored window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tag {
    /// `|TTA_A - TTA_B|` at the last step, seconds (module doc).
    pub margin_s: f64,
    /// Whether `cv-tta` predicts the window's label.
    pub cv_correct: bool,
}

/// Tags a raw window (metres) whose label is `a_passes`.
pub fn tag(w: &Window, a_passes: bool) -> Tag {
    let diff = crate::nn::features::tta_difference_s(w);
    let margin_s = if diff.is_nan() { 0.0 } else { diff.abs().min(MARGIN_CAP_S) };
    Tag { margin_s, cv_correct: (diff > 0.0) == a_passes }
}

/// The stratum of a margin (index into [`STRATUM_NAMES`]).
pub fn stratum(margin_s: f64) -> usize {
    EDGES_S.iter().position(|&e| margin_s < e).unwrap_or(EDGES_S.len())
}

/// Whether a tagged window is interactive under `threshold_s`.
pub fn is_interactive(t: &Tag, threshold_s: f64) -> bool {
    !t.cv_correct || t.margin_s < threshold_s
}

/// Windows of a stratum, and how many of them the method and `cv-tta` get right.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StratumScore {
    pub n: usize,
    pub correct: usize,
    pub cv_correct: usize,
}

impl StratumScore {
    fn add(&mut self, ok: bool, cv_ok: bool) {
        self.n += 1;
        self.correct += usize::from(ok);
        self.cv_correct += usize::from(cv_ok);
    }
    /// The method's accuracy (0..1), `None` without windows.
    pub fn accuracy(&self) -> Option<f64> {
        (self.n > 0).then(|| self.correct as f64 / self.n as f64)
    }
    /// `cv-tta`'s accuracy on the same windows.
    pub fn cv_accuracy(&self) -> Option<f64> {
        (self.n > 0).then(|| self.cv_correct as f64 / self.n as f64)
    }
}

/// A method's scores per margin stratum and on the interactive windows (a result
/// line's `strata`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Strata {
    /// [`STRATA_VERSION`] of the code that counted them.
    pub version: u32,
    /// The strata's upper edges, seconds ([`EDGES_S`]).
    pub edges_s: Vec<f64>,
    /// Per stratum, in order.
    pub bins: Vec<StratumScore>,
    /// The interactive threshold the windows were counted with, seconds.
    pub interactive_margin_s: f64,
    pub interactive: StratumScore,
}

impl Strata {
    /// Counts `(tag, method right)` of every scored window.
    pub fn count(windows: impl IntoIterator<Item = (Tag, bool)>, threshold_s: f64) -> Strata {
        let mut bins = vec![StratumScore::default(); N_STRATA];
        let mut interactive = StratumScore::default();
        for (t, ok) in windows {
            bins[stratum(t.margin_s)].add(ok, t.cv_correct);
            if is_interactive(&t, threshold_s) {
                interactive.add(ok, t.cv_correct);
            }
        }
        Strata { version: STRATA_VERSION, edges_s: EDGES_S.to_vec(), bins, interactive_margin_s: threshold_s, interactive }
    }

    /// Whether these strata were counted by this code with `threshold_s`.
    pub fn is_current(&self, threshold_s: f64) -> bool {
        self.version == STRATA_VERSION && self.interactive_margin_s == threshold_s && self.edges_s == EDGES_S
    }

    /// Windows in every stratum together.
    pub fn total(&self) -> usize {
        self.bins.iter().map(|b| b.n).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_edges_and_interactive_windows() {
        assert_eq!([0.0, 0.49, 0.5, 0.99, 1.0, 1.99, 2.0, 30.0].map(stratum), [0, 0, 1, 1, 2, 2, 3, 3]);
        let t = |m, c| Tag { margin_s: m, cv_correct: c };
        let s = Strata::count([(t(0.2, true), true), (t(0.7, true), false), (t(3.0, false), false), (t(1.5, true), true)], 1.0);
        assert_eq!(s.bins.iter().map(|b| b.n).collect::<Vec<_>>(), vec![1, 1, 1, 1]);
        // Interactive: margin below 1 s (0.2, 0.7) or cv-tta wrong (3.0).
        assert_eq!(s.interactive, StratumScore { n: 3, correct: 1, cv_correct: 2 });
        assert_eq!(s.total(), 4);
        assert!(s.is_current(1.0) && !s.is_current(0.5));
    }
}
