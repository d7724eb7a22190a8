//! The throughput benchmark runs end to end and reports both sides.
use crate::common;

#[test]
fn bench_sim_reports_both_sides_and_a_ratio() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "paper.toml", "[extraction.b]\nsamples_per_class = 10000000\ntime_limit_s = 300\n");
    let json = tmp.path().join("r.json");
    let nets = tmp.path().join("nets");
    let text = common::run_bin(&["perf", "sim", "--scenario", scen.to_str().unwrap(), "--domain", "FT-1", "--preset", "b", "--repeats", "1", "--nets", nets.to_str().unwrap(), "--json", json.to_str().unwrap()]);
    assert!(text.contains("ratio"), "{text}");
    let r: ctsdg_sim::perf::sim::SimBenchReport = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!((r.plain_s.len(), r.pipeline_s.len()), (1, 1));
    assert_eq!(r.simulated_s, 300.0);
    assert!(r.vehicle_steps > 1000.0 && r.mean_vehicles > 1.0, "{r:?}");
    assert!(r.ratio > 0.0 && r.ratio.is_finite());
    // The floor ran as many steps as the pipeline (libsumo stepping alone) and is timed.
    assert_eq!((r.floor_cpu_s.len(), r.floor_simulated_s), (1, 300.0));
    assert!(r.floor_cpu_s[0] > 0.0 && r.floor_cpu_ratio.is_finite() && r.pipeline_over_floor_cpu_ratio > 0.0, "{r:?}");
    assert!(text.contains("floor / plain"), "{text}");
}
