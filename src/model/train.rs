//! The one training loop every algorithm shares: epochs, shuffled mini-batches,
//! validation after each epoch, model selection on the validation loss with early
//! stopping, and progress reports. Algorithms only implement `Algorithm::update`;
//! reference rules (`Algorithm::trains_by_epochs` false) are fitted in one pass and
//! run no epoch. Every run records its per-epoch history (which `model::store` saves
//! as `history.csv` beside the model) and two diagnoses: `converged` and `degenerate`
//! (the kept weights' validation accuracy is at most [`DEGENERATE_MARGIN`] above the
//! validation split's majority-class share, the accuracy of a constant prediction: a
//! collapsed run).
//!
//! **Convergence.** A run is *converged* when its validation loss stopped improving
//! over a window of `patience` model-selection epochs (early stopping ended it before
//! the epoch cap), after at least [`MIN_EPOCHS`] epochs, and it is not on an *early
//! plateau*: its best epoch within the first [`PLATEAU_EPOCHS`] epochs while the kept
//! weights' validation accuracy is at most [`PLATEAU_MARGIN`] above the validation
//! split's majority-class share. `model::train` restarts a run that ends on an early
//! plateau once, with a new initialisation (weights and batch order) from
//! [`restart_seed`] of the run's seed, keeps the run with the lower best validation
//! loss and flags it (`plateau`, not converged) when the kept run is still on an
//! early plateau.
use crate::nn::data::{windows_tensor, Split, TrainData};
use super::ModelError;
use crate::algorithms::{Algorithm, Batch};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::time::Instant;

/// A run is `degenerate` when its validation accuracy is at most this much (0.05 = 5
/// points) above the majority-class share of the validation split.
pub const DEGENERATE_MARGIN: f64 = 0.05;
/// A run that stopped before this many epochs is not converged (module doc).
pub const MIN_EPOCHS: usize = 10;
/// An early plateau has its best epoch (0-based) below this.
pub const PLATEAU_EPOCHS: usize = 10;
/// ... and a validation accuracy at most this much (0.20 = 20 points) above the
/// validation split's majority-class share.
pub const PLATEAU_MARGIN: f64 = 0.20;

/// Whether a run whose kept epoch is `best_epoch` with validation accuracy `val_acc`
/// sits on an early plateau of a validation split whose majority class has the share
/// `prior` (module doc); `None` when one of them is unknown.
pub fn early_plateau(best_epoch: Option<usize>, val_acc: Option<f64>, prior: Option<f64>) -> Option<bool> {
    let (e, acc, prior) = (best_epoch?, val_acc?, prior?);
    acc.is_finite().then_some(e < PLATEAU_EPOCHS && acc <= prior + PLATEAU_MARGIN)
}

/// The convergence rule (module doc).
pub fn is_converged(stopped_early: bool, epochs_run: usize, plateau: Option<bool>) -> bool {
    stopped_early && epochs_run >= MIN_EPOCHS && plateau != Some(true)
}

/// A run restarted after an early plateau: the restart's seed ([`restart_seed`]) and
/// whether its weights were kept (lower best validation loss than the first run's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Restart {
    pub seed: u64,
    pub kept: bool,
}

/// The initialisation seed of a restarted run, derived from the run's seed.
pub fn restart_seed(seed: u64) -> u64 {
    let h = crate::util::sha256_hex(format!("{seed}/restart-after-early-plateau").as_bytes());
    u64::from_str_radix(&h[..16], 16).expect("hex digits")
}

/// Options of the shared loop (paper defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainOptions {
    /// Maximum number of epochs (default: 500).
    pub max_epochs: usize,
    /// Windows per mini-batch (default: 16).
    pub batch_size: usize,
    /// Stop after this many model-selection epochs without a lower validation loss
    /// (default: 20).
    pub patience: usize,
    /// Share of the source windows held out for validation (default: 0.2).
    pub val_fraction: f64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions { max_epochs: 500, batch_size: 16, patience: 20, val_fraction: 0.2 }
    }
}

