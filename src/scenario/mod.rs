//! Scenario files: a TOML suite of driving domains, parsed with serde and validated
//! into typed [`Domain`]s (SI units inside). Bad input is one [`ScenarioError`] naming
//! the file, the domain and the field.
//!
//! Layout of a file (see `scenarios/paper.toml` and the README for every field):
//! `[suite]` (name, seed), `[[domain]]` tables, and `[[sweep]]` tables that expand a
//! `base` domain over a list or range of values of one field; `[[recorded]]` tables
//! (`name`, `dataset` relative to the file, optional `description`) name recorded
//! dataset domains that benchmark splits may use next to the simulated ones.
pub mod backend;
mod drivers;
mod sweep;

pub use drivers::{DriverParam, DriverPopulation, Dist, Drawn, DRIVER_PARAMS, LAT_ALIGNMENT_KEYWORDS};

pub use crate::topology::Rule;
pub use crate::validate::{check_range, FieldError};

use crate::topology::{TopologyParams, TopologySpec};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One clear error: file, domain (if any), field, message.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {}{field}: {msg}", place(domain))]
pub struct ScenarioError {
    pub file: PathBuf,
    pub domain: Option<String>,
    pub field: String,
    pub msg: String,
}

/// Prefix of an error's item: `domain NAME: `, or a `[[recorded]] ...` entry as it is.
fn place(domain: &Option<String>) -> String {
    match domain {
        Some(d) if d.starts_with(RECORDED_ENTRY) => format!("{d}: "),
        Some(d) => format!("domain {d}: "),
        None => String::new(),
    }
}

/// How errors name a `[[recorded]]` entry: `[[recorded]] NAME` (or `#N` without a name).
pub const RECORDED_ENTRY: &str = "[[recorded]]";

/// The item of an error about the `[[recorded]]` entry `name`.
pub fn recorded_item(name: &str) -> String {
    format!("{RECORDED_ENTRY} {name}")
}

/// A recorded dataset domain named in a suite (`[[recorded]]`): a directory in the
/// dataset layout (`interactions.csv`, `windows.csv`, e.g. made by `ctsdg-sim import
/// interaction`), read as it is and never simulated; or raw INTERACTION inputs
/// ([`RecordedInputs`]) that `bench` imports itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedDomain {
    pub name: String,
    /// The domain directory, resolved against the suite file's directory (empty for an
    /// entry with raw inputs: `bench` imports those into its data directory).
    pub dataset: PathBuf,
    /// `dataset` as written in the suite file.
    pub dataset_as_written: String,
    pub description: Option<String>,
    /// Raw INTERACTION inputs to import instead of a dataset directory.
    #[serde(default)]
    pub raw: Option<RecordedInputs>,
}

/// The raw inputs of a `[[recorded]]` entry: `tracks` (files or directories), `map`
/// (a lanelet2 file) and `zone` (as `import interaction --zone` takes one: an id such
/// as `Z04`, a movement pair `Z04:A1B2`, or `auto:1`), imported by `bench` at the
/// suite's extraction settings with the entry's overrides (`[recorded.extraction]`:
/// any key of an `[extraction.NAME]` table's extraction settings), `samples_per_class`
/// and `balance` as `import interaction` takes them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedInputs {
    /// Resolved against the suite file's directory.
    pub tracks: Vec<PathBuf>,
    pub map: PathBuf,
    pub zone: String,
    /// Extraction settings overriding the preset's, by key (`trigger_tta_s`, ...; a
    /// sweep can vary them).
    pub extraction: BTreeMap<String, f64>,
    /// Samples kept per class (default: the preset's `samples_per_class`).
    pub samples_per_class: Option<usize>,
    /// How the zone's classes are balanced (`balance = "min"`; default `none`).
    pub balance: crate::extract::settings::Balance,
}

