//! The closed loop on highway-env: its default controller was
//! labelled "sumo"; the report showed simulator-reported collisions against none from
//! the tracks without saying why; `--sumo-ssm` was ignored without a word. Real
//! highway-env (the venv's).
use crate::common;
use std::path::Path;

/// A small highway-env roundabout entry (as in `highway_env.rs`).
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
"#;

fn suite(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("hwy.toml");
    std::fs::write(&p, SUITE).unwrap();
    p
}

#[test]
fn highway_env_default_controller_is_named_after_it_and_the_collision_columns_are_explained() {
    let tmp = tempfile::tempdir().unwrap();
    let scen = suite(tmp.path());
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("st"));
    common::run_bin(&["stream", scen.to_str().unwrap(), "--constant", "pass", "--duration", "120", "--react", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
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
    let scen = suite(tmp.path());
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("st"));
    let o = std::process::Command::new(common::bin())
        .args(["stream", scen.to_str().unwrap(), "--constant", "pass", "--duration", "60", "--sumo-ssm", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.starts_with("error: --sumo-ssm: domain R runs on highway-env"), "{err}");
    assert!(!nets.exists() && !st.exists());
}
