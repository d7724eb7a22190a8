//! The statistics of the tables, recomputed from `results.jsonl`:
//! the paired table against ERM holds the mean of the per-(split, seed) differences and
//! their seeded bootstrap interval; the best mark goes only where the interval against
//! the runner-up excludes 0; cells with non-converged or degenerate runs are marked and
//! counted; the in-domain rows, the gap rows and the distance-to-reference table hold
//! the recomputed numbers; collecting twice gives the same bytes.
use crate::bench_support;
use bench_support::*;
use ctsdg_sim::report::stats;

const GRID: &str = r#"
[benchmark]
seeds = 4
methods = ["ctsdg", "erm", "irm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
group = "lodo"
[benchmark.in_domain]
methods = ["ctsdg", "erm"]
train_fraction = 0.6
[benchmark.tsne]
methods = ["erm"]
"#;

/// ERM: 0.6 + 0.02 seed (+ 0.05 on target B); IRM: ERM + 0.1 (consistently better);
/// CTSDG: IRM plus a noisy +-0.04 that averages +0.005 on "A,C / B" (highest, but not
/// significantly), else ERM. In-domain: 0.9 + 0.01 seed.
fn accuracy(split: &str, method: &str, seed: u64) -> f64 {
    let erm = 0.6 + 0.02 * seed as f64 + if split.ends_with("/ B") { 0.05 } else { 0.0 };
    match (method, split) {
        (_, s) if s.starts_with("in-domain") => 0.9 + 0.01 * seed as f64,
        ("erm", _) => erm,
        ("irm", _) => erm + 0.1,
        ("ctsdg", "A,C / B") => erm + 0.1 + [0.05, -0.03, 0.04, -0.04][seed as usize],
        _ => erm,
    }
}

fn lines_of(out: &std::path::Path) -> Vec<serde_json::Value> {
    result_lines(out)
}

/// Accuracy by seed of (split, method) from the JSON lines.
fn acc(lines: &[serde_json::Value], split: &str, method: &str) -> Vec<(u64, f64)> {
    let mut v: Vec<(u64, f64)> = lines
        .iter()
        .filter(|l| l["split"] == split && l["method"] == method)
        .map(|l| (l["seed_index"].as_u64().unwrap(), l["offline"]["accuracy"].as_f64().unwrap()))
        .collect();
    v.sort_by_key(|x| x.0);
    v
}

#[test]
fn report_paired_table_best_marks_and_flags_equal_a_recomputation_from_results_jsonl() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), GRID);
    let mut plan = plan_of(&suite);
    let d = plan.config.in_domain.clone().expect("an in-domain section");
    assert_eq!(d.methods, ["erm"], "CTSDG cannot train on one domain");
    assert_eq!(d.needs_sources.get("ctsdg"), Some(&2));
    assert_eq!(d.targets, ["A", "B", "C"]);
    // Pretend IRM is a reference predictor, to see the distance table.
    plan.config.references = vec!["irm".into()];
    let lines = synthetic_results(&plan, |spec| {
        let conv = !(spec.method == "irm" && spec.seed_index == 3);
        let deg = spec.method == "ctsdg" && spec.split == "A,B / C" && spec.seed_index == 0;
        (accuracy(&spec.split, &spec.method, spec.seed_index), Some(conv), Some(deg))
    });
    assert_eq!(lines.len(), 3 * 3 * 4 + 3 * 4);
    let out = tmp.path().join("out");
    write_bench_dir(&out, &plan, &lines);
    ctsdg_sim::report::collect(&out).unwrap();
    let json = lines_of(&out);

    // 1. The paired table: per split and pooled, the mean difference, n and interval.
    let (header, rows) = csv_table(&out, "paired-erm");
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    let splits = ["B,C / A", "A,C / B", "A,B / C"];
    let mut checked = 0;
    for (m, name) in [("ctsdg", "ctsdg"), ("irm", "irm (reference)")] {
        let mut pooled = Vec::new();
        for sp in splits {
            let (a, b) = (acc(&json, sp, m), acc(&json, sp, "erm"));
            let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| {
                assert_eq!(x.0, y.0, "paired by seed");
                (x.1 - y.1) * 100.0
            }).collect();
            pooled.extend(d.iter().copied());
            let row = rows.iter().find(|r| r[0] == sp).unwrap();
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            assert_eq!(row[col(&format!("{name} mean"))], format!("{mean:.4}"), "{sp} {m}");
            assert_eq!(row[col(&format!("{name} n"))], "4");
            let (lo, hi) = stats::bootstrap_ci(&d, stats::seed_for(&format!("paired-erm/{sp}/{m}"))).unwrap();
            assert_eq!(row[col(&format!("{name} ci low"))], format!("{lo:.4}"));
            assert_eq!(row[col(&format!("{name} ci high"))], format!("{hi:.4}"));
            assert!(lo <= mean + 1e-9 && mean <= hi + 1e-9, "{lo} {mean} {hi}");
            checked += 1;
        }
        let row = rows.iter().find(|r| r[0] == "pooled (lodo)").expect("a pooled row");
        let mean = pooled.iter().sum::<f64>() / pooled.len() as f64;
        assert_eq!(row[col(&format!("{name} mean"))], format!("{mean:.4}"));
        assert_eq!(row[col(&format!("{name} n"))], "12");
    }
    assert_eq!(checked, 6);
    // IRM is 10 points above ERM on every pair: the interval is [10, 10].
    let irm_row = rows.iter().find(|r| r[0] == "B,C / A").unwrap();
    assert_eq!(irm_row[col("irm (reference) ci low")], "10.0000");

    // 2. Best marks (raw Markdown lines, bold kept).
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let line = |label: &str| readme.lines().find(|l| l.starts_with(&format!("| {label} |"))).unwrap_or_else(|| panic!("no row {label}")).to_string();
    let cells = |label: &str| line(label).trim().trim_matches('|').split(" | ").map(str::trim).map(str::to_string).collect::<Vec<_>>();
    // Columns: ctsdg, erm, irm (reference).
    assert!(cells("B,C / A")[3].starts_with("**"), "{:?}", cells("B,C / A"));
    let acb = cells("A,C / B");
    assert!(acb.iter().all(|c| !c.starts_with("**")), "CTSDG is highest on A,C / B but not significantly: no mark, {acb:?}");
    let ctsdg_mean = acc(&json, "A,C / B", "ctsdg").iter().map(|x| x.1).sum::<f64>() / 4.0 * 100.0;
    let irm_mean = acc(&json, "A,C / B", "irm").iter().map(|x| x.1).sum::<f64>() / 4.0 * 100.0;
    assert!(ctsdg_mean > irm_mean);

    // 3. Flags: IRM's seed 3 did not converge anywhere; CTSDG seed 0 on A,B / C is degenerate.
    assert!(cells("B,C / A")[3].contains('°') && !cells("B,C / A")[2].contains('°'));
    assert!(cells("A,B / C")[1].contains('‡') && !cells("B,C / A")[1].contains('‡'));
    assert!(readme.contains("Flagged runs: 3 of 48 offline runs with a convergence record did not converge (93.8% converged); 1 of 48 are degenerate."), "{readme}");

    // 4. In-domain rows and gaps: ERM 0.9 + 0.01 seed on held-out target windows.
    let ind = cells("in-domain A");
    assert_eq!(ind[1], "needs >= 2 sources");
    assert_eq!(unmarked(&ind[2]).trim_matches('*'), mean_std_text(&[0.90, 0.91, 0.92, 0.93]));
    let lodo_a: f64 = acc(&json, "B,C / A", "erm").iter().map(|x| x.1).sum::<f64>() / 4.0 * 100.0;
    let gap = cells("**gap A (in-domain - LODO)**");
    assert_eq!(gap[2], format!("{:+.2}", 91.5 - lodo_a));
    assert_eq!(gap[1], "–");

    // 5. Distance to the reference (IRM here) and to the ceiling, per target.
    let (h, r) = csv_table(&out, "references");
    let c = |name: &str| h.iter().position(|x| x == name).unwrap_or_else(|| panic!("no column {name} in {h:?}"));
    let erm = r.iter().find(|x| x[0] == "erm").unwrap();
    assert_eq!(erm[c("A: - irm mean")], "-10.0000");
    assert_eq!(erm[c("A: - in-domain mean")], format!("{:.4}", lodo_a - 91.5));
    let irm = r.iter().find(|x| x[0] == "irm (reference)").unwrap();
    assert_eq!(irm[c("A: - irm n")], "0", "a reference is not compared with itself");

    // 6. Same inputs, same bytes.
    let before: Vec<String> = ["accuracy.csv", "paired-erm.csv", "references.md"].iter().map(|f| std::fs::read_to_string(out.join("tables").join(f)).unwrap()).collect();
    ctsdg_sim::report::collect(&out).unwrap();
    let after: Vec<String> = ["accuracy.csv", "paired-erm.csv", "references.md"].iter().map(|f| std::fs::read_to_string(out.join("tables").join(f)).unwrap()).collect();
    assert_eq!(before, after);
}

