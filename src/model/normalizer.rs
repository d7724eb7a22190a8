//! Per-feature input standardisation, fitted on the training split only and saved as
//! `normalizer.json` beside the weights, so a loaded model sees inputs exactly as the
//! trained one did.
use crate::dataset::{N_FEATURES, WINDOW_STEPS};
use serde::{Deserialize, Serialize};

/// A raw window: `WINDOW_STEPS` steps of (s_A, d_A, s_B, d_B), metres.
pub type Window = [[f32; N_FEATURES]; WINDOW_STEPS];

/// `x' = (x - mean) / std` per feature (s_A, d_A, s_B, d_B), statistics pooled over
/// all steps of all training windows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Feature means, metres.
    pub mean: [f32; N_FEATURES],
    /// Feature standard deviations, metres (1 where the training data is constant).
    pub std: [f32; N_FEATURES],
}

impl Normalizer {
    /// Fits on `windows` (the training split). An empty set gives the identity.
    pub fn fit(windows: &[Window]) -> Normalizer {
        let n = (windows.len() * WINDOW_STEPS) as f64;
        let mut sum = [0f64; N_FEATURES];
        let mut sq = [0f64; N_FEATURES];
        for w in windows {
            for step in w {
                for f in 0..N_FEATURES {
                    sum[f] += step[f] as f64;
                }
            }
        }
        let mean: [f64; N_FEATURES] = std::array::from_fn(|f| if n > 0.0 { sum[f] / n } else { 0.0 });
        for w in windows {
            for step in w {
                for f in 0..N_FEATURES {
                    sq[f] += (step[f] as f64 - mean[f]).powi(2);
                }
            }
        }
        let std = std::array::from_fn(|f| {
            let s = if n > 1.0 { (sq[f] / (n - 1.0)).sqrt() } else { 0.0 };
            if s > 1e-6 { s as f32 } else { 1.0 }
        });
        Normalizer { mean: mean.map(|m| m as f32), std }
    }

    pub fn apply(&self, w: &Window) -> Window {
        let mut out = *w;
        for step in &mut out {
            for f in 0..N_FEATURES {
                step[f] = (step[f] - self.mean[f]) / self.std[f];
            }
        }
        out
    }
}
