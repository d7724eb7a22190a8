//! The variational recurrent neural network (Chung et al. 2015) that CTSDG uses as its
//! representation function `q` (paper Section 2.3 and the supplement's implementation
//! details), sized as in the paper:
//!
//! | module | maps | layers |
//! | --- | --- | --- |
//! | `phi_x` | x_t (4, or the width of the inputs: `nn::features`) -> 16 | 4 -> 16 -> 16, ReLU |
//! | encoder | [phi_x(x_t), h_{t-1}] (32) -> mean, std of z_t (2 + 2) | 32 -> 16 -> 16 ReLU, then linear heads (std via softplus) |
//! | prior | h_{t-1} (16) -> mean, std of z_t | 16 -> 16 -> 16 ReLU, heads |
//! | `phi_z` | z_t (2) -> 16 | 2 -> 16 -> 16, ReLU |
//! | decoder | [phi_z(z_t), h_{t-1}] (32) -> mean, std of x_t (4 + 4, or 2 x the width) | 32 -> 16 -> 16 ReLU, heads |
//! | recurrence | GRU on [phi_x(x_t), phi_z(z_t)] (32) -> h_t (16) | PyTorch GRU equations |
//!
//! 5,488 parameters (5,794 with the classifier `phi`) over the raw inputs; each further
//! input per step adds 16 + 2 x 17 = 50. The representation `q(x)` fed
//! to `phi` is the **last hidden state** `h_T` (16), which summarises every `x_t` and
//! `z_t` of the window. In training `z_t = mu + std * eps` with `eps` drawn by the
//! caller from a seeded generator; for prediction `z_t` = the encoder mean, so a
//! model's outputs are deterministic.
//!
//! Speed: a layer that only depends on inputs known before the recurrence (`phi_x`,
//! the `phi_x` parts of the encoder and the GRU input) runs once on all steps; the
//! prior and the decoder only depend on `h_{t-1}` and `z_t`, so they run once on all
//! steps after the loop. Inside the loop one matmul on `h_{t-1}` serves both the
//! encoder and the GRU.
use super::frontend::FEAT_DIM;
use super::recurrence::{gru_bound, gru_update};
use super::losses::{gauss_nll, kl_diag_gauss, softplus};
use super::params::{Linear, Mlp2, Params};
use super::NnError;
use crate::sample::{N_FEATURES, WINDOW_STEPS};
use candle_core::{DType, Tensor};
use rand::rngs::StdRng;

type CResult<T> = candle_core::Result<T>;

/// Dimension of the latent `z_t` (paper: 2).
pub const Z_DIM: usize = 2;
/// Hidden size of the recurrence (paper: 16).
pub const H_DIM: usize = 16;
/// Floor added to every softplus standard deviation, for numerical safety.
pub const MIN_STD: f64 = 1e-4;

/// VRNN parameters (see the module table).
#[derive(Clone)]
pub struct Vrnn {
    pub phi_x: Mlp2,
    /// Encoder first layer, `phi_x` part (`[16, 16]` + bias).
    pub enc_x: Linear,
    /// Encoder first layer, `h_{t-1}` part (`[16, 16]`, no bias).
    pub enc_h: Tensor,
    pub enc1: Linear,
    /// `[16, 2 Z]`: mean | raw std.
    pub enc_head: Linear,
    pub prior: Mlp2,
    pub prior_head: Linear,
    pub phi_z: Mlp2,
    pub dec: Mlp2,
    /// `[16, 2 * 4]`: mean | raw std of x_t.
    pub dec_head: Linear,
    /// GRU input projection, `phi_x` part (`[16, 48]` + input bias).
    pub rnn_x: Linear,
    /// GRU input projection, `phi_z` part (`[16, 48]`).
    pub rnn_z: Tensor,
    /// GRU hidden projection (`[16, 48]` + hidden bias).
    pub rnn_h: Linear,
}

/// What one pass over a batch produced.
pub struct VrnnPass {
    /// `q(x) = h_T: [N, 16]`.
    pub rep: Tensor,
    /// Sum over steps and latent dims of KL(q(z_t|.) || p(z_t|.)), mean over the `N`
    /// sequences (scalar); only when requested.
    pub kl: Option<Tensor>,
    /// Sum over steps and features of -ln p(x_t | z_t, h_{t-1}), mean over sequences.
    pub nll: Option<Tensor>,
}

