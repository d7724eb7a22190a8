//! Small shared helpers: atomic file writes and stable seeds derived from names.
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, then a
/// rename, so a killed run never leaves a half-written file. The file gets the mode a
/// plain `File::create` gives (0666 less the umask: 0644 usually), not the temporary
/// file's private 0600.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let mut tmp = tempfile::Builder::new().permissions(mode(0o666)).tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// A hidden temporary directory `<prefix>XXXXXX` in `parent`, to be renamed into place
/// when complete, with the mode `create_dir` gives (0777 less the umask: 0755
/// usually), not the temporary directory's private 0700.
pub fn temp_dir_in(parent: &Path, prefix: &str) -> std::io::Result<tempfile::TempDir> {
    tempfile::Builder::new().prefix(prefix).permissions(mode(0o777)).tempdir_in(parent)
}

#[cfg(unix)]
fn mode(m: u32) -> std::fs::Permissions {
    std::os::unix::fs::PermissionsExt::from_mode(m)
}

/// Swaps the finished temporary directory `tmp` into place at `dir` (removing what was
/// there), so readers see either the old directory or the complete new one.
pub fn replace_dir(tmp: tempfile::TempDir, dir: &Path) -> std::io::Result<()> {
    let tmp_path = tmp.keep();
    if dir.exists() {
        std::fs::remove_dir_all(dir)?;
    }
    std::fs::rename(&tmp_path, dir)
}

/// A 64-bit seed derived from a parent seed and a name (SHA-256), so adding a domain
/// or a job never changes the seeds of the others.
pub fn derive_seed(parent: u64, name: &str) -> u64 {
    let mut h = Sha256::new();
    h.update(parent.to_le_bytes());
    h.update(name.as_bytes());
    let d = h.finalize();
    u64::from_le_bytes(d[..8].try_into().unwrap())
}

/// Hex SHA-256 of a byte string (job keys, content checks).
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Median of a non-empty sample (mean of the middle two for an even count).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 { s[n / 2] } else { (s[n / 2 - 1] + s[n / 2]) / 2.0 }
}

/// `target` as a path relative to the directory `base` (`../datasets/x`), both resolved
/// through the file system first; `None` when either does not exist. Committed outputs
/// store such paths, never the absolute path of the machine that made them.
pub fn relative_path(target: &Path, base: &Path) -> Option<std::path::PathBuf> {
    let (t, b) = (std::fs::canonicalize(target).ok()?, std::fs::canonicalize(base).ok()?);
    let common = t.components().zip(b.components()).take_while(|(x, y)| x == y).count();
    let mut out = std::path::PathBuf::new();
    for _ in b.components().skip(common) {
        out.push("..");
    }
    for c in t.components().skip(common) {
        out.push(c);
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    Some(out)
}

#[cfg(test)]
mod relative_path_tests {
    use super::relative_path;
    use std::path::Path;

    #[test]
    fn relative_path_walks_up_then_down() {
        let t = tempfile::tempdir().unwrap();
        for d in ["results/paper-quick", "results/datasets/paper-quick"] {
            std::fs::create_dir_all(t.path().join(d)).unwrap();
        }
        let r = |a: &str, b: &str| relative_path(&t.path().join(a), &t.path().join(b)).unwrap();
        assert_eq!(r("results/datasets/paper-quick", "results/paper-quick"), Path::new("../datasets/paper-quick"));
        assert_eq!(r("results/paper-quick", "results"), Path::new("paper-quick"));
        assert_eq!(r("results", "results"), Path::new("."));
        assert!(relative_path(&t.path().join("missing"), t.path()).is_none());
    }
}

/// CPU time of this process so far, seconds (user + system, all threads).
pub fn process_cpu_s() -> f64 {
    cpu_clock_s(libc::CLOCK_PROCESS_CPUTIME_ID)
}

/// CPU time of the calling thread so far, seconds (user + system).
pub fn thread_cpu_s() -> f64 {
    cpu_clock_s(libc::CLOCK_THREAD_CPUTIME_ID)
}

fn cpu_clock_s(clock: libc::clockid_t) -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant libc defines.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
