//! The Slurm executor: the same grid as the local executor ([`super::prepare`],
//! [`super::runner`]), submitted as Slurm jobs instead of run here.
//!
//! - **prepare** (one job, only when a dataset is stale): builds the nets and datasets
//!   and writes the plan and job directories (`ctsdg-sim bench-slurm prepare`);
//! - **train** (one array, `afterok` on prepare): offline and in-domain jobs;
//! - **closed-loop** (one array, `afterany` on train, so that every offline twin has
//!   finished and lends its model, as locally).
//!
//! Each array task runs its chunk of job keys ([`TaskList`]) through the shared worker
//! pool on its node (`--cpus-per-task` workers, the local retry), so a job writes the
//! same `jobs/<key>/` (model, `result.json`, `done`) as locally. **Results on a shared
//! filesystem:** no task appends to `results.jsonl`; each job's outcome is its own file
//! (`result.json` + `done`, or `failed.json`), written once, by one task, to a temporary
//! name and renamed, and [`merge_job_results`] (run by `bench collect` and at the end
//! of a watched run, in one process) folds them into `results.jsonl`. NFS makes neither
//! `O_APPEND` nor `flock` reliable across clients, but a rename within a directory is
//! atomic, and a file with one writer needs no lock.
//!
//! Everything generated stays in `DIR/slurm/`: the scripts (`*.sbatch`), the task lists
//! (`*.tasks.json`), the prepare arguments, `submitted.json` (job ids, for `status`,
//! `cancel` and the next submission) and `logs/`.
use super::plan::{self, JobKind, PlannedJob, JOB_FILE, RESULTS_FILE};
use super::{io, job, runner, BenchError, JobResult, RunOptions, Status};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;

pub const SLURM_DIR: &str = "slurm";
/// `jobs/<key>/failed.json`: the result of a job that failed for good under Slurm.
pub const FAILED_FILE: &str = "failed.json";
pub const SUBMITTED_FILE: &str = "submitted.json";
/// Array indices per array at most (Slurm's default `MaxArraySize` is 1001); larger
/// grids put several keys in one task.
pub const MAX_ARRAY_TASKS: usize = 1000;

/// How to submit.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// `--time` of every job (Slurm's format, e.g. `2:00:00`).
    pub time: Option<String>,
    /// CPUs per task: also the workers each task runs at once (default 1).
    pub cpus_per_task: usize,
    /// At most this many tasks of an array at once (`--array=...%N`).
    pub max_parallel: Option<usize>,
    /// Passed to every `sbatch` as given (e.g. `--account=x`, `--qos=y`).
    pub sbatch_args: Vec<String>,
}

impl SlurmOptions {
    /// Rejects values `sbatch` would reject later, naming the option.
    pub fn validate(&self) -> Result<(), BenchError> {
        let bad = |m: String| Err(BenchError::Slurm(m));
        if self.cpus_per_task == 0 {
            return bad("--cpus-per-task must be at least 1, got 0".into());
        }
        if self.max_parallel == Some(0) {
            return bad("--max-parallel must be at least 1, got 0".into());
        }
        if let Some(t) = &self.time {
            let ok = !t.is_empty() && t.chars().all(|c| c.is_ascii_digit() || c == ':' || c == '-');
            if !ok {
                return bad(format!("--time must be Slurm's [days-]hours:minutes:seconds or minutes, got '{t}'"));
            }
        }
        for p in [&self.partition].into_iter().flatten() {
            if p.is_empty() || p.contains(char::is_whitespace) {
                return bad(format!("--partition must be a partition name, got '{p}'"));
            }
        }
        Ok(())
    }
}

/// `slurm/<array>.tasks.json`: the keys an array's tasks run, in units that stay in
/// one task (a model's offline jobs: the one that trains it and those that reuse it),
/// `chunk` units per task (task `i` runs units `i * chunk ..` up to `chunk` of them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskList {
    /// The benchmark output directory.
    pub out: PathBuf,
    /// The `ctsdg-sim` binary the tasks' workers run.
    pub exe: PathBuf,
    pub chunk: usize,
    pub keys: Vec<String>,
    /// Sizes of the consecutive units of `keys` (empty: one key per unit).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub units: Vec<usize>,
}