impl RecordedDomain {
    /// The extraction settings of a raw entry under `preset`: the preset's, with the
    /// entry's overrides applied.
    pub fn extract_config(&self, preset: &Preset) -> crate::extract::ExtractConfig {
        let c = preset.extract_config();
        match &self.raw {
            // The keys were checked when the suite was read.
            Some(r) => crate::extract::settings::with_overrides(&c, &r.extraction).unwrap_or(c),
            None => c,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RecordedSpec {
    name: String,
    dataset: Option<String>,
    description: Option<String>,
    tracks: Option<toml::Value>,
    map: Option<String>,
    zone: Option<String>,
    #[serde(default)]
    extraction: BTreeMap<String, f64>,
    samples_per_class: Option<usize>,
    balance: Option<String>,
}

/// Speed with an explicit unit, written `"25 mph"`, `"40 km/h"` or `"11 m/s"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Speed {
    pub value: f64,
    pub unit: SpeedUnit,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SpeedUnit {
    Mph,
    Kmh,
    Mps,
}

impl Speed {
    pub fn mps(&self) -> f64 {
        match self.unit {
            SpeedUnit::Mph => self.value * 0.44704,
            SpeedUnit::Kmh => self.value / 3.6,
            SpeedUnit::Mps => self.value,
        }
    }
}

impl TryFrom<String> for Speed {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        let t = s.trim();
        // The number ends at a space, or where the unit's letters begin ("70km/h").
        let split = t.find(char::is_whitespace).or_else(|| t.find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+'))));
        let (num, unit) = split.filter(|&i| i > 0).map(|i| t.split_at(i)).ok_or_else(|| {
            format!("speed '{s}' needs a unit: write e.g. \"25 mph\", \"40 km/h\" or \"11 m/s\"")
        })?;
        let value: f64 = num.trim().parse().map_err(|_| format!("speed '{s}': '{num}' is not a number"))?;
        let unit = match unit.trim() {
            "mph" => SpeedUnit::Mph,
            "km/h" | "kmh" | "kph" => SpeedUnit::Kmh,
            "m/s" | "mps" => SpeedUnit::Mps,
            u => return Err(format!("speed '{s}': unknown unit '{u}' (use mph, km/h or m/s)")),
        };
        Ok(Speed { value, unit })
    }
}

impl From<Speed> for String {
    fn from(s: Speed) -> String {
        let u = match s.unit {
            SpeedUnit::Mph => "mph",
            SpeedUnit::Kmh => "km/h",
            SpeedUnit::Mps => "m/s",
        };
        format!("{} {u}", s.value)
    }
}

/// The two interacting reference paths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathsSpec {
    /// Angle between the two paths where they meet, degrees (see `topology`).
    pub intersect_angle_deg: f64,
    /// Length of each path's approach up to the conflict point, metres.
    pub length_m: f64,
}

/// Traffic demand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Demand {
    /// Mean arrivals per hour on each approach (Poisson).
    pub veh_per_hour: f64,
    /// Share of each approach's vehicles per turn, in the topology's turn order
    /// (roundabout: 1st, 2nd, ... exit; crossing: right, straight, left). Sums to 1.
    #[serde(default)]
    pub turn_shares: Option<Vec<f64>>,
}

/// Per-domain extraction settings that override the preset's (a sweep can vary them,
/// e.g. `vary = "extraction.trigger_tta_s"`: the prediction horizon as a factor).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtractionOverride {
    /// The window ends when the earlier vehicle's TTA falls to this, seconds (default:
    /// the preset's `trigger_tta_s`, 2.0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trigger_tta_s: Option<f64>,
}

impl ExtractionOverride {
    pub fn is_empty(&self) -> bool {
        self.trigger_tta_s.is_none()
    }
}

/// A domain as written in the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    pub name: String,
    #[serde(default)]
    pub description: Option<String>,
    pub topology: TopologySpec,
    pub paths: PathsSpec,
    pub speed_limit: Speed,
    pub rule: Rule,
    pub drivers: DriverPopulation,
    pub demand: Demand,
    /// Simulated duration of the network's sumocfg, seconds.
    pub duration_s: f64,
    /// Seed of this domain (default: derived from the suite seed and the name).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Balanced samples wanted per class when simulating (default: the preset's).
    #[serde(default)]
    pub samples_per_class: Option<usize>,
    /// Extraction settings overriding the preset's for this domain.
    #[serde(default)]
    pub extraction: ExtractionOverride,
    /// Simulator running the domain: `"sumo"` (default) or `"highway-env"`.
    #[serde(default)]
    pub backend: crate::sim::BackendKind,
}

