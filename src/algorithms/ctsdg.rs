//! CTSDG, the paper's causal time-series domain-generalisation predictor, its
//! paper-literal form `ctsdg-paper`, and its four ablations (supplement, "Ablation
//! Study").
//!
//! Network: the VRNN of `nn::vrnn` as the representation `q(x)` (its last hidden
//! state), the hypothesis `phi` (16 -> 16 ReLU -> 2) and `h` = identity, so
//! `phi(q(x))` are the class logits. Training follows Algorithm 1:
//!
//! - **phase 1**: minimise `l_con + gamma L_v`, where `l_con` (eq. 3) pulls each
//!   window towards its match `Omega(x)` (same class, another domain) against the
//!   other-class windows of the batch; before every epoch of phase 1 after the first
//!   (and once more entering phase 2) `Omega` is refreshed to the nearest neighbour
//!   under `L_beta` among same-class windows of other domains (it starts as a random
//!   such match). Phase 1 ends "at convergence" (Algorithm 1): when the epoch mean of
//!   `l_con` has not fallen by more than [`PHASE1_MIN_DELTA`] for `phase1_patience`
//!   epochs, and at the latest after `phase1_epochs` epochs (`phase1_patience = 0`:
//!   exactly `phase1_epochs` epochs, the earlier fixed schedule);
//! - **phase 2**: minimise `L_y + gamma L_v + lambda L_r` (eq. 5) with the learned
//!   `Omega`, `L_r` (eq. 2) being the `L_beta` distance of matched representations;
//!   with `fresh_phase2_optimizer` Adam starts phase 2 with zero moments instead of
//!   the phase-1 moments of `l_con` (whose gradients are scaled by `1 / tau`).
//!
//! # The space of `l_con`, `Omega` and `L_r` (deviation from the paper)
//! Read literally (`h` = identity), the paper computes the three cosine terms on
//! `phi(q(x))`, the 2-d class logits (`space = "output"`, registry variant
//! `ctsdg-paper`). A cosine on 2-d vectors reaches its optimum when every output
//! points the same way, which leaves softmax at p = 0.5 and the run at the class
//! prior (2 of 7 runs collapsed at the paper's budget, 5 of 20 on a synthetic set:
//! docs/measurements.md). `space = "rep"`
//! computes them on `q(x)`, the VRNN's 16-d last hidden state, and `space =
//! "hidden"` on phi's 16-d hidden layer (after ReLU); the classifier still reads
//! `q(x)`. The default `ctsdg` uses `rep` with a fresh phase-2 optimiser and the
//! patience-ended phase 1; the README's "CTSDG stability" section has the
//! measurement this choice rests on.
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
//! | `phase1_epochs` | 25 | most epochs of phase 1 (the paper's "threshold", value not given); must be below the loop's `max_epochs` | [0, 100000] |
//! | `phase1_patience` | 5 (`ctsdg-paper`: 0) | end phase 1 after this many epochs without an `l_con` improvement; 0 = always `phase1_epochs` | [0, 100000] |
//! | `space` | `rep` (`ctsdg-paper`: `output`) | where `l_con`, `Omega` and `L_r` are computed: `output` (phi's 2-d logits, paper-literal), `hidden` (phi's 16-d hidden layer), `rep` (q(x), the 16-d VRNN state) | enum |
//! | `fresh_phase2_optimizer` | true (`ctsdg-paper`: false) | start phase 2 with a new Adam (zero moments) | bool |
//! | `match_refresh_epochs` | 1 | refresh `Omega` every this many phase-1 epochs | [1, 100000] |
//! | `use_lv` | true | `false`: ablation "w/o L_v" | bool |
//! | `contrastive` | true | `false`: ablation "w/o l_con" (no `l_con`, `Omega` stays random) | bool |
//! | `metric` | `cosine` | `L_beta` and the contrastive similarity: `cosine`, `l1`, `l2` | enum |
use super::{check, rng_for, typed_hparams, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::sample::WINDOW_STEPS;
use crate::nn::data::{windows_vec, Split};
use crate::nn::frontend::{Classifier, FEAT_DIM};
use crate::nn::losses::{contrastive, contrastive_grad, cross_entropy, cross_entropy_grad, match_distance, match_distance_grad, Metric};
use crate::nn::matching::Matches;
use crate::nn::optim::{Adam, AdamConfig};
use crate::nn::params::Params;
use crate::nn::vrnn::{normal_noise, normal_noise_vec, Vrnn, H_DIM, Z_DIM};
use crate::nn::vrnn_grad::{self, relu, relu_back, Layer, LayerGrad, VrnnWeights};
use candle_core::{Tensor, TensorId};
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
    pub phase1_patience: usize,
    pub space: Space,
    pub fresh_phase2_optimizer: bool,
}

