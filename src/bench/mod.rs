//! Benchmark grids (DomainBed's sweep shape): a suite's `[benchmark]` section names
//! splits x methods x seeds; every job gets a directory keyed by a hash of its
//! parameters, runs in a worker process, leaves a `done` marker and one line in
//! `results.jsonl`; `report::collect` turns those lines into tables and plots.
//!
//! Layout of an output directory (`results/<suite>/`):
//! - `bench.json`: the plan ([`plan::Plan`]): the resolved section and every job;
//! - `results.jsonl`: one [`job::JobResult`] per line, appended as jobs finish (the
//!   last line of a key wins), and rewritten at the end of a run as one line per key,
//!   sorted by key, so that a rerun of a finished grid leaves it byte-identical;
//! - `jobs/<key>/`: `job.json`, `attempt-N.log`, `model/`, `result.json`, `done`;
//! - `README.md`, `tables/`, `plots/`: written by `collect`.
//!
//! Resuming: a job whose `done` marker exists is never run again (its result is
//! re-appended if a kill lost the line); anything else runs. Datasets live outside
//! (`results/datasets/<suite>-<preset>/` by default) and are re-simulated only when
//! their `domain.json` records other parameters.
pub mod config;
pub mod data;
pub mod job;
pub mod plan;
pub mod runner;
pub mod slurm;

pub use config::{BenchConfig, ConfigError, SplitKind, SplitSpec};
pub use job::{JobResult, Status};
pub use plan::{JobKind, JobSpec, Plan};

use plan::{JobFile, PlannedJob, JOB_FILE, PLAN_FILE, RESULTS_FILE};
use std::collections::{BTreeMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("{path}: {msg}")]
    Io { path: PathBuf, msg: String },
    #[error("simulation: {0}")]
    Simulation(String),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    #[error("job: {0}")]
    Job(String),
    #[error("slurm: {0}")]
    Slurm(String),
    #[error(transparent)]
    Lock(#[from] crate::dirlock::LockError),
    #[error("interrupted: {done} of {total} jobs are done; run the same command again to resume")]
    Interrupted { done: usize, total: usize },
    #[error("interrupted while simulating the datasets: {}; run the same command again to resume", sim_progress(.simulated, .total))]
    InterruptedSimulating { simulated: Vec<String>, total: usize },
    #[error("the dataset of domain {domain} is unusable, so no job was run: {msg} (delete {} to simulate it again)", .dir.display())]
    BadDataset { domain: String, dir: PathBuf, msg: String },
}

/// Stopping a running benchmark (from a Ctrl-C or SIGTERM handler): no new work
/// starts, running workers are ended, finished work stays. The one stop flag of every
/// worker pool.
pub use crate::worker::{request_stop, stop_requested};

fn sim_progress(simulated: &[String], total: &usize) -> String {
    match simulated.len() {
        0 => format!("none of {total} domain(s) finished"),
        n => format!("{n} of {total} domain(s) finished ({})", simulated.join(", ")),
    }
}

/// How to run a benchmark.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RunOptions {
    pub scenario: PathBuf,
    pub out: PathBuf,
    /// Extraction preset (`None`: the section's, else `quick`).
    pub preset: Option<String>,
    /// Training preset (`None`: the section's, else `quick`).
    pub train_preset: Option<String>,
    /// Simulate into `data_dir` even when it holds another preset's data.
    pub force: bool,
    /// Processes at once, simulation and training alike.
    pub workers: usize,
    /// Dataset directory (`None`: `results/datasets/<suite>-<preset>`).
    pub data_dir: Option<PathBuf>,
    /// Root of the built SUMO nets.
    pub nets_root: PathBuf,
    /// The `ctsdg-sim` binary (for worker processes).
    pub exe: PathBuf,
}

/// What a benchmark run reports while it works.
#[derive(Debug)]
pub enum BenchEvent<'a> {
    /// Domains to simulate (the others are current), with what and where.
    Simulating { domains: &'a [String], preset: &'a str, spec: &'a crate::scenario::Preset, data_dir: &'a Path },
    Sim { domain: &'a str, msg: &'a crate::dataset::generate::WorkerMsg },
    /// A line of progress importing a `[[recorded]]` entry's raw inputs.
    Importing { line: &'a str },
    /// The grid: jobs in total and already done before this run.
    Planned { total: usize, done: usize },
    Pool(runner::PoolEvent<'a>),
}

/// Counts of a finished run.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    pub total: usize,
    /// Done before this run started.
    pub skipped: usize,
    pub ran_ok: usize,
    pub failed: usize,
    pub wall_s: f64,
    pub plan: PathBuf,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |e| BenchError::Io { path: path.to_path_buf(), msg: e.to_string() }
}