/// A validated domain (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    pub name: String,
    pub description: Option<String>,
    pub topology: TopologySpec,
    pub intersect_angle_deg: f64,
    pub path_length_m: f64,
    pub speed_limit: Speed,
    pub speed_limit_mps: f64,
    pub rule: Rule,
    pub drivers: DriverPopulation,
    pub demand: Demand,
    pub duration_s: f64,
    pub seed: u64,
    /// Overrides the extraction preset's `samples_per_class` for this domain.
    pub samples_per_class: Option<usize>,
    /// Overrides of the preset's extraction settings (absent when there are none, so
    /// the records of domains without overrides are unchanged).
    #[serde(default, skip_serializing_if = "ExtractionOverride::is_empty")]
    pub extraction: ExtractionOverride,
    /// Simulator running the domain (absent from records when it is SUMO, so SUMO
    /// domains' records are unchanged).
    #[serde(default, skip_serializing_if = "crate::sim::BackendKind::is_sumo")]
    pub backend: crate::sim::BackendKind,
}

impl Domain {
    /// The road parameters its topology builds from.
    pub fn topology_params(&self) -> TopologyParams {
        TopologyParams {
            intersect_angle_deg: self.intersect_angle_deg,
            path_length_m: self.path_length_m,
            speed_limit_mps: self.speed_limit_mps,
            rule: self.rule,
            turn_shares: self.demand.turn_shares.clone(),
        }
    }

    /// The extraction settings of this domain under `preset`: the preset's, with the
    /// domain's overrides applied.
    pub fn extract_config(&self, preset: &Preset) -> crate::extract::ExtractConfig {
        let mut c = preset.extract_config();
        if let Some(t) = self.extraction.trigger_tta_s {
            c.trigger_tta_s = t;
        }
        c
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteHeader {
    name: String,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    description: Option<String>,
}

/// An extraction preset (`[extraction.quick]`, `[extraction.full]`, or any name): how
/// much to simulate, and the extraction settings ([`crate::extract::ExtractConfig`],
/// their keys written in the same table; what the file leaves out is the default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Balanced samples wanted per class and domain.
    pub samples_per_class: usize,
    /// Simulated-time limit per domain, seconds: a run stops there with what it found.
    pub time_limit_s: f64,
    #[serde(flatten)]
    pub extraction: crate::extract::ExtractConfig,
}

impl Preset {
    /// Built-in presets: `quick` (250 per class, at most 2 h simulated) and `full`
    /// (10 000 per class, at most 2 000 000 s simulated).
    pub fn builtin(name: &str) -> Option<Preset> {
        let mk = |n: usize, t: f64| Preset { samples_per_class: n, time_limit_s: t, extraction: Default::default() };
        match name {
            "quick" => Some(mk(250, 7200.0)),
            "full" => Some(mk(10_000, 2_000_000.0)),
            _ => None,
        }
    }

    pub fn extract_config(&self) -> crate::extract::ExtractConfig {
        self.extraction.clone()
    }

    fn validate(&self) -> Result<(), FieldError> {
        if self.samples_per_class == 0 || self.samples_per_class > 10_000_000 {
            return Err(FieldError::new("samples_per_class", format!("must be in [1, 10000000], got {}", self.samples_per_class)));
        }
        check_range("time_limit_s", self.time_limit_s, 10.0, 1e8)?;
        self.extract_config().validate()
    }
}

/// A parsed and validated scenario file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Suite {
    pub name: String,
    pub seed: u64,
    pub description: Option<String>,
    pub file: PathBuf,
    pub domains: Vec<Domain>,
    /// Recorded dataset domains (`[[recorded]]`), file order.
    #[serde(default)]
    pub recorded: Vec<RecordedDomain>,
    /// Extraction presets by name (built-in `quick` and `full`, overridable in the file).
    pub presets: std::collections::BTreeMap<String, Preset>,
    /// The `[benchmark]` table as written, read once with the file; `bench::config`
    /// validates it.
    #[serde(skip)]
    pub benchmark: Option<toml::Value>,
    /// The first `[[sweep]]` table as written (its name pattern and varied field label
    /// the sweep's report).
    #[serde(skip)]
    pub sweep: Option<toml::Value>,
}

impl Suite {
    pub fn domain(&self, name: &str) -> Option<&Domain> {
        self.domains.iter().find(|d| d.name == name)
    }

    /// A recorded domain by name.
    pub fn recorded_domain(&self, name: &str) -> Option<&RecordedDomain> {
        self.recorded.iter().find(|d| d.name == name)
    }

