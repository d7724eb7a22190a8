//! Scores by difficulty: every scored window's margin tag equals a recomputation from
//! the dataset's `windows.csv` and `interactions.csv` (with this file's own
//! time-to-arrival code), `cv-tta`'s own predictions are exactly the tags' rule, the
//! result lines' stratum counts are those of the tagged windows and add up to the
//! scored windows, and the report's strata tables' window counts add up to their
//! totals. A changed interactive threshold, or a result written before the strata,
//! re-scores the finished jobs from their saved models without training them again.
use crate::bench_support;
use bench_support::*;
use std::collections::BTreeMap;
use std::path::Path;

const GRID: &str = r#"
[benchmark]
seeds = 2
methods = ["erm", "cv-tta"]
preset = "tiny"
interactive_margin_s = 1.0
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
group = "lodo"
[benchmark.training.tiny]
max_epochs = 3
patience = 2
batch_size = 16
[benchmark.in_domain]
methods = ["erm", "cv-tta"]
train_fraction = 0.7
targets = ["A"]
[benchmark.tsne]
methods = ["erm"]
points_per_domain = 10
"#;

/// Constant-velocity time to arrival from the last two Frenét positions (10 Hz),
/// written here from the rule's definition: 0 at or past the conflict point, +inf for
/// a vehicle that stands or moves away.
fn tta(prev: f64, last: f64) -> f64 {
    if last >= 0.0 {
        return 0.0;
    }
    let v = (last - prev) / 0.1;
    if v > 0.0 { -last / v } else { f64::INFINITY }
}

