//! A trained model and its directory on disk:
//!
//! - `weights.safetensors`: every parameter by name (f32);
//! - `config.json`: the full training configuration ([`TrainingConfig`]: method,
//!   resolved hyperparameters, seed, source domains, loop options, epochs run, best
//!   validation loss, sizes), enough to rebuild the network and trace the run;
//! - `normalizer.json`: the input standardisation fitted on the training split;
//! - `history.csv`: the per-epoch history of the run (written when the model was
//!   just trained; see [`write_history_csv`]; not read back).
//!
//! Loading rebuilds the network from `config.json` through the algorithm registry and
//! overwrites its weights, so a loaded model predicts exactly what the trained one did.
use crate::nn::data::windows_tensor;
use crate::nn::normalizer::{Normalizer, Window};
use super::train::{EpochReport, TrainOptions, TrainReport};
use super::{init_threads, ModelError};
use crate::algorithms::{self, Algorithm, InputSpec};
use crate::sample::Sample;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

pub const WEIGHTS_FILE: &str = "weights.safetensors";
pub const CONFIG_FILE: &str = "config.json";
pub const NORMALIZER_FILE: &str = "normalizer.json";
pub const HISTORY_FILE: &str = "history.csv";
/// Version of the model-directory layout.
pub const FORMAT_VERSION: u32 = 1;

/// `config.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingConfig {
    pub format_version: u32,
    pub crate_version: String,
    pub method: String,
    /// Complete hyperparameters of the method (defaults plus overrides).
    pub hparams: serde_json::Value,
    pub seed: u64,
    pub source_domains: Vec<String>,
    pub options: TrainOptions,
    pub input: InputSpec,
    pub n_params: usize,
    pub n_train: usize,
    pub n_val: usize,
    pub epochs_run: usize,
    pub best_epoch: Option<usize>,
    /// Validation cross-entropy (nats) of the kept weights.
    pub best_val_loss: Option<f64>,
    pub best_val_acc: Option<f64>,
    pub stopped_early: bool,
    /// The convergence rule of `model::train` (`None`: a reference rule, fitted without
    /// epochs; also in model directories older than this field).
    #[serde(default)]
    pub converged: Option<bool>,
    /// The kept weights sit on an early plateau (`model::train` module doc; `None`: a
    /// reference rule, or a model directory older than this field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<bool>,
    /// The run was restarted once after an early plateau (absent: it was not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restart: Option<super::train::Restart>,
    /// The kept weights' validation accuracy is at most 5 points above the validation
    /// split's majority-class share (a collapsed run; see `model::train`).
    #[serde(default)]
    pub degenerate: Option<bool>,
    pub wall_time_s: f64,
}

/// Accuracy of a model on some labelled windows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    pub n: usize,
    pub accuracy: f64,
    /// Mean cross-entropy, nats.
    pub nll: f64,
    /// Per domain: (windows, accuracy).
    pub per_domain: BTreeMap<String, DomainScore>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DomainScore {
    pub n: usize,
    pub accuracy: f64,
}

/// A predictor with its normaliser and training record.
pub struct TrainedModel {
    pub algorithm: Box<dyn Algorithm>,
    pub normalizer: Normalizer,
    pub config: TrainingConfig,
    /// Per-epoch history (only right after training; not saved).
    pub report: Option<TrainReport>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ModelError + '_ {
    move |cause| ModelError::Io { path: path.to_path_buf(), cause }
}

impl TrainedModel {
    /// Class probabilities `[p_yield, p_pass]` of raw (unnormalised) windows, in
    /// chunks of 4096 windows.
    pub fn predict_proba(&self, windows: &[Window]) -> Result<Vec<[f32; 2]>, ModelError> {
        let mut out = Vec::with_capacity(windows.len());
        for chunk in windows.chunks(4096) {
            let norm: Vec<_> = chunk.iter().map(|w| self.normalizer.apply(w)).collect();
            let x = windows_tensor(norm.iter(), norm.len())?;
            let p = self.algorithm.predict(&x, norm.len())?;
            let classes = p.dims2()?.1;
            let p = p.flatten_all()?.to_vec1::<f32>()?;
            if let Some(i) = p.iter().position(|x| !x.is_finite()) {
                let w = out.len() + i / classes;
                return Err(ModelError::Data(format!("{} predicted {} for window {w} (of {}), not a finite probability: the weights overflow on this input", self.config.method, p[i], windows.len())));
            }
            out.extend(p.chunks_exact(classes).map(|r| [r[0], r[1]]));
        }
        Ok(out)
    }

