//! Bad inputs users make (docs/reliability.md lists them all): each
//! of these panicked, exited 0 having done nothing, or gave an unclear error. Now each
//! is one error naming the option or file, exit 1 (2 for what the parser refuses),
//! before anything is written. Real binary.
use crate::common;
use std::path::Path;
use std::process::Command;

fn run(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(common::bin()).current_dir(dir).args(args).output().unwrap();
    (o.status.code(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}

fn assert_error(dir: &Path, args: &[&str], code: i32, first_line: &str) {
    let (c, out) = run(dir, args);
    assert_eq!(c, Some(code), "{args:?}: {out}");
    let first = out.lines().next().unwrap_or("");
    assert!(first.starts_with(first_line), "{args:?}: first line {first:?}, expected {first_line:?}\n{out}");
}

#[test]
fn an_out_path_that_is_a_file_is_refused_naming_the_option() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("afile"), "x").unwrap();
    std::fs::copy(common::scenario("paper.toml"), d.join("p.toml")).unwrap();
    assert_error(d, &["simulate", "p.toml", "--domain", "FT-1", "--out", "afile", "--nets", "nets"], 1, "error: --out afile: exists and is not a directory");
    assert_error(d, &["stream", "p.toml", "--constant", "pass", "--out", "afile", "--nets", "nets"], 1, "error: --out afile: exists and is not a directory");
    assert!(!d.join("nets").exists(), "nothing built");
    assert_eq!(std::fs::read_to_string(d.join("afile")).unwrap(), "x");
}

#[test]
fn unknown_domains_list_the_scenario_s_domains() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::copy(common::scenario("paper.toml"), d.join("p.toml")).unwrap();
    for cmd in [&["stream", "p.toml", "--constant", "pass", "--domain", "FT-9"][..], &["simulate", "p.toml", "--domain", "FT-9"], &["nets", "build", "p.toml", "--domain", "FT-9"]] {
        assert_error(d, cmd, 1, "error: p.toml: no domain 'FT-9' (available: FT-1, FT-2, FT-3, ZS)");
    }
}

#[test]
fn a_scenario_of_recorded_domains_only_is_refused_by_stream_simulate_and_nets_build() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("rec.toml"), "[suite]\nname = \"rec\"\n\n[[recorded]]\nname = \"R1\"\ndataset = \"data/R1\"\n").unwrap();
    // stream indexed the first simulated domain (a panic); simulate and nets build did nothing, exit 0.
    assert_error(d, &["stream", "rec.toml", "--constant", "pass"], 1, "error: rec.toml: no simulated domain ([[domain]]) to stream");
    assert_error(d, &["simulate", "rec.toml", "--out", "ds"], 1, "error: rec.toml: no simulated domain ([[domain]]): nothing to simulate");
    assert_error(d, &["nets", "build", "rec.toml", "--out", "nets"], 1, "error: rec.toml: no simulated domain ([[domain]]): no net to build");
    assert!(!d.join("ds").exists() && !d.join("nets").exists());
}

#[test]
fn nets_show_on_a_dataset_directory_says_what_it_is() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let dom = d.join("ds/FT-1");
    std::fs::create_dir_all(&dom).unwrap();
    ctsdg_sim::dataset::write_domain(&dom, &ctsdg_sim::nn::synthetic::synthetic_domain("FT-1", 0, 4, 1)).unwrap();
    std::fs::write(dom.join("domain.json"), "{}").unwrap();
    assert_error(d, &["nets", "show", "ds/FT-1"], 1, "error: ds/FT-1: a dataset domain directory (simulate's output), not a built net");
}

#[test]
fn stream_durations_beyond_the_demand_and_counts_beyond_usize_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::copy(common::scenario("paper.toml"), d.join("p.toml")).unwrap();
    // 1e12 s ran (practically) forever on an empty network after the demand ended.
    assert_error(d, &["stream", "p.toml", "--constant", "pass", "--duration", "1e12", "--out", "st", "--nets", "nets"], 1, "error: --duration 1000000000000 s is beyond preset 'quick''s time_limit_s");
    assert!(!d.join("st").exists() && !d.join("nets").exists());
    assert_error(d, &["train", "--data", "ds", "--source", "A", "--epochs", "99999999999999999999", "--out", "m"], 2, "error: invalid value '99999999999999999999' for '--epochs <EPOCHS>': 99999999999999999999 is too large");
    assert_error(d, &["train", "--data", "ds", "--source", "A", "--seed", "-1", "--out", "m"], 2, "error: invalid value '-1' for '--seed <SEED>'");
}