impl TaskList {
    /// Units of keys, in order.
    fn unit_ranges(&self) -> Vec<std::ops::Range<usize>> {
        if self.units.is_empty() {
            return (0..self.keys.len()).map(|i| i..i + 1).collect();
        }
        let mut at = 0;
        self.units
            .iter()
            .map(|&n| {
                let r = at..(at + n).min(self.keys.len());
                at += n;
                r
            })
            .collect()
    }

    /// The keys task `index` runs.
    pub fn task_keys(&self, index: usize) -> &[String] {
        let units = self.unit_ranges();
        let chunk = self.chunk.max(1);
        let first = units.iter().skip(index * chunk).take(chunk).map(|r| r.start).min();
        let end = units.iter().skip(index * chunk).take(chunk).map(|r| r.end).max();
        match (first, end) {
            (Some(a), Some(b)) => &self.keys[a..b],
            _ => &[],
        }
    }

    /// Tasks the list needs.
    pub fn tasks(&self) -> usize {
        self.unit_ranges().len().div_ceil(self.chunk.max(1))
    }
}

/// The prepare job's argument (`slurm/prepare.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PrepareArgs {
    pub run: RunOptions,
    /// The arrays' task lists to write, with their chunk sizes: `(file, chunk)`.
    pub train_list: (PathBuf, usize),
    pub closed_loop_list: (PathBuf, usize),
}

/// One submitted Slurm job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubmittedJob {
    /// `prepare`, `train` or `closed-loop`.
    pub name: String,
    pub id: String,
    /// Array tasks (0 for the prepare job).
    pub tasks: usize,
    pub script: PathBuf,
}

/// `slurm/submitted.json`: the last submission.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Submitted {
    pub jobs: Vec<SubmittedJob>,
}

impl Submitted {
    pub fn ids(&self) -> Vec<String> {
        self.jobs.iter().map(|j| j.id.clone()).collect()
    }
}

fn slurm_dir(out: &Path) -> PathBuf {
    out.join(SLURM_DIR)
}

/// Reads `slurm/submitted.json` (empty when nothing was submitted).
pub fn read_submitted(out: &Path) -> Result<Submitted, BenchError> {
    let p = slurm_dir(out).join(SUBMITTED_FILE);
    match std::fs::read(&p) {
        Ok(b) => serde_json::from_slice(&b).map_err(|e| BenchError::Io { path: p, msg: format!("not a submission record: {e}") }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Submitted::default()),
        Err(e) => Err(io(&p)(e)),
    }
}

fn write_json(path: &Path, v: &impl Serialize) -> Result<(), BenchError> {
    crate::util::write_atomic(path, &serde_json::to_vec_pretty(v).expect("serialises")).map_err(io(path))
}

/// Runs a Slurm client command; `Ok(None)` when it is not installed.
fn slurm_cmd(cmd: &str, args: &[String]) -> Result<Option<std::process::Output>, BenchError> {
    match Command::new(cmd).args(args).output() {
        Ok(o) => Ok(Some(o)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(BenchError::Slurm(format!("{cmd}: {e}"))),
    }
}

/// Array tasks of the given Slurm job ids still queued or running, as squeue lists
/// them (`id_index STATE` or `id_[range] STATE`); `None` without squeue.
pub fn squeue(ids: &[String]) -> Result<Option<Vec<(String, String)>>, BenchError> {
    if ids.is_empty() {
        return Ok(Some(Vec::new()));
    }
    let args = vec!["-h".to_string(), "-o".into(), "%i %T".into(), "-j".into(), ids.join(",")];
    let Some(o) = slurm_cmd("squeue", &args)? else { return Ok(None) };
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        // Jobs that left the queue long ago are "Invalid job id" to squeue: not queued.
        if err.contains("Invalid job id") {
            return Ok(Some(Vec::new()));
        }
        return Err(BenchError::Slurm(format!("squeue failed: {}", err.trim())));
    }
    Ok(Some(
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter_map(|l| {
                let mut it = l.split_whitespace();
                Some((it.next()?.to_string(), it.next()?.to_string()))
            })
            .collect(),
    ))
}

