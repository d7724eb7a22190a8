//! Ctrl-C, SIGKILL and a second run on the same directory, with the real `simulate` and
//! `bench` on the tiny three-domain suite: a Ctrl-C is sent to the run's
//! process group as a terminal sends it (and a SIGTERM to the parent alone), while a
//! worker is in flight. Then no process
//! of the run is left (checked by pid), no temporary directory remains, the command
//! said what it finished and how to resume, and the rerun's files are byte-identical
//! to an uninterrupted run's. A second run on a directory in use is refused, naming
//! the first run's pid; a killed run's lock is taken over.
use crate::bench_support::{self, bin, tiny_suite, ERM_TINY_GRID};
use crate::common::tree;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Pid -> (parent pid, state) of every process, from /proc.
fn processes() -> Vec<(i32, i32, char, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r.trim_start().to_string()) else { continue };
        let mut f = rest.split_whitespace();
        let state = f.next().and_then(|s| s.chars().next()).unwrap_or('?');
        let ppid = f.next().and_then(|s| s.parse().ok()).unwrap_or(0);
        let cmd = std::fs::read(e.path().join("cmdline")).map(|b| String::from_utf8_lossy(&b).replace('\0', " ")).unwrap_or_default();
        out.push((pid, ppid, state, cmd));
    }
    out
}

/// Every live descendant of `root` with its command line.
fn descendants(root: i32) -> Vec<(i32, String)> {
    let all = processes();
    let mut found = vec![root];
    let mut out = Vec::new();
    let mut i = 0;
    while i < found.len() {
        for (pid, ppid, state, cmd) in &all {
            if *ppid == found[i] && *state != 'Z' {
                found.push(*pid);
                out.push((*pid, cmd.clone()));
            }
        }
        i += 1;
    }
    out
}

fn alive(pid: i32) -> bool {
    processes().iter().any(|(p, _, state, _)| *p == pid && *state != 'Z')
}