impl TrainOptions {
    /// Checks every option's range once; the error names the field.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |field, msg: String| Err(ModelError::OptionRange { field, msg });
        if self.max_epochs == 0 {
            return bad("max_epochs", "must be at least 1, got 0".into());
        }
        if self.batch_size == 0 {
            return bad("batch_size", "must be at least 1, got 0".into());
        }
        if self.patience == 0 {
            return bad("patience", "must be at least 1, got 0".into());
        }
        if !(self.val_fraction > 0.0 && self.val_fraction < 1.0) {
            return bad("val_fraction", format!("must be in (0, 1), got {}", self.val_fraction));
        }
        Ok(())
    }
}

/// What happened in one epoch.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpochReport {
    pub epoch: usize,
    pub phase: String,
    /// Mean over the epoch's batches of each named loss.
    pub losses: Vec<(String, f64)>,
    /// Mean validation cross-entropy (nats) and accuracy.
    pub val_loss: f64,
    pub val_acc: f64,
    /// Whether this epoch took part in model selection.
    pub selects: bool,
    /// Best selected validation loss so far.
    pub best_val_loss: Option<f64>,
}

/// Receives a report after every epoch (the CLI draws a progress bar).
pub trait Progress {
    fn start(&mut self, _max_epochs: usize) {}
    fn epoch(&mut self, _report: &EpochReport) {}
    fn finish(&mut self) {}
}

/// Reports nothing.
pub struct NoProgress;
impl Progress for NoProgress {}

/// Summary of a training run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainReport {
    pub epochs_run: usize,
    /// Epoch whose weights were kept (`None`: no epoch took part in selection; the
    /// last weights were kept).
    pub best_epoch: Option<usize>,
    pub best_val_loss: Option<f64>,
    pub best_val_acc: Option<f64>,
    pub stopped_early: bool,
    /// The convergence rule of the module doc (`None`: a reference fitted without
    /// epochs, for which convergence has no meaning).
    pub converged: Option<bool>,
    /// The kept weights sit on an early plateau (module doc; `None`: no selected
    /// epoch or no validation accuracy).
    pub plateau: Option<bool>,
    /// The kept weights' validation accuracy is within [`DEGENERATE_MARGIN`] of the
    /// validation split's class prior or below it (`None`: no validation accuracy).
    pub degenerate: Option<bool>,
    pub wall_time_s: f64,
    pub history: Vec<EpochReport>,
}

/// Share of the majority class in `split` (the accuracy of a constant prediction);
/// `None` for an empty split.
pub fn majority_share(split: &Split) -> Option<f64> {
    if split.is_empty() {
        return None;
    }
    let pass = split.y.iter().filter(|&&y| y == 1).count() as f64 / split.len() as f64;
    Some(pass.max(1.0 - pass))
}

/// Whether validation accuracy `acc` marks a collapsed run on `split` (module doc).
pub fn is_degenerate(acc: Option<f64>, split: &Split) -> Option<bool> {
    let (acc, prior) = (acc?, majority_share(split)?);
    acc.is_finite().then_some(acc <= prior + DEGENERATE_MARGIN)
}

/// Validation cross-entropy (nats, mean) and accuracy of `alg` on `split`.
pub fn validate(alg: &dyn Algorithm, split: &Split) -> Result<(f64, f64), ModelError> {
    if split.is_empty() {
        return Ok((f64::NAN, f64::NAN));
    }
    let mut nll = 0.0;
    let mut correct = 0usize;
    let idx: Vec<usize> = (0..split.len()).collect();
    for chunk in idx.chunks(1024) {
        let x = windows_tensor(chunk.iter().map(|&i| &split.x[i]), chunk.len())?;
        let p = alg.predict(&x, chunk.len())?.to_vec2::<f32>()?;
        for (row, &i) in p.iter().zip(chunk) {
            let y = split.y[i] as usize;
            nll -= (row[y].max(1e-12) as f64).ln();
            let pred = if row[1] > row[0] { 1 } else { 0 };
            correct += usize::from(pred == y);
        }
    }
    Ok((nll / split.len() as f64, correct as f64 / split.len() as f64))
}