/// Task indices of an squeue id such as `124_3`, `124_[4-9,11%2]` (`None` for a job
/// that is not an array task, such as the prepare job).
pub fn task_indices(squeue_id: &str) -> Option<Vec<usize>> {
    let (_, rest) = squeue_id.split_once('_')?;
    let rest = rest.trim_start_matches('[').trim_end_matches(']');
    let rest = rest.split('%').next().unwrap_or("");
    let mut out = Vec::new();
    for part in rest.split(',').filter(|p| !p.is_empty()) {
        match part.split_once('-') {
            Some((a, b)) => out.extend(a.parse::<usize>().ok()?..=b.parse::<usize>().ok()?),
            None => out.push(part.parse().ok()?),
        }
    }
    Some(out)
}

fn chunk_for(n: usize) -> usize {
    n.div_ceil(MAX_ARRAY_TASKS).max(1)
}

fn is_train(kind: JobKind) -> bool {
    kind != JobKind::ClosedLoop
}

/// Jobs and tasks of the two arrays of a prepared grid.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ListSizes {
    pub train_jobs: usize,
    pub train_tasks: usize,
    pub closed_loop_jobs: usize,
    pub closed_loop_tasks: usize,
}

/// Writes the two task lists of a prepared grid (keys not done, in plan order). In the
/// train list an offline job that reuses another pending job's model is in that job's
/// unit (one task runs both, the trainer first: see [`runner::run`]).
fn write_lists(out: &Path, exe: &Path, pending: &[runner::Pending], jobs: &[PlannedJob], train: &(PathBuf, usize), cl: &(PathBuf, usize)) -> Result<ListSizes, BenchError> {
    let kind = |key: &str| jobs.iter().find(|j| j.key == key).map(|j| j.spec.kind).unwrap_or(JobKind::Offline);
    let mut units: Vec<Vec<String>> = Vec::new();
    let mut ck = Vec::new();
    for p in pending {
        if !is_train(kind(&p.key)) {
            ck.push(p.key.clone());
            continue;
        }
        match p.model_from.as_ref().and_then(|k| units.iter().position(|u| &u[0] == k)) {
            Some(u) => units[u].push(p.key.clone()),
            None => units.push(vec![p.key.clone()]),
        }
    }
    let tl = TaskList { out: out.to_path_buf(), exe: exe.to_path_buf(), chunk: train.1, units: units.iter().map(Vec::len).collect(), keys: units.concat() };
    let cl_list = TaskList { out: out.to_path_buf(), exe: exe.to_path_buf(), chunk: cl.1, keys: ck, units: Vec::new() };
    let sizes = ListSizes { train_jobs: tl.keys.len(), train_tasks: tl.tasks(), closed_loop_jobs: cl_list.keys.len(), closed_loop_tasks: cl_list.tasks() };
    write_json(&train.0, &tl)?;
    write_json(&cl.0, &cl_list)?;
    Ok(sizes)
}

/// The prepare job's body: datasets, plan and job directories, then the task lists.
pub fn run_prepare(args: &PrepareArgs, on_event: impl FnMut(super::BenchEvent)) -> Result<ListSizes, BenchError> {
    let p = super::prepare(&args.run, on_event)?;
    record_failures(&args.run.out, &p.to_record)?;
    write_lists(&args.run.out, &args.run.exe, &p.pending, &p.jobs, &args.train_list, &args.closed_loop_list)
}

/// Writes `failed.json` of each failed result (jobs whose dataset failed).
fn record_failures(out: &Path, results: &[JobResult]) -> Result<(), BenchError> {
    for r in results.iter().filter(|r| r.status == Status::Failed) {
        let dir = plan::job_dir(out, &r.key);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        write_json(&dir.join(FAILED_FILE), r)?;
    }
    Ok(())
}

