//! `evaluate`: scores a model directory on target domains of a dataset directory,
//! prints the accuracy and optionally writes it as JSON.
use anyhow::Context;
use ctsdg_sim::model::TrainedModel;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Model directory written by `train`.
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset directory (a folder of domain directories).
    #[arg(long)]
    pub data: PathBuf,
    /// Target domains, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub target: Vec<String>,
    /// Also write the result to this JSON file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Evaluate even when a target domain holds windows of one class only (by default
    /// an error: its accuracy measures only the bias towards that class; a domain
    /// without windows is always an error).
    #[arg(long)]
    pub allow_single_class: bool,
}

#[derive(serde::Serialize)]
struct Output<'a> {
    model: String,
    method: &'a str,
    seed: u64,
    source_domains: &'a [String],
    target_domains: &'a [String],
    #[serde(flatten)]
    report: &'a ctsdg_sim::model::EvalReport,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let model = TrainedModel::load(&a.model).context("loading model")?;
    let samples = ctsdg_sim::dataset::read_domains(&a.data, &a.target).with_context(|| format!("reading target domains from {}", a.data.display()))?;
    super::check_domains(&samples, &a.target, a.allow_single_class, "target", &a.data, "evaluate")?;
    let report = model.evaluate(&samples)?;
    outln!(
        "{} (sources {}) on {}: accuracy {:.4} ({} windows), cross-entropy {:.4}",
        model.config.method,
        model.config.source_domains.join(","),
        a.target.join(","),
        report.accuracy,
        report.n,
        report.nll
    );
    for (d, s) in &report.per_domain {
        outln!("  {d}: accuracy {:.4} ({} windows)", s.accuracy, s.n);
    }
    if let Some(p) = &a.json {
        let out = Output {
            model: a.model.display().to_string(),
            method: &model.config.method,
            seed: model.config.seed,
            source_domains: &model.config.source_domains,
            target_domains: &a.target,
            report: &report,
        };
        let bytes = serde_json::to_vec_pretty(&out)?;
        ctsdg_sim::util::write_atomic(p, &bytes).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