fn wait_for(what: &str, secs: u64, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(t0.elapsed() < Duration::from_secs(secs), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Hidden directories (the simulation's temporary ones) in `dir`.
fn hidden_dirs(dir: &Path) -> Vec<String> {
    let Ok(rd) = std::fs::read_dir(dir) else { return Vec::new() };
    rd.flatten().filter(|e| e.path().is_dir() && e.file_name().to_string_lossy().starts_with('.')).map(|e| e.file_name().to_string_lossy().into_owned()).collect()
}

/// A started run: its own process group (as a shell starts a foreground job), output
/// in files.
struct Run {
    child: Child,
    out: PathBuf,
    err: PathBuf,
}

fn start(mut c: Command, logs: &Path, name: &str) -> Run {
    use std::os::unix::process::CommandExt;
    let (out, err) = (logs.join(format!("{name}.out")), logs.join(format!("{name}.err")));
    c.stdout(Stdio::from(std::fs::File::create(&out).unwrap())).stderr(Stdio::from(std::fs::File::create(&err).unwrap())).stdin(Stdio::null()).process_group(0);
    Run { child: c.spawn().unwrap(), out, err }
}

impl Run {
    fn pid(&self) -> i32 {
        self.child.id() as i32
    }
    /// Ctrl-C at a terminal: SIGINT to the whole foreground process group.
    fn ctrl_c(&self) {
        assert_eq!(unsafe { libc::kill(-self.pid(), libc::SIGINT) }, 0);
    }
    /// Waits (at most 2 minutes); exit code, stdout + stderr.
    fn finish(mut self) -> (i32, String) {
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(t0.elapsed() < Duration::from_secs(120), "the run did not end");
            std::thread::sleep(Duration::from_millis(20));
        };
        let text = std::fs::read_to_string(&self.out).unwrap() + &std::fs::read_to_string(&self.err).unwrap();
        (status.code().unwrap_or(-1), text)
    }
}

fn workers_of(pid: i32, sub: &str) -> Vec<i32> {
    descendants(pid).into_iter().filter(|(_, c)| c.contains(sub)).map(|(p, _)| p).collect()
}

fn assert_all_gone(pids: &[i32], what: &str) {
    wait_for(&format!("{what} to end"), 10, || pids.iter().all(|&p| !alive(p)));
}

fn simulate_cmd(suite: &Path, out: &Path, nets: &Path) -> Command {
    let mut c = Command::new(bin());
    c.arg("simulate").arg(suite).args(["--preset", "tiny", "--jobs", "1"]).arg("--out").arg(out).arg("--nets").arg(nets);
    c
}

#[test]
fn simulate_ctrl_c_sigkill_and_a_second_run_then_the_rerun_resumes_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), "");
    let nets = tmp.path().join("nets");
    let (reference, out) = (tmp.path().join("reference"), tmp.path().join("out"));
    let o = simulate_cmd(&suite, &reference, &nets).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // A temporary directory left by an earlier killed run, as run_domain names them.
    std::fs::create_dir_all(out.join(".C.Ab12Cd")).unwrap();
    std::fs::write(out.join(".C.Ab12Cd/windows.csv"), "half").unwrap();

    // 1. Ctrl-C while B simulates (one worker: A done, B in flight, C not started).
    let run = start(simulate_cmd(&suite, &out, &nets), tmp.path(), "first");
    let mut seen = Vec::new();
    wait_for("domain A done and B in flight", 120, || {
        for p in workers_of(run.pid(), "sim-worker") {
            if !seen.contains(&p) {
                seen.push(p);
            }
        }
        out.join("A/domain.json").is_file() && hidden_dirs(&out).iter().any(|d| d.starts_with(".B.")) && !workers_of(run.pid(), "sim-worker").is_empty()
    });
    assert!(!hidden_dirs(&out).contains(&".C.Ab12Cd".to_string()), "the stale temporary directory was removed at the start");
    let in_flight = descendants(run.pid());
    run.ctrl_c();
    let (rc, text) = run.finish();
    assert_eq!(rc, 130, "{text}");
    assert!(!text.contains("libsumo"), "the workers must not see the Ctrl-C:\n{text}");
    assert!(text.contains("interrupted: 1 of 3 domain(s) are done (A); not finished: B, C; run the same command again to resume"), "{text}");
    assert_all_gone(&seen.iter().copied().chain(in_flight.iter().map(|(p, _)| *p)).collect::<Vec<_>>(), "the interrupted run's workers");
    assert_eq!(hidden_dirs(&out), Vec::<String>::new(), "no temporary directory stays");
    assert!(!out.join("B").exists() && !out.join("C").exists());

    // SIGTERM (`kill PID`, to the parent alone) ends the run the same way.
    let run = start(simulate_cmd(&suite, &out, &nets), tmp.path(), "term");
    wait_for("B in flight", 120, || hidden_dirs(&out).iter().any(|d| d.starts_with(".B.")) && !workers_of(run.pid(), "sim-worker").is_empty());
    let workers = workers_of(run.pid(), "sim-worker");
    assert_eq!(unsafe { libc::kill(run.pid(), libc::SIGTERM) }, 0);
    let (rc, text) = run.finish();
    assert_eq!(rc, 130, "{text}");
    assert!(text.contains("interrupted: 1 of 3 domain(s) are done (A); not finished: B, C;") && text.contains("kept: A"), "{text}");
    assert_all_gone(&workers, "the terminated run's workers");
    assert_eq!(hidden_dirs(&out), Vec::<String>::new(), "no temporary directory stays");

    // 2. The rerun resumes (A kept) and is killed with SIGKILL while B is in flight; a
    // second run meanwhile is refused, naming the first one's pid.
    let run = start(simulate_cmd(&suite, &out, &nets), tmp.path(), "second");
    wait_for("B in flight", 120, || hidden_dirs(&out).iter().any(|d| d.starts_with(".B.")) && !workers_of(run.pid(), "sim-worker").is_empty());
    let o = simulate_cmd(&suite, &out, &nets).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("is in use by another ctsdg-sim run (pid {}: ", run.pid())) && err.contains("simulate"), "{err}");
    assert!(out.join("A/domain.json").is_file(), "the refused run changed nothing");
    let workers = workers_of(run.pid(), "sim-worker");
    assert_eq!(unsafe { libc::kill(run.pid(), libc::SIGKILL) }, 0);
    let (rc, text) = run.finish();
    assert_eq!(rc, -1, "killed: {text}");
    assert!(text.contains("1 domain(s) already simulated into") && text.contains("kept: A"), "{text}");
    // The kernel kills the workers of a dead parent (PR_SET_PDEATHSIG).
    assert_all_gone(&workers, "the killed run's workers");
    assert!(!hidden_dirs(&out).is_empty(), "a SIGKILL leaves the temporary directory of the domain in flight");

    // 3. The next run takes the killed run's lock over, removes its temporary
    // directory, keeps A and ends with the bytes of the uninterrupted run.
    let o = simulate_cmd(&suite, &out, &nets).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("kept: A") && text.contains("(kept from an earlier run)"), "{text}");
    assert_eq!(hidden_dirs(&out), Vec::<String>::new());
    let (a, b) = (tree(&reference), tree(&out));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(b[k] == *v, "{k} differs from the uninterrupted run");
    }
}


