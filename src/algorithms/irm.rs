//! IRM (Arjovsky et al. 2019), DomainBed's IRMv1 formulation, on ERM's network: the
//! recurrent front end and `phi`.
//!
//! Per source domain `e` present in the batch, the risk `R_e` is the cross-entropy of
//! its windows, and the IRMv1 penalty is the squared gradient of the risk with respect
//! to a dummy scale `w = 1` on the logits, estimated without bias as DomainBed does:
//! the product of that gradient on the first and on the second half of the domain's
//! windows. Loss: `mean_e R_e + p mean_e penalty_e`, with `p = 1` for the first
//! `irm_penalty_anneal_iters` updates and `irm_lambda` after; Adam is restarted when
//! `p` jumps (DomainBed: "Adam doesn't like the sharp jump in gradient magnitudes").
//!
//! candle cannot differentiate a gradient (no `create_graph`), so the gradient with
//! respect to the dummy scale is written in closed form and the penalty stays a
//! first-order graph: for logits `f_i` and classes `y_i`,
//! `d/dw mean_i CE(w f_i, y_i) |_{w=1} = mean_i (sum_c softmax(f_i)_c f_ic - f_{i y_i})`
//! ([`dummy_scale_grad`]; a test checks it against autograd).
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (as CTSDG) | (0, 1] |
//! | `hidden` | 32 | GRU hidden size (5,714 parameters, as ERM) | [1, 1024] |
//! | `irm_lambda` | 100 | penalty weight after the anneal (DomainBed) | [0, 1e8] |
//! | `irm_penalty_anneal_iters` | 500 | updates with weight 1 before `irm_lambda` (DomainBed) | [0, 1e9] |
use super::common::{common_methods, start, groups, select_rows, zero, FrontEnd, Trainer};
use super::{check, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::losses::cross_entropy;
use candle_core::Tensor;
use serde::{Deserialize, Serialize};

/// IRM hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IrmHparams {
    pub lr: f64,
    pub hidden: usize,
    pub irm_lambda: f64,
    pub irm_penalty_anneal_iters: usize,
}

impl Default for IrmHparams {
    fn default() -> Self {
        IrmHparams { lr: 1e-3, hidden: 32, irm_lambda: 1e2, irm_penalty_anneal_iters: 500 }
    }
}

impl Hparams for IrmHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("irm", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("irm", "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)?;
        check("irm", "irm_lambda", (0.0..=1e8).contains(&self.irm_lambda), "in [0, 1e8]", self.irm_lambda)?;
        check("irm", "irm_penalty_anneal_iters", self.irm_penalty_anneal_iters <= 1_000_000_000, "in [0, 1e9]", self.irm_penalty_anneal_iters)
    }
}

/// Gradient of the mean cross-entropy of `w logits` with respect to the scalar `w`, at
/// `w = 1`, as a differentiable function of the logits.
///
/// # Shapes
/// `logits: [N, C]`, `y: [N]` u32 -> scalar.
pub fn dummy_scale_grad(logits: &Tensor, y: &Tensor) -> candle_core::Result<Tensor> {
    let p = candle_nn::ops::softmax_last_dim(logits)?;
    let expected = (p * logits)?.sum(1)?; // [N]
    let picked = logits.gather(&y.unsqueeze(1)?, 1)?.squeeze(1)?; // [N]
    (expected - picked)?.mean_all()
}

pub struct Irm {
    hp: IrmHparams,
    net: Trainer,
    fe: FrontEnd,
    updates: usize,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, _n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let (hp, mut init, mut params): (IrmHparams, _, _) = start("irm", spec, hp, seed)?;
    let fe = FrontEnd::new(&mut params, spec.features, hp.hidden, spec.classes, &mut init)?;
    Ok(Box::new(Irm { net: Trainer::new(params, hp.lr), hp, fe, updates: 0 }))
}

impl Algorithm for Irm {
    common_methods!("irm", net);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let logits = self.fe.logits(&batch.x()?, batch.len())?;
        let y = batch.y()?;
        let by_domain = groups(&batch.domains());
        let (mut nll, mut penalty) = (zero()?, zero()?);
        for (_, rows) in &by_domain {
            let (f, yd) = (select_rows(&logits, rows)?, select_rows(&y, rows)?);
            nll = (nll + cross_entropy(&f, &yd)?)?;
            let h = rows.len() / 2;
            if h > 0 {
                let g1 = dummy_scale_grad(&f.narrow(0, 0, h)?, &yd.narrow(0, 0, h)?)?;
                let g2 = dummy_scale_grad(&f.narrow(0, h, rows.len() - h)?, &yd.narrow(0, h, rows.len() - h)?)?;
                penalty = (penalty + (g1 * g2)?)?;
            }
        }
        let m = by_domain.len() as f64;
        let (nll, penalty) = (nll.affine(1.0 / m, 0.0)?, penalty.affine(1.0 / m, 0.0)?);
        let weight = if self.updates >= self.hp.irm_penalty_anneal_iters { self.hp.irm_lambda } else { 1.0 };
        if self.updates == self.hp.irm_penalty_anneal_iters {
            self.net.reset_optimizer();
        }
        self.updates += 1;
        let (ly, pen) = (super::common::scalar(&nll)?, super::common::scalar(&penalty)?);
        let l = self.net.step(&(nll + penalty.affine(weight, 0.0)?)?)?;
        Ok(vec![("loss", l), ("ly", ly), ("penalty", pen)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        Ok(self.fe.proba(x, n)?)
    }
}