    /// Every domain name: the simulated ones (file order), then the recorded ones.
    pub fn all_domain_names(&self) -> Vec<&str> {
        self.domains.iter().map(|d| d.name.as_str()).chain(self.recorded.iter().map(|r| r.name.as_str())).collect()
    }

    /// A preset by name, with the error listing the ones that exist.
    pub fn preset(&self, name: &str) -> Result<&Preset, ScenarioError> {
        self.presets.get(name).ok_or_else(|| ScenarioError {
            file: self.file.clone(),
            domain: None,
            field: "extraction".into(),
            msg: format!("no preset '{name}' (available: {})", self.presets.keys().cloned().collect::<Vec<_>>().join(", ")),
        })
    }
}

/// The error for a domain without a driver population, with a table to paste (one
/// line, as every error): there is no default population, since the drivers are what
/// tells one domain from another.
const MISSING_DRIVERS: &str = "missing table [domain.drivers] (the driver population): add to the domain's fields e.g. `drivers = { types = 8, sigma = { uniform = [0.3, 0.6] }, tau = { uniform = [1.0, 1.6] }, accel = { uniform = [2.2, 3.0] }, decel = { uniform = [4.0, 5.0] }, speedFactor = { normal = [1.0, 0.08] }, impatience = { uniform = [0.1, 0.6] }, jmTimegapMinor = { uniform = [0.4, 1.6] } }` (8 driver types drawn from these distributions; `drivers = {}` gives 8 identical drivers with SUMO's defaults)";

const TOP_KEYS: &[&str] = &["suite", "domain", "recorded", "sweep", "benchmark", "extraction"];

/// Reads and validates a scenario file.
pub fn load(path: &Path) -> Result<Suite, ScenarioError> {
    let err = |domain: Option<&str>, field: &str, msg: String| ScenarioError {
        file: path.to_path_buf(),
        domain: domain.map(str::to_string),
        field: field.to_string(),
        msg,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(None, "file", e.to_string()))?;
    parse(&text, path)
}

