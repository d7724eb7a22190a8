//! The GRU recurrence of [`RecurrentEncoder`](super::frontend::RecurrentEncoder) as
//! one candle operation with a hand-written backward pass.
//!
//! Written as candle operations, ten GRU steps cost about 120 small tensor operations
//! forward and twice as many backward, each with its own allocation: for the
//! baselines' model (hidden 32, batch 16) that dispatch cost dominates a training
//! step. Here the whole loop `h_t = GRU(gx_t, h_{t-1})`, `h_0 = 0`, runs in plain Rust
//! on one [`CustomOp3`] whose backward pass (back-propagation through time) returns
//! the gradients of the input projections and of the hidden weights and bias at once.
//! The equations are [`gru_update`](super::frontend::gru_update)'s (PyTorch's), with
//! the gates' exponential from [`approx::exp_approx`](super::approx) (relative error about
//! 2e-7); values and gradients agree with the candle-operation loop to 1e-5 (tested
//! below).
use super::approx::{sigmoid_approx, tanh_approx};
use candle_core::{CpuStorage, CustomOp3, DType, Layout, Shape, Tensor};
use std::sync::Mutex;

/// One GRU update from precomputed projections (PyTorch `nn.GRU` equations):
/// `r = s(gi_r + gh_r)`, `u = s(gi_u + gh_u)`, `n = tanh(gi_n + r * gh_n)`,
/// `h' = (1 - u) n + u h`.
///
/// # Shapes
/// `gi = x W_i + b_i: [B, 3H]`, `gh = h W_h + b_h: [B, 3H]` (gate blocks r, u, n),
/// `h: [B, H]` -> `[B, H]`.
pub fn gru_update(gi: &Tensor, gh: &Tensor, h: &Tensor, hidden: usize) -> CResult<Tensor> {
    let ru = candle_nn::ops::sigmoid(&(gi.narrow(1, 0, 2 * hidden)? + gh.narrow(1, 0, 2 * hidden)?)?)?;
    let r = ru.narrow(1, 0, hidden)?;
    let u = ru.narrow(1, hidden, hidden)?;
    let n = (gi.narrow(1, 2 * hidden, hidden)? + (r * gh.narrow(1, 2 * hidden, hidden)?)?)?.tanh()?;
    // (1 - u) n + u h = n + u (h - n)
    &n + (u * (h - &n)?)?
}

/// The GRU's weight bound, PyTorch's U(-1/sqrt(H), 1/sqrt(H)).
pub fn gru_bound(hidden: usize) -> f64 {
    1.0 / (hidden as f64).sqrt()
}


type CResult<T> = candle_core::Result<T>;

/// What the forward pass keeps for the backward pass (all row-major).
struct Tape {
    /// `h_0 .. h_T`: `[(T + 1) * N, H]`.
    hs: Vec<f32>,
    /// Per step: reset, update and candidate gates, `[T * N, 3H]`.
    gates: Vec<f32>,
    /// Per step: the hidden projection's candidate block `(h W_h + b_h)_n`, `[T * N, H]`.
    ghn: Vec<f32>,
}

/// The recurrence over `steps` time steps of `n` sequences with hidden size `hidden`.
struct GruLoop {
    steps: usize,
    n: usize,
    hidden: usize,
    /// Record the tape for a backward pass (false when no input tracks gradients, e.g.
    /// for prediction with detached weights: then only `h_T` is kept).
    keep_tape: bool,
    tape: Mutex<Option<Tape>>,
}

fn contiguous<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> CResult<&'a [f32]> {
    let CpuStorage::F32(v) = s else {
        candle_core::bail!("gru loop: {what} must be f32");
    };
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&v[a..b]),
        None => candle_core::bail!("gru loop: {what} must be contiguous"),
    }
}

