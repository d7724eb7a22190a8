//! Labels are what SUMO simulated: a dataset's own `sim.sumocfg`, replayed with plain
//! `sumo` (no client) and FCD output for the sampled vehicles, gives every sample's
//! crossing order, measured here from raw positions without the extraction code.
use crate::common;
use std::collections::HashMap;

#[derive(serde::Deserialize)]
struct Row {
    sample_id: String,
    veh_a: String,
    veh_b: String,
    conflict_x_m: f64,
    conflict_y_m: f64,
    window_end_s: f64,
    t_cross_a_s: f64,
    t_cross_b_s: f64,
    label: String,
}

#[test]
fn replayed_fcd_confirms_every_samples_crossing_order() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "paper.toml", common::TINY_PRESET);
    let ds = tmp.path().join("ds");
    let nets = tmp.path().join("nets");
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "FT-3,ZS", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    for domain in ["FT-3", "ZS"] {
        let dir = ds.join(domain);
        let rows: Vec<Row> = csv::Reader::from_path(dir.join("interactions.csv")).unwrap().deserialize().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 60, "{domain}: 30 per class");
        assert_eq!(rows.iter().filter(|r| r.label == "pass").count(), 30);
        let mut vehicles: Vec<&str> = rows.iter().flat_map(|r| [r.veh_a.as_str(), r.veh_b.as_str()]).collect();
        vehicles.sort();
        vehicles.dedup();
        // Replay the recorded config with plain sumo: FCD only for the sampled vehicles.
        let seed: u64 = serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(dir.join("domain.json")).unwrap()).unwrap()["sumo_seed"].as_u64().unwrap();
        let out = common::env()
            .command("sumo")
            .current_dir(&dir)
            .args(["-c", "sim.sumocfg", "--seed", &seed.to_string(), "--fcd-output", "fcd.xml", "--device.fcd.explicit", &vehicles.join(",")])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let fcd = std::fs::read_to_string(dir.join("fcd.xml")).unwrap();
        let doc = roxmltree::Document::parse(&fcd).unwrap();
        let mut tracks: HashMap<&str, Vec<(f64, f64, f64)>> = HashMap::new();
        for ts in doc.root_element().children().filter(|n| n.has_tag_name("timestep")) {
            let t: f64 = ts.attribute("time").unwrap().parse().unwrap();
            for v in ts.children().filter(|n| n.has_tag_name("vehicle")) {
                let x: f64 = v.attribute("x").unwrap().parse().unwrap();
                let y: f64 = v.attribute("y").unwrap().parse().unwrap();
                tracks.entry(v.attribute("id").unwrap()).or_default().push((t, x, y));
            }
        }
        for r in &rows {
            // Time of closest approach to the conflict point, from raw FCD positions.
            let closest = |id: &str| -> (f64, f64) {
                let tr = tracks.get(id).unwrap_or_else(|| panic!("{domain}: {id} not in the replay"));
                tr.iter()
                    .map(|&(t, x, y)| (t, ((x - r.conflict_x_m).powi(2) + (y - r.conflict_y_m).powi(2)).sqrt()))
                    .fold((f64::NAN, f64::MAX), |acc, p| if p.1 < acc.1 { p } else { acc })
            };
            let (ta, da) = closest(&r.veh_a);
            let (tb, db) = closest(&r.veh_b);
            assert!(da < 2.0 && db < 2.0, "{}: vehicles pass {da:.2} m / {db:.2} m from the conflict point", r.sample_id);
            let fcd_label = if ta < tb { "pass" } else { "yield" };
            assert_eq!(fcd_label, r.label, "{}: FCD says A at {ta}, B at {tb}", r.sample_id);
            assert!((ta - r.t_cross_a_s).abs() <= 0.3 && (tb - r.t_cross_b_s).abs() <= 0.3, "{}: crossing times {ta}/{tb} vs {}/{}", r.sample_id, r.t_cross_a_s, r.t_cross_b_s);
            assert!(r.window_end_s < ta.min(tb), "{}: window ends at {} after the first crossing (FCD: A {ta} at {da:.2} m, B {tb} at {db:.2} m; extraction: A {}, B {})", r.sample_id, r.window_end_s, r.t_cross_a_s, r.t_cross_b_s);
        }
    }
}
