//! A NaN in a bench dataset: one clear error naming the file, the sample and
//! the field, printed once, before any job runs; no README of empty tables, nothing
//! retried. (That a failure a worker reports is never retried, and a crash is, is
//! tested on the pool itself in `worker::tests`.)
use crate::bench_support::*;

#[test]
fn a_nan_in_a_bench_dataset_is_one_error_before_any_job() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), ERM_TINY_GRID);
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    let o = std::process::Command::new(bin()).arg("simulate").arg(&suite).args(["--preset", "tiny", "--jobs", "2"]).arg("--out").arg(&data).arg("--nets").arg(&nets).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // d_a_m of the first window step of domain A's first sample becomes NaN; domain.json
    // is untouched, so the dataset still counts as current.
    let wp = data.join("A/windows.csv");
    let text = std::fs::read_to_string(&wp).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    assert!(lines[0].starts_with("sample_id,step,t_s,s_a_m,d_a_m"), "{}", lines[0]);
    let mut cells: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    let sample = cells[0].clone();
    cells[4] = "NaN".into();
    lines[1] = cells.join(",");
    std::fs::write(&wp, lines.join("\n") + "\n").unwrap();

    let o = bench_cmd(&suite, &out, &data, &nets).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{text}");
    let want = format!("the dataset of domain A is unusable, so no job was run: {}: sample {sample}: step 0: field d_a_m is NaN, not a finite number (delete {} to simulate it again)", wp.display(), data.join("A").display());
    assert!(text.contains(&want), "expected\n{want}\nin\n{text}");
    assert_eq!(text.matches("not a finite number").count(), 1, "the error is printed once:\n{text}");
    assert!(!text.contains("retrying") && !text.contains("FAILED"), "{text}");
    assert!(!out.join("README.md").exists() && !out.join("tables").exists(), "no README of empty tables");
    assert!(!out.join("jobs").exists(), "no job was started");
}

/// CTSDG on one source domain: every job fails the same deterministic way.
const ALL_FAIL: &str = r#"
[benchmark]
seeds = 2
methods = ["ctsdg"]
preset = "tiny"
[[benchmark.split]]
source = ["A"]
target = ["C"]
[benchmark.training.tiny]
max_epochs = 2
patience = 1
hparams = { phase1_epochs = 1 }
"#;

#[test]
fn when_every_job_fails_bench_gives_one_error_and_no_readme_of_empty_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), ALL_FAIL);
    let out = tmp.path().join("out");
    let o = bench_cmd(&suite, &out, &tmp.path().join("data"), &tmp.path().join("nets")).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(text.contains("error: all 2 job(s) failed, so no tables were written: "), "{text}");
    // Printed twice in all: once when the first job failed, once in the final error.
    assert_eq!(text.matches("at least 2 source domains").count(), 2, "{text}");
    assert!(text.contains("FAILED A / C ctsdg seed 1: the same error as A / C ctsdg seed 0") || text.contains("FAILED A / C ctsdg seed 0: the same error as A / C ctsdg seed 1"), "{text}");
    assert!(!text.contains("retrying"), "{text}");
    assert!(!out.join("README.md").exists() && !out.join("tables").exists(), "no README of empty tables");
    let lines = result_lines(&out);
    assert_eq!(lines.len(), 2);
    assert!(lines.iter().all(|l| l["status"] == "failed" && l["attempts"] == 1), "{lines:?}");
}
