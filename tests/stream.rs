//! Closed-loop evaluation: online windows equal the offline dataset's for the same
//! vehicles and seed; every resolved pair is scored and the metrics follow from the
//! per-pair JSON lines; and the reactive vehicle really acts on the predictions.
mod common;
use ctsdg_sim::stream::metrics::PairRecord;
use ctsdg_sim::stream::StreamSummary;
use std::collections::HashMap;
use std::path::Path;

fn summary(dir: &Path) -> StreamSummary {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn pairs(path: &Path) -> Vec<PairRecord> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn online_windows_equal_offline_windows_for_the_same_vehicles() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "paper.toml", common::TINY_PRESET);
    let (ds, nets, st) = (tmp.path().join("ds"), tmp.path().join("nets"), tmp.path().join("stream"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-2", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let rec = ctsdg_sim::simulate::load_record(&ds.join("FT-2")).unwrap();
    let dur = rec.simulated_s.to_string();
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "FT-2", "--preset", "tiny", "--constant", "pass", "--duration", &dur, "--record-windows", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    // Live windows by (pair, window end time).
    let mut live: HashMap<(String, String), Vec<Vec<f64>>> = HashMap::new();
    let mut rd = csv::ReaderBuilder::new().has_headers(false).from_path(st.join("live_windows.csv")).unwrap();
    let mut cur: Vec<Vec<f64>> = Vec::new();
    for r in rd.records() {
        let r = r.unwrap();
        let row: Vec<f64> = (2..9).map(|i| r[i].parse().unwrap()).collect();
        cur.push(row);
        if &r[1] == "9" {
            let end = format!("{:.1}", cur[9][0]);
            live.insert((r[0].to_string(), end), std::mem::take(&mut cur));
        }
    }
    let samples = ctsdg_sim::dataset::read_domain(&ds.join("FT-2")).unwrap();
    assert_eq!(samples.len(), 60);
    for s in &samples {
        let key = (format!("{}|{}", s.veh_a, s.veh_b), format!("{:.1}", s.window_end_s));
        let w = live.get(&key).unwrap_or_else(|| panic!("{}: no online window for {key:?}", s.sample_id));
        for (row, o) in w.iter().zip(&s.window) {
            assert_eq!(row, &vec![o.t_s, o.s_a_m, o.d_a_m, o.s_b_m, o.d_b_m, o.v_a_mps, o.v_b_mps], "{}", s.sample_id);
        }
    }
}

#[test]
fn a_trained_model_streams_and_every_metric_follows_from_the_pair_records() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "paper.toml", common::TINY_PRESET);
    let (ds, nets, st, model) = (tmp.path().join("ds"), tmp.path().join("nets"), tmp.path().join("stream"), tmp.path().join("model"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-1,FT-2", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    common::run_bin(&["train", "--data", ds.to_str().unwrap(), "--source", "FT-1,FT-2", "--method", "erm", "--epochs", "5", "--seed", "1", "--out", model.to_str().unwrap(), "--quiet"]);
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "FT-3", "--preset", "tiny", "--model", model.to_str().unwrap(), "--constant", "yield", "--duration", "900", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let s = summary(&st);
    let recs = pairs(&st.join("pairs.jsonl"));
    assert!(recs.len() >= 20, "{} pairs", recs.len());
    assert_eq!(s.pairs_resolved, recs.len());
    assert_eq!(s.models.len(), 2);
    for m in &s.models {
        // Every resolved pair was scored by every model.
        assert!(recs.iter().all(|r| r.predictions.get(&m.model).is_some_and(|p| !p.is_empty())), "{}", m.model);
        // Recompute here, from the JSON lines alone.
        let (mut n, mut ok, mut first, mut brier) = (0usize, 0usize, 0usize, 0f64);
        let mut bins = [0usize; 10];
        for r in &recs {
            let y = r.label == "pass";
            let ps = &r.predictions[&m.model];
            first += ((ps[0].1 >= 0.5) == y) as usize;
            for &(t, p) in ps {
                n += 1;
                ok += ((p >= 0.5) == y) as usize;
                brier += (p as f64 - y as u8 as f64).powi(2);
                let h = r.t_first_cross_s - t;
                if (0.0..5.0).contains(&h) {
                    bins[(h / 0.5) as usize] += 1;
                }
            }
        }
        assert_eq!(m.predictions, n);
        assert!((m.accuracy - ok as f64 / n as f64).abs() < 1e-12);
        assert!((m.first_prediction_accuracy - first as f64 / recs.len() as f64).abs() < 1e-12);
        assert!((m.brier - brier / n as f64).abs() < 1e-9);
        assert_eq!(m.by_horizon.iter().map(|b| b.n).collect::<Vec<_>>(), bins.to_vec());
    }
    let yield_model = s.models.iter().find(|m| m.model == "always-yield").unwrap();
    let share_yield = recs.iter().filter(|r| r.label == "yield").count() as f64 / recs.len() as f64;
    assert!((yield_model.first_prediction_accuracy - share_yield).abs() < 1e-12);
    assert!(s.timing.windows > 0 && s.timing.latency_us_p50 > 0.0);
    for f in ["summary.md", "accuracy-horizon.svg", "accuracy-horizon.png"] {
        assert!(st.join(f).is_file(), "{f}");
    }
}

#[test]
fn always_pass_reactive_vehicles_cause_conflicts_that_default_behaviour_does_not() {
    let tmp = tempfile::tempdir().unwrap();
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("stream"));
    common::run_bin(&["stream", common::scenario("paper.toml").to_str().unwrap(), "--domain", "FT-2", "--constant", "pass", "--react", "--duration", "900", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let s = summary(&st);
    assert_eq!(s.modes.len(), 2);
    let (d, r) = (&s.modes[0], &s.modes[1]);
    assert_eq!((d.mode.as_str(), r.mode.as_str()), ("default", "react"));
    assert!(d.path_a_vehicles > 20 && r.controlled_vehicles > 10, "{d:?} {r:?}");
    assert_eq!(d.collision_vehicles, 0, "default SUMO behaviour collides: {d:?}");
    assert_eq!(d.ttc_below_1_5_s, 0, "{d:?}");
    assert!(r.collision_vehicles > 0 || r.ttc_below_1_5_s > 0, "always-pass caused no conflict: {r:?}");
    assert!(r.go_decisions > 0 && r.wait_decisions == 0);
    assert!(d.mean_time_loss_s.is_some() && r.mean_time_loss_s.is_some());
    // The footprint collisions include every one SUMO itself reported in the zone.
    assert!(r.collision_vehicles >= r.backend_collision_vehicles, "{r:?}");
    assert!(d.vehicle_hours > 0.0 && (r.collisions_per_veh_h - r.collision_vehicles as f64 / r.vehicle_hours).abs() < 1e-9);
}
