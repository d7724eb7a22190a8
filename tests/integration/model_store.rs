//! Model directories and reproducibility: two runs with the same seed give
//! bit-identical weights; a saved and loaded model predicts exactly what the trained
//! one did; broken model directories give errors naming the file; the normaliser is
//! fitted on the training split only; the `train` and `evaluate` commands work on a
//! dataset directory.
use ctsdg_sim::algorithms;
use ctsdg_sim::sample::Sample;
use ctsdg_sim::nn::data::TrainData;
use ctsdg_sim::nn::normalizer::Normalizer;
use ctsdg_sim::model::store::{CONFIG_FILE, NORMALIZER_FILE, WEIGHTS_FILE};
use ctsdg_sim::nn::synthetic::synthetic_domains;
use ctsdg_sim::model::train::{NoProgress, TrainSpec};
use ctsdg_sim::model::{self, TrainOptions, TrainedModel};
use std::path::Path;

fn samples() -> Vec<Sample> {
    synthetic_domains(&["FT-1", "FT-2"], 80, 4)
}

fn spec(method: &str, seed: u64) -> TrainSpec {
    let mut hp = serde_json::Map::new();
    if method.starts_with("ctsdg") {
        hp.insert("phase1_epochs".into(), 2.into());
    }
    TrainSpec {
        method: method.into(),
        hparams: hp,
        seed,
        source_domains: vec!["FT-1".into(), "FT-2".into()],
        options: TrainOptions { max_epochs: 5, ..Default::default() },
    }
}

fn weights_bytes(m: &TrainedModel, dir: &Path) -> Vec<u8> {
    m.save(dir).unwrap();
    std::fs::read(dir.join(WEIGHTS_FILE)).unwrap()
}

#[test]
fn same_seed_gives_bit_identical_weights_and_another_seed_does_not() {
    let s = samples();
    for method in ["ctsdg", "erm"] {
        let t = tempfile::tempdir().unwrap();
        let a = model::train(&s, &spec(method, 3), &mut NoProgress).unwrap();
        let b = model::train(&s, &spec(method, 3), &mut NoProgress).unwrap();
        let c = model::train(&s, &spec(method, 4), &mut NoProgress).unwrap();
        let wa = weights_bytes(&a, &t.path().join("a"));
        assert_eq!(wa, weights_bytes(&b, &t.path().join("b")), "{method}: same seed");
        assert_ne!(wa, weights_bytes(&c, &t.path().join("c")), "{method}: different seed");
        assert_eq!(a.config.best_val_loss, b.config.best_val_loss);
    }
}

#[test]
fn loaded_model_predicts_exactly_what_the_trained_one_did() {
    let s = samples();
    let m = model::train(&s, &spec("ctsdg", 0), &mut NoProgress).unwrap();
    let t = tempfile::tempdir().unwrap();
    m.save(t.path()).unwrap();
    let l = TrainedModel::load(t.path()).unwrap();
    let w: Vec<_> = s.iter().map(|x| x.features()).collect();
    let (pm, pl) = (m.predict_proba(&w).unwrap(), l.predict_proba(&w).unwrap());
    assert_eq!(pm, pl);
    assert!(pm.iter().all(|p| (p[0] + p[1] - 1.0).abs() < 1e-5));
    assert_eq!(m.config, l.config);
    assert_eq!(m.normalizer, l.normalizer);
    // config.json records the run.
    let cfg: serde_json::Value = serde_json::from_slice(&std::fs::read(t.path().join(CONFIG_FILE)).unwrap()).unwrap();
    assert_eq!(cfg["method"], "ctsdg");
    assert_eq!(cfg["seed"], 0);
    assert_eq!(cfg["source_domains"], serde_json::json!(["FT-1", "FT-2"]));
    assert_eq!(cfg["hparams"]["tau"], 0.05);
    assert_eq!(cfg["hparams"]["phase1_epochs"], 2);
    assert_eq!(cfg["epochs_run"], 5);
    assert!(cfg["best_val_loss"].as_f64().unwrap() > 0.0);
}

#[test]
fn broken_model_directories_give_errors_naming_the_file() {
    let s = samples();
    let m = model::train(&s, &spec("erm", 0), &mut NoProgress).unwrap();
    let t = tempfile::tempdir().unwrap();
    let err = |dir: &Path| TrainedModel::load(dir).err().expect("load must fail").to_string();
    assert!(err(&t.path().join("nope")).contains("not a model directory"));
    for (file, garbage, expect) in [
        (WEIGHTS_FILE, &b"not safetensors"[..], "not a readable safetensors file"),
        (CONFIG_FILE, &b"{\"method\": 3"[..], "not a valid model config"),
        (NORMALIZER_FILE, &b"[]"[..], "not a valid normaliser"),
    ] {
        let d = t.path().join(format!("bad-{file}"));
        m.save(&d).unwrap();
        std::fs::write(d.join(file), garbage).unwrap();
        let e = err(&d);
        assert!(e.contains(file) && e.contains(expect), "{e}");
        std::fs::remove_file(d.join(file)).unwrap();
        let e = err(&d);
        assert!(e.contains("missing") && e.contains(file), "{e}");
    }
    // Weights of another method: names the tensor that does not fit.
    let c = model::train(&s, &spec("ctsdg", 0), &mut NoProgress).unwrap();
    let (de, dc) = (t.path().join("erm"), t.path().join("ctsdg"));
    m.save(&de).unwrap();
    c.save(&dc).unwrap();
    std::fs::copy(de.join(WEIGHTS_FILE), dc.join(WEIGHTS_FILE)).unwrap();
    let e = err(&dc);
    assert!(e.contains(WEIGHTS_FILE) && e.contains("does not fit method ctsdg") && e.contains("missing tensor"), "{e}");
}