/// Parses scenario text (`file` is used in error messages only).
pub fn parse(text: &str, file: &Path) -> Result<Suite, ScenarioError> {
    let err = |domain: Option<&str>, field: &str, msg: String| ScenarioError {
        file: file.to_path_buf(),
        domain: domain.map(str::to_string),
        field: field.to_string(),
        msg,
    };
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| err(None, "toml", e.message().to_string()))?;
    for k in table.keys() {
        if !TOP_KEYS.contains(&k.as_str()) {
            return Err(err(None, k, format!("unknown top-level key (expected one of: {})", TOP_KEYS.join(", "))));
        }
    }
    let header_v = table.get("suite").cloned().ok_or_else(|| err(None, "suite", "missing [suite] table".into()))?;
    let header: SuiteHeader = de_value(header_v).map_err(|(f, m)| err(None, &format!("suite.{f}"), m))?;

    // Raw domain tables: explicit [[domain]]s, then expanded [[sweep]]s.
    let mut raws: Vec<(String, toml::Value)> = Vec::new();
    if let Some(v) = table.get("domain") {
        let arr = v.as_array().ok_or_else(|| err(None, "domain", "must be an array of tables ([[domain]])".into()))?;
        for (i, d) in arr.iter().enumerate() {
            let name = d
                .get("name")
                .and_then(|n| n.as_str())
                .map(str::to_string)
                .ok_or_else(|| err(Some(&format!("#{}", i + 1)), "name", "missing field `name`".into()))?;
            raws.push((name, d.clone()));
        }
    }
    // A sweep whose base is a recorded entry (it has `tracks` or `dataset`) makes
    // recorded entries.
    let mut recorded_raws: Vec<(String, toml::Value)> = Vec::new();
    if let Some(v) = table.get("recorded") {
        let arr = v.as_array().ok_or_else(|| err(Some(RECORDED_ENTRY), "recorded", "must be an array of tables ([[recorded]])".into()))?;
        for (i, r) in arr.iter().enumerate() {
            let item = match r.get("name").and_then(|n| n.as_str()) {
                Some(n) => recorded_item(n),
                None => format!("{RECORDED_ENTRY} #{}", i + 1),
            };
            recorded_raws.push((item, r.clone()));
        }
    }
    if let Some(v) = table.get("sweep") {
        let arr = v.as_array().ok_or_else(|| err(None, "sweep", "must be an array of tables ([[sweep]])".into()))?;
        for (i, s) in arr.iter().enumerate() {
            let expanded = sweep::expand(s).map_err(|(f, m)| err(Some(&format!("sweep #{}", i + 1)), &f, m))?;
            for (name, member) in expanded {
                if member.get("tracks").is_some() || member.get("dataset").is_some() {
                    recorded_raws.push((recorded_item(&name), member));
                } else {
                    raws.push((name, member));
                }
            }
        }
    }
    let recorded = parse_recorded(&recorded_raws, file)?;
    if raws.is_empty() && recorded.is_empty() {
        return Err(err(None, "domain", "the suite has no domains".into()));
    }
    let mut domains: Vec<Domain> = Vec::new();
    for (name, raw) in raws {
        if domains.iter().any(|d| d.name == name) {
            return Err(err(Some(&name), "name", "duplicate domain name".into()));
        }
        if raw.get("drivers").is_none() {
            return Err(err(Some(&name), "drivers", MISSING_DRIVERS.into()));
        }
        let spec: DomainSpec = de_value(raw).map_err(|(f, m)| err(Some(&name), &f, m))?;
        let d = validate(spec, &header).map_err(|e| err(Some(&name), &e.field, e.msg))?;
        domains.push(d);
    }
    if let Some(r) = recorded.iter().find(|r| domains.iter().any(|d| d.name == r.name)) {
        return Err(err(Some(&recorded_item(&r.name)), "name", format!("'{}' is also the name of a [[domain]]: give the recorded domain another name", r.name)));
    }
    let mut presets: std::collections::BTreeMap<String, Preset> =
        ["quick", "full"].iter().map(|n| (n.to_string(), Preset::builtin(n).unwrap())).collect();
    if let Some(v) = table.get("extraction") {
        let t = v.as_table().ok_or_else(|| err(None, "extraction", "must be a table of presets ([extraction.quick], ...)".into()))?;
        for (name, pv) in t {
            // A preset in the file starts from the built-in one of the same name.
            let mut merged = match Preset::builtin(name) {
                Some(b) => toml::Value::try_from(b).unwrap(),
                None => toml::Value::Table(Default::default()),
            };
            let pt = pv.as_table().ok_or_else(|| err(None, &format!("extraction.{name}"), "must be a table".into()))?;
            let ext_keys = crate::extract::ExtractConfig::keys();
            // Every key of a preset (the built-ins name them all).
            let known: Vec<String> = toml::Value::try_from(Preset::builtin("quick").unwrap()).unwrap().as_table().unwrap().keys().cloned().collect();
            for (k, x) in pt {
                if !known.contains(k) {
                    return Err(err(None, &format!("extraction.{name}.{k}"), format!("unknown field `{k}`, expected one of {}", known.join(", "))));
                }
                merged.as_table_mut().unwrap().insert(k.clone(), x.clone());
            }
            // The extraction settings on their own first, so that an error names its key
            // (read through the flattened preset, serde would lose the path).
            let ext: toml::Table = merged.as_table().unwrap().iter().filter(|(k, _)| ext_keys.contains(k)).map(|(k, v)| (k.clone(), v.clone())).collect();
            de_value::<crate::extract::ExtractConfig>(toml::Value::Table(ext)).map_err(|(f, m)| err(None, &format!("extraction.{name}.{f}"), m))?;
            let p: Preset = de_value(merged).map_err(|(f, m)| err(None, &format!("extraction.{name}.{f}"), m))?;
            p.validate().map_err(|e| err(None, &format!("extraction.{name}.{}", e.field.trim_start_matches("extraction.")), e.msg))?;
            presets.insert(name.clone(), p);
        }
    }
    // Each domain's overrides must fit every preset (e.g. the trigger tolerance must not
    // exceed a domain's trigger_tta_s).
    for d in &domains {
        for (pname, p) in &presets {
            d.extract_config(p)
                .validate()
                .map_err(|e| err(Some(&d.name), &e.field, format!("{} (with preset '{pname}')", e.msg)))?;
        }
    }
    for r in recorded.iter().filter(|r| r.raw.is_some()) {
        for (pname, p) in &presets {
            r.extract_config(p)
                .validate()
                .map_err(|e| err(Some(&recorded_item(&r.name)), &e.field, format!("{} (with preset '{pname}')", e.msg)))?;
        }
    }
    let benchmark = table.get("benchmark").cloned();
    let sweep = table.get("sweep").and_then(|v| v.as_array()).and_then(|a| a.first()).cloned();
    Ok(Suite { name: header.name, seed: header.seed, description: header.description, file: file.to_path_buf(), domains, recorded, presets, benchmark, sweep })
}

