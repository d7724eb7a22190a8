//! Per-input standardisation, fitted on the training split only and saved as
//! `normalizer.json` beside the weights, so a loaded model sees inputs exactly as the
//! trained one did. The normaliser is also the model's data front end: it knows the
//! input representation (`features`, `nn::features::Features`) and turns a raw window
//! into the model's standardised inputs ([`Normalizer::apply`]).
pub use super::features::Window;
use super::features::{inputs, Features};
use crate::sample::{N_FEATURES, WINDOW_STEPS};
use serde::{Deserialize, Serialize};


/// Smallest standard deviation an input is divided by, in the input's unit (m, s or
/// m/s^2). A spread below 0.1 (e.g. d on a domain whose vehicles keep to the lane
/// centre, or exactly 0 without the sublane model) is treated as 0.1, so sub-decimetre
/// jitter stays below 1 after scaling instead of being blown up to unit variance, and
/// a constant input maps to 0.
pub const STD_FLOOR_M: f32 = 0.1;

/// `x' = (x - mean) / max(std, STD_FLOOR_M)` per input of a step (raw: s_A, d_A, s_B,
/// d_B), statistics pooled over all steps of all training windows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// The input representation (absent from the file for `raw`, so raw models' files
    /// are what they were before the representation was a choice).
    #[serde(default, skip_serializing_if = "Features::is_raw")]
    pub features: Features,
    /// Input means, one per input of a step (units of the inputs).
    pub mean: Vec<f32>,
    /// Input standard deviations, at least [`STD_FLOOR_M`].
    pub std: Vec<f32>,
}

impl Normalizer {
    /// Fits on the raw inputs of `windows` (the training split). An empty set gives
    /// the identity.
    pub fn fit(windows: &[Window]) -> Normalizer {
        Self::fit_features(Features::Raw, windows)
    }

    /// Fits on the inputs `features` of `windows`.
    pub fn fit_features(features: Features, windows: &[Window]) -> Normalizer {
        let width = features.width();
        let n = (windows.len() * WINDOW_STEPS) as f64;
        let xs: Vec<Vec<f32>> = windows.iter().map(|w| inputs(features, w)).collect();
        let mut sum = vec![0f64; width];
        let mut sq = vec![0f64; width];
        for x in &xs {
            for step in x.chunks_exact(width) {
                for f in 0..width {
                    sum[f] += step[f] as f64;
                }
            }
        }
        let mean: Vec<f64> = (0..width).map(|f| if n > 0.0 { sum[f] / n } else { 0.0 }).collect();
        for x in &xs {
            for step in x.chunks_exact(width) {
                for f in 0..width {
                    sq[f] += (step[f] as f64 - mean[f]).powi(2);
                }
            }
        }
        let std = (0..width)
            .map(|f| {
                let s = if n > 1.0 { (sq[f] / (n - 1.0)).sqrt() } else { 0.0 };
                (s as f32).max(STD_FLOOR_M)
            })
            .collect();
        Normalizer { features, mean: mean.into_iter().map(|m| m as f32).collect(), std }
    }

    /// The identity for `features` (mean 0, std 1).
    pub fn identity(features: Features) -> Normalizer {
        Normalizer { features, mean: vec![0.0; features.width()], std: vec![1.0; features.width()] }
    }

    /// Inputs per step.
    pub fn width(&self) -> usize {
        self.features.width()
    }

    /// The model's standardised inputs of a raw window: `WINDOW_STEPS` steps of
    /// [`Self::width`] values, step after step.
    pub fn apply(&self, w: &Window) -> Vec<f32> {
        let width = self.width();
        let mut x = inputs(self.features, w);
        for step in x.chunks_exact_mut(width) {
            for f in 0..width {
                step[f] = (step[f] - self.mean[f]) / self.std[f];
            }
        }
        x
    }

    /// Why this normaliser cannot be used (a read file), if it cannot: one mean and
    /// one std per input, all finite, std > 0.
    pub fn problem(&self) -> Option<String> {
        let w = self.width();
        if self.mean.len() != w || self.std.len() != w {
            return Some(format!("features '{}' need {w} means and {w} stds, got {} and {}", self.features, self.mean.len(), self.std.len()));
        }
        if self.mean.iter().chain(&self.std).any(|v| !v.is_finite()) || self.std.iter().any(|s| *s <= 0.0) {
            return Some(format!("mean {:?} and std {:?} must be finite, std > 0", self.mean, self.std));
        }
        None
    }
}