/// Where `l_con`, the match search of `Omega` and `L_r` are computed (see the module
/// doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Space {
    /// phi's output, the 2-d class logits (the paper read literally).
    Output,
    /// phi's hidden layer, 16-d after ReLU.
    Hidden,
    /// `q(x)`, the VRNN's 16-d last hidden state.
    Rep,
}

impl Space {
    /// Width of the representation in this space.
    pub fn dim(self, classes: usize) -> usize {
        match self {
            Space::Output => classes,
            Space::Hidden => FEAT_DIM,
            Space::Rep => H_DIM,
        }
    }
}

/// Smallest fall of the epoch-mean `l_con` (nats) that counts as an improvement
/// for `phase1_patience`.
pub const PHASE1_MIN_DELTA: f64 = 1e-3;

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
            phase1_patience: 5,
            space: Space::Rep,
            fresh_phase2_optimizer: true,
        }
    }
}

impl CtsdgHparams {
    /// Defaults of a registry variant (`ctsdg`, `ctsdg-paper`, `ctsdg-no-lv`,
    /// `ctsdg-no-con`, `ctsdg-l1`, `ctsdg-l2`; the ablations switch one thing off the
    /// default `ctsdg`).
    pub fn for_variant(name: &str) -> Self {
        let d = Self::default();
        match name {
            "ctsdg-paper" => CtsdgHparams { phase1_patience: 0, space: Space::Output, fresh_phase2_optimizer: false, ..d },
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
        check(a, "phase1_patience", self.phase1_patience <= 100_000, "in [0, 100000]", self.phase1_patience)?;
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
    /// First epoch of phase 2, once phase 1 has ended.
    phase2_start: Option<usize>,
    /// `l_con` summed over the current epoch's batches, and their number.
    con_sum: f64,
    con_batches: usize,
    /// Lowest epoch-mean `l_con` so far, and the epochs since it fell.
    con_best: f64,
    con_wait: usize,
    /// Plain-Rust copy of the prediction network that `predict` runs for every batch
    /// size (built on first use, dropped whenever the weights change).
    fast: std::sync::OnceLock<crate::nn::fast::FastCtsdg>,
}

/// Registry constructor.
pub fn build(name: &'static str, spec: &InputSpec, n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    Ok(Box::new(Ctsdg::new(name, spec, n_domains, typed_hparams(name, hp)?, seed)?))
}

impl Ctsdg {
    pub fn new(name: &'static str, spec: &InputSpec, n_domains: usize, hp: CtsdgHparams, seed: u64) -> Result<Ctsdg, AlgorithmError> {
        super::common::require_known_width(name, spec)?;
        if n_domains < 2 {
            return Err(AlgorithmError::TooFewDomains { algorithm: name, needed: 2, got: n_domains, why: "to match windows across domains" });
        }
        let mut init = rng_for(seed, "init");
        let mut params = Params::new();
        let vrnn = Vrnn::with_input(&mut params, spec.features, &mut init)?;
        let phi = Classifier::new(&mut params, "phi", H_DIM, spec.classes, &mut init)?;
        let adam = Adam::new(&params, AdamConfig::with_lr(hp.lr));
        Ok(Ctsdg { name, hp, params, vrnn, phi, adam, noise: rng_for(seed, "noise"), match_rng: rng_for(seed, "match"), matches: None,
            epoch: 0,
            phase2_start: None,
            con_sum: 0.0,
            con_batches: 0,
            con_best: f64::INFINITY,
            con_wait: 0,
            fast: std::sync::OnceLock::new(),
        })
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
        match self.phase2_start {
            Some(start) => epoch < start,
            None => epoch < self.hp.phase1_epochs,
        }
    }

    /// The first epoch of phase 2 (`None` while phase 1 runs).
    pub fn phase2_start(&self) -> Option<usize> {
        self.phase2_start
    }

    /// The representation of `rep` (= `q(x)`, `[N, 16]`) in the hyperparameter
    /// `space`, and the class logits `[N, classes]`.
    fn space_and_logits(&self, phi: &Classifier, rep: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let hidden = phi.l1.forward(rep)?.relu()?;
        let logits = phi.l2.forward(&hidden)?;
        let z = match self.hp.space {
            Space::Output => logits.clone(),
            Space::Hidden => hidden,
            Space::Rep => rep.clone(),
        };
        Ok((z, logits))
    }

    /// The representations of windows `idx` of `split` in the hyperparameter `space`
    /// (`phi(q(x))` for `output`), deterministic (encoder means), row-major
    /// `[N, space.dim()]`.
    ///
    /// `q(x)` comes from the plain-Rust inference path (`nn::fast`, equal to
    /// candle's `Vrnn::forward` to 1e-5), and phi's layers are applied to it row by row.
    pub fn embed(&self, split: &Split, idx: &[usize]) -> Result<Vec<f32>, AlgorithmError> {
        let fast = self.fast_path()?;
        let phi = PhiLayers { l1: Layer::lin(&self.phi.l1)?, l2: Layer::lin(&self.phi.l2)? };
        let space = self.hp.space;
        let mut out = Vec::with_capacity(idx.len() * space.dim(2));
        for chunk in idx.chunks(1024) {
            let reps = fast.last_hidden(&windows_vec(chunk.iter().map(|&i| &split.x[i]), chunk.len()), chunk.len());
            for rep in reps.chunks_exact(H_DIM) {
                let rep: &[f32; H_DIM] = rep.try_into().expect("rows of H_DIM");
                match space {
                    Space::Rep => out.extend_from_slice(rep),
                    Space::Hidden => out.extend(relu(phi.l1.fwd(rep))),
                    Space::Output => out.extend(phi.l2.fwd(&relu(phi.l1.fwd(rep)))),
                }
            }
        }
        Ok(out)
    }

    /// The plain-Rust copy of the prediction network (built on first use after a
    /// change of the weights).
    fn fast_path(&self) -> Result<&crate::nn::fast::FastCtsdg, AlgorithmError> {
        Ok(match self.fast.get() {
            Some(f) => f,
            None => {
                let f = crate::nn::fast::FastCtsdg::new(&self.vrnn, &self.phi)?;
                self.fast.get_or_init(|| f)
            }
        })
    }

    /// Omega's update: nearest neighbours in the hyperparameter `space`.
    fn refresh_matches(&mut self, train: &Split) -> Result<(), AlgorithmError> {
        let all: Vec<usize> = (0..train.len()).collect();
        let emb = self.embed(train, &all)?;
        let dim = emb.len() / train.len().max(1);
        self.matches = Some(Matches::nearest(&emb, dim, &train.y, &train.domain, self.hp.metric));
        Ok(())
    }

    /// The rows a step runs: the batch's anchors, then their partners (an anchor
    /// without a partner stands in for itself), and which anchors have one (the others
    /// are masked out of l_con and L_r).
    fn anchors_and_partners(&self, batch: &Batch) -> Result<(Vec<bool>, Vec<usize>), AlgorithmError> {
        let matches = self.matches.as_ref().ok_or_else(|| AlgorithmError::Unsupported {
            algorithm: self.name,
            msg: "update called before begin_epoch initialised the match function".into(),
        })?;
        let has: Vec<bool> = batch.idx.iter().map(|&i| matches.partner[i].is_some()).collect();
        let mut all: Vec<usize> = batch.idx.to_vec();
        all.extend(batch.idx.iter().map(|&i| matches.partner[i].unwrap_or(i)));
        Ok((has, all))
    }

    /// The loss terms of `batch` at the current epoch, as a candle graph and as
    /// numbers. Draws the reparameterisation noise from the algorithm's generator.
    /// `update` computes the same loss and its gradients by hand ([`Self::step_grads`]);
    /// this graph is the reference they are tested against.
    pub fn losses(&mut self, batch: &Batch) -> Result<(Tensor, CtsdgTerms), AlgorithmError> {
        let (has, all) = self.anchors_and_partners(batch)?;
        let (b, n) = (batch.len(), all.len());
        let x = batch.data.batch_x(&all)?;
        let eps = normal_noise(x.dims()[0], Z_DIM, &mut self.noise)?;
        let pass = self.vrnn.forward(&x, n, Some(&eps), self.hp.use_lv)?;
        let (z, logits) = self.space_and_logits(&self.phi, &pass.rep)?; // [2B, D], [2B, 2]
        let za = z.narrow(0, 0, b)?;
        let zp = z.narrow(0, b, b)?;
        let fa = logits.narrow(0, 0, b)?;
        let labels = batch.labels();
        let mut t = CtsdgTerms::default();
        let mut total = Tensor::zeros((), candle_core::DType::F32, &crate::nn::DEVICE)?;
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
                let con = contrastive(&za, &zp, &labels, &has, self.hp.metric, self.hp.tau)?;
                t.con = con.to_scalar::<f32>()? as f64;
                total = (total + con)?;
            }
        } else {
            t.phase = 2;
            let ly = cross_entropy(&fa, &batch.y()?)?;
            let lr = match_distance(&za, &zp, &has, self.hp.metric)?;
            t.ly = ly.to_scalar::<f32>()? as f64;
            t.lr = lr.to_scalar::<f32>()? as f64;
            total = ((total + ly)? + lr.affine(self.hp.lambda, 0.0)?)?;
        }
        t.total = total.to_scalar::<f32>()? as f64;
        Ok((total, t))
    }
}

