//! One job, run in a worker process (`ctsdg-sim bench-worker <json of its JobTask>`): read
//! `job.json`, do the work of its kind (offline: train on the sources, score the
//! targets; in-domain: train and score on the two parts of a held-out split of one
//! domain; closed loop: stream the model in SUMO), write the model, `result.json` and
//! last the `done` marker (each atomically), so a killed worker leaves a job that
//! simply runs again.
use super::plan::{JobFile, JobKind, DONE_FILE, JOB_FILE, MODEL_DIR, RESULT_FILE};
use crate::strata::{self, Strata};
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
    /// The convergence rule of `model::train` (`None`: a reference rule, fitted
    /// without epochs; lines written before the rule: stopped early before the cap).
    #[serde(default)]
    pub converged: Option<bool>,
    /// The kept weights sit on an early plateau (`model::train`; `None`: a reference
    /// rule, or a line written before the rule).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plateau: Option<bool>,
    /// Whether the run was restarted once after an early plateau (`None` as for
    /// `plateau`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restarted: Option<bool>,
    /// Collapsed: the kept weights' source-validation accuracy is at most 5 points
    /// above the validation split's majority-class share (`model::train`).
    #[serde(default)]
    pub degenerate: Option<bool>,
    /// Wall time of training, seconds (of the job that trained the model).
    pub train_s: f64,
    /// The key of the job whose training made the scored model, when that is another
    /// job (the model is shared by every target of the same sources, method, seed and
    /// hyperparameters); absent: trained by this job.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_from: Option<String>,
    /// Scores per cv-tta margin stratum and on the interactive windows
    /// ([`crate::strata`]; absent from lines written before them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strata: Option<Strata>,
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<ClosedLoopMetrics>,
}

/// Closed-loop scores of a model streamed on the split's target domains (pooled over
/// the targets' resolved pairs; see `stream::metrics`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopMetrics {
    /// Accuracy over every prediction of every resolved live pair (0..1): not
    /// comparable with offline accuracy (no offline filter, every horizon).
    pub accuracy: f64,
    /// Accuracy at the offline trigger moment on the pairs that pass the offline
    /// filters (0..1): comparable with offline accuracy; and how many pairs.
    #[serde(default)]
    pub trigger_accuracy: Option<f64>,
    #[serde(default)]
    pub trigger_pairs: usize,
    /// The trigger-moment scores per cv-tta margin stratum of the trigger window
    /// ([`crate::strata`]; absent from lines written before them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_strata: Option<Strata>,
    pub first_prediction_accuracy: f64,
    pub final_accuracy: f64,
    pub mean_stable_correct_horizon_s: f64,
    pub mean_flips: f64,
    pub brier: f64,
    pub ece: f64,
    pub pairs: usize,
    pub predictions: usize,
    /// Accuracy per 0.5 s horizon bin over every prediction (None where none fell).
    pub by_horizon: Vec<Option<f64>>,
    /// The same with each pair counted once per bin.
    #[serde(default)]
    pub by_horizon_pairs: Vec<Option<f64>>,
    /// Reactive run (when enabled): vehicles in collisions and conflicts with TTC < 1.5 s,
    /// summed over targets, against SUMO's default behaviour.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub react: Option<ReactMetrics>,
    /// Whether the model came from a finished offline job (the offline twin, or the job
    /// that trains the model for every target of the same sources); else it was
    /// trained here.
    pub model_from_twin: bool,
}

/// Reactive runs, summed over the targets: the model driving path A (the first
/// fields), SUMO's default behaviour (`default_*`), and every controller by name in
/// `controllers` ("sumo", "oracle", the method).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReactMetrics {
    pub collision_vehicles: usize,
    pub ttc_below_1_5_s: usize,
    pub default_collision_vehicles: usize,
    pub default_ttc_below_1_5_s: usize,
    pub mean_time_loss_s: Option<f64>,
    pub default_mean_time_loss_s: Option<f64>,
    #[serde(default)]
    pub controllers: std::collections::BTreeMap<String, ControllerMetrics>,
}

