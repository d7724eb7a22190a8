//! Hand-written forward and backward pass of the VRNN ([`Vrnn`]) for training, in
//! plain Rust `f32`: the same equations as `Vrnn::forward` with the
//! reparameterisation noise, the loss term `L_v` (KL + Gaussian NLL, eq. 4) and
//! back-propagation through time to every parameter.
//!
//! A CTSDG step written as candle operations is about 500 small tensor operations
//! forward and backward, each with its allocations; on one thread that overhead is
//! most of a step (`ctsdg-sim perf train`). Here every layer works on fixed-size rows
//! (`[f32; 16]` and the like, which the compiler keeps in vector registers), the
//! forward pass records what the backward pass needs (a tape), and the gradients
//! come out as flat vectors for [`Adam::step_flat`](super::optim::Adam::step_flat).
//! There are no fused multiply-adds and no reordered sums, so the results do not
//! depend on the CPU's vector width. The gradients agree with candle's autograd of
//! `Vrnn::forward` to 1e-5 (tested below, and for the whole CTSDG loss in
//! `algorithms::ctsdg`).
//!
//! Gate nonlinearities use `approx::exp_approx` (relative error about 2e-7), softplus
//! and the logarithms the standard library; ReLU passes the gradient where its input
//! is `>= 0`, as candle's does.
use super::frontend::FEAT_DIM;
use super::losses::HALF_LN_2PI;
use super::kernels::{Dense, DenseIn, DenseOut};
use super::params::Linear;
use super::vrnn::{Vrnn, H_DIM, MIN_STD, Z_DIM};
use crate::sample::WINDOW_STEPS;
use candle_core::Tensor;

const F: usize = FEAT_DIM;
const H: usize = H_DIM;
const Z: usize = Z_DIM;
const G: usize = 3 * H_DIM;
const T: usize = WINDOW_STEPS;

type CResult<T> = candle_core::Result<T>;

/// A [`Dense`] layer with its transposed weight, for the backward pass.
pub(crate) struct Layer<const I: usize, const O: usize> {
    d: Dense<I, O>,
    wt: Box<[[f32; I]; O]>,
}

impl<const I: usize, const O: usize> Layer<I, O> {
    /// From a weight `[I, O]` and an optional bias `[O]` (`None`: zero).
    pub(crate) fn new(w: &Tensor, b: Option<&Tensor>) -> CResult<Self> {
        let d = Dense::new(w, b)?;
        Ok(Layer { wt: d.transposed(), d })
    }

    pub(crate) fn lin(l: &Linear) -> CResult<Self> {
        Self::new(&l.w, Some(&l.b))
    }

    /// `x W + b`.
    #[inline(always)]
    pub(crate) fn fwd(&self, x: &[f32; I]) -> [f32; O] {
        self.d.fwd(x)
    }

    /// `dy W^T` (the gradient of the input).
    #[inline(always)]
    pub(crate) fn back(&self, dy: &[f32; O]) -> [f32; I] {
        let mut dx = [0f32; I];
        for (d, row) in dy.iter().zip(self.wt.iter()) {
            for (xk, wk) in dx.iter_mut().zip(row) {
                *xk += d * wk;
            }
        }
        dx
    }
}

/// Gradient of a [`Layer`]'s weight and bias.
pub(crate) struct LayerGrad<const I: usize, const O: usize> {
    pub(crate) w: Box<[[f32; O]; I]>,
    pub(crate) b: [f32; O],
}

impl<const I: usize, const O: usize> LayerGrad<I, O> {
    pub(crate) fn zero() -> Self {
        LayerGrad { w: Box::new([[0f32; O]; I]), b: [0f32; O] }
    }
    /// `dW += x^T dy`, `db += dy` for one row.
    #[inline(always)]
    pub(crate) fn acc(&mut self, x: &[f32; I], dy: &[f32; O]) {
        for (xk, row) in x.iter().zip(self.w.iter_mut()) {
            for (g, d) in row.iter_mut().zip(dy) {
                *g += xk * d;
            }
        }
        for (g, d) in self.b.iter_mut().zip(dy) {
            *g += d;
        }
    }
    pub(crate) fn w_flat(&self) -> Vec<f32> {
        self.w.iter().flatten().copied().collect()
    }
}

