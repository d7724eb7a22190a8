//! The physics input representation of a window, computed from the window alone (its
//! own steps, never a label or a later step): each vehicle's constant-velocity time
//! to arrival at the conflict point, its acceleration and its lateral offset, and the
//! difference of the two arrival times. Times to arrival and their difference do not
//! change when a road is scaled and its traffic with it, which raw distances and
//! speeds do; the references that learn on these features (`logistic-tta`,
//! `forest-tta` in `algorithms::tta_refs`) and the physics rules (`cv-tta`,
//! `gap-tta`) read them from here.
//!
//! Inputs are raw windows (metres, 10 Hz; undo a model's normaliser with
//! [`unnormalize`]), Frenét `s` < 0 before the conflict point. At the window's last
//! step `T`, with `dt` = [`STEP_S`]:
//!
//! | feature | unit | definition |
//! | --- | --- | --- |
//! | `tta_a_s`, `tta_b_s` | s | [`cv_tta_s`] of `s_{T-1}`, `s_T`, capped at [`TTA_CAP_S`] (a vehicle that does not arrive at constant speed gets the cap) |
//! | `tta_diff_s` | s | `tta_b_s - tta_a_s` (of the capped values) |
//! | `acc_a_mps2`, `acc_b_mps2` | m/s^2 | `(s_T - 2 s_{T-1} + s_{T-2}) / dt^2` |
//! | `d_a_m`, `d_b_m` | m | lateral offset `d_T` from the vehicle's reference path |
use super::normalizer::{Normalizer, Window};
use crate::sample::WINDOW_STEPS;

/// Time between two window steps, seconds (the datasets' 10 Hz).
pub const STEP_S: f64 = 0.1;
/// Largest time to arrival the features carry, seconds.
pub const TTA_CAP_S: f64 = 30.0;
/// Number of features of [`tta_features`].
pub const N_TTA: usize = 7;
/// Names of [`tta_features`]' values, in order (units in the name).
pub const TTA_NAMES: [&str; N_TTA] = ["tta_a_s", "tta_b_s", "tta_diff_s", "acc_a_mps2", "acc_b_mps2", "d_a_m", "d_b_m"];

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

/// The raw window (metres) of a normalised one: `x = x' std + mean` per feature.
pub fn unnormalize(n: &Normalizer, w: &Window) -> Window {
    let mut out = *w;
    for step in &mut out {
        for (f, v) in step.iter_mut().enumerate() {
            *v = *v * n.std[f] + n.mean[f];
        }
    }
    out
}

/// The raw windows (metres) of a normalised time-major batch `x: [T * n, F]` (rows
/// `t * n .. (t + 1) * n` hold step `t`).
pub fn raw_windows(n_norm: &Normalizer, x: &candle_core::Tensor, n: usize) -> candle_core::Result<Vec<Window>> {
    let rows = x.to_vec2::<f32>()?;
    Ok((0..n)
        .map(|b| {
            let mut w: Window = [[0.0; crate::sample::N_FEATURES]; WINDOW_STEPS];
            for (t, step) in w.iter_mut().enumerate() {
                step.copy_from_slice(&rows[t * n + b]);
            }
            unnormalize(n_norm, &w)
        })
        .collect())
}

/// `TTA_B - TTA_A` of a raw window at its last step, seconds, uncapped (`NaN` when
/// both are infinite).
pub fn tta_difference_s(w: &Window) -> f64 {
    let (p, l) = (&w[WINDOW_STEPS - 2], &w[WINDOW_STEPS - 1]);
    let a = cv_tta_s(p[0] as f64, l[0] as f64);
    let b = cv_tta_s(p[2] as f64, l[2] as f64);
    b - a
}

/// The features of the module table for a raw window, in [`TTA_NAMES`] order.
pub fn tta_features(w: &Window) -> [f64; N_TTA] {
    let (pp, p, l) = (&w[WINDOW_STEPS - 3], &w[WINDOW_STEPS - 2], &w[WINDOW_STEPS - 1]);
    let tta = |col: usize| cv_tta_s(p[col] as f64, l[col] as f64).min(TTA_CAP_S);
    let acc = |col: usize| (l[col] as f64 - 2.0 * p[col] as f64 + pp[col] as f64) / (STEP_S * STEP_S);
    let (ta, tb) = (tta(0), tta(2));
    [ta, tb, tb - ta, acc(0), acc(2), l[1] as f64, l[3] as f64]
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
}
