//! The job pool: up to `workers` worker processes of the `ctsdg-sim` binary at once,
//! each training on one CPU thread, so the pool never asks for more cores than it was
//! given. A failed job is tried once more, then recorded as failed. A stop request
//! (Ctrl-C) ends the running workers and returns without recording them; a killed
//! parent takes its workers with it (each watches its stdin, which closes when the
//! parent dies), so nothing runs on unobserved.
use super::job::{self, JobResult, Status};
use super::plan::JOB_FILE;
use super::BenchError;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant};

/// Attempts per job (the first and one retry).
pub const MAX_ATTEMPTS: u32 = 2;

/// A job to run: its key and directory (holding `job.json`).
#[derive(Debug, Clone)]
pub struct Pending {
    pub key: String,
    pub dir: PathBuf,
    /// For progress displays (`split method seed`).
    pub label: String,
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

struct Running {
    idx: usize,
    attempt: u32,
    child: Child,
    /// Held open: the worker exits when it closes.
    _stdin: Option<ChildStdin>,
    started: Instant,
    log: PathBuf,
}

fn last_line(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    text.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("(no output)").trim().to_string()
}

fn spawn(exe: &Path, job: &Pending, attempt: u32) -> Result<(Child, ChildStdin, PathBuf), BenchError> {
    let log = job.dir.join(format!("attempt-{attempt}.log"));
    let f = std::fs::File::create(&log).map_err(|e| BenchError::Io { path: log.clone(), msg: e.to_string() })?;
    let f2 = f.try_clone().map_err(|e| BenchError::Io { path: log.clone(), msg: e.to_string() })?;
    let mut child = Command::new(exe)
        .arg("bench-worker")
        .arg(&job.dir)
        .args(["--attempt", &attempt.to_string(), "--watch-stdin"])
        .env("RAYON_NUM_THREADS", "1")
        .env("CANDLE_NUM_THREADS", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::from(f))
        .stderr(Stdio::from(f2))
        .spawn()
        .map_err(|e| BenchError::Io { path: exe.to_path_buf(), msg: format!("cannot start worker: {e}") })?;
    let stdin = child.stdin.take().expect("piped stdin");
    Ok((child, stdin, log))
}

/// Runs `jobs` with up to `workers` at once. `on_event` records finished jobs
/// (appending to `results.jsonl`) and draws progress.
pub fn run(exe: &Path, jobs: &[Pending], workers: usize, mut on_event: impl FnMut(PoolEvent)) -> PoolSummary {
    let workers = workers.max(1);
    let mut queue: std::collections::VecDeque<(usize, u32)> = (0..jobs.len()).map(|i| (i, 1)).collect();
    let mut running: Vec<Running> = Vec::new();
    let mut sum = PoolSummary::default();
    let mut last_tick = Instant::now() - Duration::from_secs(1);
    let fail = |i: usize, attempt: u32, wall: f64, error: String| -> JobResult {
        let spec = job::read_job(&jobs[i].dir).ok().map(|j| j.spec);
        JobResult {
            key: jobs[i].key.clone(),
            kind: spec.as_ref().map(|s| s.kind).unwrap_or(super::plan::JobKind::Offline),
            split: spec.as_ref().map(|s| s.split.clone()).unwrap_or_default(),
            method: spec.as_ref().map(|s| s.method.clone()).unwrap_or_default(),
            seed_index: spec.as_ref().map(|s| s.seed_index).unwrap_or_default(),
            status: Status::Failed,
            error: Some(error),
            attempts: attempt,
            wall_s: wall,
            offline: None,
            closed_loop: None,
        }
    };
    loop {
        if super::stop_requested() {
            for r in &mut running {
                let _ = r.child.kill();
                let _ = r.child.wait();
            }
            sum.unfinished += running.len() + queue.len();
            break;
        }
        while running.len() < workers {
            let Some((i, attempt)) = queue.pop_front() else { break };
            debug_assert!(jobs[i].dir.join(JOB_FILE).is_file());
            match spawn(exe, &jobs[i], attempt) {
                Ok((child, stdin, log)) => {
                    on_event(PoolEvent::Started { job: &jobs[i], attempt });
                    running.push(Running { idx: i, attempt, child, _stdin: Some(stdin), started: Instant::now(), log });
                }
                Err(e) => {
                    let r = fail(i, attempt, 0.0, e.to_string());
                    sum.failed += 1;
                    on_event(PoolEvent::Finished { job: &jobs[i], result: &r });
                }
            }
        }
        if running.is_empty() && queue.is_empty() {
            break;
        }
        let mut changed = false;
        let mut k = 0;
        while k < running.len() {
            let status = match running[k].child.try_wait() {
                Ok(Some(s)) => Some(s),
                Ok(None) => None,
                Err(_) => None,
            };
            let Some(status) = status else {
                k += 1;
                continue;
            };
            let r = running.swap_remove(k);
            changed = true;
            if super::stop_requested() {
                // Interrupted, not failed: not recorded, runs again next time.
                sum.unfinished += 1;
                continue;
            }
            let dir = &jobs[r.idx].dir;
            let outcome = if status.success() && job::is_done(dir) {
                job::read_result(dir).map_err(|e| e.to_string())
            } else {
                Err(format!("worker exited with {}: {}", status, last_line(&r.log)))
            };
            match outcome {
                Ok(res) => {
                    sum.ok += 1;
                    on_event(PoolEvent::Finished { job: &jobs[r.idx], result: &res });
                }
                Err(e) if r.attempt < MAX_ATTEMPTS => {
                    on_event(PoolEvent::Retrying { job: &jobs[r.idx], error: &e });
                    queue.push_back((r.idx, r.attempt + 1));
                }
                Err(e) => {
                    sum.failed += 1;
                    let res = fail(r.idx, r.attempt, r.started.elapsed().as_secs_f64(), e);
                    on_event(PoolEvent::Finished { job: &jobs[r.idx], result: &res });
                }
            }
        }
        if changed || last_tick.elapsed() >= Duration::from_millis(100) {
            on_event(PoolEvent::Tick { running: running.len(), finished: sum.ok, failed: sum.failed });
            last_tick = Instant::now();
        }
        if !changed {
            std::thread::sleep(Duration::from_millis(40));
        }
    }
    on_event(PoolEvent::Tick { running: 0, finished: sum.ok, failed: sum.failed });
    sum
}
