//! The recorded domain a calibration fits: its windows, and from its `domain.json`
//! (the provenance `import interaction` or `simulate` writes) the extraction settings
//! it was cut with and the classes it found before balancing.
use super::CalibrateError;
use crate::extract::ExtractConfig;
use crate::sample::Sample;
use std::path::{Path, PathBuf};

/// A recorded (or any dataset) domain as a calibration target.
#[derive(Debug, Clone)]
pub struct Target {
    pub dir: PathBuf,
    pub samples: Vec<Sample>,
    /// The extraction settings its windows were cut with (every evaluation uses them).
    pub extraction: ExtractConfig,
    /// Accepted pairs per class before balancing: [yield, pass].
    pub found: [u64; 2],
    /// What made it: `interaction` (an import), or `simulated (suite S, domain D)`.
    pub source: String,
    /// SHA-256 of its `interactions.csv` and `windows.csv`.
    pub fingerprint: String,
}

/// Share of pass among the pairs found before balancing.
pub fn pass_share(found: [u64; 2]) -> f64 {
    let n = found[0] + found[1];
    if n == 0 { f64::NAN } else { found[1] as f64 / n as f64 }
}

/// Reads the target domain `dir`. Errors: not a dataset domain, no `domain.json`, a
/// `domain.json` without the extraction settings or the counts.
pub fn read(dir: &Path) -> Result<Target, CalibrateError> {
    let rec = |msg: String| CalibrateError::Recorded { path: dir.to_path_buf(), msg };
    // The provenance first: without it the directory cannot be a target at all.
    if dir.is_dir() && !dir.join(crate::netgen::DOMAIN_JSON).is_file() {
        return Err(rec(format!(
            "has no {}: a calibration target needs its provenance (the extraction settings its windows were cut with and the classes found before balancing); import the recorded domain with `ctsdg-sim import interaction --zone ...` (or simulate it), which writes it",
            crate::netgen::DOMAIN_JSON
        )));
    }
    let samples = crate::dataset::compare::read(dir).map_err(|e| rec(e.to_string().trim_start_matches(&format!("{}: ", dir.display())).to_string()))?;
    let json = dir.join(crate::netgen::DOMAIN_JSON);
    let text = std::fs::read_to_string(&json).map_err(|e| CalibrateError::Io { path: json.clone(), msg: e.to_string() })?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| CalibrateError::Recorded { path: json.clone(), msg: format!("not JSON: {e}") })?;
    let field = |name: &str| v.get(name).cloned().ok_or_else(|| CalibrateError::Recorded { path: json.clone(), msg: format!("has no field `{name}` (not a dataset domain's provenance)") });
    let extraction: ExtractConfig = serde_json::from_value(field("extraction")?).map_err(|e| CalibrateError::Recorded { path: json.clone(), msg: format!("field `extraction`: {e}") })?;
    let found: [u64; 2] = serde_json::from_value(field("counts")?.get("found").cloned().unwrap_or_default()).map_err(|e| CalibrateError::Recorded { path: json.clone(), msg: format!("field `counts.found`: {e}") })?;
    let source = match v.get("source").and_then(|s| s.as_str()) {
        Some(s) => s.to_string(),
        None => format!("simulated (suite {}, domain {})", v.get("suite").and_then(|s| s.as_str()).unwrap_or("?"), v.pointer("/domain/name").and_then(|s| s.as_str()).unwrap_or("?")),
    };
    let fingerprint = crate::bench::data::fingerprint(dir).map_err(|e| rec(e.to_string()))?;
    Ok(Target { dir: dir.to_path_buf(), samples, extraction, found, source, fingerprint })
}