impl GruLoop {
    /// Runs the recurrence, returning the tape. `gx: [T * N, 3H]` time-major,
    /// `w: [H, 3H]`, `b: [3H]`.
    fn run(&self, gx: &[f32], w: &[f32], b: &[f32]) -> Tape {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: the CPU has AVX2 and FMA (checked on the line above), the only
                // requirement of calling a function compiled for them.
                return unsafe { self.run_avx2(gx, w, b) };
            }
        }
        self.run_impl(gx, w, b)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn run_avx2(&self, gx: &[f32], w: &[f32], b: &[f32]) -> Tape {
        self.run_impl(gx, w, b)
    }

    /// Fixed-size rows for the hidden sizes the registry uses (the accumulators stay
    /// in vector registers), plain slices for any other.
    #[inline(always)]
    fn run_impl(&self, gx: &[f32], w: &[f32], b: &[f32]) -> Tape {
        match self.hidden {
            16 => self.run_fixed::<16, 48>(gx, w, b),
            20 => self.run_fixed::<20, 60>(gx, w, b),
            24 => self.run_fixed::<24, 72>(gx, w, b),
            28 => self.run_fixed::<28, 84>(gx, w, b),
            32 => self.run_fixed::<32, 96>(gx, w, b),
            _ => self.run_dyn(gx, w, b),
        }
    }

    #[inline(always)]
    fn run_fixed<const H: usize, const G: usize>(&self, gx: &[f32], w: &[f32], b: &[f32]) -> Tape {
        debug_assert_eq!(G, 3 * H);
        let (t_n, n) = (self.steps, self.n);
        let w: &[[f32; G]] = w.as_chunks::<G>().0;
        let b: &[f32; G] = b.try_into().expect("bias of 3H");
        let gx: &[[f32; G]] = gx.as_chunks::<G>().0;
        // Without a tape only two time steps of states are kept (`t % 2`).
        let keep = self.keep_tape;
        let mut hs = vec![[0f32; H]; if keep { (t_n + 1) * n } else { 2 * n }];
        let mut gates = vec![[0f32; G]; if keep { t_n * n } else { 0 }];
        let mut ghn = vec![[0f32; H]; if keep { t_n * n } else { 0 }];
        let slot = |t: usize, i: usize| if keep { t * n + i } else { (t % 2) * n + i };
        for t in 0..t_n {
            for i in 0..n {
                let r = t * n + i;
                let hp = hs[slot(t, i)];
                let mut gh = *b;
                for (hk, wk) in hp.iter().zip(w) {
                    for (y, wj) in gh.iter_mut().zip(wk) {
                        *y += hk * wj;
                    }
                }
                let (gt, gn, hn) = super::kernels::gru_step::<H, G>(&gx[r], &gh, &hp);
                if keep {
                    gates[r] = gt;
                    ghn[r] = gn;
                }
                hs[slot(t + 1, i)] = hn;
            }
        }
        if !keep {
            // The caller reads the last `n` rows: h_T.
            let last = (t_n % 2) * n;
            hs = hs[last..last + n].to_vec();
        }
        Tape { hs: hs.into_flattened(), gates: gates.into_flattened(), ghn: ghn.into_flattened() }
    }

    #[inline(always)]
    fn run_dyn(&self, gx: &[f32], w: &[f32], b: &[f32]) -> Tape {
        let (t_n, n, h) = (self.steps, self.n, self.hidden);
        let g = 3 * h;
        let mut hs = vec![0f32; (t_n + 1) * n * h];
        let mut gates = vec![0f32; t_n * n * g];
        let mut ghn = vec![0f32; t_n * n * h];
        let mut gh = vec![0f32; g];
        for t in 0..t_n {
            let (prev, next) = hs.split_at_mut((t + 1) * n * h);
            let prev = &prev[t * n * h..];
            for i in 0..n {
                let hp = &prev[i * h..(i + 1) * h];
                gh.copy_from_slice(b);
                for (k, &hk) in hp.iter().enumerate() {
                    for (y, wk) in gh.iter_mut().zip(&w[k * g..(k + 1) * g]) {
                        *y += hk * wk;
                    }
                }
                let gi = &gx[(t * n + i) * g..(t * n + i + 1) * g];
                let gt = &mut gates[(t * n + i) * g..(t * n + i + 1) * g];
                for j in 0..2 * h {
                    gt[j] = sigmoid_approx(gi[j] + gh[j]);
                }
                let hn = &mut next[i * h..(i + 1) * h];
                for k in 0..h {
                    let c = tanh_approx(gi[2 * h + k] + gt[k] * gh[2 * h + k]);
                    gt[2 * h + k] = c;
                    hn[k] = c + gt[h + k] * (hp[k] - c);
                }
                ghn[(t * n + i) * h..(t * n + i + 1) * h].copy_from_slice(&gh[2 * h..]);
            }
        }
        Tape { hs, gates, ghn }
    }

    /// Back-propagation through time from `dh_t` (the gradient of `h_T`), returning
    /// `(d gx, d w, d b)`.
    fn backward(&self, tape: &Tape, w: &[f32], dh_t: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                // SAFETY: as in `run`.
                return unsafe { self.backward_avx2(tape, w, dh_t) };
            }
        }
        self.backward_impl(tape, w, dh_t)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn backward_avx2(&self, tape: &Tape, w: &[f32], dh_t: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        self.backward_impl(tape, w, dh_t)
    }

    #[inline(always)]
    fn backward_impl(&self, tape: &Tape, w: &[f32], dh_t: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        match self.hidden {
            16 => self.backward_fixed::<16, 48>(tape, w, dh_t),
            20 => self.backward_fixed::<20, 60>(tape, w, dh_t),
            24 => self.backward_fixed::<24, 72>(tape, w, dh_t),
            28 => self.backward_fixed::<28, 84>(tape, w, dh_t),
            32 => self.backward_fixed::<32, 96>(tape, w, dh_t),
            _ => self.backward_dyn(tape, w, dh_t),
        }
    }

    #[inline(always)]
    fn backward_fixed<const H: usize, const G: usize>(&self, tape: &Tape, w: &[f32], dh_t: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let (t_n, n) = (self.steps, self.n);
        let w: &[[f32; G]] = w.as_chunks::<G>().0;
        let mut wt = vec![[0f32; H]; G];
        for k in 0..H {
            for j in 0..G {
                wt[j][k] = w[k][j];
            }
        }
        let hs: &[[f32; H]] = tape.hs.as_chunks::<H>().0;
        let gates: &[[f32; G]] = tape.gates.as_chunks::<G>().0;
        let ghn: &[[f32; H]] = tape.ghn.as_chunks::<H>().0;
        let mut dgx = vec![[0f32; G]; t_n * n];
        let mut dgh_all = vec![[0f32; G]; t_n * n];
        let mut dh: Vec<[f32; H]> = dh_t.as_chunks::<H>().0.to_vec();
        for t in (0..t_n).rev() {
            for i in 0..n {
                let r = t * n + i;
                let (hp, gt, gn) = (&hs[r], &gates[r], &ghn[r]);
                let d = dh[i];
                let (dgi, dgh, mut dh_new) = super::kernels::gru_step_back::<H, G>(gt, gn, hp, &d);
                for (dj, wj) in dgh.iter().zip(&wt) {
                    for (y, wk) in dh_new.iter_mut().zip(wj) {
                        *y += dj * wk;
                    }
                }
                dh[i] = dh_new;
                dgx[r] = dgi;
                dgh_all[r] = dgh;
            }
        }
        // dW = sum over rows of h_{t-1}^T dgh, one output row at a time (its sums stay in
        // registers); db = sum of dgh.
        let mut dw = vec![[0f32; G]; H];
        for (k, dwk) in dw.iter_mut().enumerate() {
            let mut acc = [0f32; G];
            for (hp, dg) in hs.iter().zip(&dgh_all) {
                let hk = hp[k];
                for (a, d) in acc.iter_mut().zip(dg) {
                    *a += hk * d;
                }
            }
            *dwk = acc;
        }
        let mut db = [0f32; G];
        for dg in &dgh_all {
            for (a, d) in db.iter_mut().zip(dg) {
                *a += d;
            }
        }
        (dgx.into_flattened(), dw.into_flattened(), db.to_vec())
    }

    #[inline(always)]
    fn backward_dyn(&self, tape: &Tape, w: &[f32], dh_t: &[f32]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let (t_n, n, h) = (self.steps, self.n, self.hidden);
        let g = 3 * h;
        // W^T, so that dh = dgh W^T runs over contiguous rows.
        let mut wt = vec![0f32; g * h];
        for k in 0..h {
            for j in 0..g {
                wt[j * h + k] = w[k * g + j];
            }
        }
        let mut dgx = vec![0f32; t_n * n * g];
        let mut dw = vec![0f32; h * g];
        let mut db = vec![0f32; g];
        let mut dh = dh_t.to_vec();
        let mut dgh = vec![0f32; g];
        for t in (0..t_n).rev() {
            for i in 0..n {
                let row = t * n + i;
                let hp = &tape.hs[row * h..(row + 1) * h];
                let gt = &tape.gates[row * g..(row + 1) * g];
                let ghn = &tape.ghn[row * h..(row + 1) * h];
                let dgi = &mut dgx[row * g..(row + 1) * g];
                let dhi = &mut dh[i * h..(i + 1) * h];
                for k in 0..h {
                    let (r, u, c) = (gt[k], gt[h + k], gt[2 * h + k]);
                    let d = dhi[k];
                    // h' = c + u (h - c)
                    let dc = d * (1.0 - u);
                    let du = d * (hp[k] - c);
                    let da_n = dc * (1.0 - c * c);
                    let dr = da_n * ghn[k];
                    dgi[2 * h + k] = da_n;
                    dgh[2 * h + k] = da_n * r;
                    let da_r = dr * r * (1.0 - r);
                    let da_u = du * u * (1.0 - u);
                    dgi[k] = da_r;
                    dgh[k] = da_r;
                    dgi[h + k] = da_u;
                    dgh[h + k] = da_u;
                    dhi[k] = d * u;
                }
                for (k, &hk) in hp.iter().enumerate() {
                    for (y, d) in dw[k * g..(k + 1) * g].iter_mut().zip(&dgh) {
                        *y += hk * d;
                    }
                }
                for (y, d) in db.iter_mut().zip(&dgh) {
                    *y += d;
                }
                for (j, &dj) in dgh.iter().enumerate() {
                    for (y, wj) in dhi.iter_mut().zip(&wt[j * h..(j + 1) * h]) {
                        *y += dj * wj;
                    }
                }
            }
        }
        (dgx, dw, db)
    }
}

