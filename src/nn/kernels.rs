//! Fixed-size kernels shared by the hand-written passes: one GRU step forward and its
//! backward, used by the front end's GRU op ([`super::recurrence`]) and by the VRNN's
//! training step ([`super::vrnn_grad`]). The candle model ([`super::vrnn`]) stays the
//! reference the gradient tests compare both against.
//!
//! Gate layout of a `3H` row: reset `r` | update `u` | candidate `c`;
//! `h' = c + u (h - c)`, with `c = tanh(gi_c + r * gh_c)`.
use super::approx::{sigmoid_approx, tanh_approx};

/// One GRU step of one row: `gi` the input's projection and `gh` the hidden state's
/// (biases included) for `h_prev`. Returns the gates (`r | u | c`, after their
/// non-linearities), the candidate block of `gh` (the backward pass needs it) and
/// `h'`.
#[inline(always)]
pub(crate) fn gru_step<const H: usize, const G: usize>(gi: &[f32; G], gh: &[f32; G], h_prev: &[f32; H]) -> ([f32; G], [f32; H], [f32; H]) {
    debug_assert_eq!(G, 3 * H);
    let mut gates = [0f32; G];
    for j in 0..2 * H {
        gates[j] = sigmoid_approx(gi[j] + gh[j]);
    }
    let mut ghn = [0f32; H];
    let mut h = [0f32; H];
    for k in 0..H {
        let c = tanh_approx(gi[2 * H + k] + gates[k] * gh[2 * H + k]);
        gates[2 * H + k] = c;
        ghn[k] = gh[2 * H + k];
        h[k] = c + gates[H + k] * (h_prev[k] - c);
    }
    (gates, ghn, h)
}

/// The backward of [`gru_step`] for one row: from `d` = dL/dh' and what the forward
/// kept (`gates`, `ghn`, `h_prev`), the gradients of the pre-activations of the input
/// projection (`dgi`) and of the hidden projection (`dgh`), and the direct part of
/// dL/dh_prev (through `u`; the part through `gh`'s weights is the caller's).
#[inline(always)]
pub(crate) fn gru_step_back<const H: usize, const G: usize>(gates: &[f32; G], ghn: &[f32; H], h_prev: &[f32; H], d: &[f32; H]) -> ([f32; G], [f32; G], [f32; H]) {
    debug_assert_eq!(G, 3 * H);
    let mut dgi = [0f32; G];
    let mut dgh = [0f32; G];
    let mut dh_prev = [0f32; H];
    for k in 0..H {
        let (rg, u, c) = (gates[k], gates[H + k], gates[2 * H + k]);
        let dc = d[k] * (1.0 - u);
        let du = d[k] * (h_prev[k] - c);
        let da_n = dc * (1.0 - c * c);
        let da_r = da_n * ghn[k] * rg * (1.0 - rg);
        let da_u = du * u * (1.0 - u);
        dgi[2 * H + k] = da_n;
        dgh[2 * H + k] = da_n * rg;
        dgi[k] = da_r;
        dgh[k] = da_r;
        dgi[H + k] = da_u;
        dgh[H + k] = da_u;
        dh_prev[k] = d[k] * u;
    }
    (dgi, dgh, dh_prev)
}
