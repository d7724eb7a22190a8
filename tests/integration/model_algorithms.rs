//! The algorithm registry and CTSDG's loss terms: every entry builds, trains, and
//! round-trips its weights; parameter counts stay within 10% of CTSDG's; each
//! ablation switch changes exactly the term it names; gradients are finite;
//! hyperparameters are validated; a model overfits 64 windows.
use ctsdg_sim::algorithms::ctsdg::{Ctsdg, CtsdgHparams, CtsdgTerms, Space};
use ctsdg_sim::algorithms::erm::{Erm, ErmHparams};
use ctsdg_sim::algorithms::{self, Algorithm, Batch, InputSpec, ALGORITHMS};
use ctsdg_sim::algorithms::common::{ganin_lambda, grad_reverse};
use ctsdg_sim::algorithms::irm::dummy_scale_grad;
use ctsdg_sim::nn::data::TrainData;
use ctsdg_sim::nn::losses::Metric;
use ctsdg_sim::nn::synthetic::synthetic_domains;
use ctsdg_sim::model::train::{fit, validate, NoProgress};
use ctsdg_sim::model::store::{TrainedModel, TrainingConfig, FORMAT_VERSION};
use ctsdg_sim::model::{init_threads, TrainOptions};
use std::collections::HashMap;

fn data(per_domain: usize) -> TrainData {
    init_threads();
    let s = synthetic_domains(&["A", "B"], per_domain, 3);
    TrainData::from_samples(&s, &["A".into(), "B".into()], 0.2, &mut algorithms::rng_for(0, "split")).unwrap()
}

/// A model-directory record for an algorithm trained by hand (not by `train`).
fn trained(a: Box<dyn Algorithm>, d: &TrainData, seed: u64) -> TrainedModel {
    let config = TrainingConfig {
        format_version: FORMAT_VERSION,
        crate_version: "test".into(),
        method: a.name().to_string(),
        hparams: a.hparams(),
        seed,
        source_domains: d.domains.clone(),
        options: TrainOptions::default(),
        input: InputSpec::default(),
        n_params: a.n_params(),
        n_train: d.train.len(),
        n_val: d.val.len(),
        epochs_run: 2,
        best_epoch: None,
        best_val_loss: None,
        best_val_acc: None,
        stopped_early: false,
        converged: None,
        plateau: None,
        restart: None,
        degenerate: None,
        wall_time_s: 0.0,
    };
    TrainedModel { algorithm: a, normalizer: d.normalizer.clone(), config, report: None }
}

