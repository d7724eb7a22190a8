//! Recurrent building blocks shared by CTSDG's VRNN and the baselines: the GRU update
//! (PyTorch's gate order and equations), a plain recurrent front end
//! (`phi_x` then a GRU, the "RNN layer in front" the paper gives every baseline) and
//! the classifier head `phi`.
use super::params::{Linear, Mlp2, Params};
use super::recurrence::{gru_bound, gru_loop};
pub use super::recurrence::gru_update;
use super::NnError;
use crate::sample::{N_FEATURES, WINDOW_STEPS};
use candle_core::Tensor;
use rand::rngs::StdRng;

type CResult<T> = candle_core::Result<T>;

/// Hidden width of `phi_x`, `phi_z` and the VRNN's trunks (paper: 16).
pub const FEAT_DIM: usize = 16;


/// `phi_x` (4 -> 16 -> 16, ReLU) followed by a GRU of hidden size `hidden`; the
/// representation is the last hidden state.
#[derive(Clone)]
pub struct RecurrentEncoder {
    pub phi_x: Mlp2,
    /// Input projection `[16, 3H]` with the input bias.
    pub rnn_x: Linear,
    /// Hidden projection `[H, 3H]` with the hidden bias.
    pub rnn_h: Linear,
    pub hidden: usize,
}

impl RecurrentEncoder {
    /// Parameters: `352 + 3 (16 H + H^2 + 2 H)`.
    pub fn new(p: &mut Params, name: &str, hidden: usize, rng: &mut StdRng) -> Result<Self, NnError> {
        Self::with_input(p, name, N_FEATURES, hidden, rng)
    }

    /// The same front end over `in_dim` features per step (e.g. one vehicle's two
    /// features, for a graph node); `forward` then takes `[T * N, in_dim]`.
    /// Parameters: `16 in_dim + 288 + 3 (16 H + H^2 + 2 H)`.
    pub fn with_input(p: &mut Params, name: &str, in_dim: usize, hidden: usize, rng: &mut StdRng) -> Result<Self, NnError> {
        let phi_x = Mlp2::new(p, &format!("{name}.phi_x"), in_dim, FEAT_DIM, FEAT_DIM, rng)?;
        let bound = gru_bound(hidden);
        let rnn_x = Linear {
            w: p.uniform(&format!("{name}.rnn.x.w"), &[FEAT_DIM, 3 * hidden], bound, rng)?,
            b: p.uniform(&format!("{name}.rnn.x.b"), &[3 * hidden], bound, rng)?,
        };
        let rnn_h = Linear {
            w: p.uniform(&format!("{name}.rnn.h.w"), &[hidden, 3 * hidden], bound, rng)?,
            b: p.uniform(&format!("{name}.rnn.h.b"), &[3 * hidden], bound, rng)?,
        };
        Ok(RecurrentEncoder { phi_x, rnn_x, rnn_h, hidden })
    }

    /// # Shapes
    /// `x: [T * N, in_dim]` time-major -> last hidden state `[N, H]`.
    ///
    /// The recurrence runs as one operation with a hand-written backward pass
    /// ([`gru_loop`]); [`Self::forward_reference`] is the same network in candle
    /// operations.
    pub fn forward(&self, x: &Tensor, n: usize) -> CResult<Tensor> {
        let gx = self.rnn_x.forward(&self.phi_x.forward(x)?)?; // [T*N, 3H], all steps at once
        gru_loop(&gx, &self.rnn_h.w, &self.rnn_h.b, WINDOW_STEPS, n)
    }

    /// [`Self::forward`] written step by step in candle operations (the reference the
    /// fused recurrence is tested against).
    pub fn forward_reference(&self, x: &Tensor, n: usize) -> CResult<Tensor> {
        let gx = self.rnn_x.forward(&self.phi_x.forward(x)?)?;
        let mut h = Tensor::zeros((n, self.hidden), candle_core::DType::F32, x.device())?;
        for t in 0..WINDOW_STEPS {
            let gh = self.rnn_h.forward(&h)?;
            h = gru_update(&gx.narrow(0, t * n, n)?, &gh, &h, self.hidden)?;
        }
        Ok(h)
    }

    pub fn detached(&self) -> Self {
        RecurrentEncoder { phi_x: self.phi_x.detached(), rnn_x: self.rnn_x.detached(), rnn_h: self.rnn_h.detached(), hidden: self.hidden }
    }
}

/// The hypothesis `phi`: `in -> 16 (ReLU) -> 2` logits (paper: `h` = identity, so
/// these are the class scores).
#[derive(Clone)]
pub struct Classifier {
    pub l1: Linear,
    pub l2: Linear,
}

impl Classifier {
    pub fn new(p: &mut Params, name: &str, in_dim: usize, n_classes: usize, rng: &mut StdRng) -> Result<Self, NnError> {
        Ok(Classifier { l1: p.linear(&format!("{name}.0"), in_dim, FEAT_DIM, rng)?, l2: p.linear(&format!("{name}.1"), FEAT_DIM, n_classes, rng)? })
    }
    /// # Shapes
    /// `[N, in]` -> `[N, classes]`.
    pub fn forward(&self, x: &Tensor) -> CResult<Tensor> {
        self.l2.forward(&self.l1.forward(x)?.relu()?)
    }
    pub fn detached(&self) -> Self {
        Classifier { l1: self.l1.detached(), l2: self.l2.detached() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::params::normal_noise;

    /// The encoder with the fused recurrence gives the step-by-step candle network's
    /// last hidden state and parameter gradients (to 1e-5).
    #[test]
    fn fused_forward_matches_the_reference() {
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(crate::util::derive_seed(2, "frontend"));
        let mut p = Params::new();
        let enc = RecurrentEncoder::new(&mut p, "enc", 32, &mut rng).unwrap();
        let n = 16;
        let x = normal_noise(WINDOW_STEPS * n, N_FEATURES, &mut rng).unwrap();
        let c = normal_noise(n, 32, &mut rng).unwrap();
        let (a, b) = (enc.forward(&x, n).unwrap(), enc.forward_reference(&x, n).unwrap());
        let worst = (&a - &b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap();
        assert!(worst < 1e-5, "values differ by {worst}");
        let ga = (a * &c).unwrap().sum_all().unwrap().backward().unwrap();
        let gb = (b * &c).unwrap().sum_all().unwrap().backward().unwrap();
        for (name, v) in p.vars() {
            let (u, w) = (ga.get(v.as_tensor()).expect("fused gradient"), gb.get(v.as_tensor()).expect("reference gradient"));
            let (u, w) = (u.flatten_all().unwrap().to_vec1::<f32>().unwrap(), w.flatten_all().unwrap().to_vec1::<f32>().unwrap());
            assert!(w.iter().any(|g| g.abs() > 1e-4), "{name}: gradient vanishes");
            for (g1, g2) in u.iter().zip(&w) {
                assert!((g1 - g2).abs() <= 1e-5 * g2.abs().max(1.0), "{name}: {g1} vs {g2}");
            }
        }
    }
}
