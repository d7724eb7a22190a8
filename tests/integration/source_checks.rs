//! `train --source RB50,RB50` loaded one domain twice and
//! passed CTSDG's "at least 2 source domains" check; a source domain with empty CSVs
//! was accepted (the model trained on the other alone, under a config.json listing
//! both); a domain with no pass window trained, and `evaluate` printed "accuracy
//! 0.0000 (6 windows)" with exit 0; `simulate` said only "time_limit" when it kept 0
//! windows of a class. Now each is an error (the one-class domain unless
//! `--allow-single-class`), and simulate warns with how to get more. Real binary,
//! real training, a real (short) SUMO run.
use crate::common;
use ctsdg_sim::sample::{Label, Sample};
use ctsdg_sim::nn::synthetic::synthetic_domains;
use std::path::Path;
use std::process::Command;

/// FT-1, FT-2 (both classes), `E` (no windows) and `P` (pass windows only).
fn dataset(dir: &Path) {
    let all = synthetic_domains(&["FT-1", "FT-2", "P"], 40, 3);
    let write = |name: &str, s: Vec<Sample>| {
        std::fs::create_dir_all(dir.join(name)).unwrap();
        ctsdg_sim::dataset::write_domain(&dir.join(name), &s).unwrap();
    };
    for d in ["FT-1", "FT-2"] {
        write(d, all.iter().filter(|s| s.domain == d).cloned().collect());
    }
    write("E", Vec::new());
    let p: Vec<Sample> = all.iter().filter(|s| s.domain == "P" && s.label == Label::Pass).cloned().collect();
    assert!(p.len() > 5);
    write("P", p);
}

fn run(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(common::bin()).args(args).output().unwrap();
    (o.status.code(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}

fn train(data: &Path, source: &str, method: &str, out: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let mut a = vec!["train", "--data", data.to_str().unwrap(), "--source", source, "--method", method, "--epochs", "3", "--out", out.to_str().unwrap(), "--quiet"];
    if method == "ctsdg" {
        a.extend(["--hparam", "phase1_epochs=1"]);
    }
    a.extend(extra);
    run(&a)
}

#[test]
fn a_source_named_twice_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    dataset(&data);
    let out = tmp.path().join("model");
    let (code, text) = train(&data, "FT-1,FT-1", "ctsdg", &out, &[]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("domain 'FT-1' is named twice"), "{text}");
    assert!(!out.exists());
    let (code, text) = train(&data, "FT-1,FT-2", "erm", &out, &[]);
    assert_eq!(code, Some(0), "{text}");
    let (code, text) = run(&["evaluate", "--model", out.to_str().unwrap(), "--data", data.to_str().unwrap(), "--target", "FT-2,FT-2"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("domain 'FT-2' is named twice") && !text.contains("accuracy"), "{text}");
}

#[test]
fn a_domain_without_windows_or_without_both_classes_is_refused_by_train_and_evaluate() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    dataset(&data);
    let m = tmp.path().join("model");
    // No windows: always an error, flag or not.
    for extra in [&[][..], &["--allow-single-class"][..]] {
        let (code, text) = train(&data, "FT-1,E", "ctsdg", &m, extra);
        assert_eq!(code, Some(1), "{text}");
        assert!(text.contains("domain E: no windows") && !text.contains("--allow-single-class"), "the flag does not help here: {text}");
        assert!(!m.exists(), "no model directory for a refused run");
    }
    // One class only: an error naming the counts and the flag...
    let (code, text) = train(&data, "FT-1,P", "ctsdg", &m, &[]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("domain P: ") && text.contains(" pass and 0 yield windows") && text.contains("pass --allow-single-class to train on it anyway"), "{text}");
    // ...and with the flag it trains.
    let (code, text) = train(&data, "FT-1,P", "erm", &m, &["--allow-single-class"]);
    assert_eq!(code, Some(0), "{text}");
    let good = tmp.path().join("good");
    let (code, text) = train(&data, "FT-1,FT-2", "erm", &good, &[]);
    assert_eq!(code, Some(0), "{text}");
    let eval = |target: &str, extra: &[&str]| {
        let mut a = vec!["evaluate", "--model", good.to_str().unwrap(), "--data", data.to_str().unwrap(), "--target", target];
        a.extend(extra);
        run(&a)
    };
    let (code, text) = eval("FT-2,P", &[]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("target domains") && text.contains("domain P: ") && !text.contains("accuracy"), "{text}");
    let (code, text) = eval("E", &["--allow-single-class"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("domain E: no windows"), "{text}");
    let (code, text) = eval("FT-2,P", &["--allow-single-class"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("  P: accuracy"), "{text}");
}

#[test]
fn simulate_warns_about_a_class_below_its_target_and_says_how_to_get_more() {
    let tmp = tempfile::tempdir().unwrap();
    // 30 simulated seconds: too short for a single resolved pair.
    let scen = common::scenario_with(tmp.path(), "paper.toml", "[extraction.short]\nsamples_per_class = 20\ntime_limit_s = 30\n");
    let (ds, nets) = (tmp.path().join("ds"), tmp.path().join("nets"));
    let o = Command::new(common::bin())
        .args(["simulate", scen.to_str().unwrap(), "--preset", "short", "--domain", "FT-1", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let rec = ctsdg_sim::dataset::load_record(&ds.join("FT-1")).unwrap();
    assert!(rec.counts.kept[0] < 20 && rec.counts.kept[1] < 20, "{:?}", rec.counts);
    for (c, class) in [(0, "yield"), (1, "pass")] {
        let line = err.lines().find(|l| l.starts_with(&format!("warning: FT-1: kept {} of 20 {class} windows wanted", rec.counts.kept[c]))).unwrap_or_else(|| panic!("no {class} warning in:\n{err}"));
        assert!(line.contains("raise time_limit_s in [extraction.short]") && line.contains("(now 30 s)") && line.contains("demand.veh_per_hour"), "{line}");
        if rec.counts.kept[c] == 0 {
            assert!(line.contains("--allow-single-class"), "{line}");
        }
    }
}
