//! Diagnosis per run and CTSDG's schedule: a collapsed run is flagged
//! `degenerate` and a healthy one is not; every trained model directory holds its
//! per-epoch `history.csv`; `converged` follows the convergence rule; a `phase1_epochs`
//! that leaves no room for phase 2 is refused naming the field; phase 1 ends when
//! `l_con` stops improving (or exactly at `phase1_epochs` for `ctsdg-paper`); a
//! reference rule is fitted without epochs.
use ctsdg_sim::model::store::HISTORY_FILE;
use ctsdg_sim::nn::synthetic::synthetic_domains;
use ctsdg_sim::model::train::{NoProgress, TrainSpec};
use ctsdg_sim::model::{self, TrainOptions, TrainedModel};

fn spec(method: &str, hp: serde_json::Value, options: TrainOptions) -> TrainSpec {
    TrainSpec {
        method: method.into(),
        hparams: hp.as_object().cloned().unwrap_or_default(),
        seed: 3,
        source_domains: vec!["FT-1".into(), "FT-2".into()],
        options,
    }
}

fn train(method: &str, hp: serde_json::Value, options: TrainOptions) -> TrainedModel {
    let s = synthetic_domains(&["FT-1", "FT-2"], 80, 4);
    model::train(&s, &spec(method, hp, options), &mut NoProgress).unwrap()
}

#[test]
fn a_collapsed_run_is_flagged_degenerate_and_a_healthy_one_is_not() {
    let opts = TrainOptions { max_epochs: 30, patience: 5, ..Default::default() };
    // A learning rate of 1 blows ERM's ReLU and GRU units into saturation: a constant
    // prediction, whose validation accuracy is the class prior.
    let collapsed = train("erm", serde_json::json!({"lr": 1.0}), opts.clone());
    let healthy = train("erm", serde_json::json!({}), opts);
    let (c, h) = (&collapsed.config, &healthy.config);
    eprintln!("collapsed: val acc {:?}; healthy: val acc {:?}", c.best_val_acc, h.best_val_acc);
    assert_eq!(c.degenerate, Some(true), "val acc {:?}", c.best_val_acc);
    assert_eq!(h.degenerate, Some(false), "val acc {:?}", h.best_val_acc);
    // `converged` is "stopped early, before the epoch cap, after the minimum of
    // epochs, not on an early plateau" (`model::train`).
    for m in [c, h] {
        let rule = m.stopped_early && m.epochs_run >= ctsdg_sim::model::train::MIN_EPOCHS && m.plateau != Some(true);
        assert_eq!(m.converged, Some(rule));
        assert!(m.converged != Some(true) || m.epochs_run < 30);
    }
    // Both land in config.json and survive loading.
    let dir = tempfile::tempdir().unwrap();
    collapsed.save(dir.path()).unwrap();
    let loaded = TrainedModel::load(dir.path()).unwrap();
    assert_eq!((loaded.config.converged, loaded.config.degenerate), (c.converged, Some(true)));
}

#[test]
fn every_trained_model_directory_holds_its_per_epoch_history() {
    let m = train("ctsdg", serde_json::json!({"phase1_epochs": 3}), TrainOptions { max_epochs: 8, patience: 20, ..Default::default() });
    let dir = tempfile::tempdir().unwrap();
    m.save(dir.path()).unwrap();
    let mut rd = csv::Reader::from_path(dir.path().join(HISTORY_FILE)).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(str::to_string).collect();
    for col in ["epoch", "phase", "selects", "val_loss", "val_acc", "loss", "con", "lv", "ly", "lr"] {
        assert!(header.contains(&col.to_string()), "no column {col} in {header:?}");
    }
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), m.config.epochs_run);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let report = m.report.as_ref().unwrap();
    for (row, r) in rows.iter().zip(&report.history) {
        assert_eq!(row[col("epoch")].parse::<usize>().unwrap(), r.epoch);
        assert_eq!(&row[col("phase")], r.phase);
        assert_eq!(row[col("val_acc")].parse::<f64>().unwrap(), r.val_acc);
        // Phase 1 has l_con and no cross-entropy; phase 2 the reverse.
        let phase1 = r.phase.starts_with('1');
        assert_eq!(row[col("con")].is_empty(), !phase1, "epoch {}", r.epoch);
        assert_eq!(row[col("ly")].is_empty(), phase1, "epoch {}", r.epoch);
    }
    assert!(rows.iter().any(|r| r[col("phase")].starts_with('2')), "phase 2 ran");
}

#[test]
fn a_phase1_that_leaves_no_phase2_is_refused_naming_the_field() {
    let s = synthetic_domains(&["FT-1", "FT-2"], 20, 4);
    for p1 in [10, 12] {
        let err = model::train(&s, &spec("ctsdg", serde_json::json!({"phase1_epochs": p1}), TrainOptions { max_epochs: 10, ..Default::default() }), &mut NoProgress)
            .err()
            .expect("phase1_epochs >= max_epochs is refused")
            .to_string();
        assert!(err.contains("phase1_epochs") && err.contains("max_epochs") && err.contains(&format!("({p1})")), "{err}");
    }
    // One epoch of room is enough.
    let ok = model::train(&s, &spec("ctsdg", serde_json::json!({"phase1_epochs": 9}), TrainOptions { max_epochs: 10, ..Default::default() }), &mut NoProgress);
    assert!(ok.is_ok(), "{:?}", ok.err().map(|e| e.to_string()));
}

