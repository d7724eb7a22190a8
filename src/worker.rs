//! One pool of worker processes of the `ctsdg-sim` binary, for all work that runs in
//! its own process: a domain's simulation (`sim-worker`: libsumo holds one simulation
//! per process) and a benchmark job (`bench-worker`: one CPU thread each).
//!
//! The pool owns the whole protocol, so no caller builds command lines:
//! - **arguments**: a typed [`WorkerArgs`] (the task and the attempt number),
//!   serialised once as JSON, the one argument of the task's subcommand (or `@FILE`
//!   holding that JSON, as the Slurm scripts pass it);
//! - **messages**: the worker prints JSON lines of its task's [`Task::Msg`] on stdout;
//!   the last one says how it ended ([`Task::outcome`]); other lines are ignored;
//! - **logs**: stderr goes to the task's log file ([`Task::log`]) or, without one, is
//!   kept for the error message;
//! - **retry**: only an attempt that crashed or was killed (it exited without its last
//!   word, or with a failure status after a success message) is tried again, up to
//!   `max_attempts` times. A failure the task itself reports (its final message is a
//!   failed outcome: bad input, a NaN in a dataset) is deterministic: it is final at
//!   the first attempt and reported once;
//! - **stop token**: when `stop()` turns true (see [`request_stop`], set from a
//!   Ctrl-C or SIGTERM handler), running workers are killed and their tasks reported
//!   unfinished;
//! - **parent death**: each worker runs in its own process group (a Ctrl-C at the
//!   terminal reaches only the parent, which stops them in order) and with
//!   `PR_SET_PDEATHSIG` = SIGKILL, so a parent killed in any way takes its workers
//!   with it at once; they also watch their stdin, which closes when the parent dies
//!   (see [`serve`]).
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

static STOP: AtomicBool = AtomicBool::new(false);

/// Asks running pools to stop (from a Ctrl-C or SIGTERM handler): no new work starts,
/// running workers are ended, finished work stays.
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// Whether [`request_stop`] was called.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// A kind of work a worker process does.
pub trait Task: Serialize + DeserializeOwned + Clone {
    /// A line the worker prints on stdout.
    type Msg: Serialize + DeserializeOwned + Send + 'static;
    /// What a successful attempt yields.
    type Output;
    /// The binary's subcommand that runs this kind of task.
    const SUBCOMMAND: &'static str;
    /// `Some(result)` if `msg` is the worker's last word (success or failure), `None`
    /// for progress.
    fn outcome(msg: &Self::Msg) -> Option<Result<Self::Output, String>>;
    /// File the worker's stderr goes to for `attempt` (`None`: kept in memory).
    fn log(&self, _attempt: u32) -> Option<PathBuf> {
        None
    }
}

/// The one argument of a worker process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkerArgs<T> {
    pub task: T,
    /// 1 for the first attempt.
    pub attempt: u32,
}

/// A worker argument that does not parse.
#[derive(Debug, thiserror::Error)]
#[error("worker arguments {what}: {msg}")]
pub struct ArgsError {
    pub what: String,
    pub msg: String,
}

impl<T: Task> WorkerArgs<T> {
    /// The command-line form: compact JSON.
    pub fn to_arg(&self) -> String {
        serde_json::to_string(self).expect("worker arguments serialise")
    }

    /// Parses the command-line form: JSON, or `@FILE` naming a file that holds it.
    pub fn parse(arg: &str) -> Result<Self, ArgsError> {
        let (what, text) = match arg.strip_prefix('@') {
            Some(path) => (path.to_string(), std::fs::read_to_string(path).map_err(|e| ArgsError { what: path.to_string(), msg: e.to_string() })?),
            None => ("(JSON)".to_string(), arg.to_string()),
        };
        serde_json::from_str(&text).map_err(|e| ArgsError { what, msg: format!("not valid {} arguments: {e}", T::SUBCOMMAND) })
    }
}

/// The worker side: runs `body` with a function that prints one message line, after
/// starting a thread that exits the process when stdin closes (the pool died). Returns
/// what `body` returns.
pub fn serve<M: Serialize, R>(body: impl FnOnce(&mut dyn FnMut(&M)) -> R) -> R {
    std::thread::spawn(|| {
        let mut sink = Vec::new();
        let _ = std::io::Read::read_to_end(&mut std::io::stdin(), &mut sink);
        eprintln!("worker: parent closed stdin; exiting");
        std::process::exit(3);
    });
    let mut emit = |m: &M| {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{}", serde_json::to_string(m).expect("message serialises"));
        let _ = out.flush();
    };
    body(&mut emit)
}

