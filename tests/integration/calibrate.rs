//! `ctsdg-sim calibrate` on a synthetic "recorded" domain (real SUMO): the target is a
//! roundabout entry simulated with set driver parameters (speedFactor 0.7,
//! jmStopSignWait 3.0, its own seed); the start is the same entry with other values
//! (1.0, 1.0) and another seed. The fit lands near the true speedFactor, which moves
//! both speed distributions; jmStopSignWait only acts at stop signs, so on this yield
//! entry the objective cannot see it and its fitted value is not checked. A run killed
//! part-way and run again gives the same calibration.json as an uninterrupted one.
//! Bad input (a budget of 0, a range that excludes the start value, a recorded domain
//! without domain.json) is one clear error each, before anything is written.
use crate::bench_support::bin;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn domain(name: &str, seed: u64, speed_factor: f64, stop_wait: f64) -> String {
    format!(
        r#"
[[domain]]
name = "{name}"
speed_limit = "25 mph"
rule = "yield"
duration_s = 600
seed = {seed}
paths = {{ intersect_angle_deg = 45, length_m = 80 }}
topology = {{ kind = "roundabout", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }}
demand = {{ veh_per_hour = 400 }}
[domain.drivers]
types = 4
sigma = {{ uniform = [0.3, 0.6] }}
tau = {{ uniform = [1.0, 1.6] }}
speedFactor = {{ normal = [{speed_factor}, 0.05] }}
jmStopSignWait = {stop_wait}
"#
    )
}

/// The suite (truth and start) and its file.
fn suite(dir: &Path) -> PathBuf {
    let mut s = String::from("[suite]\nname = \"cal\"\nseed = 3\n");
    s += &domain("truth", 11, 0.7, 3.0);
    s += &domain("start", 7, 1.0, 1.0);
    s += "\n[extraction.cal]\nsamples_per_class = 30\ntime_limit_s = 1500\n";
    let p = dir.join("cal.toml");
    std::fs::write(&p, s).unwrap();
    p
}

const BUDGET: &str = "13";

fn calibrate(suite: &Path, recorded: &Path, out: &Path) -> Command {
    let mut c = Command::new(bin());
    c.arg("calibrate").arg("--recorded").arg(recorded).arg("--start").arg(format!("{}:start", suite.display())).arg("--out").arg(out);
    c.args(["--budget", BUDGET, "--seed", "1", "--workers", "2", "--fit", "speedFactor,jmStopSignWait", "--range", "speedFactor=0.5:1.3"]);
    c.args(["--samples-per-class", "30", "--time-limit", "1500"]);
    c
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

fn cached(out: &Path) -> usize {
    std::fs::read_dir(out.join("evals")).map(|r| r.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "json")).count()).unwrap_or(0)
}

