//! The job pool: up to `workers` `bench-worker` processes at once (the shared pool of
//! [`crate::worker`]), each training on one CPU thread, so the pool never asks for more
//! cores than it was given. A job that fails (its worker reports the error: bad input,
//! a NaN in a dataset) is recorded as failed at once, never retried: it would fail the
//! same way. Only a worker that crashed or was killed is tried once more. A stop request
//! (Ctrl-C) ends the running workers and returns without recording them; a killed
//! parent takes its workers with it (each watches its stdin, which closes when the
//! parent dies), so nothing runs on unobserved.
use super::job::{self, JobResult, Status};
use super::plan::JOB_FILE;
use std::path::{Path, PathBuf};

/// Attempts per job (the first and one retry of a crashed or killed worker).
pub const MAX_ATTEMPTS: u32 = 2;

/// A job to run: its key and directory (holding `job.json`).
#[derive(Debug, Clone)]
pub struct Pending {
    pub key: String,
    pub dir: PathBuf,
    /// For progress displays (`split method seed`).
    pub label: String,
    /// The job that trains this job's model, when it is another one (its `job.json`'s
    /// `model_from`): run after it when both are pending.
    pub model_from: Option<String>,
}

/// What the pool reports.
#[derive(Debug)]
pub enum PoolEvent<'a> {
    Started { job: &'a Pending, attempt: u32 },
    /// A job finished (ok) or failed for good; the result is to be recorded.
    Finished { job: &'a Pending, result: &'a JobResult },
    /// An attempt failed and the job will be tried again.
    Retrying { job: &'a Pending, error: &'a str },
    /// Sent about every 100 ms and after every change.
    Tick { running: usize, finished: usize, failed: usize },
}

/// Counts after the pool stops.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PoolSummary {
    pub ok: usize,
    pub failed: usize,
    /// Not finished because of a stop request.
    pub unfinished: usize,
}

/// A `bench-worker` process's task: run the job in `dir` (holding `job.json`). The
/// worker prints one message line ([`JobMsg`]): the job's [`JobResult`], or the error
/// that failed it; its stderr goes to `dir/attempt-N.log`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobTask {
    pub dir: PathBuf,
}

/// The one line a `bench-worker` prints: its job's result, or why the job failed (a
/// deterministic failure: not retried).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobMsg {
    Done(JobResult),
    Failed(String),
}

impl crate::worker::Task for JobTask {
    type Msg = JobMsg;
    type Output = JobResult;
    const SUBCOMMAND: &'static str = "bench-worker";
    fn outcome(msg: &JobMsg) -> Option<Result<JobResult, String>> {
        Some(match msg {
            JobMsg::Done(r) => Ok(r.clone()),
            JobMsg::Failed(e) => Err(e.clone()),
        })
    }
    fn log(&self, attempt: u32) -> Option<PathBuf> {
        Some(self.dir.join(format!("attempt-{attempt}.log")))
    }
}

/// The result line of a job that failed for good (or could not start).
pub fn failed_result(job: &Pending, attempts: u32, wall_s: f64, error: String) -> JobResult {
    let spec = job::read_job(&job.dir).ok().map(|j| j.spec);
    JobResult {
        key: job.key.clone(),
        kind: spec.as_ref().map(|s| s.kind).unwrap_or(super::plan::JobKind::Offline),
        split: spec.as_ref().map(|s| s.split.clone()).unwrap_or_default(),
        method: spec.as_ref().map(|s| s.method.clone()).unwrap_or_default(),
        seed_index: spec.as_ref().map(|s| s.seed_index).unwrap_or_default(),
        status: Status::Failed,
        error: Some(error),
        attempts,
        wall_s,
        offline: None,
        closed_loop: None,
    }
}

/// Runs `jobs` with up to `workers` at once, in two rounds: first every job whose
/// model no other pending job trains, then the jobs that reuse the model of a job of
/// the first round (they load it once it is done, so a model shared by several
/// targets is trained once). `on_event` records finished jobs (appending to
/// `results.jsonl`) and draws progress.
pub fn run(exe: &Path, jobs: &[Pending], workers: usize, mut on_event: impl FnMut(PoolEvent)) -> PoolSummary {
    debug_assert!(jobs.iter().all(|j| j.dir.join(JOB_FILE).is_file()));
    let pending: std::collections::HashSet<&str> = jobs.iter().map(|j| j.key.as_str()).collect();
    let (first, second): (Vec<usize>, Vec<usize>) = (0..jobs.len()).partition(|&i| !jobs[i].model_from.as_deref().is_some_and(|k| pending.contains(k)));
    let mut sum = PoolSummary::default();
    for round in [first, second] {
        if round.is_empty() {
            continue;
        }
        let (ok0, failed0) = (sum.ok, sum.failed);
        let r = run_round(exe, jobs, &round, workers, &mut |ev| match ev {
            PoolEvent::Tick { running, finished, failed } => on_event(PoolEvent::Tick { running, finished: finished + ok0, failed: failed + failed0 }),
            ev => on_event(ev),
        });
        sum.ok += r.ok;
        sum.failed += r.failed;
        sum.unfinished += r.unfinished;
    }
    sum
}

/// One round of [`run`]: the jobs `idx` of `jobs`.
fn run_round(exe: &Path, jobs: &[Pending], idx: &[usize], workers: usize, on_event: &mut dyn FnMut(PoolEvent)) -> PoolSummary {
    use crate::worker::{Event, Outcome, PoolOptions};
    let tasks: Vec<JobTask> = idx.iter().map(|&i| JobTask { dir: jobs[i].dir.clone() }).collect();
    let job = |t: usize| &jobs[idx[t]];
    let opts = PoolOptions { exe, workers, max_attempts: MAX_ATTEMPTS, stop: &super::stop_requested };
    let mut sum = PoolSummary::default();
    let outcomes = crate::worker::run(&opts, &tasks, |ev| match ev {
        Event::Started { idx, attempt } => on_event(PoolEvent::Started { job: job(idx), attempt }),
        Event::Msg { .. } => {}
        Event::Retrying { idx, error } => on_event(PoolEvent::Retrying { job: job(idx), error }),
        Event::Finished { idx, outcome } => match outcome {
            Outcome::Ok(result) => on_event(PoolEvent::Finished { job: job(idx), result }),
            Outcome::Failed { error, attempts, wall_s } => {
                let result = failed_result(job(idx), *attempts, *wall_s, error.clone());
                on_event(PoolEvent::Finished { job: job(idx), result: &result });
            }
            Outcome::Unfinished => {}
        },
        Event::Tick { running, ok, failed } => on_event(PoolEvent::Tick { running, finished: ok, failed }),
    });
    for o in &outcomes {
        match o {
            Outcome::Ok(_) => sum.ok += 1,
            Outcome::Failed { .. } => sum.failed += 1,
            Outcome::Unfinished => sum.unfinished += 1,
        }
    }
    sum
}
