//! Two `stream --model` directories with the same name (`a/model`,
//! `b/model`) were both labelled `erm:model`; their predictions interleaved under one
//! key of `pairs.jsonl` and both rows of the tables showed the merged numbers, exit 0.
//! Now each gets its own label and key; one directory given twice is an error. Two
//! real trained models, a real SUMO run.
use crate::common;
use ctsdg_sim::stream::metrics::PairRecord;
use ctsdg_sim::stream::StreamSummary;
use std::path::Path;


fn train(data: &Path, seed: &str, out: &Path) {
    common::run_bin(&["train", "--data", data.to_str().unwrap(), "--source", "FT-1,FT-2", "--method", "erm", "--epochs", "3", "--seed", seed, "--out", out.to_str().unwrap(), "--quiet"]);
}

#[test]
fn two_model_directories_of_one_name_get_two_labels_and_two_keys() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, nets, st) = (tmp.path().join("data"), tmp.path().join("nets"), tmp.path().join("stream"));
    common::synthetic_dataset(&data);
    let (a, b) = (tmp.path().join("a/model"), tmp.path().join("b/model"));
    train(&data, "1", &a);
    train(&data, "2", &b);
    let scen = common::scenario("paper.toml");
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "FT-2", "--duration", "300", "--model", a.to_str().unwrap(), "--model", b.to_str().unwrap(), "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let s: StreamSummary = serde_json::from_str(&std::fs::read_to_string(st.join("summary.json")).unwrap()).unwrap();
    let names: Vec<&str> = s.models.iter().map(|m| m.model.as_str()).collect();
    assert_eq!(names, ["erm:a/model", "erm:b/model"]);
    let recs: Vec<PairRecord> = std::fs::read_to_string(st.join("pairs.jsonl")).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(!recs.is_empty(), "no pair resolved in 300 s");
    let mut differ = false;
    for r in &recs {
        let keys: Vec<&str> = r.predictions.keys().map(String::as_str).collect();
        assert_eq!(keys, ["erm:a/model", "erm:b/model"], "{}", r.pair_id);
        let (pa, pb) = (&r.predictions["erm:a/model"], &r.predictions["erm:b/model"]);
        // One prediction per step and predictor: merged keys held every step twice.
        for p in [pa, pb] {
            assert!(p.windows(2).all(|w| w[0].0 < w[1].0), "{}: times not strictly increasing: {p:?}", r.pair_id);
        }
        assert_eq!(pa.iter().map(|x| x.0).collect::<Vec<_>>(), pb.iter().map(|x| x.0).collect::<Vec<_>>(), "{}", r.pair_id);
        differ |= pa.iter().zip(pb).any(|(x, y)| x.1 != y.1);
    }
    assert!(differ, "two seeds, two models: their predictions must not be identical");
    let md = std::fs::read_to_string(st.join("summary.md")).unwrap();
    assert!(md.contains("| erm:a/model |") && md.contains("| erm:b/model |"), "{md}");
}

#[test]
fn one_model_directory_given_twice_is_an_error_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    common::synthetic_dataset(&data);
    let m = tmp.path().join("model");
    train(&data, "1", &m);
    let spelled_otherwise = tmp.path().join("x/../model");
    std::fs::create_dir_all(tmp.path().join("x")).unwrap();
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("stream"));
    let o = std::process::Command::new(common::bin())
        .args(["stream", common::scenario("paper.toml").to_str().unwrap(), "--domain", "FT-2", "--duration", "60", "--model", m.to_str().unwrap(), "--model", spelled_otherwise.to_str().unwrap(), "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.starts_with("error: --model ") && err.contains("are the same directory"), "{err}");
    assert!(!st.exists() && !nets.exists(), "nothing may be written");
}
