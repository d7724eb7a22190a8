//! CTSDG, the paper's causal time-series domain-generalisation predictor, and its four
//! ablations (supplement, "Ablation Study").
//!
//! Network: the VRNN of `model::vrnn` as the representation `q(x)` (its last hidden
//! state), the hypothesis `phi` (16 -> 16 ReLU -> 2) and `h` = identity, so
//! `phi(q(x))` are the class logits. Training follows Algorithm 1:
//!
//! - **phase 1** (`epoch < phase1_epochs`): minimise `l_con + gamma L_v`, where `l_con`
//!   (eq. 3) pulls each window towards its match `Omega(x)` (same class, another
//!   domain) against the other-class windows of the batch; before every epoch of
//!   phase 1 after the first (and once more entering phase 2) `Omega` is refreshed to
//!   the nearest neighbour of `phi(q(x))` under `L_beta` among same-class windows of
//!   other domains (it starts as a random such match);
//! - **phase 2**: minimise `L_y + gamma L_v + lambda L_r` (eq. 5) with the learned
//!   `Omega`, `L_r` (eq. 2) being the `L_beta` distance of matched representations.
//!
//! Each batch is run through the VRNN together with its matched partners (`2 B`
//! sequences in one pass); `L_v` (eq. 4, KL + Gaussian NLL summed over the steps) is
//! averaged over those `2 B` sequences. Model selection and early stopping use only
//! phase-2 epochs, since the classifier is not trained before.
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (paper) | (0, 1] |
//! | `tau` | 0.05 | contrastive temperature (paper) | (0, inf) |
//! | `gamma` | 1e-4 | weight of `L_v` (paper) | [0, inf) |
//! | `lambda` | 1 | weight of `L_r` (paper) | [0, inf) |
//! | `phase1_epochs` | 25 | epochs of phase 1 (the paper's "threshold", value not given) | [0, 100000] |
//! | `match_refresh_epochs` | 1 | refresh `Omega` every this many phase-1 epochs | [1, 100000] |
//! | `use_lv` | true | `false`: ablation "w/o L_v" | bool |
//! | `contrastive` | true | `false`: ablation "w/o l_con" (no `l_con`, `Omega` stays random) | bool |
//! | `metric` | `cosine` | `L_beta` and the contrastive similarity: `cosine`, `l1`, `l2` | enum |
use super::{check, rng_for, typed_hparams, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::model::data::{windows_tensor, Split};
use crate::model::frontend::Classifier;
use crate::model::losses::{contrastive, cross_entropy, match_distance, Metric};
use crate::model::matching::Matches;
use crate::model::optim::{Adam, AdamConfig};
use crate::model::params::Params;
use crate::model::vrnn::{normal_noise, Vrnn, H_DIM, Z_DIM};
use candle_core::Tensor;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// CTSDG hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CtsdgHparams {
    pub lr: f64,
    pub tau: f64,
    pub gamma: f64,
    pub lambda: f64,
    pub phase1_epochs: usize,
    pub match_refresh_epochs: usize,
    pub use_lv: bool,
    pub contrastive: bool,
    pub metric: Metric,
}

impl Default for CtsdgHparams {
    fn default() -> Self {
        CtsdgHparams {
            lr: 1e-3,
            tau: 0.05,
            gamma: 1e-4,
            lambda: 1.0,
            phase1_epochs: 25,
            match_refresh_epochs: 1,
            use_lv: true,
            contrastive: true,
            metric: Metric::Cosine,
        }
    }
}

impl CtsdgHparams {
    /// Defaults of a registry variant (`ctsdg`, `ctsdg-no-lv`, `ctsdg-no-con`,
    /// `ctsdg-l1`, `ctsdg-l2`).
    pub fn for_variant(name: &str) -> Self {
        let d = Self::default();
        match name {
            "ctsdg-no-lv" => CtsdgHparams { use_lv: false, ..d },
            "ctsdg-no-con" => CtsdgHparams { contrastive: false, ..d },
            "ctsdg-l1" => CtsdgHparams { metric: Metric::L1, ..d },
            "ctsdg-l2" => CtsdgHparams { metric: Metric::L2, ..d },
            _ => d,
        }
    }
}

impl Hparams for CtsdgHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        let a = "ctsdg";
        check(a, "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check(a, "tau", self.tau > 0.0 && self.tau.is_finite(), "in (0, inf)", self.tau)?;
        check(a, "gamma", self.gamma >= 0.0 && self.gamma.is_finite(), "in [0, inf)", self.gamma)?;
        check(a, "lambda", self.lambda >= 0.0 && self.lambda.is_finite(), "in [0, inf)", self.lambda)?;
        check(a, "phase1_epochs", self.phase1_epochs <= 100_000, "in [0, 100000]", self.phase1_epochs)?;
        check(a, "match_refresh_epochs", (1..=100_000).contains(&self.match_refresh_epochs), "in [1, 100000]", self.match_refresh_epochs)
    }
}