impl CustomOp3 for GruLoop {
    fn name(&self) -> &'static str {
        "gru-loop"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout, s3: &CpuStorage, l3: &Layout) -> CResult<(CpuStorage, Shape)> {
        let (n, h) = (self.n, self.hidden);
        let gx = contiguous(s1, l1, "gx")?;
        let w = contiguous(s2, l2, "w_h")?;
        let b = contiguous(s3, l3, "b_h")?;
        if gx.len() != self.steps * n * 3 * h || w.len() != h * 3 * h || b.len() != 3 * h {
            candle_core::bail!("gru loop: shapes {:?}, {:?}, {:?} do not fit {} steps x {n} x hidden {h}", l1.dims(), l2.dims(), l3.dims(), self.steps);
        }
        let tape = self.run(gx, w, b);
        let out = tape.hs[tape.hs.len() - n * h..].to_vec();
        if self.keep_tape {
            *self.tape.lock().expect("tape lock") = Some(tape);
        }
        Ok((CpuStorage::F32(out), Shape::from((n, h))))
    }

    fn bwd(&self, gx: &Tensor, w: &Tensor, b: &Tensor, _res: &Tensor, grad: &Tensor) -> CResult<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let wv = w.flatten_all()?.to_vec1::<f32>()?;
        let tape = match self.tape.lock().expect("tape lock").take() {
            Some(t) => t,
            None => GruLoop { keep_tape: true, tape: Mutex::new(None), ..*self }.run(&gx.flatten_all()?.to_vec1::<f32>()?, &wv, &b.flatten_all()?.to_vec1::<f32>()?),
        };
        let dh = grad.flatten_all()?.to_vec1::<f32>()?;
        let (dgx, dw, db) = self.backward(&tape, &wv, &dh);
        let dev = gx.device();
        Ok((Some(Tensor::from_vec(dgx, gx.shape(), dev)?), Some(Tensor::from_vec(dw, w.shape(), dev)?), Some(Tensor::from_vec(db, b.shape(), dev)?)))
    }
}