#[test]
fn algorithm_registry_every_entry_trains_saves_loads_and_predicts_identically() {
    let d = data(48);
    let ctsdg_params = (algorithms::find("ctsdg").unwrap().build)(&InputSpec::default(), 2, &(algorithms::find("ctsdg").unwrap().default_hparams)(), 0).unwrap().n_params();
    assert_eq!(ctsdg_params, 5794);
    let dir = tempfile::tempdir().unwrap();
    let raw: Vec<_> = synthetic_domains(&["A", "B"], 8, 4).iter().map(|s| s.features()).collect();
    for e in ALGORITHMS {
        let mut a = (e.build)(&InputSpec::default(), 2, &(e.default_hparams)(), 1).unwrap();
        assert_eq!(a.name(), e.name);
        if e.reference {
            // A reference rule has no update step and no seeded weights: it is fitted in
            // one pass (through `fit`, which runs no epoch for it), and must still
            // predict probabilities and survive the model directory.
            assert!(!a.trains_by_epochs(), "{}: a reference is not trained by epochs", e.name);
            assert!(a.update(&Batch { data: &d.train, idx: &[0, 1] }).is_err(), "{}: update must refuse", e.name);
            let r = fit(a.as_mut(), &d, &TrainOptions::default(), &mut algorithms::rng_for(0, "shuffle"), &mut NoProgress).unwrap();
            assert_eq!((r.epochs_run, r.converged), (0, None), "{}", e.name);
            let x = d.val.batch_x(&(0..d.val.len()).collect::<Vec<_>>()).unwrap();
            let rows = a.predict(&x, d.val.len()).unwrap().to_vec2::<f32>().unwrap();
            assert!(rows.iter().all(|r| r.iter().all(|v| v.is_finite() && *v > 0.0) && (r[0] + r[1] - 1.0).abs() < 1e-5), "{}: not probabilities", e.name);
            let m = trained(a, &d, 1);
            let want = m.predict_proba(&raw).unwrap();
            let path = dir.path().join(e.name);
            m.save(&path).unwrap();
            let loaded = TrainedModel::load(&path).unwrap();
            assert_eq!(loaded.predict_proba(&raw).unwrap(), want, "{}: loaded reference predicts differently", e.name);
            continue;
        }
        let n = a.n_params() as f64;
        let off = (n - ctsdg_params as f64) / ctsdg_params as f64;
        println!("{:<14} {:>6} parameters ({:+.1}% of CTSDG's)", e.name, a.n_params(), 100.0 * off);
        assert!(off.abs() <= 0.1, "{}: {n} parameters", e.name);
        for epoch in [0, 30] {
            a.begin_epoch(epoch, &d.train).unwrap();
            for k in 0..3 {
                let idx: Vec<usize> = (k * 16..k * 16 + 16).collect();
                let losses = a.update(&Batch { data: &d.train, idx: &idx }).unwrap();
                assert_eq!(losses[0].0, "loss");
                assert!(losses.iter().all(|(_, v)| v.is_finite()), "{}: {losses:?}", e.name);
            }
        }
        let x = d.val.batch_x(&(0..d.val.len()).collect::<Vec<_>>()).unwrap();
        let p = a.predict(&x, d.val.len()).unwrap();
        assert_eq!(p.dims(), &[d.val.len(), 2]);
        let rows = p.to_vec2::<f32>().unwrap();
        assert!(rows.iter().all(|r| r.iter().all(|v| v.is_finite()) && (r[0] + r[1] - 1.0).abs() < 1e-5), "{}: not probabilities", e.name);
        let state: HashMap<_, _> = a.state().unwrap().into_iter().collect();
        let mut b = (e.build)(&InputSpec::default(), 2, &a.hparams(), 99).unwrap();
        let pb0 = b.predict(&x, d.val.len()).unwrap().to_vec2::<f32>().unwrap();
        assert_ne!(pb0, rows, "{}: a different seed gives different weights", e.name);
        b.load_state(&state).unwrap();
        assert_eq!(b.predict(&x, d.val.len()).unwrap().to_vec2::<f32>().unwrap(), rows, "{}", e.name);
        // Through the real model directory: save, load, same probabilities.
        let m = trained(a, &d, 1);
        let want = m.predict_proba(&raw).unwrap();
        let path = dir.path().join(e.name);
        m.save(&path).unwrap();
        let loaded = TrainedModel::load(&path).unwrap();
        assert_eq!(loaded.algorithm.name(), e.name);
        assert_eq!(loaded.algorithm.n_params(), m.algorithm.n_params());
        assert_eq!(loaded.predict_proba(&raw).unwrap(), want, "{}: loaded model predicts differently", e.name);
    }
}

#[test]
fn algorithm_registry_every_entry_is_bit_for_bit_deterministic_for_a_seed() {
    let d = data(32);
    // References have no seeded part (no weights drawn, no noise, no update): skipped.
    for e in ALGORITHMS.iter().filter(|e| !e.reference) {
        let run = |seed: u64| {
            let mut a = (e.build)(&InputSpec::default(), 2, &(e.default_hparams)(), seed).unwrap();
            a.begin_epoch(30, &d.train).unwrap();
            let mut out = Vec::new();
            for k in 0..2 {
                let idx: Vec<usize> = (k * 16..k * 16 + 16).collect();
                out.extend(a.update(&Batch { data: &d.train, idx: &idx }).unwrap().into_iter().map(|(_, v)| v));
            }
            out
        };
        let first = run(7);
        assert_eq!(first, run(7), "{}: same seed, different losses", e.name);
        assert_ne!(first, run(8), "{}: the seed has no effect", e.name);
    }
}

