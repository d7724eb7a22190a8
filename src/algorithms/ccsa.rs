//! CCSA, classification and contrastive semantic alignment (Motiian et al. 2017), on
//! ERM's network: the embedding `g` is the recurrent front end's representation (last
//! GRU state) and `h` is the classifier `phi`.
//!
//! Adaptation: CCSA pairs a target window with source windows; here, without target
//! data, every pair of windows of the batch from two different source domains is used
//! (the multi-source DG form of the paper). For a pair at Euclidean distance `d`
//! between representations, same class pulls (`d^2`, semantic alignment) and
//! different class pushes beyond the margin (`max(0, margin - d)^2`, separation);
//! the CSA loss is their mean over the cross-domain pairs, as in the authors' code.
//! Loss: `(1 - alpha) CE + alpha CSA`.
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (as CTSDG) | (0, 1] |
//! | `hidden` | 32 | GRU hidden size (5,714 parameters, as ERM) | [1, 1024] |
//! | `alpha` | 0.25 | weight of the CSA loss, `1 - alpha` on CE (authors' code) | [0, 1] |
//! | `margin` | 1.0 | separation margin on the representation distance (authors' code) | (0, 1000] |
use super::common::{common_methods, start, scalar, FrontEnd, Trainer};
use super::{check, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::nn::losses::cross_entropy;
use crate::nn::DEVICE;
use candle_core::Tensor;
use serde::{Deserialize, Serialize};

/// CCSA hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CcsaHparams {
    pub lr: f64,
    pub hidden: usize,
    pub alpha: f64,
    pub margin: f64,
}

impl Default for CcsaHparams {
    fn default() -> Self {
        CcsaHparams { lr: 1e-3, hidden: 32, alpha: 0.25, margin: 1.0 }
    }
}

impl Hparams for CcsaHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("ccsa", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("ccsa", "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)?;
        check("ccsa", "alpha", (0.0..=1.0).contains(&self.alpha), "in [0, 1]", self.alpha)?;
        check("ccsa", "margin", self.margin > 0.0 && self.margin <= 1000.0, "in (0, 1000]", self.margin)
    }
}

/// Mean over the pairs `i < j` from different domains of `d_ij^2` (same class) or
/// `max(0, margin - d_ij)^2` (different class), `d` the Euclidean distance between
/// rows of `rep`; 0 when the batch holds a single domain.
///
/// # Shapes
/// `rep: [N, D]`; `classes`, `domains`: `N` each -> scalar.
pub fn csa_loss(rep: &Tensor, classes: &[u32], domains: &[u32], margin: f64) -> candle_core::Result<Tensor> {
    let n = classes.len();
    let (mut pull, mut push) = (vec![0f32; n * n], vec![0f32; n * n]);
    for i in 0..n {
        for j in i + 1..n {
            if domains[i] != domains[j] {
                if classes[i] == classes[j] { pull[i * n + j] = 1.0 } else { push[i * n + j] = 1.0 }
            }
        }
    }
    let pairs = pull.iter().chain(&push).filter(|&&v| v > 0.0).count();
    if pairs == 0 {
        return Tensor::zeros((), candle_core::DType::F32, &DEVICE);
    }
    let diff = rep.unsqueeze(1)?.broadcast_sub(&rep.unsqueeze(0)?)?; // [N, N, D]
    let d2 = diff.sqr()?.sum(2)?; // [N, N]
    let d = d2.affine(1.0, 1e-12)?.sqrt()?;
    let sep = d.affine(-1.0, margin)?.relu()?.sqr()?;
    let pull = Tensor::from_vec(pull, (n, n), &DEVICE)?;
    let push = Tensor::from_vec(push, (n, n), &DEVICE)?;
    ((d2 * pull)?.sum_all()? + (sep * push)?.sum_all()?)?.affine(1.0 / pairs as f64, 0.0)
}

pub struct Ccsa {
    hp: CcsaHparams,
    net: Trainer,
    fe: FrontEnd,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, _n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let (hp, mut init, mut params): (CcsaHparams, _, _) = start("ccsa", spec, hp, seed)?;
    let fe = FrontEnd::new(&mut params, spec.features, hp.hidden, spec.classes, &mut init)?;
    Ok(Box::new(Ccsa { net: Trainer::new(params, hp.lr), hp, fe }))
}

impl Algorithm for Ccsa {
    common_methods!("ccsa", net);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let rep = self.fe.rep(&batch.x()?, batch.len())?;
        let ce = cross_entropy(&self.fe.phi.forward(&rep)?, &batch.y()?)?;
        let csa = csa_loss(&rep, &batch.labels(), &batch.domains(), self.hp.margin)?;
        let (ly, lcsa) = (scalar(&ce)?, scalar(&csa)?);
        let l = self.net.step(&(ce.affine(1.0 - self.hp.alpha, 0.0)? + csa.affine(self.hp.alpha, 0.0)?)?)?;
        Ok(vec![("loss", l), ("ly", ly), ("csa", lcsa)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        Ok(self.fe.proba(x, n)?)
    }
}