/// An array task's body: its chunk of `list` through the worker pool (`workers` at
/// once, the local retry), writing `failed.json` for jobs that failed for good. Returns
/// (ok, failed).
pub fn run_task(list_path: &Path, index: usize, workers: usize, mut on_event: impl FnMut(runner::PoolEvent)) -> Result<(usize, usize), BenchError> {
    let bytes = std::fs::read(list_path).map_err(io(list_path))?;
    let list: TaskList = serde_json::from_slice(&bytes).map_err(|e| BenchError::Io { path: list_path.to_path_buf(), msg: format!("not a task list: {e}") })?;
    let mut pending = Vec::new();
    for key in list.task_keys(index) {
        let dir = plan::job_dir(&list.out, key);
        if job::is_done(&dir) {
            continue;
        }
        if !dir.join(JOB_FILE).is_file() {
            return Err(BenchError::Job(format!("{}: no {JOB_FILE} (was the grid prepared?)", dir.display())));
        }
        let jf = job::read_job(&dir).ok();
        let label = jf.as_ref().map(|j| format!("{} {} seed {}", j.spec.split, j.spec.method, j.spec.seed_index)).unwrap_or_else(|| key.clone());
        pending.push(runner::Pending { key: key.clone(), dir, label, model_from: jf.and_then(|j| j.model_from) });
    }
    let mut write_err = None;
    let sum = runner::run(&list.exe, &pending, workers, |ev| {
        if let runner::PoolEvent::Finished { job, result } = &ev {
            let p = job.dir.join(FAILED_FILE);
            let r = match result.status {
                Status::Failed => write_json(&p, *result),
                Status::Ok => std::fs::remove_file(&p).or_else(|e| if e.kind() == std::io::ErrorKind::NotFound { Ok(()) } else { Err(e) }).map_err(io(&p)),
            };
            if let Err(e) = r {
                write_err.get_or_insert(e);
            }
        }
        on_event(ev);
    });
    if let Some(e) = write_err {
        return Err(e);
    }
    if sum.unfinished > 0 {
        return Err(BenchError::Interrupted { done: sum.ok, total: pending.len() });
    }
    Ok((sum.ok, sum.failed))
}

/// Folds the per-job result files into `results.jsonl` (one writer: the caller): a
/// done job's `result.json`, else its `failed.json`, wherever the log's latest line for
/// the key differs; then compacts the log as a local run does.
pub fn merge_job_results(out: &Path) -> Result<usize, BenchError> {
    let plan = super::read_plan(out)?;
    let results_path = out.join(RESULTS_FILE);
    let latest = super::latest_results(super::read_results(&results_path)?);
    let mut log = super::ResultsLog::open(&results_path)?;
    let mut added = 0;
    for j in &plan.jobs {
        let dir = plan::job_dir(out, &j.key);
        let r = if job::is_done(&dir) {
            job::read_result(&dir)?
        } else if dir.join(FAILED_FILE).is_file() {
            let p = dir.join(FAILED_FILE);
            let b = std::fs::read(&p).map_err(io(&p))?;
            serde_json::from_slice(&b).map_err(|e| BenchError::Io { path: p, msg: format!("not a job result: {e}") })?
        } else {
            continue;
        };
        let same = latest.get(&j.key).is_some_and(|l| serde_json::to_string(l).ok() == serde_json::to_string(&r).ok());
        if !same {
            log.append(&r)?;
            added += 1;
        }
    }
    drop(log);
    super::compact_results(&results_path)?;
    Ok(added)
}

/// What a job directory says about a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobState {
    Done,
    Failed,
    Running,
    Pending,
    /// Neither done nor failed, and in no queued Slurm task.
    NotDone,
}

