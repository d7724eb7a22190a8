//! Shared helpers for the integration tests: the project's SUMO environment and paths.
#![allow(dead_code)]
use ctsdg_sim::pyenv::SumoEnv;
use std::path::{Path, PathBuf};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scenario(name: &str) -> PathBuf {
    root().join("scenarios").join(name)
}

pub fn env() -> SumoEnv {
    SumoEnv::discover().expect("the project's .venv (run `make venv`)")
}

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_ctsdg-sim"))
}

/// Builds every domain of a scenario file under `out`; returns the domain directories.
pub fn build_suite(file: &Path, out: &Path) -> (ctsdg_sim::scenario::Suite, Vec<PathBuf>) {
    let suite = ctsdg_sim::scenario::load(file).unwrap();
    let env = env();
    let dirs = suite
        .domains
        .iter()
        .map(|d| ctsdg_sim::netgen::build_domain(&env, out, &suite.name, d).unwrap())
        .collect();
    (suite, dirs)
}

/// All files under `dir`, relative path -> bytes.
pub fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    fn walk(base: &Path, d: &Path, out: &mut std::collections::BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.insert(p.strip_prefix(base).unwrap().display().to_string(), std::fs::read(&p).unwrap());
            }
        }
    }
    walk(dir, dir, &mut out);
    out
}

/// A copy of `scenarios/<name>` with extra TOML appended (e.g. a small extraction preset).
pub fn scenario_with(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenario(name)).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, format!("{text}\n{extra}\n")).unwrap();
    p
}

/// Runs the binary; panics with its output if it fails.
pub fn run_bin(args: &[&str]) -> String {
    let out = std::process::Command::new(bin()).args(args).output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "ctsdg-sim {args:?} failed:\n{text}");
    text
}

/// A small extraction preset for tests.
pub const TINY_PRESET: &str = "[extraction.tiny]\nsamples_per_class = 30\ntime_limit_s = 10000\n";

/// FT-1 and FT-2, 40 synthetic windows each (seed 3), in the dataset layout under `dir`.
pub fn synthetic_dataset(dir: &Path) {
    let all = ctsdg_sim::nn::synthetic::synthetic_domains(&["FT-1", "FT-2"], 40, 3);
    for d in ["FT-1", "FT-2"] {
        let ds: Vec<_> = all.iter().filter(|s| s.domain == d).cloned().collect();
        std::fs::create_dir_all(dir.join(d)).unwrap();
        ctsdg_sim::dataset::write_domain(&dir.join(d), &ds).unwrap();
    }
}
