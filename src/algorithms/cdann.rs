//! C-DANN, conditional domain-adversarial training (Li et al. 2018, "Deep domain
//! generalization via conditional invariant adversarial networks"; DomainBed's
//! `CDANN`): DANN's network and gradient reversal (`dann.rs` runs it), but the
//! domain adversary is class-conditional: one discriminator per class, each seeing
//! only the windows of its class, so the encoder aligns `P(q(x) | y)` across domains
//! rather than `P(q(x))`, which the class balance of a domain would otherwise leak
//! into. The per-class losses are averaged over the classes present in the batch, so
//! each class weighs the same whatever its share (DomainBed's class-balanced weights).
//! DomainBed conditions a single discriminator on a class embedding instead; separate
//! per-class discriminators are the original method.
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate of all weights (as CTSDG) | (0, 1] |
//! | `hidden` | 28 | GRU hidden size (5,710 parameters with 2 domains) | [1, 1024] |
//! | `lambda` | 1.0 | final weight of the reversed gradient (DomainBed, Ganin) | [0, 100] |
//! | `lambda_warmup_steps` | 1000 | updates over which the weight rises from 0 (Ganin's schedule; 0: constant) | [0, 1e9] |
//! | `disc_width` | 16 | hidden width of each class's discriminator (two of them: half DANN's) | [1, 1024] |
use super::dann::{Dann, DannHparams};
use super::{typed_hparams, Algorithm, AlgorithmError, Hparams, InputSpec};
use serde::{Deserialize, Serialize};

/// C-DANN hyperparameters: DANN's fields with narrower per-class discriminators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CdannHparams(pub DannHparams);

impl Default for CdannHparams {
    fn default() -> Self {
        CdannHparams(DannHparams { disc_width: 16, ..DannHparams::default() })
    }
}

impl Hparams for CdannHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        self.0.validate_as("cdann")
    }
}

/// Registry constructor.
pub fn build(spec: &InputSpec, n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let hp: CdannHparams = typed_hparams("cdann", hp)?;
    Ok(Box::new(Dann::new("cdann", spec, n_domains, hp.0, true, seed)?))
}
