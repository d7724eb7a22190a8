//! Plain-Rust inference of CTSDG's VRNN and classifier for small batches. In the
//! streaming loop a step has a handful of live pairs, where candle's per-operation
//! dispatch (about 150 operations per window of 10 steps) costs far more than the
//! arithmetic (about 40k multiply-adds per window). Same equations as
//! `vrnn::Vrnn::forward` with `z_t` = the encoder mean; results agree with candle's to
//! float rounding (tested), and large batches keep using candle's matmuls.
use super::frontend::Classifier;
use super::params::{Linear, Mlp2};
use super::vrnn::{Vrnn, H_DIM, Z_DIM};
use crate::dataset::{N_FEATURES, WINDOW_STEPS};
use candle_core::Tensor;

/// Batches up to this size take the plain-Rust path.
pub const FAST_MAX_BATCH: usize = 48;

/// A dense layer `y = x W + b`, `W` row-major `[inp, out]`.
struct Dense {
    w: Vec<f32>,
    b: Vec<f32>,
    inp: usize,
    out: usize,
}

fn tensor_vec(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

impl Dense {
    fn new(w: &Tensor, b: Option<&Tensor>) -> candle_core::Result<Dense> {
        let (inp, out) = w.dims2()?;
        let b = match b {
            Some(b) => tensor_vec(b)?,
            None => vec![0.0; out],
        };
        Ok(Dense { w: tensor_vec(w)?, b, inp, out })
    }
    fn lin(l: &Linear) -> candle_core::Result<Dense> {
        Dense::new(&l.w, Some(&l.b))
    }
    /// `y = x W + b` into `y` (length `out`).
    #[inline]
    fn apply(&self, x: &[f32], y: &mut [f32]) {
        y.copy_from_slice(&self.b);
        for (k, &xv) in x.iter().enumerate().take(self.inp) {
            let row = &self.w[k * self.out..(k + 1) * self.out];
            for (yj, wj) in y.iter_mut().zip(row) {
                *yj += xv * wj;
            }
        }
    }
}

fn relu(v: &mut [f32]) {
    for x in v {
        *x = x.max(0.0);
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

struct Mlp {
    l1: Dense,
    l2: Dense,
}

impl Mlp {
    fn new(m: &Mlp2) -> candle_core::Result<Mlp> {
        Ok(Mlp { l1: Dense::lin(&m.l1)?, l2: Dense::lin(&m.l2)? })
    }
    /// relu(l2(relu(l1 x))).
    fn apply(&self, x: &[f32], tmp: &mut [f32], y: &mut [f32]) {
        self.l1.apply(x, tmp);
        relu(tmp);
        self.l2.apply(tmp, y);
        relu(y);
    }
}

/// CTSDG's prediction network as plain arrays.
pub struct FastCtsdg {
    phi_x: Mlp,
    enc_x: Dense,
    enc_h: Dense,
    enc1: Dense,
    enc_head: Dense,
    phi_z: Mlp,
    rnn_x: Dense,
    rnn_z: Dense,
    rnn_h: Dense,
    cls1: Dense,
    cls2: Dense,
}

impl FastCtsdg {
    pub fn new(v: &Vrnn, phi: &Classifier) -> candle_core::Result<FastCtsdg> {
        Ok(FastCtsdg {
            phi_x: Mlp::new(&v.phi_x)?,
            enc_x: Dense::lin(&v.enc_x)?,
            enc_h: Dense::new(&v.enc_h, None)?,
            enc1: Dense::lin(&v.enc1)?,
            enc_head: Dense::lin(&v.enc_head)?,
            phi_z: Mlp::new(&v.phi_z)?,
            rnn_x: Dense::lin(&v.rnn_x)?,
            rnn_z: Dense::new(&v.rnn_z, None)?,
            rnn_h: Dense::lin(&v.rnn_h)?,
            cls1: Dense::lin(&phi.l1)?,
            cls2: Dense::lin(&phi.l2)?,
        })
    }

    /// Class probabilities `[N, 2]` (row-major) of `n` windows given time-major as in
    /// `Vrnn::forward`: row `t * n + i` holds step `t` of window `i`.
    pub fn predict(&self, x: &[f32], n: usize) -> Vec<f32> {
        let f = 16;
        let (mut tmp, mut px, mut ex, mut gx) = (vec![0f32; f], vec![0f32; f], vec![0f32; f], vec![0f32; 3 * H_DIM]);
        let (mut he, mut hg, mut e2, mut eh) = (vec![0f32; f], vec![0f32; 3 * H_DIM], vec![0f32; f], vec![0f32; 2 * Z_DIM]);
        let (mut pz, mut gz) = (vec![0f32; f], vec![0f32; 3 * H_DIM]);
        let mut out = Vec::with_capacity(n * 2);
        for i in 0..n {
            let mut h = [0f32; H_DIM];
            for t in 0..WINDOW_STEPS {
                let row = &x[(t * n + i) * N_FEATURES..(t * n + i + 1) * N_FEATURES];
                self.phi_x.apply(row, &mut tmp, &mut px);
                self.enc_x.apply(&px, &mut ex);
                self.rnn_x.apply(&px, &mut gx);
                self.enc_h.apply(&h, &mut he);
                self.rnn_h.apply(&h, &mut hg);
                for (e, a) in ex.iter_mut().zip(&he) {
                    *e = (*e + a).max(0.0);
                }
                self.enc1.apply(&ex, &mut e2);
                relu(&mut e2);
                self.enc_head.apply(&e2, &mut eh);
                self.phi_z.apply(&eh[..Z_DIM], &mut tmp, &mut pz);
                self.rnn_z.apply(&pz, &mut gz);
                for k in 0..H_DIM {
                    let r = sigmoid(gz[k] + gx[k] + hg[k]);
                    let u = sigmoid(gz[H_DIM + k] + gx[H_DIM + k] + hg[H_DIM + k]);
                    let nn = (gz[2 * H_DIM + k] + gx[2 * H_DIM + k] + r * hg[2 * H_DIM + k]).tanh();
                    h[k] = nn + u * (h[k] - nn);
                }
            }
            self.cls1.apply(&h, &mut tmp);
            relu(&mut tmp);
            let mut logits = [0f32; 2];
            self.cls2.apply(&tmp, &mut logits);
            let m = logits[0].max(logits[1]);
            let (a, b) = ((logits[0] - m).exp(), (logits[1] - m).exp());
            out.push(a / (a + b));
            out.push(b / (a + b));
        }
        out
    }
}
