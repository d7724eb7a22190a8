//! A model is trained once per (sources, method, seed, hyperparameters) and scored on
//! every target that uses it: two splits from the same source train one model per
//! seed (real SUMO datasets, real training); the job that reuses it scores exactly
//! what a separate training gives (same accuracies, same weights); a rerun after the
//! reusing jobs were lost loads the model again instead of training.
use crate::bench_support;
use bench_support::*;
use std::path::Path;

const SHARED: &str = r#"
[benchmark]
seeds = 2
methods = ["erm"]
preset = "tiny"
[[benchmark.split]]
source = ["A"]
each_target = ["B", "C"]
[benchmark.training.tiny]
max_epochs = 4
patience = 2
"#;

/// The same training, with only the split to C.
const SEPARATE: &str = r#"
[benchmark]
seeds = 2
methods = ["erm"]
preset = "tiny"
[[benchmark.split]]
source = ["A"]
target = ["C"]
[benchmark.training.tiny]
max_epochs = 4
patience = 2
"#;

fn line<'a>(lines: &'a [serde_json::Value], split: &str, seed: u64) -> &'a serde_json::Value {
    lines.iter().find(|l| l["split"] == split && l["seed_index"] == seed).unwrap_or_else(|| panic!("no line {split} seed {seed}"))
}

fn weights(out: &Path, key: &str) -> Vec<u8> {
    std::fs::read(out.join("jobs").join(key).join("model").join("weights.safetensors")).unwrap()
}

#[test]
fn bench_trains_a_shared_model_once_and_scores_it_as_a_separate_training_would() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, nets) = (tmp.path().join("data"), tmp.path().join("nets"));
    let shared_dir = tmp.path().join("shared");
    std::fs::create_dir_all(&shared_dir).unwrap();
    let suite = tiny_suite(&shared_dir, SHARED);
    let out = tmp.path().join("out-shared");
    run_ok(bench_cmd(&suite, &out, &data, &nets));
    let lines = result_lines(&out);
    assert_eq!(lines.len(), 4);
    assert!(lines.iter().all(|l| l["status"] == "ok"));
    // One training per seed: the job to B (first in plan order) trains, the job to C
    // reuses its model.
    let trained: Vec<&serde_json::Value> = lines.iter().filter(|l| l["offline"].get("model_from").is_none()).collect();
    assert_eq!(trained.len(), 2, "one training per seed: {lines:?}");
    for seed in [0, 1] {
        let (b, c) = (line(&lines, "A / B", seed), line(&lines, "A / C", seed));
        assert!(b["offline"].get("model_from").is_none());
        assert_eq!(c["offline"]["model_from"], b["key"], "seed {seed}");
        // The same model: training record and weights.
        for f in ["val_acc", "epochs_run", "best_epoch", "train_s"] {
            assert_eq!(b["offline"][f], c["offline"][f], "{f}");
        }
        assert_eq!(weights(&out, b["key"].as_str().unwrap()), weights(&out, c["key"].as_str().unwrap()));
        // Its job log says so; the trainer's does not.
        let job: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("jobs").join(c["key"].as_str().unwrap()).join("job.json")).unwrap()).unwrap();
        assert_eq!(job["model_from"], b["key"]);
    }

    // A separate training of the split to C (same job keys, nothing shared) scores the
    // same.
    let sep_dir = tmp.path().join("separate");
    std::fs::create_dir_all(&sep_dir).unwrap();
    let sep_suite = tiny_suite(&sep_dir, SEPARATE);
    let sep = tmp.path().join("out-separate");
    run_ok(bench_cmd(&sep_suite, &sep, &data, &nets));
    let sep_lines = result_lines(&sep);
    assert_eq!(sep_lines.len(), 2);
    for seed in [0, 1] {
        let (c, s) = (line(&lines, "A / C", seed), line(&sep_lines, "A / C", seed));
        assert_eq!(c["key"], s["key"], "the same job");
        assert!(s["offline"].get("model_from").is_none(), "trained by itself");
        for f in ["accuracy", "nll", "n", "per_domain", "val_acc", "epochs_run", "best_epoch", "stopped_early", "converged", "degenerate"] {
            assert_eq!(c["offline"][f], s["offline"][f], "seed {seed}: {f}");
        }
        assert_eq!(weights(&out, c["key"].as_str().unwrap()), weights(&sep, s["key"].as_str().unwrap()));
    }
    let table = |o: &Path| {
        let readme = std::fs::read_to_string(o.join("README.md")).unwrap();
        markdown_table(&readme, "Target accuracy").1.into_iter().find(|r| r[0] == "A / C").unwrap()
    };
    assert_eq!(table(&out), table(&sep), "the same table row");

    // The Slurm executor's path without a cluster: its prepare step writes the task
    // lists (each model's jobs one unit: one task per seed here), and each task runs
    // its unit trainer first; the results equal the local run's.
    let sl = tmp.path().join("out-slurm");
    let lists = sl.join("slurm");
    std::fs::create_dir_all(&lists).unwrap();
    let args = serde_json::json!({
        "run": {"scenario": suite, "out": sl, "preset": null, "train_preset": null, "force": false, "workers": 2, "data_dir": data, "nets_root": nets, "exe": bin()},
        "train_list": [lists.join("train.tasks.json"), 1],
        "closed_loop_list": [lists.join("closed-loop.tasks.json"), 1],
    });
    std::fs::write(lists.join("prepare.json"), args.to_string()).unwrap();
    let slurm_cmd = |a: &[&std::ffi::OsStr]| {
        let mut c = std::process::Command::new(bin());
        c.arg("bench-slurm").args(a);
        run_ok(c)
    };
    slurm_cmd(&["prepare".as_ref(), format!("@{}", lists.join("prepare.json").display()).as_ref()]);
    let list: serde_json::Value = serde_json::from_slice(&std::fs::read(lists.join("train.tasks.json")).unwrap()).unwrap();
    assert_eq!(list["units"], serde_json::json!([2, 2]), "{list}");
    for i in ["0", "1"] {
        slurm_cmd(&["task".as_ref(), lists.join("train.tasks.json").as_os_str(), i.as_ref()]);
    }
    let mut c = std::process::Command::new(bin());
    c.args(["bench", "collect"]).arg(&sl);
    run_ok(c);
    let sl_lines = result_lines(&sl);
    assert_eq!(sl_lines.len(), 4);
    for l in &lines {
        let s = sl_lines.iter().find(|x| x["key"] == l["key"]).unwrap();
        assert_eq!(s["offline"]["accuracy"], l["offline"]["accuracy"]);
        assert_eq!(s["offline"].get("model_from"), l["offline"].get("model_from"), "{}", l["split"]);
    }

    // Resume: the jobs that reused the model are lost (no `done`, no line); the rerun
    // runs only them, and they load the model again (no training).
    let mut kept = String::new();
    for l in &lines {
        if l["split"] == "A / C" {
            std::fs::remove_file(out.join("jobs").join(l["key"].as_str().unwrap()).join("done")).unwrap();
        } else {
            kept += &format!("{l}\n");
        }
    }
    std::fs::write(out.join("results.jsonl"), kept).unwrap();
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("4 jobs: 2 run now, 2 already done, 0 failed"), "{stdout}");
    let again = result_lines(&out);
    for seed in [0, 1] {
        let (before, after) = (line(&lines, "A / C", seed), line(&again, "A / C", seed));
        assert_eq!(after["offline"]["model_from"], before["offline"]["model_from"]);
        assert_eq!(after["offline"]["accuracy"], before["offline"]["accuracy"]);
    }
}
