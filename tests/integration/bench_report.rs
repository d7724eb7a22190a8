//! The README's Markdown table holds exactly the numbers recomputed from the JSON
//! lines (mean and sample std over seeds per cell, mean of cell means per average), and
//! a job that fails (CTSDG on a single source domain) is recorded as failed at its
//! first attempt (the job reports its error: deterministic, never retried),
//! its error printed once for the three seeds, shown as missing, and does not stop
//! the others. The in-domain ceiling
//! trains ERM on a held-out split of each target that never shares a
//! sample with its scored part, and shows CTSDG as needing several sources.
use crate::bench_support;
use bench_support::*;

const GRID: &str = r#"
[benchmark]
seeds = 3
methods = ["ctsdg", "erm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
group = "lodo"
[[benchmark.split]]
source = ["A"]
target = ["C"]
group = "single"
[benchmark.training.tiny]
max_epochs = 3
patience = 2
batch_size = 16
hparams = { phase1_epochs = 1 }
[benchmark.in_domain]
methods = ["ctsdg", "erm"]
train_fraction = 0.7
[benchmark.tsne]
methods = ["erm"]
points_per_domain = 10
"#;

#[test]
fn report_markdown_table_numbers_equal_those_recomputed_from_json_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), GRID);
    let out = tmp.path().join("out");
    let o = bench_cmd(&suite, &out, &tmp.path().join("data"), &tmp.path().join("nets")).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "failed jobs make bench exit non-zero");
    assert!(stderr.contains("3 job(s) failed"), "{stderr}");
    assert!(!stderr.contains("retrying"), "a failure the job reports is not retried:\n{stderr}");
    assert_eq!(stderr.matches("at least 2 source domains").count(), 1, "the error is printed once:\n{stderr}");
    assert_eq!(stderr.matches(": the same error as A / C ctsdg seed ").count(), 2, "{stderr}");

    let lines = result_lines(&out);
    let failed: Vec<_> = lines.iter().filter(|l| l["status"] == "failed").collect();
    assert_eq!(failed.len(), 3, "ctsdg on A / C, 3 seeds");
    for f in &failed {
        assert_eq!(f["method"], "ctsdg");
        assert_eq!(f["split"], "A / C");
        assert_eq!(f["attempts"], 1, "not retried");
        assert!(f["error"].as_str().unwrap().contains("at least 2 source domains"), "{f}");
    }
    assert_eq!(lines.iter().filter(|l| l["status"] == "ok").count(), 4 * 2 * 3 - 3 + 3 * 3, "plus ERM in-domain on A, B, C");
    for l in lines.iter().filter(|l| l["status"] == "ok") {
        assert!(l["offline"]["converged"].is_boolean() && l["offline"]["degenerate"].is_boolean(), "{l}");
    }

    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let (header, rows) = markdown_table(&readme, "Target accuracy");
    assert_eq!(header[1..], ["ctsdg", "erm"]);
    let acc = |split: &str, method: &str| -> Vec<f64> {
        let mut v: Vec<(u64, f64)> = lines
            .iter()
            .filter(|l| l["status"] == "ok" && l["split"] == split && l["method"] == method)
            .map(|l| (l["seed_index"].as_u64().unwrap(), l["offline"]["accuracy"].as_f64().unwrap()))
            .collect();
        v.sort_by_key(|x| x.0);
        v.into_iter().map(|x| x.1).collect()
    };
    let mut group_means: Vec<Vec<f64>> = vec![Vec::new(); 2];
    let mut checked = 0;
    for row in &rows {
        let label = row[0].as_str();
        if label.starts_with("Average") || label.starts_with("in-domain") || label.contains("gap ") {
            continue;
        }
        for (c, method) in ["ctsdg", "erm"].iter().enumerate() {
            let xs = acc(label, method);
            let cell = unmarked(&row[c + 1]);
            if xs.is_empty() {
                assert_eq!(cell, "–", "{label} {method}");
            } else {
                assert_eq!(xs.len(), 3);
                assert_eq!(cell, mean_std_text(&xs), "{label} {method}");
                if label.contains(',') {
                    group_means[c].push(xs.iter().sum::<f64>() / 3.0 * 100.0);
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 3 * 2 + 1);
    // "Average (lodo)" is the mean of the three leave-one-out cell means per method.
    let avg = rows.iter().find(|r| r[0] == "Average (lodo)").expect("a group average row");
    for c in 0..2 {
        let m = group_means[c].iter().sum::<f64>() / group_means[c].len() as f64;
        assert_eq!(avg[c + 1], format!("{m:.2}"));
    }
    // The failure is listed.
    assert!(readme.contains("## Failed jobs") && readme.contains("| A / C | ctsdg |"));

    // In-domain: one row per target; ERM's cell holds its in-domain lines, CTSDG's says
    // why it has none (no job was planned for it).
    let in_domain: Vec<&serde_json::Value> = lines.iter().filter(|l| l["kind"] == "in_domain").collect();
    assert_eq!(in_domain.len(), 9);
    assert!(in_domain.iter().all(|l| l["method"] == "erm" && l["status"] == "ok"));
    let plan: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("bench.json")).unwrap()).unwrap();
    for target in ["A", "B", "C"] {
        let label = format!("in-domain {target}");
        let row = rows.iter().find(|r| r[0] == label).unwrap_or_else(|| panic!("no row {label}"));
        assert_eq!(row[1], "needs >= 2 sources");
        assert_eq!(unmarked(&row[2]), mean_std_text(&acc(&label, "erm")), "{label}");
        assert!(rows.iter().any(|r| r[0] == format!("gap {target} (in-domain - LODO)")));
        // The held-out split of every seed: disjoint parts that cover the domain.
        let all: std::collections::BTreeSet<String> =
            ctsdg_sim::dataset::read_domains(&tmp.path().join("data"), &[target.to_string()]).unwrap().into_iter().map(|s| s.sample_id).collect();
        let mut tests = Vec::new();
        for j in plan["jobs"].as_array().unwrap().iter().filter(|j| j["spec"]["kind"] == "in_domain" && j["spec"]["target"][0] == target) {
            let h: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("jobs").join(j["key"].as_str().unwrap()).join("holdout.json")).unwrap()).unwrap();
            let ids = |k: &str| -> std::collections::BTreeSet<String> { h[k].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect() };
            let (train, test) = (ids("train"), ids("test"));
            assert!(train.is_disjoint(&test), "{target}: a sample is in both parts");
            assert_eq!(train.union(&test).cloned().collect::<std::collections::BTreeSet<_>>(), all, "{target}: the parts cover the domain");
            assert_eq!(test.len(), in_domain.iter().find(|l| l["key"] == j["key"]).unwrap()["offline"]["n"].as_u64().unwrap() as usize, "only the held-out part is scored");
            tests.push(test);
        }
        assert_eq!(tests.len(), 3);
        assert_ne!(tests[0], tests[1], "each seed holds out other windows");
    }

    // The report lists the datasets it read (as their domain.json says), and warns about
    // each one that stopped short of its preset's windows (the tiny preset's 3000 s are
    // short of "pass" windows on some of these domains) and about no other.
    let check = |readme: &str| {
        let line = readme.lines().find(|l| l.starts_with("Datasets (`../data`, preset tiny): ")).unwrap_or_else(|| panic!("no datasets line: {readme}"));
        let mut shorts = 0;
        for d in ["A", "B", "C"] {
            let rec = ctsdg_sim::dataset::load_record(&tmp.path().join("data").join(d)).unwrap();
            let [y, p] = rec.counts.kept;
            assert!(line.contains(&format!("{d} {y} yield + {p} pass ({}, {:.0} s simulated)", rec.stopped.replace('_', " "), rec.simulated_s)), "{d}: {line}");
            let short = y < 12 || p < 12;
            shorts += short as usize;
            assert_eq!(line.contains(&format!("**{d} is short:** it stopped ({}) with {y} yield and {p} pass windows of the 12 per class", rec.stopped.replace('_', " "))), short, "{d}: {line}");
        }
        shorts
    };
    let before = check(&readme);
    // Make one domain's record short (or, if it was short, complete) and collect again.
    let rec_path = tmp.path().join("data").join("B").join("domain.json");
    let mut rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&rec_path).unwrap()).unwrap();
    let was_short = rec["counts"]["kept"].as_array().unwrap().iter().any(|k| k.as_u64().unwrap() < 12);
    rec["counts"]["kept"] = if was_short { serde_json::json!([12, 12]) } else { serde_json::json!([12, 7]) };
    rec["stopped"] = if was_short { "complete".into() } else { "time_limit".into() };
    std::fs::write(&rec_path, serde_json::to_string(&rec).unwrap()).unwrap();
    let o = std::process::Command::new(bin()).args(["bench", "collect"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after = check(&std::fs::read_to_string(out.join("README.md")).unwrap());
    assert_eq!(after, if was_short { before - 1 } else { before + 1 });
    // The same with the directory given relative to the working directory (as
    // `make run` gives `results/paper-quick`).
    let o = std::process::Command::new(bin()).current_dir(tmp.path()).args(["bench", "collect", "out"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(check(&std::fs::read_to_string(out.join("README.md")).unwrap()), after);
}