impl Vrnn {
    /// The network over the raw inputs (4 per step).
    pub fn new(p: &mut Params, rng: &mut StdRng) -> Result<Vrnn, NnError> {
        Self::with_input(p, N_FEATURES, rng)
    }

    /// The network over `in_dim` inputs per step (`nn::features`): `phi_x` reads
    /// `in_dim` values and the decoder predicts the mean and std of each.
    pub fn with_input(p: &mut Params, in_dim: usize, rng: &mut StdRng) -> Result<Vrnn, NnError> {
        let phi_x = Mlp2::new(p, "vrnn.phi_x", in_dim, FEAT_DIM, FEAT_DIM, rng)?;
        // The encoder's first layer is Linear(32, 16) split by input: PyTorch bound 1/sqrt(32).
        let b_enc = 1.0 / ((FEAT_DIM + H_DIM) as f64).sqrt();
        let enc_x = Linear { w: p.uniform("vrnn.enc.0.x.w", &[FEAT_DIM, FEAT_DIM], b_enc, rng)?, b: p.uniform("vrnn.enc.0.b", &[FEAT_DIM], b_enc, rng)? };
        let enc_h = p.uniform("vrnn.enc.0.h.w", &[H_DIM, FEAT_DIM], b_enc, rng)?;
        let enc1 = p.linear("vrnn.enc.1", FEAT_DIM, FEAT_DIM, rng)?;
        let enc_head = p.linear("vrnn.enc.head", FEAT_DIM, 2 * Z_DIM, rng)?;
        let prior = Mlp2::new(p, "vrnn.prior", H_DIM, FEAT_DIM, FEAT_DIM, rng)?;
        let prior_head = p.linear("vrnn.prior.head", FEAT_DIM, 2 * Z_DIM, rng)?;
        let phi_z = Mlp2::new(p, "vrnn.phi_z", Z_DIM, FEAT_DIM, FEAT_DIM, rng)?;
        let dec = Mlp2::new(p, "vrnn.dec", FEAT_DIM + H_DIM, FEAT_DIM, FEAT_DIM, rng)?;
        let dec_head = p.linear("vrnn.dec.head", FEAT_DIM, 2 * in_dim, rng)?;
        let gb = gru_bound(H_DIM);
        let rnn_x = Linear { w: p.uniform("vrnn.rnn.x.w", &[FEAT_DIM, 3 * H_DIM], gb, rng)?, b: p.uniform("vrnn.rnn.x.b", &[3 * H_DIM], gb, rng)? };
        let rnn_z = p.uniform("vrnn.rnn.z.w", &[FEAT_DIM, 3 * H_DIM], gb, rng)?;
        let rnn_h = Linear { w: p.uniform("vrnn.rnn.h.w", &[H_DIM, 3 * H_DIM], gb, rng)?, b: p.uniform("vrnn.rnn.h.b", &[3 * H_DIM], gb, rng)? };
        Ok(Vrnn { phi_x, enc_x, enc_h, enc1, enc_head, prior, prior_head, phi_z, dec, dec_head, rnn_x, rnn_z, rnn_h })
    }