/// The last hidden state of a GRU run from `h_0 = 0` over `steps` time steps.
///
/// # Shapes
/// `gx = x W_i + b_i: [steps * N, 3H]` time-major (gate blocks r, u, n), `w_h: [H, 3H]`,
/// `b_h: [3H]` -> `h_T: [N, H]`.
pub fn gru_loop(gx: &Tensor, w_h: &Tensor, b_h: &Tensor, steps: usize, n: usize) -> CResult<Tensor> {
    let (rows, g) = gx.dims2()?;
    let (h, g2) = w_h.dims2()?;
    if g != 3 * h || g2 != g || rows != steps * n || gx.dtype() != DType::F32 {
        candle_core::bail!("gru loop: gx {:?} and w_h {:?} do not fit {steps} steps of {n} sequences", gx.dims(), w_h.dims());
    }
    let keep_tape = gx.track_op() || w_h.track_op() || b_h.track_op();
    gx.contiguous()?.apply_op3(&w_h.contiguous()?, &b_h.contiguous()?, GruLoop { steps, n, hidden: h, keep_tape, tape: Mutex::new(None) })
}

#[cfg(test)]
mod tests {
    use super::*;
        use crate::nn::params::Params;
    use crate::nn::params::normal_noise;
    use crate::nn::DEVICE;

