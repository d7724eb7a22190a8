//! Physics reference predictors: rules on the same input windows as every learned
//! method, that show what learning adds over kinematics. They are registry entries
//! with `reference: true`, have no weights trained by the epoch loop (the loop runs no
//! epoch for them) and see physical units by undoing the model's input normaliser
//! ([`Algorithm::attach_normalizer`]).
//!
//! Both start from each vehicle's constant-velocity time to arrival at the conflict
//! point at the window's last step `T` (10 Hz, `dt` = 0.1 s, Frenét `s` < 0 before the
//! conflict point):
//!
//! `v = (s_T - s_{T-1}) / dt`; `TTA = -s_T / v` if `s_T < 0` and `v > 0`; `TTA = 0` if
//! `s_T >= 0` (at or past the point); `TTA = +inf` if `s_T < 0` and `v <= 0` (standing
//! or moving away: it does not arrive under constant velocity).
//!
//! - **`cv-tta`**: A passes iff `TTA_A < TTA_B`. A tie, both infinite included, is
//!   `yield`, the tie rule of the offline labels (`extract`: pass iff A crosses
//!   strictly before B). No parameters.
//! - **`gap-tta`**: gap acceptance: A passes iff `TTA_B - TTA_A > g`, with the critical
//!   gap `g` (seconds) fitted on the training split of the source domains by a grid
//!   search over [-`GAP_RANGE_S`, `GAP_RANGE_S`] in steps of `GAP_STEP_S`, maximising
//!   accuracy (ties: the smallest `|g|`, then the smaller `g`). `g` is its one weight
//!   (`gap_s`, saved in `weights.safetensors`). The same tie rule: exactly at the
//!   threshold is `yield`.
//!
//! Output: `p_pass = sigmoid((TTA_B - TTA_A - g) / tta_scale_s)` (`g` = 0 for
//! `cv-tta`), clipped to [`P_FLOOR`, 1 - `P_FLOOR`] so that cross-entropy stays finite
//! (at most ln(1 / `P_FLOOR`) = 6.9 nats per window), and kept at least `P_MARGIN`
//! from 0.5 on the rule's side, so that `p_pass > p_yield` (the evaluator) and
//! `p_pass >= 0.5` (the stream metrics) are both exactly the rule; a tie (both TTAs
//! infinite included) is `0.5 - P_MARGIN`, i.e. yield. Infinite differences give the
//! clipped extremes.
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `tta_scale_s` | 0.5 | width of the logistic that turns the TTA difference into a probability, seconds | (0, 100] |
use super::{check, typed_hparams, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::algorithms::common::require_default_spec;
use crate::nn::data::{Split, TrainData};
use crate::nn::normalizer::Window;
pub use crate::nn::features::{cv_tta_s, tta_difference_s, STEP_S};
pub use crate::nn::normalizer::unnormalize;
use crate::nn::{Normalizer, DEVICE};
use candle_core::Tensor;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Probability floor of the output (so cross-entropy is at most ln 1000 nats).
pub const P_FLOOR: f64 = 1e-3;
/// Smallest distance of a decided output from 0.5.
pub const P_MARGIN: f64 = 1e-6;
/// Half-width of `gap-tta`'s grid of critical gaps, seconds.
pub const GAP_RANGE_S: f64 = 5.0;
/// Step of `gap-tta`'s grid, seconds.
pub const GAP_STEP_S: f64 = 0.05;
/// Name of `gap-tta`'s one weight.
pub const GAP_TENSOR: &str = "gap_s";

/// Hyperparameters of the physics references (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsHparams {
    pub tta_scale_s: f64,
}

impl Default for PhysicsHparams {
    fn default() -> Self {
        PhysicsHparams { tta_scale_s: 0.5 }
    }
}

impl Hparams for PhysicsHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("physics reference", "tta_scale_s", self.tta_scale_s > 0.0 && self.tta_scale_s <= 100.0, "in (0, 100]", self.tta_scale_s)
    }
}

/// Which rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// `cv-tta`: the earlier constant-velocity arrival passes.
    ConstantVelocity,
    /// `gap-tta`: A passes iff B arrives more than the fitted critical gap after A.
    GapAcceptance,
}

/// A physics reference predictor.
pub struct Physics {
    name: &'static str,
    rule: Rule,
    hp: PhysicsHparams,
    normalizer: Option<Normalizer>,
    /// Critical gap `g`, seconds (0 for `cv-tta`; `gap-tta` before fitting: 0).
    gap_s: f64,
}

