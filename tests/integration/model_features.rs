//! The input representation of the learned methods (`features`, `nn::features`): on
//! a small real (SUMO) dataset, the `tta` inputs of the front end equal a
//! recomputation from `windows.csv` written out here from their definitions, and they
//! read nothing after a step (shuffling the steps after it changes nothing, nor does
//! the label); ERM with `features = "tta"` trains, saves, evaluates and benches
//! through the binary.
use crate::bench_support;
use crate::common;
use ctsdg_sim::nn::features::{inputs, Features};
use ctsdg_sim::nn::Normalizer;
use rand::seq::SliceRandom;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(serde::Deserialize)]
struct WindowRow {
    sample_id: String,
    step: usize,
    s_a_m: f64,
    d_a_m: f64,
    s_b_m: f64,
    d_b_m: f64,
}

/// Steps of (s_A, d_A, s_B, d_B) per sample, from `windows.csv` alone.
fn csv_windows(dir: &Path) -> BTreeMap<String, Vec<[f64; 4]>> {
    let mut out: BTreeMap<String, Vec<[f64; 4]>> = BTreeMap::new();
    for r in csv::Reader::from_path(dir.join("windows.csv")).unwrap().deserialize::<WindowRow>() {
        let r = r.unwrap();
        let w = out.entry(r.sample_id).or_default();
        assert_eq!(w.len(), r.step, "steps in order");
        // As the predictors read them (f32), then computed in f64.
        w.push([r.s_a_m, r.d_a_m, r.s_b_m, r.d_b_m].map(|v| v as f32 as f64));
    }
    out
}

/// The seven `tta` inputs of each step, written out from the documented definitions
/// (docs/training.md, nn::features): TTA at constant velocity from the step and the
/// one before, capped at 30 s; the difference; the second difference of s over
/// 0.01 s^2; d. Step 0: no velocity (the cap), no acceleration; step 1: no
/// acceleration.
fn recompute(w: &[[f64; 4]]) -> Vec<[f64; 7]> {
    let tta = |prev: f64, now: f64| -> f64 {
        if now >= 0.0 {
            return 0.0;
        }
        let v = (now - prev) / 0.1;
        if v > 0.0 { (-now / v).min(30.0) } else { 30.0 }
    };
    (0..w.len())
        .map(|t| {
            let now = w[t];
            let (ta, tb) = if t == 0 { (tta(now[0], now[0]), tta(now[2], now[2])) } else { (tta(w[t - 1][0], now[0]), tta(w[t - 1][2], now[2])) };
            let acc = |c: usize| if t < 2 { 0.0 } else { (now[c] - 2.0 * w[t - 1][c] + w[t - 2][c]) / 0.01 };
            [ta, tb, tb - ta, acc(0), acc(2), now[1], now[3]]
        })
        .collect()
}

