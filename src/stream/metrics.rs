//! Closed-loop metrics, computed only from per-pair records (the `pairs.jsonl` lines),
//! so that anyone can recompute them from the files.
//!
//! For each resolved pair, every prediction made for it has a *horizon*: the time from
//! the prediction to the pair's first crossing of the conflict point. A prediction is
//! correct when `p_pass >= 0.5` exactly when A crossed first; the label follows the
//! offline rule (pass iff A crosses strictly before B, a tie is yield).
//!
//! Three views, from the most to the least comparable with offline accuracy:
//! - **at the trigger** ([`ModelMetrics::trigger_accuracy`]): the pairs that pass the
//!   offline filters (front vehicles, interactive, no third vehicle between, resolved;
//!   `extract`), each scored once, by its prediction at the offline trigger moment, on
//!   the very window an offline dataset would hold: "online = offline" on live data;
//! - **by horizon, per pair** ([`HorizonBin::pair_accuracy`]): in each 0.5 s bin of
//!   the horizon, each pair's share of correct predictions in the bin, averaged over
//!   the pairs with a prediction there, so every pair counts once per bin;
//! - **every prediction** ([`ModelMetrics::accuracy`], `by_horizon` accuracy): every
//!   live pair (every approaching A x every approaching B vehicle, no offline filter)
//!   at every step, so long waits weigh most. Not comparable with offline accuracy.
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One resolved pair and every prediction made for it, per model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PairRecord {
    pub pair_id: String,
    pub domain: String,
    pub veh_a: String,
    pub veh_b: String,
    /// Time of the first crossing of the conflict point, seconds.
    pub t_first_cross_s: f64,
    /// "pass" if A crossed first, else "yield".
    pub label: String,
    /// Model name -> [(prediction time s, p_pass)], oldest first.
    pub predictions: BTreeMap<String, Vec<(f64, f32)>>,
    /// The offline trigger moment (window end, s) when the pair passes the offline
    /// filters, else absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offline_trigger_s: Option<f64>,
    /// The cv-tta margin of the trigger window (`bench::strata::Tag`), seconds, and
    /// whether cv-tta is right on it (with `offline_trigger_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_margin_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_cv_correct: Option<bool>,
}

impl PairRecord {
    pub fn a_passes(&self) -> bool {
        self.label == "pass"
    }
}

/// Accuracy in one horizon bin.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HorizonBin {
    pub from_s: f64,
    pub to_s: f64,
    /// Predictions in the bin, and their accuracy (every prediction counts once).
    pub n: usize,
    pub accuracy: Option<f64>,
    /// Pairs with a prediction in the bin, and the mean over them of each pair's
    /// accuracy in the bin (every pair counts once).
    #[serde(default)]
    pub pairs: usize,
    #[serde(default)]
    pub pair_accuracy: Option<f64>,
}

/// Metrics of one model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ModelMetrics {
    pub model: String,
    pub pairs: usize,
    pub predictions: usize,
    /// Accuracy over every prediction of every resolved live pair (not comparable
    /// with offline accuracy; see the module docs).
    pub accuracy: f64,
    /// Pairs that pass the offline filters and have a prediction at their trigger
    /// moment, and the accuracy of those predictions (comparable with offline).
    #[serde(default)]
    pub trigger_pairs: usize,
    #[serde(default)]
    pub trigger_accuracy: Option<f64>,
    pub by_horizon: Vec<HorizonBin>,
    /// Accuracy of each pair's first prediction.
    pub first_prediction_accuracy: f64,
    /// Mean over pairs of the horizon from which the prediction is correct and stays
    /// correct until the crossing (0 for pairs whose last prediction is wrong), seconds.
    pub mean_stable_correct_horizon_s: f64,
    /// Share of pairs whose last prediction is correct.
    pub final_accuracy: f64,
    /// Mean number of changes of the predicted class per pair.
    pub mean_flips: f64,
    pub brier: f64,
    /// Expected calibration error, 10 equal-width confidence bins.
    pub ece: f64,
}

/// Bin width and last edge of the horizon bins, seconds.
pub const BIN_S: f64 = 0.5;
pub const MAX_HORIZON_S: f64 = 5.0;

