//! Extraction settings given outside a suite (`import interaction`): an `--extraction
//! FILE.toml` holding the keys of a suite's `[extraction.NAME]` table that
//! [`ExtractConfig`] defines, and one flag per key (`--trigger-tta-s S`, ...) that
//! overrides the file. The result is range-checked by [`ExtractConfig::validate`], the
//! same check as a suite's presets; an error names where the failing value came from
//! (the flag, or the file and its key, or the default that no flag or file set).
use super::ExtractConfig;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A bad setting: `item` is the flag (`--trigger-tta-s`), the file, or `default`.
#[derive(Debug, thiserror::Error)]
#[error("{item}: {field}: {msg}")]
pub struct SettingsError {
    pub item: String,
    pub field: String,
    pub msg: String,
}

/// Where a setting came from.
#[derive(Debug, Clone, PartialEq)]
enum Origin {
    File(PathBuf),
    Flag(String),
}

/// A flag's name for a key: `trigger_tta_s` -> `--trigger-tta-s`.
pub fn flag_of(key: &str) -> String {
    format!("--{}", key.replace('_', "-"))
}

/// The settings from `file` (if any) with `flags` (key, value) applied over it and the
/// defaults for what neither sets, range-checked.
pub fn resolve(file: Option<&Path>, flags: &[(&str, Option<f64>)]) -> Result<ExtractConfig, SettingsError> {
    let keys = ExtractConfig::keys();
    let mut table = toml::Table::new();
    let mut origin: BTreeMap<String, Origin> = BTreeMap::new();
    if let Some(f) = file {
        let err = |field: &str, msg: String| SettingsError { item: f.display().to_string(), field: field.to_string(), msg };
        let text = std::fs::read_to_string(f).map_err(|e| err("file", e.to_string()))?;
        let t: toml::Table = text.parse().map_err(|e: toml::de::Error| err("toml", e.message().to_string()))?;
        for (k, v) in t {
            if !keys.contains(&k) {
                return Err(err(&k, format!("unknown key (an extraction file holds the keys of a suite's [extraction.NAME] table: {})", keys.join(", "))));
            }
            origin.insert(k.clone(), Origin::File(f.to_path_buf()));
            table.insert(k, v);
        }
    }
    for (k, v) in flags {
        debug_assert!(keys.iter().any(|x| x == k), "{k} is no extraction key");
        if let Some(v) = v {
            origin.insert(k.to_string(), Origin::Flag(flag_of(k)));
            table.insert(k.to_string(), toml::Value::Float(*v));
        }
    }
    let named = |key: &str, msg: String| match origin.get(key) {
        Some(Origin::File(f)) => SettingsError { item: f.display().to_string(), field: key.to_string(), msg },
        Some(Origin::Flag(flag)) => SettingsError { item: flag.clone(), field: key.to_string(), msg },
        None => SettingsError {
            item: "default".into(),
            field: key.to_string(),
            msg: format!("{msg} (the default; set it with {} or in --extraction FILE)", flag_of(key)),
        },
    };
    let cfg: ExtractConfig = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = e.path().to_string();
        let msg = e.into_inner().to_string();
        named(&key, msg.lines().next().unwrap_or("").to_string())
    })?;
    cfg.validate().map_err(|e| {
        let key = e.field.trim_start_matches("extraction.").to_string();
        named(&key, e.msg)
    })?;
    Ok(cfg)
}

/// `base` with `overrides` (key -> value, the keys of [`ExtractConfig`]) applied, not
/// range-checked. Errors: (the key, why) for an unknown key.
pub fn with_overrides(base: &ExtractConfig, overrides: &BTreeMap<String, f64>) -> Result<ExtractConfig, (String, String)> {
    let keys = ExtractConfig::keys();
    let mut v = serde_json::to_value(base).expect("ExtractConfig serialises");
    let obj = v.as_object_mut().expect("ExtractConfig serialises to an object");
    for (k, x) in overrides {
        if !keys.contains(k) {
            return Err((k.clone(), format!("unknown extraction key (the keys: {})", keys.join(", "))));
        }
        let n = serde_json::Number::from_f64(*x).ok_or_else(|| (k.clone(), format!("must be a finite number, got {x}")))?;
        obj.insert(k.clone(), serde_json::Value::Number(n));
    }
    serde_json::from_value(v).map_err(|e| (String::from("extraction"), e.to_string()))
}

/// Balancing of a recorded domain's classes, after reservoir sampling kept at most
/// `samples_per_class` of each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Balance {
    /// The reservoirs as they are (each class up to `samples_per_class`).
    None,
    /// Each class cut to the smaller class's count of the zone (a uniform subset).
    Min,
}

impl std::str::FromStr for Balance {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Balance::None),
            "min" => Ok(Balance::Min),
            _ => Err(format!("expected none or min, got {s:?}")),
        }
    }
}