/// Safety and delay of one controller, summed over the targets (`stream::ssm`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerMetrics {
    pub vehicle_hours: f64,
    pub path_a_vehicles: usize,
    /// Vehicles whose footprints overlapped another's.
    pub collision_vehicles: usize,
    /// Encounters with a path-A vehicle and min TTC < 1.5 s.
    pub ttc_below_1_5_s: usize,
    pub min_ttc_s: Option<f64>,
    pub min_pet_s: Option<f64>,
    /// Mean time loss of the path-A vehicles (unfinished trips included), seconds.
    pub mean_time_loss_s: Option<f64>,
}

impl ControllerMetrics {
    pub fn collisions_per_veh_h(&self) -> Option<f64> {
        (self.vehicle_hours > 0.0).then(|| self.collision_vehicles as f64 / self.vehicle_hours)
    }
    pub fn ttc_below_1_5_per_veh_h(&self) -> Option<f64> {
        (self.vehicle_hours > 0.0).then(|| self.ttc_below_1_5_s as f64 / self.vehicle_hours)
    }
    fn add(&mut self, o: &crate::stream::react::ModeOutcome) {
        let min = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        };
        let n = self.path_a_vehicles + o.path_a_vehicles;
        self.mean_time_loss_s = match (self.mean_time_loss_s, o.mean_time_loss_s) {
            (Some(a), Some(b)) if n > 0 => Some((a * self.path_a_vehicles as f64 + b * o.path_a_vehicles as f64) / n as f64),
            (a, b) => a.or(b),
        };
        self.vehicle_hours += o.vehicle_hours;
        self.path_a_vehicles = n;
        self.collision_vehicles += o.collision_vehicles;
        self.ttc_below_1_5_s += o.ttc_below_1_5_s;
        self.min_ttc_s = min(self.min_ttc_s, o.min_ttc_s);
        self.min_pet_s = min(self.min_pet_s, o.min_pet_s);
    }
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

/// Whether an ok result lacks the current strata (`strata`) counted with
/// `threshold_s`: the job is then re-scored.
pub fn needs_rescore(r: &JobResult, threshold_s: f64) -> bool {
    let current = |s: &Option<Strata>| s.as_ref().is_some_and(|s| s.is_current(threshold_s));
    r.status == Status::Ok
        && match (&r.offline, &r.closed_loop) {
            (Some(o), _) => !current(&o.strata),
            (_, Some(c)) => !current(&c.trigger_strata),
            _ => false,
        }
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
    if is_done(dir) {
        if let Some(r) = rescore(dir, &job)? {
            return finish(dir, &job, r);
        }
    }
    let spec = &job.spec;
    let (offline, closed_loop) = match spec.kind {
        JobKind::Offline => (Some(offline(dir, &job)?), None),
        JobKind::InDomain => (Some(in_domain(dir, &job)?), None),
        JobKind::ClosedLoop => (None, Some(closed_loop(dir, &job)?)),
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
        closed_loop,
    };
    finish(dir, &job, result)
}

/// Writes `result.json` and then the `done` marker.
fn finish(dir: &Path, job: &JobFile, result: JobResult) -> Result<JobResult, BenchError> {
    let rp = dir.join(RESULT_FILE);
    crate::util::write_atomic(&rp, &serde_json::to_vec_pretty(&result).expect("result serialises")).map_err(io(&rp))?;
    let dp = dir.join(DONE_FILE);
    crate::util::write_atomic(&dp, format!("{}\n", job.key).as_bytes()).map_err(io(&dp))?;
    Ok(result)
}

/// Trains the job's model on its sources.
fn train_model(job: &JobFile) -> Result<crate::model::TrainedModel, BenchError> {
    let source = job.read_domains(&job.spec.source)?;
    train_on(job, &source)
}

/// Trains the job's method on `source` (samples of the spec's source domains).
fn train_on(job: &JobFile, source: &[crate::sample::Sample]) -> Result<crate::model::TrainedModel, BenchError> {
    let spec = &job.spec;
    let train = TrainSpec {
        method: spec.method.clone(),
        hparams: spec.hparams.clone(),
        seed: spec.seed,
        source_domains: spec.source.clone(),
        options: spec.options.clone(),
    };
    Ok(crate::model::train(source, &train, &mut NoProgress)?)
}

