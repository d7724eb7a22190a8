//! ERM (Vapnik): the reference every DG method is measured against. The same kind of
//! recurrent front end the paper puts in front of every baseline (`phi_x` 4 -> 16 -> 16
//! ReLU, then a GRU whose last hidden state is the representation) and the same
//! classifier `phi` (-> 16 ReLU -> 2), trained with cross-entropy only. The GRU is
//! 32 wide so the parameter count (5,714) is within 2% of CTSDG's (5,794).
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (as CTSDG) | (0, 1] |
//! | `hidden` | 32 | GRU hidden size | [1, 1024] |
use super::{check, rng_for, typed_hparams, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::frontend::{Classifier, RecurrentEncoder};
use crate::nn::losses::cross_entropy;
use crate::nn::optim::{Adam, AdamConfig};
use crate::nn::params::Params;
use candle_core::Tensor;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// ERM hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ErmHparams {
    pub lr: f64,
    pub hidden: usize,
}

impl Default for ErmHparams {
    fn default() -> Self {
        ErmHparams { lr: 1e-3, hidden: 32 }
    }
}

impl Hparams for ErmHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("erm", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("erm", "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)
    }
}

pub struct Erm {
    hp: ErmHparams,
    params: Params,
    enc: RecurrentEncoder,
    phi: Classifier,
    adam: Adam,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, _n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    Ok(Box::new(Erm::new(spec, typed_hparams("erm", hp)?, seed)?))
}

impl Erm {
    pub fn new(spec: &InputSpec, hp: ErmHparams, seed: u64) -> Result<Erm, AlgorithmError> {
        super::common::require_known_width("erm", spec)?;
        let mut init = rng_for(seed, "init");
        let mut params = Params::new();
        let enc = RecurrentEncoder::with_input(&mut params, "enc", spec.features, hp.hidden, &mut init)?;
        let phi = Classifier::new(&mut params, "phi", hp.hidden, spec.classes, &mut init)?;
        let adam = Adam::new(&params, AdamConfig::with_lr(hp.lr));
        Ok(Erm { hp, params, enc, phi, adam })
    }

    /// The trainable parameters (for gradient checks and inspection).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Cross-entropy of a batch, as a graph.
    pub fn loss(&self, batch: &Batch) -> Result<Tensor, AlgorithmError> {
        let logits = self.phi.forward(&self.enc.forward(&batch.x()?, batch.len())?)?;
        Ok(cross_entropy(&logits, &batch.y()?)?)
    }
}

impl Algorithm for Erm {
    fn name(&self) -> &'static str {
        "erm"
    }
    fn n_params(&self) -> usize {
        self.params.count()
    }
    fn hparams(&self) -> serde_json::Value {
        serde_json::to_value(&self.hp).expect("hyperparameters serialise")
    }
    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let loss = self.loss(batch)?;
        let grads = loss.backward()?;
        self.adam.step(&grads)?;
        let l = loss.to_scalar::<f32>()? as f64;
        Ok(vec![("loss", l), ("ly", l)])
    }
    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        let f = self.phi.detached().forward(&self.enc.detached().forward(x, n)?)?;
        Ok(candle_nn::ops::softmax_last_dim(&f)?)
    }
    fn latent(&self, x: &Tensor, n: usize) -> Result<Option<Tensor>, AlgorithmError> {
        Ok(Some(self.enc.detached().forward(x, n)?))
    }
    fn state(&self) -> Result<Vec<(String, Tensor)>, AlgorithmError> {
        Ok(self.params.snapshot()?)
    }
    fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<(), String> {
        self.params.restore(state)
    }
}
