//! The prediction horizon is a per-domain factor: `scenarios/sweep-horizon.toml`
//! expands to one member per horizon, its benchmark's sweep table has one row per
//! horizon, and a simulated member's windows are cut at its own horizon.
use crate::bench_support;
use crate::common;
use ctsdg_sim::bench::config;
use ctsdg_sim::report::{self, Row};

#[test]
fn horizon_sweep_builds_and_its_table_has_one_row_per_horizon() {
    let file = common::scenario("sweep-horizon.toml");
    let suite = ctsdg_sim::scenario::load(&file).unwrap();
    let quick = suite.preset("quick").unwrap();
    assert_eq!(suite.domains.len(), 12, "three entries x four horizons");
    for d in &suite.domains {
        let h: f64 = d.name.rsplit_once("-h").unwrap().1.trim_end_matches('s').parse().unwrap();
        assert_eq!(d.extract_config(quick).trigger_tta_s, h, "{}", d.name);
        assert_eq!(d.extract_config(quick).max_arrival_gap_s, quick.extraction.max_arrival_gap_s);
    }
    // One seed per entry over the horizons: the same traffic, cut at different moments.
    assert_eq!(suite.domain("FT3-h2s").unwrap().seed, suite.domain("FT3-h5s").unwrap().seed);
    let sweep = config::sweep_info(&suite).unwrap().expect("a sweep suite");
    assert_eq!(sweep.vary, "extraction.trigger_tta_s");
    let the_plan = bench_support::plan_of(&file);
    // Accuracy falls with the horizon: 1 - h / 10.
    let lines = bench_support::synthetic_results(&the_plan, |spec| (1.0 - sweep.members[&spec.target[0]].1.unwrap() / 10.0, Some(true), Some(false)));
    let s = report::Summary::new(&the_plan, lines);
    let t = report::sweep_table(&the_plan, &s).expect("a sweep table");
    let rows: Vec<(String, Vec<f64>)> = t
        .rows
        .iter()
        .filter_map(|r| if let Row::Data { label, cells, .. } = r { Some((label.clone(), cells.iter().map(|c| c.unwrap().mean).collect())) } else { None })
        .collect();
    assert_eq!(rows.iter().map(|r| r.0.as_str()).collect::<Vec<_>>(), ["2", "3", "4", "5"]);
    for (label, means) in &rows {
        let h: f64 = label.parse().unwrap();
        assert!(means.iter().all(|m| (m - (100.0 - 10.0 * h)).abs() < 1e-9), "{label}: {means:?}");
    }
}

#[test]
fn a_member_is_cut_at_its_own_horizon() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "sweep-horizon.toml", "[extraction.tiny]\nsamples_per_class = 8\ntime_limit_s = 4000\n");
    let (ds, nets) = (tmp.path().join("ds"), tmp.path().join("nets"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT3-h4s", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let dir = ds.join("FT3-h4s");
    let rec = ctsdg_sim::dataset::load_record(&dir).unwrap();
    assert_eq!(rec.extraction.trigger_tta_s, 4.0);
    let samples = ctsdg_sim::dataset::read_domain(&dir).unwrap();
    assert!(!samples.is_empty());
    for s in &samples {
        assert!(s.window_end_tta_s <= 4.0 + 1e-9 && s.window_end_tta_s >= 3.5 - 1e-9, "{}: cut at TTA {}", s.sample_id, s.window_end_tta_s);
    }
}