/// Gradient of a [`DenseIn`] layer's weight and bias (input width chosen at run time).
struct InGrad<const O: usize> {
    w: Vec<[f32; O]>,
    b: [f32; O],
}

impl<const O: usize> InGrad<O> {
    fn zero(in_dim: usize) -> Self {
        InGrad { w: vec![[0f32; O]; in_dim], b: [0f32; O] }
    }
    /// As [`LayerGrad::acc`].
    #[inline(always)]
    fn acc(&mut self, x: &[f32], dy: &[f32; O]) {
        for (xk, row) in x.iter().zip(self.w.iter_mut()) {
            for (g, d) in row.iter_mut().zip(dy) {
                *g += xk * d;
            }
        }
        for (g, d) in self.b.iter_mut().zip(dy) {
            *g += d;
        }
    }
    fn w_flat(&self) -> Vec<f32> {
        self.w.iter().flatten().copied().collect()
    }
}

/// Gradient of a [`DenseOut`] layer's weight (kept transposed, as the layer) and bias.
struct OutGrad<const I: usize> {
    wt: Vec<[f32; I]>,
    b: Vec<f32>,
}

impl<const I: usize> OutGrad<I> {
    fn zero(out_dim: usize) -> Self {
        OutGrad { wt: vec![[0f32; I]; out_dim], b: vec![0f32; out_dim] }
    }
    /// `dW += x^T dy`, `db += dy` for one row.
    #[inline(always)]
    fn acc(&mut self, x: &[f32; I], dy: &[f32]) {
        for (d, row) in dy.iter().zip(self.wt.iter_mut()) {
            for (g, xk) in row.iter_mut().zip(x) {
                *g += xk * d;
            }
        }
        for (g, d) in self.b.iter_mut().zip(dy) {
            *g += d;
        }
    }
    /// The weight gradient `[I, out]` row-major, as the parameter is stored.
    fn w_flat(&self) -> Vec<f32> {
        (0..I).flat_map(|k| self.wt.iter().map(move |row| row[k])).collect()
    }
}

#[inline(always)]
pub(crate) fn relu<const N: usize>(mut v: [f32; N]) -> [f32; N] {
    for x in &mut v {
        *x = x.max(0.0);
    }
    v
}

/// `dy` where the pre-activation `pre >= 0`, else 0 (candle's ReLU gradient).
#[inline(always)]
pub(crate) fn relu_back<const N: usize>(pre: &[f32; N], mut dy: [f32; N]) -> [f32; N] {
    for (d, p) in dy.iter_mut().zip(pre) {
        if *p < 0.0 {
            *d = 0.0;
        }
    }
    dy
}

/// `ln(1 + e^x)` as `losses::softplus` computes it.
#[inline(always)]
fn softplus(x: f32) -> f32 {
    if x > 20.0 { x } else { x.exp().ln_1p() }
}

/// The derivative of softplus from its value, as `losses::softplus`'s backward pass
/// computes it: `sigmoid(x) = 1 - e^{-softplus(x)}`.
#[inline(always)]
fn softplus_slope(sp: f32) -> f32 {
    1.0 - (-sp).exp()
}

/// The VRNN's weights as fixed-size layers (a copy: rebuild after every update); the
/// input width (`x_dim`) is the network's, chosen when it was built.
pub struct VrnnWeights {
    x_dim: usize,
    px1: DenseIn<F>,
    px2: Layer<F, F>,
    enc_x: Layer<F, F>,
    rnn_x: Layer<F, G>,
    enc_h: Layer<H, F>,
    rnn_h: Layer<H, G>,
    enc1: Layer<F, F>,
    enc_head: Layer<F, { 2 * Z }>,
    pz1: Layer<Z, F>,
    pz2: Layer<F, F>,
    rnn_z: Layer<F, G>,
    pr1: Layer<H, F>,
    pr2: Layer<F, F>,
    pr_head: Layer<F, { 2 * Z }>,
    dec1: Layer<{ F + H }, F>,
    dec2: Layer<F, F>,
    /// Mean | raw std of the step's inputs (`2 x_dim` outputs).
    dec_head: DenseOut<F>,
}