/// The state of every job of a benchmark directory, from the job directories and,
/// when present, `squeue` (`None` in the second field: squeue is not installed).
pub fn job_states(out: &Path) -> Result<(Vec<(PlannedJob, JobState)>, Option<Vec<(String, String)>>), BenchError> {
    let plan = super::read_plan(out)?;
    let sub = read_submitted(out)?;
    let queue = squeue(&sub.ids())?;
    let latest = super::latest_results(super::read_results(&out.join(RESULTS_FILE))?);
    // Key -> queued state, through the arrays' task lists.
    let mut queued: std::collections::HashMap<String, String> = std::collections::HashMap::new();
    if let Some(q) = &queue {
        for s in &sub.jobs {
            let list_path = slurm_dir(out).join(format!("{}.tasks.json", s.name));
            let Ok(bytes) = std::fs::read(&list_path) else { continue };
            let Ok(list) = serde_json::from_slice::<TaskList>(&bytes) else { continue };
            for (qid, state) in q.iter().filter(|(qid, _)| qid.split('_').next() == Some(s.id.as_str())) {
                for i in task_indices(qid).unwrap_or_default() {
                    for k in list.task_keys(i) {
                        queued.insert(k.clone(), state.clone());
                    }
                }
            }
        }
    }
    let prepare_queued = queue.as_ref().is_some_and(|q| sub.jobs.iter().any(|s| s.name == "prepare" && q.iter().any(|(qid, _)| qid == &s.id)));
    let states = plan
        .jobs
        .into_iter()
        .map(|j| {
            let dir = plan::job_dir(out, &j.key);
            let st = if job::is_done(&dir) {
                JobState::Done
            } else if dir.join(FAILED_FILE).is_file() || latest.get(&j.key).is_some_and(|r| r.status == Status::Failed) {
                JobState::Failed
            } else {
                match queued.get(&j.key).map(String::as_str) {
                    Some("RUNNING") | Some("COMPLETING") => JobState::Running,
                    Some(_) => JobState::Pending,
                    None if prepare_queued => JobState::Pending,
                    None => JobState::NotDone,
                }
            };
            (j, st)
        })
        .collect();
    Ok((states, queue))
}

/// `sacct` lines of the submitted jobs (`Err` text when sacct is missing or refuses,
/// e.g. without accounting storage).
pub fn sacct(out: &Path) -> Result<Result<String, String>, BenchError> {
    let sub = read_submitted(out)?;
    if sub.jobs.is_empty() {
        return Ok(Err("nothing submitted".into()));
    }
    let args = vec!["-n".into(), "-X".into(), "-P".into(), "-o".into(), "JobID,JobName,State,ExitCode".into(), "-j".into(), sub.ids().join(",")];
    Ok(match slurm_cmd("sacct", &args)? {
        None => Err("sacct is not installed".into()),
        Some(o) if o.status.success() => Ok(String::from_utf8_lossy(&o.stdout).to_string()),
        Some(o) => Err(String::from_utf8_lossy(&o.stderr).trim().lines().next().unwrap_or("failed").to_string()),
    })
}

/// Cancels the last submission's jobs; returns their ids.
pub fn cancel(out: &Path) -> Result<Vec<String>, BenchError> {
    let sub = read_submitted(out)?;
    let ids = sub.ids();
    if ids.is_empty() {
        return Err(BenchError::Slurm(format!("{}: nothing was submitted to Slurm here", out.display())));
    }
    match slurm_cmd("scancel", &ids)? {
        None => Err(BenchError::Slurm("scancel is not installed".into())),
        Some(o) if o.status.success() => Ok(ids),
        Some(o) => Err(BenchError::Slurm(format!("scancel failed: {}", String::from_utf8_lossy(&o.stderr).trim()))),
    }
}

/// What a submission did.
#[derive(Debug, Clone, Default)]
pub struct SubmitSummary {
    pub total: usize,
    pub done: usize,
    /// Whether datasets were stale (a prepare job was submitted).
    pub prepare: bool,
    pub submitted: Submitted,
    /// Jobs in the submitted arrays (an upper bound when a prepare job decides).
    pub queued_jobs: usize,
}

