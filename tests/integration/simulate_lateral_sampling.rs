//! Lateral motion and honest sampling on a simulated paper domain: with the sublane
//! model and the lateral driver parameters of `paper.toml`, d varies on both paths
//! (recorded in `domain.json`), and each class is a reservoir sample over the whole
//! run, so the commoner class is not taken from the run's start (first come).
use crate::common;
use ctsdg_sim::dataset;
use ctsdg_sim::sample::{Label, LateralSpread};

fn simulate_ft1(tmp: &std::path::Path) -> std::path::PathBuf {
    let scen = common::scenario_with(tmp, "paper.toml", "[extraction.small]\nsamples_per_class = 30\ntime_limit_s = 20000\n");
    let (ds, nets) = (tmp.join("ds"), tmp.join("nets"));
    let out = common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "small", "--domain", "FT-1", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap(), "--stats"]);
    assert!(out.contains("sd dA m") && out.contains("2nd slowed %"), "{out}");
    ds.join("FT-1")
}

#[test]
fn simulated_paper_domain_has_lateral_spread_on_both_paths() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = simulate_ft1(tmp.path());
    let rec = ctsdg_sim::dataset::load_record(&dir).unwrap();
    let samples = dataset::read_domain(&dir).unwrap();
    let spread = LateralSpread::of(&samples);
    assert!(spread.std_d_a_m > 0.1 && spread.std_d_b_m > 0.1, "{spread:?}");
    assert!((rec.lateral.std_d_a_m - spread.std_d_a_m).abs() < 1e-9 && (rec.lateral.std_d_b_m - spread.std_d_b_m).abs() < 1e-9, "domain.json {:?} vs windows.csv {spread:?}", rec.lateral);
    // d also moves within a vehicle's window, not only between vehicles.
    let moving = samples.iter().filter(|s| {
        let (lo, hi) = s.window.iter().fold((f64::MAX, f64::MIN), |(lo, hi), w| (lo.min(w.d_a_m), hi.max(w.d_a_m)));
        hi - lo > 0.01
    });
    assert!(moving.count() * 5 >= samples.len(), "d_a is constant within most windows");
}

#[test]
fn each_class_is_sampled_over_the_whole_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = simulate_ft1(tmp.path());
    let rec = ctsdg_sim::dataset::load_record(&dir).unwrap();
    let samples = dataset::read_domain(&dir).unwrap();
    assert_eq!(rec.counts.kept, [30, 30]);
    // FT-1 finds about twice as many "yield" as "pass" pairs: first come would take
    // every kept yield sample from the run's first half (mean near a quarter of it).
    let common = if rec.counts.found[0] > rec.counts.found[1] { Label::Yield } else { Label::Pass };
    let found = rec.counts.found[common.class()];
    assert!(found * 2 >= 3 * 30, "found {:?}", rec.counts.found);
    let t: Vec<f64> = samples.iter().filter(|s| s.label == common).map(|s| s.window_end_s).collect();
    let mean = t.iter().sum::<f64>() / t.len() as f64;
    let last = t.iter().cloned().fold(f64::MIN, f64::max);
    let end = rec.simulated_s;
    assert!(mean > 0.3 * end && mean < 0.7 * end, "commoner class mean window end {mean:.0} s of {end:.0} s");
    assert!(last > 0.75 * end, "latest commoner-class sample at {last:.0} s of {end:.0} s");
    // Samples are numbered in order of time.
    assert!(samples.windows(2).all(|w| w[0].window_end_s <= w[1].window_end_s));
}
