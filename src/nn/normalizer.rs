//! Per-feature input standardisation, fitted on the training split only and saved as
//! `normalizer.json` beside the weights, so a loaded model sees inputs exactly as the
//! trained one did.
use crate::sample::{N_FEATURES, WINDOW_STEPS};
use serde::{Deserialize, Serialize};

/// A raw window: `WINDOW_STEPS` steps of (s_A, d_A, s_B, d_B), metres.
pub type Window = [[f32; N_FEATURES]; WINDOW_STEPS];

/// Smallest standard deviation a feature is divided by, metres. Every feature is a
/// distance; a spread below 0.1 m (e.g. d on a domain whose vehicles keep to the lane
/// centre, or exactly 0 without the sublane model) is treated as 0.1 m, so sub-
/// decimetre jitter stays below 1 after scaling instead of being blown up to unit
/// variance, and a constant feature maps to 0.
pub const STD_FLOOR_M: f32 = 0.1;

/// `x' = (x - mean) / max(std, STD_FLOOR_M)` per feature (s_A, d_A, s_B, d_B),
/// statistics pooled over all steps of all training windows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Feature means, metres.
    pub mean: [f32; N_FEATURES],
    /// Feature standard deviations, metres, at least [`STD_FLOOR_M`].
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
            (s as f32).max(STD_FLOOR_M)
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
        assert!(x.iter().all(|r| r[1].abs() <= 0.011 && r[3] == 0.0), "jitter amplified: {x:?}");
        // A real lateral spread of about 0.4 m is scaled to unit variance as usual.
        let w = windows(|j| 0.4 * ((j as f32) * 1.3).sin() * std::f32::consts::SQRT_2);
        let n = Normalizer::fit(&w);
        assert!((n.std[1] - 0.4).abs() < 0.02, "{}", n.std[1]);
    }
}