/// The paired table against the constant-velocity rule: every other method (ERM
/// included) minus `cv-tta` on the same (split, seed) pairs, with its own seeded
/// interval; the table against ERM is unchanged by it.
#[test]
fn report_pairs_every_method_with_cv_tta_too() {
    let tmp = tempfile::tempdir().unwrap();
    let grid = r#"
[benchmark]
seeds = 3
methods = ["erm", "irm", "cv-tta"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
group = "lodo"
"#;
    let plan = plan_of(&tiny_suite(tmp.path(), grid));
    // cv-tta: 0.95 everywhere; ERM 0.6 + 0.02 seed; IRM ERM + 0.1.
    let lines = synthetic_results(&plan, |spec| {
        let erm = 0.6 + 0.02 * spec.seed_index as f64;
        let a = match spec.method.as_str() {
            "cv-tta" => 0.95,
            "irm" => erm + 0.1,
            _ => erm,
        };
        (a, Some(true), Some(false))
    });
    let out = tmp.path().join("out");
    write_bench_dir(&out, &plan, &lines);
    ctsdg_sim::report::collect(&out).unwrap();
    let (header, rows) = csv_table(&out, "paired-cv-tta");
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    for (m, name, base) in [("erm", "erm", 0.0), ("irm", "irm", 10.0)] {
        let d: Vec<f64> = (0..3).map(|i| (0.6 + 0.02 * i as f64 + base / 100.0 - 0.95) * 100.0).collect();
        let mean = d.iter().sum::<f64>() / 3.0;
        for sp in ["B,C / A", "A,C / B", "A,B / C"] {
            let row = rows.iter().find(|r| r[0] == sp).unwrap();
            assert_eq!(row[col(&format!("{name} mean"))], format!("{mean:.4}"), "{sp} {m}");
            assert_eq!(row[col(&format!("{name} n"))], "3");
            let (lo, hi) = stats::bootstrap_ci(&d, stats::seed_for(&format!("paired-cv-tta/{sp}/{m}"))).unwrap();
            assert_eq!(row[col(&format!("{name} ci low"))], format!("{lo:.4}"));
            assert_eq!(row[col(&format!("{name} ci high"))], format!("{hi:.4}"));
        }
        let pooled = rows.iter().find(|r| r[0] == "pooled (lodo)").unwrap();
        assert_eq!(pooled[col(&format!("{name} n"))], "9");
    }
    assert!(!header.iter().any(|h| h.starts_with("cv-tta")), "no column of the base itself: {header:?}");
    // Against ERM: cv-tta is a column there, 0.95 - ERM.
    let (h, r) = csv_table(&out, "paired-erm");
    let c = h.iter().position(|x| x == "cv-tta (reference) mean").unwrap();
    let row = r.iter().find(|x| x[0] == "B,C / A").unwrap();
    assert_eq!(row[c], format!("{:.4}", (0.95 - 0.62) * 100.0));
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let (erm_at, cv_at) = (readme.find("## Paired difference to ERM").unwrap(), readme.find("## Paired difference to cv-tta").unwrap());
    assert!(erm_at < cv_at, "ERM's table first");
}
