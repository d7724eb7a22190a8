//! VRADA, variational recurrent adversarial deep domain adaptation (Purushotham et al.
//! 2017), used for domain generalisation: without target data, its domain adversary
//! tells the *source* domains apart. The representation is the colleague's VRNN of
//! `nn::vrnn` (the one CTSDG uses, so its recurrence is its own front end), read
//! as the last hidden state `h_T`; the classifier `phi` and a domain discriminator
//! (`16 -> disc_width ReLU -> n_domains`) sit on it, the discriminator behind the
//! gradient-reversal layer of `common` (Ganin's schedule, as DANN). Loss:
//! `CE + alpha (KL + NLL) + L_d`, the VRNN's negative lower bound as in VRADA, with
//! the reparameterisation noise drawn from a generator seeded by the algorithm seed;
//! prediction uses the encoder means, so it is deterministic.
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (as CTSDG) | (0, 1] |
//! | `alpha` | 1e-4 | weight of the VRNN bound (VRADA tunes it; CTSDG's `gamma` for the same VRNN) | [0, 1e3] |
//! | `lambda` | 1.0 | final weight of the reversed gradient (Ganin) | [0, 100] |
//! | `lambda_warmup_steps` | 1000 | updates over which the weight rises from 0 (0: constant) | [0, 1e9] |
//! | `disc_width` | 16 | discriminator hidden width (6,100 parameters with 2 domains) | [1, 1024] |
use super::common::{common_methods, start, ganin_lambda, require_domains, scalar, DomainAdversary, Trainer};
use super::{check, rng_for, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::frontend::Classifier;
use crate::nn::losses::cross_entropy;
use crate::nn::vrnn::{normal_noise, Vrnn, H_DIM, Z_DIM};
use candle_core::Tensor;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

/// VRADA hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VradaHparams {
    pub lr: f64,
    pub alpha: f64,
    pub lambda: f64,
    pub lambda_warmup_steps: usize,
    pub disc_width: usize,
}

impl Default for VradaHparams {
    fn default() -> Self {
        VradaHparams { lr: 1e-3, alpha: 1e-4, lambda: 1.0, lambda_warmup_steps: 1000, disc_width: 16 }
    }
}

impl Hparams for VradaHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("vrada", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("vrada", "alpha", (0.0..=1e3).contains(&self.alpha), "in [0, 1e3]", self.alpha)?;
        check("vrada", "lambda", (0.0..=100.0).contains(&self.lambda), "in [0, 100]", self.lambda)?;
        check("vrada", "lambda_warmup_steps", self.lambda_warmup_steps <= 1_000_000_000, "in [0, 1e9]", self.lambda_warmup_steps)?;
        check("vrada", "disc_width", (1..=1024).contains(&self.disc_width), "in [1, 1024]", self.disc_width)
    }
}

pub struct Vrada {
    hp: VradaHparams,
    net: Trainer,
    vrnn: Vrnn,
    phi: Classifier,
    adversary: DomainAdversary,
    noise: StdRng,
    updates: usize,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    require_domains("vrada", n_domains)?;
    let (hp, mut init, mut params): (VradaHparams, _, _) = start("vrada", spec, hp, seed)?;
    let vrnn = Vrnn::with_input(&mut params, spec.features, &mut init)?;
    let phi = Classifier::new(&mut params, "phi", H_DIM, spec.classes, &mut init)?;
    let adversary = DomainAdversary::new(&mut params, H_DIM, hp.disc_width, n_domains, 1, &mut init)?;
    Ok(Box::new(Vrada { net: Trainer::new(params, hp.lr), hp, vrnn, phi, adversary, noise: rng_for(seed, "noise"), updates: 0 }))
}

impl Algorithm for Vrada {
    common_methods!("vrada", net);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let lambda = ganin_lambda(self.hp.lambda, self.updates, self.hp.lambda_warmup_steps);
        self.updates += 1;
        let x = batch.x()?;
        let eps = normal_noise(x.dims()[0], Z_DIM, &mut self.noise)?;
        let pass = self.vrnn.forward(&x, batch.len(), Some(&eps), true)?;
        let ce = cross_entropy(&self.phi.forward(&pass.rep)?, &batch.y()?)?;
        let lv = match (&pass.kl, &pass.nll) {
            (Some(kl), Some(nll)) => (kl + nll)?,
            _ => unreachable!("the VRNN returns its bound when asked"),
        };
        let ld = self.adversary.loss(&pass.rep, &batch.domains(), &batch.labels(), lambda)?;
        let (ly, lvv, ldv) = (scalar(&ce)?, scalar(&lv)?, scalar(&ld)?);
        let l = self.net.step(&((ce + lv.affine(self.hp.alpha, 0.0)?)? + ld)?)?;
        Ok(vec![("loss", l), ("ly", ly), ("lv", lvv), ("ld", ldv)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        let f = self.phi.detached().forward(&self.vrnn.detached().forward(x, n, None, false)?.rep)?;
        Ok(candle_nn::ops::softmax_last_dim(&f)?)
    }
}