/// The `[[recorded]]` tables (and the members of sweeps over a recorded base), each
/// with the item its errors name: name and either a dataset directory or raw inputs
/// (`tracks`, `map`, `zone`; paths relative to the suite file's directory). Only their
/// form is checked here; `bench` reads the directories and imports the raw inputs.
fn parse_recorded(raws: &[(String, toml::Value)], file: &Path) -> Result<Vec<RecordedDomain>, ScenarioError> {
    let err = |item: &str, field: &str, msg: String| ScenarioError { file: file.to_path_buf(), domain: Some(item.to_string()), field: field.to_string(), msg };
    let base = file.parent().unwrap_or(Path::new(""));
    let mut out: Vec<RecordedDomain> = Vec::new();
    for (item, r) in raws {
        let spec: RecordedSpec = de_value(r.clone()).map_err(|(f, m)| err(item, &f, m))?;
        if spec.name.is_empty() || spec.name.contains(['/', '\\', ',']) || spec.name.starts_with('.') {
            return Err(err(item, "name", format!("'{}' is not usable as a domain name", spec.name)));
        }
        if out.iter().any(|o| o.name == spec.name) {
            return Err(err(item, "name", "duplicate recorded domain name".into()));
        }
        let raw_given: Vec<&str> = [("tracks", spec.tracks.is_some()), ("map", spec.map.is_some()), ("zone", spec.zone.is_some())].into_iter().filter(|x| x.1).map(|x| x.0).collect();
        let settings_given = !spec.extraction.is_empty() || spec.samples_per_class.is_some() || spec.balance.is_some();
        let (dataset, dataset_as_written, raw) = match (&spec.dataset, raw_given.is_empty()) {
            (Some(_), false) => {
                return Err(err(
                    item,
                    "dataset",
                    format!("give either `dataset` (an imported dataset directory) or the raw inputs `tracks`, `map` and `zone`, not both (this entry also gives {})", raw_given.join(", ")),
                ))
            }
            (Some(d), true) => {
                if d.trim().is_empty() {
                    return Err(err(item, "dataset", "is empty (give the domain directory, relative to the suite file)".into()));
                }
                if settings_given {
                    return Err(err(item, "extraction", "extraction settings, samples_per_class and balance apply to raw inputs (`tracks`, `map`, `zone`) only; a dataset directory is read as it was imported".into()));
                }
                (base.join(d), d.clone(), None)
            }
            (None, true) => return Err(err(item, "dataset", "missing: give `dataset` (an imported dataset directory, relative to the suite file) or the raw inputs `tracks`, `map` and `zone`".into())),
            (None, false) => {
                let missing: Vec<&str> = ["tracks", "map", "zone"].into_iter().filter(|k| !raw_given.contains(k)).collect();
                if let Some(k) = missing.first() {
                    return Err(err(item, k, format!("missing: raw inputs need `tracks`, `map` and `zone` (missing: {})", missing.join(", "))));
                }
                let tracks: Vec<String> = match spec.tracks.as_ref().expect("given") {
                    toml::Value::String(t) => vec![t.clone()],
                    toml::Value::Array(a) => a.iter().map(|v| v.as_str().map(str::to_string)).collect::<Option<Vec<_>>>().ok_or_else(|| err(item, "tracks", "must be a path or a list of paths".into()))?,
                    _ => return Err(err(item, "tracks", "must be a path or a list of paths".into())),
                };
                if tracks.is_empty() || tracks.iter().any(|t| t.trim().is_empty()) {
                    return Err(err(item, "tracks", "give track files or directories of them, relative to the suite file".into()));
                }
                let map = spec.map.clone().expect("given");
                if map.trim().is_empty() {
                    return Err(err(item, "map", "is empty (give the lanelet2 map file, relative to the suite file)".into()));
                }
                let zone = spec.zone.clone().expect("given");
                if zone.trim().is_empty() {
                    return Err(err(item, "zone", format!("'{zone}' names no zone (give one zone, e.g. \"Z04\", as `import interaction --list-zones` lists them)")));
                }
                // Every key is one of the extraction settings' (the ranges are checked
                // under each preset once the presets are read).
                crate::extract::settings::with_overrides(&crate::extract::ExtractConfig::default(), &spec.extraction).map_err(|(k, m)| err(item, &format!("extraction.{k}"), m))?;
                if let Some(t) = spec.extraction.get("trigger_tta_s") {
                    crate::extract::check_trigger_tta_s(*t).map_err(|e| err(item, "extraction.trigger_tta_s", e.msg))?;
                }
                if spec.samples_per_class == Some(0) {
                    return Err(err(item, "samples_per_class", "must be at least 1".into()));
                }
                let balance = match &spec.balance {
                    None => crate::extract::settings::Balance::None,
                    Some(b) => b.parse().map_err(|m: String| err(item, "balance", m))?,
                };
                let raw = RecordedInputs { tracks: tracks.iter().map(|t| base.join(t)).collect(), map: base.join(&map), zone: zone.trim().to_string(), extraction: spec.extraction.clone(), samples_per_class: spec.samples_per_class, balance };
                (PathBuf::new(), String::new(), Some(raw))
            }
        };
        out.push(RecordedDomain { name: spec.name, dataset, dataset_as_written, description: spec.description, raw });
    }
    Ok(out)
}

