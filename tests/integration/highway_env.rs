//! The highway-env backend, for real (highway-env 1.12.1 in the venv): a domain
//! builds (the same geometry record as a SUMO domain, `:` lanes inside the junction,
//! `nets show` re-measures it), simulates to a dataset with both labels, the same
//! seed gives the same files, and the closed loop (with the reactive vehicle) runs
//! on it, its default controller is labelled highway-env and its collision counts are
//! explained. Also: what highway-env cannot express (SUMO's SSM device among it) is
//! rejected before anything runs.
use crate::common;
use std::path::Path;

/// A small roundabout entry (FT-2's geometry) and a crossing, in highway-env.
const SUITE: &str = r#"
[suite]
name = "hwy"
seed = 3

[[domain]]
name = "R"
backend = "highway-env"
speed_limit = "25 mph"
rule = "stop"
duration_s = 600
paths = { intersect_angle_deg = 90, length_m = 80 }
topology = { kind = "roundabout", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }
demand = { veh_per_hour = 300 }
drivers = { types = 4, tau = { uniform = [1.0, 1.6] }, jmTimegapMinor = { uniform = [0.4, 1.6] }, sigma = 0.4 }

[[domain]]
name = "X"
backend = "highway-env"
speed_limit = "25 mph"
rule = "yield"
duration_s = 600
paths = { intersect_angle_deg = 70, length_m = 80 }
topology = { kind = "crossing" }
demand = { veh_per_hour = 300 }
drivers = { tau = 1.2 }

[extraction.tiny]
samples_per_class = 6
time_limit_s = 3000
"#;

fn write_suite(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("hwy.toml");
    std::fs::write(&p, SUITE).unwrap();
    p
}

#[test]
fn a_domain_builds_with_the_sumo_geometry_record_and_nets_show_measures_it() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = write_suite(tmp.path());
    let nets = tmp.path().join("nets");
    common::run_bin(&["nets", "build", scen.to_str().unwrap(), "--out", nets.to_str().unwrap()]);
    for d in ["R", "X"] {
        let dir = nets.join("hwy").join(d);
        for f in ["domain.json", "road.json", "map.svg", "map.png"] {
            assert!(dir.join(f).is_file(), "{d}: {f} missing");
        }
        let rec = ctsdg_sim::netgen::DomainRecord::load(&dir).unwrap();
        let g = &rec.geometry;
        // Path A enters the junction through a ':' lane (the reactive vehicle's stop line).
        assert!(g.path_a.lanes.iter().any(|l| l.starts_with(':')), "{d}: {:?}", g.path_a.lanes);
        assert!((g.intersect_angle_deg - rec.domain.intersect_angle_deg).abs() < 2.0, "{d}: angle {}", g.intersect_angle_deg);
        assert!(g.path_a.conflict_s_m > 60.0 && g.path_b.conflict_s_m > 10.0, "{d}: {} {}", g.path_a.conflict_s_m, g.path_b.conflict_s_m);
        assert_eq!(g.merging, d == "R", "{d}: a roundabout entry merges, a crossing crosses");
        let shown = common::run_bin(&["nets", "show", dir.to_str().unwrap()]);
        assert!(shown.contains("highway-env") && shown.contains(&format!("{:.1} deg", g.intersect_angle_deg)), "{shown}");
    }
    // The same input gives the same files.
    let again = tmp.path().join("again");
    common::run_bin(&["nets", "build", scen.to_str().unwrap(), "--out", again.to_str().unwrap()]);
    assert_eq!(common::tree(&nets.join("hwy")), common::tree(&again.join("hwy")));
}

