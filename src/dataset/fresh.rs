//! Freshness of dataset directories: whether a domain's directory already holds a run
//! of exactly this domain and extraction preset (then it is reused, not simulated
//! again), and whether simulating into a directory would overwrite another preset's or
//! suite's data (refused unless forced).
use super::DatasetError;
use crate::scenario::{Domain, Preset, Suite};
use std::path::Path;

/// Whether `data_dir/<domain>` holds a dataset of exactly this domain and preset.
pub fn is_current(data_dir: &Path, suite: &Suite, d: &Domain, preset_name: &str, preset: &Preset) -> bool {
    let dir = data_dir.join(&d.name);
    if !dir.join(crate::dataset::INTERACTIONS_CSV).is_file() || !dir.join(crate::dataset::WINDOWS_CSV).is_file() {
        return false;
    }
    match super::load_record(&dir) {
        Ok(r) => r.suite == suite.name && r.domain == *d && r.preset_name == preset_name && r.preset == *preset,
        Err(_) => false,
    }
}

/// Domains of `domains` whose directory in `data_dir` already holds a dataset made
/// with another extraction preset or by another suite, with what it holds
/// (`preset 'full' of suite 'paper'`). Simulating them would overwrite that data.
pub fn foreign_datasets(data_dir: &Path, suite: &str, domains: &[&str], preset_name: &str) -> Vec<(String, String)> {
    domains
        .iter()
        .filter_map(|d| {
            let r = super::load_record(&data_dir.join(d)).ok()?;
            (r.preset_name != preset_name || r.suite != suite).then(|| (d.to_string(), format!("preset '{}' of suite '{}'", r.preset_name, r.suite)))
        })
        .collect()
}

/// Refuses (unless `force`) to simulate into a dataset directory that holds another
/// preset's or suite's data for any of `domains`.
pub fn check_not_foreign(data_dir: &Path, suite: &str, domains: &[&str], preset_name: &str, force: bool) -> Result<(), DatasetError> {
    let foreign = foreign_datasets(data_dir, suite, domains, preset_name);
    if force || foreign.is_empty() {
        return Ok(());
    }
    Err(DatasetError::Foreign {
        dir: data_dir.to_path_buf(),
        wanted: format!("preset '{preset_name}' of suite '{suite}'"),
        found: foreign.iter().map(|(d, what)| format!("{d}: {what}")).collect::<Vec<_>>().join(", "),
    })
}