/// Trains `alg` on `data.train`, selecting the weights of the epoch with the lowest
/// validation loss among the epochs the algorithm marks for selection, and stopping
/// after `patience` such epochs without improvement. Batch order comes from
/// `shuffle_rng`. On return `alg` holds the selected weights.
pub fn fit(alg: &mut dyn Algorithm, data: &TrainData, opts: &TrainOptions, shuffle_rng: &mut rand::rngs::StdRng, progress: &mut dyn Progress) -> Result<TrainReport, ModelError> {
    opts.validate()?;
    let t0 = Instant::now();
    alg.attach_normalizer(&data.normalizer);
    if !alg.trains_by_epochs() {
        progress.start(0);
        alg.fit_direct(data)?;
        let (val_loss, val_acc) = validate(alg, &data.val)?;
        progress.finish();
        let acc = val_acc.is_finite().then_some(val_acc);
        return Ok(TrainReport {
            epochs_run: 0,
            best_epoch: None,
            best_val_loss: val_loss.is_finite().then_some(val_loss),
            best_val_acc: acc,
            stopped_early: false,
            converged: None,
            plateau: None,
            degenerate: is_degenerate(acc, &data.val),
            wall_time_s: t0.elapsed().as_secs_f64(),
            history: Vec::new(),
        });
    }
    let mut order: Vec<usize> = (0..data.train.len()).collect();
    let mut best: Option<(usize, f64, f64, Vec<(String, candle_core::Tensor)>)> = None;
    let mut wait = 0usize;
    let mut history = Vec::new();
    let mut stopped_early = false;
    progress.start(opts.max_epochs);
    for epoch in 0..opts.max_epochs {
        alg.begin_epoch(epoch, &data.train)?;
        order.shuffle(shuffle_rng);
        let mut sums: Vec<(String, f64)> = Vec::new();
        let mut n_batches = 0usize;
        for idx in order.chunks(opts.batch_size) {
            let losses = alg.update(&Batch { data: &data.train, idx })?;
            if sums.is_empty() {
                sums = losses.iter().map(|(k, _)| (k.to_string(), 0.0)).collect();
            }
            for ((_, s), (_, v)) in sums.iter_mut().zip(&losses) {
                *s += v;
            }
            n_batches += 1;
        }
        for (k, s) in &mut sums {
            *s /= n_batches.max(1) as f64;
            if !s.is_finite() {
                return Err(ModelError::Data(format!("epoch {epoch}: training loss {k} is not finite ({s})")));
            }
        }
        let (val_loss, val_acc) = validate(alg, &data.val)?;
        let selects = alg.selects_model(epoch);
        if selects {
            if best.as_ref().is_none_or(|b| val_loss < b.1) {
                best = Some((epoch, val_loss, val_acc, alg.state()?));
                wait = 0;
            } else {
                wait += 1;
            }
        }
        let report = EpochReport {
            epoch,
            phase: alg.phase(epoch).to_string(),
            losses: sums,
            val_loss,
            val_acc,
            selects,
            best_val_loss: best.as_ref().map(|b| b.1),
        };
        progress.epoch(&report);
        history.push(report);
        if selects && wait >= opts.patience {
            stopped_early = true;
            break;
        }
    }
    progress.finish();
    let (best_epoch, best_val_loss, best_val_acc) = match best {
        Some((e, l, a, state)) => {
            let map: HashMap<String, candle_core::Tensor> = state.into_iter().collect();
            alg.load_state(&map).map_err(ModelError::Data)?;
            (Some(e), Some(l), Some(a))
        }
        None => (None, None, None),
    };
    // Without a selected epoch the last weights are kept: diagnose those.
    let kept_acc = best_val_acc.or_else(|| history.last().map(|r| r.val_acc).filter(|a| a.is_finite()));
    let plateau = early_plateau(best_epoch, best_val_acc, majority_share(&data.val));
    Ok(TrainReport {
        epochs_run: history.len(),
        best_epoch,
        best_val_loss,
        best_val_acc,
        stopped_early,
        converged: Some(is_converged(stopped_early, history.len(), plateau)),
        plateau,
        degenerate: is_degenerate(kept_acc, &data.val),
        wall_time_s: t0.elapsed().as_secs_f64(),
        history,
    })
}

/// What to train.
#[derive(Debug, Clone)]
pub struct TrainSpec {
    /// Registry name (`ctsdg`, `erm`, ...).
    pub method: String,
    /// Hyperparameter overrides on top of the method's defaults.
    pub hparams: serde_json::Map<String, serde_json::Value>,
    pub seed: u64,
    /// Source domains; the samples given to [`super::train`] must all come from them.
    pub source_domains: Vec<String>,
    pub options: TrainOptions,
}