/// Scores the targets with the model of the job that trains it for several targets
/// (`model_from`, once that job is done; its model directory is copied to `model/`),
/// else with a model trained here on the sources and saved to `model/`.
fn offline(dir: &Path, job: &JobFile) -> Result<OfflineMetrics, BenchError> {
    let spec = &job.spec;
    let target = job.read_domains(&spec.target)?;
    if let Some((model, from, key)) = shared_model(dir, job)? {
        copy_model_dir(&from, &dir.join(MODEL_DIR))?;
        return Ok(OfflineMetrics { model_from: Some(key), ..metrics(dir, job, model, &target)? });
    }
    let source = job.read_domains(&spec.source)?;
    score(dir, job, train_on(job, &source)?, &target)
}

/// The model trained by the job named in `model_from` when that job is done, with its
/// directory and key; `None` when there is none yet (the job trains its own). A model
/// that does not match the job's method, seed, sources or options is an error (the
/// plan that named it is broken).
fn shared_model(dir: &Path, job: &JobFile) -> Result<Option<(crate::model::TrainedModel, std::path::PathBuf, String)>, BenchError> {
    let (Some(key), Some(jobs)) = (&job.model_from, dir.parent()) else { return Ok(None) };
    let other = jobs.join(key);
    if !is_done(&other) {
        return Ok(None);
    }
    let from = other.join(MODEL_DIR);
    let model = crate::model::TrainedModel::load(&from)?;
    let (c, spec) = (&model.config, &job.spec);
    if c.method != spec.method || c.seed != spec.seed || c.source_domains != spec.source || c.options != spec.options {
        return Err(BenchError::Job(format!("{}: the model of job {key} is not this job's model (method, seed, sources or options differ)", from.display())));
    }
    Ok(Some((model, from, key.clone())))
}

/// Copies a model directory's files (each atomically) into `to`.
fn copy_model_dir(from: &Path, to: &Path) -> Result<(), BenchError> {
    std::fs::create_dir_all(to).map_err(io(to))?;
    for e in std::fs::read_dir(from).map_err(io(from))? {
        let p = e.map_err(io(from))?.path();
        if p.is_file() {
            let bytes = std::fs::read(&p).map_err(io(&p))?;
            let q = to.join(p.file_name().expect("a file has a name"));
            crate::util::write_atomic(&q, &bytes).map_err(io(&q))?;
        }
    }
    Ok(())
}

/// `jobs/<key>/holdout.json` of an in-domain job: the sample ids trained on and scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoldoutFile {
    pub domain: String,
    pub train_fraction: f64,
    pub train: Vec<String>,
    pub test: Vec<String>,
}

pub const HOLDOUT_FILE: &str = "holdout.json";

/// The in-domain ceiling: a class-stratified split of the one target domain, seeded by
/// the job's seed (so each seed holds out other windows); trains on one part, scores
/// the other, and records both parts' sample ids in `holdout.json`.
fn in_domain(dir: &Path, job: &JobFile) -> Result<OfflineMetrics, BenchError> {
    let (train_fraction, train, test) = in_domain_parts(job)?;
    let spec = &job.spec;
    let record = HoldoutFile {
        domain: spec.target.join(","),
        train_fraction,
        train: train.iter().map(|s| s.sample_id.clone()).collect(),
        test: test.iter().map(|s| s.sample_id.clone()).collect(),
    };
    let hp = dir.join(HOLDOUT_FILE);
    crate::util::write_atomic(&hp, &serde_json::to_vec_pretty(&record).expect("holdout serialises")).map_err(io(&hp))?;
    score(dir, job, train_on(job, &train)?, &test)
}

