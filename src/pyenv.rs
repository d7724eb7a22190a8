//! The project's pinned Python environment (`.venv`, made by `make venv`): where SUMO's
//! binaries, `SUMO_HOME` and libsumo live, and the embedded interpreter's set-up
//! (venv site-packages on `sys.path`). Every SUMO process and the pyo3 bridge find
//! SUMO through [`SumoEnv`].
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The command that (re)creates the environment; quoted in every error.
pub const FIX: &str = "make venv";

#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("Python environment not found at {0} (set CTSDG_VENV or run `{FIX}` in the project directory)")]
    Missing(PathBuf),
    #[error("SUMO not found in {0}: the eclipse-sumo package is missing (run `{FIX}`)")]
    NoSumo(PathBuf),
    #[error("cannot import libsumo in the embedded Python: {0} (run `{FIX}`)")]
    NoLibsumo(String),
}

/// Locations of the venv and SUMO.
#[derive(Debug, Clone)]
pub struct SumoEnv {
    pub venv: PathBuf,
    pub site_packages: PathBuf,
    /// `site-packages/sumo`; exported as `SUMO_HOME` for every SUMO process.
    pub sumo_home: PathBuf,
}

impl SumoEnv {
    /// Finds the environment: `$CTSDG_VENV`, else `.venv` in the current directory or
    /// any parent, else the `.venv` of the source tree this binary was built from.
    pub fn discover() -> Result<SumoEnv, EnvError> {
        static CACHE: OnceLock<Result<SumoEnv, String>> = OnceLock::new();
        let r = CACHE.get_or_init(|| Self::find().map_err(|e| e.to_string()));
        match r {
            Ok(e) => Ok(e.clone()),
            Err(_) => Self::find(),
        }
    }

    /// Exports `SUMO_HOME` for this process (libsumo's C++ code reads it with
    /// `getenv`). The binary calls this first thing in `main`, before any thread starts,
    /// because `set_var` is unsound while another thread may read the environment;
    /// later calls (and [`crate::sim::libsumo`]'s import) find it set and change nothing.
    pub fn export_sumo_home(&self) {
        if std::env::var_os("SUMO_HOME").as_deref() != Some(self.sumo_home.as_os_str()) {
            // SAFETY: see above; only reached before threads start in the binary, or
            // in a library user that did not export it itself.
            unsafe { std::env::set_var("SUMO_HOME", &self.sumo_home) };
        }
    }

    fn find() -> Result<SumoEnv, EnvError> {
        let venv = if let Some(v) = std::env::var_os("CTSDG_VENV") {
            PathBuf::from(v)
        } else {
            let mut cands: Vec<PathBuf> = Vec::new();
            if let Ok(cwd) = std::env::current_dir() {
                cands.extend(cwd.ancestors().map(|a| a.join(".venv")));
            }
            cands.push(Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv"));
            cands
                .iter()
                .find(|c| c.join("lib").is_dir() && Self::site_packages_of(c).is_some())
                .cloned()
                .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv"))
        };
        let site_packages = Self::site_packages_of(&venv).ok_or_else(|| EnvError::Missing(venv.clone()))?;
        let sumo_home = site_packages.join("sumo");
        if !sumo_home.join("bin").join("netconvert").is_file() {
            return Err(EnvError::NoSumo(sumo_home));
        }
        Ok(SumoEnv { venv, site_packages, sumo_home })
    }

    fn site_packages_of(venv: &Path) -> Option<PathBuf> {
        let lib = venv.join("lib");
        let rd = std::fs::read_dir(&lib).ok()?;
        rd.filter_map(|e| e.ok())
            .map(|e| e.path().join("site-packages"))
            .find(|p| p.is_dir())
    }

    /// Path of one of SUMO's binaries (`sumo`, `netconvert`, ...): the real executable
    /// in `$SUMO_HOME/bin`, not the venv's Python wrapper.
    pub fn bin(&self, name: &str) -> PathBuf {
        self.sumo_home.join("bin").join(name)
    }

    /// A `Command` for one of SUMO's binaries with `SUMO_HOME` set.
    pub fn command(&self, name: &str) -> std::process::Command {
        let mut c = std::process::Command::new(self.bin(name));
        c.env("SUMO_HOME", &self.sumo_home);
        c
    }

    /// SUMO's version string as `sumo --version` prints it (e.g. "1.28.0").
    pub fn sumo_version(&self) -> String {
        static V: OnceLock<String> = OnceLock::new();
        V.get_or_init(|| {
            let out = self.command("sumo").arg("--version").output();
            out.ok()
                .and_then(|o| String::from_utf8(o.stdout).ok())
                .and_then(|s| s.lines().next().map(|l| l.trim().to_string()))
                .and_then(|l| l.split_whitespace().find(|w| w.chars().next().is_some_and(|c| c.is_ascii_digit())).map(str::to_string))
                .unwrap_or_else(|| "unknown".into())
        })
        .clone()
    }
}
