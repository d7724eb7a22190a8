//! CVAE intention classifier, after DESIRE's conditional VAE (Lee et al. 2017), which
//! follows Sohn et al. 2015's CVAE for structured output.
//!
//! Adaptation: DESIRE encodes the past (condition) and the future (output) with RNNs
//! and samples latent codes from which it decodes future trajectories. Here the
//! condition `c` is the recurrent front end's encoding of the whole interaction window
//! (both vehicles), and the output is the intention: a recognition network
//! `q(z | c, y)` sees the true class (the "future"), a conditional prior `p(z | c)`
//! sees only the window, and the classification head `phi([c, z])` is the decoder.
//! Loss (negative ELBO): `CE(phi([c, z]), y) + kl_weight KL(q || p)` with
//! `z = mu_q + sd_q eps`, `eps` from a generator seeded by the algorithm seed.
//! Prediction uses the prior mean `z = mu_p(c)`, so it is deterministic (Sohn's
//! "deterministic inference").
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (as CTSDG) | (0, 1] |
//! | `hidden` | 28 | GRU hidden size (5,842 parameters) | [1, 1024] |
//! | `z_dim` | 2 | latent size (as CTSDG's VRNN) | [1, 64] |
//! | `width` | 16 | hidden width of the recognition and prior networks | [1, 1024] |
//! | `kl_weight` | 1.0 | weight of the KL term (1: the ELBO) | [0, 100] |
use super::common::{common_methods, start, scalar, Head, Trainer};
use super::{check, rng_for, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::frontend::{Classifier, RecurrentEncoder};
use crate::nn::losses::{cross_entropy, kl_diag_gauss, softplus};
use crate::nn::vrnn::{normal_noise, MIN_STD};
use crate::nn::DEVICE;
use candle_core::Tensor;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

/// CVAE hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CvaeHparams {
    pub lr: f64,
    pub hidden: usize,
    pub z_dim: usize,
    pub width: usize,
    pub kl_weight: f64,
}

impl Default for CvaeHparams {
    fn default() -> Self {
        CvaeHparams { lr: 1e-3, hidden: 28, z_dim: 2, width: 16, kl_weight: 1.0 }
    }
}

impl Hparams for CvaeHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("cvae", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("cvae", "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)?;
        check("cvae", "z_dim", (1..=64).contains(&self.z_dim), "in [1, 64]", self.z_dim)?;
        check("cvae", "width", (1..=1024).contains(&self.width), "in [1, 1024]", self.width)?;
        check("cvae", "kl_weight", (0.0..=100.0).contains(&self.kl_weight), "in [0, 100]", self.kl_weight)
    }
}

pub struct Cvae {
    hp: CvaeHparams,
    classes: usize,
    net: Trainer,
    enc: RecurrentEncoder,
    recognition: Head,
    prior: Head,
    phi: Classifier,
    noise: StdRng,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, _n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let (hp, mut init, mut p): (CvaeHparams, _, _) = start("cvae", spec, hp, seed)?;
    let enc = RecurrentEncoder::with_input(&mut p, "enc", spec.features, hp.hidden, &mut init)?;
    let recognition = Head::new(&mut p, "recognition", hp.hidden + spec.classes, hp.width, 2 * hp.z_dim, &mut init)?;
    let prior = Head::new(&mut p, "prior", hp.hidden, hp.width, 2 * hp.z_dim, &mut init)?;
    let phi = Classifier::new(&mut p, "phi", hp.hidden + hp.z_dim, spec.classes, &mut init)?;
    Ok(Box::new(Cvae { net: Trainer::new(p, hp.lr), classes: spec.classes, hp, enc, recognition, prior, phi, noise: rng_for(seed, "noise") }))
}

/// Mean and standard deviation from a head's `[N, 2 Z]` output (std via softplus).
fn gaussian(out: &Tensor, z: usize) -> candle_core::Result<(Tensor, Tensor)> {
    Ok((out.narrow(1, 0, z)?, softplus(&out.narrow(1, z, z)?)?.affine(1.0, MIN_STD)?))
}

impl Algorithm for Cvae {
    common_methods!("cvae", net);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let (n, zd) = (batch.len(), self.hp.z_dim);
        let c = self.enc.forward(&batch.x()?, n)?;
        let mut onehot = vec![0f32; n * self.classes];
        for (i, &y) in batch.labels().iter().enumerate() {
            onehot[i * self.classes + y as usize] = 1.0;
        }
        let onehot = Tensor::from_vec(onehot, (n, self.classes), &DEVICE)?;
        let (mu_q, sd_q) = gaussian(&self.recognition.forward(&Tensor::cat(&[&c, &onehot], 1)?)?, zd)?;
        let (mu_p, sd_p) = gaussian(&self.prior.forward(&c)?, zd)?;
        let z = (&mu_q + (&sd_q * normal_noise(n, zd, &mut self.noise)?)?)?;
        let ce = cross_entropy(&self.phi.forward(&Tensor::cat(&[&c, &z], 1)?)?, &batch.y()?)?;
        let kl = kl_diag_gauss(&mu_q, &sd_q, &mu_p, &sd_p)?.sum_all()?.affine(1.0 / n as f64, 0.0)?;
        let (ly, klv) = (scalar(&ce)?, scalar(&kl)?);
        let l = self.net.step(&(ce + kl.affine(self.hp.kl_weight, 0.0)?)?)?;
        Ok(vec![("loss", l), ("ly", ly), ("kl", klv)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        let c = self.enc.detached().forward(x, n)?;
        let mu_p = self.prior.detached().forward(&c)?.narrow(1, 0, self.hp.z_dim)?;
        Ok(candle_nn::ops::softmax_last_dim(&self.phi.detached().forward(&Tensor::cat(&[&c, &mu_p], 1)?)?)?)
    }
}