#[test]
fn algorithm_registry_every_entry_rejects_a_bad_learning_rate_and_unknown_keys() {
    for e in ALGORITHMS {
        if e.reference {
            // No learning rate: one of its own hyperparameters is checked instead.
            let (key, bad, range) = match e.name {
                "logistic-tta" => ("alpha", -1.0, "[0, 1e6]"),
                "forest-tta" => ("bootstrap_proportion", 0.0, "(0, 1]"),
                _ => ("tta_scale_s", 0.0, "(0, 100]"),
            };
            let mut o = serde_json::Map::new();
            o.insert(key.into(), bad.into());
            let err = (e.build)(&InputSpec::default(), 2, &e.resolve_hparams(&o), 0).err().map(|x| x.to_string()).unwrap_or_default();
            assert!(err.contains(key) && err.contains(range), "{}: {err}", e.name);
            let mut o = serde_json::Map::new();
            o.insert("lr".into(), 0.1.into());
            let err = (e.build)(&InputSpec::default(), 2, &e.resolve_hparams(&o), 0).err().map(|x| x.to_string()).unwrap_or_default();
            assert!(err.contains("lr"), "{}: a reference has no lr: {err}", e.name);
            continue;
        }
        let mut o = serde_json::Map::new();
        o.insert("lr".into(), (-1.0).into());
        let err = (e.build)(&InputSpec::default(), 2, &e.resolve_hparams(&o), 0).err().map(|x| x.to_string()).unwrap_or_default();
        assert!(err.contains("lr") && err.contains("(0, 1]"), "{}: {err}", e.name);
        let mut o = serde_json::Map::new();
        o.insert("no_such_field".into(), 1.into());
        let err = (e.build)(&InputSpec::default(), 2, &e.resolve_hparams(&o), 0).err().map(|x| x.to_string()).unwrap_or_default();
        assert!(err.contains("no_such_field"), "{}: {err}", e.name);
    }
}