#[test]
fn simulates_both_labels_deterministically_and_streams() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = write_suite(tmp.path());
    let nets = tmp.path().join("nets");
    let run = |out: &str| {
        let out = tmp.path().join(out);
        common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "tiny", "--domain", "R", "--out", out.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
        out
    };
    let a = run("a");
    let rec = ctsdg_sim::dataset::load_record(&a.join("R")).unwrap();
    assert_eq!(rec.counts.kept, [6, 6], "both labels kept: {:?}", rec.counts);
    assert!(rec.sumo_version.starts_with("highway-env "), "{}", rec.sumo_version);
    let samples = ctsdg_sim::dataset::read_domain(&a.join("R")).unwrap();
    assert_eq!(samples.len(), 12);
    let b = run("b");
    assert_eq!(common::tree(&a), common::tree(&b), "same seed, same files");
    // The closed loop, with the reactive vehicle acting on "always pass".
    let st = tmp.path().join("stream");
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "R", "--preset", "tiny", "--constant", "pass", "--duration", "200", "--react", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let s: ctsdg_sim::stream::StreamSummary = serde_json::from_str(&std::fs::read_to_string(st.join("summary.json")).unwrap()).unwrap();
    assert!(s.pairs_resolved > 5, "pairs resolved: {}", s.pairs_resolved);
    // The default run, the predictor's reactive run and the oracle's.
    assert_eq!(s.modes.len(), 3, "{:?}", s.modes.iter().map(|m| &m.mode).collect::<Vec<_>>());
    let react = &s.modes[1];
    assert!(react.controlled_vehicles > 0 && react.go_decisions > 0, "{react:?}");
}

#[test]
fn what_highway_env_cannot_express_is_rejected() {
    let err = |from: &str, to: &str| {
        let text = SUITE.replace(from, to);
        ctsdg_sim::scenario::parse(&text, Path::new("hwy.toml")).expect_err("should be rejected").to_string()
    };
    let m = err("rule = \"stop\"", "rule = \"allway_stop\"");
    assert!(m.starts_with("hwy.toml: domain R: rule:") && m.contains("highway-env"), "{m}");
    let m = err("drivers = { tau = 1.2 }", "drivers = { tau = 1.2, lcSigma = 0.3 }");
    assert!(m.starts_with("hwy.toml: domain X: drivers.lcSigma:") && m.contains("highway-env"), "{m}");
    let m = err("topology = { kind = \"crossing\" }", "topology = { kind = \"crossing\", lanes = 2 }");
    assert!(m.contains("domain X: topology.lanes") && m.contains("single-lane"), "{m}");
    let m = err("approach_length_m = 80 }", "approach_length_m = 80, path_b_leg = 3 }");
    assert!(m.starts_with("hwy.toml: domain R: topology.path_b_leg:") && m.contains("highway-env"), "{m}");
    // The same fields are fine in SUMO.
    let text = SUITE.replace("rule = \"stop\"", "rule = \"allway_stop\"").replace("backend = \"highway-env\"\nspeed_limit = \"25 mph\"\nrule = \"allway_stop\"", "speed_limit = \"25 mph\"\nrule = \"allway_stop\"");
    ctsdg_sim::scenario::parse(&text, Path::new("hwy.toml")).unwrap();
}

/// The closed loop's default controller on highway-env is labelled after it, and the
/// simulator-reported collisions (highway-env removes a crashed vehicle within the
/// step) are explained beside those from the tracks.
#[test]
fn highway_env_default_controller_is_named_after_it_and_the_collision_columns_are_explained() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = write_suite(tmp.path());
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("st"));
    common::run_bin(&["stream", scen.to_str().unwrap(), "--domain", "R", "--constant", "pass", "--duration", "120", "--react", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let s: ctsdg_sim::stream::StreamSummary = serde_json::from_str(&std::fs::read_to_string(st.join("summary.json")).unwrap()).unwrap();
    let names: Vec<(&str, &str)> = s.modes.iter().map(|m| (m.mode.as_str(), m.controller.as_str())).collect();
    assert_eq!(names, [("default", "highway-env"), ("react", "always-pass"), ("react", "oracle")]);
    let md = std::fs::read_to_string(st.join("summary.md")).unwrap();
    assert!(md.contains("| default | highway-env |") && !md.contains("| sumo |"), "{md}");
    assert!(md.contains("Simulator-reported = ") && md.contains("highway-env removes a crashed vehicle"), "{md}");
}

#[test]
fn sumo_ssm_on_highway_env_is_an_error_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = write_suite(tmp.path());
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("st"));
    let o = std::process::Command::new(common::bin())
        .args(["stream", scen.to_str().unwrap(), "--domain", "R", "--constant", "pass", "--duration", "60", "--sumo-ssm", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.starts_with("error: --sumo-ssm: domain R runs on highway-env"), "{err}");
    assert!(!nets.exists() && !st.exists());
}
