//! The twin's road measured from a map (issue 25, item 2), on an exported domain (real
//! SUMO, netconvert, export and import): a roundabout with a geometry unlike the paper's
//! (radius 30 m, legs at 0/100/200/280 degrees, entry at 60 degrees, 70 m path) is
//! simulated, exported as INTERACTION tracks on a lanelet2 map and imported; its zone's
//! geometry is measured from that map (`recorded::geometry`), the paper-like start domain
//! (radius 22 m, four legs at right angles, 45 degrees, 80 m) takes it
//! (`calibrate::geometry::from_map`), and the twin's net, built and measured with the
//! net measurement every built domain records, lies within 3 degrees of the recorded
//! intersect angle and within 5 m of both recorded path lengths. The measured ring is
//! the simulated one (its lane's radius within 1 m, its four legs within 15 degrees). A start
//! domain of another topology kind (a merge) is refused with one error naming both.
use crate::common;
use ctsdg_sim::calibrate::geometry::{check_once, from_map, settle, ANGLE_TOL_DEG, PATH_TOL_M};
use ctsdg_sim::recorded::geometry::measure;

const SCENARIO: &str = r#"
[suite]
name = "geo"
seed = 5

[[domain]]
name = "real"
speed_limit = "30 km/h"
rule = "yield"
duration_s = 600
paths = { intersect_angle_deg = 60, length_m = 70 }
topology = { kind = "roundabout", radius_m = 30, legs_deg = [0, 100, 200, 280], approach_length_m = 60 }
demand = { veh_per_hour = 350 }
drivers = { types = 4, sigma = { uniform = [0.3, 0.6] }, tau = { uniform = [1.0, 1.6] } }

[[domain]]
name = "start"
speed_limit = "25 mph"
rule = "stop"
duration_s = 600
paths = { intersect_angle_deg = 45, length_m = 80 }
topology = { kind = "roundabout", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }
demand = { veh_per_hour = 300 }
drivers = { types = 4, sigma = { uniform = [0.3, 0.6] } }

[[domain]]
name = "merge"
speed_limit = "50 km/h"
rule = "yield"
duration_s = 240
paths = { intersect_angle_deg = 20, length_m = 150 }
topology = { kind = "merge", lanes_before = 1, lanes_after = 1, downstream_length_m = 100 }
demand = { veh_per_hour = 700 }
drivers = { types = 4 }

[extraction.all]
samples_per_class = 100000
time_limit_s = 600
"#;

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

#[test]
fn twin_road_from_an_exported_map_measures_within_the_tolerances() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let scen = t.join("geo.toml");
    std::fs::write(&scen, SCENARIO).unwrap();
    let (ds, nets, ex, im) = (t.join("ds"), t.join("nets"), t.join("ex"), t.join("im"));
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "all", "--domain", "real", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap(), "--jobs", "1"]);
    common::run_bin(&["export", "interaction", "--dataset", ds.to_str().unwrap(), "--domain", "real", "--out", ex.to_str().unwrap()]);
    let rec = ctsdg_sim::recorded::export::load_record(&ex).unwrap();
    let map = ex.join(&rec.map_file);
    common::run_bin(&["import", "interaction", "--tracks", ex.to_str().unwrap(), "--map", map.to_str().unwrap(), "--out", im.to_str().unwrap(), "--zone", &rec.zone, "--name", "geo"]);
    // The one domain the import wrote (named after the zone's movement pair).
    let imported: Vec<_> = std::fs::read_dir(&im).unwrap().flatten().map(|e| e.path()).filter(|p| p.join("domain.json").is_file()).collect();
    assert_eq!(imported.len(), 1, "{imported:?}");
    let imported = imported[0].clone();

    let g = measure(&imported).unwrap().expect("an import's domain.json has the zone and the map");
    assert_eq!(g.topology_kind, "roundabout", "{g:?}");
    let ring = g.ring.as_ref().unwrap();
    assert!(ring.counter_clockwise, "{ring:?}");
    // The map's ring is the driven lane's centre: SUMO lays the lane 1.6 m (half its
    // width) outward of the edge line the topology's radius sets.
    assert!((ring.radius_m - 31.6).abs() < 1.0, "ring lane radius {} m, simulated 30 m + 1.6 m", ring.radius_m);
    // Legs are measured where an entry's lanelet joins the ring lane, which on an
    // exported SUMO map is past the junction's node by about the junction's size (here
    // 6-13 degrees, 3-7 m of ring): within 15 degrees of the simulated legs.
    assert_eq!(ring.legs_deg.len(), 4, "{ring:?}");
    for want in [0.0, 100.0, 200.0, 280.0] {
        assert!(ring.legs_deg.iter().any(|l| angle_diff(*l, want) < 15.0), "no measured leg near {want} deg: {:?}", ring.legs_deg);
    }
    assert!(angle_diff(ring.legs_deg[ring.conflict_leg], 0.0) < 15.0, "{ring:?}");
    // The zone's angle is the two lanelets' directions at the conflict point; on an
    // exported map the merge point lies inside the junction, where SUMO's internal lane
    // has already turned towards the ring (44 deg measured for the 60 deg entry), so it
    // is smaller than the net's angle between the approach edges.
    assert!(g.intersect_angle_deg > 30.0 && g.intersect_angle_deg < 62.0, "recorded angle {}", g.intersect_angle_deg);
    assert_eq!(g.lanes, 1);
    assert_eq!(g.rule, "yield", "{g:?}");
    assert!(g.flow_a_veh_h > 0.0 && g.recorded_s > 500.0, "{g:?}");

    let suite = ctsdg_sim::scenario::load(&scen).unwrap();
    let start = suite.domain("start").unwrap().clone();
    let (d, prov) = from_map(&start, "geo.toml:start", &g).unwrap();
    assert_eq!(d.rule, ctsdg_sim::topology::Rule::Yield, "the map's rule, not the start's stop");
    assert!(prov.iter().any(|l| l.starts_with("ring radius")), "{prov:?}");
    let (twin, check) = settle(d, &g).unwrap();
    assert!(check.within, "{}", check.summary());
    assert!((check.twin_angle_deg - check.recorded_angle_deg).abs() <= ANGLE_TOL_DEG, "{}", check.summary());
    assert!((check.twin_path_a_m - check.recorded_path_a_m).abs() <= PATH_TOL_M, "{}", check.summary());
    assert!((check.twin_path_b_m - check.recorded_path_b_m).abs() <= PATH_TOL_M, "{}", check.summary());
    // The check can fail: the start domain's own net is far from the recorded zone.
    let far = check_once(&start, &g).unwrap();
    assert!(!far.within, "the start domain's own road should not measure within tolerance: {}", far.summary());
    let ctsdg_sim::topology::TopologySpec::Roundabout(r) = &twin.topology else { panic!("{:?}", twin.topology) };
    assert!((r.radius_m - 30.0).abs() < 1.0 && r.path_b_leg.is_some(), "twin radius {} m, simulated 30 m: {r:?}", r.radius_m);

    // Another topology kind is refused, naming both kinds.
    let merge = suite.domain("merge").unwrap().clone();
    let e = from_map(&merge, "geo.toml:merge", &g).unwrap_err().to_string();
    assert!(e.contains("--start geo.toml:merge") && e.contains("is a merge domain") && e.contains("is a roundabout"), "{e}");
}