fn simulate(tmp: &Path) -> std::path::PathBuf {
    let scen = common::scenario_with(tmp, "paper.toml", common::TINY_PRESET);
    let (ds, nets) = (tmp.join("ds"), tmp.join("nets"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-1,FT-3", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    ds
}

#[test]
fn tta_inputs_equal_a_recomputation_from_windows_csv_and_read_nothing_after_a_step() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = simulate(tmp.path());
    let dir = ds.join("FT-1");
    let samples = ctsdg_sim::dataset::read_domain(&dir).unwrap();
    let csv = csv_windows(&dir);
    assert_eq!(csv.len(), samples.len());
    let windows: Vec<_> = samples.iter().map(|s| s.features()).collect();
    let want: Vec<Vec<[f64; 7]>> = samples.iter().map(|s| recompute(&csv[&s.sample_id])).collect();
    // Unstandardised, each step of each window, to float precision.
    let mut moving = 0;
    for ((s, w), r) in samples.iter().zip(&windows).zip(&want) {
        let got = inputs(Features::Tta, w);
        let both = inputs(Features::RawTta, w);
        for t in 0..10 {
            for k in 0..7 {
                let (g, e) = (got[t * 7 + k] as f64, r[t][k]);
                assert!((g - e).abs() <= 1e-3 * e.abs().max(1.0), "{} step {t} input {k}: {g} vs {e}", s.sample_id);
                assert_eq!(both[t * 11 + 4 + k], got[t * 7 + k]);
            }
            for k in 0..4 {
                assert_eq!(both[t * 11 + k] as f64, csv[&s.sample_id][t][k], "raw part");
            }
        }
        moving += usize::from(r[9][0] < 30.0 && r[9][3] != 0.0);
    }
    assert!(moving > samples.len() / 2, "most vehicles A arrive and change speed: {moving}/{}", samples.len());
    // Standardised by a normaliser fitted on these windows: the means and (n - 1)
    // standard deviations of the recomputed inputs over all steps, floored at 0.1.
    let n = Normalizer::fit_features(Features::Tta, &windows);
    assert_eq!(n.features, Features::Tta);
    let rows: Vec<&[f64; 7]> = want.iter().flatten().collect();
    for k in 0..7 {
        let m = rows.iter().map(|r| r[k]).sum::<f64>() / rows.len() as f64;
        let sd = (rows.iter().map(|r| (r[k] - m).powi(2)).sum::<f64>() / (rows.len() - 1) as f64).sqrt().max(0.1);
        assert!((n.mean[k] as f64 - m).abs() <= 1e-3 * m.abs().max(1.0), "mean {k}: {} vs {m}", n.mean[k]);
        assert!((n.std[k] as f64 - sd).abs() <= 1e-3 * sd, "std {k}: {} vs {sd}", n.std[k]);
        for (w, r) in windows.iter().zip(&want).take(20) {
            let x = n.apply(w);
            for t in 0..10 {
                let e = (r[t][k] - n.mean[k] as f64) / n.std[k] as f64;
                assert!((x[t * 7 + k] as f64 - e).abs() < 1e-3 * e.abs().max(1.0), "standardised input {k} step {t}");
            }
        }
    }
    // Causal: the steps after step k, shuffled, change no input of steps 0..=k.
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(7);
    for w in windows.iter().take(40) {
        for f in [Features::Tta, Features::RawTta] {
            let full = inputs(f, w);
            for k in 0..9 {
                let mut v = *w;
                v[k + 1..].shuffle(&mut rng);
                v[k + 1..].reverse();
                let cut = (k + 1) * f.width();
                assert_eq!(inputs(f, &v)[..cut], full[..cut], "{f}: steps after {k} changed the inputs up to it");
            }
        }
    }
    // Nor does anything outside the window: its label, crossing times, the TTA at
    // the cut.
    for s in samples.iter().take(40) {
        let mut o = s.clone();
        o.label = if o.label.class() == 1 { ctsdg_sim::sample::Label::Yield } else { ctsdg_sim::sample::Label::Pass };
        o.t_cross_a_s += 5.0;
        o.t_cross_b_s -= 5.0;
        o.window_end_tta_s = 0.0;
        assert_eq!(n.apply(&o.features()), n.apply(&s.features()));
    }
}

#[test]
fn erm_with_tta_inputs_trains_evaluates_and_benches() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = simulate(tmp.path());
    let model = tmp.path().join("erm-tta");
    common::run_bin(&["train", "--data", ds.to_str().unwrap(), "--source", "FT-1", "--method", "erm", "--hparam", "features=tta", "--epochs", "5", "--out", model.to_str().unwrap(), "--quiet"]);
    let cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(model.join("config.json")).unwrap()).unwrap();
    assert_eq!(cfg["hparams"]["features"], "tta", "{cfg}");
    assert_eq!(cfg["input"]["features"], 7);
    let norm: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(model.join("normalizer.json")).unwrap()).unwrap();
    assert_eq!(norm["features"], "tta");
    assert_eq!(norm["mean"].as_array().unwrap().len(), 7);
    let json = tmp.path().join("eval.json");
    common::run_bin(&["evaluate", "--model", model.to_str().unwrap(), "--data", ds.to_str().unwrap(), "--target", "FT-3", "--json", json.to_str().unwrap()]);
    let out: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let acc = out["accuracy"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&acc) && out["nll"].as_f64().unwrap().is_finite(), "{out}");
    // The same model with raw inputs is another model (its normaliser has no
    // `features` and 4 means).
    let raw = tmp.path().join("erm-raw");
    common::run_bin(&["train", "--data", ds.to_str().unwrap(), "--source", "FT-1", "--method", "erm", "--hparam", "features=raw", "--epochs", "5", "--out", raw.to_str().unwrap(), "--quiet"]);
    let norm: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(raw.join("normalizer.json")).unwrap()).unwrap();
    assert!(norm.get("features").is_none() && norm["mean"].as_array().unwrap().len() == 4, "{norm}");
    let cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(raw.join("config.json")).unwrap()).unwrap();
    assert!(cfg["hparams"].get("features").is_none(), "raw is the default, not written: {cfg}");

    // A benchmark with each learned method at raw and tta inputs.
    let suite = bench_support::tiny_suite(
        tmp.path(),
        r#"
[benchmark]
seeds = 1
methods = ["erm", "cv-tta"]
features = ["raw", "tta"]
preset = "tiny"
[[benchmark.split]]
source = ["A", "B"]
target = ["C"]
[benchmark.training.tiny]
max_epochs = 3
patience = 2
batch_size = 16
"#,
    );
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("bnets"));
    bench_support::run_ok(bench_support::bench_cmd(&suite, &out, &data, &nets));
    let lines = bench_support::result_lines(&out);
    let mut methods: Vec<&str> = lines.iter().map(|l| l["method"].as_str().unwrap()).collect();
    methods.sort();
    assert_eq!(methods, ["cv-tta", "erm", "erm@tta"]);
    for l in &lines {
        assert_eq!(l["status"], "ok", "{l}");
    }
    let key = lines.iter().find(|l| l["method"] == "erm@tta").unwrap()["key"].as_str().unwrap();
    let n: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("jobs").join(key).join("model/normalizer.json")).unwrap()).unwrap();
    assert_eq!(n["features"], "tta");
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("erm@tta"), "{readme}");
}
