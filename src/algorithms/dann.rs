//! DANN, domain-adversarial training (Ganin & Lempitsky 2015; Ganin et al. 2016), used
//! for domain generalisation as in DomainBed: the recurrent front end and `phi`, plus
//! a domain discriminator (`H -> disc_width ReLU -> n_domains`) that tells the source
//! domains apart from the representation through a gradient-reversal layer
//! (`common::grad_reverse`). One backward pass of `CE + L_d` trains the discriminator
//! to minimise `L_d` and the encoder to maximise it with weight `lambda_p`, which
//! follows Ganin's schedule `lambda (2 / (1 + e^{-10 p}) - 1)` over the first
//! `lambda_warmup_steps` updates. (DomainBed instead alternates discriminator and
//! generator steps; the reversal layer is the original method and needs no second
//! optimiser.)
//!
//! This file also runs C-DANN (`cdann.rs` holds its hyperparameters): the same
//! network with one discriminator per class.
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate of all weights (as CTSDG; DomainBed lr_d = lr_g) | (0, 1] |
//! | `hidden` | 28 | GRU hidden size (5,708 parameters with 2 domains) | [1, 1024] |
//! | `lambda` | 1.0 | final weight of the reversed gradient (DomainBed, Ganin) | [0, 100] |
//! | `lambda_warmup_steps` | 1000 | updates over which `lambda_p` rises from 0 (Ganin's schedule; 0: constant) | [0, 1e9] |
//! | `disc_width` | 32 | discriminator hidden width (DomainBed: 256, too large here) | [1, 1024] |
use super::common::{common_methods, ganin_lambda, require_known_width, require_domains, scalar, DomainAdversary, FrontEnd, Trainer};
use super::{check, rng_for, typed_hparams, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::losses::cross_entropy;
use crate::nn::params::Params;
use candle_core::Tensor;
use serde::{Deserialize, Serialize};

/// DANN hyperparameters (see the module table); C-DANN uses the same fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DannHparams {
    pub lr: f64,
    pub hidden: usize,
    pub lambda: f64,
    pub lambda_warmup_steps: usize,
    pub disc_width: usize,
}

impl Default for DannHparams {
    fn default() -> Self {
        DannHparams { lr: 1e-3, hidden: 28, lambda: 1.0, lambda_warmup_steps: 1000, disc_width: 32 }
    }
}

impl DannHparams {
    /// Range checks, errors under the name `algorithm`.
    pub fn validate_as(&self, a: &'static str) -> Result<(), AlgorithmError> {
        check(a, "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check(a, "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)?;
        check(a, "lambda", (0.0..=100.0).contains(&self.lambda), "in [0, 100]", self.lambda)?;
        check(a, "lambda_warmup_steps", self.lambda_warmup_steps <= 1_000_000_000, "in [0, 1e9]", self.lambda_warmup_steps)?;
        check(a, "disc_width", (1..=1024).contains(&self.disc_width), "in [1, 1024]", self.disc_width)
    }
}

impl Hparams for DannHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        self.validate_as("dann")
    }
}

/// DANN (one discriminator) or C-DANN (one per class).
pub struct Dann {
    name: &'static str,
    hp: DannHparams,
    net: Trainer,
    fe: FrontEnd,
    adversary: DomainAdversary,
    updates: usize,
}

/// Registry constructor of DANN.
pub fn build(spec: &InputSpec, n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    Ok(Box::new(Dann::new("dann", spec, n_domains, typed_hparams("dann", hp)?, false, seed)?))
}

impl Dann {
    /// `class_conditional`: one discriminator per class (C-DANN).
    pub fn new(name: &'static str, spec: &InputSpec, n_domains: usize, hp: DannHparams, class_conditional: bool, seed: u64) -> Result<Dann, AlgorithmError> {
        require_known_width(name, spec)?;
        require_domains(name, n_domains)?;
        let mut init = rng_for(seed, "init");
        let mut params = Params::new();
        let fe = FrontEnd::new(&mut params, spec.features, hp.hidden, spec.classes, &mut init)?;
        let heads = if class_conditional { spec.classes } else { 1 };
        let adversary = DomainAdversary::new(&mut params, hp.hidden, hp.disc_width, n_domains, heads, &mut init)?;
        Ok(Dann { name, net: Trainer::new(params, hp.lr), hp, fe, adversary, updates: 0 })
    }
}

impl Algorithm for Dann {
    common_methods!(field name, net);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let lambda = ganin_lambda(self.hp.lambda, self.updates, self.hp.lambda_warmup_steps);
        self.updates += 1;
        let rep = self.fe.rep(&batch.x()?, batch.len())?;
        let ce = cross_entropy(&self.fe.phi.forward(&rep)?, &batch.y()?)?;
        let ld = self.adversary.loss(&rep, &batch.domains(), &batch.labels(), lambda)?;
        let (ly, ldv) = (scalar(&ce)?, scalar(&ld)?);
        let l = self.net.step(&(ce + ld)?)?;
        Ok(vec![("loss", l), ("ly", ly), ("ld", ldv)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        Ok(self.fe.proba(x, n)?)
    }
}
