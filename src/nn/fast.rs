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
//! The input width is the network's (`nn::features`: 4 raw inputs per step, or more),
//! read when the copy is built; only `phi_x`'s first layer depends on it.
//!
//! Same equations as `vrnn::Vrnn::forward` with `z_t` = the encoder mean (PyTorch's
//! GRU); the outputs agree with candle's to 1e-5 (tested below on batches of 1 to 1024
//! windows).
use super::approx::{sigmoid_approx, tanh_approx};
use super::kernels::{tensor_vec, Dense, DenseIn};
use super::frontend::{Classifier, FEAT_DIM};
use super::params::Mlp2;
use super::vrnn::{Vrnn, H_DIM, Z_DIM};
use crate::sample::WINDOW_STEPS;
use candle_core::Tensor;

const F: usize = FEAT_DIM;
const H: usize = H_DIM;
/// GRU gate width (reset | update | new).
const G: usize = 3 * H_DIM;
/// Fused width of the encoder's first layer (`F`) and a GRU projection (`G`).
const FG: usize = FEAT_DIM + 3 * H_DIM;
/// Windows run side by side through each layer (see `Dense::apply_b`).
const BLOCK: usize = 4;

/// What one window step contributes to the recurrence before it meets `h_{t-1}`:
/// `on_x(phi_x(x_t))` (the encoder's first layer | the GRU input projection, with
/// their biases), a function of the step's normalised input alone.
type StepProjection = [f32; FG];

/// Runs `f` on the values of the f32 tensor `t` in row-major order: borrowed from the
/// tensor's storage when it is a contiguous CPU tensor (no copy), else copied.
pub fn with_values<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> R) -> candle_core::Result<R> {
    {
        let (storage, layout) = t.storage_and_layout();
        if let (candle_core::Storage::Cpu(cpu), Some((from, to))) = (&*storage, layout.contiguous_offsets()) {
            if let Ok(all) = cpu.as_slice::<f32>() {
                return Ok(f(&all[from..to]));
            }
        }
    }
    Ok(f(&tensor_vec(t)?))
}

#[inline(always)]
fn relu_b<const N: usize, const B: usize>(mut v: [[f32; N]; B]) -> [[f32; N]; B] {
    for row in &mut v {
        for x in row {
            *x = x.max(0.0);
        }
    }
    v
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
    fn apply_b<const FMA: bool, const B: usize>(&self, x: &[[f32; IN]; B]) -> [[f32; F]; B] {
        relu_b(self.l2.apply_b::<FMA, B>(&relu_b(self.l1.apply_b::<FMA, B>(x))))
    }
}

/// `phi_x`: [`Mlp`] whose first layer reads a step's inputs (width chosen at run time).
#[derive(Clone)]
struct InputMlp {
    l1: DenseIn<F>,
    l2: Dense<F, F>,
}

impl InputMlp {
    fn new(m: &Mlp2) -> candle_core::Result<Self> {
        Ok(InputMlp { l1: DenseIn::lin(&m.l1)?, l2: Dense::lin(&m.l2)? })
    }
    #[inline(always)]
    fn apply_b<const FMA: bool, const B: usize>(&self, x: &[&[f32]; B]) -> [[f32; F]; B] {
        relu_b(self.l2.apply_b::<FMA, B>(&relu_b(self.l1.apply_b::<FMA, B>(x))))
    }
}