    /// Runs the VRNN over a batch.
    ///
    /// # Shapes
    /// `x: [T * N, in_dim]` time-major (normalised); `eps: [T * N, 2]` standard-normal noise
    /// for the reparameterisation (`None`: use the encoder mean); `with_lv`: also
    /// compute the KL and NLL terms of `L_v`.
    pub fn forward(&self, x: &Tensor, n: usize, eps: Option<&Tensor>, with_lv: bool) -> CResult<VrnnPass> {
        let dev = x.device();
        let px = self.phi_x.forward(x)?; // [T*N, 16]
        let ex = self.enc_x.forward(&px)?; // [T*N, 16]
        let gx = self.rnn_x.forward(&px)?; // [T*N, 48]
        // One matmul on h_{t-1} for the encoder (16 columns) and the GRU (48 columns).
        let w_h = Tensor::cat(&[&self.enc_h, &self.rnn_h.w], 1)?; // [16, 64]
        let b_h = Tensor::cat(&[&Tensor::zeros(FEAT_DIM, DType::F32, dev)?, &self.rnn_h.b], 0)?; // [64]
        let mut h = Tensor::zeros((n, H_DIM), DType::F32, dev)?;
        let keep = with_lv;
        let (mut hs, mut mus, mut sds, mut pzs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for t in 0..WINDOW_STEPS {
            let hh = h.matmul(&w_h)?.broadcast_add(&b_h)?; // [N, 64]
            let e1 = (hh.narrow(1, 0, FEAT_DIM)? + ex.narrow(0, t * n, n)?)?.relu()?;
            let e2 = self.enc1.forward(&e1)?.relu()?;
            let eh = self.enc_head.forward(&e2)?; // [N, 2Z]
            let mu = eh.narrow(1, 0, Z_DIM)?;
            let z = match eps {
                Some(eps) => {
                    let sd = softplus(&eh.narrow(1, Z_DIM, Z_DIM)?)?.affine(1.0, MIN_STD)?;
                    let z = (&mu + (&sd * eps.narrow(0, t * n, n)?)?)?;
                    if keep {
                        sds.push(sd);
                    }
                    z
                }
                None => {
                    if keep {
                        sds.push(softplus(&eh.narrow(1, Z_DIM, Z_DIM)?)?.affine(1.0, MIN_STD)?);
                    }
                    mu.clone()
                }
            };
            let pz = self.phi_z.forward(&z)?; // [N, 16]
            let gi = (pz.matmul(&self.rnn_z)? + gx.narrow(0, t * n, n)?)?;
            let h_new = gru_update(&gi, &hh.narrow(1, FEAT_DIM, 3 * H_DIM)?, &h, H_DIM)?;
            if keep {
                hs.push(h);
                mus.push(mu);
                pzs.push(pz);
            }
            h = h_new;
        }
        if !with_lv {
            return Ok(VrnnPass { rep: h, kl: None, nll: None });
        }
        let h_prev = Tensor::cat(&hs, 0)?; // [T*N, 16]
        let mu_q = Tensor::cat(&mus, 0)?; // [T*N, 2]
        let sd_q = Tensor::cat(&sds, 0)?;
        let pz = Tensor::cat(&pzs, 0)?; // [T*N, 16]
        let ph = self.prior_head.forward(&self.prior.forward(&h_prev)?)?; // [T*N, 2Z]
        let mu_p = ph.narrow(1, 0, Z_DIM)?;
        let sd_p = softplus(&ph.narrow(1, Z_DIM, Z_DIM)?)?.affine(1.0, MIN_STD)?;
        let dh = self.dec_head.forward(&self.dec.forward(&Tensor::cat(&[&pz, &h_prev], 1)?)?)?; // [T*N, 8]
        let in_dim = x.dims2()?.1;
        let mu_x = dh.narrow(1, 0, in_dim)?;
        let sd_x = softplus(&dh.narrow(1, in_dim, in_dim)?)?.affine(1.0, MIN_STD)?;
        let inv_n = 1.0 / n as f64;
        let kl = kl_diag_gauss(&mu_q, &sd_q, &mu_p, &sd_p)?.sum_all()?.affine(inv_n, 0.0)?;
        let nll = gauss_nll(x, &mu_x, &sd_x)?.sum_all()?.affine(inv_n, 0.0)?;
        Ok(VrnnPass { rep: h, kl: Some(kl), nll: Some(nll) })
    }

    /// The same network detached from the autograd graph (for prediction).
    pub fn detached(&self) -> Vrnn {
        Vrnn {
            phi_x: self.phi_x.detached(),
            enc_x: self.enc_x.detached(),
            enc_h: self.enc_h.detach(),
            enc1: self.enc1.detached(),
            enc_head: self.enc_head.detached(),
            prior: self.prior.detached(),
            prior_head: self.prior_head.detached(),
            phi_z: self.phi_z.detached(),
            dec: self.dec.detached(),
            dec_head: self.dec_head.detached(),
            rnn_x: self.rnn_x.detached(),
            rnn_z: self.rnn_z.detach(),
            rnn_h: self.rnn_h.detached(),
        }
    }
}

pub use super::params::{normal_noise, normal_noise_vec};
