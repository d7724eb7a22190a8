//! A tiny suite end to end through the real binary (real SUMO for three small
//! datasets, real training of two methods with two seeds): every job leaves a done
//! marker, a model and one result line; tables and plots are written; a rerun runs
//! nothing and leaves every file byte-identical; piped, it prints plain
//! progress lines; another preset's data directory is refused.
use crate::bench_support;
use crate::common;
use bench_support::*;
use common::tree;

#[test]
fn bench_tiny_suite_runs_end_to_end_and_a_rerun_runs_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), TWO_BY_TWO);
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    let mut first = bench_cmd(&suite, &out, &data, &nets);
    first.env("CTSDG_PROGRESS_S", "0");
    let o = run_ok(first);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("12 jobs: 12 run now, 0 already done, 0 failed"), "{stdout}");
    // Piped (not a terminal): what will be simulated, then plain progress lines.
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("simulating 3 domain(s) (A, B, C) into") && stderr.contains("extraction preset 'tiny' (12 samples per class"), "{stderr}");
    assert!(stderr.lines().any(|l| l.starts_with("bench datasets: ") && l.contains("/3 domains")), "{stderr}");
    assert!(stderr.lines().any(|l| l.starts_with("bench: 0/12 jobs (0%)")), "{stderr}");
    assert!(stderr.lines().any(|l| l.starts_with("bench: 12/12 jobs (100%)")), "{stderr}");
    assert!(stderr.lines().any(|l| l.starts_with("bench: ") && l.contains("jobs/") && l.contains("ETA")), "rate and ETA: {stderr}");
    // bench.json holds no absolute path.
    let plan = std::fs::read_to_string(out.join("bench.json")).unwrap();
    let plan_json: serde_json::Value = serde_json::from_str(&plan).unwrap();
    assert_eq!(plan_json["data_dir"], "../data");
    assert!(!plan.contains(&tmp.path().display().to_string()), "an absolute path in bench.json");

    // 3 splits x 2 methods x 2 seeds, each once, each with a model and a done marker.
    let lines = result_lines(&out);
    assert_eq!(lines.len(), 12);
    let mut keys: Vec<&str> = lines.iter().map(|l| l["key"].as_str().unwrap()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), 12);
    let windows = |d: &str| std::fs::read_to_string(data.join(d).join("interactions.csv")).unwrap().lines().count() - 1;
    for l in &lines {
        assert_eq!(l["status"], "ok", "{l}");
        let acc = l["offline"]["accuracy"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&acc));
        let target = l["split"].as_str().unwrap().rsplit(" / ").next().unwrap();
        assert_eq!(l["offline"]["n"].as_u64().unwrap() as usize, windows(target), "every target window is scored");
        let dir = out.join("jobs").join(l["key"].as_str().unwrap());
        assert!(dir.join("done").is_file() && dir.join("model/weights.safetensors").is_file());
    }
    for d in ["A", "B", "C"] {
        assert!(data.join(d).join("domain.json").is_file());
    }

    // Tables in three formats and the README.
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let (header, rows) = markdown_table(&readme, "Target accuracy");
    assert_eq!(header, ["Source / Target", "ctsdg", "erm"]);
    let labels: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(labels, ["B,C / A", "A,C / B", "A,B / C", "Average"]);
    for ext in ["md", "csv", "tex"] {
        assert!(out.join("tables").join(format!("accuracy.{ext}")).is_file());
    }
    let tex = std::fs::read_to_string(out.join("tables/accuracy.tex")).unwrap();
    assert!(tex.contains("\\begin{tabular}") && tex.contains("A,B / C"));

    // Plots: bars, and the t-SNE of both methods' latents (SVG and a real PNG).
    for stem in ["accuracy", "tsne-ctsdg", "tsne-erm"] {
        let svg = std::fs::read_to_string(out.join("plots").join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg"), "{stem}.svg");
        let png = std::fs::read(out.join("plots").join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..4], b"\x89PNG", "{stem}.png");
        assert!(readme.contains(&format!("plots/{stem}.svg")), "README links {stem}");
    }
    let pts = std::fs::read_to_string(out.join("plots/tsne-ctsdg.csv")).unwrap();
    let expect: usize = ["A", "B", "C"].iter().map(|d| windows(d).min(12)).sum();
    assert_eq!(pts.lines().count(), 1 + expect, "up to 12 windows of each of the split's 3 domains");

    // A rerun finds everything done: nothing trained, and every file of the output
    // directory (results.jsonl, bench.json, run.json, README.md, tables, plots, jobs)
    // byte-identical.
    let before = tree(&out);
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("12 jobs: 0 run now, 12 already done, 0 failed"), "{stdout}");
    let after = tree(&out);
    assert_eq!(before.keys().collect::<Vec<_>>(), after.keys().collect::<Vec<_>>());
    for (k, v) in &before {
        assert!(after[k] == *v, "{k} changed on a rerun");
    }

    // The data directory holds preset 'tiny': another extraction preset is refused
    // before anything is simulated, by bench and by simulate.
    let data_before = tree(&data);
    let mut other = bench_cmd(&suite, &out, &data, &nets);
    other.args(["--data-preset", "quick"]);
    let o = other.output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("holds data of another preset or suite (A: preset 'tiny' of suite 'tiny'") && err.contains("--force"), "{err}");
    let o = std::process::Command::new(bin()).arg("simulate").arg(&suite).args(["--preset", "quick", "--domain", "A"]).arg("--out").arg(&data).arg("--nets").arg(&nets).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not preset 'quick' of suite 'tiny'"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(tree(&data) == data_before, "the refused runs left the data untouched");
}

