//! One run per output directory: `bench` and `simulate` hold a lock on the directory
//! they write (a POSIX record lock, `fcntl(F_SETLK)`, on the empty file
//! [`LOCK_FILE`] in it) for as long as they run. A second run on the same directory is
//! refused with the first one's pid and command line, as cargo names the holder of its
//! build lock. The kernel releases the lock when its process ends in any way (SIGKILL
//! included), so a lock left by a killed run is simply taken over; the file itself
//! stays (empty, the same bytes for every run), so removing it cannot race with a run
//! that is opening it.
//!
//! Record locks belong to the process, and closing any descriptor of the file drops
//! them; so one process keeps one descriptor per directory ([`lock_dir`] of a
//! directory it already holds only counts up).
use std::collections::HashMap;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The lock file in a locked directory.
pub const LOCK_FILE: &str = ".ctsdg-sim.lock";

#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("{}: {msg}", .path.display())]
    Io { path: PathBuf, msg: String },
    #[error("{} is in use by another ctsdg-sim run (pid {pid}: {command}); wait for it to finish, or stop it (kill -INT {pid}), then run this command again", .dir.display())]
    InUse { dir: PathBuf, pid: i32, command: String },
}

/// Held locks of this process: canonical directory -> (open lock file, holders).
static HELD: Mutex<Option<HashMap<PathBuf, (std::fs::File, usize)>>> = Mutex::new(None);

/// A held directory lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct DirLock {
    key: PathBuf,
}

impl Drop for DirLock {
    fn drop(&mut self) {
        let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
        let map = held.get_or_insert_with(HashMap::new);
        if let Some((_, n)) = map.get_mut(&self.key) {
            *n -= 1;
            if *n == 0 {
                map.remove(&self.key); // closing the file releases the lock
            }
        }
    }
}

fn lock_struct(kind: libc::c_int) -> libc::flock {
    // SAFETY: flock is plain data; all-zero is a valid value (whole file from 0).
    let mut fl: libc::flock = unsafe { std::mem::zeroed() };
    fl.l_type = kind as libc::c_short;
    fl.l_whence = libc::SEEK_SET as libc::c_short;
    fl
}

/// The command line of process `pid`, or `?` when it cannot be read.
fn command_of(pid: i32) -> String {
    match std::fs::read(format!("/proc/{pid}/cmdline")) {
        Ok(b) if !b.is_empty() => b.split(|&c| c == 0).filter(|a| !a.is_empty()).map(|a| String::from_utf8_lossy(a).into_owned()).collect::<Vec<_>>().join(" "),
        _ => "?".to_string(),
    }
}

/// Locks `dir` (created if missing) for this run, or says which run holds it.
pub fn lock_dir(dir: &Path) -> Result<DirLock, LockError> {
    let io = |path: &Path, e: std::io::Error| LockError::Io { path: path.to_path_buf(), msg: e.to_string() };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let key = std::fs::canonicalize(dir).map_err(|e| io(dir, e))?;
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    let map = held.get_or_insert_with(HashMap::new);
    if let Some((_, n)) = map.get_mut(&key) {
        *n += 1;
        return Ok(DirLock { key });
    }
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path).map_err(|e| io(&path, e))?;
    loop {
        let fl = lock_struct(libc::F_WRLCK);
        // SAFETY: a valid descriptor and a valid flock struct.
        if unsafe { libc::fcntl(file.as_raw_fd(), libc::F_SETLK, &fl) } == 0 {
            break;
        }
        let e = std::io::Error::last_os_error();
        if !matches!(e.raw_os_error(), Some(libc::EACCES) | Some(libc::EAGAIN)) {
            return Err(io(&path, e));
        }
        let mut q = lock_struct(libc::F_WRLCK);
        // SAFETY: as above; F_GETLK fills in the holder.
        if unsafe { libc::fcntl(file.as_raw_fd(), libc::F_GETLK, &mut q) } != 0 {
            return Err(io(&path, std::io::Error::last_os_error()));
        }
        if q.l_type == libc::F_UNLCK as libc::c_short {
            continue; // released in between: try again
        }
        return Err(LockError::InUse { dir: dir.to_path_buf(), pid: q.l_pid, command: command_of(q.l_pid) });
    }
    map.insert(key.clone(), (file, 1));
    Ok(DirLock { key })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_is_locked_once_per_process_and_released_on_drop() {
        let tmp = tempfile::tempdir().unwrap();
        let a = lock_dir(tmp.path()).unwrap();
        // The same process may take it again (counted), and a drop of one keeps it.
        let b = lock_dir(&tmp.path().join(".")).unwrap();
        drop(b);
        assert!(HELD.lock().unwrap().as_ref().unwrap().contains_key(&std::fs::canonicalize(tmp.path()).unwrap()));
        drop(a);
        assert!(!HELD.lock().unwrap().as_ref().unwrap().contains_key(&std::fs::canonicalize(tmp.path()).unwrap()));
        assert_eq!(std::fs::read(tmp.path().join(LOCK_FILE)).unwrap(), b"", "the lock file stays empty");
    }
}
