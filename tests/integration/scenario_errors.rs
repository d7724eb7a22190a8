//! Every class of bad scenario input is one clear error that names the file, the
//! domain and the field; `nets build` then writes nothing.
use crate::common;
use ctsdg_sim::scenario;
use std::path::Path;

const GOOD: &str = r#"
[suite]
name = "t"
seed = 1

[[domain]]
name = "A"
speed_limit = "25 mph"
rule = "yield"
duration_s = 120
paths = { intersect_angle_deg = 90, length_m = 60 }
topology = { kind = "crossing" }
demand = { veh_per_hour = 200 }
drivers = { sigma = { uniform = [0.2, 0.5] } }

[[domain]]
name = "B"
speed_limit = "40 km/h"
rule = "zipper"
duration_s = 120
paths = { intersect_angle_deg = 15, length_m = 100 }
topology = { kind = "merge" }
demand = { veh_per_hour = 200 }
drivers = { tau = 1.0 }
"#;

fn err_of(text: &str) -> String {
    scenario::parse(text, Path::new("bad.toml")).expect_err("should be rejected").to_string()
}

fn assert_names(msg: &str, domain: &str, field: &str) {
    assert!(msg.starts_with("bad.toml: "), "no file in: {msg}");
    assert!(msg.contains(&format!("domain {domain}")), "no domain {domain} in: {msg}");
    assert!(msg.contains(field), "no field {field} in: {msg}");
    assert_eq!(msg.lines().count(), 1, "not one line: {msg}");
}

#[test]
fn the_good_file_parses_with_si_units() {
    let s = scenario::parse(GOOD, Path::new("good.toml")).unwrap();
    assert_eq!(s.domains.len(), 2);
    assert!((s.domains[0].speed_limit_mps - 11.176).abs() < 1e-3);
    assert!((s.domains[1].speed_limit_mps - 11.111).abs() < 1e-3);
    assert_ne!(s.domains[0].seed, s.domains[1].seed, "seeds derive from the names");
}

#[test]
fn unknown_key() {
    let m = err_of(&GOOD.replace("rule = \"yield\"", "rule = \"yield\"\ncolour = \"red\""));
    assert_names(&m, "A", "colour");
    assert!(m.contains("unknown field"), "{m}");
    let m = err_of(&GOOD.replace("topology = { kind = \"merge\" }", "topology = { kind = \"merge\", lanes = 2 }"));
    assert_names(&m, "B", "lanes");
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0, agression = 0.5 }"));
    assert_names(&m, "B", "drivers.agression");
}

#[test]
fn missing_field() {
    let m = err_of(&GOOD.replace("duration_s = 120\npaths = { intersect_angle_deg = 90, length_m = 60 }", "paths = { intersect_angle_deg = 90, length_m = 60 }"));
    assert_names(&m, "A", "duration_s");
    assert!(m.contains("missing field"), "{m}");
    let m = err_of(&GOOD.replace("paths = { intersect_angle_deg = 15, length_m = 100 }", "paths = { length_m = 100 }"));
    assert_names(&m, "B", "intersect_angle_deg");
}

#[test]
fn out_of_range_value() {
    let m = err_of(&GOOD.replace("sigma = { uniform = [0.2, 0.5] }", "sigma = { uniform = [0.2, 1.5] }"));
    assert_names(&m, "A", "drivers.sigma.uniform[1]");
    assert!(m.contains("[0, 1]") && m.contains("1.5"), "{m}");
    let m = err_of(&GOOD.replace("\"25 mph\"", "\"250 mph\""));
    assert_names(&m, "A", "speed_limit");
}

#[test]
fn lateral_driver_parameters_are_checked() {
    // latAlignment: an offset in metres or one of SUMO's keywords.
    let ok = scenario::parse(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0, latAlignment = \"arbitrary\", lcSigma = { uniform = [0.2, 0.6] } }"), Path::new("good.toml"));
    assert!(ok.is_ok(), "{:?}", ok.err());
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0, latAlignment = \"middle\" }"));
    assert_names(&m, "B", "drivers.latAlignment");
    assert!(m.contains("center") && m.contains("arbitrary") && m.contains("middle"), "{m}");
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0, latAlignment = { normal = [2.5, 0.3] } }"));
    assert_names(&m, "B", "drivers.latAlignment.normal[0]");
    // A keyword for a numeric parameter.
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = \"slow\" }"));
    assert_names(&m, "B", "drivers.tau");
    assert!(m.contains("must be a number"), "{m}");
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0, maxSpeedLat = -1 }"));
    assert_names(&m, "B", "drivers.maxSpeedLat");
}

#[test]
fn per_domain_horizon_is_checked() {
    let s = scenario::parse(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0 }\nextraction = { trigger_tta_s = 4 }"), Path::new("good.toml")).unwrap();
    let quick = s.preset("quick").unwrap();
    assert_eq!(s.domains[1].extract_config(quick).trigger_tta_s, 4.0);
    assert_eq!(s.domains[0].extract_config(quick).trigger_tta_s, quick.extraction.trigger_tta_s);
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0 }\nextraction = { trigger_tta_s = 40 }"));
    assert_names(&m, "B", "extraction.trigger_tta_s");
    // Below the preset's trigger tolerance (0.5 s).
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0 }\nextraction = { trigger_tta_s = 0.3 }"));
    assert_names(&m, "B", "extraction.trigger_tolerance_s");
    assert!(m.contains("preset"), "{m}");
    let m = err_of(&GOOD.replace("drivers = { tau = 1.0 }", "drivers = { tau = 1.0 }\nextraction = { max_gap = 3 }"));
    assert_names(&m, "B", "extraction");
}