/// The append-only results file.
pub struct ResultsLog {
    path: PathBuf,
    file: std::fs::File,
}

impl ResultsLog {
    /// Opens `path` for appending, first cutting a partial last line a kill may have
    /// left.
    pub fn open(path: &Path) -> Result<ResultsLog, BenchError> {
        if let Ok(bytes) = std::fs::read(path) {
            if !bytes.is_empty() && *bytes.last().unwrap() != b'\n' {
                let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
                let f = std::fs::OpenOptions::new().write(true).open(path).map_err(io(path))?;
                f.set_len(keep as u64).map_err(io(path))?;
            }
        }
        let file = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(io(path))?;
        Ok(ResultsLog { path: path.to_path_buf(), file })
    }

    /// Appends one line and syncs it to disk.
    pub fn append(&mut self, r: &JobResult) -> Result<(), BenchError> {
        let mut line = serde_json::to_string(r).expect("result serialises");
        line.push('\n');
        self.file.write_all(line.as_bytes()).map_err(io(&self.path))?;
        self.file.sync_data().map_err(io(&self.path))
    }
}

/// Every parseable line of a results file, in order (unparseable lines, such as a
/// line cut by a kill, are skipped).
pub fn read_results(path: &Path) -> Result<Vec<JobResult>, BenchError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(path)(e)),
    };
    Ok(text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect())
}

/// The latest line of each key.
pub fn latest_results(lines: Vec<JobResult>) -> BTreeMap<String, JobResult> {
    let mut out = BTreeMap::new();
    for r in lines {
        out.insert(r.key.clone(), r);
    }
    out
}

/// Rewrites a results file as its latest line per key, sorted by key (atomically).
pub fn compact_results(path: &Path) -> Result<(), BenchError> {
    let latest = latest_results(read_results(path)?);
    let mut text = String::new();
    for r in latest.values() {
        text += &serde_json::to_string(r).expect("result serialises");
        text.push('\n');
    }
    if std::fs::read(path).ok().as_deref() == Some(text.as_bytes()) {
        return Ok(());
    }
    crate::util::write_atomic(path, text.as_bytes()).map_err(io(path))
}

/// Reads `bench.json` of an output directory. Its `data_dir` is stored relative to the
/// output directory; the plan returned holds it resolved (`out/../datasets/x`).
pub fn read_plan(out: &Path) -> Result<Plan, BenchError> {
    let p = out.join(PLAN_FILE);
    let bytes = std::fs::read(&p).map_err(io(&p))?;
    let mut plan: Plan = serde_json::from_slice(&bytes).map_err(|e| BenchError::Io { path: p, msg: format!("not a benchmark plan: {e}") })?;
    plan.data_dir = out.join(&plan.data_dir);
    config::infer_split_kinds(&mut plan.config.splits);
    for dir in plan.recorded.values_mut() {
        *dir = out.join(&*dir);
    }
    Ok(plan)
}

/// A grid ready to run: datasets current, `bench.json` and the pending jobs' `job.json`
/// written.
#[derive(Debug)]
pub struct Prepared {
    pub jobs: Vec<PlannedJob>,
    /// Jobs to run, in plan order, each with its directory and `job.json`.
    pub pending: Vec<runner::Pending>,
    /// Jobs done before (their `done` marker exists).
    pub skipped: usize,
    /// Lines the results log should hold and may not, in plan order: done jobs' results
    /// (a kill may have lost the line) and the failures of jobs whose dataset failed.
    pub to_record: Vec<JobResult>,
    /// How many of `to_record` are such failures.
    pub failed_now: usize,
    pub plan_path: PathBuf,
}