    /// Latent representations of raw windows ([`Algorithm::latent`]), one row per
    /// window, for figures such as t-SNE; `None` when the method exposes none.
    pub fn embed(&self, windows: &[Window]) -> Result<Option<Vec<Vec<f32>>>, ModelError> {
        init_threads();
        let mut out = Vec::with_capacity(windows.len());
        for chunk in windows.chunks(4096) {
            let norm: Vec<_> = chunk.iter().map(|w| self.normalizer.apply(w)).collect();
            let x = windows_tensor(norm.iter(), norm.len())?;
            let Some(z) = self.algorithm.latent(&x, norm.len())? else { return Ok(None) };
            out.extend(z.to_vec2::<f32>()?);
        }
        Ok(Some(out))
    }

    /// Accuracy and cross-entropy on `samples` (e.g. a target domain), overall and per
    /// domain. Class 1 (pass) is predicted when `p_pass > p_yield`.
    pub fn evaluate(&self, samples: &[Sample]) -> Result<EvalReport, ModelError> {
        init_threads();
        if samples.is_empty() {
            return Err(ModelError::Data("no samples to evaluate".into()));
        }
        let windows: Vec<Window> = samples.iter().map(|s| s.features()).collect();
        let p = self.predict_proba(&windows)?;
        let mut per: BTreeMap<String, (usize, usize)> = BTreeMap::new();
        let (mut correct, mut nll) = (0usize, 0f64);
        for (s, p) in samples.iter().zip(&p) {
            let y = s.label.class();
            let ok = usize::from(usize::from(p[1] > p[0]) == y);
            correct += ok;
            nll -= (p[y].max(1e-12) as f64).ln();
            let e = per.entry(s.domain.clone()).or_default();
            e.0 += 1;
            e.1 += ok;
        }
        let n = samples.len();
        Ok(EvalReport {
            n,
            accuracy: correct as f64 / n as f64,
            nll: nll / n as f64,
            per_domain: per.into_iter().map(|(d, (n, c))| (d, DomainScore { n, accuracy: c as f64 / n as f64 })).collect(),
        })
    }

    /// Writes the model directory (each file atomically).
    pub fn save(&self, dir: &Path) -> Result<(), ModelError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let state: HashMap<String, candle_core::Tensor> = self.algorithm.state()?.into_iter().collect();
        let wp = dir.join(WEIGHTS_FILE);
        // Serialised to a scratch file (candle writes files only, with mode 0600), then
        // written atomically with the usual mode.
        let tmp = dir.join(format!(".{WEIGHTS_FILE}.tmp"));
        candle_core::safetensors::save(&state, &tmp)?;
        let bytes = std::fs::read(&tmp).map_err(io_err(&tmp))?;
        std::fs::remove_file(&tmp).map_err(io_err(&tmp))?;
        crate::util::write_atomic(&wp, &bytes).map_err(io_err(&wp))?;
        let cp = dir.join(CONFIG_FILE);
        let cfg = serde_json::to_vec_pretty(&self.config).expect("config serialises");
        crate::util::write_atomic(&cp, &cfg).map_err(io_err(&cp))?;
        let np = dir.join(NORMALIZER_FILE);
        let norm = serde_json::to_vec_pretty(&self.normalizer).expect("normaliser serialises");
        crate::util::write_atomic(&np, &norm).map_err(io_err(&np))?;
        if let Some(r) = &self.report {
            let hp = dir.join(HISTORY_FILE);
            write_history_csv(&hp, &r.history).map_err(io_err(&hp))?;
        }
        Ok(())
    }

    /// Reads a model directory written by [`TrainedModel::save`]. Errors name the
    /// missing or bad file and what is wrong with it.
    pub fn load(dir: &Path) -> Result<TrainedModel, ModelError> {
        init_threads();
        if !dir.is_dir() {
            return Err(ModelError::BadFile { path: dir.to_path_buf(), msg: "not a model directory (does not exist or is not a directory)".into() });
        }
        for file in [CONFIG_FILE, NORMALIZER_FILE, WEIGHTS_FILE] {
            if !dir.join(file).is_file() {
                return Err(ModelError::MissingFile { dir: dir.to_path_buf(), file });
            }
        }
        let cp = dir.join(CONFIG_FILE);
        let bytes = std::fs::read(&cp).map_err(io_err(&cp))?;
        let config: TrainingConfig = serde_json::from_slice(&bytes).map_err(|e| ModelError::BadFile { path: cp.clone(), msg: format!("not a valid model config: {e}") })?;
        if config.format_version != FORMAT_VERSION {
            return Err(ModelError::BadFile { path: cp, msg: format!("format_version {} is not supported (expected {FORMAT_VERSION})", config.format_version) });
        }
        let np = dir.join(NORMALIZER_FILE);
        let bytes = std::fs::read(&np).map_err(io_err(&np))?;
        let normalizer: Normalizer = serde_json::from_slice(&bytes).map_err(|e| ModelError::BadFile { path: np.clone(), msg: format!("not a valid normaliser: {e}") })?;
        if let Some(why) = normalizer.problem() {
            return Err(ModelError::BadFile { path: np, msg: format!("not a valid normaliser: {why}") });
        }
        let entry = algorithms::find(&config.method).map_err(|e| ModelError::BadFile { path: cp.clone(), msg: e.to_string() })?;
        let mut algorithm = (entry.build)(&config.input, config.source_domains.len(), &config.hparams, config.seed)
            .map_err(|e| ModelError::BadFile { path: cp.clone(), msg: e.to_string() })?;
        if algorithm.features() != normalizer.features {
            return Err(ModelError::BadFile { path: np, msg: format!("normalises the inputs '{}', but the model in {CONFIG_FILE} reads '{}'", normalizer.features, algorithm.features()) });
        }
        algorithm.attach_normalizer(&normalizer);
        let wp = dir.join(WEIGHTS_FILE);
        let bytes = std::fs::read(&wp).map_err(io_err(&wp))?;
        let state = candle_core::safetensors::load_buffer(&bytes, &super::DEVICE)
            .map_err(|e| ModelError::BadFile { path: wp.clone(), msg: format!("not a readable safetensors file: {e}") })?;
        check_finite(&wp, &state)?;
        algorithm.load_state(&state).map_err(|msg| ModelError::BadFile { path: wp.clone(), msg: format!("does not fit method {}: {msg}", config.method) })?;
        Ok(TrainedModel { algorithm, normalizer, config, report: None })
    }
}