/// Metrics of `model` over `pairs` (pairs without predictions by it are skipped).
pub fn compute(model: &str, pairs: &[PairRecord]) -> ModelMetrics {
    let nb = (MAX_HORIZON_S / BIN_S).round() as usize;
    let mut bins = vec![(0usize, 0usize); nb];
    // Per bin: (pairs, sum of per-pair accuracies).
    let mut pair_bins = vec![(0usize, 0.0f64); nb];
    let (mut trig_n, mut trig_ok) = (0usize, 0usize);
    let (mut n, mut correct, mut brier) = (0usize, 0usize, 0.0f64);
    let (mut npairs, mut first_ok, mut final_ok, mut flips, mut stable) = (0usize, 0usize, 0usize, 0usize, 0.0f64);
    let mut conf_bins = vec![(0usize, 0usize, 0.0f64); 10];
    for p in pairs {
        let Some(preds) = p.predictions.get(model).filter(|v| !v.is_empty()) else { continue };
        npairs += 1;
        let y = p.a_passes();
        let ok = |q: f32| (q >= 0.5) == y;
        if let Some(tt) = p.offline_trigger_s {
            if let Some(&(_, q)) = preds.iter().find(|(t, _)| (t - tt).abs() < 1e-6) {
                trig_n += 1;
                trig_ok += ok(q) as usize;
            }
        }
        let mut mine = vec![(0usize, 0usize); nb];
        for &(t, q) in preds {
            let h = p.t_first_cross_s - t;
            n += 1;
            let c = ok(q);
            correct += c as usize;
            brier += (q as f64 - if y { 1.0 } else { 0.0 }).powi(2);
            if h >= 0.0 && h < MAX_HORIZON_S {
                let b = ((h / BIN_S).floor() as usize).min(nb - 1);
                bins[b].0 += 1;
                bins[b].1 += c as usize;
                mine[b].0 += 1;
                mine[b].1 += c as usize;
            }
            let conf = (q.max(1.0 - q)) as f64;
            let k = (((conf - 0.5) / 0.05).floor() as usize).min(9);
            conf_bins[k].0 += 1;
            conf_bins[k].1 += c as usize;
            conf_bins[k].2 += conf;
        }
        for (pb, &(m, c)) in pair_bins.iter_mut().zip(&mine) {
            if m > 0 {
                pb.0 += 1;
                pb.1 += c as f64 / m as f64;
            }
        }
        first_ok += ok(preds[0].1) as usize;
        final_ok += ok(preds[preds.len() - 1].1) as usize;
        flips += preds.windows(2).filter(|w| (w[0].1 >= 0.5) != (w[1].1 >= 0.5)).count();
        // Earliest prediction from which all later ones are correct.
        let mut k = preds.len();
        while k > 0 && ok(preds[k - 1].1) {
            k -= 1;
        }
        if k < preds.len() {
            stable += p.t_first_cross_s - preds[k].0;
        }
    }
    let div = |a: f64, b: usize| if b == 0 { 0.0 } else { a / b as f64 };
    let ece = conf_bins
        .iter()
        .filter(|b| b.0 > 0)
        .map(|&(m, c, s)| (m as f64 / n.max(1) as f64) * (c as f64 / m as f64 - s / m as f64).abs())
        .sum();
    ModelMetrics {
        model: model.to_string(),
        pairs: npairs,
        predictions: n,
        accuracy: div(correct as f64, n),
        trigger_pairs: trig_n,
        trigger_accuracy: (trig_n > 0).then(|| trig_ok as f64 / trig_n as f64),
        by_horizon: bins
            .iter()
            .zip(&pair_bins)
            .enumerate()
            .map(|(i, (&(m, c), &(np, sp)))| HorizonBin {
                from_s: i as f64 * BIN_S,
                to_s: (i + 1) as f64 * BIN_S,
                n: m,
                accuracy: (m > 0).then(|| c as f64 / m as f64),
                pairs: np,
                pair_accuracy: (np > 0).then(|| sp / np as f64),
            })
            .collect(),
        first_prediction_accuracy: div(first_ok as f64, npairs),
        mean_stable_correct_horizon_s: div(stable, npairs),
        final_accuracy: div(final_ok as f64, npairs),
        mean_flips: div(flips as f64, npairs),
        brier: div(brier, n),
        ece,
    }
}

/// The trigger-moment scores of `model` (the pairs of [`ModelMetrics::trigger_accuracy`])
/// per cv-tta margin stratum of the trigger window and on its interactive pairs
/// (`strata`, threshold `threshold_s`); pairs without tags are left out.
pub fn trigger_strata(model: &str, pairs: &[PairRecord], threshold_s: f64) -> crate::strata::Strata {
    let tagged = pairs.iter().filter_map(|p| {
        let (tt, margin_s, cv_correct) = (p.offline_trigger_s?, p.trigger_margin_s?, p.trigger_cv_correct?);
        let &(_, q) = p.predictions.get(model)?.iter().find(|(t, _)| (t - tt).abs() < 1e-6)?;
        Some((crate::strata::Tag { margin_s, cv_correct }, (q >= 0.5) == p.a_passes()))
    });
    crate::strata::Strata::count(tagged, threshold_s)
}

