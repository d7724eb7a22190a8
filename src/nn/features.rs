//! The input representations of a window, computed from the window alone (its own
//! steps, never a label or a step after its end), in one place: the per-step inputs
//! of the learned methods (hyperparameter `features`, [`Features`]) and the
//! window-level physics features of the references.
//!
//! Times to arrival and their difference do not change when a road is scaled and its
//! traffic with it, which raw distances and speeds do; the references that learn on
//! these features (`logistic-tta`, `forest-tta` in `algorithms::tta_refs`) and the
//! physics rules (`cv-tta`, `gap-tta`) read them from here, and every learned method
//! can take them per step as its input (`features = "tta"` or `"raw+tta"`).
//!
//! Inputs are raw windows (metres, 10 Hz; undo a model's normaliser with
//! [`unnormalize`]), Frenét `s` < 0 before the conflict point. At a step `t`, with
//! `dt` = [`STEP_S`]:
//!
//! | feature | unit | definition |
//! | --- | --- | --- |
//! | `tta_a_s`, `tta_b_s` | s | [`cv_tta_s`] of `s_{t-1}`, `s_t`, capped at [`TTA_CAP_S`] (a vehicle that does not arrive at constant speed gets the cap) |
//! | `tta_diff_s` | s | `tta_b_s - tta_a_s` (of the capped values) |
//! | `acc_a_mps2`, `acc_b_mps2` | m/s^2 | `(s_t - 2 s_{t-1} + s_{t-2}) / dt^2` |
//! | `d_a_m`, `d_b_m` | m | lateral offset `d_t` from the vehicle's reference path |
//!
//! The window-level features ([`tta_features`]) are these at the window's last step.
//! Per step ([`step_tta_features`]), step `t` reads the steps `<= t` only, so a
//! feature never depends on a later step. Steps 0 and 1 lack the earlier steps the
//! definitions read: step 0 has no velocity (its TTAs are taken at speed 0, i.e. the
//! cap, or 0 at or past the point) and its accelerations are 0; step 1's
//! accelerations are 0.
//!
//! The per-step inputs of a learned method (`features`):
//!
//! | value | per step | width |
//! | --- | --- | --- |
//! | `raw` (default) | `s_a_m, d_a_m, s_b_m, d_b_m` | 4 |
//! | `tta` | the seven features above, in [`TTA_NAMES`] order | 7 |
//! | `raw+tta` | the four raw values, then the seven | 11 |
//!
//! Each input is standardised by the model's normaliser (`nn::normalizer`), fitted on
//! the source domains' training windows and saved with the model.
use crate::sample::{N_FEATURES, WINDOW_STEPS};
use serde::{Deserialize, Serialize};

/// A raw window: `WINDOW_STEPS` steps of (s_A, d_A, s_B, d_B), metres.
pub type Window = [[f32; N_FEATURES]; WINDOW_STEPS];

/// Time between two window steps, seconds (the datasets' 10 Hz).
pub const STEP_S: f64 = 0.1;
/// Largest time to arrival the features carry, seconds.
pub const TTA_CAP_S: f64 = 30.0;
/// Number of features of [`tta_features`].
pub const N_TTA: usize = 7;
/// Names of [`tta_features`]' values, in order (units in the name).
pub const TTA_NAMES: [&str; N_TTA] = ["tta_a_s", "tta_b_s", "tta_diff_s", "acc_a_mps2", "acc_b_mps2", "d_a_m", "d_b_m"];
/// Names of the raw inputs per step, in order.
pub const RAW_NAMES: [&str; N_FEATURES] = ["s_a_m", "d_a_m", "s_b_m", "d_b_m"];

/// The per-step input representation of a learned method (module table): the
/// hyperparameter `features` of every learned registry entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Features {
    /// `s, d` of both vehicles (metres).
    #[default]
    #[serde(rename = "raw")]
    Raw,
    /// Times to arrival, their difference, accelerations and lateral offsets.
    #[serde(rename = "tta")]
    Tta,
    /// Both, raw first.
    #[serde(rename = "raw+tta")]
    RawTta,
}

impl Features {
    /// Every value, in the order of the module table.
    pub const ALL: [Features; 3] = [Features::Raw, Features::Tta, Features::RawTta];

    /// Inputs per step.
    pub fn width(self) -> usize {
        match self {
            Features::Raw => N_FEATURES,
            Features::Tta => N_TTA,
            Features::RawTta => N_FEATURES + N_TTA,
        }
    }

