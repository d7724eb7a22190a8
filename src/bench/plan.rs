//! Jobs of a benchmark grid and the plan file that lists them.
//!
//! A job is one training-and-scoring run: one split, one method, one seed. Its
//! parameters ([`JobSpec`]) are written as canonical JSON (fields in declaration
//! order, maps sorted); the first 16 hex digits of their SHA-256 are the job's *key*
//! and the name of its directory `jobs/<key>/`. Changing any parameter (including the
//! content of the dataset domains it reads, a default hyperparameter of the method or
//! the method's registry `version`) gives a new key, so an old result is never
//! mistaken for a new one; an unchanged job is never run twice.
use super::config::{BenchConfig, SplitSpec, SweepInfo, TsneSpec};
use crate::algorithms::{self, AlgorithmEntry};
use crate::model::TrainOptions;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a job does. Each kind has its own worker code path and result fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    /// Train on the source domains' recorded windows, score the target domains'.
    Offline,
    /// The same model (the offline twin's, or trained identically), streamed on each
    /// target domain in SUMO with the predictor in the loop.
    ClosedLoop,
    /// The in-domain ceiling: train on a seeded held-out split of the one target
    /// domain, score the rest (`source == target`, see [`InDomainParams`]).
    InDomain,
}

/// Parameters of an in-domain job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InDomainParams {
    /// Share of each class of the domain trained on; the rest is scored.
    pub train_fraction: f64,
}

/// Parameters of a closed-loop job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopParams {
    pub duration_s: f64,
    pub react: bool,
    /// Version of the closed-loop measures ([`CLOSED_LOOP_VERSION`]): bumping it reruns
    /// closed-loop jobs whose results mean something else now.
    #[serde(default)]
    pub version: u32,
}

/// 2: safety from the observed tracks (`stream::ssm`), the fair reactive vehicle, the
/// oracle and the trigger-moment scores. 3: the pair records carry the cv-tta margin
/// tags of their trigger window (`strata`), for the trigger scores per stratum.
pub const CLOSED_LOOP_VERSION: u32 = 3;

/// Everything that determines a job's result (hashed into its key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobSpec {
    pub kind: JobKind,
    pub suite: String,
    /// Split label (`FT-1,FT-2 / FT-3`).
    pub split: String,
    pub source: Vec<String>,
    pub target: Vec<String>,
    pub method: String,
    /// The method's resolved hyperparameters: its registry defaults with the
    /// benchmark's overrides applied (so a changed default changes the key).
    pub hparams: serde_json::Map<String, serde_json::Value>,
    /// The method's registry `version` (bumped when its results can change; empty in
    /// plans written before it existed).
    #[serde(default)]
    pub algorithm_version: String,
    /// Position of the seed in the benchmark's seed list (tables average over these).
    pub seed_index: u64,
    /// Training seed, derived from the suite seed and `seed_index`.
    pub seed: u64,
    pub options: TrainOptions,
    /// Extraction preset the datasets were made with.
    pub preset: String,
    /// SHA-256 of the dataset files of every domain the job reads, by domain.
    pub data: BTreeMap<String, String>,
    /// Closed-loop jobs only (absent from offline specs, so their keys are unchanged).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<ClosedLoopParams>,
    /// In-domain jobs only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub in_domain: Option<InDomainParams>,
}

/// What identifies a method's implementation in a job key: its defaults with
/// `overrides` applied, and its registry version.
pub fn method_identity(entry: &AlgorithmEntry, overrides: &serde_json::Map<String, serde_json::Value>) -> (serde_json::Map<String, serde_json::Value>, String) {
    let resolved = match entry.resolve_hparams(overrides) {
        serde_json::Value::Object(m) => m,
        // Defaults that are not a table (none are): keep the overrides.
        _ => overrides.clone(),
    };
    (resolved, entry.version.to_string())
}

impl JobSpec {
    /// 16 hex digits of the SHA-256 of the canonical JSON.
    pub fn key(&self) -> String {
        let json = serde_json::to_vec(self).expect("job spec serialises");
        crate::util::sha256_hex(&json)[..16].to_string()
    }

    /// Key of the offline job that trains the same model.
    pub fn offline_twin_key(&self) -> String {
        JobSpec { kind: JobKind::Offline, closed_loop: None, ..self.clone() }.key()
    }