fn script(out: &Path, name: &str, suite: &str, s: &SlurmOptions, array: bool, cwd: &Path, command: &str) -> String {
    let logs = slurm_dir(out).join("logs");
    let log = match array {
        true => logs.join(format!("{name}-%A_%a.out")),
        false => logs.join(format!("{name}-%j.out")),
    };
    let mut t = String::from("#!/bin/bash\n");
    t += &format!("# Generated by ctsdg-sim bench --executor slurm ({name} of suite {suite}); see README, \"Running on a Slurm cluster\".\n");
    t += &format!("#SBATCH --job-name=ctsdg-{suite}-{name}\n");
    t += &format!("#SBATCH --output={}\n", log.display());
    t += &format!("#SBATCH --cpus-per-task={}\n", s.cpus_per_task);
    if let Some(p) = &s.partition {
        t += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(tm) = &s.time {
        t += &format!("#SBATCH --time={tm}\n");
    }
    if !s.sbatch_args.is_empty() {
        t += &format!("# Extra sbatch arguments (given on the sbatch command line): {}\n", s.sbatch_args.join(" "));
    }
    t += "set -euo pipefail\n";
    t += &format!("cd {}\n", shell_quote(&cwd.display().to_string()));
    t += "export RAYON_NUM_THREADS=1 CANDLE_NUM_THREADS=1\n";
    t += &format!("exec {command}\n");
    t
}

/// Single-quotes a word for the shell.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn sbatch(s: &SlurmOptions, extra: &[String], script: &Path) -> Result<String, BenchError> {
    let mut args: Vec<String> = vec!["--parsable".into(), "--kill-on-invalid-dep=yes".into()];
    args.extend(extra.iter().cloned());
    args.extend(s.sbatch_args.iter().cloned());
    args.push(script.display().to_string());
    let o = slurm_cmd("sbatch", &args)?.ok_or_else(|| BenchError::Slurm("sbatch is not installed (is this a Slurm login node?)".into()))?;
    if !o.status.success() {
        return Err(BenchError::Slurm(format!("sbatch {} failed: {}", script.display(), String::from_utf8_lossy(&o.stderr).trim())));
    }
    let text = String::from_utf8_lossy(&o.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(BenchError::Slurm(format!("sbatch {} printed no job id: '{}'", script.display(), text.trim())));
    }
    Ok(id)
}