/// Registry constructor.
pub fn build(name: &'static str, rule: Rule, spec: &InputSpec, hp: &serde_json::Value) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    require_default_spec(name, spec)?;
    Ok(Box::new(Physics { name, rule, hp: typed_hparams(name, hp)?, normalizer: None, gap_s: 0.0 }))
}

impl Physics {
    /// The fitted critical gap, seconds.
    pub fn gap_s(&self) -> f64 {
        self.gap_s
    }

    fn normalizer(&self) -> Result<&Normalizer, AlgorithmError> {
        self.normalizer.as_ref().ok_or(AlgorithmError::Unsupported { algorithm: self.name, msg: "no input normaliser attached (the rule needs physical units)".into() })
    }

    /// `p_pass` of a TTA difference (module doc).
    fn p_pass(&self, diff_s: f64) -> f64 {
        let margin = diff_s - self.gap_s;
        if margin.is_nan() {
            return 0.5 - P_MARGIN;
        }
        let p = (1.0 / (1.0 + (-margin / self.hp.tta_scale_s).exp())).clamp(P_FLOOR, 1.0 - P_FLOOR);
        if margin > 0.0 {
            p.max(0.5 + P_MARGIN)
        } else {
            p.min(0.5 - P_MARGIN)
        }
    }

    /// The raw windows of a normalised split.
    fn raw(&self, split: &Split) -> Result<Vec<Window>, AlgorithmError> {
        let n = self.normalizer()?;
        Ok(split.x.iter().map(|w| unnormalize(n, w)).collect())
    }
}

/// Number of windows of `diffs` the rule "pass iff `diff > g`" gets right.
fn correct_at(diffs: &[(f64, u32)], g: f64) -> usize {
    diffs.iter().filter(|(d, y)| u32::from(*d - g > 0.0) == *y).count()
}

