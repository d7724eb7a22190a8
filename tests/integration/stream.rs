//! Closed-loop evaluation: online windows equal the offline dataset's for the same
//! vehicles and seed; the pairs that pass the offline filters are scored at the offline
//! trigger moment with the prediction the saved model gives offline on the same
//! window (a separate simulate run); and the reactive vehicle really acts on the
//! predictions.
use crate::common;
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
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-3", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let rec = ctsdg_sim::dataset::load_record(&ds.join("FT-3")).unwrap();
    let dur = rec.simulated_s.to_string();
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "FT-3", "--preset", "tiny", "--constant", "pass", "--duration", &dur, "--record-windows", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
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
    let samples = ctsdg_sim::dataset::read_domain(&ds.join("FT-3")).unwrap();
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
fn a_trained_model_streams_and_its_scores_at_the_trigger_equal_offline_predictions_on_the_same_pairs() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "paper.toml", common::TINY_PRESET);
    let (ds, nets, st, model) = (tmp.path().join("ds"), tmp.path().join("nets"), tmp.path().join("stream"), tmp.path().join("model"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-1,FT-3", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    common::run_bin(&["train", "--data", ds.to_str().unwrap(), "--source", "FT-1", "--method", "erm", "--epochs", "5", "--seed", "1", "--out", model.to_str().unwrap(), "--quiet"]);
    // Stream the target for as long as its dataset was simulated: the same vehicles.
    let dur = ctsdg_sim::dataset::load_record(&ds.join("FT-3")).unwrap().simulated_s.to_string();
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "FT-3", "--preset", "tiny", "--model", model.to_str().unwrap(), "--constant", "yield", "--duration", &dur, "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let s = summary(&st);
    let recs = pairs(&st.join("pairs.jsonl"));
    assert!(recs.len() >= 20, "{} pairs", recs.len());
    assert_eq!(s.pairs_resolved, recs.len());
    assert_eq!(s.models.len(), 2);
    let erm = s.models.iter().find(|m| m.model.starts_with("erm")).unwrap().model.clone();
    // Online = offline on live data, against an independent recomputation: every sample
    // of the offline dataset (a separate simulate run) is a streamed pair that passes the
    // offline filters, with the same trigger moment and label, and the model's online
    // prediction at that moment is the one the saved model gives on the dataset window.
    let samples = ctsdg_sim::dataset::read_domain(&ds.join("FT-3")).unwrap();
    assert_eq!(samples.len(), 60);
    let by_pair: HashMap<(String, String), &PairRecord> = recs.iter().map(|r| ((r.veh_a.clone(), r.veh_b.clone()), r)).collect();
    let trained = ctsdg_sim::model::TrainedModel::load(&model).unwrap();
    let windows: Vec<_> = samples.iter().map(|s| s.features()).collect();
    let offline = trained.predict_proba(&windows).unwrap();
    let mut offline_ok = 0;
    for (smp, p) in samples.iter().zip(&offline) {
        let r = by_pair.get(&(smp.veh_a.clone(), smp.veh_b.clone())).unwrap_or_else(|| panic!("{}: not streamed", smp.sample_id));
        assert_eq!(r.offline_trigger_s, Some(smp.window_end_s), "{}", smp.sample_id);
        assert_eq!(r.a_passes(), smp.label == ctsdg_sim::sample::Label::Pass, "{}: label", smp.sample_id);
        let (_, q) = r.predictions[&erm].iter().find(|(t, _)| (t - smp.window_end_s).abs() < 1e-6).unwrap_or_else(|| panic!("{}: no prediction at the trigger", smp.sample_id));
        assert!((q - p[1]).abs() < 1e-5, "{}: online {q} offline {}", smp.sample_id, p[1]);
        offline_ok += ((p[1] > p[0]) == r.a_passes()) as usize;
    }
    // The trigger view scores every filtered pair once; the dataset is a sample of them.
    let m = s.models.iter().find(|m| m.model == erm).unwrap();
    let trig: Vec<&PairRecord> = recs.iter().filter(|r| r.offline_trigger_s.is_some()).collect();
    assert!(m.trigger_pairs >= samples.len() && m.trigger_pairs == trig.len(), "{} trigger pairs, {} samples", m.trigger_pairs, samples.len());
    let ok = trig.iter().filter(|r| r.predictions[&erm].iter().any(|(t, q)| Some(*t) == r.offline_trigger_s && (*q >= 0.5) == r.a_passes())).count();
    assert!((m.trigger_accuracy.unwrap() - ok as f64 / trig.len() as f64).abs() < 1e-12);
    let sampled_ok: usize = samples.iter().filter(|smp| by_pair[&(smp.veh_a.clone(), smp.veh_b.clone())].predictions[&erm].iter().any(|(t, q)| (t - smp.window_end_s).abs() < 1e-6 && (*q >= 0.5) == (smp.label == ctsdg_sim::sample::Label::Pass))).count();
    assert_eq!(sampled_ok, offline_ok, "online and offline decisions on the dataset's samples");
    // Per-pair horizon bins: each pair counted at most once per bin.
    for b in &m.by_horizon {
        assert!(b.pairs <= recs.len() && b.pairs <= b.n);
    }
    assert!(s.timing.windows > 0 && s.timing.latency_us_p50 > 0.0);
    for f in ["summary.md", "accuracy-horizon.svg", "accuracy-horizon.png"] {
        assert!(st.join(f).is_file(), "{f}");
    }
}

#[test]
fn the_oracle_causes_no_collision_and_a_blind_always_pass_vehicle_causes_what_the_fair_one_avoids() {
    let tmp = tempfile::tempdir().unwrap();
    let nets = tmp.path().join("nets");
    let run = |policy: &str| {
        let st = tmp.path().join(policy);
        common::run_bin(&["stream", common::scenario("paper.toml").to_str().unwrap(), "--domain", "FT-2", "--constant", "pass", "--react", "--react-policy", policy, "--duration", "900", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
        summary(&st)
    };
    let (fair, blind) = (run("fair"), run("blind"));
    for s in [&fair, &blind] {
        let names: Vec<(&str, &str)> = s.modes.iter().map(|m| (m.mode.as_str(), m.controller.as_str())).collect();
        assert_eq!(names, [("default", "sumo"), ("react", "always-pass"), ("react", "oracle")]);
        let (d, r, o) = (&s.modes[0], &s.modes[1], &s.modes[2]);
        assert!(d.path_a_vehicles > 20 && r.controlled_vehicles > 10 && o.controlled_vehicles > 10, "{d:?} {r:?} {o:?}");
        assert_eq!((d.collision_vehicles, d.backend_collision_vehicles, d.ttc_below_1_5_s), (0, 0, 0), "default SUMO behaviour: {d:?}");
        assert!(r.go_decisions > 0 && r.wait_decisions == 0, "{r:?}");
        assert!(o.go_decisions > 0 && o.wait_decisions > 0, "the oracle both goes and waits: {o:?}");
        assert!(d.mean_time_loss_s.is_some() && r.mean_time_loss_s.is_some() && d.vehicle_hours > 0.0);
        // The footprint collisions include every one SUMO itself reported in the zone.
        assert!(r.collision_vehicles >= r.backend_collision_vehicles, "{r:?}");
        assert!((r.collisions_per_veh_h - r.collision_vehicles as f64 / r.vehicle_hours).abs() < 1e-9);
    }
    // Knowing SUMO's own crossing order, the fair vehicle collides with nobody.
    let o = &fair.modes[2];
    assert_eq!((o.collision_vehicles, o.backend_collision_vehicles), (0, 0), "oracle: {o:?}");
    // Acting on "always pass" alone drives into conflicts; the fair vehicle avoids them.
    let (rb, rf) = (&blind.modes[1], &fair.modes[1]);
    assert!(rb.collision_vehicles > 0 && rb.ttc_below_1_5_s > 0, "blind always-pass caused no conflict: {rb:?}");
    assert!(rf.collision_vehicles < rb.collision_vehicles && rf.ttc_below_1_5_s < rb.ttc_below_1_5_s, "fair {rf:?} blind {rb:?}");
}