    /// The value as written in hyperparameters (`raw`, `tta`, `raw+tta`).
    pub fn as_str(self) -> &'static str {
        match self {
            Features::Raw => "raw",
            Features::Tta => "tta",
            Features::RawTta => "raw+tta",
        }
    }

    pub fn is_raw(&self) -> bool {
        *self == Features::Raw
    }

    /// The names of the inputs of a step, in order (units in the name).
    pub fn names(self) -> Vec<&'static str> {
        match self {
            Features::Raw => RAW_NAMES.to_vec(),
            Features::Tta => TTA_NAMES.to_vec(),
            Features::RawTta => RAW_NAMES.iter().chain(&TTA_NAMES).copied().collect(),
        }
    }

    /// The representation of `width` inputs per step, if any.
    pub fn of_width(width: usize) -> Option<Features> {
        Features::ALL.into_iter().find(|f| f.width() == width)
    }

    /// The columns of a step that describe vehicle A alone, B alone (in corresponding
    /// order) and both (e.g. the TTA difference), for a model with one node per
    /// vehicle (`gnn`).
    pub fn vehicle_columns(self) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
        // tta: tta_a 0, tta_b 1, diff 2, acc_a 3, acc_b 4, d_a 5, d_b 6.
        let (ta, tb, shared) = (vec![0, 3, 5], vec![1, 4, 6], vec![2]);
        match self {
            Features::Raw => (vec![0, 1], vec![2, 3], vec![]),
            Features::Tta => (ta, tb, shared),
            Features::RawTta => {
                let off = |v: Vec<usize>| v.into_iter().map(|c| c + N_FEATURES).collect::<Vec<_>>();
                ([vec![0, 1], off(ta)].concat(), [vec![2, 3], off(tb)].concat(), off(shared))
            }
        }
    }
}