/// Submits the grid of `opts` (the same plan as the local executor). When every
/// dataset is current the grid is prepared here and only jobs not done are submitted;
/// otherwise a prepare job builds nets and datasets first and writes the task lists,
/// and the arrays are sized for every job of their kind (tasks without a key exit at
/// once). Refuses while the last submission still has queued or running jobs. Stops
/// submitting (and says what was submitted) when a stop is requested.
pub fn submit(opts: &RunOptions, s: &SlurmOptions, mut on_event: impl FnMut(super::BenchEvent)) -> Result<SubmitSummary, BenchError> {
    s.validate()?;
    // The suite and its recorded domains are checked here, on the login node, before
    // anything is queued (the prepare job would find a bad `[[recorded]]` entry only
    // once it ran).
    let suite = crate::scenario::load(&opts.scenario)?;
    let cfg = super::BenchConfig::load_presets(&suite, opts.preset.as_deref(), opts.train_preset.as_deref())?;
    let data_dir = opts.data_dir.clone().unwrap_or_else(|| PathBuf::from(format!("results/datasets/{}-{}", suite.name, cfg.preset)));
    super::data::import_recorded(&suite, &cfg.recorded_used(&suite), suite.preset(&cfg.preset)?, &data_dir, |line| on_event(super::BenchEvent::Importing { line }))?;
    super::data::check_recorded(&suite, &cfg.recorded_used(&suite), &data_dir)?;
    if slurm_cmd("sbatch", &["--version".to_string()])?.is_none() {
        return Err(BenchError::Slurm("sbatch is not installed (is this a Slurm login node?)".into()));
    }
    let out = &opts.out;
    std::fs::create_dir_all(slurm_dir(out).join("logs")).map_err(io(out))?;
    let before = read_submitted(out)?;
    if let Some(q) = squeue(&before.ids())? {
        if !q.is_empty() {
            return Err(BenchError::Slurm(format!(
                "{} Slurm job(s) of the last submission ({}) are still queued or running: wait for them (`ctsdg-sim bench status {}`) or cancel them (`ctsdg-sim bench cancel {}`) before submitting again",
                q.len(),
                before.ids().join(", "),
                out.display(),
                out.display()
            )));
        }
    }
    let preset = suite.preset(&cfg.preset)?.clone();
    let domains = cfg.domains_used(&suite);
    let stale: Vec<&str> = domains.iter().filter(|d| !crate::dataset::fresh::is_current(&data_dir, &suite, d, &cfg.preset, &preset)).map(|d| d.name.as_str()).collect();
    if !stale.is_empty() {
        crate::dataset::fresh::check_not_foreign(&data_dir, &suite.name, &stale, &cfg.preset, opts.force)?;
    }
    let all = plan::jobs(&suite.name, suite.seed, &cfg, &Default::default());
    let n_train_all = all.iter().filter(|j| is_train(j.spec.kind)).count();
    let n_cl_all = all.len() - n_train_all;
    let sd = slurm_dir(out);
    let train_list = (sd.join("train.tasks.json"), chunk_for(n_train_all));
    let cl_list = (sd.join("closed-loop.tasks.json"), chunk_for(n_cl_all));
    let cwd = std::env::current_dir().map_err(|e| BenchError::Slurm(format!("current directory: {e}")))?;
    let exe = shell_quote(&opts.exe.display().to_string());
    let mut summary = SubmitSummary { total: all.len(), prepare: !stale.is_empty(), ..Default::default() };
    let sizes = if stale.is_empty() {
        let p = super::prepare(opts, &mut on_event)?;
        record_failures(out, &p.to_record)?;
        summary.done = p.skipped;
        write_lists(out, &opts.exe, &p.pending, &p.jobs, &train_list, &cl_list)?
    } else {
        // Cores for the prepare job's simulations: --cpus-per-task.
        let args = PrepareArgs { run: RunOptions { workers: s.cpus_per_task, ..opts.clone() }, train_list: train_list.clone(), closed_loop_list: cl_list.clone() };
        write_json(&sd.join("prepare.json"), &args)?;
        // Upper bounds: the prepare job decides (tasks without a key end at once).
        ListSizes { train_jobs: n_train_all, train_tasks: n_train_all.div_ceil(train_list.1), closed_loop_jobs: n_cl_all, closed_loop_tasks: n_cl_all.div_ceil(cl_list.1) }
    };
    // Rewritten after every sbatch (so that an interrupted submission is on record);
    // a submission of nothing keeps the last record, for `status`.
    let mut submitted = Submitted::default();
    let record = |sub: &Submitted| write_json(&sd.join(SUBMITTED_FILE), sub);
    let mut prepare_id = None;
    if !stale.is_empty() {
        let path = sd.join("prepare.sbatch");
        let cmd = format!("{exe} bench-slurm prepare {}", shell_quote(&format!("@{}", sd.join("prepare.json").display())));
        crate::util::write_atomic(&path, script(out, "prepare", &suite.name, s, false, &cwd, &cmd).as_bytes()).map_err(io(&path))?;
        let id = sbatch(s, &[], &path)?;
        submitted.jobs.push(SubmittedJob { name: "prepare".into(), id: id.clone(), tasks: 0, script: path });
        record(&submitted)?;
        prepare_id = Some(id);
    }
    let throttle = s.max_parallel.map(|m| format!("%{m}")).unwrap_or_default();
    let mut train_id = None;
    let arrays = [("train", sizes.train_jobs, sizes.train_tasks, &train_list, prepare_id.clone().map(|id| format!("afterok:{id}"))), ("closed-loop", sizes.closed_loop_jobs, sizes.closed_loop_tasks, &cl_list, None)];
    for (name, n, tasks, list, dep) in arrays {
        if n == 0 || super::stop_requested() {
            continue;
        }
        let dep = match name {
            "closed-loop" => train_id.clone().map(|id| format!("afterany:{id}")).or(prepare_id.clone().map(|id| format!("afterok:{id}"))),
            _ => dep,
        };
        let path = sd.join(format!("{name}.sbatch"));
        let cmd = format!("{exe} bench-slurm task {} \"$SLURM_ARRAY_TASK_ID\"", shell_quote(&list.0.display().to_string()));
        crate::util::write_atomic(&path, script(out, name, &suite.name, s, true, &cwd, &cmd).as_bytes()).map_err(io(&path))?;
        let mut extra = vec![format!("--array=0-{}{throttle}", tasks - 1)];
        if let Some(d) = dep {
            extra.push(format!("--dependency={d}"));
        }
        let id = sbatch(s, &extra, &path)?;
        submitted.jobs.push(SubmittedJob { name: name.into(), id: id.clone(), tasks, script: path });
        record(&submitted)?;
        summary.queued_jobs += n;
        if name == "train" {
            train_id = Some(id);
        }
    }
    summary.submitted = submitted;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_ids_give_their_task_indices() {
        assert_eq!(task_indices("124_3"), Some(vec![3]));
        assert_eq!(task_indices("124_[4-6,9%2]"), Some(vec![4, 5, 6, 9]));
        assert_eq!(task_indices("124_[0-2]"), Some(vec![0, 1, 2]));
        assert_eq!(task_indices("124"), None, "the prepare job is no array task");
    }

    #[test]
    fn bad_slurm_options_name_the_option() {
        let ok = SlurmOptions { cpus_per_task: 1, ..Default::default() };
        assert!(ok.validate().is_ok());
        let e = |o: SlurmOptions| o.validate().unwrap_err().to_string();
        assert!(e(SlurmOptions { cpus_per_task: 0, ..ok.clone() }).contains("--cpus-per-task must be at least 1"));
        assert!(e(SlurmOptions { max_parallel: Some(0), ..ok.clone() }).contains("--max-parallel"));
        assert!(e(SlurmOptions { time: Some("1 hour".into()), ..ok.clone() }).contains("--time must be"));
        assert!(e(SlurmOptions { partition: Some("a b".into()), ..ok.clone() }).contains("--partition"));
        assert!(SlurmOptions { time: Some("1-02:00:00".into()), ..ok }.validate().is_ok());
    }

    #[test]
    fn scripts_quote_paths_and_carry_the_options() {
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        let s = SlurmOptions { cpus_per_task: 3, partition: Some("cpu".into()), time: Some("10:00".into()), sbatch_args: vec!["--qos=x".into()], ..Default::default() };
        let t = script(Path::new("/o"), "train", "tiny", &s, true, Path::new("/w d"), "'exe' bench-slurm task 'l' \"$SLURM_ARRAY_TASK_ID\"");
        for line in ["#SBATCH --cpus-per-task=3", "#SBATCH --partition=cpu", "#SBATCH --time=10:00", "#SBATCH --output=/o/slurm/logs/train-%A_%a.out", "cd '/w d'", "exec 'exe' bench-slurm task"] {
            assert!(t.lines().any(|l| l.starts_with(line)), "{line} missing in\n{t}");
        }
        assert!(t.contains("--qos=x") && !t.contains("#SBATCH --qos"), "extra sbatch args go on the command line");
    }

    /// A unit (a model's trainer and the jobs that reuse its model) is never split
    /// between two tasks; a list without units runs one key per unit.
    #[test]
    fn task_lists_keep_units_in_one_task() {
        let keys: Vec<String> = ["a", "b", "c", "d", "e"].map(String::from).to_vec();
        let l = TaskList { out: "/o".into(), exe: "/x".into(), chunk: 2, keys: keys.clone(), units: vec![2, 1, 2] };
        assert_eq!(l.tasks(), 2);
        assert_eq!(l.task_keys(0), ["a", "b", "c"]);
        assert_eq!(l.task_keys(1), ["d", "e"]);
        assert!(l.task_keys(2).is_empty());
        let flat = TaskList { chunk: 2, units: Vec::new(), ..l };
        assert_eq!(flat.tasks(), 3);
        assert_eq!(flat.task_keys(1), ["c", "d"]);
        assert_eq!(flat.task_keys(2), ["e"]);
    }

    #[test]
    fn large_grids_chunk_under_the_array_limit() {
        assert_eq!(chunk_for(3), 1);
        assert_eq!(chunk_for(1000), 1);
        assert_eq!(chunk_for(1001), 2);
        assert!(2501usize.div_ceil(chunk_for(2501)) <= MAX_ARRAY_TASKS);
    }
}