    /// What the model this job trains depends on, hashed like a job key: the method,
    /// its resolved hyperparameters and version, the training seed and loop options,
    /// the source domains (in order) and their dataset hashes. Nothing of the target:
    /// training reads the source windows only (`model::train`: the normaliser and the
    /// validation split are the sources', every generator is derived from the seed), so
    /// offline and closed-loop jobs with the same model key train the same model.
    /// `None` for in-domain jobs (they train on a part of their target).
    pub fn model_key(&self) -> Option<String> {
        if self.kind == JobKind::InDomain {
            return None;
        }
        let identity = ModelIdentity {
            suite: &self.suite,
            source: &self.source,
            method: &self.method,
            hparams: &self.hparams,
            algorithm_version: &self.algorithm_version,
            seed: self.seed,
            options: &self.options,
            preset: &self.preset,
            data: self.source.iter().map(|d| (d.as_str(), self.data.get(d).map(String::as_str).unwrap_or_default())).collect(),
        };
        let json = serde_json::to_vec(&identity).expect("model identity serialises");
        Some(crate::util::sha256_hex(&json)[..16].to_string())
    }
}

/// The parameters a trained model depends on (see [`JobSpec::model_key`]).
#[derive(Serialize)]
struct ModelIdentity<'a> {
    suite: &'a str,
    source: &'a [String],
    method: &'a str,
    hparams: &'a serde_json::Map<String, serde_json::Value>,
    algorithm_version: &'a str,
    seed: u64,
    options: &'a TrainOptions,
    preset: &'a str,
    data: BTreeMap<&'a str, &'a str>,
}

/// Jobs whose model another job trains: job key -> the key of the first offline job
/// in plan order with the same model key ([`JobSpec::model_key`]), for every other
/// offline job of that model and for every closed-loop job whose model an offline job
/// trains. A model is thus trained once per (sources, method, seed, hyperparameters)
/// and scored on every target that uses it.
pub fn model_sources(jobs: &[PlannedJob]) -> BTreeMap<String, String> {
    let mut first: BTreeMap<String, String> = BTreeMap::new();
    for j in jobs.iter().filter(|j| j.spec.kind == JobKind::Offline) {
        if let Some(m) = j.spec.model_key() {
            first.entry(m).or_insert_with(|| j.key.clone());
        }
    }
    jobs.iter()
        .filter_map(|j| {
            let trainer = first.get(&j.spec.model_key()?)?;
            (trainer != &j.key).then(|| (j.key.clone(), trainer.clone()))
        })
        .collect()
}

/// `jobs/<key>/job.json`: the spec plus where to find the data (not hashed, so a
/// moved dataset directory does not invalidate results).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JobFile {
    pub key: String,
    pub spec: JobSpec,
    pub data_dir: PathBuf,
    /// The scenario file and the root of the built nets (closed-loop jobs stream the
    /// target domains' nets).
    #[serde(default)]
    pub scenario: Option<PathBuf>,
    #[serde(default)]
    pub nets_root: Option<PathBuf>,
    /// Recorded domains the job reads, with their directories (absolute); the other
    /// domains are `data_dir/<name>`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub recorded: BTreeMap<String, PathBuf>,
    /// The job that trains this job's model when it is another one
    /// ([`model_sources`]): its saved model is used once that job is done (not hashed:
    /// the model is the same either way).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_from: Option<String>,
    /// The suite's interactive threshold (`[benchmark] interactive_margin_s`, seconds;
    /// not hashed: changing it re-scores finished jobs without training them again).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interactive_margin_s: Option<f64>,
}

impl JobFile {
    /// Samples of `domains`, in the order given (recorded ones relabelled with their
    /// suite name).
    pub fn read_domains(&self, domains: &[String]) -> Result<Vec<crate::sample::Sample>, crate::dataset::DatasetError> {
        super::data::read_domains(&self.data_dir, &self.recorded, domains)
    }
}

/// `bench.json`: what the grid is, for `collect` (which needs nothing else).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Plan {
    pub crate_version: String,
    pub suite: String,
    /// The scenario file as given when relative, else relative to the output directory.
    pub scenario: PathBuf,
    pub preset: String,
    pub config: BenchConfig,
    pub sweep: Option<SweepInfo>,
    /// Dataset directory the jobs read (in `bench.json`: relative to the output
    /// directory; [`crate::bench::read_plan`] resolves it).
    pub data_dir: PathBuf,
    /// Recorded domains of the grid and their directories (in `bench.json`: relative
    /// to the output directory; [`crate::bench::read_plan`] resolves them).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub recorded: BTreeMap<String, PathBuf>,
    pub jobs: Vec<PlannedJob>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlannedJob {
    pub key: String,
    pub spec: JobSpec,
}

