//! Mixup across domains (Inter-domain Mixup, Xu et al. 2020; DomainBed's `Mixup`,
//! after Zhang et al. 2018), on ERM's network: the recurrent front end and `phi`.
//!
//! Adaptation: the batch (mixed domains, as the shared loop draws it) is split by
//! source domain; the domains present are put in a random order and each is paired
//! with the next (cyclically, DomainBed's `random_pairs_of_minibatches`; a single
//! domain is paired with itself). For a pair, both groups are cut to the shorter
//! length, `lam ~ Beta(alpha, alpha)` is drawn once, the normalised windows are mixed
//! step by step, `x = lam x_i + (1 - lam) x_j`, and the loss is
//! `lam CE(f(x), y_i) + (1 - lam) CE(f(x), y_j)`, averaged over the pairs. Mixing two
//! windows mixes both vehicles' whole 1 s trajectories, so a mixed window is again a
//! smooth two-vehicle time series (though not necessarily a feasible one, as the paper
//! warns).
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (as CTSDG) | (0, 1] |
//! | `hidden` | 32 | GRU hidden size (5,714 parameters, as ERM) | [1, 1024] |
//! | `mixup_alpha` | 0.2 | Beta(alpha, alpha) of the mixing weight (DomainBed) | (0, 100] |
use super::common::{common_methods, start, groups, zero, FrontEnd, Trainer};
use super::{check, rng_for, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::losses::cross_entropy;
use candle_core::Tensor;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand_distr::{Beta, Distribution};
use serde::{Deserialize, Serialize};

/// Mixup hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MixupHparams {
    pub lr: f64,
    pub hidden: usize,
    pub mixup_alpha: f64,
}

impl Default for MixupHparams {
    fn default() -> Self {
        MixupHparams { lr: 1e-3, hidden: 32, mixup_alpha: 0.2 }
    }
}

impl Hparams for MixupHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("mixup", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("mixup", "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)?;
        check("mixup", "mixup_alpha", self.mixup_alpha > 0.0 && self.mixup_alpha <= 100.0, "in (0, 100]", self.mixup_alpha)
    }
}

pub struct Mixup {
    hp: MixupHparams,
    net: Trainer,
    fe: FrontEnd,
    beta: Beta<f64>,
    rng: StdRng,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, _n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let (hp, mut init, mut params): (MixupHparams, _, _) = start("mixup", spec, hp, seed)?;
    let fe = FrontEnd::new(&mut params, spec.features, hp.hidden, spec.classes, &mut init)?;
    let beta = Beta::new(hp.mixup_alpha, hp.mixup_alpha).map_err(|e| AlgorithmError::BadHparams { algorithm: "mixup", msg: e.to_string() })?;
    Ok(Box::new(Mixup { net: Trainer::new(params, hp.lr), hp, fe, beta, rng: rng_for(seed, "mixup") }))
}

impl Algorithm for Mixup {
    common_methods!("mixup", net);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let mut by_domain: Vec<Vec<usize>> = groups(&batch.domains()).into_iter().map(|(_, rows)| rows).collect();
        by_domain.shuffle(&mut self.rng);
        let m = by_domain.len();
        let mut objective = zero()?;
        for k in 0..m {
            let (gi, gj) = (&by_domain[k], &by_domain[(k + 1) % m]);
            let n = gi.len().min(gj.len());
            let lam = self.beta.sample(&mut self.rng);
            let (ii, ij): (Vec<usize>, Vec<usize>) = (gi[..n].iter().map(|&r| batch.idx[r]).collect(), gj[..n].iter().map(|&r| batch.idx[r]).collect());
            let x = (batch.data.batch_x(&ii)?.affine(lam, 0.0)? + batch.data.batch_x(&ij)?.affine(1.0 - lam, 0.0)?)?;
            let logits = self.fe.logits(&x, n)?;
            let l = (cross_entropy(&logits, &batch.data.batch_y(&ii)?)?.affine(lam, 0.0)? + cross_entropy(&logits, &batch.data.batch_y(&ij)?)?.affine(1.0 - lam, 0.0)?)?;
            objective = (objective + l)?;
        }
        let objective = objective.affine(1.0 / m as f64, 0.0)?;
        let l = self.net.step(&objective)?;
        Ok(vec![("loss", l)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        Ok(self.fe.proba(x, n)?)
    }
}