/// Per sample of a domain directory: (margin s, cv-tta right, label is pass), from
/// `windows.csv` (steps 8 and 9) and `interactions.csv`.
fn recomputed(domain_dir: &Path) -> BTreeMap<String, (f64, bool, bool)> {
    let mut last: BTreeMap<String, [[f64; 2]; 2]> = BTreeMap::new(); // id -> [step 8, 9] x [s_a, s_b]
    let mut rd = csv::Reader::from_path(domain_dir.join("windows.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (id, step, sa, sb) = (col("sample_id"), col("step"), col("s_a_m"), col("s_b_m"));
    for r in rd.records() {
        let r = r.unwrap();
        let k: usize = r[step].parse().unwrap();
        if k >= 8 {
            // Datasets hold f32 windows.
            let v = |i: usize| r[i].parse::<f32>().unwrap() as f64;
            last.entry(r[id].to_string()).or_default()[k - 8] = [v(sa), v(sb)];
        }
    }
    let mut rd = csv::Reader::from_path(domain_dir.join("interactions.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let (id, label) = (h.iter().position(|x| x == "sample_id").unwrap(), h.iter().position(|x| x == "label").unwrap());
    rd.records()
        .map(|r| {
            let r = r.unwrap();
            let w = last[&r[id]];
            let (ta, tb) = (tta(w[0][0], w[1][0]), tta(w[0][1], w[1][1]));
            let margin = match (ta.is_infinite(), tb.is_infinite()) {
                (true, true) => 0.0,
                (true, false) | (false, true) => 30.0,
                _ => (ta - tb).abs().min(30.0),
            };
            let pass = &r[label] == "pass";
            (r[id].to_string(), (margin, (tb - ta > 0.0) == pass, pass))
        })
        .collect()
}

/// `scored.csv` of a job: sample id -> (margin, cv right, method right, label pass).
fn scored(job_dir: &Path) -> BTreeMap<String, (f64, bool, bool, bool)> {
    let mut rd = csv::Reader::from_path(job_dir.join("scored.csv")).unwrap();
    rd.records()
        .map(|r| {
            let r = r.unwrap();
            (r[0].to_string(), (r[3].parse().unwrap(), r[4].parse().unwrap(), r[5].parse().unwrap(), &r[2] == "pass"))
        })
        .collect()
}

fn stratum(m: f64) -> usize {
    if m < 0.5 {
        0
    } else if m < 1.0 {
        1
    } else if m < 2.0 {
        2
    } else {
        3
    }
}

/// The window count in a strata table header (`... (N windows, P%)` / `all (N windows)`).
fn header_count(h: &str) -> f64 {
    let open = h.rfind('(').unwrap();
    h[open + 1..].split(' ').next().unwrap().parse().unwrap()
}

fn ok_scored_lines(out: &Path) -> Vec<serde_json::Value> {
    result_lines(out).into_iter().filter(|l| l["status"] == "ok" && l["offline"].is_object()).collect()
}

#[test]
fn margin_tags_equal_a_recomputation_from_windows_csv_and_strata_add_up() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), GRID);
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    run_ok(bench_cmd(&suite, &out, &data, &nets));
    let lines = ok_scored_lines(&out);
    assert_eq!(lines.len(), 3 * 2 * 2 + 2 * 2, "LODO and in-domain A, 2 methods, 2 seeds");
    let truth: BTreeMap<String, (f64, bool, bool)> = ["A", "B", "C"].iter().flat_map(|d| recomputed(&data.join(d))).collect();
    let mut interactive_seen = 0;
    for l in &lines {
        let dir = out.join("jobs").join(l["key"].as_str().unwrap());
        let tags = scored(&dir);
        let o = &l["offline"];
        assert_eq!(tags.len() as u64, o["n"].as_u64().unwrap(), "every scored window is tagged: {l}");
        let mut bins = [[0u64; 3]; 4];
        let mut inter = [0u64; 3];
        for (id, &(margin, cv, ok, pass)) in &tags {
            let (m, cv_true, pass_true) = truth[id];
            assert!((margin - m).abs() <= 1e-9 * m.max(1.0), "{id}: margin {margin} s, recomputed {m} s");
            assert_eq!((cv, pass), (cv_true, pass_true), "{id}: cv-tta right / label");
            if l["method"] == "cv-tta" {
                assert_eq!(ok, cv, "{id}: cv-tta's own prediction is the tags' rule");
            }
            let b = &mut bins[stratum(m)];
            b[0] += 1;
            b[1] += ok as u64;
            b[2] += cv as u64;
            if !cv || m < 1.0 {
                inter[0] += 1;
                inter[1] += ok as u64;
                inter[2] += cv as u64;
                interactive_seen += 1;
            }
        }
        let st = &o["strata"];
        assert_eq!(st["interactive_margin_s"], 1.0);
        for (k, b) in bins.iter().enumerate() {
            let got = &st["bins"][k];
            assert_eq!([got["n"].as_u64().unwrap(), got["correct"].as_u64().unwrap(), got["cv_correct"].as_u64().unwrap()], *b, "stratum {k} of {l}");
        }
        let i = &st["interactive"];
        assert_eq!([i["n"].as_u64().unwrap(), i["correct"].as_u64().unwrap(), i["cv_correct"].as_u64().unwrap()], inter);
        assert_eq!(bins.iter().map(|b| b[0]).sum::<u64>(), o["n"].as_u64().unwrap(), "the strata add up to the scored windows");
        let correct: u64 = bins.iter().map(|b| b[1]).sum();
        assert!((correct as f64 / o["n"].as_f64().unwrap() - o["accuracy"].as_f64().unwrap()).abs() < 1e-12, "the strata's correct windows are the accuracy's");
    }
    eprintln!("interactive windows over all lines: {interactive_seen}");

    // The report: per group a strata table whose header counts add up to its total,
    // the total being the group's scored windows (one seed's, summed over the splits).
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let (header, rows) = markdown_table(&readme, "Scores by difficulty, lodo splits");
    assert_eq!(header.len(), 1 + 6, "{header:?}");
    let counts: Vec<f64> = header[1..].iter().map(|h| header_count(h)).collect();
    let n_split: f64 = ["B,C / A", "A,C / B", "A,B / C"].iter().map(|sp| lines.iter().find(|l| l["split"] == *sp && l["method"] == "erm").unwrap()["offline"]["n"].as_f64().unwrap()).sum();
    assert_eq!(counts[..4].iter().sum::<f64>(), counts[5], "{header:?}");
    assert_eq!(counts[5], n_split);
    assert!(counts[4] <= counts[5]);
    assert_eq!(rows.len(), 2, "a row per method: {rows:?}");
    // cv-tta's "all" column is its offline accuracy over the same runs.
    let cv_all: Vec<f64> = lines.iter().filter(|l| l["method"] == "cv-tta" && l["kind"] == "offline").map(|l| l["offline"]["accuracy"].as_f64().unwrap()).collect();
    let cv_row = rows.iter().find(|r| r[0].starts_with("cv-tta")).unwrap();
    assert_eq!(unmarked(&cv_row[6]), mean_std_text(&cv_all));
    let (ih, _) = markdown_table(&readme, "Scores by difficulty, in-domain A");
    let ic: Vec<f64> = ih[1..].iter().map(|h| header_count(h)).collect();
    assert!((ic[..4].iter().sum::<f64>() - ic[5]).abs() < 1e-9, "{ih:?}");
    assert!(out.join("plots/accuracy-margin.svg").is_file() && out.join("plots/accuracy-margin.png").is_file());
    assert!(readme.contains("Minimum detectable difference"), "{readme}");
    assert!(readme.contains("Convergence: a run is converged when"), "{readme}");
}

#[test]
fn a_new_threshold_or_a_result_without_strata_is_rescored_without_training() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), GRID);
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    run_ok(bench_cmd(&suite, &out, &data, &nets));
    let before = ok_scored_lines(&out);
    let weights = |l: &serde_json::Value| std::fs::read(out.join("jobs").join(l["key"].as_str().unwrap()).join("model/weights.safetensors")).ok();
    let w_before: Vec<Option<Vec<u8>>> = before.iter().map(weights).collect();

    // A result written before the strata, by a model trained before the convergence
    // rule: its line, result.json and config.json lose the new fields.
    let old = before.iter().find(|l| l["method"] == "erm" && l["kind"] == "offline").unwrap();
    let dir = out.join("jobs").join(old["key"].as_str().unwrap());
    let mut r: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("result.json")).unwrap()).unwrap();
    for f in ["strata", "plateau", "restarted"] {
        r["offline"].as_object_mut().unwrap().remove(f);
    }
    std::fs::write(dir.join("result.json"), serde_json::to_vec_pretty(&r).unwrap()).unwrap();
    let mut c: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("model/config.json")).unwrap()).unwrap();
    c.as_object_mut().unwrap().remove("plateau");
    c["converged"] = serde_json::json!(c["stopped_early"]);
    std::fs::write(dir.join("model/config.json"), serde_json::to_vec_pretty(&c).unwrap()).unwrap();
    let text: String = std::fs::read_to_string(out.join("results.jsonl")).unwrap().lines().filter(|l| !l.contains(old["key"].as_str().unwrap())).map(|l| l.to_string() + "\n").collect();
    std::fs::write(out.join("results.jsonl"), text + &serde_json::to_string(&r).unwrap() + "\n").unwrap();
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    let again = ok_scored_lines(&out);
    let by_key = |v: &[serde_json::Value], k: &serde_json::Value| v.iter().find(|l| l["key"] == *k).unwrap().clone();
    let back = by_key(&again, &old["key"]);
    assert_eq!(back["offline"]["strata"], old["offline"]["strata"], "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(back["offline"]["train_s"], old["offline"]["train_s"], "not trained again");

    // Another threshold: every job re-scored, none trained again, every number but
    // the interactive column unchanged.
    std::fs::write(&suite, std::fs::read_to_string(&suite).unwrap().replace("interactive_margin_s = 1.0", "interactive_margin_s = 0.5")).unwrap();
    run_ok(bench_cmd(&suite, &out, &data, &nets));
    let after = ok_scored_lines(&out);
    assert_eq!(after.len(), before.len());
    for (b, wb) in before.iter().zip(&w_before) {
        let a = by_key(&after, &b["key"]);
        assert_eq!(a["offline"]["strata"]["interactive_margin_s"], 0.5);
        for f in ["accuracy", "nll", "n", "train_s", "epochs_run", "best_epoch", "converged"] {
            assert_eq!(a["offline"][f], b["offline"][f], "{f} of {b}");
        }
        assert_eq!(a["offline"]["strata"]["bins"], b["offline"]["strata"]["bins"]);
        assert_eq!(a["wall_s"], b["wall_s"], "the job's wall time is its training's");
        assert_eq!(&weights(&a), wb, "the model was not trained again");
        // Interactive now: cv-tta wrong or margin < 0.5 s, recounted from the tags.
        let tags = scored(&out.join("jobs").join(b["key"].as_str().unwrap()));
        let n = tags.values().filter(|t| !t.1 || t.0 < 0.5).count() as u64;
        assert_eq!(a["offline"]["strata"]["interactive"]["n"].as_u64().unwrap(), n);
    }
}
