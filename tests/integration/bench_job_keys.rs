//! Job keys that cannot go stale: a job's key includes the method's
//! resolved hyperparameters (registry defaults with the benchmark's overrides) and its
//! registry `version`, so a changed default or a bumped version never reuses an old
//! result, while an override equal to the default is the same job.
use ctsdg_sim::algorithms::{self, AlgorithmEntry};
use ctsdg_sim::bench::{plan, BenchConfig};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The paper suite's ERM job on its first split and seed, built with `entry` standing
/// in for the registry's ERM, with `overrides`.
fn erm_key(entry: &AlgorithmEntry, overrides: &serde_json::Map<String, serde_json::Value>) -> (String, plan::JobSpec) {
    let suite = ctsdg_sim::scenario::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap();
    let cfg = BenchConfig::load(&suite, None).unwrap();
    let fp: BTreeMap<String, String> = suite.domains.iter().map(|d| (d.name.clone(), "h".into())).collect();
    let mut spec = plan::jobs(&suite.name, suite.seed, &cfg, &fp).into_iter().find(|j| j.spec.method == "erm" && j.spec.kind == plan::JobKind::Offline).unwrap().spec;
    let (hparams, version) = plan::method_identity(entry, overrides);
    spec.hparams = hparams;
    spec.algorithm_version = version;
    (spec.key(), spec)
}

fn lr_defaults() -> serde_json::Value {
    let mut v = (algorithms::find("erm").unwrap().default_hparams)();
    v["lr"] = serde_json::json!(0.123);
    v
}

#[test]
fn bench_job_key_changes_with_a_default_hyperparameter_and_the_version() {
    let erm = algorithms::find("erm").unwrap();
    let none = serde_json::Map::new();
    let (base, spec) = erm_key(erm, &none);
    // The plan's own ERM job is exactly this one: resolved defaults and the version.
    let suite = ctsdg_sim::scenario::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap();
    let cfg = BenchConfig::load(&suite, None).unwrap();
    let fp: BTreeMap<String, String> = suite.domains.iter().map(|d| (d.name.clone(), "h".into())).collect();
    let planned = plan::jobs(&suite.name, suite.seed, &cfg, &fp).into_iter().find(|j| j.spec.method == "erm").unwrap();
    assert_eq!(planned.key, base);
    let defaults = (erm.default_hparams)();
    for (k, v) in defaults.as_object().unwrap() {
        assert_eq!(spec.hparams.get(k), Some(v), "the key's hyperparameters hold the default {k}");
    }
    assert_eq!(spec.algorithm_version, erm.version);

    // The same method with another default learning rate.
    let changed_default = AlgorithmEntry { default_hparams: lr_defaults, ..*erm };
    let (other, spec2) = erm_key(&changed_default, &none);
    assert_ne!(other, base, "a changed default must change the key");
    assert_eq!(spec2.hparams["lr"], serde_json::json!(0.123));

    // The same defaults under a bumped version.
    let bumped = AlgorithmEntry { version: "999", ..*erm };
    assert_ne!(erm_key(&bumped, &none).0, base, "a bumped version must change the key");

    // An override equal to the default is the same job; another value is not.
    let mut same = serde_json::Map::new();
    same.insert("lr".into(), defaults["lr"].clone());
    assert_eq!(erm_key(erm, &same).0, base);
    let mut other_lr = serde_json::Map::new();
    other_lr.insert("lr".into(), serde_json::json!(0.5));
    assert_ne!(erm_key(erm, &other_lr).0, base);
}

#[test]
fn bench_job_key_changes_with_features_and_raw_is_the_default() {
    let erm = algorithms::find("erm").unwrap();
    let none = serde_json::Map::new();
    let (base, spec) = erm_key(erm, &none);
    assert!(!spec.hparams.contains_key("features"), "the default is not written into the key");
    let with = |v: &str| {
        let mut m = serde_json::Map::new();
        m.insert("features".into(), serde_json::json!(v));
        m
    };
    assert_eq!(erm_key(erm, &with("raw")).0, base, "features = \"raw\" is the default job");
    let (tta, spec) = erm_key(erm, &with("tta"));
    assert_ne!(tta, base);
    assert_eq!(spec.hparams["features"], "tta");
    let (both, _) = erm_key(erm, &with("raw+tta"));
    assert!(both != base && both != tta);
    // The variant entry `erm@tta` resolves to the same hyperparameters as erm with
    // features = "tta" (its key differs by its method name only).
    let variant = algorithms::find("erm@tta").unwrap();
    assert_eq!(plan::method_identity(variant, &none), plan::method_identity(erm, &with("tta")));
    assert_eq!(variant.version, erm.version);
    assert!(algorithms::find("cv-tta@tta").is_err() && algorithms::find("erm@raw").is_err(), "references have no representation variants; raw is the plain name");
}