/// Deserialises a TOML value, reporting the failing field's dotted path.
fn de_value<T: serde::de::DeserializeOwned>(v: toml::Value) -> Result<T, (String, String)> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        let inner = inner.lines().next().unwrap_or("").to_string();
        // For a missing or unknown field serde names it in the message; keep the path of the parent.
        (if path == "." { "(table)".to_string() } else { path }, inner)
    })
}

fn validate(s: DomainSpec, suite: &SuiteHeader) -> Result<Domain, FieldError> {
    if s.name.is_empty() || s.name.contains(['/', '\\']) || s.name.starts_with('.') {
        return Err(FieldError::new("name", format!("'{}' is not usable as a directory name", s.name)));
    }
    check_range("paths.length_m", s.paths.length_m, 20.0, 5000.0)?;
    check_range("speed_limit", s.speed_limit.mps(), 2.0, 40.0).map_err(|e| FieldError {
        msg: format!("{} (as m/s; written {})", e.msg, String::from(s.speed_limit)),
        ..e
    })?;
    check_range("duration_s", s.duration_s, 10.0, 86_400.0)?;
    check_range("demand.veh_per_hour", s.demand.veh_per_hour, 1.0, 3600.0)?;
    if let Some(t) = s.extraction.trigger_tta_s {
        crate::extract::check_trigger_tta_s(t)?;
    }
    s.drivers.validate()?;
    let turns = s.topology.n_turns();
    if let Some(sh) = &s.demand.turn_shares {
        if sh.len() != turns {
            return Err(FieldError::new(
                "demand.turn_shares",
                format!("needs {turns} shares for this topology ({}), got {}", s.topology.turn_names().join(", "), sh.len()),
            ));
        }
        for (i, &x) in sh.iter().enumerate() {
            check_range(&format!("demand.turn_shares[{i}]"), x, 0.0, 1.0)?;
        }
        let sum: f64 = sh.iter().sum();
        if (sum - 1.0).abs() > 1e-6 {
            return Err(FieldError::new("demand.turn_shares", format!("must sum to 1, got {sum}")));
        }
    }
    s.topology.validate(s.paths.intersect_angle_deg, s.paths.length_m, s.rule)?;
    if s.backend == crate::sim::BackendKind::HighwayEnv {
        backend::check_expressible(&s.topology, s.rule, &s.drivers)?;
    }
    let seed = s.seed.unwrap_or_else(|| crate::util::derive_seed(suite.seed, &s.name));
    Ok(Domain {
        speed_limit_mps: s.speed_limit.mps(),
        name: s.name,
        description: s.description,
        topology: s.topology,
        intersect_angle_deg: s.paths.intersect_angle_deg,
        path_length_m: s.paths.length_m,
        speed_limit: s.speed_limit,
        rule: s.rule,
        drivers: s.drivers,
        demand: s.demand,
        duration_s: s.duration_s,
        seed,
        samples_per_class: s.samples_per_class,
        extraction: s.extraction,
        backend: s.backend,
    })
}