/// The loss terms of one batch (before the optimiser step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CtsdgTerms {
    /// 1 or 2.
    pub phase: u8,
    /// Contrastive loss (phase 1; 0 in phase 2 or without `l_con`).
    pub con: f64,
    /// `L_v` = KL + NLL (0 without `L_v`).
    pub lv: f64,
    pub kl: f64,
    pub nll: f64,
    /// Cross-entropy (phase 2).
    pub ly: f64,
    /// Match distance (phase 2).
    pub lr: f64,
    /// What the step minimises.
    pub total: f64,
}

/// CTSDG or one of its ablations.
pub struct Ctsdg {
    name: &'static str,
    hp: CtsdgHparams,
    params: Params,
    vrnn: Vrnn,
    phi: Classifier,
    adam: Adam,
    noise: StdRng,
    match_rng: StdRng,
    matches: Option<Matches>,
    epoch: usize,
    /// Plain-Rust copy of the prediction network for small batches (built on first
    /// use, dropped whenever the weights change).
    fast: std::sync::OnceLock<crate::model::fast::FastCtsdg>,
}

/// Registry constructor.
pub fn build(name: &'static str, spec: &InputSpec, n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    Ok(Box::new(Ctsdg::new(name, spec, n_domains, typed_hparams(name, hp)?, seed)?))
}

impl Ctsdg {
    pub fn new(name: &'static str, spec: &InputSpec, n_domains: usize, hp: CtsdgHparams, seed: u64) -> Result<Ctsdg, AlgorithmError> {
        if *spec != InputSpec::default() {
            return Err(AlgorithmError::Unsupported { algorithm: name, msg: format!("built for {:?} inputs, got {spec:?}", InputSpec::default()) });
        }
        if n_domains < 2 {
            return Err(AlgorithmError::TooFewDomains { algorithm: name, needed: 2, got: n_domains, why: "to match windows across domains" });
        }
        let mut init = rng_for(seed, "init");
        let mut params = Params::new();
        let vrnn = Vrnn::new(&mut params, &mut init)?;
        let phi = Classifier::new(&mut params, "phi", H_DIM, spec.classes, &mut init)?;
        let adam = Adam::new(&params, AdamConfig::with_lr(hp.lr));
        Ok(Ctsdg { name, hp, params, vrnn, phi, adam, noise: rng_for(seed, "noise"), match_rng: rng_for(seed, "match"), matches: None, epoch: 0, fast: std::sync::OnceLock::new() })
    }

    /// The trainable parameters (for gradient checks and inspection).
    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn hparams_typed(&self) -> &CtsdgHparams {
        &self.hp
    }

    /// The current match function (after the first `begin_epoch`).
    pub fn matches(&self) -> Option<&Matches> {
        self.matches.as_ref()
    }

    /// Sets the epoch the next updates belong to (normally done by `begin_epoch`).
    pub fn set_epoch(&mut self, epoch: usize) {
        self.epoch = epoch;
    }

    fn in_phase1(&self, epoch: usize) -> bool {
        epoch < self.hp.phase1_epochs
    }

    /// `phi(q(x))` of windows `idx` of `split`, deterministic (encoder means),
    /// row-major `[N, 2]`.
    pub fn embed(&self, split: &Split, idx: &[usize]) -> Result<Vec<f32>, AlgorithmError> {
        let vrnn = self.vrnn.detached();
        let phi = self.phi.detached();
        let mut out = Vec::with_capacity(idx.len() * 2);
        for chunk in idx.chunks(1024) {
            let x = windows_tensor(chunk.iter().map(|&i| &split.x[i]), chunk.len())?;
            let f = phi.forward(&vrnn.forward(&x, chunk.len(), None, false)?.rep)?;
            out.extend(f.flatten_all()?.to_vec1::<f32>()?);
        }
        Ok(out)
    }

    /// The loss terms of `batch` at the current epoch, as a graph (for `update`) and
    /// as numbers. Draws the reparameterisation noise from the algorithm's generator.
    pub fn losses(&mut self, batch: &Batch) -> Result<(Tensor, CtsdgTerms), AlgorithmError> {
        let matches = self.matches.as_ref().ok_or_else(|| AlgorithmError::Unsupported {
            algorithm: self.name,
            msg: "update called before begin_epoch initialised the match function".into(),
        })?;
        let b = batch.len();
        let has: Vec<bool> = batch.idx.iter().map(|&i| matches.partner[i].is_some()).collect();
        // Anchors, then their partners (an anchor without a partner stands in for itself
        // and is masked out of l_con and L_r).
        let mut all: Vec<usize> = batch.idx.to_vec();
        all.extend(batch.idx.iter().map(|&i| matches.partner[i].unwrap_or(i)));
        let n = all.len();
        let x = batch.data.batch_x(&all)?;
        let eps = normal_noise(x.dims()[0], Z_DIM, &mut self.noise)?;
        let pass = self.vrnn.forward(&x, n, Some(&eps), self.hp.use_lv)?;
        let f = self.phi.forward(&pass.rep)?; // [2B, 2]
        let fa = f.narrow(0, 0, b)?;
        let fp = f.narrow(0, b, b)?;
        let labels = batch.labels();
        let mut t = CtsdgTerms::default();
        let mut total = Tensor::zeros((), candle_core::DType::F32, &crate::model::DEVICE)?;
        if let (Some(kl), Some(nll)) = (&pass.kl, &pass.nll) {
            let lv = (kl + nll)?;
            t.kl = kl.to_scalar::<f32>()? as f64;
            t.nll = nll.to_scalar::<f32>()? as f64;
            t.lv = lv.to_scalar::<f32>()? as f64;
            total = (total + lv.affine(self.hp.gamma, 0.0)?)?;
        }
        if self.in_phase1(self.epoch) {
            t.phase = 1;
            if self.hp.contrastive {
                let con = contrastive(&fa, &fp, &labels, &has, self.hp.metric, self.hp.tau)?;
                t.con = con.to_scalar::<f32>()? as f64;
                total = (total + con)?;
            }
        } else {
            t.phase = 2;
            let ly = cross_entropy(&fa, &batch.y()?)?;
            let lr = match_distance(&fa, &fp, &has, self.hp.metric)?;
            t.ly = ly.to_scalar::<f32>()? as f64;
            t.lr = lr.to_scalar::<f32>()? as f64;
            total = ((total + ly)? + lr.affine(self.hp.lambda, 0.0)?)?;
        }
        t.total = total.to_scalar::<f32>()? as f64;
        Ok((total, t))
    }
}