impl VrnnWeights {
    pub fn new(v: &Vrnn) -> CResult<Self> {
        let px1 = DenseIn::lin(&v.phi_x.l1)?;
        let dec_head = DenseOut::lin(&v.dec_head)?;
        let x_dim = px1.in_dim();
        if dec_head.out_dim() != 2 * x_dim {
            candle_core::bail!("vrnn grad: the decoder predicts {} values per step for {x_dim} inputs", dec_head.out_dim());
        }
        Ok(VrnnWeights {
            x_dim,
            px1,
            px2: Layer::lin(&v.phi_x.l2)?,
            enc_x: Layer::lin(&v.enc_x)?,
            rnn_x: Layer::lin(&v.rnn_x)?,
            enc_h: Layer::new(&v.enc_h, None)?,
            rnn_h: Layer::lin(&v.rnn_h)?,
            enc1: Layer::lin(&v.enc1)?,
            enc_head: Layer::lin(&v.enc_head)?,
            pz1: Layer::lin(&v.phi_z.l1)?,
            pz2: Layer::lin(&v.phi_z.l2)?,
            rnn_z: Layer::new(&v.rnn_z, None)?,
            pr1: Layer::lin(&v.prior.l1)?,
            pr2: Layer::lin(&v.prior.l2)?,
            pr_head: Layer::lin(&v.prior_head)?,
            dec1: Layer::lin(&v.dec.l1)?,
            dec2: Layer::lin(&v.dec.l2)?,
            dec_head,
        })
    }
}

/// One row (one sequence at one step) of the forward pass, as the backward pass needs it.
#[derive(Clone, Copy)]
struct Row {
    px1: [f32; F],
    px2: [f32; F],
    /// `h_{t-1}`.
    h: [f32; H],
    a1: [f32; F],
    a2: [f32; F],
    eps: [f32; Z],
    /// softplus of the raw std (before `MIN_STD`), and the std.
    sp: [f32; Z],
    sd: [f32; Z],
    mu: [f32; Z],
    z: [f32; Z],
    pz1: [f32; F],
    pz2: [f32; F],
    /// Reset, update, candidate gates.
    gates: [f32; G],
    /// Candidate block of the hidden projection.
    ghn: [f32; H],
}

impl Default for Row {
    fn default() -> Self {
        Row {
            px1: [0.0; F],
            px2: [0.0; F],
            h: [0.0; H],
            a1: [0.0; F],
            a2: [0.0; F],
            eps: [0.0; Z],
            sp: [0.0; Z],
            sd: [0.0; Z],
            mu: [0.0; Z],
            z: [0.0; Z],
            pz1: [0.0; F],
            pz2: [0.0; F],
            gates: [0.0; G],
            ghn: [0.0; H],
        }
    }
}

/// The prior and decoder of one row (only with `L_v`).
#[derive(Clone, Copy, Default)]
struct LvRow {
    p1: [f32; F],
    p2: [f32; F],
    mu_p: [f32; Z],
    sp_p: [f32; Z],
    sd_p: [f32; Z],
    d1: [f32; F],
    d2: [f32; F],
}