/// Terms of the same batch for two variants built from the same seed (so the same
/// weights and the same noise).
fn terms(name: &'static str, hp: CtsdgHparams, epoch: usize) -> CtsdgTerms {
    let d = data(64);
    let mut c = Ctsdg::new(name, &InputSpec::default(), 2, hp, 5).unwrap();
    c.begin_epoch(0, &d.train).unwrap();
    c.set_epoch(epoch);
    let idx: Vec<usize> = (0..16).collect();
    c.losses(&Batch { data: &d.train, idx: &idx }).unwrap().1
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-5 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn each_ablation_switch_changes_exactly_the_term_it_names() {
    for epoch in [0usize, 30] {
        let full = terms("ctsdg", CtsdgHparams::for_variant("ctsdg"), epoch);
        assert_eq!(full.phase, if epoch == 0 { 1 } else { 2 });
        assert!(full.lv != 0.0 && full.kl > 0.0);
        if epoch == 0 {
            assert!(full.con > 0.0 && full.ly == 0.0 && full.lr == 0.0);
            assert!(close(full.total, full.con + 1e-4 * full.lv));
        } else {
            assert!(full.con == 0.0 && full.ly > 0.0 && full.lr > 0.0);
            assert!(close(full.total, full.ly + 1e-4 * full.lv + full.lr));
        }
        // w/o L_v: L_v gone, every other term identical.
        let t = terms("ctsdg-no-lv", CtsdgHparams::for_variant("ctsdg-no-lv"), epoch);
        assert_eq!((t.lv, t.kl, t.nll), (0.0, 0.0, 0.0));
        assert!(close(t.con, full.con) && close(t.ly, full.ly) && close(t.lr, full.lr));
        assert!(close(t.total, full.total - 1e-4 * full.lv), "{epoch}: {t:?} vs {full:?}");
        // w/o l_con: the contrastive term gone, the rest identical.
        let t = terms("ctsdg-no-con", CtsdgHparams::for_variant("ctsdg-no-con"), epoch);
        assert_eq!(t.con, 0.0);
        assert!(close(t.lv, full.lv) && close(t.ly, full.ly) && close(t.lr, full.lr));
        assert!(close(t.total, full.total - full.con));
        // L_beta = l1 / l2: only the metric-based terms (l_con, L_r) change.
        for v in ["ctsdg-l1", "ctsdg-l2"] {
            let t = terms(if v == "ctsdg-l1" { "ctsdg-l1" } else { "ctsdg-l2" }, CtsdgHparams::for_variant(v), epoch);
            assert!(close(t.lv, full.lv) && close(t.ly, full.ly), "{v}");
            if epoch == 0 {
                assert!(!close(t.con, full.con), "{v}: l_con uses the metric");
            } else {
                assert!(!close(t.lr, full.lr), "{v}: L_r uses the metric");
            }
        }
    }
}

#[test]
fn without_l_con_the_match_function_stays_random() {
    let d = data(64);
    let mut full = Ctsdg::new("ctsdg", &InputSpec::default(), 2, CtsdgHparams { phase1_epochs: 3, ..Default::default() }, 2).unwrap();
    let mut nocon = Ctsdg::new("ctsdg-no-con", &InputSpec::default(), 2, CtsdgHparams { phase1_epochs: 3, ..CtsdgHparams::for_variant("ctsdg-no-con") }, 2).unwrap();
    full.begin_epoch(0, &d.train).unwrap();
    nocon.begin_epoch(0, &d.train).unwrap();
    let init = full.matches().unwrap().clone();
    assert_eq!(&init, nocon.matches().unwrap(), "same seed, same random initial match");
    full.begin_epoch(1, &d.train).unwrap();
    nocon.begin_epoch(1, &d.train).unwrap();
    assert_eq!(nocon.matches().unwrap(), &init);
    assert_ne!(full.matches().unwrap(), &init, "the nearest-neighbour refresh changed the match");
    // Refreshed partners are nearest neighbours of phi(q(x)).
    let all: Vec<usize> = (0..d.train.len()).collect();
    let emb = full.embed(&d.train, &all).unwrap();
    let dim = CtsdgHparams::default().space.dim(2);
    assert_eq!(emb.len(), d.train.len() * dim, "embedded in the hyperparameter space");
    let want = ctsdg_sim::nn::matching::Matches::nearest(&emb, dim, &d.train.y, &d.train.domain, Metric::Cosine);
    assert_eq!(full.matches().unwrap(), &want);
}

fn assert_finite_grads(params: &ctsdg_sim::nn::params::Params, grads: &candle_core::backprop::GradStore, what: &str) {
    let mut n = 0;
    for (name, v) in params.vars() {
        if let Some(g) = grads.get(v.as_tensor()) {
            let g: Vec<f32> = g.flatten_all().unwrap().to_vec1().unwrap();
            assert!(g.iter().all(|x| x.is_finite()), "{what}: gradient of {name} not finite");
            n += 1;
        }
    }
    assert!(n > 0, "{what}: no gradients");
}

#[test]
fn gradients_are_finite_and_reach_every_parameter() {
    let d = data(64);
    let idx: Vec<usize> = (0..16).collect();
    // Which parameters phase 1 trains depends on the space of l_con: all of them on
    // phi's output (paper), phi's first layer on its hidden layer, none of phi on q(x).
    for (name, space, phase1_untouched) in [("ctsdg-paper", Space::Output, &[][..]), ("ctsdg", Space::Hidden, &["phi.1.w", "phi.1.b"][..]), ("ctsdg", Space::Rep, &["phi.0.w", "phi.0.b", "phi.1.w", "phi.1.b"][..])] {
        for epoch in [0usize, 30] {
            let hp = CtsdgHparams { space, ..CtsdgHparams::for_variant(name) };
            let mut c = Ctsdg::new("ctsdg", &InputSpec::default(), 2, hp, 0).unwrap();
            c.begin_epoch(0, &d.train).unwrap();
            c.set_epoch(epoch);
            let (total, _) = c.losses(&Batch { data: &d.train, idx: &idx }).unwrap();
            let g = total.backward().unwrap();
            assert_finite_grads(c.params(), &g, "ctsdg");
            let missing: Vec<&str> = c.params().vars().filter(|(_, v)| g.get(v.as_tensor()).is_none()).map(|(n, _)| n.as_str()).collect();
            let want: &[&str] = if epoch == 0 { phase1_untouched } else { &[] };
            assert_eq!(missing, want, "{space:?}, epoch {epoch}: parameters without a gradient");
        }
    }
    let e = Erm::new(&InputSpec::default(), ErmHparams::default(), 0).unwrap();
    let g = e.loss(&Batch { data: &d.train, idx: &idx }).unwrap().backward().unwrap();
    assert_finite_grads(e.params(), &g, "erm");
}

#[test]
fn hyperparameters_are_validated_with_the_field_named() {
    let e = algorithms::find("ctsdg").unwrap();
    let mut o = serde_json::Map::new();
    o.insert("tau".into(), (-1.0).into());
    let err = (e.build)(&InputSpec::default(), 2, &e.resolve_hparams(&o), 0).err().unwrap().to_string();
    assert!(err.contains("tau") && err.contains("(0, inf)"), "{err}");
    let mut o = serde_json::Map::new();
    o.insert("gama".into(), 1.0.into());
    let err = (e.build)(&InputSpec::default(), 2, &e.resolve_hparams(&o), 0).err().unwrap().to_string();
    assert!(err.contains("gama"), "{err}");
    let err = (e.build)(&InputSpec::default(), 1, &(e.default_hparams)(), 0).err().unwrap().to_string();
    assert!(err.contains("2 source domains"), "{err}");
    let err = algorithms::find("ctsdgg").err().unwrap().to_string();
    assert!(err.contains("ctsdg-no-lv") && err.contains("erm"), "{err}");
    assert_eq!(algorithms::parse_hparam("metric=l1").unwrap(), ("metric".into(), serde_json::json!("l1")));
    assert_eq!(algorithms::parse_hparam("gamma=0.5").unwrap(), ("gamma".into(), serde_json::json!(0.5)));
    assert!(algorithms::parse_hparam("gamma").is_err());
    let mut o = serde_json::Map::new();
    o.insert("metric".into(), "l2".into());
    let a = (e.build)(&InputSpec::default(), 2, &e.resolve_hparams(&o), 0).unwrap();
    assert_eq!(a.hparams()["metric"], "l2");
    let erm = algorithms::find("erm").unwrap();
    let mut o = serde_json::Map::new();
    o.insert("hidden".into(), 0.into());
    let err = (erm.build)(&InputSpec::default(), 2, &erm.resolve_hparams(&o), 0).err().unwrap().to_string();
    assert!(err.contains("hidden"), "{err}");
}

#[test]
fn ctsdg_and_erm_overfit_64_windows() {
    let s = synthetic_domains(&["A", "B"], 32, 11);
    init_threads();
    let mut d = TrainData::from_samples(&s, &["A".into(), "B".into()], 0.2, &mut algorithms::rng_for(0, "split")).unwrap();
    // Train on all 64 windows and select on them too.
    let mut all = d.train.clone();
    all.x.extend(d.val.x.iter().cloned());
    all.y.extend(d.val.y.iter().copied());
    all.domain.extend(d.val.domain.iter().copied());
    assert_eq!(all.len(), 64);
    d.train = all.clone();
    d.val = all.clone();
    let opts = TrainOptions { max_epochs: 300, patience: 300, batch_size: 16, val_fraction: 0.2 };
    for (name, hp) in [("ctsdg", serde_json::json!({"phase1_epochs": 5, "lr": 0.01})), ("erm", serde_json::json!({"lr": 0.01}))] {
        let e = algorithms::find(name).unwrap();
        let mut a = (e.build)(&InputSpec::default(), 2, &hp, 0).unwrap();
        let r = fit(a.as_mut(), &d, &opts, &mut algorithms::rng_for(0, "shuffle"), &mut NoProgress).unwrap();
        let (loss, acc) = validate(a.as_ref(), &all).unwrap();
        assert_eq!(acc, 1.0, "{name}: training accuracy {acc}, loss {loss}, {} epochs", r.epochs_run);
    }
}

#[test]
fn algorithm_gradient_reversal_is_identity_forward_and_negates_the_gradient() {
    let x = candle_core::Var::from_tensor(&candle_core::Tensor::from_slice(&[0.3f32, -1.7, 2.5], 3, &ctsdg_sim::model::DEVICE).unwrap()).unwrap();
    let y = grad_reverse(x.as_tensor(), 0.7).unwrap();
    assert_eq!(y.to_vec1::<f32>().unwrap(), x.as_tensor().to_vec1::<f32>().unwrap(), "forward is exactly the identity");
    // loss = sum(c * y): d loss / dx = -0.7 c.
    let c = candle_core::Tensor::from_slice(&[1f32, 2.0, -3.0], 3, &ctsdg_sim::model::DEVICE).unwrap();
    let g = (y * &c).unwrap().sum_all().unwrap().backward().unwrap();
    let g: Vec<f32> = g.get(x.as_tensor()).unwrap().to_vec1().unwrap();
    for (gi, ci) in g.iter().zip([1f32, 2.0, -3.0]) {
        assert!((gi + 0.7 * ci).abs() < 1e-6, "{g:?}");
    }
    assert_eq!(ganin_lambda(1.0, 5, 0), 1.0);
    assert_eq!(ganin_lambda(1.0, 0, 100), 0.0);
    assert!((ganin_lambda(2.0, 50, 100) - 2.0 * (2.0 / (1.0 + (-5f64).exp()) - 1.0)).abs() < 1e-12);
    assert!((ganin_lambda(1.0, 1000, 100) - ganin_lambda(1.0, 100, 100)).abs() < 1e-15, "capped at p = 1");
}

#[test]
fn algorithm_irm_dummy_scale_gradient_matches_autograd() {
    use candle_core::{Tensor, Var};
    let dev = &ctsdg_sim::model::DEVICE;
    let f = Tensor::from_slice(&[0.5f32, -1.0, 2.0, 0.3, -0.7, -0.2, 1.5, 1.4], (4, 2), dev).unwrap();
    let y = Tensor::from_slice(&[1u32, 0, 0, 1], 4, dev).unwrap();
    let w = Var::from_tensor(&Tensor::ones((), candle_core::DType::F32, dev).unwrap()).unwrap();
    let loss = ctsdg_sim::nn::losses::cross_entropy(&f.broadcast_mul(w.as_tensor()).unwrap(), &y).unwrap();
    let auto = loss.backward().unwrap().get(w.as_tensor()).unwrap().to_scalar::<f32>().unwrap();
    let closed = dummy_scale_grad(&f, &y).unwrap().to_scalar::<f32>().unwrap();
    assert!(auto.abs() > 1e-3 && (auto - closed).abs() < 1e-5, "autograd {auto} vs closed form {closed}");
}

#[test]
fn algorithm_ccsa_pairs_only_cross_domain_windows() {
    use ctsdg_sim::algorithms::ccsa::csa_loss;
    let dev = &ctsdg_sim::model::DEVICE;
    // Rows 0, 1 in domain 0; rows 2, 3 in domain 1.
    let rep = candle_core::Tensor::from_slice(&[0f32, 0.0, 0.3, 0.4, 0.0, 0.5, 2.0, 0.0], (4, 2), dev).unwrap();
    let (classes, domains) = ([0u32, 1, 0, 1], [0u32, 0, 1, 1]);
    let got = csa_loss(&rep, &classes, &domains, 1.0).unwrap().to_scalar::<f32>().unwrap() as f64;
    let p = |i: usize, j: usize| {
        let v = rep.to_vec2::<f32>().unwrap();
        (((v[i][0] - v[j][0]).powi(2) + (v[i][1] - v[j][1]).powi(2)) as f64).sqrt()
    };
    // Cross-domain pairs: (0,2) same class, (0,3) other, (1,2) other, (1,3) same.
    let want = (p(0, 2).powi(2) + (1.0 - p(0, 3)).max(0.0).powi(2) + (1.0 - p(1, 2)).max(0.0).powi(2) + p(1, 3).powi(2)) / 4.0;
    assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    let one_domain = csa_loss(&rep, &classes, &[0, 0, 0, 0], 1.0).unwrap().to_scalar::<f32>().unwrap();
    assert_eq!(one_domain, 0.0);
}

#[test]
fn algorithm_registry_every_learned_entry_trains_saves_and_loads_at_each_input_representation() {
    use ctsdg_sim::nn::features::Features;
    init_threads();
    let s = synthetic_domains(&["A", "B"], 40, 3);
    let raw: Vec<_> = synthetic_domains(&["A", "B"], 8, 4).iter().map(|s| s.features()).collect();
    let dir = tempfile::tempdir().unwrap();
    for f in [Features::Tta, Features::RawTta] {
        let d = TrainData::from_samples_with(&s, &["A".into(), "B".into()], 0.2, f, &mut algorithms::rng_for(0, "split")).unwrap();
        assert_eq!((d.normalizer.features, d.train.x[0].len()), (f, 10 * f.width()));
        for e in ALGORITHMS.iter().filter(|e| !e.reference) {
            let mut hp = (e.default_hparams)();
            hp["features"] = serde_json::json!(f.as_str());
            let mut a = (e.build)(&InputSpec::default(), 2, &hp, 1).unwrap();
            assert_eq!((a.features(), a.hparams()["features"].as_str()), (f, Some(f.as_str())), "{}", e.name);
            let n_raw = (e.build)(&InputSpec::default(), 2, &(e.default_hparams)(), 1).unwrap().n_params();
            assert!(a.n_params() > n_raw, "{} at {f}: the first layer reads more inputs", e.name);
            a.attach_normalizer(&d.normalizer);
            for epoch in [0, 30] {
                a.begin_epoch(epoch, &d.train).unwrap();
                let losses = a.update(&Batch { data: &d.train, idx: &(0..16).collect::<Vec<_>>() }).unwrap();
                assert!(losses.iter().all(|(_, v)| v.is_finite()), "{} at {f}: {losses:?}", e.name);
            }
            let m = trained(a, &d, 1);
            let want = m.predict_proba(&raw).unwrap();
            assert!(want.iter().all(|p| p[0].is_finite() && (p[0] + p[1] - 1.0).abs() < 1e-5), "{} at {f}", e.name);
            let path = dir.path().join(format!("{}-{}", e.name, f.as_str()));
            m.save(&path).unwrap();
            let loaded = TrainedModel::load(&path).unwrap();
            assert_eq!(loaded.algorithm.features(), f);
            assert_eq!(loaded.predict_proba(&raw).unwrap(), want, "{} at {f}: loaded model predicts differently", e.name);
        }
        // A normaliser of other inputs than the model's is refused.
        let path = dir.path().join(format!("erm-{}", f.as_str()));
        std::fs::write(path.join("normalizer.json"), serde_json::to_vec(&ctsdg_sim::nn::Normalizer::identity(Features::Raw)).unwrap()).unwrap();
        let e = TrainedModel::load(&path).err().expect("a raw normaliser for a tta model").to_string();
        assert!(e.contains("normalizer.json") && e.contains(f.as_str()), "{e}");
    }
}