/// Epochs of phase 1 in a run's history.
fn phase1_epochs(m: &TrainedModel) -> usize {
    m.report.as_ref().unwrap().history.iter().filter(|r| r.phase.starts_with('1')).count()
}

#[test]
fn phase1_ends_when_l_con_stops_improving_and_the_paper_variant_runs_its_fixed_length() {
    let opts = TrainOptions { max_epochs: 45, patience: 3, ..Default::default() };
    let m = train("ctsdg", serde_json::json!({"phase1_epochs": 40, "phase1_patience": 2}), opts.clone());
    let hist = &m.report.as_ref().unwrap().history;
    let n1 = phase1_epochs(&m);
    assert!(n1 >= 3 && n1 < 40, "phase 1 ran {n1} epochs");
    // It ended because the epoch-mean l_con of the last 2 epochs did not beat the best
    // before them by PHASE1_MIN_DELTA.
    let con: Vec<f64> = hist[..n1].iter().map(|r| r.losses.iter().find(|(k, _)| k == "con").unwrap().1).collect();
    let best_before = con[..n1 - 2].iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(con[n1 - 2..].iter().all(|&c| c >= best_before - ctsdg_sim::algorithms::ctsdg::PHASE1_MIN_DELTA), "{con:?}");
    // The paper variant: exactly phase1_epochs.
    let p = train("ctsdg-paper", serde_json::json!({"phase1_epochs": 4}), TrainOptions { max_epochs: 10, patience: 20, ..Default::default() });
    assert_eq!(phase1_epochs(&p), 4);
    assert_eq!(p.config.hparams["space"], "output");
    assert_eq!(p.config.hparams["fresh_phase2_optimizer"], false);
}

#[test]
fn a_reference_is_fitted_without_epochs() {
    let m = train("gap-tta", serde_json::json!({}), TrainOptions::default());
    let c = &m.config;
    assert_eq!((c.epochs_run, c.best_epoch, c.converged, c.stopped_early), (0, None, None, false));
    assert!(c.best_val_acc.is_some() && c.degenerate.is_some());
    assert!(m.report.as_ref().unwrap().history.is_empty());
}

/// The collapse rate of CTSDG's variants on the synthetic three-domain set of
/// `model_end_to_end` (FT-1,FT-2 -> FT-3, `phase1_epochs` 5, at most 40 epochs,
/// patience 10, batch 16), 20 seeds each: a measurement in seconds per run, reported
/// in the README ("CTSDG stability"). Run with
/// `cargo nextest run --release --run-ignored only -E 'test(ctsdg_collapse_rate_on_the_synthetic_set)' --no-capture`.
#[test]
#[ignore = "a measurement (about 5 minutes), not a check"]
fn ctsdg_collapse_rate_on_the_synthetic_set() {
    let all = synthetic_domains(&["FT-1", "FT-2", "FT-3"], 160, 7);
    let (src, tgt): (Vec<_>, Vec<_>) = all.into_iter().partition(|s| s.domain != "FT-3");
    let variants = [
        ("ctsdg-paper", serde_json::json!({})),
        ("ctsdg-paper", serde_json::json!({"fresh_phase2_optimizer": true})),
        ("ctsdg-paper", serde_json::json!({"space": "rep"})),
        ("ctsdg", serde_json::json!({})),
    ];
    println!("| variant | collapsed / n | source-val accuracy, mean (min) | target accuracy, mean (std) |");
    println!("| --- | --- | --- | --- |");
    let mut default_collapses = usize::MAX;
    for (m, extra) in variants {
        let (mut collapsed, mut val, mut acc) = (0usize, Vec::new(), Vec::new());
        for seed in 0..20u64 {
            let mut hp = extra.as_object().unwrap().clone();
            hp.insert("phase1_epochs".into(), 5.into());
            let spec = TrainSpec { method: m.into(), hparams: hp, seed, source_domains: vec!["FT-1".into(), "FT-2".into()], options: TrainOptions { max_epochs: 40, patience: 10, ..Default::default() } };
            let t = model::train(&src, &spec, &mut NoProgress).unwrap();
            collapsed += usize::from(t.config.degenerate == Some(true));
            val.push(100.0 * t.config.best_val_acc.unwrap());
            acc.push(100.0 * t.evaluate(&tgt).unwrap().accuracy);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let sd = |v: &[f64]| (v.iter().map(|x| (x - mean(v)).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        let min = val.iter().cloned().fold(f64::INFINITY, f64::min);
        println!("| `{m}` {extra} | {collapsed}/20 | {:.1} ({min:.1}) | {:.1} ({:.1}) |", mean(&val), mean(&acc), sd(&acc));
        if m == "ctsdg" {
            default_collapses = collapsed;
        }
    }
    assert_eq!(default_collapses, 0, "the default collapsed");
}