/// The forward pass of a batch: the representation and `L_v`, and the tape.
pub struct VrnnTape {
    n: usize,
    /// Inputs per step.
    x_dim: usize,
    /// The inputs, `[T * n * x_dim]` as given.
    x: Vec<f32>,
    rows: Vec<Row>,
    lv: Vec<LvRow>,
    /// The decoder's mean, softplus of the raw std and std of each input, `[T * n *
    /// x_dim]` each (only with `L_v`).
    mu_x: Vec<f32>,
    sp_x: Vec<f32>,
    sd_x: Vec<f32>,
    /// `q(x) = h_T`, `[N][16]`.
    pub rep: Vec<[f32; H]>,
    /// Sum over steps and latent dims of the KL, mean over sequences (0 without `L_v`).
    pub kl: f32,
    /// Sum over steps and features of the NLL, mean over sequences (0 without `L_v`).
    pub nll: f32,
}

/// Gradients of every VRNN parameter (`None` for the prior and decoder without `L_v`).
pub struct VrnnGrads {
    px1: InGrad<F>,
    px2: LayerGrad<F, F>,
    enc_x: LayerGrad<F, F>,
    rnn_x: LayerGrad<F, G>,
    enc_h: LayerGrad<H, F>,
    rnn_h: LayerGrad<H, G>,
    enc1: LayerGrad<F, F>,
    enc_head: LayerGrad<F, { 2 * Z }>,
    pz1: LayerGrad<Z, F>,
    pz2: LayerGrad<F, F>,
    rnn_z: LayerGrad<F, G>,
    lv: Option<LvGrads>,
}

struct LvGrads {
    pr1: LayerGrad<H, F>,
    pr2: LayerGrad<F, F>,
    pr_head: LayerGrad<F, { 2 * Z }>,
    dec1: LayerGrad<{ F + H }, F>,
    dec2: LayerGrad<F, F>,
    dec_head: OutGrad<F>,
}

impl VrnnGrads {
    /// `(parameter tensor, gradient)` for every parameter that has one, the tensors
    /// taken from `v` (the network the weights were read from).
    pub fn pairs<'a>(&self, v: &'a Vrnn) -> Vec<(&'a Tensor, Vec<f32>)> {
        fn lin<'a, const I: usize, const O: usize>(out: &mut Vec<(&'a Tensor, Vec<f32>)>, l: &'a Linear, g: &LayerGrad<I, O>) {
            out.push((&l.w, g.w_flat()));
            out.push((&l.b, g.b.to_vec()));
        }
        let mut out = Vec::with_capacity(34);
        out.push((&v.phi_x.l1.w, self.px1.w_flat()));
        out.push((&v.phi_x.l1.b, self.px1.b.to_vec()));
        lin(&mut out, &v.phi_x.l2, &self.px2);
        lin(&mut out, &v.enc_x, &self.enc_x);
        out.push((&v.enc_h, self.enc_h.w_flat()));
        lin(&mut out, &v.enc1, &self.enc1);
        lin(&mut out, &v.enc_head, &self.enc_head);
        lin(&mut out, &v.phi_z.l1, &self.pz1);
        lin(&mut out, &v.phi_z.l2, &self.pz2);
        lin(&mut out, &v.rnn_x, &self.rnn_x);
        out.push((&v.rnn_z, self.rnn_z.w_flat()));
        lin(&mut out, &v.rnn_h, &self.rnn_h);
        if let Some(g) = &self.lv {
            lin(&mut out, &v.prior.l1, &g.pr1);
            lin(&mut out, &v.prior.l2, &g.pr2);
            lin(&mut out, &v.prior_head, &g.pr_head);
            lin(&mut out, &v.dec.l1, &g.dec1);
            lin(&mut out, &v.dec.l2, &g.dec2);
            out.push((&v.dec_head.w, g.dec_head.w_flat()));
            out.push((&v.dec_head.b, g.dec_head.b.clone()));
        }
        out
    }
}

