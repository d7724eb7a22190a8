//! A safetensors file with an intact header and all-NaN weights
//! loaded; `evaluate` reported 0.857 and `stream` 1.000 while every prediction in
//! `pairs.jsonl` was `null`. Now non-finite weights are refused at load (one error
//! naming the file and the tensor), and weights that are finite but overflow on the
//! input make a non-finite prediction, which is an error in `evaluate` and in the
//! streaming loop, never a score. Real trained models, real SUMO.
use crate::common;
use candle_core::{DType, Tensor};
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;


/// A trained ERM model whose weights `f(name, tensor)` rewrites; returns the name of
/// the first tensor (sorted), the one rewritten when `f` touches only that one.
fn model_with(tmp: &Path, data: &Path, f: impl Fn(&str, &Tensor) -> Tensor) -> (std::path::PathBuf, String) {
    let m = tmp.join("model");
    common::run_bin(&["train", "--data", data.to_str().unwrap(), "--source", "FT-1,FT-2", "--method", "erm", "--epochs", "3", "--out", m.to_str().unwrap(), "--quiet"]);
    let wp = m.join("weights.safetensors");
    let state = candle_core::safetensors::load(&wp, &candle_core::Device::Cpu).unwrap();
    let mut names: Vec<&String> = state.keys().collect();
    names.sort();
    let first = names[0].clone();
    let out: HashMap<String, Tensor> = state.iter().map(|(k, t)| (k.clone(), f(k, t))).collect();
    candle_core::safetensors::save(&out, &wp).unwrap();
    (m, first)
}

fn run(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(common::bin()).args(args).output().unwrap();
    (o.status.code(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}

#[test]
fn nan_weights_are_refused_at_load_naming_the_file_and_the_tensor() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    common::synthetic_dataset(&data);
    let (m, name) = model_with(tmp.path(), &data, |_, t| t.clone());
    // Every tensor NaN, as in the issue.
    let wp = m.join("weights.safetensors");
    let state = candle_core::safetensors::load(&wp, &candle_core::Device::Cpu).unwrap();
    let nan: HashMap<String, Tensor> = state.iter().map(|(k, t)| (k.clone(), (t.ones_like().unwrap() * f64::NAN).unwrap().to_dtype(DType::F32).unwrap())).collect();
    candle_core::safetensors::save(&nan, &wp).unwrap();
    let (code, out) = run(&["evaluate", "--model", m.to_str().unwrap(), "--data", data.to_str().unwrap(), "--target", "FT-2"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(!out.contains("accuracy"), "a NaN model was scored: {out}");
    let line = out.lines().next().unwrap();
    assert!(line.contains(wp.to_str().unwrap()) && line.contains(&format!("tensor {name}:")) && line.contains("not finite"), "{line}");
    // The same in the loop: refused before a net is built or anything written.
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("stream"));
    let (code, out) = run(&["stream", common::scenario("paper.toml").to_str().unwrap(), "--domain", "FT-2", "--duration", "60", "--model", m.to_str().unwrap(), "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains(&format!("tensor {name}:")), "{out}");
    assert!(!st.exists() && !nets.exists());
    // One infinite value in one tensor is enough.
    let one_inf: HashMap<String, Tensor> = state
        .iter()
        .map(|(k, t)| {
            let mut v = t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            if *k == name {
                v[0] = f32::INFINITY;
            } else {
                v.iter_mut().for_each(|x| *x = 0.1);
            }
            (k.clone(), Tensor::from_vec(v, t.shape(), t.device()).unwrap())
        })
        .collect();
    candle_core::safetensors::save(&one_inf, &wp).unwrap();
    let (code, out) = run(&["evaluate", "--model", m.to_str().unwrap(), "--data", data.to_str().unwrap(), "--target", "FT-2"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains(&format!("tensor {name}: 1 of ")) && out.contains("inf"), "{out}");
}

#[test]
fn finite_weights_that_overflow_give_an_error_in_evaluate_and_in_the_loop_never_a_score() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    common::synthetic_dataset(&data);
    // Finite, so the load check passes; the products overflow to inf and the class
    // probabilities become NaN.
    let (m, _) = model_with(tmp.path(), &data, |_, t| (t.ones_like().unwrap() * 3.0e38).unwrap().to_dtype(DType::F32).unwrap());
    let (code, out) = run(&["evaluate", "--model", m.to_str().unwrap(), "--data", data.to_str().unwrap(), "--target", "FT-2"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("not a finite probability") && !out.contains("accuracy"), "{out}");
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("stream"));
    let (code, out) = run(&["stream", common::scenario("paper.toml").to_str().unwrap(), "--domain", "FT-2", "--duration", "300", "--model", m.to_str().unwrap(), "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("predictor erm:model:") && out.contains("not a finite probability"), "{out}");
    assert!(!st.join("pairs.jsonl").exists() && !st.join("summary.json").exists(), "nothing scored");
}
