//! GAN intention classifier, after Social GAN (Gupta et al. 2018): a generator and a
//! discriminator trained adversarially over the two vehicles' trajectories, with a
//! classification head on the generator's encoding.
//!
//! Adaptation: Social GAN's generator encodes the observed trajectories, adds noise
//! and decodes future ones; its discriminator scores real against generated
//! trajectories. Here the generator's encoder is the recurrent front end over the
//! interaction window; from its encoding `h` and noise `z ~ N(0, I)` a decoder
//! (`H + noise_dim -> gen_width ReLU -> T x 4`) generates both vehicles' trajectories
//! over the window; the discriminator (`T x 4 -> disc_width ReLU -> 1`, an MLP over
//! the whole window rather than Social GAN's LSTM, for the parameter budget) scores
//! windows as real or generated; and `phi(h)` classifies the intention. Each update,
//! on the same batch: `d_steps` discriminator steps on
//! `BCE(D(real), 1) + BCE(D(fake), 0)` (fake detached), with its own Adam, then one
//! generator step on `CE + adv_weight BCE(D(fake), 1) + l2_weight MSE(fake, real)`
//! (Social GAN's adversarial and L2 terms, k = 1) with the generator's Adam; each
//! optimiser only moves its own weights. Noise comes from a generator seeded by the
//! algorithm seed; prediction uses only the encoder and `phi`.
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 5e-4 | generator Adam learning rate (Social GAN) | (0, 1] |
//! | `lr_d` | 5e-4 | discriminator Adam learning rate (Social GAN) | (0, 1] |
//! | `hidden` | 24 | GRU hidden size (5,691 parameters in all) | [1, 1024] |
//! | `noise_dim` | 8 | generator noise size (Social GAN) | [1, 256] |
//! | `gen_width` | 16 | decoder hidden width | [1, 1024] |
//! | `disc_width` | 16 | discriminator hidden width | [1, 1024] |
//! | `d_steps` | 2 | discriminator steps per generator step (Social GAN) | [1, 100] |
//! | `adv_weight` | 1.0 | weight of the generator's adversarial loss | [0, 100] |
//! | `l2_weight` | 1.0 | weight of the generator's L2 loss (Social GAN) | [0, 100] |
use super::common::{common_methods, start, per_window, scalar, FrontEnd, Head, Trainer};
use super::{check, rng_for, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::losses::{cross_entropy, softplus};
use crate::nn::params::Params;
use crate::nn::vrnn::normal_noise;
use candle_core::Tensor;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

/// GAN hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GanHparams {
    pub lr: f64,
    pub lr_d: f64,
    pub hidden: usize,
    pub noise_dim: usize,
    pub gen_width: usize,
    pub disc_width: usize,
    pub d_steps: usize,
    pub adv_weight: f64,
    pub l2_weight: f64,
}

impl Default for GanHparams {
    fn default() -> Self {
        GanHparams { lr: 5e-4, lr_d: 5e-4, hidden: 24, noise_dim: 8, gen_width: 16, disc_width: 16, d_steps: 2, adv_weight: 1.0, l2_weight: 1.0 }
    }
}

impl Hparams for GanHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("gan", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("gan", "lr_d", self.lr_d > 0.0 && self.lr_d <= 1.0, "in (0, 1]", self.lr_d)?;
        check("gan", "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)?;
        check("gan", "noise_dim", (1..=256).contains(&self.noise_dim), "in [1, 256]", self.noise_dim)?;
        check("gan", "gen_width", (1..=1024).contains(&self.gen_width), "in [1, 1024]", self.gen_width)?;
        check("gan", "disc_width", (1..=1024).contains(&self.disc_width), "in [1, 1024]", self.disc_width)?;
        check("gan", "d_steps", (1..=100).contains(&self.d_steps), "in [1, 100]", self.d_steps)?;
        check("gan", "adv_weight", (0.0..=100.0).contains(&self.adv_weight), "in [0, 100]", self.adv_weight)?;
        check("gan", "l2_weight", (0.0..=100.0).contains(&self.l2_weight), "in [0, 100]", self.l2_weight)
    }
}

pub struct Gan {
    hp: GanHparams,
    /// Encoder, `phi` and decoder, with the generator's Adam.
    gen: Trainer,
    /// The discriminator, with its own Adam.
    disc_opt: Trainer,
    fe: FrontEnd,
    decoder: Head,
    disc: Head,
    noise: StdRng,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, _n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let (hp, mut init, mut g): (GanHparams, _, _) = start("gan", spec, hp, seed)?;
    let window = spec.steps * spec.features;
    let mut d = Params::new();
    let fe = FrontEnd::new(&mut g, spec.features, hp.hidden, spec.classes, &mut init)?;
    let decoder = Head::new(&mut g, "gen", hp.hidden + hp.noise_dim, hp.gen_width, window, &mut init)?;
    let disc = Head::new(&mut d, "disc", window, hp.disc_width, 1, &mut init)?;
    Ok(Box::new(Gan { gen: Trainer::new(g, hp.lr), disc_opt: Trainer::new(d, hp.lr_d), hp, fe, decoder, disc, noise: rng_for(seed, "noise") }))
}

impl Gan {
    /// Generated windows `[N, T x 4]` from encodings `h: [N, H]` and fresh noise.
    fn generate(&mut self, h: &Tensor) -> candle_core::Result<Tensor> {
        let z = normal_noise(h.dims()[0], self.hp.noise_dim, &mut self.noise)?;
        self.decoder.forward(&Tensor::cat(&[h, &z], 1)?)
    }
}

impl Algorithm for Gan {
    common_methods!("gan", gen, disc_opt);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let (x, n) = (batch.x()?, batch.len());
        let real = per_window(&x, n)?;
        // Discriminator: real -> 1, generated -> 0 (BCE with logits = softplus(-/+ s)).
        let h_fixed = self.fe.rep(&x, n)?.detach();
        let mut ld = 0.0;
        for _ in 0..self.hp.d_steps {
            let fake = self.generate(&h_fixed)?.detach();
            let loss = (softplus(&self.disc.forward(&real)?.neg()?)?.mean_all()? + softplus(&self.disc.forward(&fake)?)?.mean_all()?)?;
            ld = self.disc_opt.step(&loss)?;
        }
        // Generator and classifier.
        let h = self.fe.rep(&x, n)?;
        let ce = cross_entropy(&self.fe.phi.forward(&h)?, &batch.y()?)?;
        let fake = self.generate(&h)?;
        let adv = softplus(&self.disc.forward(&fake)?.neg()?)?.mean_all()?;
        let l2 = (&fake - &real)?.sqr()?.mean_all()?;
        let (ly, lg, l2v) = (scalar(&ce)?, scalar(&adv)?, scalar(&l2)?);
        let l = self.gen.step(&((ce + adv.affine(self.hp.adv_weight, 0.0)?)? + l2.affine(self.hp.l2_weight, 0.0)?)?)?;
        Ok(vec![("loss", l), ("ly", ly), ("g_adv", lg), ("l2", l2v), ("d", ld)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        Ok(self.fe.proba(x, n)?)
    }
}