/// The raw window (metres) of one normalised raw input (`WINDOW_STEPS` steps of
/// `s_A, d_A, s_B, d_B`, step after step): `x = x' std + mean` per feature.
///
/// # Panics
/// If `n` is not a normaliser of raw inputs, or `x` does not hold one window of them.
pub fn unnormalize(n: &Normalizer, x: &[f32]) -> Window {
    assert!(n.features.is_raw() && x.len() == WINDOW_STEPS * N_FEATURES, "unnormalize: a raw window, got {} values with {} inputs", x.len(), n.features);
    let mut out: Window = [[0.0; N_FEATURES]; WINDOW_STEPS];
    for (t, step) in out.iter_mut().enumerate() {
        for (f, v) in step.iter_mut().enumerate() {
            *v = x[t * N_FEATURES + f] * n.std[f] + n.mean[f];
        }
    }
    out
}

/// The raw windows (metres) of a normalised time-major batch `x: [T * n, 4]` (rows
/// `t * n .. (t + 1) * n` hold step `t`) of raw inputs.
pub fn raw_windows(n_norm: &Normalizer, x: &candle_core::Tensor, n: usize) -> candle_core::Result<Vec<Window>> {
    if !n_norm.features.is_raw() || x.dims2()?.1 != N_FEATURES {
        candle_core::bail!("raw windows: the inputs are '{}' ({:?}), not the raw s, d of both vehicles", n_norm.features, x.dims());
    }
    let rows = x.to_vec2::<f32>()?;
    Ok((0..n)
        .map(|b| {
            let mut w = Vec::with_capacity(WINDOW_STEPS * N_FEATURES);
            for t in 0..WINDOW_STEPS {
                w.extend_from_slice(&rows[t * n + b]);
            }
            unnormalize(n_norm, &w)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn windows(d_a: impl Fn(usize) -> f32) -> Vec<Window> {
        (0..50).map(|i| std::array::from_fn(|k| [-(30.0 + i as f32 + k as f32), d_a(i * WINDOW_STEPS + k), -(20.0 + i as f32), 0.0])).collect()
    }

    #[test]
    fn tiny_or_zero_spread_is_not_amplified() {
        // d_A jitters by +-1 mm, d_B is exactly 0; s has a spread of metres.
        let w = windows(|j| if j % 2 == 0 { 0.001 } else { -0.001 });
        let n = Normalizer::fit(&w);
        assert_eq!(n.std[1], STD_FLOOR_M);
        assert_eq!(n.std[3], STD_FLOOR_M);
        assert!(n.std[0] > 10.0);
        let x = n.apply(&w[7]);
        assert!(x.chunks_exact(N_FEATURES).all(|r| r[1].abs() <= 0.011 && r[3] == 0.0), "jitter amplified: {x:?}");
        // A real lateral spread of about 0.4 m is scaled to unit variance as usual.
        let w = windows(|j| 0.4 * ((j as f32) * 1.3).sin() * std::f32::consts::SQRT_2);
        let n = Normalizer::fit(&w);
        assert!((n.std[1] - 0.4).abs() < 0.02, "{}", n.std[1]);
    }

    #[test]
    fn a_raw_file_has_no_features_field_and_other_representations_are_standardised() {
        let w = windows(|j| 0.3 * ((j as f32) * 0.7).cos());
        let raw = Normalizer::fit(&w);
        let json = serde_json::to_string(&raw).unwrap();
        assert!(json.starts_with(r#"{"mean":["#) && !json.contains("features"), "{json}");
        assert_eq!(serde_json::from_str::<Normalizer>(&json).unwrap(), raw);
        for f in [Features::Tta, Features::RawTta] {
            let n = Normalizer::fit_features(f, &w);
            assert!(n.problem().is_none());
            let back: Normalizer = serde_json::from_str(&serde_json::to_string(&n).unwrap()).unwrap();
            assert_eq!(back, n);
            let width = f.width();
            let xs: Vec<f32> = w.iter().flat_map(|w| n.apply(w)).collect();
            for c in 0..width {
                let col: Vec<f64> = xs.chunks_exact(width).map(|r| r[c] as f64).collect();
                let m = col.iter().sum::<f64>() / col.len() as f64;
                assert!(m.abs() < 1e-3, "{f} input {c}: mean {m}");
            }
        }
        let short = Normalizer { features: Features::Tta, ..raw };
        assert!(short.problem().unwrap().contains("7 means"), "{:?}", short.problem());
    }
}