/// Steps 1 to 3 of a run: datasets (simulated in worker processes when stale), the
/// plan (`bench.json`) and the job directories of the jobs not done. Writes nothing to
/// `results.jsonl` (see [`Prepared::to_record`]).
pub fn prepare(opts: &RunOptions, mut on_event: impl FnMut(BenchEvent)) -> Result<Prepared, BenchError> {
    let suite = crate::scenario::load(&opts.scenario)?;
    let cfg = BenchConfig::load_presets(&suite, opts.preset.as_deref(), opts.train_preset.as_deref())?;
    let sweep = config::sweep_info(&suite)?;
    let preset = suite.preset(&cfg.preset)?.clone();
    let data_dir = opts.data_dir.clone().unwrap_or_else(|| PathBuf::from(format!("results/datasets/{}-{}", suite.name, cfg.preset)));
    std::fs::create_dir_all(&opts.out).map_err(io(&opts.out))?;

    // 1. Datasets: recorded ones read where they are (checked first, before any
    // simulation), simulated ones made when stale (simulation workers get all the
    // cores; training waits for them).
    // Recorded entries with raw inputs are imported first, like a domain is simulated.
    data::import_recorded(&suite, &cfg.recorded_used(&suite), &preset, &data_dir, |line| on_event(BenchEvent::Importing { line }))?;
    let rec_domains = data::check_recorded(&suite, &cfg.recorded_used(&suite), &data_dir)?;
    let domains = cfg.domains_used(&suite);
    let stale: Vec<String> = domains.iter().filter(|d| !crate::dataset::fresh::is_current(&data_dir, &suite, d, &cfg.preset, &preset)).map(|d| d.name.clone()).collect();
    if !stale.is_empty() {
        let names: Vec<&str> = stale.iter().map(String::as_str).collect();
        crate::dataset::fresh::check_not_foreign(&data_dir, &suite.name, &names, &cfg.preset, opts.force)?;
        on_event(BenchEvent::Simulating { domains: &stale, preset: &cfg.preset, spec: &preset, data_dir: &data_dir });
    }
    let status = data::ensure(&opts.exe, &suite, &domains, &cfg.preset, &preset, &data_dir, &opts.nets_root, opts.workers, |d, m| {
        on_event(BenchEvent::Sim { domain: d, msg: m })
    })?;
    if stop_requested() {
        return Err(BenchError::InterruptedSimulating { simulated: status.simulated.clone(), total: stale.len() });
    }
    // Every dataset is read once here, so that a damaged one (a NaN, a cut file) is
    // one error before any job, not the same error from every job that reads it.
    for d in &domains {
        if status.failed.contains_key(&d.name) {
            continue;
        }
        let dir = data_dir.join(&d.name);
        crate::dataset::read_domain(&dir).map_err(|e| BenchError::BadDataset { domain: d.name.clone(), dir: dir.clone(), msg: e.to_string() })?;
    }

    // 2. The plan.
    let mut fingerprints = status.fingerprints.clone();
    fingerprints.extend(rec_domains.iter().map(|(d, r)| (d.clone(), r.fingerprint.clone())));
    let jobs = plan::jobs(&suite.name, suite.seed, &cfg, &fingerprints);
    let abs_data = std::fs::canonicalize(&data_dir).unwrap_or(data_dir.clone());
    // bench.json is committed: no absolute path of this machine in it.
    let rel_data = crate::util::relative_path(&data_dir, &opts.out).unwrap_or(abs_data.clone());
    // The scenario as typed when relative (as the README quotes the command), else
    // relative to the output directory like the data.
    let scenario = match opts.scenario.is_absolute() {
        true => crate::util::relative_path(&opts.scenario, &opts.out).unwrap_or(opts.scenario.clone()),
        false => opts.scenario.clone(),
    };
    let the_plan = Plan {
        crate_version: env!("CARGO_PKG_VERSION").to_string(),
        suite: suite.name.clone(),
        scenario,
        preset: cfg.preset.clone(),
        config: cfg.clone(),
        sweep,
        data_dir: rel_data,
        recorded: rec_domains.iter().map(|(d, r)| (d.clone(), crate::util::relative_path(&r.dir, &opts.out).unwrap_or(r.dir.clone()))).collect(),
        jobs: jobs.clone(),
    };
    let plan_path = opts.out.join(PLAN_FILE);
    crate::util::write_atomic(&plan_path, &serde_json::to_vec_pretty(&the_plan).expect("plan serialises")).map_err(io(&plan_path))?;

    // 3. Resume: done jobs are skipped (and their line restored if a kill lost it).
    let results_path = opts.out.join(RESULTS_FILE);
    let recorded: HashSet<String> =
        read_results(&results_path)?.into_iter().filter(|r| r.status == Status::Ok).map(|r| r.key).collect();
    let mut pending = Vec::new();
    let mut to_record = Vec::new();
    let mut skipped = 0;
    let mut failed_now = 0;
    let model_sources = plan::model_sources(&jobs);
    for PlannedJob { key, spec } in &jobs {
        let dir = plan::job_dir(&opts.out, key);
        // A done job whose result predates the strata (or another interactive
        // threshold) runs again as a re-score (`job::run`), without training.
        let stale = job::is_done(&dir) && job::read_result(&dir).is_ok_and(|r| job::needs_rescore(&r, cfg.interactive_margin_s));
        if job::is_done(&dir) && !stale {
            skipped += 1;
            if !recorded.contains(key) {
                to_record.push(job::read_result(&dir)?);
            }
            continue;
        }
        // A domain whose simulation failed fails its jobs, recorded like any failure.
        if let Some((d, e)) = spec.source.iter().chain(&spec.target).find_map(|d| status.failed.get(d).map(|e| (d, e))) {
            failed_now += 1;
            to_record.push(JobResult {
                key: key.clone(),
                kind: spec.kind,
                split: spec.split.clone(),
                method: spec.method.clone(),
                seed_index: spec.seed_index,
                status: Status::Failed,
                error: Some(format!("dataset of domain {d} failed: {e}")),
                attempts: runner::MAX_ATTEMPTS,
                wall_s: 0.0,
                offline: None,
                closed_loop: None,
            });
            continue;
        }
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let jf = JobFile {
            key: key.clone(),
            spec: spec.clone(),
            data_dir: abs_data.clone(),
            scenario: Some(std::fs::canonicalize(&opts.scenario).unwrap_or(opts.scenario.clone())),
            nets_root: Some(std::fs::canonicalize(&opts.nets_root).unwrap_or(opts.nets_root.clone())),
            recorded: spec.source.iter().chain(&spec.target).filter_map(|d| rec_domains.get(d).map(|r| (d.clone(), r.dir.clone()))).collect(),
            model_from: model_sources.get(key).cloned(),
            interactive_margin_s: Some(cfg.interactive_margin_s),
        };
        let jp = dir.join(JOB_FILE);
        crate::util::write_atomic(&jp, &serde_json::to_vec_pretty(&jf).expect("job serialises")).map_err(io(&jp))?;
        pending.push(runner::Pending { key: key.clone(), dir, label: format!("{} {} seed {}", spec.split, spec.method, spec.seed_index), model_from: jf.model_from.clone() });
    }
    Ok(Prepared { jobs, pending, skipped, to_record, failed_now, plan_path })
}