#[test]
fn a_presets_extraction_settings_are_checked_by_key() {
    // The preset nests the extraction settings: each error still names its key.
    let preset = |body: &str| err_of(&format!("{GOOD}\n[extraction.quick]\n{body}\n"));
    for (body, field, what) in [
        ("trigger_tta_s = 50", "extraction.quick.trigger_tta_s", "[0.1, 30]"),
        ("trigger_tta_s = \"2 s\"", "extraction.quick.trigger_tta_s", "invalid type"),
        ("max_resolve_s = 0.5", "extraction.quick.max_resolve_s", "[1, 600]"),
        ("max_gap = 3", "extraction.quick.max_gap", "unknown field"),
        ("samples_per_class = 0", "extraction.quick.samples_per_class", "[1, 10000000]"),
    ] {
        let m = preset(body);
        assert!(m.starts_with(&format!("bad.toml: {field}: ")) && m.contains(what), "{body}: {m}");
        assert_eq!(m.lines().count(), 1, "not one line: {m}");
    }
    // A preset of its own: the preset's keys, the settings' defaults for the rest.
    let s = scenario::parse(&format!("{GOOD}\n[extraction.mine]\nsamples_per_class = 5\ntime_limit_s = 100\ntrigger_tta_s = 3\n"), Path::new("good.toml")).unwrap();
    let mine = s.preset("mine").unwrap();
    assert_eq!(mine.extraction, ctsdg_sim::extract::ExtractConfig { trigger_tta_s: 3.0, ..Default::default() });
    let m = err_of(&format!("{GOOD}\n[extraction.mine]\ntime_limit_s = 100\n"));
    assert!(m.contains("extraction.mine") && m.contains("samples_per_class"), "{m}");
}

#[test]
fn negative_value() {
    let m = err_of(&GOOD.replace("veh_per_hour = 200 }\ndrivers = { sigma", "veh_per_hour = -5 }\ndrivers = { sigma"));
    assert_names(&m, "A", "demand.veh_per_hour");
    assert!(m.contains("-5"), "{m}");
    let m = err_of(&GOOD.replace("length_m = 60", "length_m = -60"));
    assert_names(&m, "A", "paths.length_m");
}

#[test]
fn angle_the_topology_cannot_build() {
    let m = err_of(&GOOD.replace("intersect_angle_deg = 15", "intersect_angle_deg = 95"));
    assert_names(&m, "B", "paths.intersect_angle_deg");
    assert!(m.contains("merge"), "{m}");
    let m = err_of(&GOOD.replace("intersect_angle_deg = 90", "intersect_angle_deg = 5"));
    assert_names(&m, "A", "paths.intersect_angle_deg");
}

#[test]
fn rule_the_topology_cannot_build() {
    let m = err_of(&GOOD.replace("rule = \"yield\"", "rule = \"zipper\""));
    assert_names(&m, "A", "rule");
}

#[test]
fn unknown_backend() {
    let m = err_of(&GOOD.replace("rule = \"zipper\"", "rule = \"zipper\"\nbackend = \"carla\""));
    assert_names(&m, "B", "backend");
    assert!(m.contains("sumo") && m.contains("highway-env"), "{m}");
    // A rule highway-env cannot express.
    let m = err_of(&GOOD.replace("rule = \"zipper\"", "rule = \"zipper\"\nbackend = \"highway-env\""));
    assert_names(&m, "B", "rule");
    assert!(m.contains("highway-env"), "{m}");
}

#[test]
fn duplicate_domain_name() {
    let m = err_of(&GOOD.replace("name = \"B\"", "name = \"A\""));
    assert_names(&m, "A", "name");
    assert!(m.contains("duplicate"), "{m}");
}

#[test]
fn speed_without_unit() {
    let m = err_of(&GOOD.replace("\"25 mph\"", "\"25\""));
    assert_names(&m, "A", "speed_limit");
    assert!(m.contains("unit"), "{m}");
}

#[test]
fn sweep_expands_a_range_into_named_members() {
    let s = scenario::load(&common::scenario("sweep-angle.toml")).unwrap();
    let angles: Vec<f64> = s.domains.iter().map(|d| d.intersect_angle_deg).collect();
    assert_eq!(angles, vec![10.0, 30.0, 50.0, 70.0, 90.0, 110.0, 130.0, 150.0]);
    assert_eq!(s.domains[0].name, "angle-10");
    let s = scenario::load(&common::scenario("sweep-speed.toml")).unwrap();
    assert_eq!(s.domains.len(), 6);
    assert!((s.domains[5].speed_limit_mps - 50.0 * 0.44704).abs() < 1e-9);
}

#[test]
fn nets_build_on_bad_input_prints_one_line_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    // The second domain is bad: the first must not be built either.
    std::fs::write(&bad, GOOD.replace("intersect_angle_deg = 15", "intersect_angle_deg = 95")).unwrap();
    let out_dir = tmp.path().join("nets");
    let out = std::process::Command::new(common::bin())
        .args(["nets", "build"])
        .arg(&bad)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("bad.toml") && stderr.contains("domain B") && stderr.contains("intersect_angle_deg"), "{stderr}");
    assert!(!out_dir.exists(), "something was written");
}
