//! Trained predictors: the shared training loop (`train`, which knows no file), the
//! trained model and its directory on disk (`store`), the speed benchmark (`speed`),
//! and [`train()`], which runs the loop and assembles a [`TrainedModel`]. The network building blocks live in
//! [`crate::nn`] and the methods in [`crate::algorithms`]; this module sits above both.

pub mod store;
pub mod train;

pub use crate::nn::{init_threads, Normalizer, Split, TrainData, DEVICE};
pub use store::{EvalReport, TrainedModel, TrainingConfig};
pub use train::{Progress, TrainOptions, TrainReport, TrainSpec};

use crate::algorithms::{self, InputSpec};
use crate::sample::Sample;
use std::path::PathBuf;
use train::fit;

/// Errors of the model layer.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("tensor operation failed: {0}")]
    Candle(candle_core::Error),
    #[error("{path}: {cause}")]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("{path}: {msg}")]
    BadFile { path: PathBuf, msg: String },
    #[error("model directory {dir} is missing {file}")]
    MissingFile { dir: PathBuf, file: &'static str },
    #[error("invalid data: {0}")]
    Data(String),
    #[error("invalid option: {0}")]
    Config(String),
    /// A training option out of its range; `field` is its name in `TrainOptions`.
    #[error("invalid option: {field} {msg}")]
    OptionRange { field: &'static str, msg: String },
    #[error(transparent)]
    Nn(#[from] crate::nn::NnError),
    #[error(transparent)]
    Algorithm(#[from] crate::algorithms::AlgorithmError),
}

// By hand rather than `#[from]`: the message already shows the cause, and a `#[from]`
// source would make `{:#}` print it a second time.
impl From<candle_core::Error> for ModelError {
    fn from(e: candle_core::Error) -> Self {
        ModelError::Candle(e)
    }
}

/// Trains `spec.method` on `samples` (source domains only): random validation split,
/// normaliser fitted on the training part, the shared loop, and a model ready to save.
/// Seeds: the split, the batch order and the algorithm (weights, noise, matches) each
/// get a generator derived from `spec.seed`.
pub fn train(samples: &[Sample], spec: &TrainSpec, progress: &mut dyn Progress) -> Result<TrainedModel, ModelError> {
    init_threads();
    spec.options.validate()?;
    if spec.source_domains.is_empty() {
        return Err(ModelError::Config("no source domains given".into()));
    }
    let entry = algorithms::find(&spec.method)?;
    let hparams = entry.resolve_hparams(&spec.hparams);
    let mut alg = (entry.build)(&InputSpec::default(), spec.source_domains.len(), &hparams, spec.seed)?;
    // The inputs the method reads (its `features`), computed and normalised on the
    // source training split.
    let data = TrainData::from_samples_with(samples, &spec.source_domains, spec.options.val_fraction, alg.features(), &mut algorithms::rng_for(spec.seed, "split"))?;
    alg.check_budget(spec.options.max_epochs)?;
    let mut report = fit(alg.as_mut(), &data, &spec.options, &mut algorithms::rng_for(spec.seed, "shuffle"), progress)?;
    // An early plateau is restarted once from a derived seed (`train` module doc); the
    // run with the lower best validation loss is kept.
    let mut restart = None;
    if report.plateau == Some(true) {
        let seed2 = train::restart_seed(spec.seed);
        let mut alg2 = (entry.build)(&InputSpec::default(), spec.source_domains.len(), &hparams, seed2)?;
        let mut report2 = fit(alg2.as_mut(), &data, &spec.options, &mut algorithms::rng_for(seed2, "shuffle"), progress)?;
        let kept = match (report2.best_val_loss, report.best_val_loss) {
            (Some(b), Some(a)) => b < a,
            (b, _) => b.is_some(),
        };
        let wall = report.wall_time_s + report2.wall_time_s;
        if kept {
            alg = alg2;
            std::mem::swap(&mut report, &mut report2);
        }
        report.wall_time_s = wall;
        restart = Some(train::Restart { seed: seed2, kept });
    }
    let config = TrainingConfig {
        format_version: store::FORMAT_VERSION,
        crate_version: env!("CARGO_PKG_VERSION").to_string(),
        method: spec.method.clone(),
        hparams: alg.hparams(),
        seed: spec.seed,
        source_domains: spec.source_domains.clone(),
        options: spec.options.clone(),
        input: InputSpec { features: alg.features().width(), ..InputSpec::default() },
        n_params: alg.n_params(),
        n_train: data.train.len(),
        n_val: data.val.len(),
        epochs_run: report.epochs_run,
        best_epoch: report.best_epoch,
        best_val_loss: report.best_val_loss,
        best_val_acc: report.best_val_acc,
        stopped_early: report.stopped_early,
        converged: report.converged,
        plateau: report.plateau,
        restart,
        degenerate: report.degenerate,
        wall_time_s: report.wall_time_s,
    };
    Ok(TrainedModel { algorithm: alg, normalizer: data.normalizer, config, report: Some(report) })
}