/// The two parts of an in-domain job's seeded split: its train fraction, the windows
/// trained on and those scored.
fn in_domain_parts(job: &JobFile) -> Result<(f64, Vec<crate::sample::Sample>, Vec<crate::sample::Sample>), BenchError> {
    let spec = &job.spec;
    let params = spec.in_domain.clone().ok_or_else(|| BenchError::Job("in-domain job without in_domain parameters".into()))?;
    let all = job.read_domains(&spec.target)?;
    let h = crate::nn::data::holdout_split(&all, params.train_fraction, &mut crate::algorithms::rng_for(spec.seed, "in-domain-split")).map_err(crate::model::ModelError::from)?;
    let pick = |idx: &[usize]| -> Vec<crate::sample::Sample> { idx.iter().map(|&i| all[i].clone()).collect() };
    Ok((params.train_fraction, pick(&h.train), pick(&h.test)))
}

/// `jobs/<key>/scored.csv`: every scored window with its tags ([`crate::strata`]).
pub const SCORED_FILE: &str = "scored.csv";

/// The interactive threshold of the job's suite, seconds.
fn interactive_margin(job: &JobFile) -> f64 {
    job.interactive_margin_s.unwrap_or(strata::DEFAULT_INTERACTIVE_MARGIN_S)
}

/// Re-scores a finished job whose result predates the strata or whose interactive
/// threshold changed, without training: an offline or in-domain job scores its own
/// saved model again for the strata (a model trained before the convergence rule is
/// diagnosed by it first; one on an early plateau is not re-scored but trained again,
/// which restarts it), a closed-loop job recounts its stored `pairs.jsonl`. Every other
/// field of the line stays as it was (scores, training record, wall time, attempts);
/// only the strata and the convergence diagnosis (`converged`, `plateau`,
/// `restarted`) are new. `None`: the job must run afresh (no saved model or pairs, or
/// the saved model no longer gets the line's correct windows).
fn rescore(dir: &Path, job: &JobFile) -> Result<Option<JobResult>, BenchError> {
    let old = read_result(dir)?;
    if old.status != Status::Ok || old.key != job.key {
        return Ok(None);
    }
    match (job.spec.kind, &old.offline, &old.closed_loop) {
        (JobKind::Offline | JobKind::InDomain, Some(o), _) => Ok(rescore_offline(dir, job, o)?.map(|m| JobResult { offline: Some(m), ..old.clone() })),
        (JobKind::ClosedLoop, _, Some(c)) => Ok(rescore_closed_loop(dir, job, c)?.map(|m| JobResult { closed_loop: Some(m), ..old.clone() })),
        _ => Ok(None),
    }
}

fn rescore_offline(dir: &Path, job: &JobFile, old: &OfflineMetrics) -> Result<Option<OfflineMetrics>, BenchError> {
    let spec = &job.spec;
    let model_dir = dir.join(MODEL_DIR);
    if !model_dir.join(crate::model::store::CONFIG_FILE).is_file() {
        return Ok(None);
    }
    let mut model = crate::model::TrainedModel::load(&model_dir)?;
    let (train, target) = match spec.kind {
        JobKind::InDomain => {
            let (_, train, test) = in_domain_parts(job)?;
            (train, test)
        }
        _ => (job.read_domains(&spec.source)?, job.read_domains(&spec.target)?),
    };
    let c = model.config.clone();
    if c.converged.is_some() && c.plateau.is_none() && c.restart.is_none() {
        // Trained before the convergence rule: its validation split is rebuilt as
        // training built it (`model::train`) for the class prior.
        let data = crate::nn::data::TrainData::from_samples(&train, &c.source_domains, c.options.val_fraction, &mut crate::algorithms::rng_for(c.seed, "split")).map_err(crate::model::ModelError::from)?;
        let plateau = crate::model::train::early_plateau(c.best_epoch, c.best_val_acc, crate::model::train::majority_share(&data.val));
        if plateau == Some(true) {
            return Ok(None);
        }
        model.config.plateau = plateau;
        model.config.converged = Some(crate::model::train::is_converged(c.stopped_early, c.epochs_run, plateau));
        model.save(&model_dir)?;
    }
    let fresh = metrics(dir, job, model, &target)?;
    let Some(strata) = fresh.strata else { return Ok(None) };
    let correct: usize = strata.bins.iter().map(|b| b.correct).sum();
    if strata.total() != old.n || correct != (old.accuracy * old.n as f64).round() as usize {
        return Ok(None);
    }
    Ok(Some(OfflineMetrics { strata: Some(strata), converged: fresh.converged, plateau: fresh.plateau, restarted: fresh.restarted, ..old.clone() }))
}