/// Percentile (0..100) of a sample, nearest rank.
pub fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let k = ((q / 100.0) * s.len() as f64).ceil().max(1.0) as usize - 1;
    s[k.min(s.len() - 1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(label: &str, t_cross: f64, preds: &[(f64, f32)]) -> PairRecord {
        PairRecord {
            pair_id: "p".into(),
            domain: "d".into(),
            veh_a: "a".into(),
            veh_b: "b".into(),
            t_first_cross_s: t_cross,
            label: label.into(),
            predictions: [("m".to_string(), preds.to_vec())].into_iter().collect(),
            offline_trigger_s: None,
            trigger_margin_s: None,
            trigger_cv_correct: None,
        }
    }

    #[test]
    fn hand_computed_case() {
        // Pass at t = 10: predictions at 7.2 (wrong), 8.0 (right), 9.6 (right).
        // Yield at t = 20: predictions at 19.0 (right, 0.2), 19.5 (wrong, 0.9).
        let ps = vec![pair("pass", 10.0, &[(7.2, 0.3), (8.0, 0.8), (9.6, 1.0)]), pair("yield", 20.0, &[(19.0, 0.2), (19.5, 0.9)])];
        let m = compute("m", &ps);
        assert_eq!((m.pairs, m.predictions), (2, 5));
        assert!((m.accuracy - 3.0 / 5.0).abs() < 1e-12);
        assert!((m.first_prediction_accuracy - 0.5).abs() < 1e-12);
        assert!((m.final_accuracy - 0.5).abs() < 1e-12);
        assert!((m.mean_flips - 1.0).abs() < 1e-12);
        // Stable-correct horizons: 2.0 s (from 8.0) and 0 (last wrong).
        assert!((m.mean_stable_correct_horizon_s - 1.0).abs() < 1e-12);
        let brier = (0.49 + 0.04 + 0.0 + 0.04 + 0.81) / 5.0;
        assert!((m.brier - brier).abs() < 1e-6);
        // Horizons 2.8, 2.0, 0.4, 1.0, 0.5 -> bins 5, 4, 0, 2, 1.
        let n: Vec<usize> = m.by_horizon.iter().map(|b| b.n).collect();
        assert_eq!(n, vec![1, 1, 1, 0, 1, 1, 0, 0, 0, 0]);
        assert_eq!(m.by_horizon[5].accuracy, Some(0.0));
        assert_eq!(m.by_horizon[1].accuracy, Some(0.0));
        assert_eq!(m.by_horizon[3].accuracy, None);
        assert_eq!((m.trigger_pairs, m.trigger_accuracy), (0, None));
    }

    #[test]
    fn pair_weighting_counts_each_pair_once_per_bin_and_the_trigger_once_per_pair() {
        // Pair 1 (pass at 10): three predictions in bin 0 (h = 0.1, 0.2, 0.3), 2 wrong.
        // Pair 2 (yield at 20): one right prediction in bin 0 (h = 0.4) and one at its
        // offline trigger (t = 18.0, h = 2.0, wrong).
        let mut p2 = pair("yield", 20.0, &[(18.0, 0.7), (19.6, 0.1)]);
        p2.offline_trigger_s = Some(18.0);
        let ps = vec![pair("pass", 10.0, &[(9.7, 0.9), (9.8, 0.2), (9.9, 0.3)]), p2];
        let m = compute("m", &ps);
        let b0 = &m.by_horizon[0];
        assert_eq!((b0.n, b0.pairs), (4, 2));
        assert!((b0.accuracy.unwrap() - 0.5).abs() < 1e-12, "every prediction: 2 of 4");
        assert!((b0.pair_accuracy.unwrap() - (1.0 / 3.0 + 1.0) / 2.0).abs() < 1e-12, "per pair: (1/3 + 1) / 2");
        assert_eq!((m.trigger_pairs, m.trigger_accuracy), (1, Some(0.0)));
    }

    #[test]
    fn trigger_strata_count_each_tagged_pair_once_by_its_trigger_prediction() {
        // Pass, margin 0.3 s, cv-tta right, predicted right at the trigger (t = 5).
        let mut a = pair("pass", 10.0, &[(4.0, 0.1), (5.0, 0.9)]);
        (a.offline_trigger_s, a.trigger_margin_s, a.trigger_cv_correct) = (Some(5.0), Some(0.3), Some(true));
        // Yield, margin 3 s, cv-tta wrong, predicted wrong at the trigger (t = 7).
        let mut b = pair("yield", 10.0, &[(7.0, 0.8)]);
        (b.offline_trigger_s, b.trigger_margin_s, b.trigger_cv_correct) = (Some(7.0), Some(3.0), Some(false));
        // No tag (not at a trigger): left out.
        let c = pair("pass", 10.0, &[(7.0, 0.8)]);
        let s = trigger_strata("m", &[a, b, c], 1.0);
        let n: Vec<usize> = s.bins.iter().map(|x| x.n).collect();
        assert_eq!(n, vec![1, 0, 0, 1]);
        assert_eq!((s.bins[0].correct, s.bins[0].cv_correct, s.bins[3].correct, s.bins[3].cv_correct), (1, 1, 0, 0));
        assert_eq!((s.interactive.n, s.interactive.correct, s.interactive.cv_correct), (2, 1, 1), "margin < 1 s, and cv-tta wrong");
    }

    #[test]
    fn perfectly_calibrated_confident_model_has_zero_ece() {
        let ps = vec![pair("pass", 1.0, &[(0.5, 1.0)]), pair("yield", 1.0, &[(0.5, 0.0)])];
        let m = compute("m", &ps);
        assert!(m.ece.abs() < 1e-9 && m.brier.abs() < 1e-9 && m.accuracy == 1.0);
    }
}
