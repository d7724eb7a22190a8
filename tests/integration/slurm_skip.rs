//! `make test` passes for a user without root or without Slurm: the cluster test
//! (scripts/slurm_cluster_test.sh) then prints one loud line and exits 0, and
//! CTSDG_REQUIRE_SLURM=1 (what .ci/run sets) turns that skip into a failure. The real
//! cluster run is not started here: every case below stops before any daemon.
use crate::common;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A directory holding only what the script needs before it decides to skip (bash,
/// timeout, id, dirname, realpath): no sbatch, slurmctld or apt-get.
fn bare_path(dir: &Path) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    for tool in ["bash", "timeout", "id", "dirname", "env", "realpath"] {
        let found = ["/usr/bin", "/bin"].iter().map(|d| Path::new(d).join(tool)).find(|p| p.is_file()).unwrap_or_else(|| panic!("no {tool} in /usr/bin or /bin"));
        std::os::unix::fs::symlink(found, bin.join(tool)).unwrap();
    }
    bin
}

/// The script copied into `dir` (world-readable, so that another user can run it).
fn script_copy(dir: &Path) -> PathBuf {
    let scripts = dir.join("scripts");
    std::fs::create_dir_all(&scripts).unwrap();
    let p = scripts.join("slurm_cluster_test.sh");
    std::fs::copy(common::root().join("scripts/slurm_cluster_test.sh"), &p).unwrap();
    for d in [dir, scripts.as_path()] {
        std::fs::set_permissions(d, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

fn run(mut c: Command) -> (i32, String) {
    let o = c.output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned() + &String::from_utf8_lossy(&o.stdout))
}

fn script_cmd(script: &Path, path: &Path, require: bool) -> Command {
    let mut c = Command::new(path.join("bash"));
    c.arg(script).arg(common::bin()).env_clear().env("PATH", path);
    if require {
        c.env("CTSDG_REQUIRE_SLURM", "1");
    }
    c
}

#[test]
fn without_slurm_the_cluster_test_skips_loudly_and_ci_turns_the_skip_into_a_failure() {
    let tmp = tempfile::tempdir().unwrap();
    let path = bare_path(tmp.path());
    let script = script_copy(tmp.path());
    let root = unsafe { libc::geteuid() } == 0;
    let why = if root { "Slurm is not installed (no slurmctld slurmd sbatch squeue scancel munged on PATH)" } else { "not running as root" };

    // Without the variable: exit 0 and exactly one line, the loud one.
    let (rc, text) = run(script_cmd(&script, &path, false));
    assert_eq!(rc, 0, "{text}");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "one line, got:\n{text}");
    assert!(lines[0].starts_with(&format!("Slurm cluster test skipped: {why}")), "{text}");
    assert!(lines[0].ends_with("; run as root or install slurm"), "{text}");

    // With CTSDG_REQUIRE_SLURM=1 (CI): a failure, never a skip. As root the script would
    // install Slurm, and says that it cannot (no apt-get on this PATH).
    let (rc, text) = run(script_cmd(&script, &path, true));
    assert_eq!(rc, 1, "{text}");
    assert!(!text.contains("skipped"), "{text}");
    let want = if root { "slurm test: FAILED: Slurm is not installed (no slurmctld slurmd sbatch squeue scancel munged on PATH) and there is no apt-get to install it" } else { "slurm test: FAILED: not running as root" };
    assert!(text.contains(want), "expected '{want}' in:\n{text}");

    // As root, the other reason: the same script run by a user without root.
    if root && Path::new("/usr/bin/setpriv").is_file() {
        let as_nobody = |require: bool| {
            let mut c = Command::new("/usr/bin/setpriv");
            c.args(["--reuid=65534", "--regid=65534", "--clear-groups"]).arg(path.join("bash")).arg(&script).arg(common::bin()).env_clear().env("PATH", &path);
            if require {
                c.env("CTSDG_REQUIRE_SLURM", "1");
            }
            run(c)
        };
        let (rc, text) = as_nobody(false);
        assert_eq!(rc, 0, "{text}");
        assert_eq!(text.trim_end(), "Slurm cluster test skipped: not running as root (uid 65534; slurmd runs the jobs as root here); run as root or install slurm");
        let (rc, text) = as_nobody(true);
        assert_eq!(rc, 1, "{text}");
        assert!(text.contains("slurm test: FAILED: not running as root (uid 65534"), "{text}");
    }

    // .ci/run sets the variable; the Makefile's test-slurm target too.
    let ci = std::fs::read_to_string(common::root().join(".ci/run")).unwrap();
    assert!(ci.lines().any(|l| l.trim() == "export CTSDG_REQUIRE_SLURM=1"), ".ci/run must set CTSDG_REQUIRE_SLURM=1:\n{ci}");
    let mk = std::fs::read_to_string(common::root().join("Makefile")).unwrap();
    assert!(mk.contains("CTSDG_REQUIRE_SLURM=1 scripts/slurm_cluster_test.sh"), "make test-slurm requires the real test");
}
