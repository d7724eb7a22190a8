//! Vectorisable approximations of `exp`, the logistic sigmoid and `tanh` (plain float
//! arithmetic and bit casts, so that loops over arrays vectorise), shared by the
//! plain-Rust inference path and the hand-written training steps.

/// `e^x` for `x` in [-87, 88] (clamped outside), relative error about 2e-7: range
/// reduction by powers of two and a degree-6 polynomial on [-ln 2 / 2, ln 2 / 2]
/// (Cephes' `expf` coefficients). Written with plain float arithmetic and bit casts
/// (no float-to-int conversion, which does not vectorise) so that loops over arrays
/// vectorise.
#[inline(always)]
pub(crate) fn exp_approx(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    /// 1.5 * 2^23: adding it rounds a float of magnitude below 2^22 to an integer,
    /// which then sits in the low mantissa bits.
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let t = x * LOG2E + ROUND;
    let n = t.to_bits().wrapping_sub(ROUND.to_bits()) as i32; // round(x log2 e)
    let nf = t - ROUND;
    let r = x - nf * LN2_HI - nf * LN2_LO;
    let mut p = 1.987_569_1e-4f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 0.166_666_65;
    p = p * r + 0.5;
    let er = p * r * r + r + 1.0;
    er * f32::from_bits((n.wrapping_add(127) as u32) << 23)
}

/// `1 / (1 + e^-x)` from [`exp_approx`].
#[inline(always)]
pub(crate) fn sigmoid_approx(x: f32) -> f32 {
    1.0 / (1.0 + exp_approx(-x))
}

/// `tanh x = 2 sigmoid(2x) - 1` from [`exp_approx`].
#[inline(always)]
pub(crate) fn tanh_approx(x: f32) -> f32 {
    2.0 * sigmoid_approx(2.0 * x) - 1.0
}