/// Refuses weights holding a NaN or an infinity: such a model predicts NaN, which
/// every accuracy would silently count as "yield". The error names the first such
/// tensor (by name) and how many of its values are not finite.
fn check_finite(path: &Path, state: &HashMap<String, candle_core::Tensor>) -> Result<(), ModelError> {
    let mut names: Vec<&String> = state.keys().collect();
    names.sort();
    for name in names {
        let v = state[name].flatten_all()?.to_dtype(candle_core::DType::F64)?.to_vec1::<f64>()?;
        let bad: Vec<(usize, f64)> = v.iter().copied().enumerate().filter(|(_, x)| !x.is_finite()).collect();
        if let Some((i, x)) = bad.first() {
            return Err(ModelError::BadFile {
                path: path.to_path_buf(),
                msg: format!("tensor {name}: {} of {} values are not finite (the first, index {i}, is {x}); retrain the model", bad.len(), v.len()),
            });
        }
    }
    Ok(())
}

/// Writes `history` as CSV, atomically: one row per epoch with `epoch`, `phase`,
/// `selects`, `val_loss`, `val_acc`, `best_val_loss`, then one column per loss name
/// in the order the names first appear (empty where an epoch has no such loss, e.g.
/// CTSDG's `con` in phase 2).
pub fn write_history_csv(path: &std::path::Path, history: &[EpochReport]) -> std::io::Result<()> {
    let mut names: Vec<&str> = Vec::new();
    for r in history {
        for (k, _) in &r.losses {
            if !names.contains(&k.as_str()) {
                names.push(k);
            }
        }
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["epoch", "phase", "selects", "val_loss", "val_acc", "best_val_loss"];
    header.extend(names.iter().copied());
    w.write_record(&header)?;
    for r in history {
        let mut row = vec![r.epoch.to_string(), r.phase.clone(), r.selects.to_string(), r.val_loss.to_string(), r.val_acc.to_string(), r.best_val_loss.map_or(String::new(), |v| v.to_string())];
        for n in &names {
            row.push(r.losses.iter().find(|(k, _)| k == n).map_or(String::new(), |(_, v)| v.to_string()));
        }
        w.write_record(&row)?;
    }
    let bytes = w.into_inner().map_err(|e| std::io::Error::other(e.to_string()))?;
    crate::util::write_atomic(path, &bytes)
}