#[test]
fn normaliser_is_fitted_on_the_training_split_only() {
    let s = samples();
    let d = TrainData::from_samples(&s, &["FT-1".into(), "FT-2".into()], 0.2, &mut algorithms::rng_for(0, "split")).unwrap();
    assert_eq!(d.val.len(), 32);
    let train_ids: Vec<_> = s.iter().filter(|x| d.train.x.contains(&d.normalizer.apply(&x.features()))).map(|x| x.features()).collect();
    assert_eq!(train_ids.len(), d.train.len());
    assert_eq!(d.normalizer, Normalizer::fit(&train_ids));
    let all: Vec<_> = s.iter().map(|x| x.features()).collect();
    assert_ne!(d.normalizer, Normalizer::fit(&all));
    // The normalised training features have mean ~0 and std ~1.
    let n = (d.train.len() * 10) as f64;
    let mean: f64 = d.train.x.iter().flat_map(|w| w.chunks_exact(4)).map(|r| r[0] as f64).sum::<f64>() / n;
    assert!(mean.abs() < 1e-4, "{mean}");
}

#[test]
fn training_refuses_target_domain_samples() {
    let s = synthetic_domains(&["FT-1", "FT-2", "FT-3"], 20, 4);
    let e = model::train(&s, &spec("erm", 0), &mut NoProgress).err().unwrap().to_string();
    assert!(e.contains("FT-3") && e.contains("not a source domain"), "{e}");
}

/// Writes a domain directory in the dataset format (`interactions.csv`,
/// `windows.csv`). `dataset::write_domain` is not used because it currently fails
/// (`#[serde(flatten)]` in its window rows is not supported by the csv writer); switch
/// to it once that is fixed.
fn write_domain_csv(dir: &Path, samples: &[Sample]) {
    std::fs::create_dir_all(dir).unwrap();
    let mut i = String::from("sample_id,domain,veh_a,veh_b,conflict_x_m,conflict_y_m,window_end_s,window_end_tta_s,t_cross_a_s,t_cross_b_s,label\n");
    let mut w = String::from("sample_id,step,t_s,s_a_m,d_a_m,s_b_m,d_b_m,v_a_mps,v_b_mps\n");
    for s in samples {
        let label = if s.label.class() == 1 { "pass" } else { "yield" };
        i += &format!(
            "{},{},{},{},{},{},{},{},{},{},{label}\n",
            s.sample_id, s.domain, s.veh_a, s.veh_b, s.conflict_x_m, s.conflict_y_m, s.window_end_s, s.window_end_tta_s, s.t_cross_a_s, s.t_cross_b_s
        );
        for (k, x) in s.window.iter().enumerate() {
            w += &format!("{},{k},{},{},{},{},{},{},{}\n", s.sample_id, x.t_s, x.s_a_m, x.d_a_m, x.s_b_m, x.d_b_m, x.v_a_mps, x.v_b_mps);
        }
    }
    std::fs::write(dir.join("interactions.csv"), i).unwrap();
    std::fs::write(dir.join("windows.csv"), w).unwrap();
    // The files read back as the samples written.
    assert_eq!(&ctsdg_sim::dataset::read_domain(dir).unwrap(), samples);
}

#[test]
fn train_and_evaluate_commands_on_a_dataset_directory() {
    let t = tempfile::tempdir().unwrap();
    let data = t.path().join("data");
    let all = synthetic_domains(&["FT-1", "FT-2", "FT-3"], 60, 9);
    for d in ["FT-1", "FT-2", "FT-3"] {
        let ds: Vec<_> = all.iter().filter(|s| s.domain == d).cloned().collect();
        write_domain_csv(&data.join(d), &ds);
    }
    let exe = env!("CARGO_BIN_EXE_ctsdg-sim");
    let out = t.path().join("model");
    let o = std::process::Command::new(exe)
        .args(["train", "--data", data.to_str().unwrap(), "--source", "FT-1,FT-2", "--method", "ctsdg", "--seed", "1"])
        .args(["--out", out.to_str().unwrap(), "--epochs", "4", "--hparam", "phase1_epochs=2", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("ctsdg: 4 epochs"));
    let json = t.path().join("eval.json");
    let o = std::process::Command::new(exe)
        .args(["evaluate", "--model", out.to_str().unwrap(), "--data", data.to_str().unwrap(), "--target", "FT-3", "--json", json.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["n"], 60);
    assert_eq!(v["target_domains"], serde_json::json!(["FT-3"]));
    let acc = v["accuracy"].as_f64().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("accuracy {acc:.4}")));
    // A bad hyperparameter is reported with its name.
    let o = std::process::Command::new(exe)
        .args(["train", "--data", data.to_str().unwrap(), "--source", "FT-1,FT-2", "--out", out.to_str().unwrap(), "--hparam", "tau=0", "--quiet"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("tau must be in (0, inf)"), "{}", String::from_utf8_lossy(&o.stderr));
}
