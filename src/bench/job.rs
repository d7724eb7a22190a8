//! One job, run in a worker process (`ctsdg-sim bench-worker <job dir>`): read
//! `job.json`, do the work of its kind, write the model, `result.json` and last the
//! `done` marker (each atomically), so a killed worker leaves a job that simply runs
//! again.
use super::plan::{JobFile, JobKind, DONE_FILE, JOB_FILE, MODEL_DIR, RESULT_FILE};
use super::BenchError;
use crate::model::store::DomainScore;
use crate::model::train::{NoProgress, TrainSpec};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Ok,
    Failed,
}

/// Offline scores of a trained model on the split's target domains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OfflineMetrics {
    /// Accuracy over all target windows (0..1).
    pub accuracy: f64,
    /// Mean cross-entropy on the target windows, nats.
    pub nll: f64,
    /// Target windows scored.
    pub n: usize,
    pub per_domain: BTreeMap<String, DomainScore>,
    /// Accuracy on the held-out source windows of the kept epoch.
    pub val_acc: Option<f64>,
    pub epochs_run: usize,
    pub best_epoch: Option<usize>,
    pub stopped_early: bool,
    /// Wall time of training, seconds.
    pub train_s: f64,
}

/// One line of `results.jsonl` (and a job's `result.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobResult {
    pub key: String,
    pub kind: JobKind,
    pub split: String,
    pub method: String,
    pub seed_index: u64,
    pub status: Status,
    /// Why the job failed (last attempt).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Attempt that produced this line (1 or 2).
    pub attempts: u32,
    /// Wall time of the job, seconds.
    pub wall_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offline: Option<OfflineMetrics>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |e| BenchError::Io { path: path.to_path_buf(), msg: e.to_string() }
}

/// Reads a job directory's `job.json`.
pub fn read_job(dir: &Path) -> Result<JobFile, BenchError> {
    let p = dir.join(JOB_FILE);
    let bytes = std::fs::read(&p).map_err(io(&p))?;
    serde_json::from_slice(&bytes).map_err(|e| BenchError::Io { path: p, msg: format!("not a job file: {e}") })
}

/// Reads a finished job's `result.json`.
pub fn read_result(dir: &Path) -> Result<JobResult, BenchError> {
    let p = dir.join(RESULT_FILE);
    let bytes = std::fs::read(&p).map_err(io(&p))?;
    serde_json::from_slice(&bytes).map_err(|e| BenchError::Io { path: p, msg: format!("not a job result: {e}") })
}

/// Whether a job directory holds a finished job (its `done` marker).
pub fn is_done(dir: &Path) -> bool {
    dir.join(DONE_FILE).is_file() && dir.join(RESULT_FILE).is_file()
}

/// Runs the job in `dir` in this process and writes its outputs. `attempt` is
/// recorded in the result.
pub fn run(dir: &Path, attempt: u32) -> Result<JobResult, BenchError> {
    let t0 = Instant::now();
    let job = read_job(dir)?;
    let spec = &job.spec;
    let offline = match spec.kind {
        JobKind::Offline => Some(offline(dir, &job)?),
    };
    let result = JobResult {
        key: job.key.clone(),
        kind: spec.kind,
        split: spec.split.clone(),
        method: spec.method.clone(),
        seed_index: spec.seed_index,
        status: Status::Ok,
        error: None,
        attempts: attempt,
        wall_s: t0.elapsed().as_secs_f64(),
        offline,
    };
    let rp = dir.join(RESULT_FILE);
    crate::util::write_atomic(&rp, &serde_json::to_vec_pretty(&result).expect("result serialises")).map_err(io(&rp))?;
    let dp = dir.join(DONE_FILE);
    crate::util::write_atomic(&dp, format!("{}\n", job.key).as_bytes()).map_err(io(&dp))?;
    Ok(result)
}

/// Trains on the sources, saves the model to `model/`, scores the targets.
fn offline(dir: &Path, job: &JobFile) -> Result<OfflineMetrics, BenchError> {
    let spec = &job.spec;
    let source = crate::dataset::read_domains(&job.data_dir, &spec.source)?;
    let target = crate::dataset::read_domains(&job.data_dir, &spec.target)?;
    let train = TrainSpec {
        method: spec.method.clone(),
        hparams: spec.hparams.clone(),
        seed: spec.seed,
        source_domains: spec.source.clone(),
        options: spec.options.clone(),
    };
    let model = crate::model::train(&source, &train, &mut NoProgress)?;
    model.save(&dir.join(MODEL_DIR))?;
    let report = model.evaluate(&target)?;
    if !report.accuracy.is_finite() {
        return Err(BenchError::Job(format!("target accuracy is not finite ({})", report.accuracy)));
    }
    let c = &model.config;
    Ok(OfflineMetrics {
        accuracy: report.accuracy,
        nll: report.nll,
        n: report.n,
        per_domain: report.per_domain,
        val_acc: c.best_val_acc,
        epochs_run: c.epochs_run,
        best_epoch: c.best_epoch,
        stopped_early: c.stopped_early,
        train_s: c.wall_time_s,
    })
}
