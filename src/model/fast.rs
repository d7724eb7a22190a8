//! Plain-Rust inference of CTSDG's VRNN and classifier, for every batch size. Candle's
//! per-operation dispatch (about 150 operations per window of 10 steps) costs far more
//! than the arithmetic (about 37k multiply-adds per window), and its large-batch path
//! reaches only about 150k windows/s on one thread; this path runs each window through
//! fixed-size layers whose inner loops the compiler vectorises over the outputs, with
//! the layers that read the same input fused (encoder + GRU input on `phi_x(x_t)`,
//! encoder + GRU hidden projection on `h_{t-1}`), and a vectorisable `exp` for the
//! gates. On x86-64 the same code is also compiled for AVX-512F + FMA and for AVX2 +
//! FMA, and the widest the CPU has is chosen at run time.
//!
//! Same equations as `vrnn::Vrnn::forward` with `z_t` = the encoder mean (PyTorch's
//! GRU); the outputs agree with candle's to 1e-5 (tested below on batches of 1 to 1024
//! windows).
use super::frontend::{Classifier, FEAT_DIM};
use super::params::{Linear, Mlp2};
use super::vrnn::{Vrnn, H_DIM, Z_DIM};
use crate::dataset::{N_FEATURES, WINDOW_STEPS};
use candle_core::Tensor;

const F: usize = FEAT_DIM;
const H: usize = H_DIM;
/// GRU gate width (reset | update | new).
const G: usize = 3 * H_DIM;
/// Fused width of the encoder's first layer (`F`) and a GRU projection (`G`).
const FG: usize = FEAT_DIM + 3 * H_DIM;

/// A dense layer `y = x W + b` with `W` row-major `[IN, OUT]`.
#[derive(Clone)]
struct Dense<const IN: usize, const OUT: usize> {
    w: Box<[[f32; OUT]; IN]>,
    b: [f32; OUT],
}

