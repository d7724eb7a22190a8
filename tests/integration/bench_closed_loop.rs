//! Closed-loop jobs in a benchmark grid: each trained model is streamed on its
//! split's target domain in SUMO, and the closed-loop tables appear beside the offline
//! one, computed from the jobs' own per-pair records: the trigger-moment score
//! (comparable with offline), the all-pairs score, and the controllers side by side
//! (the model, the oracle, SUMO's default behaviour).
use crate::bench_support;
use bench_support::*;

const WITH_CLOSED_LOOP: &str = r#"
[benchmark]
seeds = 1
methods = ["erm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
[benchmark.training.tiny]
max_epochs = 4
patience = 2
[benchmark.closed_loop]
methods = ["erm"]
duration_s = 300
react = true
"#;

#[test]
fn bench_closed_loop_jobs_stream_each_model_on_its_target() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), WITH_CLOSED_LOOP);
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("6 jobs: 6 run now"), "{stdout}");
    let lines = result_lines(&out);
    let closed: Vec<&serde_json::Value> = lines.iter().filter(|l| l["kind"] == "closed_loop").collect();
    assert_eq!(closed.len(), 3);
    for l in closed {
        assert_eq!(l["status"], "ok", "{l}");
        let c = &l["closed_loop"];
        let target = l["split"].as_str().unwrap().rsplit(" / ").next().unwrap();
        // The job's accuracy is the one its own per-pair records give.
        let dir = out.join("jobs").join(l["key"].as_str().unwrap()).join("stream").join(target);
        let text = std::fs::read_to_string(dir.join("pairs.jsonl")).unwrap();
        let (mut n, mut ok, mut tn, mut tok) = (0usize, 0usize, 0usize, 0usize);
        for line in text.lines() {
            let r: serde_json::Value = serde_json::from_str(line).unwrap();
            let y = r["label"] == "pass";
            let trig = r["offline_trigger_s"].as_f64();
            for p in r["predictions"]["erm"].as_array().unwrap() {
                n += 1;
                let correct = (p[1].as_f64().unwrap() >= 0.5) == y;
                ok += correct as usize;
                if trig.is_some_and(|t| (p[0].as_f64().unwrap() - t).abs() < 1e-6) {
                    tn += 1;
                    tok += correct as usize;
                }
            }
        }
        assert!(n > 0 && c["pairs"].as_u64().unwrap() > 0);
        assert_eq!(c["predictions"].as_u64().unwrap() as usize, n);
        assert!((c["accuracy"].as_f64().unwrap() - ok as f64 / n as f64).abs() < 1e-12);
        // The comparable score: one prediction per offline-filtered pair, at its trigger.
        assert!(tn > 0 && c["trigger_pairs"].as_u64().unwrap() as usize == tn, "{c}");
        assert!((c["trigger_accuracy"].as_f64().unwrap() - tok as f64 / tn as f64).abs() < 1e-12);
        assert!(c["react"]["default_collision_vehicles"].is_u64(), "{c}");
        let ctl = c["react"]["controllers"].as_object().unwrap();
        assert_eq!(ctl.keys().map(String::as_str).collect::<Vec<_>>(), ["erm", "oracle", "sumo"], "{c}");
        assert_eq!(ctl["oracle"]["collision_vehicles"], 0, "the oracle collides: {c}");
    }
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let (header, rows) = markdown_table(&readme, "Closed loop, comparable with offline");
    assert_eq!(header, ["Source / Target", "erm"]);
    assert_eq!(rows.len(), 4, "three splits and the average");
    assert!(readme.contains("Closed loop, all live pairs (not comparable with offline)"));
    let (header, rows) = markdown_table(&readme, "Closed loop, controllers side by side (reactive vehicle on path A; safety from the observed tracks): encounters of a path-A vehicle with min TTC < 1.5 s");
    assert_eq!(header, ["Source / Target", "erm", "oracle", "SUMO default"]);
    assert_eq!(rows.len(), 4);
    for id in ["closed-loop", "closed-loop-all-pairs", "closed-loop-react", "closed-loop-react-ttc", "closed-loop-react-min-ttc", "closed-loop-react-min-pet", "closed-loop-react-time-loss"] {
        for ext in ["md", "csv", "tex"] {
            assert!(out.join("tables").join(format!("{id}.{ext}")).is_file(), "{id}.{ext}");
        }
    }
}
