//! Sweep suites: the swept factor is read from the `[[sweep]]` table, the table by
//! swept factor has one row per member (in the order of its value) holding the
//! per-target-domain accuracies of the result lines (and the in-domain ceiling of each
//! member as extra columns), and the line plot is drawn with the ceiling on the same
//! axes.
use crate::bench_support;
use ctsdg_sim::bench::config;
use ctsdg_sim::report::{self, Row};
use std::path::PathBuf;

#[test]
fn report_sweep_table_and_plot_follow_the_swept_factor() {
    let shipped = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweep-angle.toml");
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("sweep-angle.toml");
    let mut text = std::fs::read_to_string(&shipped).unwrap();
    if !text.contains("[benchmark.in_domain]") {
        text += "\n[benchmark.in_domain]\nmethods = [\"erm\"]\n";
    }
    std::fs::write(&file, text).unwrap();
    let suite = ctsdg_sim::scenario::load(&file).unwrap();
    let sweep = config::sweep_info(&suite).unwrap().expect("a sweep suite");
    assert_eq!(sweep.vary, "paths.intersect_angle_deg");
    let values: Vec<f64> = sweep.members.values().filter_map(|(_, v)| *v).collect();
    assert_eq!(values.len(), 8);
    let the_plan = bench_support::plan_of(&file);
    assert_eq!(the_plan.sweep.as_ref(), Some(&sweep));
    // Accuracy on target angle-v: v / 200 + 0.01 * seed index.
    let acc = |target: &str, seed: u64| sweep.members[target].1.unwrap() / 200.0 + 0.01 * seed as f64;
    let lines = bench_support::synthetic_results(&the_plan, |spec| (acc(&spec.target[0], spec.seed_index), Some(false), Some(false)));
    let s = report::Summary::new(&the_plan, lines);
    let t = report::sweep_table(&the_plan, &s).expect("a sweep table");
    let labels: Vec<String> = t.rows.iter().filter_map(|r| if let Row::Data { label, .. } = r { Some(label.clone()) } else { None }).collect();
    // sweep-angle.toml's [benchmark] trains on angle-70 and angle-110 and scores the others.
    assert_eq!(labels, ["10", "30", "50", "90", "130", "150"]);
    for r in &t.rows {
        if let Row::Data { label, cells, .. } = r {
            let v: f64 = label.parse().unwrap();
            for c in cells {
                let c = c.expect("every method has results");
                assert!((c.mean - (v / 2.0 + 1.0)).abs() < 1e-9, "mean over seeds 0, 1, 2 at {v}");
                assert!((c.std - 1.0).abs() < 1e-9);
                assert_eq!((c.n, c.not_converged, c.degenerate), (3, 3, 0), "every run is flagged as not converged");
            }
        }
    }
    assert!(t.columns.iter().any(|c| c == "erm (in-domain)"), "{:?}", t.columns);
    let dir = tempfile::tempdir().unwrap();
    assert!(report::plots::sweep_lines(&the_plan, &s, &dir.path().join("sweep")).unwrap());
    let svg = std::fs::read_to_string(dir.path().join("sweep.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("erm (in-domain)"), "the ceiling is drawn on the same axes");
}