    /// The candle-operation loop the op replaces.
    fn reference(gx: &Tensor, w: &Tensor, b: &Tensor, steps: usize, n: usize, h: usize) -> Tensor {
        let mut st = Tensor::zeros((n, h), DType::F32, &DEVICE).unwrap();
        for t in 0..steps {
            let gh = st.matmul(w).unwrap().broadcast_add(b).unwrap();
            st = gru_update(&gx.narrow(0, t * n, n).unwrap(), &gh, &st, h).unwrap();
        }
        st
    }

    fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
        (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
    }

    /// Values and the gradients of every input equal those of the candle loop, under a
    /// loss that weighs each output differently (so no gradient is trivially uniform).
    #[test]
    fn gru_loop_matches_candle_values_and_gradients() {
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(crate::util::derive_seed(7, "gru"));
        // Fixed-size rows (16, 20, 24, 28, 32) and plain slices (5, 12).
        for (steps, n, h) in [(10usize, 16usize, 32usize), (3, 1, 5), (10, 7, 16), (10, 9, 20), (4, 3, 24), (10, 5, 28), (10, 16, 12)] {
            let mut p = Params::new();
            let gx = p.add("gx", (normal_noise(steps * n, 3 * h, &mut rng).unwrap() * 1.5).unwrap()).unwrap();
            let w = p.uniform("w", &[h, 3 * h], 0.6, &mut rng).unwrap();
            let b = p.uniform("b", &[3 * h], 0.6, &mut rng).unwrap();
            let weight = normal_noise(n, h, &mut rng).unwrap();
            let ours = gru_loop(&gx, &w, &b, steps, n).unwrap();
            // Without gradients (no tape kept) the values are the same.
            let untracked = gru_loop(&gx.detach(), &w.detach(), &b.detach(), steps, n).unwrap();
            assert_eq!(untracked.to_vec2::<f32>().unwrap(), ours.to_vec2::<f32>().unwrap(), "{steps}x{n}x{h}: tape-less values");
            let theirs = reference(&gx, &w, &b, steps, n, h);
            assert!(max_diff(&ours, &theirs) < 1e-5, "values differ by {}", max_diff(&ours, &theirs));
            let g1 = (ours * &weight).unwrap().sqr().unwrap().sum_all().unwrap().backward().unwrap();
            let g2 = (theirs * &weight).unwrap().sqr().unwrap().sum_all().unwrap().backward().unwrap();
            for (name, t) in [("gx", &gx), ("w", &w), ("b", &b)] {
                let (a, c) = (g1.get(t).expect("op gradient"), g2.get(t).expect("candle gradient"));
                let scale = c.abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
                assert!(scale > 1e-3, "{name}: gradient vanishes, the comparison would be empty");
                let d = max_diff(a, c);
                assert!(d < 1e-5, "{steps}x{n}x{h}: gradient of {name} differs by {d} (scale {scale})");
            }
        }
    }
}
