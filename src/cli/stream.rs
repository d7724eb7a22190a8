//! `stream`: a domain in SUMO with trained predictors in the loop.
use anyhow::Context;
use ctsdg_sim::pyenv::SumoEnv;
use ctsdg_sim::stream::{self, ConstantPredictor, ModelPredictor, Predictor, StreamOptions};
use ctsdg_sim::{model::TrainedModel, scenario};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Trained model directory (repeatable). Each is labelled `method:<dir>`, with as
    /// many trailing path components as make the labels distinct (`erm:model`, or
    /// `erm:a/model` and `erm:b/model`); giving one directory twice is an error.
    #[arg(long)]
    pub model: Vec<PathBuf>,
    /// Add a constant reference predictor: `pass` (p_pass = 1) or `yield` (0).
    #[arg(long, value_parser = ["pass", "yield"])]
    pub constant: Option<String>,
    /// Domain to run (default: the first of the scenario).
    #[arg(long)]
    pub domain: Option<String>,
    /// Extraction preset (its settings and demand horizon).
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// Simulated seconds (a finite number above 0).
    #[arg(long, default_value_t = 1800.0, value_parser = super::positive_seconds, allow_negative_numbers = true)]
    pub duration: f64,
    /// Also run the same demand once per predictor (in the order given) and once with
    /// the oracle, path A's front vehicle acting on that controller's prediction:
    /// pairs-react-<k>.jsonl and safety-react-<k>.json for the k-th predictor (0 = the
    /// first), pairs-react-oracle.jsonl for the oracle; the summary compares them with
    /// the default run.
    #[arg(long)]
    pub react: bool,
    /// Write every predicted window to live_windows.csv.
    #[arg(long)]
    pub record_windows: bool,
    /// Also write SUMO's own SSM device and tripinfo output (ssm-<mode>.xml,
    /// tripinfo-<mode>.xml) beside the measures computed from the tracks, to compare
    /// (SUMO domains only: an error on a highway-env domain).
    #[arg(long)]
    pub sumo_ssm: bool,
    /// The reactive vehicle: `fair` (halts at stop signs, commits at the stop line,
    /// waits for vehicles in the junction) or `blind` (acts on the prediction alone).
    #[arg(long, default_value = "fair", value_parser = ["fair", "blind"])]
    pub react_policy: String,
    /// Output directory (default results/stream/<suite>/<domain>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Root of the built nets (built there first when missing or out of date).
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
}

/// One label per model directory, `method:<last path components>`, with as few
/// trailing components as make every label distinct (`ctsdg:model` alone; `a/model`
/// and `b/model` become `ctsdg:a/model` and `ctsdg:b/model`). The same directory given
/// twice (under any spelling) is an error: its predictions would share one key.
fn model_labels(dirs: &[PathBuf], methods: &[&str]) -> anyhow::Result<Vec<String>> {
    let mut seen: Vec<(PathBuf, &PathBuf)> = Vec::new();
    for d in dirs {
        let c = std::fs::canonicalize(d).with_context(|| format!("--model {}", d.display()))?;
        if let Some((_, first)) = seen.iter().find(|(p, _)| *p == c) {
            anyhow::bail!("--model {} and --model {} are the same directory: give each model once", first.display(), d.display());
        }
        seen.push((c, d));
    }
    let parts: Vec<Vec<String>> = dirs
        .iter()
        .map(|d| d.components().filter(|c| !matches!(c, std::path::Component::CurDir)).map(|c| c.as_os_str().to_string_lossy().into_owned()).collect())
        .collect();
    let longest = parts.iter().map(Vec::len).max().unwrap_or(0);
    let label = |k: usize| -> Vec<String> {
        parts.iter().zip(methods).map(|(p, m)| format!("{m}:{}", p[p.len().saturating_sub(k)..].join("/").replace("//", "/"))).collect()
    };
    for k in 1..=longest.max(1) {
        let l = label(k);
        if l.iter().enumerate().all(|(i, x)| !l[..i].contains(x)) {
            return Ok(l);
        }
    }
    // Distinct directories whose written paths still read alike (`../m` from two
    // places cannot happen in one command line): fall back to the canonical paths.
    Ok(seen.iter().zip(methods).map(|((c, _), m)| format!("{m}:{}", c.display())).collect())
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(o) = &a.out {
        super::check_out_dir(o)?;
    }
    let suite = scenario::load(&a.scenario)?;
    let preset = suite.preset(&a.preset)?.clone();
    let domain = match &a.domain {
        Some(d) => suite.domain(d).ok_or_else(|| super::no_domain(&a.scenario, &suite, d))?,
        None => suite.domains.first().ok_or_else(|| anyhow::anyhow!("{}: no simulated domain ([[domain]]) to stream: its domains are all recorded", a.scenario.display()))?,
    };
    // The demand ends at the preset's time limit: a longer run would only drain it.
    if a.duration > preset.time_limit_s {
        anyhow::bail!("--duration {} s is beyond preset '{}''s time_limit_s ({} s), where the demand ends: lower --duration or raise time_limit_s in [extraction.{}]", a.duration, a.preset, preset.time_limit_s, a.preset);
    }
    if a.sumo_ssm && !domain.backend.is_sumo() {
        anyhow::bail!("--sumo-ssm: domain {} runs on {}, which has no SSM device (it is SUMO's); drop --sumo-ssm (the TTC, PET and collision columns come from the tracks on every backend)", domain.name, domain.backend.name());
    }
    let mut predictors: Vec<Box<dyn Predictor>> = Vec::new();
    let mut models = Vec::new();
    for m in &a.model {
        models.push(TrainedModel::load(m)?);
    }
    let methods: Vec<&str> = models.iter().map(|m| m.config.method.as_str()).collect();
    let names = model_labels(&a.model, &methods)?;
    for (name, model) in names.into_iter().zip(models) {
        predictors.push(Box::new(ModelPredictor { name, model }));
    }
    if let Some(c) = &a.constant {
        predictors.push(Box::new(ConstantPredictor { name: format!("always-{c}"), p_pass: if c == "pass" { 1.0 } else { 0.0 } }));
    }
    if predictors.is_empty() {
        anyhow::bail!("no predictor: give --model <dir> (repeatable) and/or --constant pass|yield");
    }
    let env = SumoEnv::discover()?;
    let jobs = ctsdg_sim::netgen::ensure_nets(&env, &a.nets, &suite, &[domain])?;
    let out = a.out.unwrap_or_else(|| PathBuf::from(format!("results/stream/{}/{}", suite.name, domain.name)));
    eprintln!("stream {}: {} s with {} predictor(s){} ...", domain.name, a.duration, predictors.len(), if a.react { ", then reactive" } else { "" });
    let opts = StreamOptions { duration_s: a.duration, react: a.react, record_windows: a.record_windows, sumo_ssm: a.sumo_ssm, policy: if a.react_policy == "blind" { stream::react::Policy::Blind } else { stream::react::Policy::Fair } };
    let s = stream::run(&jobs[0].net_dir, &out, &preset, &mut predictors, &opts)?;
    out!("{}", stream::markdown(&s));
    outln!("\nwritten to {}", out.display());
    Ok(())
}
