//! Fixed-size kernels shared by the hand-written passes: the dense layer [`Dense`]
//! (inference in [`super::fast`], the VRNN's training step in [`super::vrnn_grad`]) and
//! one GRU step forward and its backward (the front end's GRU op in
//! [`super::recurrence`], and the training step). The candle model ([`super::vrnn`])
//! stays the reference the gradient and inference tests compare them against.
//!
//! Gate layout of a `3H` row: reset `r` | update `u` | candidate `c`;
//! `h' = c + u (h - c)`, with `c = tanh(gi_c + r * gh_c)`.
use super::approx::{sigmoid_approx, tanh_approx};
use super::params::Linear;
use candle_core::Tensor;

pub(crate) fn tensor_vec(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

/// A dense layer `y = x W + b` with `W` row-major `[IN, OUT]`.
#[derive(Clone)]
pub(crate) struct Dense<const IN: usize, const OUT: usize> {
    pub(crate) w: Box<[[f32; OUT]; IN]>,
    pub(crate) b: [f32; OUT],
}

impl<const IN: usize, const OUT: usize> Dense<IN, OUT> {
    /// From column blocks `[IN, out_k]` (laid side by side) and their biases (`None`:
    /// zero), taking only the first `take_k` columns of each block.
    pub(crate) fn from_blocks(blocks: &[(&Tensor, Option<&Tensor>, usize)]) -> candle_core::Result<Self> {
        let mut w = Box::new([[0f32; OUT]; IN]);
        let mut b = [0f32; OUT];
        let mut col = 0;
        for (wt, bt, take) in blocks {
            let (inp, out) = wt.dims2()?;
            if inp != IN || col + take > OUT || *take > out {
                candle_core::bail!("dense layer: weight of shape [{inp}, {out}] does not fit [{IN}, {OUT}] at column {col}");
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
            candle_core::bail!("dense layer: blocks fill {col} of {OUT} columns");
        }
        Ok(Dense { w, b })
    }

    /// From a weight of exactly `[IN, OUT]` and an optional bias (`None`: zero).
    pub(crate) fn new(w: &Tensor, b: Option<&Tensor>) -> candle_core::Result<Self> {
        let (i, o) = w.dims2()?;
        if i != IN || o != OUT {
            candle_core::bail!("dense layer: weight of shape [{i}, {o}], expected [{IN}, {OUT}]");
        }
        Self::from_blocks(&[(w, b, OUT)])
    }

    pub(crate) fn lin(l: &Linear) -> candle_core::Result<Self> {
        Self::new(&l.w, Some(&l.b))
    }

    /// `x W + b` for `B` inputs at once (with `FMA` as fused multiply-adds, only where
    /// the CPU has them: elsewhere `mul_add` is a slow library call): the `B` accumulators are independent, so the
    /// multiply-adds of different inputs overlap instead of waiting on each other
    /// (one input alone is a chain of `IN` dependent multiply-adds), and each weight
    /// row is loaded once for all `B`. Without `FMA` every output is summed in input
    /// order, so the result does not depend on the CPU's vector width.
    #[inline(always)]
    pub(crate) fn apply_b<const FMA: bool, const B: usize>(&self, x: &[[f32; IN]; B]) -> [[f32; OUT]; B] {
        let mut y = [self.b; B];
        for (k, row) in self.w.iter().enumerate() {
            for b in 0..B {
                let xk = x[b][k];
                for (yj, wj) in y[b].iter_mut().zip(row) {
                    *yj = if FMA { xk.mul_add(*wj, *yj) } else { *yj + xk * wj };
                }
            }
        }
        y
    }

    /// `x W + b` for one input, without fused multiply-adds.
    #[inline(always)]
    pub(crate) fn fwd(&self, x: &[f32; IN]) -> [f32; OUT] {
        let [y] = self.apply_b::<false, 1>(&[*x]);
        y
    }

    /// `W^T`, `[OUT, IN]` row-major: the backward pass's `dy W^T` then runs along rows.
    pub(crate) fn transposed(&self) -> Box<[[f32; IN]; OUT]> {
        let mut wt = Box::new([[0f32; IN]; OUT]);
        for (k, row) in self.w.iter().enumerate() {
            for (j, wj) in row.iter().enumerate() {
                wt[j][k] = *wj;
            }
        }
        wt
    }
}

/// A dense layer `y = x W + b` whose input width is chosen at run time (the first
/// layer of a network, which reads a step's inputs: `nn::features`): `W` row-major
/// `[in, OUT]`. The same order of operations as [`Dense`], so for a width of `IN` it
/// computes what `Dense<IN, OUT>` does, bit for bit.
#[derive(Clone)]
pub(crate) struct DenseIn<const OUT: usize> {
    pub(crate) w: Vec<[f32; OUT]>,
    pub(crate) b: [f32; OUT],
}

impl<const OUT: usize> DenseIn<OUT> {
    /// From a weight `[in, OUT]` and an optional bias (`None`: zero).
    pub(crate) fn new(w: &Tensor, b: Option<&Tensor>) -> candle_core::Result<Self> {
        let (i, o) = w.dims2()?;
        if o != OUT {
            candle_core::bail!("dense layer: weight of shape [{i}, {o}], expected [in, {OUT}]");
        }
        let wv = tensor_vec(w)?;
        let rows = wv.chunks_exact(OUT).map(|r| r.try_into().expect("rows of OUT")).collect();
        let mut bias = [0f32; OUT];
        if let Some(b) = b {
            bias.copy_from_slice(&tensor_vec(b)?);
        }
        Ok(DenseIn { w: rows, b: bias })
    }

    pub(crate) fn lin(l: &Linear) -> candle_core::Result<Self> {
        Self::new(&l.w, Some(&l.b))
    }

    /// The input width.
    pub(crate) fn in_dim(&self) -> usize {
        self.w.len()
    }

    /// `x W + b` for `B` inputs of [`Self::in_dim`] values each (see
    /// [`Dense::apply_b`]).
    #[inline(always)]
    pub(crate) fn apply_b<const FMA: bool, const B: usize>(&self, x: &[&[f32]; B]) -> [[f32; OUT]; B] {
        let n = self.w.len();
        let x: [&[f32]; B] = std::array::from_fn(|b| &x[b][..n]);
        let mut y = [self.b; B];
        for (k, row) in self.w.iter().enumerate() {
            for b in 0..B {
                let xk = x[b][k];
                for (yj, wj) in y[b].iter_mut().zip(row) {
                    *yj = if FMA { xk.mul_add(*wj, *yj) } else { *yj + xk * wj };
                }
            }
        }
        y
    }

    /// `x W + b` for one input, without fused multiply-adds.
    #[inline(always)]
    pub(crate) fn fwd(&self, x: &[f32]) -> [f32; OUT] {
        let [y] = self.apply_b::<false, 1>(&[x]);
        y
    }
}

/// A dense layer `y = x W + b` whose output width is chosen at run time (a head that
/// predicts a step's inputs), kept both ways: `W` row-major `[IN, out]` for the
/// forward pass (each output summed in input order, as [`Dense`] sums it, the outputs
/// side by side) and `W^T` `[out, IN]` for the backward pass.
#[derive(Clone)]
pub(crate) struct DenseOut<const IN: usize> {
    /// `W`: `IN` rows of `out` weights.
    pub(crate) w: Vec<f32>,
    /// `W^T`: one row of `IN` weights per output.
    pub(crate) wt: Vec<[f32; IN]>,
    pub(crate) b: Vec<f32>,
}

impl<const IN: usize> DenseOut<IN> {
    pub(crate) fn lin(l: &Linear) -> candle_core::Result<Self> {
        let (i, o) = l.w.dims2()?;
        if i != IN {
            candle_core::bail!("dense layer: weight of shape [{i}, {o}], expected [{IN}, out]");
        }
        let wv = tensor_vec(&l.w)?;
        let wt = (0..o).map(|j| std::array::from_fn(|k| wv[k * o + j])).collect();
        Ok(DenseOut { w: wv, wt, b: tensor_vec(&l.b)? })
    }

    /// The output width.
    pub(crate) fn out_dim(&self) -> usize {
        self.wt.len()
    }

    /// `x W + b` into `y` (of [`Self::out_dim`] values), without fused multiply-adds.
    #[inline(always)]
    pub(crate) fn fwd_into(&self, x: &[f32; IN], y: &mut [f32]) {
        let out = self.b.len();
        let y = &mut y[..out];
        y.copy_from_slice(&self.b);
        for (xk, row) in x.iter().zip(self.w.chunks_exact(out)) {
            for (yj, wj) in y.iter_mut().zip(row) {
                *yj += xk * wj;
            }
        }
    }

    /// `dy W^T` (the gradient of the input), summed over the outputs in order.
    #[inline(always)]
    pub(crate) fn back(&self, dy: &[f32]) -> [f32; IN] {
        let mut dx = [0f32; IN];
        for (d, row) in dy.iter().zip(&self.wt) {
            for (xk, wk) in dx.iter_mut().zip(row) {
                *xk += d * wk;
            }
        }
        dx
    }
}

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
