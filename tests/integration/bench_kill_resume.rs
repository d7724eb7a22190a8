//! A benchmark killed with SIGKILL mid-run loses at most its jobs in flight: the rerun
//! skips every job that had finished, runs the rest, and ends in exactly the table of
//! an uninterrupted run of the same grid.
use crate::bench_support;
use bench_support::*;
use std::time::{Duration, Instant};

fn done_jobs(out: &std::path::Path) -> Vec<String> {
    let Ok(rd) = std::fs::read_dir(out.join("jobs")) else { return Vec::new() };
    let mut v: Vec<String> = rd.filter_map(|e| e.ok()).filter(|e| e.path().join("done").is_file()).map(|e| e.file_name().into_string().unwrap()).collect();
    v.sort();
    v
}

#[test]
fn bench_sigkill_mid_run_then_rerun_gives_the_table_of_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let grid = TWO_BY_TWO.replace("seeds = 2", "seeds = 3");
    let suite = tiny_suite(tmp.path(), &grid);
    let (data, nets) = (tmp.path().join("data"), tmp.path().join("nets"));
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let total = 3 * 2 * 3;

    // The reference: one uninterrupted run (it also simulates the shared datasets).
    run_ok(bench_cmd(&suite, &a, &data, &nets));
    assert_eq!(done_jobs(&a).len(), total);

    // Kill -9 once a few jobs are done.
    let mut cmd = bench_cmd(&suite, &b, &data, &nets);
    cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null());
    let mut child = cmd.spawn().unwrap();
    let t0 = Instant::now();
    loop {
        if done_jobs(&b).len() >= 4 {
            child.kill().unwrap(); // SIGKILL
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "the bench finished before it could be killed");
        assert!(t0.elapsed() < Duration::from_secs(60), "no job finished within a minute");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait().unwrap();
    // The kernel kills the workers with their parent (PR_SET_PDEATHSIG; they also
    // watch their stdin, which closes).
    std::thread::sleep(Duration::from_millis(500));
    let done_at_kill = done_jobs(&b);
    assert!(done_at_kill.len() >= 4 && done_at_kill.len() < total, "{} of {total} done at the kill", done_at_kill.len());
    let mtimes: Vec<_> = done_at_kill.iter().map(|k| std::fs::metadata(b.join("jobs").join(k).join("result.json")).unwrap().modified().unwrap()).collect();

    // Resume.
    let o = run_ok(bench_cmd(&suite, &b, &data, &nets));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let expect = format!("{total} jobs: {} run now, {} already done, 0 failed", total - done_at_kill.len(), done_at_kill.len());
    assert!(stdout.contains(&expect), "expected '{expect}' in\n{stdout}");
    for (k, t) in done_at_kill.iter().zip(&mtimes) {
        let now = std::fs::metadata(b.join("jobs").join(k).join("result.json")).unwrap().modified().unwrap();
        assert_eq!(&now, t, "job {k} was done before the kill and must not run again");
    }
    // Every job has exactly one ok line.
    let lines = result_lines(&b);
    let mut keys: Vec<String> = lines.iter().filter(|l| l["status"] == "ok").map(|l| l["key"].as_str().unwrap().to_string()).collect();
    keys.sort();
    assert_eq!(keys, done_jobs(&a));

    // Same tables as the uninterrupted run.
    let csv_a = std::fs::read_to_string(a.join("tables/accuracy.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.join("tables/accuracy.csv")).unwrap();
    assert_eq!(csv_a.lines().count(), 1 + 3 + 1, "header, 3 splits, average");
    assert_eq!(csv_a, csv_b);
    let ra = std::fs::read_to_string(a.join("README.md")).unwrap();
    let rb = std::fs::read_to_string(b.join("README.md")).unwrap();
    assert_eq!(markdown_table(&ra, "Target accuracy"), markdown_table(&rb, "Target accuracy"));
}