#[test]
fn calibration_recovers_the_speed_factor_and_resumes_after_a_kill_to_the_same_result() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = suite(tmp.path());
    let data = tmp.path().join("data");
    let o = Command::new(bin()).arg("simulate").arg(&suite).arg("--out").arg(&data).args(["--preset", "cal", "--domain", "truth", "--jobs", "1"]).arg("--nets").arg(tmp.path().join("nets")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let truth = data.join("truth");

    // An uninterrupted run.
    let a = tmp.path().join("cal-a");
    let o = calibrate(&suite, &truth, &a).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{stdout}\n{stderr}");
    assert!(stderr.contains("evaluation 13/13"), "{stderr}");
    let cal = json(&a.join("calibration.json"));
    let evals = cal["evaluations"].as_array().unwrap();
    assert_eq!(evals.len(), 13);
    let param = |name: &str| cal["parameters"].as_array().unwrap().iter().find(|p| p["name"] == name).unwrap_or_else(|| panic!("{name} in {cal}")).clone();
    let sf = param("speedFactor");
    assert_eq!(sf["start"], 1.0);
    let fitted = sf["fitted"].as_f64().unwrap();
    assert!((fitted - 0.7).abs() <= 0.12, "speedFactor fitted {fitted}, truth 0.7");
    // The best twin is better than the start on the objective and on B's speed KS.
    let best = &evals[cal["best_evaluation"].as_u64().unwrap() as usize];
    let start = &evals[0];
    assert_eq!(start["params"]["speedFactor"], 1.0);
    assert!(best["objective"].as_f64().unwrap() < 0.75 * start["objective"].as_f64().unwrap(), "{best}\n{start}");
    let ks = |e: &serde_json::Value| e["terms"]["ks_speed_b"]["distance"].as_f64().unwrap();
    assert!(ks(best) < ks(start) && ks(start) > 0.3, "{} {}", ks(best), ks(start));
    // Every term is recorded for every evaluation that simulated.
    for e in evals.iter().filter(|e| e.get("error").is_none()) {
        assert_eq!(e["terms"].as_object().unwrap().len(), 12, "{e}");
    }
    // The twin loads as a scenario with the fitted centre; the figures are PNGs.
    let twin = ctsdg_sim::scenario::load(&a.join("twin.toml")).unwrap();
    let d = twin.domain("start").unwrap();
    assert_eq!(d.seed, 7);
    match &d.drivers.params["speedFactor"] {
        ctsdg_sim::scenario::Dist::Normal { normal: [m, s] } => assert_eq!((*m, *s), (fitted, 0.05)),
        other => panic!("{other:?}"),
    }
    let toml_text = std::fs::read_to_string(a.join("twin.toml")).unwrap();
    assert!(toml_text.contains("#   speedFactor: 1 -> ") && toml_text.contains(&truth.display().to_string()), "{toml_text}");
    for f in ["objective.png", "overlay.png"] {
        assert_eq!(&std::fs::read(a.join(f)).unwrap()[..4], b"\x89PNG", "{f}");
    }
    assert!(stdout.contains("ks_speed_b") && stdout.contains("wrote "), "{stdout}");

    // Killed after a few evaluations, then run again: the same calibration.json.
    let b = tmp.path().join("cal-b");
    let mut child = calibrate(&suite, &truth, &b).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while cached(&b) < 5 {
        assert!(child.try_wait().unwrap().is_none(), "finished before it could be killed");
        assert!(t0.elapsed() < Duration::from_secs(300), "no evaluation cached in 300 s");
        std::thread::sleep(Duration::from_millis(100));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!b.join("calibration.json").exists());
    let o = calibrate(&suite, &truth, &b).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("(cached)"), "{stderr}");
    // The same bytes but for the output directory's name, which the file does not hold.
    assert_eq!(std::fs::read_to_string(b.join("calibration.json")).unwrap(), std::fs::read_to_string(a.join("calibration.json")).unwrap());
    assert_eq!(std::fs::read_to_string(b.join("twin.toml")).unwrap(), toml_text);
}

#[test]
fn calibrate_refuses_a_zero_budget_a_range_without_the_start_and_a_recorded_domain_without_provenance() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = suite(tmp.path());
    // A dataset domain without domain.json (only the CSV files).
    let bare = tmp.path().join("bare");
    std::fs::create_dir_all(&bare).unwrap();
    for f in ["interactions.csv", "windows.csv"] {
        std::fs::write(bare.join(f), "").unwrap();
    }
    let out = tmp.path().join("out");
    let fails = |extra: &[&str]| -> String {
        let mut c = Command::new(bin());
        c.arg("calibrate").arg("--recorded").arg(&bare).arg("--start").arg(format!("{}:start", suite.display())).arg("--out").arg(&out).args(extra);
        let o = c.output().unwrap();
        assert!(!o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        assert!(!out.exists(), "{} written on bad input", out.display());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let e = fails(&["--budget", "0"]);
    assert!(e.contains("--budget") && e.contains("at least 1"), "{e}");
    let e = fails(&["--range", "speedFactor=1.2:1.4"]);
    assert!(e.contains("--range speedFactor") && e.contains("excludes the start value 1") && e.contains("cal.toml:start"), "{e}");
    // A parameter the start does not set: the start value is SUMO's default.
    let e = fails(&["--range", "accel=3:4"]);
    assert!(e.contains("excludes the start value 2.6") && e.contains("SUMO's default"), "{e}");
    let e = fails(&[]);
    assert!(e.contains(&bare.display().to_string()) && e.contains("has no domain.json") && e.contains("import interaction"), "{e}");
}