impl std::fmt::Display for Features {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Constant-velocity time to arrival (seconds) from the last two positions `s_prev`,
/// `s_last` (metres, negative before the conflict point): `v = (s_last - s_prev) /
/// dt`; `-s_last / v` if `s_last < 0` and `v > 0`; 0 if `s_last >= 0` (at or past the
/// point); `+inf` if `s_last < 0` and `v <= 0` (standing or moving away).
pub fn cv_tta_s(s_prev: f64, s_last: f64) -> f64 {
    if s_last >= 0.0 {
        return 0.0;
    }
    let v = (s_last - s_prev) / STEP_S;
    if v > 0.0 {
        -s_last / v
    } else {
        f64::INFINITY
    }
}

/// `TTA_B - TTA_A` of a raw window at its last step, seconds, uncapped (`NaN` when
/// both are infinite).
pub fn tta_difference_s(w: &Window) -> f64 {
    let (p, l) = (&w[WINDOW_STEPS - 2], &w[WINDOW_STEPS - 1]);
    let a = cv_tta_s(p[0] as f64, l[0] as f64);
    let b = cv_tta_s(p[2] as f64, l[2] as f64);
    b - a
}

/// The features of the module table at a step `l` whose two previous steps are `p`
/// and `pp` (raw steps), in [`TTA_NAMES`] order.
fn features_at(pp: &[f64; N_FEATURES], p: &[f64; N_FEATURES], l: &[f64; N_FEATURES]) -> [f64; N_TTA] {
    let tta = |col: usize| cv_tta_s(p[col], l[col]).min(TTA_CAP_S);
    let acc = |col: usize| (l[col] - 2.0 * p[col] + pp[col]) / (STEP_S * STEP_S);
    let (ta, tb) = (tta(0), tta(2));
    [ta, tb, tb - ta, acc(0), acc(2), l[1], l[3]]
}

fn wide(step: &[f32; N_FEATURES]) -> [f64; N_FEATURES] {
    step.map(|v| v as f64)
}

/// The features of the module table for a raw window at its last step, in
/// [`TTA_NAMES`] order.
pub fn tta_features(w: &Window) -> [f64; N_TTA] {
    features_at(&wide(&w[WINDOW_STEPS - 3]), &wide(&w[WINDOW_STEPS - 2]), &wide(&w[WINDOW_STEPS - 1]))
}

/// The features of the module table at every step of a raw window, oldest first
/// (steps 0 and 1 as the module doc says; the last row is [`tta_features`]).
pub fn step_tta_features(w: &Window) -> [[f64; N_TTA]; WINDOW_STEPS] {
    let steps: Vec<[f64; N_FEATURES]> = w.iter().map(wide).collect();
    std::array::from_fn(|t| match t {
        // No velocity, no acceleration: the step stands for all three positions.
        0 => features_at(&steps[0], &steps[0], &steps[0]),
        // The position before step 0 at the velocity of steps 0 and 1: acceleration 0.
        1 => {
            let (a, b) = (&steps[0], &steps[1]);
            let before = [2.0 * a[0] - b[0], a[1], 2.0 * a[2] - b[2], a[3]];
            features_at(&before, a, b)
        }
        _ => features_at(&steps[t - 2], &steps[t - 1], &steps[t]),
    })
}

/// The inputs of a learned method for a raw window, before standardisation:
/// `WINDOW_STEPS` steps of `features.width()` values, step after step (module table).
pub fn inputs(features: Features, w: &Window) -> Vec<f32> {
    let width = features.width();
    let mut out = Vec::with_capacity(WINDOW_STEPS * width);
    let tta = (!features.is_raw()).then(|| step_tta_features(w));
    for (t, step) in w.iter().enumerate() {
        if features != Features::Tta {
            out.extend_from_slice(step);
        }
        if let Some(tta) = &tta {
            out.extend(tta[t].iter().map(|&v| v as f32));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A window of two vehicles at constant acceleration: A from -30 m at 10 m/s
    /// braking at 2 m/s^2, B standing at -5 m.
    fn window() -> Window {
        let mut w = [[0f32; crate::sample::N_FEATURES]; WINDOW_STEPS];
        for (i, step) in w.iter_mut().enumerate() {
            let t = i as f64 * STEP_S;
            *step = [(-30.0 + 10.0 * t - t * t) as f32, 0.25, -5.0, -0.5];
        }
        w
    }

    #[test]
    fn features_follow_their_definitions() {
        let w = window();
        let f = tta_features(&w);
        let (s9, s8) = (w[9][0] as f64, w[8][0] as f64);
        assert!((f[0] - (-s9 / ((s9 - s8) / STEP_S))).abs() < 1e-9, "{f:?}");
        assert_eq!(f[1], TTA_CAP_S, "B stands: the cap");
        assert!((f[2] - (TTA_CAP_S - f[0])).abs() < 1e-12);
        assert!((f[3] + 2.0).abs() < 0.01, "A brakes at 2 m/s^2: {}", f[3]);
        assert_eq!(f[4], 0.0);
        assert_eq!((f[5], f[6]), (0.25, -0.5));
    }

    #[test]
    fn features_read_only_the_last_three_steps() {
        let w = window();
        let mut v = w;
        for step in v.iter_mut().take(WINDOW_STEPS - 3) {
            *step = [-99.0, 3.0, -77.0, 1.0];
        }
        assert_eq!(tta_features(&w), tta_features(&v));
    }

    #[test]
    fn step_features_end_with_the_window_features_and_read_no_later_step() {
        let w = window();
        let steps = step_tta_features(&w);
        assert_eq!(steps[WINDOW_STEPS - 1], tta_features(&w));
        assert_eq!(steps[0][0], TTA_CAP_S, "step 0 has no velocity: the cap");
        assert_eq!((steps[0][3], steps[1][3], steps[1][4]), (0.0, 0.0, 0.0), "no acceleration at steps 0 and 1");
        let (s0, s1) = (w[0][0] as f64, w[1][0] as f64);
        assert!((steps[1][0] - (-s1 / ((s1 - s0) / STEP_S))).abs() < 1e-9);
        // A window cut after step k: the steps after it change, rows 0..=k do not.
        for k in 0..WINDOW_STEPS - 1 {
            let mut v = w;
            for step in v.iter_mut().skip(k + 1) {
                *step = [-1.0, 2.0, -3.0, 4.0];
            }
            let other = step_tta_features(&v);
            assert_eq!(steps[..=k], other[..=k], "cut after step {k}");
            assert_ne!(steps[k + 1], other[k + 1], "step {} must change", k + 1);
        }
    }

    #[test]
    fn inputs_lay_out_each_representation_step_by_step() {
        let w = window();
        let tta = step_tta_features(&w);
        for f in Features::ALL {
            let x = inputs(f, &w);
            assert_eq!((x.len(), f.names().len()), (WINDOW_STEPS * f.width(), f.width()), "{f}");
            for t in 0..WINDOW_STEPS {
                let row = &x[t * f.width()..(t + 1) * f.width()];
                let raw: &[f32] = if f == Features::Tta { &[] } else { &row[..N_FEATURES] };
                let rest = &row[raw.len()..];
                assert!(f == Features::Tta || raw == &w[t][..], "{f} step {t}");
                let want: Vec<f32> = if f.is_raw() { vec![] } else { tta[t].iter().map(|&v| v as f32).collect() };
                assert_eq!(rest, &want[..], "{f} step {t}");
            }
        }
        assert_eq!(Features::of_width(11), Some(Features::RawTta));
        let parsed: Vec<Features> = serde_json::from_str(r#"["raw", "tta", "raw+tta"]"#).unwrap();
        assert_eq!(parsed, Features::ALL);
        let e = serde_json::from_str::<Features>(r#""speed""#).unwrap_err().to_string();
        assert!(e.contains("raw+tta"), "{e}");
    }
}