/// Runs (or resumes) a benchmark: datasets, then every job not yet done. Tables are
/// left to `report::collect`.
pub fn run(opts: &RunOptions, mut on_event: impl FnMut(BenchEvent)) -> Result<RunSummary, BenchError> {
    let t0 = std::time::Instant::now();
    let p = prepare(opts, &mut on_event)?;
    let results_path = opts.out.join(RESULTS_FILE);
    let mut log = ResultsLog::open(&results_path)?;
    for r in &p.to_record {
        log.append(r)?;
    }
    on_event(BenchEvent::Planned { total: p.jobs.len(), done: p.skipped });

    // 4. The pool.
    let mut append_err = None;
    let sum = runner::run(&opts.exe, &p.pending, opts.workers, |ev| {
        if let runner::PoolEvent::Finished { result, .. } = &ev {
            if let Err(e) = log.append(result) {
                append_err.get_or_insert(e);
            }
        }
        on_event(BenchEvent::Pool(ev));
    });
    if let Some(e) = append_err {
        return Err(e);
    }
    compact_results(&results_path)?;
    if stop_requested() || sum.unfinished > 0 {
        // Counted as the rerun will: a worker killed just after its `done` marker
        // counts as done (its result line is restored then).
        let done = p.jobs.iter().filter(|j| job::is_done(&plan::job_dir(&opts.out, &j.key))).count();
        return Err(BenchError::Interrupted { done, total: p.jobs.len() });
    }
    Ok(RunSummary {
        total: p.jobs.len(),
        skipped: p.skipped,
        ran_ok: sum.ok,
        failed: sum.failed + p.failed_now,
        wall_s: t0.elapsed().as_secs_f64(),
        plan: p.plan_path,
    })
}

/// The worker side: runs the job in `dir` (see [`job::run`]).
pub fn run_worker(dir: &Path, attempt: u32) -> Result<JobResult, BenchError> {
    crate::model::init_threads();
    job::run(dir, attempt)
}