#[test]
fn bench_ctrl_c_while_simulating_and_while_training_then_the_rerun_gives_the_same_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), ERM_TINY_GRID);
    let nets = tmp.path().join("nets");
    let (ref_out, ref_data) = (tmp.path().join("ref"), tmp.path().join("ref-data"));
    let (out, data) = (tmp.path().join("out"), tmp.path().join("data"));
    bench_support::run_ok(bench_support::bench_cmd(&suite, &ref_out, &ref_data, &nets));

    // 1. Ctrl-C while the datasets simulate.
    let run = start(bench_support::bench_cmd(&suite, &out, &data, &nets), tmp.path(), "sim");
    wait_for("a simulation worker in flight", 120, || !hidden_dirs(&data).is_empty() && !workers_of(run.pid(), "sim-worker").is_empty());
    let pids: Vec<i32> = descendants(run.pid()).into_iter().map(|(p, _)| p).collect();
    // A second bench on the same --out meanwhile is refused, naming this one's pid.
    let o = bench_support::bench_cmd(&suite, &out, &data, &nets).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("{} is in use by another ctsdg-sim run (pid {}: ", out.display(), run.pid())), "{err}");
    run.ctrl_c();
    let (rc, text) = run.finish();
    assert_eq!(rc, 130, "{text}");
    assert!(!text.contains("libsumo") && !text.contains("failed"), "the workers must not see the Ctrl-C:\n{text}");
    assert!(text.contains("interrupted while simulating the datasets: ") && text.contains("run the same command again to resume"), "{text}");
    assert_all_gone(&pids, "the simulation workers");
    assert_eq!(hidden_dirs(&data), Vec::<String>::new(), "no temporary directory stays");

    // 2. The rerun: Ctrl-C once a job is done and another runs.
    let run = start(bench_support::bench_cmd(&suite, &out, &data, &nets), tmp.path(), "train");
    let done = |out: &Path| std::fs::read_dir(out.join("jobs")).map(|rd| rd.flatten().filter(|e| e.path().join("done").is_file()).count()).unwrap_or(0);
    wait_for("a job done and one in flight", 180, || done(&out) >= 1 && !workers_of(run.pid(), "bench-worker").is_empty());
    let pids: Vec<i32> = descendants(run.pid()).into_iter().map(|(p, _)| p).collect();
    run.ctrl_c();
    let (rc, text) = run.finish();
    assert_eq!(rc, 130, "{text}");
    let n = done(&out);
    assert!(n < 6, "the run ended before the Ctrl-C took effect: {text}");
    assert!(text.contains(&format!("interrupted: {n} of 6 jobs are done; run the same command again to resume")), "{text}");
    assert!(!text.contains("FAILED") && !text.contains("retrying"), "{text}");
    assert_all_gone(&pids, "the job workers");

    // 3. The last rerun finishes: the same datasets and tables as the uninterrupted run.
    let o = bench_support::run_ok(bench_support::bench_cmd(&suite, &out, &data, &nets));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains(&format!("6 jobs: {} run now, {n} already done, 0 failed", 6 - n)), "{stdout}");
    let (a, b) = (tree(&ref_data), tree(&data));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(b[k] == *v, "dataset file {k} differs from the uninterrupted run");
    }
    for t in ["accuracy.csv"] {
        let (x, y) = (std::fs::read(ref_out.join("tables").join(t)).unwrap(), std::fs::read(out.join("tables").join(t)).unwrap());
        assert!(x == y, "tables/{t} differs from the uninterrupted run");
    }
}
