//! What a new user met in the first hour: a domain without
//! `[domain.drivers]` failed with ``missing field `drivers` `` (now: a complete table to
//! paste); `"70km/h"` needed a space; `train --method ctsdg --epochs 5` failed on
//! `phase1_epochs` without naming the fix; `nets show | head -1` and `compare | head`
//! panicked on the broken pipe (exit 101); `stream --duration -5` or `NaN` wrote a net
//! and then failed in SUMO; output files were 0600; options without help text. Real
//! binary, real netconvert, real training.
use crate::common;
use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::process::{Command, Stdio};

fn run(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(common::bin()).args(args).output().unwrap();
    (o.status.code(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}


const ONE_DOMAIN: &str = r#"
[suite]
name = "first"

[[domain]]
name = "A"
speed_limit = "40 km/h"
rule = "yield"
duration_s = 120
paths = { intersect_angle_deg = 90, length_m = 60 }
topology = { kind = "crossing" }
demand = { veh_per_hour = 300 }
"#;

#[test]
fn a_domain_without_drivers_gets_a_complete_table_that_parses_when_pasted() {
    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("first.toml");
    std::fs::write(&f, ONE_DOMAIN).unwrap();
    let (code, out) = run(&["nets", "build", f.to_str().unwrap(), "--out", tmp.path().join("nets").to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}");
    let first = out.lines().next().unwrap();
    assert!(first.starts_with(&format!("error: {}: domain A: drivers: missing table [domain.drivers]", f.display())), "{first}");
    assert!(!tmp.path().join("nets").exists());
    assert_eq!(out.lines().count(), 1, "one line: {out}");
    // The example, pasted among the domain's fields as the message says, is a valid population.
    let table = first.split('`').nth(1).unwrap();
    assert!(table.starts_with("drivers = {"), "no example in: {first}");
    let s = ctsdg_sim::scenario::parse(&format!("{ONE_DOMAIN}{table}\n"), Path::new("pasted.toml")).unwrap();
    assert_eq!(s.domains[0].drivers.types, 8);
    assert!(s.domains[0].drivers.params.len() >= 5);
}

#[test]
fn speed_units_parse_with_or_without_the_space() {
    let with = |speed: &str| ctsdg_sim::scenario::parse(&format!("{ONE_DOMAIN}drivers = {{ tau = 1.0 }}\n").replace("\"40 km/h\"", &format!("\"{speed}\"")), Path::new("u.toml"));
    for (a, b) in [("70km/h", "70 km/h"), ("25mph", "25 mph"), ("11m/s", "11 m/s"), ("12.5m/s", "12.5 m/s")] {
        let (x, y) = (with(a).unwrap(), with(b).unwrap());
        assert_eq!(x.domains[0].speed_limit_mps, y.domains[0].speed_limit_mps, "{a} vs {b}");
    }
    for bad in ["70", "km/h", "70 furlongs"] {
        let e = with(bad).expect_err(bad).to_string();
        assert!(e.contains("domain A: speed_limit") && e.contains(bad), "{e}");
    }
}

#[test]
fn a_budget_error_names_the_fix_and_the_fix_works() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    common::synthetic_dataset(&data);
    let m = tmp.path().join("model");
    let base = ["train", "--data", data.to_str().unwrap(), "--source", "FT-1,FT-2", "--method", "ctsdg", "--epochs", "5", "--out", m.to_str().unwrap(), "--quiet"];
    let (code, out) = run(&base);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("phase1_epochs (25)") && out.contains("pass --hparam phase1_epochs=3 (below --epochs 5), or raise --epochs above 25"), "{out}");
    let mut fixed = base.to_vec();
    fixed.extend(["--hparam", "phase1_epochs=3"]);
    let (code, out) = run(&fixed);
    assert_eq!(code, Some(0), "the suggested fix must work: {out}");
    // CTSDG on one source: the fix is named too.
    let mut one = base.to_vec();
    one[4] = "FT-1";
    let (code, out) = run(&one);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("needs at least 2 source domains") && out.contains("give at least 2 distinct domains to --source, or another --method"), "{out}");
    // Counts below 1 are refused by the parser, naming the option.
    let mut zero = base.to_vec();
    zero[8] = "0";
    let (code, out) = run(&zero);
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("'--epochs <EPOCHS>'") && out.contains("must be at least 1"), "{out}");
}