/// The stored pair records of a closed-loop job, all targets.
fn stored_pairs(dir: &Path, job: &JobFile) -> Result<Vec<crate::stream::metrics::PairRecord>, BenchError> {
    let mut records = Vec::new();
    for t in &job.spec.target {
        let p = dir.join("stream").join(t).join("pairs.jsonl");
        let text = std::fs::read_to_string(&p).map_err(io(&p))?;
        for l in text.lines() {
            records.push(serde_json::from_str::<crate::stream::metrics::PairRecord>(l).map_err(|e| BenchError::Job(format!("{}: {e}", p.display())))?);
        }
    }
    Ok(records)
}

fn rescore_closed_loop(dir: &Path, job: &JobFile, old: &ClosedLoopMetrics) -> Result<Option<ClosedLoopMetrics>, BenchError> {
    let Ok(records) = stored_pairs(dir, job) else { return Ok(None) };
    // Records streamed before the trigger tags existed: stream again.
    if records.iter().any(|r| r.offline_trigger_s.is_some() && r.trigger_margin_s.is_none()) {
        return Ok(None);
    }
    let trigger_strata = crate::stream::metrics::trigger_strata(&job.spec.method, &records, interactive_margin(job));
    Ok(Some(ClosedLoopMetrics { trigger_strata: Some(trigger_strata), ..old.clone() }))
}

/// Saves `model` to `model/` and scores it on `target` (its training report carries the
/// `converged` and `degenerate` diagnoses).
fn score(dir: &Path, job: &JobFile, model: crate::model::TrainedModel, target: &[crate::sample::Sample]) -> Result<OfflineMetrics, BenchError> {
    model.save(&dir.join(MODEL_DIR))?;
    metrics(dir, job, model, target)
}

/// Scores `model` on `target`, with every window tagged (written to `scored.csv`) and
/// counted per margin stratum.
fn metrics(dir: &Path, job: &JobFile, model: crate::model::TrainedModel, target: &[crate::sample::Sample]) -> Result<OfflineMetrics, BenchError> {
    let report = model.evaluate(target)?;
    if !report.accuracy.is_finite() {
        return Err(BenchError::Job(format!("target accuracy is not finite ({})", report.accuracy)));
    }
    let windows: Vec<crate::nn::normalizer::Window> = target.iter().map(|s| s.features()).collect();
    let p = model.predict_proba(&windows)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let csv_err = |e: csv::Error| BenchError::Job(format!("{SCORED_FILE}: {e}"));
    w.write_record(["sample_id", "domain", "label", "margin_s", "cv_correct", "correct", "p_pass"]).map_err(csv_err)?;
    let mut tagged = Vec::with_capacity(target.len());
    for ((s, win), p) in target.iter().zip(&windows).zip(&p) {
        let y = s.label.class();
        let t = strata::tag(win, y == 1);
        // The evaluator's decision (`TrainedModel::evaluate`).
        let ok = usize::from(p[1] > p[0]) == y;
        w.write_record([s.sample_id.clone(), s.domain.clone(), if y == 1 { "pass" } else { "yield" }.to_string(), t.margin_s.to_string(), t.cv_correct.to_string(), ok.to_string(), p[1].to_string()]).map_err(csv_err)?;
        tagged.push((t, ok));
    }
    let sp = dir.join(SCORED_FILE);
    crate::util::write_atomic(&sp, &w.into_inner().map_err(|e| BenchError::Job(format!("{SCORED_FILE}: {e}")))?).map_err(io(&sp))?;
    let strata = Strata::count(tagged, interactive_margin(job));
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
        converged: c.converged,
        plateau: c.plateau,
        restarted: c.converged.map(|_| c.restart.is_some()),
        degenerate: c.degenerate,
        train_s: c.wall_time_s,
        model_from: None,
        strata: Some(strata),
    })
}