fn tensor_vec(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

impl<const IN: usize, const OUT: usize> Dense<IN, OUT> {
    /// From column blocks `[IN, out_k]` (laid side by side) and their biases (`None`:
    /// zero), taking only the first `take_k` columns of each block.
    fn from_blocks(blocks: &[(&Tensor, Option<&Tensor>, usize)]) -> candle_core::Result<Self> {
        let mut w = Box::new([[0f32; OUT]; IN]);
        let mut b = [0f32; OUT];
        let mut col = 0;
        for (wt, bt, take) in blocks {
            let (inp, out) = wt.dims2()?;
            if inp != IN || col + take > OUT || *take > out {
                candle_core::bail!("fast path: layer of shape [{inp}, {out}] does not fit [{IN}, {OUT}] at column {col}");
            }
            let wv = tensor_vec(wt)?;
            for (k, row) in w.iter_mut().enumerate() {
                row[col..col + take].copy_from_slice(&wv[k * out..k * out + take]);
            }
            if let Some(bt) = bt {
                b[col..col + take].copy_from_slice(&tensor_vec(bt)?[..*take]);
            }
            col += take;
        }
        if col != OUT {
            candle_core::bail!("fast path: blocks fill {col} of {OUT} columns");
        }
        Ok(Dense { w, b })
    }

    fn lin(l: &Linear) -> candle_core::Result<Self> {
        Self::from_blocks(&[(&l.w, Some(&l.b), OUT)])
    }

    /// `x W + b`; with `FMA` as fused multiply-adds (only where the CPU has them:
    /// elsewhere `mul_add` is a slow library call).
    #[inline(always)]
    fn apply<const FMA: bool>(&self, x: &[f32; IN]) -> [f32; OUT] {
        let mut y = self.b;
        for (xk, row) in x.iter().zip(self.w.iter()) {
            for (yj, wj) in y.iter_mut().zip(row) {
                *yj = if FMA { xk.mul_add(*wj, *yj) } else { *yj + xk * wj };
            }
        }
        y
    }
}

#[inline(always)]
fn relu<const N: usize>(mut v: [f32; N]) -> [f32; N] {
    for x in &mut v {
        *x = x.max(0.0);
    }
    v
}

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

/// `relu(l2(relu(l1 x)))`.
#[derive(Clone)]
struct Mlp<const IN: usize> {
    l1: Dense<IN, F>,
    l2: Dense<F, F>,
}

impl<const IN: usize> Mlp<IN> {
    fn new(m: &Mlp2) -> candle_core::Result<Self> {
        Ok(Mlp { l1: Dense::lin(&m.l1)?, l2: Dense::lin(&m.l2)? })
    }
    #[inline(always)]
    fn apply<const FMA: bool>(&self, x: &[f32; IN]) -> [f32; F] {
        relu(self.l2.apply::<FMA>(&relu(self.l1.apply::<FMA>(x))))
    }
}

/// CTSDG's prediction network as fixed-size arrays.
#[derive(Clone)]
pub struct FastCtsdg {
    phi_x: Mlp<N_FEATURES>,
    /// `phi_x(x_t)` -> encoder first layer (`F`, its bias) | GRU input projection (`G`,
    /// the input bias).
    on_x: Dense<F, FG>,
    /// `h_{t-1}` -> encoder first layer (`F`, no bias) | GRU hidden projection (`G`, the
    /// hidden bias).
    on_h: Dense<H, FG>,
    enc1: Dense<F, F>,
    /// The mean half of the encoder head.
    enc_mean: Dense<F, Z_DIM>,
    phi_z: Mlp<Z_DIM>,
    rnn_z: Dense<F, G>,
    cls1: Dense<H, F>,
    cls2: Dense<F, 2>,
}

impl FastCtsdg {
    pub fn new(v: &Vrnn, phi: &Classifier) -> candle_core::Result<FastCtsdg> {
        Ok(FastCtsdg {
            phi_x: Mlp::new(&v.phi_x)?,
            on_x: Dense::from_blocks(&[(&v.enc_x.w, Some(&v.enc_x.b), F), (&v.rnn_x.w, Some(&v.rnn_x.b), G)])?,
            on_h: Dense::from_blocks(&[(&v.enc_h, None, F), (&v.rnn_h.w, Some(&v.rnn_h.b), G)])?,
            enc1: Dense::lin(&v.enc1)?,
            enc_mean: Dense::from_blocks(&[(&v.enc_head.w, Some(&v.enc_head.b), Z_DIM)])?,
            phi_z: Mlp::new(&v.phi_z)?,
            rnn_z: Dense::from_blocks(&[(&v.rnn_z, None, G)])?,
            cls1: Dense::lin(&phi.l1)?,
            cls2: Dense::lin(&phi.l2)?,
        })
    }

    /// Class probabilities `[N, 2]` (row-major) of `n` windows given time-major as in
    /// `Vrnn::forward`: row `t * n + i` holds step `t` of window `i`.
    ///
    /// # Panics
    /// If `x` does not hold `WINDOW_STEPS * n` rows of `N_FEATURES` values.
    pub fn predict(&self, x: &[f32], n: usize) -> Vec<f32> {
        assert_eq!(x.len(), WINDOW_STEPS * n * N_FEATURES, "fast path: input of {} values for {n} windows", x.len());
        let mut out = vec![0f32; 2 * n];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX-512F and FMA (checked on the line above), the
                // only requirement of calling a function compiled for them.
                unsafe { self.predict_avx512(x, n, &mut out) };
                return out;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: as above, for AVX2 and FMA.
                unsafe { self.predict_avx2(x, n, &mut out) };
                return out;
            }
        }
        self.predict_into::<false>(x, n, &mut out);
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn predict_avx512(&self, x: &[f32], n: usize, out: &mut [f32]) {
        self.predict_into::<true>(x, n, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn predict_avx2(&self, x: &[f32], n: usize, out: &mut [f32]) {
        self.predict_into::<true>(x, n, out)
    }

    /// The last hidden states `q(x) = h_T`, `[N, 16]` row-major, of `n` windows given
    /// as in [`Self::predict`].
    ///
    /// # Panics
    /// As [`Self::predict`].
    pub fn last_hidden(&self, x: &[f32], n: usize) -> Vec<f32> {
        assert_eq!(x.len(), WINDOW_STEPS * n * N_FEATURES, "fast path: input of {} values for {n} windows", x.len());
        let mut out = vec![0f32; H * n];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: as in `predict`.
                unsafe { self.hidden_avx512(x, n, &mut out) };
                return out;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: as in `predict`.
                unsafe { self.hidden_avx2(x, n, &mut out) };
                return out;
            }
        }
        self.hidden_into::<false>(x, n, &mut out);
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn hidden_avx512(&self, x: &[f32], n: usize, out: &mut [f32]) {
        self.hidden_into::<true>(x, n, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn hidden_avx2(&self, x: &[f32], n: usize, out: &mut [f32]) {
        self.hidden_into::<true>(x, n, out)
    }

    #[inline(always)]
    fn hidden_into<const FMA: bool>(&self, x: &[f32], n: usize, out: &mut [f32]) {
        for (i, o) in out.chunks_exact_mut(H).enumerate() {
            let h = self.state::<FMA>(|t| {
                let r = (t * n + i) * N_FEATURES;
                [x[r], x[r + 1], x[r + 2], x[r + 3]]
            });
            o.copy_from_slice(&h);
        }
    }

    #[inline(always)]
    fn predict_into<const FMA: bool>(&self, x: &[f32], n: usize, out: &mut [f32]) {
        for (i, o) in out.chunks_exact_mut(2).enumerate() {
            let p = self.window::<FMA>(|t| {
                let r = (t * n + i) * N_FEATURES;
                [x[r], x[r + 1], x[r + 2], x[r + 3]]
            });
            o.copy_from_slice(&p);
        }
    }

    /// One window, its step `t` given by `row(t)`: `[p_yield, p_pass]`.
    #[inline(always)]
    fn window<const FMA: bool>(&self, row: impl Fn(usize) -> [f32; N_FEATURES]) -> [f32; 2] {
        let h = self.state::<FMA>(row);
        let logits = self.cls2.apply::<FMA>(&relu(self.cls1.apply::<FMA>(&h)));
        let m = logits[0].max(logits[1]);
        let (a, b) = ((logits[0] - m).exp(), (logits[1] - m).exp());
        [a / (a + b), b / (a + b)]
    }

    /// The last hidden state `h_T` of one window, its step `t` given by `row(t)`.
    #[inline(always)]
    fn state<const FMA: bool>(&self, row: impl Fn(usize) -> [f32; N_FEATURES]) -> [f32; H] {
        let mut h = [0f32; H];
        for t in 0..WINDOW_STEPS {
            let px = self.phi_x.apply::<FMA>(&row(t));
            let gx = self.on_x.apply::<FMA>(&px);
            let hh = self.on_h.apply::<FMA>(&h);
            let mut e1 = [0f32; F];
            for j in 0..F {
                e1[j] = (gx[j] + hh[j]).max(0.0);
            }
            let e2 = relu(self.enc1.apply::<FMA>(&e1));
            let z = self.enc_mean.apply::<FMA>(&e2);
            let pz = self.phi_z.apply::<FMA>(&z);
            let gz = self.rnn_z.apply::<FMA>(&pz);
            let mut r = [0f32; H];
            let mut u = [0f32; H];
            let mut c = [0f32; H];
            for k in 0..H {
                r[k] = sigmoid_approx(gz[k] + gx[F + k] + hh[F + k]);
                u[k] = sigmoid_approx(gz[H + k] + gx[F + H + k] + hh[F + H + k]);
            }
            for k in 0..H {
                c[k] = tanh_approx(gz[2 * H + k] + gx[F + 2 * H + k] + r[k] * hh[F + 2 * H + k]);
            }
            for k in 0..H {
                h[k] = c[k] + u[k] * (h[k] - c[k]);
            }
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::Params;
    use crate::model::vrnn::normal_noise;

    #[test]
    fn exp_approx_is_close_to_exp() {
        let mut worst = 0f32;
        let mut x = -87.0f32;
        while x <= 88.0 {
            let rel = ((exp_approx(x) - x.exp()) / x.exp()).abs();
            worst = worst.max(rel);
            x += 0.0137;
        }
        assert!(worst < 5e-7, "worst relative error {worst}");
        // Clamped, not infinite or NaN, outside the range.
        assert!(exp_approx(1000.0).is_finite() && exp_approx(-1000.0) >= 0.0);
    }

    /// The fast path computes what candle's `Vrnn::forward` + classifier + softmax
    /// compute (and `q(x)`, the last hidden state), for batch sizes on both sides of
    /// every loop boundary.
    #[test]
    fn fast_path_matches_candle() {
        let mut rng = crate::algorithms::rng_for(11, "init");
        let mut p = Params::new();
        let vrnn = Vrnn::new(&mut p, &mut rng).unwrap();
        let phi = Classifier::new(&mut p, "phi", H_DIM, 2, &mut rng).unwrap();
        let fast = FastCtsdg::new(&vrnn, &phi).unwrap();
        for n in [1usize, 2, 7, 16, 33, 1024] {
            // Inputs up to 3 standard deviations (normalised windows), some far out.
            let x = (normal_noise(WINDOW_STEPS * n, N_FEATURES, &mut rng).unwrap() * 3.0).unwrap();
            let logits = phi.forward(&vrnn.forward(&x, n, None, false).unwrap().rep).unwrap();
            let slow = candle_nn::ops::softmax_last_dim(&logits).unwrap().to_vec2::<f32>().unwrap();
            let xs = tensor_vec(&x).unwrap();
            // The dispatched path (SIMD where the CPU has it) and the portable one.
            let mut portable = vec![0f32; 2 * n];
            fast.predict_into::<false>(&xs, n, &mut portable);
            for (path, got) in [("dispatched", fast.predict(&xs, n)), ("portable", portable)] {
                let mut worst = 0f32;
                for i in 0..n {
                    for c in 0..2 {
                        worst = worst.max((got[2 * i + c] - slow[i][c]).abs());
                    }
                }
                assert!(worst < 1e-5, "batch {n}, {path} path: worst difference {worst}");
            }
            let rep = vrnn.forward(&x, n, None, false).unwrap().rep.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let worst = fast.last_hidden(&xs, n).iter().zip(&rep).fold(0f32, |m, (a, b)| m.max((a - b).abs()));
            assert!(worst < 1e-5, "batch {n}: last hidden state differs by {worst}");
            let spread = slow.iter().map(|r| r[1]).fold(f32::NEG_INFINITY, f32::max) - slow.iter().map(|r| r[1]).fold(f32::INFINITY, f32::min);
            assert!(n < 7 || spread > 1e-3, "batch {n}: outputs do not vary ({spread}), the comparison would be empty");
        }
    }
}