/// How to run a pool.
pub struct PoolOptions<'a> {
    /// The `ctsdg-sim` binary.
    pub exe: &'a Path,
    /// Processes at once (at least 1).
    pub workers: usize,
    /// Attempts per task, the first included (at least 1).
    pub max_attempts: u32,
    /// The stop token: polled about every 40 ms.
    pub stop: &'a (dyn Fn() -> bool + Sync),
}

/// How a task ended.
#[derive(Debug)]
pub enum Outcome<O> {
    Ok(O),
    /// Failed for good: the task reported a failure (never retried), or every attempt
    /// crashed; the last attempt's error.
    Failed { error: String, attempts: u32, wall_s: f64 },
    /// Stopped (or never started) because of a stop request.
    Unfinished,
}

/// What the pool reports while it runs.
pub enum Event<'a, T: Task> {
    Started { idx: usize, attempt: u32 },
    /// A message line of task `idx`'s worker (progress and final alike).
    Msg { idx: usize, msg: &'a T::Msg },
    /// An attempt crashed or was killed and the task will be tried again.
    Retrying { idx: usize, error: &'a str },
    /// Task `idx` is finished (ok or failed for good).
    Finished { idx: usize, outcome: &'a Outcome<T::Output> },
    /// About every 100 ms and after every change.
    Tick { running: usize, ok: usize, failed: usize },
}

enum Line<M> {
    Msg(M),
    /// stdout closed; stderr text when it was not sent to a log.
    Eof(String),
}

struct Running {
    idx: usize,
    attempt: u32,
    child: Child,
    /// Held open: the worker exits when it closes.
    _stdin: ChildStdin,
    started: Instant,
    log: Option<PathBuf>,
    last: Option<Result<(), String>>,
    eof: Option<String>,
}

fn last_line(text: &str) -> String {
    text.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("(no output)").trim().to_string()
}

fn spawn<T: Task>(exe: &Path, task: &T, idx: usize, attempt: u32, tx: mpsc::Sender<(usize, Line<T::Msg>)>) -> Result<(Child, ChildStdin, Option<PathBuf>), String> {
    let args = WorkerArgs { task: task.clone(), attempt };
    let log = task.log(attempt);
    let stderr = match &log {
        Some(p) => Stdio::from(std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?),
        None => Stdio::piped(),
    };
    let mut cmd = Command::new(exe);
    cmd.arg(T::SUBCOMMAND)
        .arg(args.to_arg())
        .env("RAYON_NUM_THREADS", "1")
        .env("CANDLE_NUM_THREADS", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(stderr);
    die_with_parent(&mut cmd);
    let mut child = cmd.spawn().map_err(|e| format!("cannot start worker {}: {e}", exe.display()))?;
    let stdin = child.stdin.take().expect("piped stdin");
    let stdout = child.stdout.take().expect("piped stdout");
    let err = child.stderr.take();
    std::thread::spawn(move || {
        let err_thread = err.map(|e| {
            std::thread::spawn(move || {
                let mut s = String::new();
                let _ = std::io::Read::read_to_string(&mut std::io::BufReader::new(e), &mut s);
                s
            })
        });
        for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Ok(m) = serde_json::from_str::<T::Msg>(&line) {
                let _ = tx.send((idx, Line::Msg(m)));
            }
        }
        let text = err_thread.and_then(|t| t.join().ok()).unwrap_or_default();
        let _ = tx.send((idx, Line::Eof(text)));
    });
    Ok((child, stdin, log))
}

/// Puts the process `cmd` starts into a process group of its own (a Ctrl-C at the
/// terminal then reaches only this process, which ends its workers itself) and makes
/// the kernel send it SIGKILL when this thread's process dies (`PR_SET_PDEATHSIG`;
/// the pool spawns from the thread that waits for its workers, so that thread
/// outlives them). A parent that died before the child got there makes it exit.
fn die_with_parent(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    let parent = std::process::id() as libc::pid_t;
    cmd.process_group(0);
    // SAFETY: only async-signal-safe calls (prctl, getppid, _exit) between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

/// Kills a worker and whatever it started in its process group, and reaps it.
fn kill_group(child: &mut Child) {
    // SAFETY: kill(2) on the group the worker leads (its pid; see die_with_parent).
    unsafe { libc::kill(-(child.id() as libc::pid_t), libc::SIGKILL) };
    let _ = child.kill();
    let _ = child.wait();
}

/// Runs every task with up to `opts.workers` processes at once; returns each task's
/// outcome, in task order. `on_event` sees progress, retries and finished tasks.
pub fn run<T: Task>(opts: &PoolOptions, tasks: &[T], mut on_event: impl FnMut(Event<T>)) -> Vec<Outcome<T::Output>> {
    let workers = opts.workers.max(1);
    let max_attempts = opts.max_attempts.max(1);
    let mut outcomes: Vec<Option<Outcome<T::Output>>> = (0..tasks.len()).map(|_| None).collect();
    let mut queue: std::collections::VecDeque<(usize, u32)> = (0..tasks.len()).map(|i| (i, 1)).collect();
    let mut running: Vec<Running> = Vec::new();
    let (tx, rx) = mpsc::channel::<(usize, Line<T::Msg>)>();
    let (mut ok, mut failed) = (0usize, 0usize);
    let mut last_tick = Instant::now() - Duration::from_secs(1);
    let finish = |idx: usize, o: Outcome<T::Output>, outcomes: &mut Vec<Option<Outcome<T::Output>>>, on_event: &mut dyn FnMut(Event<T>)| {
        on_event(Event::Finished { idx, outcome: &o });
        outcomes[idx] = Some(o);
    };
    loop {
        if (opts.stop)() {
            for r in &mut running {
                kill_group(&mut r.child);
                // Not finished, even if it already said it succeeded: not reported.
                outcomes[r.idx] = None;
            }
            break;
        }
        while running.len() < workers {
            let Some((i, attempt)) = queue.pop_front() else { break };
            match spawn(opts.exe, &tasks[i], i, attempt, tx.clone()) {
                Ok((child, stdin, log)) => {
                    on_event(Event::Started { idx: i, attempt });
                    running.push(Running { idx: i, attempt, child, _stdin: stdin, started: Instant::now(), log, last: None, eof: None });
                }
                Err(error) => {
                    failed += 1;
                    finish(i, Outcome::Failed { error, attempts: attempt, wall_s: 0.0 }, &mut outcomes, &mut on_event);
                }
            }
        }
        if running.is_empty() && queue.is_empty() {
            break;
        }
        let mut changed = false;
        // Messages first (they arrive before their worker's end of output).
        match rx.recv_timeout(Duration::from_millis(40)) {
            Ok(first) => {
                for (idx, line) in std::iter::once(first).chain(rx.try_iter()) {
                    let Some(r) = running.iter_mut().find(|r| r.idx == idx) else { continue };
                    match line {
                        Line::Msg(m) => {
                            if let Some(o) = T::outcome(&m) {
                                r.last = Some(o.as_ref().map(|_| ()).map_err(Clone::clone));
                                // The output itself is re-derived below from the same message.
                                if let Ok(out) = o {
                                    outcomes[idx] = Some(Outcome::Ok(out));
                                }
                            }
                            on_event(Event::Msg { idx, msg: &m });
                        }
                        Line::Eof(text) => r.eof = Some(text),
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => unreachable!("the pool holds a sender"),
        }
        let mut k = 0;
        while k < running.len() {
            if running[k].eof.is_none() {
                k += 1;
                continue;
            }
            let Ok(Some(status)) = running[k].child.try_wait() else {
                k += 1;
                continue;
            };
            let r = running.swap_remove(k);
            changed = true;
            if (opts.stop)() {
                outcomes[r.idx] = None; // interrupted, not failed
                continue;
            }
            let stderr_tail = match &r.log {
                Some(p) => last_line(&std::fs::read_to_string(p).unwrap_or_default()),
                None => last_line(r.eof.as_deref().unwrap_or("")),
            };
            // Err((error, crashed)): a crash may be retried, a reported failure not.
            let result = match (&r.last, status.success()) {
                (Some(Ok(())), true) => Ok(()),
                (Some(Err(e)), _) => Err((e.clone(), false)),
                (Some(Ok(())), false) | (None, _) => Err((format!("worker exited with {status}: {stderr_tail}"), true)),
            };
            match result {
                Ok(()) => {
                    ok += 1;
                    let o = outcomes[r.idx].take().expect("an ok outcome was stored");
                    finish(r.idx, o, &mut outcomes, &mut on_event);
                }
                Err((e, true)) if r.attempt < max_attempts => {
                    outcomes[r.idx] = None;
                    on_event(Event::Retrying { idx: r.idx, error: &e });
                    queue.push_back((r.idx, r.attempt + 1));
                }
                Err((error, _)) => {
                    failed += 1;
                    outcomes[r.idx] = None;
                    finish(r.idx, Outcome::Failed { error, attempts: r.attempt, wall_s: r.started.elapsed().as_secs_f64() }, &mut outcomes, &mut on_event);
                }
            }
        }
        if changed || last_tick.elapsed() >= Duration::from_millis(100) {
            on_event(Event::Tick { running: running.len(), ok, failed });
            last_tick = Instant::now();
        }
    }
    on_event(Event::Tick { running: 0, ok, failed });
    outcomes.into_iter().map(|o| o.unwrap_or(Outcome::Unfinished)).collect()
}

#[cfg(test)]
mod tests {
    //! The pool's protocol with shell scripts standing in for the binary: which ends
    //! are retried, and that a stop ends a worker's whole process group.
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[derive(Debug, Clone, Serialize, Deserialize)]
    struct ShTask;

    #[derive(Debug, Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum ShMsg {
        Done(u32),
        Failed(String),
    }

    impl Task for ShTask {
        type Msg = ShMsg;
        type Output = u32;
        const SUBCOMMAND: &'static str = "x";
        fn outcome(msg: &ShMsg) -> Option<Result<u32, String>> {
            Some(match msg {
                ShMsg::Done(n) => Ok(*n),
                ShMsg::Failed(e) => Err(e.clone()),
            })
        }
    }

    /// A script that appends a line to `runs` each time it starts, then does `body`.
    fn script(dir: &Path, name: &str, body: &str) -> (PathBuf, PathBuf) {
        let runs = dir.join(format!("{name}.runs"));
        let p = dir.join(format!("{name}.sh"));
        std::fs::write(&p, format!("#!/bin/sh\necho run >> '{}'\n{body}\n", runs.display())).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        (p, runs)
    }

    fn runs(p: &Path) -> usize {
        std::fs::read_to_string(p).map(|t| t.lines().count()).unwrap_or(0)
    }

    /// Runs one task of `exe` with 2 attempts; the outcome and the number of retries.
    fn run_one(exe: &Path, stop: &(dyn Fn() -> bool + Sync)) -> (Outcome<u32>, usize) {
        let opts = PoolOptions { exe, workers: 1, max_attempts: 2, stop };
        let mut retries = 0;
        let mut o = run(&opts, &[ShTask], |ev| {
            if let Event::Retrying { .. } = ev {
                retries += 1;
            }
        });
        (o.remove(0), retries)
    }

    #[test]
    fn a_reported_failure_is_final_at_once_and_a_crash_is_retried() {
        let tmp = tempfile::tempdir().unwrap();
        let (ok, ok_runs) = script(tmp.path(), "ok", r#"echo '{"done":7}'"#);
        assert!(matches!(run_one(&ok, &|| false), (Outcome::Ok(7), 0)));
        assert_eq!(runs(&ok_runs), 1);

        // The task says why it failed (bad input): deterministic, not tried again.
        let (bad, bad_runs) = script(tmp.path(), "bad", "echo 'noise that is not a message'\necho '{\"failed\":\"windows.csv: field x is NaN\"}'\nexit 1");
        match run_one(&bad, &|| false) {
            (Outcome::Failed { error, attempts: 1, .. }, 0) => assert_eq!(error, "windows.csv: field x is NaN"),
            other => panic!("{other:?}"),
        }
        assert_eq!(runs(&bad_runs), 1, "a reported failure must not be retried");

        // Killed without its last word: a crash, tried again, then failed for good.
        let (crash, crash_runs) = script(tmp.path(), "crash", "echo 'dying' >&2\nkill -9 $$");
        match run_one(&crash, &|| false) {
            (Outcome::Failed { error, attempts: 2, .. }, 1) => assert!(error.contains("signal: 9") && error.contains("dying"), "{error}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(runs(&crash_runs), 2);

        // Exit 0 without a message is a crash too (it never said it finished).
        let (silent, silent_runs) = script(tmp.path(), "silent", "exit 0");
        assert!(matches!(run_one(&silent, &|| false), (Outcome::Failed { attempts: 2, .. }, 1)));
        assert_eq!(runs(&silent_runs), 2);
    }

    fn alive(pid: i32) -> bool {
        // A zombie (killed, not yet reaped by init) counts as gone.
        std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| s.rsplit(')').next().is_some_and(|r| !r.trim_start().starts_with('Z')))
    }

    #[test]
    fn a_stop_ends_the_worker_and_what_it_started_and_reports_the_task_unfinished() {
        let tmp = tempfile::tempdir().unwrap();
        let pids = tmp.path().join("pids");
        let (exe, _) = script(tmp.path(), "slow", &format!("sleep 60 &\necho $! > '{0}.tmp'\necho $$ >> '{0}.tmp'\nmv '{0}.tmp' '{0}'\nwait", pids.display()));
        let (o, retries) = run_one(&exe, &|| pids.is_file());
        assert!(matches!(o, Outcome::Unfinished) && retries == 0, "{o:?}");
        let pids: Vec<i32> = std::fs::read_to_string(&pids).unwrap().lines().map(|l| l.parse().unwrap()).collect();
        assert_eq!(pids.len(), 2);
        let t0 = Instant::now();
        while pids.iter().any(|&p| alive(p)) && t0.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(20));
        }
        for p in pids {
            assert!(!alive(p), "process {p} of the stopped worker is still running");
        }
    }
}