/// The classifier `phi`'s layers for the hand-written pass.
struct PhiLayers {
    l1: Layer<H_DIM, FEAT_DIM>,
    l2: Layer<FEAT_DIM, 2>,
}

impl Ctsdg {
    /// What [`Self::losses`] computes, with the gradient of the total for every
    /// parameter that candle's autograd of that graph gives one, by hand
    /// (`nn::vrnn_grad` and the slice losses of `nn::losses`): no candle
    /// operations. Draws the same noise as [`Self::losses`]. The gradients are keyed by
    /// the parameter's tensor id, for [`Adam::step_flat`].
    pub fn step_grads(&mut self, batch: &Batch) -> Result<(CtsdgTerms, Vec<(TensorId, Vec<f32>)>), AlgorithmError> {
        let (has, all) = self.anchors_and_partners(batch)?;
        let (b, n) = (batch.len(), all.len());
        let x = windows_vec(all.iter().map(|&i| &batch.data.x[i]), n);
        let eps = normal_noise_vec(WINDOW_STEPS * n * Z_DIM, &mut self.noise);
        let w = VrnnWeights::new(&self.vrnn)?;
        let tape = vrnn_grad::forward(&w, &x, &eps, n, self.hp.use_lv);
        let phi = PhiLayers { l1: Layer::lin(&self.phi.l1)?, l2: Layer::lin(&self.phi.l2)? };
        let hid_pre: Vec<[f32; FEAT_DIM]> = tape.rep.iter().map(|r| phi.l1.fwd(r)).collect();
        let logits: Vec<[f32; 2]> = hid_pre.iter().map(|h| phi.l2.fwd(&relu(*h))).collect();
        let space = self.hp.space;
        let dim = space.dim(2);
        let z: Vec<f32> = match space {
            Space::Rep => tape.rep.iter().flatten().copied().collect(),
            Space::Hidden => hid_pre.iter().flat_map(|h| relu(*h)).collect(),
            Space::Output => logits.iter().flatten().copied().collect(),
        };
        let (za, zp) = z.split_at(b * dim);
        let labels = batch.labels();
        let mut t = CtsdgTerms::default();
        let mut total = 0f32;
        if self.hp.use_lv {
            t.kl = tape.kl as f64;
            t.nll = tape.nll as f64;
            let lv = tape.kl + tape.nll;
            t.lv = lv as f64;
            total += lv * self.hp.gamma as f32;
        }
        // Gradients of the total with respect to z (in `space`) and to the logits.
        let mut dz: Option<Vec<f32>> = None;
        let mut dlogits: Option<Vec<f32>> = None;
        if self.in_phase1(self.epoch) {
            t.phase = 1;
            if self.hp.contrastive {
                let (con, da, dp) = contrastive_grad(za, zp, dim, &labels, &has, self.hp.metric, self.hp.tau);
                t.con = con as f64;
                total += con;
                dz = Some([da, dp].concat());
            }
        } else {
            t.phase = 2;
            let fa: Vec<f32> = logits[..b].iter().flatten().copied().collect();
            let (ly, mut dl) = cross_entropy_grad(&fa, 2, &labels);
            dl.resize(2 * n, 0.0);
            let (lr, da, dp) = match_distance_grad(za, zp, dim, &has, self.hp.metric);
            t.ly = ly as f64;
            t.lr = lr as f64;
            total += ly + lr * self.hp.lambda as f32;
            let lambda = self.hp.lambda as f32;
            dz = Some([da, dp].concat().into_iter().map(|g| g * lambda).collect());
            dlogits = Some(dl);
        }
        t.total = total as f64;
        if !self.hp.use_lv && dz.is_none() {
            // The total is a constant: candle's graph gives no gradient at all.
            return Ok((t, Vec::new()));
        }
        // Back through phi to q(x). A layer of phi has a gradient when the loss reads
        // its output (directly, or through the layer above).
        let z_row = |i: usize| -> &[f32] { dz.as_deref().map_or(&[][..], |d| &d[i * dim..(i + 1) * dim]) };
        let uses_l2 = dlogits.is_some() || (dz.is_some() && space == Space::Output);
        let uses_l1 = uses_l2 || (dz.is_some() && space == Space::Hidden);
        let mut g_l1 = LayerGrad::<H_DIM, FEAT_DIM>::zero();
        let mut g_l2 = LayerGrad::<FEAT_DIM, 2>::zero();
        let mut d_rep = vec![[0f32; H_DIM]; n];
        for i in 0..n {
            let mut dh = [0f32; FEAT_DIM];
            if uses_l2 {
                let mut dl = [0f32; 2];
                if let Some(d) = &dlogits {
                    dl.copy_from_slice(&d[2 * i..2 * i + 2]);
                }
                if space == Space::Output && dz.is_some() {
                    for (a, b) in dl.iter_mut().zip(z_row(i)) {
                        *a += b;
                    }
                }
                g_l2.acc(&relu(hid_pre[i]), &dl);
                dh = phi.l2.back(&dl);
            }
            if space == Space::Hidden && dz.is_some() {
                for (a, b) in dh.iter_mut().zip(z_row(i)) {
                    *a += b;
                }
            }
            if uses_l1 {
                let dpre = relu_back(&hid_pre[i], dh);
                g_l1.acc(&tape.rep[i], &dpre);
                d_rep[i] = phi.l1.back(&dpre);
            }
            if space == Space::Rep && dz.is_some() {
                for (a, b) in d_rep[i].iter_mut().zip(z_row(i)) {
                    *a += b;
                }
            }
        }
        let vg = vrnn_grad::backward(&w, &tape, &d_rep, self.hp.gamma as f32);
        let mut grads: Vec<(TensorId, Vec<f32>)> = vg.pairs(&self.vrnn).into_iter().map(|(t, g)| (t.id(), g)).collect();
        if uses_l1 {
            grads.push((self.phi.l1.w.id(), g_l1.w_flat()));
            grads.push((self.phi.l1.b.id(), g_l1.b.to_vec()));
        }
        if uses_l2 {
            grads.push((self.phi.l2.w.id(), g_l2.w_flat()));
            grads.push((self.phi.l2.b.id(), g_l2.b.to_vec()));
        }
        Ok((t, grads))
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
        let first = self.matches.is_none();
        if first {
            self.matches = Some(Matches::random(&train.y, &train.domain, &mut self.match_rng));
        }
        if self.phase2_start.is_none() {
            // The previous epoch's l_con decides whether phase 1 has converged.
            if self.con_batches > 0 {
                let mean = self.con_sum / self.con_batches as f64;
                if mean < self.con_best - PHASE1_MIN_DELTA {
                    self.con_best = mean;
                    self.con_wait = 0;
                } else {
                    self.con_wait += 1;
                }
            }
            let converged = self.hp.phase1_patience > 0 && self.con_wait >= self.hp.phase1_patience;
            if epoch >= self.hp.phase1_epochs || converged {
                self.phase2_start = Some(epoch);
                if self.hp.contrastive && !first {
                    self.refresh_matches(train)?;
                }
                if self.hp.fresh_phase2_optimizer {
                    self.adam = Adam::new(&self.params, AdamConfig::with_lr(self.hp.lr));
                }
            } else if self.hp.contrastive && !first && epoch.is_multiple_of(self.hp.match_refresh_epochs) {
                self.refresh_matches(train)?;
            }
        }
        self.con_sum = 0.0;
        self.con_batches = 0;
        Ok(())
    }
    fn check_budget(&self, max_epochs: usize) -> Result<(), AlgorithmError> {
        if self.hp.phase1_epochs >= max_epochs {
            return Err(AlgorithmError::Budget {
                algorithm: self.name,
                field: "phase1_epochs",
                value: self.hp.phase1_epochs,
                max_epochs,
                why: "phase 2 (the classifier) would never train",
            });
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
        let (t, grads) = self.step_grads(batch)?;
        if t.phase == 1 {
            self.con_sum += t.con;
            self.con_batches += 1;
        }
        self.adam.step_flat(&grads)?;
        self.fast = std::sync::OnceLock::new();
        Ok(if t.phase == 1 {
            vec![("loss", t.total), ("con", t.con), ("lv", t.lv)]
        } else {
            vec![("loss", t.total), ("ly", t.ly), ("lr", t.lr), ("lv", t.lv)]
        })
    }
    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        // Every batch size takes the plain-Rust path (nn::fast): 4-8x faster than
        // candle's and equal to 1e-5 (tested there and below).
        // The input is read in place (no copy into a vector first).
        let fast = self.fast_path()?;
        let p = crate::nn::fast::with_values(x, |xs| fast.predict(xs, n))?;
        Ok(Tensor::from_vec(p, (n, 2), x.device())?)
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

    /// `predict` (the plain-Rust path) computes what candle's VRNN and classifier do.
    #[test]
    fn predict_matches_candle() {
        let a = Ctsdg::new("ctsdg", &InputSpec::default(), 2, CtsdgHparams::default(), 3).unwrap();
        let n = 7;
        let mut rng = rng_for(5, "x");
        let x = crate::nn::vrnn::normal_noise(WINDOW_STEPS * n, 4, &mut rng).unwrap();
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

    /// The hand-written step (`step_grads`, what `update` runs) computes the loss
    /// terms of candle's graph (`losses`) and, for the same parameters, the gradients
    /// that candle's autograd gives, to 1e-5 (relative above 1): in both phases, in
    /// every space, for every metric and ablation switch.
    #[test]
    fn hand_written_step_matches_candle_autograd() {
        use crate::nn::data::TrainData;
        let samples = crate::nn::synthetic::synthetic_domains(&["A", "B", "C"], 40, 1);
        let domains: Vec<String> = ["A", "B", "C"].map(String::from).to_vec();
        let d = TrainData::from_samples(&samples, &domains, 0.2, &mut rng_for(0, "split")).unwrap();
        let idx: Vec<usize> = (3..19).collect();
        let mut cases = Vec::new();
        for variant in ["ctsdg", "ctsdg-paper", "ctsdg-no-lv", "ctsdg-no-con", "ctsdg-l1", "ctsdg-l2"] {
            for space in [Space::Rep, Space::Hidden, Space::Output] {
                cases.push((variant, CtsdgHparams { space, ..CtsdgHparams::for_variant(variant) }));
            }
        }
        cases.push(("no-lv-no-con", CtsdgHparams { use_lv: false, contrastive: false, ..CtsdgHparams::default() }));
        cases.push(("gamma-lambda", CtsdgHparams { gamma: 0.3, lambda: 2.5, tau: 0.5, ..CtsdgHparams::default() }));
        for (variant, hp) in cases {
            for epoch in [0usize, 30] {
                let what = format!("{variant} {:?} epoch {epoch}", hp.space);
                let build = || {
                    let mut c = Ctsdg::new("ctsdg", &InputSpec::default(), 3, hp.clone(), 9).unwrap();
                    c.begin_epoch(0, &d.train).unwrap();
                    // A refreshed (nearest-neighbour) match, as after the first epoch.
                    c.begin_epoch(1, &d.train).unwrap();
                    c.set_epoch(epoch);
                    c
                };
                let (mut reference, mut ours) = (build(), build());
                let batch = Batch { data: &d.train, idx: &idx };
                let (total, want) = reference.losses(&batch).unwrap();
                let (got, grads) = ours.step_grads(&batch).unwrap();
                assert_eq!(got.phase, want.phase, "{what}");
                for (name, a, b) in [("total", got.total, want.total), ("con", got.con, want.con), ("kl", got.kl, want.kl), ("nll", got.nll, want.nll), ("ly", got.ly, want.ly), ("lr", got.lr, want.lr)] {
                    assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{what}: {name} {a} vs {b}");
                }
                let g = total.backward().unwrap();
                let with_grad: Vec<&str> = reference.params().vars().filter(|(_, v)| g.get(v.as_tensor()).is_some()).map(|(n, _)| n.as_str()).collect();
                let mut ours_names: Vec<&str> = grads.iter().map(|(id, _)| ours.params().vars().find(|(_, v)| v.as_tensor().id() == *id).unwrap().0.as_str()).collect();
                let mut sorted = with_grad.clone();
                sorted.sort_unstable();
                ours_names.sort_unstable();
                assert_eq!(ours_names, sorted, "{what}: the same parameters have gradients");
                let mut scale = 0f32;
                for ((name, rv), (_, ov)) in reference.params().vars().zip(ours.params().vars()) {
                    let Some(want) = g.get(rv.as_tensor()) else { continue };
                    let want: Vec<f32> = want.flatten_all().unwrap().to_vec1().unwrap();
                    let mine = &grads.iter().find(|(id, _)| *id == ov.as_tensor().id()).unwrap().1;
                    for (a, b) in mine.iter().zip(&want) {
                        assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{what}: gradient of {name}: {a} vs {b}");
                        scale = scale.max(b.abs());
                    }
                }
                assert!(with_grad.is_empty() || scale > 1e-4, "{what}: gradients vanish ({scale}), the comparison would be empty");
            }
        }
    }
}