/// CTSDG's prediction network as fixed-size arrays.
#[derive(Clone)]
pub struct FastCtsdg {
    /// Inputs per step.
    x_dim: usize,
    phi_x: InputMlp,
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
        let phi_x = InputMlp::new(&v.phi_x)?;
        Ok(FastCtsdg {
            x_dim: phi_x.l1.in_dim(),
            phi_x,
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
    /// If `x` does not hold `WINDOW_STEPS * n` rows of [`Self::input_width`] values.
    pub fn predict(&self, x: &[f32], n: usize) -> Vec<f32> {
        self.dispatch::<BLOCK, false>(x, n)
    }

    /// The last hidden states `q(x) = h_T`, `[N, 16]` row-major, of `n` windows given
    /// as in [`Self::predict`] (CTSDG's embedding for the match search).
    ///
    /// # Panics
    /// As [`Self::predict`].
    pub fn last_hidden(&self, x: &[f32], n: usize) -> Vec<f32> {
        self.dispatch::<BLOCK, true>(x, n)
    }

    /// As [`FastCtsdg::predict`], with `BL` windows side by side through each layer
    /// instead of the default block (`BL = 1`: one window at a time; `perf train`
    /// times it against the default).
    pub fn predict_in_blocks_of<const BL: usize>(&self, x: &[f32], n: usize) -> Vec<f32> {
        self.dispatch::<BL, false>(x, n)
    }

    /// Inputs per step the network reads.
    pub fn input_width(&self) -> usize {
        self.x_dim
    }

    /// Runs `n` windows through the network in blocks of `BL`; returns the last hidden
    /// states (`HIDDEN`) or the class probabilities.
    fn dispatch<const BL: usize, const HIDDEN: bool>(&self, x: &[f32], n: usize) -> Vec<f32> {
        assert_eq!(x.len(), WINDOW_STEPS * n * self.x_dim, "fast path: input of {} values for {n} windows of {} inputs per step", x.len(), self.x_dim);
        let mut out = vec![0f32; if HIDDEN { H } else { 2 } * n];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX-512F and FMA (checked on the line above), the
                // only requirement of calling a function compiled for them.
                unsafe { self.predict_avx512::<BL, HIDDEN>(x, n, &mut out) };
                return out;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: as above, for AVX2 and FMA.
                unsafe { self.predict_avx2::<BL, HIDDEN>(x, n, &mut out) };
                return out;
            }
        }
        self.predict_into::<false, BL, HIDDEN>(x, n, &mut out);
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn predict_avx512<const BL: usize, const HIDDEN: bool>(&self, x: &[f32], n: usize, out: &mut [f32]) {
        self.predict_into::<true, BL, HIDDEN>(x, n, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn predict_avx2<const BL: usize, const HIDDEN: bool>(&self, x: &[f32], n: usize, out: &mut [f32]) {
        self.predict_into::<true, BL, HIDDEN>(x, n, out)
    }

    #[inline(always)]
    fn predict_into<const FMA: bool, const BL: usize, const HIDDEN: bool>(&self, x: &[f32], n: usize, out: &mut [f32]) {
        let xd = self.x_dim;
        let row = |i: usize, t: usize| {
            let r = (t * n + i) * xd;
            &x[r..r + xd]
        };
        // Windows in blocks of `BL` (independent chains that overlap), the rest one by
        // one. No closure does arithmetic: a closure that is not inlined is compiled
        // without the caller's target features (`mul_add` would be a library call).
        let full = n / BL * BL;
        for i0 in (0..full).step_by(BL) {
            let h = self.states::<FMA, BL>(|b, t| row(i0 + b, t));
            for (b, hb) in h.iter().enumerate() {
                self.put::<FMA, HIDDEN>(hb, &mut out[..], i0 + b);
            }
        }
        for i in full..n {
            let h = self.states::<FMA, 1>(|_, t| row(i, t));
            self.put::<FMA, HIDDEN>(&h[0], &mut out[..], i);
        }
    }

    /// Window `i`'s output from its last hidden state: the state itself (`HIDDEN`) or
    /// the class probabilities.
    #[inline(always)]
    fn put<const FMA: bool, const HIDDEN: bool>(&self, h: &[f32; H], out: &mut [f32], i: usize) {
        if HIDDEN {
            out[H * i..H * (i + 1)].copy_from_slice(h);
        } else {
            out[2 * i..2 * (i + 1)].copy_from_slice(&self.classify::<FMA>(h));
        }
    }

    /// `[p_yield, p_pass]` from a window's last hidden state.
    #[inline(always)]
    fn classify<const FMA: bool>(&self, h: &[f32; H]) -> [f32; 2] {
        let l = self.cls2.apply_b::<FMA, 1>(&relu_b(self.cls1.apply_b::<FMA, 1>(&[*h])))[0];
        let m = l[0].max(l[1]);
        let (p, q) = ((l[0] - m).exp(), (l[1] - m).exp());
        [p / (p + q), q / (p + q)]
    }

    /// The last hidden states of `B` windows at once, step `t` of window `b` given by
    /// `row(b, t)`.
    #[inline(always)]
    fn states<'a, const FMA: bool, const B: usize>(&self, row: impl Fn(usize, usize) -> &'a [f32]) -> [[f32; H]; B] {
        // Projected here, not in a closure: a closure is not compiled with the
        // caller's target features, and `mul_add` without FMA is a library call.
        let mut gx = [[[0f32; FG]; B]; WINDOW_STEPS];
        for (t, g) in gx.iter_mut().enumerate() {
            *g = self.project::<FMA, B>(&std::array::from_fn(|b| row(b, t)));
        }
        self.recur::<FMA, B>(&gx)
    }

    /// [`StepProjection`]s of `B` steps at once.
    #[inline(always)]
    fn project<const FMA: bool, const B: usize>(&self, xs: &[&[f32]; B]) -> [StepProjection; B] {
        self.on_x.apply_b::<FMA, B>(&self.phi_x.apply_b::<FMA, B>(xs))
    }

    /// The recurrence of `B` windows from `h_0 = 0`, the projections of their step `t`
    /// in `gx_all[t]`; returns the last hidden states.
    #[inline(always)]
    fn recur<const FMA: bool, const B: usize>(&self, gx_all: &[[StepProjection; B]; WINDOW_STEPS]) -> [[f32; H]; B] {
        let mut h = [[0f32; H]; B];
        for gx in gx_all {
            let hh = self.on_h.apply_b::<FMA, B>(&h);
            let mut e1 = [[0f32; F]; B];
            for b in 0..B {
                for j in 0..F {
                    e1[b][j] = (gx[b][j] + hh[b][j]).max(0.0);
                }
            }
            let e2 = relu_b(self.enc1.apply_b::<FMA, B>(&e1));
            let z = self.enc_mean.apply_b::<FMA, B>(&e2);
            let pz = self.phi_z.apply_b::<FMA, B>(&z);
            let gz = self.rnn_z.apply_b::<FMA, B>(&pz);
            for b in 0..B {
                let (gz, gx, hh, h) = (&gz[b], &gx[b], &hh[b], &mut h[b]);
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
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::approx::exp_approx;
    use crate::nn::params::Params;
    use crate::nn::params::normal_noise;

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
    /// compute, for batch sizes on both sides of every loop boundary, at several input
    /// widths.
    #[test]
    fn fast_path_matches_candle() {
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(crate::util::derive_seed(11, "init"));
        // The raw width, and the widths of `tta` and `raw+tta` (nn::features).
        for (x_dim, n) in [(4usize, 1usize), (4, 2), (4, 7), (4, 16), (4, 33), (4, 1024), (7, 1), (7, 33), (11, 5), (11, 1024)] {
        let mut p = Params::new();
        let vrnn = Vrnn::with_input(&mut p, x_dim, &mut rng).unwrap();
        let phi = Classifier::new(&mut p, "phi", H_DIM, 2, &mut rng).unwrap();
        let fast = FastCtsdg::new(&vrnn, &phi).unwrap();
        assert_eq!(fast.input_width(), x_dim);
        {
            // Inputs up to 3 standard deviations (normalised windows), some far out.
            let x = (normal_noise(WINDOW_STEPS * n, x_dim, &mut rng).unwrap() * 3.0).unwrap();
            let logits = phi.forward(&vrnn.forward(&x, n, None, false).unwrap().rep).unwrap();
            let slow = candle_nn::ops::softmax_last_dim(&logits).unwrap().to_vec2::<f32>().unwrap();
            let xs = tensor_vec(&x).unwrap();
            // The dispatched path (SIMD where the CPU has it) and the portable one.
            let mut portable = vec![0f32; 2 * n];
            fast.predict_into::<false, BLOCK, false>(&xs, n, &mut portable);
            for (path, got) in [("dispatched", fast.predict(&xs, n)), ("portable", portable), ("one at a time", fast.predict_in_blocks_of::<1>(&xs, n))] {
                let mut worst = 0f32;
                for i in 0..n {
                    for c in 0..2 {
                        worst = worst.max((got[2 * i + c] - slow[i][c]).abs());
                    }
                }
                assert!(worst < 1e-5, "width {x_dim}, batch {n}, {path} path: worst difference {worst}");
            }
            let rep = vrnn.forward(&x, n, None, false).unwrap().rep.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let worst = fast.last_hidden(&xs, n).iter().zip(&rep).fold(0f32, |m, (a, b)| m.max((a - b).abs()));
            assert!(worst < 1e-5, "batch {n}: last hidden state differs by {worst}");
            let spread = slow.iter().map(|r| r[1]).fold(f32::NEG_INFINITY, f32::max) - slow.iter().map(|r| r[1]).fold(f32::INFINITY, f32::min);
            assert!(n < 7 || spread > 1e-3, "batch {n}: outputs do not vary ({spread}), the comparison would be empty");
        }
        }
    }
}