impl Plan {
    pub fn splits(&self) -> &[SplitSpec] {
        &self.config.splits
    }
    pub fn tsne(&self) -> &TsneSpec {
        &self.config.tsne
    }
    /// Samples of `domains` (recorded ones from their own directories).
    pub fn read_domains(&self, domains: &[String]) -> Result<Vec<crate::sample::Sample>, crate::dataset::DatasetError> {
        super::data::read_domains(&self.data_dir, &self.recorded, domains)
    }
    /// Whether `domain` is a recorded domain.
    pub fn is_recorded(&self, domain: &str) -> bool {
        self.recorded.contains_key(domain) || self.config.is_recorded(domain)
    }
}

pub const PLAN_FILE: &str = "bench.json";
pub const RESULTS_FILE: &str = "results.jsonl";
pub const JOBS_DIR: &str = "jobs";
pub const JOB_FILE: &str = "job.json";
pub const RESULT_FILE: &str = "result.json";
pub const DONE_FILE: &str = "done";
pub const MODEL_DIR: &str = "model";

pub fn job_dir(out: &Path, key: &str) -> PathBuf {
    out.join(JOBS_DIR).join(key)
}

/// Training seed of seed index `i` in a suite.
pub fn training_seed(suite_seed: u64, i: u64) -> u64 {
    crate::util::derive_seed(suite_seed, &format!("bench-seed-{i}"))
}

/// Split label of the in-domain jobs of `target`.
pub fn in_domain_label(target: &str) -> String {
    format!("in-domain {target}")
}

/// Every job of the grid, split by split, method by method (registry order), seed by
/// seed; then the in-domain jobs, target by target; then the closed-loop jobs.
/// `fingerprints` gives each domain's dataset hash.
pub fn jobs(suite: &str, suite_seed: u64, cfg: &BenchConfig, fingerprints: &BTreeMap<String, String>) -> Vec<PlannedJob> {
    let identity = |m: &str| method_identity(algorithms::find(m).expect("benchmark methods are registered"), cfg.hparams.get(m).unwrap_or(&serde_json::Map::new()));
    let fingerprint = |ds: &[&String]| -> BTreeMap<String, String> { ds.iter().map(|d| (d.to_string(), fingerprints.get(*d).cloned().unwrap_or_default())).collect() };
    let mut out = Vec::new();
    let mut push = |split: String, source: &[String], target: &[String], m: &str, in_domain: Option<InDomainParams>| {
        let (hparams, version) = identity(m);
        let data = fingerprint(&source.iter().chain(target).collect::<Vec<_>>());
        for &i in &cfg.seeds {
            let spec = JobSpec {
                kind: if in_domain.is_some() { JobKind::InDomain } else { JobKind::Offline },
                suite: suite.to_string(),
                split: split.clone(),
                source: source.to_vec(),
                target: target.to_vec(),
                method: m.to_string(),
                hparams: hparams.clone(),
                algorithm_version: version.clone(),
                seed_index: i,
                seed: training_seed(suite_seed, i),
                options: cfg.options.clone(),
                preset: cfg.preset.clone(),
                data: data.clone(),
                closed_loop: None,
                in_domain: in_domain.clone(),
            };
            out.push(PlannedJob { key: spec.key(), spec });
        }
    };
    for s in &cfg.splits {
        for m in &cfg.methods {
            push(s.name.clone(), &s.source, &s.target, m, None);
        }
    }
    if let Some(d) = &cfg.in_domain {
        for t in &d.targets {
            for m in &d.methods {
                let one = [t.clone()];
                push(in_domain_label(t), &one, &one, m, Some(InDomainParams { train_fraction: d.train_fraction }));
            }
        }
    }
    // Closed-loop jobs last, so that their offline twins usually finish first and
    // lend them their models.
    if let Some(cl) = &cfg.closed_loop {
        // No closed loop on a recorded target: there is no simulator to stream on.
        let offline: Vec<PlannedJob> = out
            .iter()
            .filter(|j| j.spec.kind == JobKind::Offline && cl.methods.contains(&j.spec.method) && !cl.skipped_splits.contains(&j.spec.split))
            .cloned()
            .collect();
        for j in offline {
            let spec = JobSpec { kind: JobKind::ClosedLoop, closed_loop: Some(ClosedLoopParams { duration_s: cl.duration_s, react: cl.react, version: CLOSED_LOOP_VERSION }), ..j.spec };
            out.push(PlannedJob { key: spec.key(), spec });
        }
    }
    out
}