impl Algorithm for Physics {
    fn name(&self) -> &'static str {
        self.name
    }
    fn n_params(&self) -> usize {
        match self.rule {
            Rule::ConstantVelocity => 0,
            Rule::GapAcceptance => 1,
        }
    }
    fn hparams(&self) -> serde_json::Value {
        serde_json::to_value(&self.hp).expect("hyperparameters serialise")
    }
    fn trains_by_epochs(&self) -> bool {
        false
    }
    fn attach_normalizer(&mut self, normalizer: &Normalizer) {
        self.normalizer = Some(normalizer.clone());
    }
    fn fit_direct(&mut self, data: &TrainData) -> Result<(), AlgorithmError> {
        self.attach_normalizer(&data.normalizer);
        if self.rule == Rule::ConstantVelocity {
            return Ok(());
        }
        let raw = self.raw(&data.train)?;
        let diffs: Vec<(f64, u32)> = raw.iter().zip(&data.train.y).map(|(w, &y)| (tta_difference_s(w), y)).collect();
        let steps = (GAP_RANGE_S / GAP_STEP_S).round() as i64;
        let mut best: Option<(usize, f64)> = None;
        for k in -steps..=steps {
            let g = k as f64 * GAP_STEP_S;
            let c = correct_at(&diffs, g);
            let better = match best {
                None => true,
                Some((bc, bg)) => c > bc || (c == bc && (g.abs() < bg.abs() || (g.abs() == bg.abs() && g < bg))),
            };
            if better {
                best = Some((c, g));
            }
        }
        self.gap_s = best.map_or(0.0, |b| b.1);
        Ok(())
    }
    fn update(&mut self, _batch: &Batch) -> Result<Losses, AlgorithmError> {
        Err(AlgorithmError::Unsupported { algorithm: self.name, msg: "a reference rule has no training step (it is fitted by fit_direct)".into() })
    }
    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        let raw = crate::nn::normalizer::raw_windows(self.normalizer()?, x, n)?;
        let out: Vec<f32> = raw
            .iter()
            .flat_map(|w| {
                let p = self.p_pass(tta_difference_s(w)) as f32;
                [1.0 - p, p]
            })
            .collect();
        Ok(Tensor::from_vec(out, (n, 2), &DEVICE)?)
    }
    fn state(&self) -> Result<Vec<(String, Tensor)>, AlgorithmError> {
        Ok(match self.rule {
            Rule::ConstantVelocity => Vec::new(),
            Rule::GapAcceptance => vec![(GAP_TENSOR.to_string(), Tensor::from_vec(vec![self.gap_s as f32], 1, &DEVICE)?)],
        })
    }
    fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<(), String> {
        if let Some(extra) = state.keys().find(|k| !(self.rule == Rule::GapAcceptance && *k == GAP_TENSOR)) {
            return Err(format!("unexpected tensor '{extra}'"));
        }
        if self.rule == Rule::GapAcceptance {
            let t = state.get(GAP_TENSOR).ok_or_else(|| format!("missing tensor '{GAP_TENSOR}'"))?;
            let v = t.flatten_all().and_then(|t| t.to_vec1::<f32>()).map_err(|e| format!("tensor '{GAP_TENSOR}': {e}"))?;
            match v.as_slice() {
                [g] if g.is_finite() => self.gap_s = *g as f64,
                _ => return Err(format!("tensor '{GAP_TENSOR}' must hold one finite value, got {v:?}")),
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cv_tta_handles_stopped_passed_and_moving_vehicles() {
        assert_eq!(cv_tta_s(-11.0, -10.0), 1.0, "10 m at 10 m/s");
        assert_eq!(cv_tta_s(-10.0, -10.0), f64::INFINITY, "standing");
        assert_eq!(cv_tta_s(-9.0, -10.0), f64::INFINITY, "moving away");
        assert_eq!(cv_tta_s(-1.0, 0.0), 0.0, "at the point");
        assert_eq!(cv_tta_s(1.0, 2.0), 0.0, "past the point");
    }

    #[test]
    fn p_pass_is_the_rule_and_stays_inside_the_floor() {
        let a = Physics { name: "cv-tta", rule: Rule::ConstantVelocity, hp: PhysicsHparams::default(), normalizer: None, gap_s: 0.0 };
        assert_eq!(a.p_pass(0.0), 0.5 - P_MARGIN, "a tie is yield");
        assert_eq!(a.p_pass(f64::NAN), 0.5 - P_MARGIN, "both never arrive: a tie");
        assert!(a.p_pass(1e-12) > 0.5 && a.p_pass(-1e-12) < 0.5);
        assert_eq!(a.p_pass(f64::INFINITY), 1.0 - P_FLOOR);
        assert_eq!(a.p_pass(f64::NEG_INFINITY), P_FLOOR);
        let g = Physics { gap_s: 1.0, rule: Rule::GapAcceptance, ..a };
        assert!(g.p_pass(0.9) < 0.5 && g.p_pass(1.1) > 0.5 && g.p_pass(1.0) < 0.5);
    }

    #[test]
    fn gap_tta_fits_the_best_gap_of_the_grid_and_keeps_it_through_its_state() {
        let samples = crate::nn::synthetic::synthetic_domains(&["A", "B"], 60, 2);
        let data = TrainData::from_samples(&samples, &["A".into(), "B".into()], 0.2, &mut crate::algorithms::rng_for(0, "split")).unwrap();
        let mut g = build("gap-tta", Rule::GapAcceptance, &InputSpec::default(), &serde_json::to_value(PhysicsHparams::default()).unwrap()).unwrap();
        g.fit_direct(&data).unwrap();
        // Brute force over the same grid, on windows un-normalised independently.
        // Each training window's raw sample, found by its normalised form.
        let diffs: Vec<(f64, u32)> = data
            .train
            .x
            .iter()
            .zip(&data.train.y)
            .map(|(x, &y)| (tta_difference_s(&samples.iter().find(|s| data.normalizer.apply(&s.features()) == *x).unwrap().features()), y))
            .collect();
        let best = (-100..=100).map(|k| correct_at(&diffs, k as f64 * GAP_STEP_S)).max().unwrap();
        let state: HashMap<String, Tensor> = g.state().unwrap().into_iter().collect();
        let fitted = state[GAP_TENSOR].to_vec1::<f32>().unwrap()[0] as f64;
        assert_eq!(correct_at(&diffs, fitted), best, "gap {fitted} s is not the best of the grid");
        let mut h = build("gap-tta", Rule::GapAcceptance, &InputSpec::default(), &serde_json::to_value(PhysicsHparams::default()).unwrap()).unwrap();
        h.load_state(&state).unwrap();
        assert_eq!(h.state().unwrap()[0].1.to_vec1::<f32>().unwrap(), vec![fitted as f32]);
        assert!(h.load_state(&HashMap::new()).unwrap_err().contains(GAP_TENSOR));
    }
}