/// Streams the model on each target domain: the offline twin's saved model when that
/// job is done (training is deterministic, so it is the model this job would train),
/// else that of the job that trains it for several targets (`model_from`) when done,
/// else one trained here.
fn closed_loop(dir: &Path, job: &JobFile) -> Result<ClosedLoopMetrics, BenchError> {
    let spec = &job.spec;
    let params = spec.closed_loop.clone().ok_or_else(|| BenchError::Job("closed-loop job without closed_loop parameters".into()))?;
    let (Some(scenario), Some(nets_root)) = (&job.scenario, &job.nets_root) else {
        return Err(BenchError::Job("closed-loop job file names no scenario or nets root".into()));
    };
    let twin = dir.parent().map(|jobs| jobs.join(spec.offline_twin_key()));
    let from_twin = twin.as_ref().is_some_and(|t| is_done(t));
    let model = match (&twin, from_twin) {
        (Some(t), true) => Some(crate::model::TrainedModel::load(&t.join(MODEL_DIR))?),
        _ => shared_model(dir, job)?.map(|(m, _, _)| m),
    };
    let from_twin = model.is_some();
    let model = match model {
        Some(m) => m,
        None => {
            let m = train_model(job)?;
            m.save(&dir.join(MODEL_DIR))?;
            m
        }
    };
    let suite = crate::scenario::load(scenario)?;
    let preset = suite.preset(&spec.preset)?.clone();
    let mut predictors: Vec<Box<dyn crate::stream::Predictor>> = vec![Box::new(crate::stream::ModelPredictor { name: spec.method.clone(), model })];
    let opts = crate::stream::StreamOptions { duration_s: params.duration_s, react: params.react, record_windows: false, sumo_ssm: false, policy: Default::default() };
    let mut react: Option<ReactMetrics> = None;
    for t in &spec.target {
        let net_dir = crate::netgen::domain_dir(nets_root, &suite.name, t);
        let out = dir.join("stream").join(t);
        let s = crate::stream::run(&net_dir, &out, &preset, &mut predictors, &opts).map_err(|e| BenchError::Job(format!("streaming {t}: {e}")))?;
        if let [d, r, ..] = s.modes.as_slice() {
            let acc = react.get_or_insert(ReactMetrics {
                collision_vehicles: 0,
                ttc_below_1_5_s: 0,
                default_collision_vehicles: 0,
                default_ttc_below_1_5_s: 0,
                mean_time_loss_s: r.mean_time_loss_s,
                default_mean_time_loss_s: d.mean_time_loss_s,
                controllers: Default::default(),
            });
            acc.collision_vehicles += r.collision_vehicles;
            acc.ttc_below_1_5_s += r.ttc_below_1_5_s;
            acc.default_collision_vehicles += d.collision_vehicles;
            acc.default_ttc_below_1_5_s += d.ttc_below_1_5_s;
            for o in &s.modes {
                // The method's own predictor is named after it.
                let name = if o.controller == spec.method { spec.method.clone() } else { o.controller.clone() };
                acc.controllers.entry(name).or_default().add(o);
            }
        }
    }
    let records = stored_pairs(dir, job)?;
    let m = crate::stream::metrics::compute(&spec.method, &records);
    if m.pairs == 0 {
        return Err(BenchError::Job(format!("no pair resolved on {} in {} s", spec.target.join(","), params.duration_s)));
    }
    Ok(ClosedLoopMetrics {
        accuracy: m.accuracy,
        trigger_accuracy: m.trigger_accuracy,
        trigger_pairs: m.trigger_pairs,
        trigger_strata: Some(crate::stream::metrics::trigger_strata(&spec.method, &records, interactive_margin(job))),
        first_prediction_accuracy: m.first_prediction_accuracy,
        final_accuracy: m.final_accuracy,
        mean_stable_correct_horizon_s: m.mean_stable_correct_horizon_s,
        mean_flips: m.mean_flips,
        brier: m.brier,
        ece: m.ece,
        pairs: m.pairs,
        predictions: m.predictions,
        by_horizon: m.by_horizon.iter().map(|b| b.accuracy).collect(),
        by_horizon_pairs: m.by_horizon.iter().map(|b| b.pair_accuracy).collect(),
        react,
        model_from_twin: from_twin,
    })
}
