//! `domain.json` of a dataset directory: what produced the dataset (suite, domain,
//! extraction preset, SUMO seed and version) and what the run found (counts, why it
//! stopped, the lateral spread, the geometry).
use super::DatasetError;
use crate::sample::LateralSpread;
use crate::extract::{Counts, ExtractConfig};
use crate::netxml::Geometry;
use crate::scenario::{Domain, Preset};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `domain.json` of a dataset directory: what produced it and what was found.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DatasetRecord {
    pub suite: String,
    pub domain: Domain,
    pub preset_name: String,
    pub preset: Preset,
    pub extraction: ExtractConfig,
    /// SUMO's `--seed` (also in `sim.sumocfg`).
    pub sumo_seed: u32,
    pub sumo_version: String,
    pub samples_per_class: usize,
    /// Simulated time at which the run stopped, seconds.
    pub simulated_s: f64,
    /// Why it stopped: "complete" (both classes full), "time_limit" or "demand_exhausted".
    pub stopped: String,
    pub counts: Counts,
    /// Spread of the kept samples' lateral offsets d_A, d_B (all window steps), metres.
    #[serde(default)]
    pub lateral: LateralSpread,
    /// Conflict point and reference paths (as in the net's domain.json).
    pub geometry: Geometry,
}

/// Loads a dataset directory's `domain.json`.
pub fn load_record(dir: &Path) -> Result<DatasetRecord, DatasetError> {
    let path = dir.join(crate::netgen::DOMAIN_JSON);
    let text = std::fs::read_to_string(&path).map_err(|cause| DatasetError::Io { path: path.clone(), cause })?;
    serde_json::from_str(&text).map_err(|e| DatasetError::Json { path, msg: e.to_string() })
}