/// Runs the VRNN over `n` sequences in training mode (`z_t = mu + sd * eps_t`).
///
/// # Shapes
/// `x: [T * n * x_dim]` and `eps: [T * n * 2]`, time-major and row-major as in
/// `Vrnn::forward` (row `t * n + i` = step `t` of sequence `i`). `with_lv`: also the
/// prior, the decoder and `L_v`.
pub fn forward(w: &VrnnWeights, x: &[f32], eps: &[f32], n: usize, with_lv: bool) -> VrnnTape {
    let xd = w.x_dim;
    assert_eq!(x.len(), T * n * xd, "vrnn grad: input of {} values for {n} sequences of {xd} inputs", x.len());
    assert_eq!(eps.len(), T * n * Z, "vrnn grad: noise of {} values for {n} sequences", eps.len());
    let mut rows = vec![Row::default(); T * n];
    let mut h = vec![[0f32; H]; n];
    for t in 0..T {
        for i in 0..n {
            let r = t * n + i;
            let row = &mut rows[r];
            let xr = &x[r * xd..(r + 1) * xd];
            row.eps.copy_from_slice(&eps[r * Z..(r + 1) * Z]);
            row.h = h[i];
            row.px1 = w.px1.fwd(xr);
            row.px2 = w.px2.fwd(&relu(row.px1));
            let px = relu(row.px2);
            let ex = w.enc_x.fwd(&px);
            let gx = w.rnn_x.fwd(&px);
            let eh_ = w.enc_h.fwd(&row.h);
            let gh = w.rnn_h.fwd(&row.h);
            for j in 0..F {
                row.a1[j] = eh_[j] + ex[j];
            }
            row.a2 = w.enc1.fwd(&relu(row.a1));
            let head = w.enc_head.fwd(&relu(row.a2));
            for k in 0..Z {
                row.mu[k] = head[k];
                row.sp[k] = softplus(head[Z + k]);
                row.sd[k] = row.sp[k] + MIN_STD as f32;
                row.z[k] = row.mu[k] + row.sd[k] * row.eps[k];
            }
            row.pz1 = w.pz1.fwd(&row.z);
            row.pz2 = w.pz2.fwd(&relu(row.pz1));
            let gz = w.rnn_z.fwd(&relu(row.pz2));
            // The GRU's input is both the step's and z's projections (summed first).
            let gi: [f32; G] = std::array::from_fn(|j| gz[j] + gx[j]);
            let (gates, ghn, hn) = super::kernels::gru_step::<H, G>(&gi, &gh, &row.h);
            (row.gates, row.ghn) = (gates, ghn);
            h[i] = hn;
        }
    }
    let mut tape = VrnnTape { n, x_dim: xd, x: x.to_vec(), rows, lv: Vec::new(), mu_x: Vec::new(), sp_x: Vec::new(), sd_x: Vec::new(), rep: h, kl: 0.0, nll: 0.0 };
    if with_lv {
        let (mut kl, mut nll) = (0f32, 0f32);
        let (mut mu_x, mut sp_x, mut sd_x) = (vec![0f32; T * n * xd], vec![0f32; T * n * xd], vec![0f32; T * n * xd]);
        let mut dh = vec![0f32; 2 * xd];
        tape.lv = tape
            .rows
            .iter()
            .enumerate()
            .map(|(r, row)| {
                let mut l = LvRow { p1: w.pr1.fwd(&row.h), ..LvRow::default() };
                l.p2 = w.pr2.fwd(&relu(l.p1));
                let ph = w.pr_head.fwd(&relu(l.p2));
                for k in 0..Z {
                    l.mu_p[k] = ph[k];
                    l.sp_p[k] = softplus(ph[Z + k]);
                    l.sd_p[k] = l.sp_p[k] + MIN_STD as f32;
                    let (sq, sp) = (row.sd[k], l.sd_p[k]);
                    let dm = row.mu[k] - l.mu_p[k];
                    kl += (sp.ln() - sq.ln()) + (sq * sq + dm * dm) / (2.0 * (sp * sp)) - 0.5;
                }
                let mut dec_in = [0f32; F + H];
                dec_in[..F].copy_from_slice(&relu(row.pz2));
                dec_in[F..].copy_from_slice(&row.h);
                l.d1 = w.dec1.fwd(&dec_in);
                l.d2 = w.dec2.fwd(&relu(l.d1));
                w.dec_head.fwd_into(&relu(l.d2), &mut dh);
                for k in 0..xd {
                    let q = r * xd + k;
                    mu_x[q] = dh[k];
                    sp_x[q] = softplus(dh[xd + k]);
                    sd_x[q] = sp_x[q] + MIN_STD as f32;
                    let (d, s) = (x[q] - mu_x[q], sd_x[q]);
                    nll += s.ln() + (d * d) / (2.0 * (s * s)) + HALF_LN_2PI as f32;
                }
                l
            })
            .collect();
        (tape.mu_x, tape.sp_x, tape.sd_x) = (mu_x, sp_x, sd_x);
        tape.kl = kl / n as f32;
        tape.nll = nll / n as f32;
    }
    tape
}

