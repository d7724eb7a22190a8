//! The prediction horizon is a per-domain factor: `scenarios/sweep-horizon.toml`
//! expands to one member per horizon, its benchmark's sweep table has one row per
//! horizon, and a simulated member's windows are cut at its own horizon.
mod common;
use ctsdg_sim::bench::job::{JobResult, OfflineMetrics, Status};
use ctsdg_sim::bench::{config, plan, BenchConfig, JobKind, Plan};
use ctsdg_sim::model::store::DomainScore;
use ctsdg_sim::report::{self, Row};
use std::collections::BTreeMap;

#[test]
fn horizon_sweep_builds_and_its_table_has_one_row_per_horizon() {
    let file = common::scenario("sweep-horizon.toml");
    let suite = ctsdg_sim::scenario::load(&file).unwrap();
    let quick = suite.preset("quick").unwrap();
    assert_eq!(suite.domains.len(), 12, "three entries x four horizons");
    for d in &suite.domains {
        let h: f64 = d.name.rsplit_once("-h").unwrap().1.trim_end_matches('s').parse().unwrap();
        assert_eq!(d.extract_config(quick).trigger_tta_s, h, "{}", d.name);
        assert_eq!(d.extract_config(quick).max_arrival_gap_s, quick.max_arrival_gap_s);
    }
    // One seed per entry over the horizons: the same traffic, cut at different moments.
    assert_eq!(suite.domain("FT3-h2s").unwrap().seed, suite.domain("FT3-h5s").unwrap().seed);
    let cfg = BenchConfig::load(&suite, None).unwrap();
    let sweep = config::sweep_info(&suite).unwrap().expect("a sweep suite");
    assert_eq!(sweep.vary, "extraction.trigger_tta_s");
    let fp: BTreeMap<String, String> = suite.domains.iter().map(|d| (d.name.clone(), "x".into())).collect();
    let jobs = plan::jobs(&suite.name, suite.seed, &cfg, &fp);
    let the_plan = Plan {
        crate_version: "test".into(),
        suite: suite.name.clone(),
        scenario: file.clone(),
        preset: cfg.preset.clone(),
        config: cfg.clone(),
        sweep: Some(sweep.clone()),
        data_dir: std::path::PathBuf::from("/nonexistent"),
        jobs: jobs.clone(),
    };
    // Accuracy falls with the horizon: 1 - h / 10.
    let lines: Vec<JobResult> = jobs
        .iter()
        .map(|j| {
            let t = &j.spec.target[0];
            let a = 1.0 - sweep.members[t].1.unwrap() / 10.0;
            JobResult {
                key: j.key.clone(),
                kind: JobKind::Offline,
                split: j.spec.split.clone(),
                method: j.spec.method.clone(),
                seed_index: j.spec.seed_index,
                status: Status::Ok,
                error: None,
                attempts: 1,
                wall_s: 1.0,
                offline: Some(OfflineMetrics {
                    accuracy: a,
                    nll: 0.5,
                    n: 10,
                    per_domain: [(t.clone(), DomainScore { n: 10, accuracy: a })].into_iter().collect(),
                    val_acc: None,
                    epochs_run: 1,
                    best_epoch: Some(0),
                    stopped_early: false,
                    converged: Some(false),
                    degenerate: Some(false),
                    train_s: 1.0,
                }),
                closed_loop: None,
            }
        })
        .collect();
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
    let rec = ctsdg_sim::simulate::load_record(&dir).unwrap();
    assert_eq!(rec.extraction.trigger_tta_s, 4.0);
    let samples = ctsdg_sim::dataset::read_domain(&dir).unwrap();
    assert!(!samples.is_empty());
    for s in &samples {
        assert!(s.window_end_tta_s <= 4.0 + 1e-9 && s.window_end_tta_s >= 3.5 - 1e-9, "{}: cut at TTA {}", s.sample_id, s.window_end_tta_s);
    }
}
