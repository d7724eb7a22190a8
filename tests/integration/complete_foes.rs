//! The third-vehicle filter sees every vehicle that could cross the conflict area: every
//! lane of both reference paths and every foe route (a route crossing the conflict area
//! on neither path), not only the lowest-index lane of each path. Otherwise a pair is
//! kept although a third vehicle (turning traffic, another approach, a vehicle on
//! another lane) drove through the conflict area between its two crossings.
//!
//! Checked here against SUMO alone: each dataset's own `sim.sumocfg` is replayed with
//! plain `sumo` and FCD output for every vehicle; from the raw positions, no vehicle
//! other than A and B may come within the conflict area (the centre within 2 m of the
//! conflict point, inside `CONFLICT_RADIUS_M` = 2.5 m) strictly between the crossings
//! of A and B (with 0.2 s of slack for the 0.1 s steps). On a crossing with turning
//! traffic, foes must exist (turning vehicles are seen and rejected pairs counted),
//! and on a two-lane merge, vehicles of path B are followed on both lanes.
use crate::common;
use std::collections::HashMap;

#[derive(serde::Deserialize)]
struct Row {
    sample_id: String,
    veh_a: String,
    veh_b: String,
    conflict_x_m: f64,
    conflict_y_m: f64,
    t_cross_a_s: f64,
    t_cross_b_s: f64,
}

const TWO_LANE_MERGE: &str = r#"
[suite]
name = "foes"
seed = 5

[[domain]]
name = "merge-2"
speed_limit = "50 km/h"
rule = "zipper"
duration_s = 900
paths = { intersect_angle_deg = 12, length_m = 200 }
topology = { kind = "merge", lanes_before = 2, lanes_after = 2, downstream_length_m = 200 }
demand = { veh_per_hour = 900 }
drivers = { types = 4, sigma = { uniform = [0.3, 0.6] }, tau = { uniform = [0.8, 1.4] }, lcAssertive = { uniform = [1.0, 2.0] } }

[extraction.tiny]
samples_per_class = 30
time_limit_s = 10000
"#;

/// Every vehicle's (time, distance to the conflict point) from an FCD replay.
fn replay(dir: &std::path::Path) -> HashMap<String, Vec<(f64, f64, f64)>> {
    let seed: u64 = serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(dir.join("domain.json")).unwrap()).unwrap()["sumo_seed"].as_u64().unwrap();
    let out = common::env().command("sumo").current_dir(dir).args(["-c", "sim.sumocfg", "--seed", &seed.to_string(), "--fcd-output", "fcd.xml"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let fcd = std::fs::read_to_string(dir.join("fcd.xml")).unwrap();
    let doc = roxmltree::Document::parse(&fcd).unwrap();
    let mut tracks: HashMap<String, Vec<(f64, f64, f64)>> = HashMap::new();
    for ts in doc.root_element().children().filter(|n| n.has_tag_name("timestep")) {
        let t: f64 = ts.attribute("time").unwrap().parse().unwrap();
        for v in ts.children().filter(|n| n.has_tag_name("vehicle")) {
            let x: f64 = v.attribute("x").unwrap().parse().unwrap();
            let y: f64 = v.attribute("y").unwrap().parse().unwrap();
            tracks.entry(v.attribute("id").unwrap().to_string()).or_default().push((t, x, y));
        }
    }
    tracks
}

/// Asserts that no third vehicle entered the conflict area between A's and B's
/// crossings; returns the number of samples checked.
fn check_no_third_vehicle(dir: &std::path::Path) -> usize {
    let rows: Vec<Row> = csv::Reader::from_path(dir.join("interactions.csv")).unwrap().deserialize().map(|r| r.unwrap()).collect();
    let tracks = replay(dir);
    for r in &rows {
        let (lo, hi) = (r.t_cross_a_s.min(r.t_cross_b_s), r.t_cross_a_s.max(r.t_cross_b_s));
        for (id, tr) in &tracks {
            if *id == r.veh_a || *id == r.veh_b {
                continue;
            }
            let inside = tr.iter().find(|(t, x, y)| *t > lo + 0.2 && *t < hi - 0.2 && ((x - r.conflict_x_m).powi(2) + (y - r.conflict_y_m).powi(2)).sqrt() < 2.0);
            assert!(inside.is_none(), "{}: {id} is in the conflict area at {:?} s, between A ({}) and B ({})", r.sample_id, inside.map(|p| p.0), r.t_cross_a_s, r.t_cross_b_s);
        }
    }
    rows.len()
}

/// The SUMO adapter's zone of a dataset directory (its net, routes and geometry).
fn zone(dir: &std::path::Path) -> ctsdg_sim::sim::sumo::SumoZone {
    let rec = ctsdg_sim::dataset::load_record(dir).unwrap();
    let net = ctsdg_sim::netxml::Net::load(&dir.join("net.net.xml")).unwrap();
    let routes = ctsdg_sim::dataset::generate::read_routes(&dir.join("routes.rou.xml")).unwrap();
    ctsdg_sim::sim::sumo::SumoZone::new(&net, &rec.geometry, &routes, 200.0)
}

fn counts(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(dir.join("domain.json")).unwrap()).unwrap()["counts"].clone()
}

#[test]
fn crossing_with_turning_traffic_sees_every_foe() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = common::scenario_with(tmp.path(), "sweep-rule.toml", common::TINY_PRESET);
    let (ds, nets) = (tmp.path().join("ds"), tmp.path().join("nets"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "rule-yield", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let dir = ds.join("rule-yield");
    assert_eq!(check_no_third_vehicle(&dir), 60);
    // Turning vehicles are foes: the zone has foe routes, and some pairs were rejected
    // for one crossing between.
    assert!(zone(&dir).foe_routes() > 0);
    let c = counts(&dir);
    assert!(c["rejected_crossed_between"].as_u64().unwrap() > 0, "{c}");
}

#[test]
fn two_lane_merge_follows_both_lanes() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = tmp.path().join("foes.toml");
    std::fs::write(&scen, TWO_LANE_MERGE).unwrap();
    let (ds, nets) = (tmp.path().join("ds"), tmp.path().join("nets"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let dir = ds.join("merge-2");
    assert!(check_no_third_vehicle(&dir) > 0);
    // Path B's vehicles are followed on its second lane too: the zone reads lane 1 of
    // every edge of B upstream of the merge.
    let rec = ctsdg_sim::dataset::load_record(&dir).unwrap();
    let z = zone(&dir);
    let lanes = z.lane_ids();
    let b_edges: Vec<&String> = rec.geometry.path_b.edges.iter().filter(|e| !e.starts_with(':')).collect();
    for e in &b_edges[..b_edges.len() - 1] {
        assert!(lanes.contains(&format!("{e}_1").as_str()), "lane 1 of {e} is not read: {lanes:?}");
    }
    let seen = counts(&dir)["vehicles_seen"].as_u64().unwrap();
    assert!(seen > 0);
}