/// Back-propagation from the gradient of the loss with respect to `rep` (`d_rep`,
/// `[n][16]`) and the weight `lv_weight` of `L_v` in the loss (ignored, and no prior or
/// decoder gradient, when the forward pass ran without `L_v`).
pub fn backward(w: &VrnnWeights, tape: &VrnnTape, d_rep: &[[f32; H]], lv_weight: f32) -> VrnnGrads {
    let n = tape.n;
    assert_eq!(d_rep.len(), n, "vrnn grad: d_rep of {} rows for {n} sequences", d_rep.len());
    let xd = tape.x_dim;
    let mut g = VrnnGrads {
        px1: InGrad::zero(xd),
        px2: LayerGrad::zero(),
        enc_x: LayerGrad::zero(),
        rnn_x: LayerGrad::zero(),
        enc_h: LayerGrad::zero(),
        rnn_h: LayerGrad::zero(),
        enc1: LayerGrad::zero(),
        enc_head: LayerGrad::zero(),
        pz1: LayerGrad::zero(),
        pz2: LayerGrad::zero(),
        rnn_z: LayerGrad::zero(),
        lv: None,
    };
    // Gradients that L_v sends into each row: h_{t-1}, phi_z's output, the posterior
    // mean and std.
    let mut ext_h = vec![[0f32; H]; T * n];
    let mut ext_pz = vec![[0f32; F]; T * n];
    let mut ext_mu = vec![[0f32; Z]; T * n];
    let mut ext_sd = vec![[0f32; Z]; T * n];
    if !tape.lv.is_empty() {
        let c = lv_weight / n as f32;
        let mut lg = LvGrads {
            pr1: LayerGrad::zero(),
            pr2: LayerGrad::zero(),
            pr_head: LayerGrad::zero(),
            dec1: LayerGrad::zero(),
            dec2: LayerGrad::zero(),
            dec_head: OutGrad::zero(2 * xd),
        };
        let mut d_dh = vec![0f32; 2 * xd];
        for (r, (row, l)) in tape.rows.iter().zip(&tape.lv).enumerate() {
            // KL(q || p) per latent dim.
            let mut d_ph = [0f32; 2 * Z];
            for k in 0..Z {
                let (sq, sp) = (row.sd[k], l.sd_p[k]);
                let dm = row.mu[k] - l.mu_p[k];
                let vp = sp * sp;
                ext_mu[r][k] = c * dm / vp;
                ext_sd[r][k] = c * (sq / vp - 1.0 / sq);
                d_ph[k] = -c * dm / vp;
                d_ph[Z + k] = c * (1.0 / sp - (sq * sq + dm * dm) / (vp * sp)) * softplus_slope(l.sp_p[k]);
            }
            let p2 = relu(l.p2);
            lg.pr_head.acc(&p2, &d_ph);
            let d2 = relu_back(&l.p2, w.pr_head.back(&d_ph));
            lg.pr2.acc(&relu(l.p1), &d2);
            let d1 = relu_back(&l.p1, w.pr2.back(&d2));
            lg.pr1.acc(&row.h, &d1);
            let dh_prior = w.pr1.back(&d1);
            // Gaussian NLL of x_t.
            for k in 0..xd {
                let q = r * xd + k;
                let (d, s) = (tape.x[q] - tape.mu_x[q], tape.sd_x[q]);
                let v = s * s;
                d_dh[k] = -c * d / v;
                d_dh[xd + k] = c * (1.0 / s - d * d / (v * s)) * softplus_slope(tape.sp_x[q]);
            }
            lg.dec_head.acc(&relu(l.d2), &d_dh);
            let dd2 = relu_back(&l.d2, w.dec_head.back(&d_dh));
            lg.dec2.acc(&relu(l.d1), &dd2);
            let dd1 = relu_back(&l.d1, w.dec2.back(&dd2));
            let mut dec_in = [0f32; F + H];
            dec_in[..F].copy_from_slice(&relu(row.pz2));
            dec_in[F..].copy_from_slice(&row.h);
            lg.dec1.acc(&dec_in, &dd1);
            let d_in = w.dec1.back(&dd1);
            for k in 0..F {
                ext_pz[r][k] = d_in[k];
            }
            for k in 0..H {
                ext_h[r][k] = dh_prior[k] + d_in[F + k];
            }
        }
        g.lv = Some(lg);
    }
    // Back-propagation through time.
    let mut dh: Vec<[f32; H]> = d_rep.to_vec();
    let mut dex = vec![[0f32; F]; T * n];
    let mut dgx = vec![[0f32; G]; T * n];
    for t in (0..T).rev() {
        for i in 0..n {
            let r = t * n + i;
            let row = &tape.rows[r];
            let d = dh[i];
            let (dgi, dgh, mut dh_new) = super::kernels::gru_step_back::<H, G>(&row.gates, &row.ghn, &row.h, &d);
            g.rnn_h.acc(&row.h, &dgh);
            let back_h = w.rnn_h.back(&dgh);
            let pz = relu(row.pz2);
            g.rnn_z.acc(&pz, &dgi);
            let mut dpz = w.rnn_z.back(&dgi);
            for k in 0..F {
                dpz[k] += ext_pz[r][k];
            }
            dgx[r] = dgi;
            let dpz2 = relu_back(&row.pz2, dpz);
            g.pz2.acc(&relu(row.pz1), &dpz2);
            let dpz1 = relu_back(&row.pz1, w.pz2.back(&dpz2));
            g.pz1.acc(&row.z, &dpz1);
            let dz = w.pz1.back(&dpz1);
            let mut d_head = [0f32; 2 * Z];
            for k in 0..Z {
                d_head[k] = dz[k] + ext_mu[r][k];
                d_head[Z + k] = (dz[k] * row.eps[k] + ext_sd[r][k]) * softplus_slope(row.sp[k]);
            }
            g.enc_head.acc(&relu(row.a2), &d_head);
            let da2 = relu_back(&row.a2, w.enc_head.back(&d_head));
            g.enc1.acc(&relu(row.a1), &da2);
            let da1 = relu_back(&row.a1, w.enc1.back(&da2));
            dex[r] = da1;
            g.enc_h.acc(&row.h, &da1);
            let back_e = w.enc_h.back(&da1);
            for k in 0..H {
                dh_new[k] += back_h[k] + back_e[k] + ext_h[r][k];
            }
            dh[i] = dh_new;
        }
    }
    // The layers that ran on all steps at once.
    for (r, row) in tape.rows.iter().enumerate() {
        let px = relu(row.px2);
        g.enc_x.acc(&px, &dex[r]);
        g.rnn_x.acc(&px, &dgx[r]);
        let a = w.enc_x.back(&dex[r]);
        let b = w.rnn_x.back(&dgx[r]);
        let mut dpx = [0f32; F];
        for k in 0..F {
            dpx[k] = a[k] + b[k];
        }
        let d2 = relu_back(&row.px2, dpx);
        g.px2.acc(&relu(row.px1), &d2);
        let d1 = relu_back(&row.px1, w.px2.back(&d2));
        g.px1.acc(&tape.x[r * xd..(r + 1) * xd], &d1);
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::params::Params;
    use crate::nn::params::normal_noise;

    fn vals(t: &Tensor) -> Vec<f32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap()
    }

    /// Representation, `L_v` and every parameter gradient of a loss
    /// `sum(rep * c) + gamma L_v` equal what candle's autograd gives for
    /// `Vrnn::forward`, with and without `L_v`, at several input widths.
    #[test]
    fn gradients_match_candle_autograd() {
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(crate::util::derive_seed(3, "vrnn-grad"));
        // The raw width (one network for its three cases), then the widths of `tta`
        // and `raw+tta` (nn::features), a network each.
        let mut net: Option<(usize, Params, Vrnn)> = None;
        for (x_dim, n, with_lv, gamma) in [(4usize, 32usize, true, 0.5f64), (4, 5, false, 0.0), (4, 1, true, 1.0), (7, 9, true, 0.5), (11, 3, false, 0.0), (11, 16, true, 1.0)] {
            if net.as_ref().is_none_or(|(d, _, _)| *d != x_dim) {
                let mut p = Params::new();
                let v = Vrnn::with_input(&mut p, x_dim, &mut rng).unwrap();
                net = Some((x_dim, p, v));
            }
            let (_, p, v) = net.as_ref().unwrap();
            let w = VrnnWeights::new(v).unwrap();
            let x = (normal_noise(T * n, x_dim, &mut rng).unwrap() * 2.0).unwrap();
            let eps = normal_noise(T * n, Z, &mut rng).unwrap();
            let c = normal_noise(n, H, &mut rng).unwrap();
            let pass = v.forward(&x, n, Some(&eps), with_lv).unwrap();
            let mut loss = (&pass.rep * &c).unwrap().sum_all().unwrap();
            if with_lv {
                loss = (loss + (pass.kl.as_ref().unwrap() + pass.nll.as_ref().unwrap()).unwrap().affine(gamma, 0.0).unwrap()).unwrap();
            }
            let grads = loss.backward().unwrap();
            let tape = forward(&w, &vals(&x), &vals(&eps), n, with_lv);
            let rep: Vec<f32> = tape.rep.iter().flatten().copied().collect();
            for (a, b) in rep.iter().zip(vals(&pass.rep)) {
                assert!((a - b).abs() < 1e-5, "width {x_dim}, n {n}: rep {a} vs {b}");
            }
            if with_lv {
                let (kl, nll) = (pass.kl.unwrap().to_scalar::<f32>().unwrap(), pass.nll.unwrap().to_scalar::<f32>().unwrap());
                assert!((tape.kl - kl).abs() < 1e-4 * kl.abs().max(1.0), "kl {} vs {kl}", tape.kl);
                assert!((tape.nll - nll).abs() < 1e-4 * nll.abs().max(1.0), "nll {} vs {nll}", tape.nll);
            }
            let cv = vals(&c);
            let d_rep: Vec<[f32; H]> = cv.chunks_exact(H).map(|r| r.try_into().unwrap()).collect();
            let ours = backward(&w, &tape, &d_rep, gamma as f32).pairs(&v);
            let n_candle = p.vars().filter(|(_, var)| grads.get(var.as_tensor()).is_some()).count();
            assert_eq!(ours.len(), n_candle, "n {n}, lv {with_lv}: the same parameters have gradients");
            for (t, g) in &ours {
                let want = vals(grads.get(t).expect("candle has this gradient"));
                let name = p.vars().find(|(_, var)| var.as_tensor().id() == t.id()).unwrap().0.clone();
                let scale = want.iter().fold(0f32, |m, x| m.max(x.abs()));
                let worst = g.iter().zip(&want).fold(0f32, |m, (a, b)| m.max((a - b).abs()));
                // 1e-5, or 1e-6 of the gradient's scale for the decoder's large sums
                // over many inputs (f32 rounding: 1.5e-5 at a scale of 109).
                assert!(worst < 1e-5f32.max(1e-6 * scale), "width {x_dim}, n {n}, lv {with_lv}: {name} differs by {worst} (scale {scale})");
            }
        }
    }
}
