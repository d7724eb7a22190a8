//! The README's Markdown table holds exactly the numbers recomputed from the JSON
//! lines (mean and sample std over seeds per cell, mean of cell means per average), and
//! a job that fails (CTSDG on a single source domain) is tried twice, recorded as
//! failed, shown as missing, and does not stop the others.
mod bench_support;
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

    let lines = result_lines(&out);
    let failed: Vec<_> = lines.iter().filter(|l| l["status"] == "failed").collect();
    assert_eq!(failed.len(), 3, "ctsdg on A / C, 3 seeds");
    for f in &failed {
        assert_eq!(f["method"], "ctsdg");
        assert_eq!(f["split"], "A / C");
        assert_eq!(f["attempts"], 2, "retried once");
        assert!(f["error"].as_str().unwrap().contains("at least 2 source domains"), "{f}");
    }
    assert_eq!(lines.iter().filter(|l| l["status"] == "ok").count(), 4 * 2 * 3 - 3);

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
        if label.starts_with("Average") {
            continue;
        }
        for (c, method) in ["ctsdg", "erm"].iter().enumerate() {
            let xs = acc(label, method);
            let cell = row[c + 1].trim_end_matches('†');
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
}
