//! A missing Python environment, or one without libsumo, is one line naming the fix.
use crate::common;

fn run(venv: &std::path::Path, args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(common::bin()).env("CTSDG_VENV", venv).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn missing_environment_is_one_line_with_the_fix() {
    let tmp = tempfile::tempdir().unwrap();
    let (ok, _, err) = run(&tmp.path().join("nope"), &["nets", "build", common::scenario("paper.toml").to_str().unwrap(), "--out", tmp.path().join("n").to_str().unwrap()]);
    assert!(!ok);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("Python environment not found") && err.contains("make venv"), "{err}");
}

#[test]
fn environment_without_libsumo_is_reported_with_the_fix() {
    let tmp = tempfile::tempdir().unwrap();
    // A venv with SUMO's binaries but no libsumo package.
    let env = common::env();
    let fake = tmp.path().join("venv");
    let site = fake.join("lib/python3.11/site-packages");
    std::fs::create_dir_all(&site).unwrap();
    std::os::unix::fs::symlink(&env.sumo_home, site.join("sumo")).unwrap();
    let nets = tmp.path().join("nets");
    let (ok, out, err) = run(&fake, &["simulate", common::scenario("paper.toml").to_str().unwrap(), "--domain", "ZS", "--out", tmp.path().join("ds").to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    assert!(!ok);
    let all = format!("{out}{err}");
    assert!(all.contains("cannot import libsumo") && all.contains("make venv"), "{all}");
}
