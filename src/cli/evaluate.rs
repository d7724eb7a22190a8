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
    let report = model.evaluate(&samples)?;
    println!(
        "{} (sources {}) on {}: accuracy {:.4} ({} windows), cross-entropy {:.4}",
        model.config.method,
        model.config.source_domains.join(","),
        a.target.join(","),
        report.accuracy,
        report.n,
        report.nll
    );
    for (d, s) in &report.per_domain {
        println!("  {d}: accuracy {:.4} ({} windows)", s.accuracy, s.n);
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
