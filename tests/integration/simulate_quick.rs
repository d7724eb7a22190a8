//! Every file of a simulated dataset agrees with the others, on each of the four paper
//! domains: balanced classes, 10 Hz windows ending at the recorded trigger moment,
//! labels that follow the crossing times. Run at a small preset (12 windows per class):
//! that the quick preset itself gives 500 balanced windows per domain is what the main
//! job, `make run`, shows (its report lists every dataset's counts and warns about a
//! domain that stopped short).
use crate::common;
use ctsdg_sim::dataset;
use ctsdg_sim::sample::{Label, WINDOW_STEPS};

const SMALL: &str = "[extraction.small]\nsamples_per_class = 12\ntime_limit_s = 20000\n";

#[test]
fn a_small_preset_gives_balanced_consistent_samples_on_every_paper_domain() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("ds");
    let nets = tmp.path().join("nets");
    let scen = common::scenario_with(tmp.path(), "paper.toml", SMALL);
    let text = common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "small", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    assert!(text.contains("kept P"), "summary table: {text}");
    for domain in ["FT-1", "FT-2", "FT-3", "ZS"] {
        let dir = ds.join(domain);
        let samples = dataset::read_domain(&dir).unwrap();
        let pass = samples.iter().filter(|s| s.label == Label::Pass).count();
        assert_eq!(samples.len(), 24, "{domain}: {} samples", samples.len());
        assert_eq!(pass * 2, samples.len(), "{domain}: unbalanced ({pass} pass of {})", samples.len());
        let rec = ctsdg_sim::dataset::load_record(&dir).unwrap();
        assert_eq!(rec.counts.kept, [12, 12]);
        assert_eq!(rec.stopped, "complete");
        for s in &samples {
            assert_eq!(s.domain, domain);
            assert_eq!(s.window.len(), WINDOW_STEPS);
            // 10 Hz, ending at the recorded moment, both approaching.
            for w in s.window.windows(2) {
                assert!((w[1].t_s - w[0].t_s - 0.1).abs() < 1e-6, "{}: steps not 0.1 s apart", s.sample_id);
            }
            let last = s.window.last().unwrap();
            assert_eq!(last.t_s, s.window_end_s);
            assert!(last.s_a_m < 0.0 && last.s_b_m < 0.0, "{}: not approaching", s.sample_id);
            assert!(s.window_end_tta_s <= rec.extraction.trigger_tta_s + 1e-9 && s.window_end_tta_s >= rec.extraction.trigger_tta_s - rec.extraction.trigger_tolerance_s - 1e-9);
            assert_eq!(s.label == Label::Pass, s.t_cross_a_s < s.t_cross_b_s);
            assert!((s.t_cross_a_s - s.t_cross_b_s).abs() <= rec.extraction.max_arrival_gap_s);
        }
    }
}

#[test]
fn extraction_memory_is_bounded_by_traffic_not_time() {
    // One domain simulated 4x longer holds no more live state than the short run.
    let tmp = tempfile::tempdir().unwrap();
    let extra = "[extraction.short]\nsamples_per_class = 10000000\ntime_limit_s = 1500\n[extraction.long]\nsamples_per_class = 10000000\ntime_limit_s = 6000\n";
    let scen = common::scenario_with(tmp.path(), "paper.toml", extra);
    let nets = tmp.path().join("nets");
    let mut peaks = Vec::new();
    for p in ["short", "long"] {
        let out = tmp.path().join(p);
        common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", p, "--domain", "FT-2", "--out", out.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
        let rec = ctsdg_sim::dataset::load_record(&out.join("FT-2")).unwrap();
        peaks.push((rec.counts.peak_live, rec.counts.vehicles_seen));
    }
    let ((short_peak, short_seen), (long_peak, long_seen)) = (peaks[0], peaks[1]);
    assert!(long_seen > 3 * short_seen, "{long_seen} vs {short_seen} vehicles");
    assert!(long_peak < 100, "peak live items {long_peak}");
    assert!(long_peak <= 2 * short_peak.max(10), "live state grew with time: {short_peak} -> {long_peak}");
}
