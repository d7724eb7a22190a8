//! `train`: trains a registry method on source domains of a dataset directory and
//! writes a model directory (weights.safetensors, config.json, normalizer.json).
use anyhow::{bail, Context};
use ctsdg_sim::algorithms;
use ctsdg_sim::model::train::{EpochReport, Progress, TrainSpec};
use ctsdg_sim::model::{self, TrainOptions};
use super::progress::Progress as Display;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Dataset directory (a folder of domain directories).
    #[arg(long)]
    pub data: PathBuf,
    /// Source domains, comma-separated (e.g. FT-1,FT-2).
    #[arg(long, value_delimiter = ',', required = true)]
    pub source: Vec<String>,
    /// Method from the algorithm registry.
    #[arg(long, default_value = "ctsdg")]
    pub method: String,
    /// Seed of the run (split, batch order, weights, noise, matches).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,
    /// Output model directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Maximum epochs (default 500, paper).
    #[arg(long, value_parser = super::at_least_one)]
    pub epochs: Option<usize>,
    /// Early-stopping patience in epochs (default 20, paper).
    #[arg(long, value_parser = super::at_least_one)]
    pub patience: Option<usize>,
    /// Mini-batch size (default 16, paper).
    #[arg(long, value_parser = super::at_least_one)]
    pub batch_size: Option<usize>,
    /// Hyperparameter override `key=value` (repeatable), e.g. `--hparam gamma=0.001`.
    #[arg(long = "hparam", value_name = "KEY=VALUE")]
    pub hparams: Vec<String>,
    /// Hyperparameter overrides as one JSON object (applied before `--hparam`).
    #[arg(long)]
    pub hparams_json: Option<String>,
    /// Train even when a source domain holds windows of one class only (by default an
    /// error: such a domain teaches the class bias; a domain without windows is always
    /// an error).
    #[arg(long)]
    pub allow_single_class: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

struct Bar(Display);

impl Progress for Bar {
    fn start(&mut self, max_epochs: usize) {
        self.0.start(max_epochs as u64, 0);
    }
    fn epoch(&mut self, r: &EpochReport) {
        let losses: Vec<String> = r.losses.iter().map(|(k, v)| format!("{k} {v:.4}")).collect();
        self.0.update((r.epoch + 1) as f64, format!("phase {} | {} | val loss {:.4} acc {:.3}", r.phase, losses.join(" "), r.val_loss, r.val_acc));
    }
    fn finish(&mut self) {
        self.0.finish();
    }
}

/// A budget or domain-count error with the command-line change that fixes it.
fn with_fix(e: model::ModelError) -> anyhow::Error {
    use ctsdg_sim::algorithms::AlgorithmError;
    let fix = match &e {
        model::ModelError::Algorithm(AlgorithmError::Budget { field, value, max_epochs, .. }) => {
            let fits = max_epochs.div_ceil(2).min(max_epochs.saturating_sub(1));
            format!("pass --hparam {field}={fits} (below --epochs {max_epochs}), or raise --epochs above {value}")
        }
        model::ModelError::Algorithm(AlgorithmError::TooFewDomains { needed, .. }) => format!("give at least {needed} distinct domains to --source, or another --method"),
        _ => return e.into(),
    };
    anyhow::anyhow!("{e}; {fix}")
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut overrides = serde_json::Map::new();
    if let Some(js) = &a.hparams_json {
        match serde_json::from_str::<serde_json::Value>(js).context("--hparams-json is not valid JSON")? {
            serde_json::Value::Object(m) => overrides.extend(m),
            _ => bail!("--hparams-json must be a JSON object"),
        }
    }
    for h in &a.hparams {
        let (k, v) = algorithms::parse_hparam(h).map_err(anyhow::Error::msg)?;
        overrides.insert(k, v);
    }
    let d = TrainOptions::default();
    let options = TrainOptions {
        max_epochs: a.epochs.unwrap_or(d.max_epochs),
        patience: a.patience.unwrap_or(d.patience),
        batch_size: a.batch_size.unwrap_or(d.batch_size),
        ..d
    };
    algorithms::find(&a.method)?;
    let samples = ctsdg_sim::dataset::read_domains(&a.data, &a.source).with_context(|| format!("reading source domains from {}", a.data.display()))?;
    super::check_domains(&samples, &a.source, a.allow_single_class, "source", &a.data, "train")?;
    super::check_out_dir(&a.out)?;
    let spec = TrainSpec { method: a.method.clone(), hparams: overrides, seed: a.seed, source_domains: a.source.clone(), options };
    let bar = if a.quiet {
        Display::hidden()
    } else {
        Display::new(&format!("train {}", a.method), "epochs", "{prefix} [{elapsed_precise}] {bar:25} epoch {pos}/{len} {msg}")
    };
    bar.bar().set_prefix(a.method.clone());
    let mut progress = Bar(bar);
    let trained = model::train(&samples, &spec, &mut progress).map_err(with_fix).context("training failed")?;
    trained.save(&a.out).with_context(|| format!("writing model directory {}", a.out.display()))?;
    let c = &trained.config;
    outln!(
        "{}: {} epochs{}, best epoch {}, validation loss {}, validation accuracy {}, {} parameters, {:.1} s -> {}",
        c.method,
        c.epochs_run,
        if c.stopped_early { " (early stop)" } else { "" },
        c.best_epoch.map_or("-".into(), |e| e.to_string()),
        c.best_val_loss.map_or("-".into(), |l| format!("{l:.4}")),
        c.best_val_acc.map_or("-".into(), |l| format!("{l:.4}")),
        c.n_params,
        c.wall_time_s,
        a.out.display()
    );
    Ok(())
}
