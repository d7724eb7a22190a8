//! A sample: one labelled two-vehicle interaction with its window of motion, the unit
//! that extraction produces, datasets store and predictors read. Frenét coordinates
//! are defined in `math::frenet` (`s` < 0 before the conflict point).
//!
//! Labels: class 1 = `pass` (vehicle A crosses the conflict point first), class 0 =
//! `yield` (B crosses first).
use serde::{Deserialize, Serialize};

/// Steps per window (1 s at 10 Hz).
pub const WINDOW_STEPS: usize = 10;
/// Features per step fed to predictors: s_A, d_A, s_B, d_B.
pub const N_FEATURES: usize = 4;

/// Interaction outcome for vehicle A.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Label {
    /// B crosses the conflict point first (class 0).
    Yield,
    /// A crosses the conflict point first (class 1).
    Pass,
}

impl Label {
    pub fn class(self) -> usize {
        match self {
            Label::Yield => 0,
            Label::Pass => 1,
        }
    }
    pub fn from_class(c: usize) -> Label {
        if c == 1 { Label::Pass } else { Label::Yield }
    }
}

/// One step of a window: both vehicles in their own path's Frenét frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowStep {
    /// Simulation time, seconds.
    pub t_s: f64,
    pub s_a_m: f64,
    pub d_a_m: f64,
    pub s_b_m: f64,
    pub d_b_m: f64,
    pub v_a_mps: f64,
    pub v_b_mps: f64,
}

/// One labelled interaction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub sample_id: String,
    pub domain: String,
    pub veh_a: String,
    pub veh_b: String,
    pub conflict_x_m: f64,
    pub conflict_y_m: f64,
    /// Time of the window's last step, seconds.
    pub window_end_s: f64,
    /// Time-to-arrival of the first vehicle at the conflict point at the window's end
    /// (the moment the window was cut), seconds.
    pub window_end_tta_s: f64,
    /// Time at which A (B) reached the conflict point, seconds.
    pub t_cross_a_s: f64,
    pub t_cross_b_s: f64,
    pub label: Label,
    /// `WINDOW_STEPS` steps, oldest first.
    pub window: Vec<WindowStep>,
}

impl WindowStep {
    /// The first field that is not a finite number (NaN or infinite) and its value, if
    /// any: one such value would poison the normaliser and every window after it.
    pub fn non_finite_field(&self) -> Option<(&'static str, f64)> {
        [
            ("t_s", self.t_s),
            ("s_a_m", self.s_a_m),
            ("d_a_m", self.d_a_m),
            ("s_b_m", self.s_b_m),
            ("d_b_m", self.d_b_m),
            ("v_a_mps", self.v_a_mps),
            ("v_b_mps", self.v_b_mps),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
    }
}

impl Sample {
    /// The predictor input: `[WINDOW_STEPS][N_FEATURES]` = (s_A, d_A, s_B, d_B) per step.
    pub fn features(&self) -> [[f32; N_FEATURES]; WINDOW_STEPS] {
        let mut x = [[0f32; N_FEATURES]; WINDOW_STEPS];
        for (row, w) in x.iter_mut().zip(&self.window) {
            *row = [w.s_a_m as f32, w.d_a_m as f32, w.s_b_m as f32, w.d_b_m as f32];
        }
        x
    }
}

/// Spread of the lateral offsets of a set of samples, metres: the standard deviation
/// of `d_a_m` and of `d_b_m` over every step of every window (one value per path).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LateralSpread {
    pub std_d_a_m: f64,
    pub std_d_b_m: f64,
}

impl LateralSpread {
    /// Population standard deviations over all window steps (0 for no samples).
    pub fn of(samples: &[Sample]) -> LateralSpread {
        let std = |f: fn(&WindowStep) -> f64| {
            let xs: Vec<f64> = samples.iter().flat_map(|s| s.window.iter().map(f)).collect();
            if xs.is_empty() {
                return 0.0;
            }
            let m = xs.iter().sum::<f64>() / xs.len() as f64;
            (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
        };
        LateralSpread { std_d_a_m: std(|w| w.d_a_m), std_d_b_m: std(|w| w.d_b_m) }
    }
}