/// Runs the binary with its stdout a pipe whose reader has already gone (as after
/// `| head -1` read its line): every write fails with EPIPE.
fn with_closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let mut c = Command::new(common::bin()).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(c.stdout.take());
    let o = c.wait_with_output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn a_closed_pipe_ends_nets_show_compare_and_evaluate_quietly_with_exit_0() {
    let tmp = tempfile::tempdir().unwrap();
    let nets = tmp.path().join("nets");
    common::run_bin(&["nets", "build", common::scenario("paper.toml").to_str().unwrap(), "--domain", "FT-1", "--out", nets.to_str().unwrap()]);
    let data = tmp.path().join("data");
    common::synthetic_dataset(&data);
    let m = tmp.path().join("model");
    common::run_bin(&["train", "--data", data.to_str().unwrap(), "--source", "FT-1", "--method", "erm", "--epochs", "2", "--out", m.to_str().unwrap(), "--quiet"]);
    let json = tmp.path().join("cmp.json");
    for args in [
        vec!["nets", "show", nets.join("paper/FT-1").to_str().unwrap()],
        vec!["compare", data.join("FT-1").to_str().unwrap(), data.join("FT-2").to_str().unwrap(), "--json", json.to_str().unwrap()],
        vec!["evaluate", "--model", m.to_str().unwrap(), "--data", data.to_str().unwrap(), "--target", "FT-2"],
    ] {
        let (code, err) = with_closed_stdout(&args);
        assert_eq!(code, Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked") && !err.contains("error"), "{args:?}: {err}");
    }
    assert!(json.is_file(), "compare writes its --json file before printing");
}

#[test]
fn bad_durations_and_counts_are_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let (nets, st) = (tmp.path().join("nets"), tmp.path().join("st"));
    let scen = common::scenario("paper.toml");
    for d in ["-5", "NaN", "inf", "0", "abc"] {
        let (code, out) = run(&["stream", scen.to_str().unwrap(), "--constant", "pass", "--duration", d, "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
        assert_eq!(code, Some(2), "--duration {d}: {out}");
        assert!(out.starts_with(&format!("error: invalid value '{d}' for '--duration <DURATION>'")), "--duration {d}: {out}");
        assert!(!out.contains("Traceback"), "{out}");
        assert!(!nets.exists() && !st.exists(), "--duration {d} wrote something");
    }
    let (code, out) = run(&["simulate", scen.to_str().unwrap(), "--jobs", "0", "--out", st.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("'--jobs <JOBS>'") && out.contains("must be at least 1"), "{out}");
    assert!(!nets.exists() && !st.exists());
}

/// The mode `File::create` gives under the current umask (0644 under the usual 022).
fn expected_mode(base: u32) -> u32 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let umask = status.lines().find_map(|l| l.strip_prefix("Umask:")).map(|v| u32::from_str_radix(v.trim(), 8).unwrap()).unwrap();
    base & !umask
}

#[test]
fn output_files_and_directories_follow_the_umask_not_0600() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    common::synthetic_dataset(&data);
    let m = tmp.path().join("model");
    common::run_bin(&["train", "--data", data.to_str().unwrap(), "--source", "FT-1", "--method", "erm", "--epochs", "2", "--out", m.to_str().unwrap(), "--quiet"]);
    let nets = tmp.path().join("nets");
    common::run_bin(&["nets", "build", common::scenario("paper.toml").to_str().unwrap(), "--domain", "FT-1", "--out", nets.to_str().unwrap()]);
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    let (file, dir) = (expected_mode(0o666), expected_mode(0o777));
    assert_ne!(file, 0o600, "run the test under a umask that lets others read (e.g. 022)");
    for f in ["config.json", "normalizer.json", "weights.safetensors", "history.csv"] {
        assert_eq!(mode(&m.join(f)), file, "{f}: {:o}", mode(&m.join(f)));
    }
    let domain = nets.join("paper/FT-1");
    assert_eq!(mode(&domain), dir, "{}: {:o}", domain.display(), mode(&domain));
    for e in std::fs::read_dir(&domain).unwrap() {
        let p = e.unwrap().path();
        if !p.is_file() {
            continue;
        }
        assert_eq!(mode(&p), file, "{}: {:o}", p.display(), mode(&p));
    }
}

/// Options of `<cmd> --help` that have no help text.
fn options_without_help(cmd: &[&str]) -> Vec<String> {
    let mut args = cmd.to_vec();
    args.push("--help");
    let o = Command::new(common::bin()).args(&args).output().unwrap();
    assert!(o.status.success(), "{args:?}: no such command");
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let lines: Vec<&str> = text.lines().collect();
    let mut missing = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        if !(t.starts_with("--") || (t.starts_with('-') && t.chars().nth(2) == Some(','))) || l.len() - t.len() < 2 {
            continue;
        }
        let indent = l.len() - t.len();
        // Same line: two spaces after the option's name, then text that is not only a default.
        let same = t.split_once("  ").map(|(_, r)| r.trim()).filter(|r| !r.is_empty() && !r.starts_with('['));
        let next = lines.get(i + 1).filter(|n| n.len() - n.trim_start().len() > indent && !n.trim().is_empty() && !n.trim_start().starts_with('-'));
        if same.is_none() && next.is_none() {
            missing.push(format!("{} {}", cmd.join(" "), t.split_whitespace().next().unwrap()));
        }
    }
    missing
}

#[test]
fn every_option_has_help_text_and_stream_help_says_what_it_does() {
    // Every command.
    let cmds: &[&[&str]] = &[
        &["nets", "build"],
        &["nets", "show"],
        &["simulate"],
        &["stream"],
        &["import", "interaction"],
        &["compare"],
        &["export", "interaction"],
        &["train"],
        &["evaluate"],
        &["bench"],
        &["bench", "collect"],
        &["perf", "sim"],
        &["perf", "stream"],
        &["perf", "train"],
    ];
    let missing: Vec<String> = cmds.iter().flat_map(|c| options_without_help(c)).collect();
    assert!(missing.is_empty(), "options without help: {missing:?}");
    let o = Command::new(common::bin()).args(["stream", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(help.contains("once per predictor") && help.contains("pairs-react-<k>.jsonl") && help.contains("pairs-react-oracle.jsonl"), "{help}");
    assert!(!help.contains("first one drives"), "{help}");
}
