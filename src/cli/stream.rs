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
    /// Trained model directories (repeatable); the first one drives `--react`.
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
    /// Simulated seconds.
    #[arg(long, default_value_t = 1800.0)]
    pub duration: f64,
    /// Also run with path A's front vehicle acting on the first predictor, and compare.
    #[arg(long)]
    pub react: bool,
    /// Write every predicted window to live_windows.csv.
    #[arg(long)]
    pub record_windows: bool,
    /// Also write SUMO's own SSM device and tripinfo output (ssm-<mode>.xml,
    /// tripinfo-<mode>.xml) beside the measures computed from the tracks, to compare.
    #[arg(long)]
    pub sumo_ssm: bool,
    /// The reactive vehicle: `fair` (halts at stop signs, commits at the stop line,
    /// waits for vehicles in the junction) or `blind` (acts on the prediction alone).
    #[arg(long, default_value = "fair", value_parser = ["fair", "blind"])]
    pub react_policy: String,
    /// Output directory (default results/stream/<suite>/<domain>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let suite = scenario::load(&a.scenario)?;
    let preset = suite.preset(&a.preset)?.clone();
    let domain = match &a.domain {
        Some(d) => suite.domain(d).with_context(|| format!("{}: no domain '{d}'", a.scenario.display()))?,
        None => &suite.domains[0],
    };
    let mut predictors: Vec<Box<dyn Predictor>> = Vec::new();
    for m in &a.model {
        let model = TrainedModel::load(m)?;
        let name = format!("{}:{}", model.config.method, m.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default());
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
    print!("{}", stream::markdown(&s));
    println!("\nwritten to {}", out.display());
    Ok(())
}