impl Algorithm for Ctsdg {
    fn name(&self) -> &'static str {
        self.name
    }
    fn n_params(&self) -> usize {
        self.params.count()
    }
    fn hparams(&self) -> serde_json::Value {
        serde_json::to_value(&self.hp).expect("hyperparameters serialise")
    }
    fn begin_epoch(&mut self, epoch: usize, train: &Split) -> Result<(), AlgorithmError> {
        self.epoch = epoch;
        if self.matches.is_none() {
            self.matches = Some(Matches::random(&train.y, &train.domain, &mut self.match_rng));
        } else if self.hp.contrastive && epoch >= 1 && epoch <= self.hp.phase1_epochs && (epoch % self.hp.match_refresh_epochs == 0 || epoch == self.hp.phase1_epochs) {
            let all: Vec<usize> = (0..train.len()).collect();
            let emb = self.embed(train, &all)?;
            self.matches = Some(Matches::nearest(&emb, 2, &train.y, &train.domain, self.hp.metric));
        }
        Ok(())
    }
    fn phase(&self, epoch: usize) -> &'static str {
        if self.in_phase1(epoch) { "1:match" } else { "2:classify" }
    }
    fn selects_model(&self, epoch: usize) -> bool {
        !self.in_phase1(epoch)
    }
    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let (total, t) = self.losses(batch)?;
        let grads = total.backward()?;
        self.adam.step(&grads)?;
        self.fast = std::sync::OnceLock::new();
        Ok(if t.phase == 1 {
            vec![("loss", t.total), ("con", t.con), ("lv", t.lv)]
        } else {
            vec![("loss", t.total), ("ly", t.ly), ("lr", t.lr), ("lv", t.lv)]
        })
    }
    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        // Every batch size takes the plain-Rust path (model::fast): 4-8x faster than
        // candle's and equal to 1e-5 (tested there and below).
        let fast = match self.fast.get() {
            Some(f) => f,
            None => {
                let f = crate::model::fast::FastCtsdg::new(&self.vrnn, &self.phi)?;
                self.fast.get_or_init(|| f)
            }
        };
        let xs = x.flatten_all()?.to_vec1::<f32>()?;
        Ok(Tensor::from_vec(fast.predict(&xs, n), (n, 2), x.device())?)
    }
    fn latent(&self, x: &Tensor, n: usize) -> Result<Option<Tensor>, AlgorithmError> {
        Ok(Some(self.vrnn.detached().forward(x, n, None, false)?.rep))
    }
    fn state(&self) -> Result<Vec<(String, Tensor)>, AlgorithmError> {
        Ok(self.params.snapshot().map_err(AlgorithmError::from)?)
    }
    fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<(), String> {
        self.fast = std::sync::OnceLock::new();
        self.params.restore(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::WINDOW_STEPS;

    /// `predict` (the plain-Rust path) computes what candle's VRNN and classifier do.
    #[test]
    fn predict_matches_candle() {
        let a = Ctsdg::new("ctsdg", &InputSpec::default(), 2, CtsdgHparams::default(), 3).unwrap();
        let n = 7;
        let mut rng = rng_for(5, "x");
        let x = crate::model::vrnn::normal_noise(WINDOW_STEPS * n, 4, &mut rng).unwrap();
        let fast = a.predict(&x, n).unwrap().to_vec2::<f32>().unwrap();
        let logits = a.phi.forward(&a.vrnn.forward(&x, n, None, false).unwrap().rep).unwrap();
        let slow = candle_nn::ops::softmax_last_dim(&logits).unwrap().to_vec2::<f32>().unwrap();
        for i in 0..n {
            for c in 0..2 {
                assert!((fast[i][c] - slow[i][c]).abs() < 1e-5, "window {i}: {:?} vs {:?}", fast[i], slow[i]);
            }
            assert!(fast[i][0] != 0.5, "degenerate output");
        }
    }
}
