//! Reference predictors: on a small real (SUMO) dataset, `cv-tta` trained
//! (fitted without epochs) and evaluated through the CLI scores exactly the accuracy
//! recomputed here from `windows.csv` and `interactions.csv` alone; `gap-tta` goes
//! through the same commands; and a reference model directory streams in SUMO.
use crate::common;
use std::collections::HashMap;
use std::path::Path;

#[derive(serde::Deserialize)]
struct WindowRow {
    sample_id: String,
    step: usize,
    s_a_m: f64,
    s_b_m: f64,
}

#[derive(serde::Deserialize)]
struct InteractionRow {
    sample_id: String,
    label: String,
}

/// Constant-velocity time to arrival from the last two positions, written out here
/// from the rule's definition (not the library's code).
fn tta(prev: f64, last: f64) -> f64 {
    let v = (last - prev) / 0.1;
    if last >= 0.0 {
        0.0
    } else if v > 0.0 {
        -last / v
    } else {
        f64::INFINITY
    }
}

/// (correct, total) of "A passes iff TTA_A < TTA_B" on a domain's CSV files.
fn recompute(dir: &Path) -> (usize, usize) {
    let mut last_two: HashMap<String, [[f64; 2]; 2]> = HashMap::new();
    for r in csv::Reader::from_path(dir.join("windows.csv")).unwrap().deserialize::<WindowRow>() {
        let r = r.unwrap();
        if r.step >= 8 {
            last_two.entry(r.sample_id).or_default()[r.step - 8] = [r.s_a_m, r.s_b_m];
        }
    }
    let mut correct = 0;
    let mut n = 0;
    for r in csv::Reader::from_path(dir.join("interactions.csv")).unwrap().deserialize::<InteractionRow>() {
        let r = r.unwrap();
        let [p, l] = last_two[&r.sample_id];
        let pass = tta(p[0], l[0]) < tta(p[1], l[1]);
        correct += usize::from(pass == (r.label == "pass"));
        n += 1;
    }
    (correct, n)
}

#[test]
fn cv_tta_accuracy_equals_a_recomputation_from_the_csv_files() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "paper.toml", common::TINY_PRESET);
    let (ds, nets) = (tmp.path().join("ds"), tmp.path().join("nets"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-1,FT-3", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    for method in ["cv-tta", "gap-tta"] {
        let model = tmp.path().join(method);
        let text = common::run_bin(&["train", "--data", ds.to_str().unwrap(), "--source", "FT-1", "--method", method, "--out", model.to_str().unwrap(), "--quiet"]);
        assert!(text.contains(&format!("{method}: 0 epochs")), "no epoch loop for a reference: {text}");
        let cfg: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(model.join("config.json")).unwrap()).unwrap();
        assert_eq!(cfg["converged"], serde_json::Value::Null, "{method}");
        let json = tmp.path().join(format!("{method}.json"));
        common::run_bin(&["evaluate", "--model", model.to_str().unwrap(), "--data", ds.to_str().unwrap(), "--target", "FT-1,FT-3", "--json", json.to_str().unwrap()]);
        let out: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert!(out["nll"].as_f64().unwrap().is_finite() && out["nll"].as_f64().unwrap() <= (1e3f64).ln() + 1e-6, "{method}: {out}");
        if method != "cv-tta" {
            continue;
        }
        for d in ["FT-1", "FT-3"] {
            let (correct, n) = recompute(&ds.join(d));
            let got = &out["per_domain"][d];
            assert_eq!(got["n"].as_u64().unwrap() as usize, n, "{d}");
            let got_correct = (got["accuracy"].as_f64().unwrap() * n as f64).round() as usize;
            eprintln!("cv-tta on {d}: {got_correct}/{n} (recomputed {correct}/{n})");
            assert_eq!(got_correct, correct, "{d}: cv-tta's accuracy differs from the recomputation");
            assert!(correct > n / 2, "{d}: the rule is better than chance on SUMO traffic ({correct}/{n})");
        }
    }
    // A reference model streams like any model.
    let st = tmp.path().join("stream");
    let model = tmp.path().join("cv-tta");
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "FT-1", "--preset", "tiny", "--model", model.to_str().unwrap(), "--duration", "300", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let pairs = std::fs::read_to_string(st.join("pairs.jsonl")).unwrap();
    assert!(pairs.lines().count() > 0 && pairs.contains("cv-tta"), "no streamed pair scored by cv-tta");
}
