//! The gap rows of the accuracy table compare a target's in-domain ceiling with one
//! kind of split at a time: leave-one-domain-out splits under "LODO", splits from
//! simulated sources to a recorded target under "sim-to-real", listed splits under
//! their own name; a plan written before split kinds were recorded gets the kinds back
//! from the shape of its groups. Values recomputed from synthetic results.
use crate::bench_support;
use bench_support::*;
use ctsdg_sim::bench::{config, SplitKind};

const GRID: &str = r#"
[benchmark]
seeds = 2
methods = ["erm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
group = "lodo"
[[benchmark.split]]
source = ["A"]
target = ["C"]
group = "listed"
[[benchmark.split]]
source = ["B"]
each_target = ["C"]
group = "listed"
[benchmark.in_domain]
methods = ["erm"]
"#;

/// LODO on C: 0.70 + 0.02 seed; "A / C": 0.50; "B / C": 0.60; in-domain 0.90; others 0.8.
fn accuracy(split: &str, seed: u64) -> f64 {
    match split {
        "A,B / C" => 0.70 + 0.02 * seed as f64,
        "A / C" => 0.50,
        "B / C" => 0.60,
        s if s.starts_with("in-domain") => 0.90,
        _ => 0.80,
    }
}

/// The gap rows (label, ERM's value) of the accuracy table of `plan`, collected.
fn gap_rows(dir: &std::path::Path, plan: &ctsdg_sim::bench::Plan, strip_kinds: bool) -> Vec<(String, String)> {
    let lines = synthetic_results(plan, |spec| (accuracy(&spec.split, spec.seed_index), Some(true), Some(false)));
    write_bench_dir(dir, plan, &lines);
    if strip_kinds {
        let p = dir.join("bench.json");
        let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
        for s in v["config"]["splits"].as_array_mut().unwrap() {
            s.as_object_mut().unwrap().remove("kind").expect("new plans record the kind");
        }
        std::fs::write(&p, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    }
    ctsdg_sim::report::collect(dir).unwrap();
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    let (_, rows) = markdown_table(&readme, "Target accuracy");
    rows.into_iter().filter(|r| r[0].contains("gap ")).map(|r| (r[0].clone(), r[1].clone())).collect()
}

#[test]
fn gap_rows_compare_the_ceiling_with_one_kind_of_split_each() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), GRID);
    let plan = plan_of(&suite);
    let kinds: Vec<(&str, SplitKind)> = plan.splits().iter().map(|s| (s.name.as_str(), s.kind)).collect();
    assert_eq!(
        kinds,
        [
            ("B,C / A", SplitKind::LeaveOneOut),
            ("A,C / B", SplitKind::LeaveOneOut),
            ("A,B / C", SplitKind::LeaveOneOut),
            ("A / C", SplitKind::Explicit),
            ("B / C", SplitKind::EachTarget)
        ]
    );
    // In-domain 90; LODO on C: mean of 70 and 72; the listed splits: mean of 50 and 60.
    let lodo_c = format!("{:+.2}", 90.0 - 71.0);
    let listed_c = format!("{:+.2}", 90.0 - 55.0);
    let rows = gap_rows(&tmp.path().join("sim"), &plan, false);
    let want = |c_rows: Vec<(String, String)>| {
        let mut w = vec![("gap A (in-domain - LODO)".to_string(), "+10.00".to_string()), ("gap B (in-domain - LODO)".to_string(), "+10.00".to_string())];
        w.extend(c_rows);
        w
    };
    assert_eq!(rows, want(vec![("gap C (in-domain - LODO)".into(), lodo_c.clone()), ("listed-splits gap C (in-domain - listed splits)".into(), listed_c.clone())]));

    // C recorded: the listed splits go from simulated sources to a recorded target.
    let mut rec = plan.clone();
    rec.config.recorded = vec!["C".into()];
    let rows = gap_rows(&tmp.path().join("rec"), &rec, false);
    assert_eq!(
        rows,
        want(vec![
            ("gap C (recorded) (in-domain - LODO)".into(), lodo_c.clone()),
            ("sim-to-real gap C (recorded) (in-domain - sim-to-real)".into(), listed_c.clone())
        ])
    );

    // A plan without kinds: the leave-one-out group is recognised, the listed group
    // (not the shape of any one form) is named as cross-domain.
    let rows = gap_rows(&tmp.path().join("old"), &plan, true);
    assert_eq!(rows, want(vec![("gap C (in-domain - LODO)".into(), lodo_c), ("cross-domain gap C (in-domain - cross-domain)".into(), listed_c)]));
}

/// The kinds inferred for a plan without them are the kinds the forms give, for the
/// paper's shape (leave-one-out over three domains, every subset of two or more of
/// them to a fourth).
#[test]
fn split_kinds_are_inferred_from_the_groups_of_an_old_plan() {
    let tmp = tempfile::tempdir().unwrap();
    let grid = r#"
[benchmark]
seeds = 1
methods = ["erm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B"]
group = "lodo"
[[benchmark.split]]
subsets_of = ["A", "B"]
min_size = 1
target = ["C"]
group = "subsets"
[[benchmark.split]]
source = ["A", "C"]
target = ["B"]
"#;
    let plan = plan_of(&tiny_suite(tmp.path(), grid));
    let given: Vec<SplitKind> = plan.splits().iter().map(|s| s.kind).collect();
    assert_eq!(given, [SplitKind::LeaveOneOut, SplitKind::LeaveOneOut, SplitKind::Subsets, SplitKind::Subsets, SplitKind::Subsets, SplitKind::Explicit]);
    let mut old = plan.config.splits.clone();
    for s in &mut old {
        s.kind = SplitKind::Unknown;
    }
    config::infer_split_kinds(&mut old);
    let inferred: Vec<SplitKind> = old.iter().map(|s| s.kind).collect();
    // The one explicit split cannot be told from any other form.
    assert_eq!(inferred, [SplitKind::LeaveOneOut, SplitKind::LeaveOneOut, SplitKind::Subsets, SplitKind::Subsets, SplitKind::Subsets, SplitKind::Unknown]);
    // Dropping one subset breaks the shape: no kind is made up.
    let mut partial: Vec<_> = plan.config.splits.iter().filter(|s| s.name != "B / C").cloned().collect();
    for s in &mut partial {
        s.kind = SplitKind::Unknown;
    }
    config::infer_split_kinds(&mut partial);
    assert!(partial.iter().filter(|s| s.group == "subsets").all(|s| s.kind == SplitKind::Unknown));
}
