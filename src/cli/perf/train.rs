//! `perf train`: training-step and inference speed of CTSDG (both phases) and ERM on
//! synthetic data, and optionally the wall time of a full training run on a dataset.
use anyhow::Context;
use ctsdg_sim::perf::train::{measure, SpeedReport};
use ctsdg_sim::model::train::{NoProgress, TrainSpec};
use ctsdg_sim::model::{self, TrainOptions};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Timed training steps per row.
    #[arg(long, default_value_t = 300)]
    pub steps: usize,
    /// Mini-batch size of the timed steps.
    #[arg(long, default_value_t = 16)]
    pub batch_size: usize,
    /// Also time a full training run on this dataset directory...
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// ...with these source domains (comma-separated)...
    #[arg(long, value_delimiter = ',')]
    pub source: Vec<String>,
    /// ...and these methods.
    #[arg(long, value_delimiter = ',', default_value = "ctsdg,erm")]
    pub methods: Vec<String>,
    /// Maximum epochs of the full run (default 500, paper).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Also time full training runs (paper defaults) on a synthetic two-domain set
    /// with this many windows per domain (when no real dataset exists yet).
    #[arg(long)]
    pub synthetic_per_domain: Option<usize>,
    /// With `--data` or `--synthetic-per-domain`: first time this many epochs of each
    /// method part by part (updates, begin_epoch, shuffle, validation, selection); 0
    /// skips it.
    #[arg(long, default_value_t = 10)]
    pub share_epochs: usize,
    /// Skip the full training runs (e.g. to time only the epoch shares).
    #[arg(long)]
    pub no_full_runs: bool,
    /// Also write the rows as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let none = serde_json::Map::new();
    let infer = [1, 256, 1024];
    let mut p2 = serde_json::Map::new();
    p2.insert("phase1_epochs".into(), 0.into());
    let rows: Vec<SpeedReport> = vec![
        measure("ctsdg", &none, 0, a.batch_size, a.steps, 20, &infer)?,
        measure("ctsdg", &p2, 0, a.batch_size, a.steps, 20, &infer)?,
        measure("erm", &none, 0, a.batch_size, a.steps, 20, &infer)?,
    ];
    outln!("one CPU thread; step = forward + backward + Adam, batch {}; {} timed steps", a.batch_size, a.steps);
    outln!("| method | phase | params | ms/step median (p10-p90) | windows/s @1 | @256 | @1024 | windows per CPU s @1 | @256 | @1024 |");
    outln!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for r in &rows {
        let w: Vec<String> = r.infer_windows_per_s.iter().chain(&r.infer_windows_per_cpu_s).map(|(_, w)| format!("{w:.0}")).collect();
        outln!(
            "| {} | {} | {} | {:.3} ({:.3}-{:.3}) | {} |",
            r.method, r.phase, r.n_params, r.step_ms_median, r.step_ms_p10, r.step_ms_p90, w.join(" | ")
        );
    }
    outln!("(PyTorch 2.15 CPU prototype on this machine, DESIGN.md: 12.3-14.5 ms/step; 5x target: <= 2.46 ms/step)");
    let paths = ctsdg_sim::perf::train::compare_inference(&[1, 16, 256, 1024], 7, 20_000)?;
    outln!();
    outln!("CTSDG inference paths side by side (one thread, best of 7 interleaved rounds, windows per CPU second of the thread; input tensor built beforehand, except for Algorithm::predict)");
    outln!("| batch | nn::fast windows/s | Algorithm::predict (tensor per call) | predict / fast | one window at a time | blocking gain | candle windows/s | fast / candle | max abs diff |");
    outln!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for r in &paths {
        outln!(
            "| {} | {:.0} | {:.0} | {:.3} | {:.0} | {:.2}x | {:.0} | {:.2}x | {:.1e} |",
            r.batch,
            r.fast_windows_per_s,
            r.predict_windows_per_s,
            r.predict_windows_per_s / r.fast_windows_per_s,
            r.fast_unblocked_windows_per_s,
            r.fast_windows_per_s / r.fast_unblocked_windows_per_s,
            r.candle_windows_per_s,
            r.fast_windows_per_s / r.candle_windows_per_s,
            r.max_abs_diff
        );
    }
    let mut runs = Vec::new();
    let mut jobs = Vec::new();
    if let Some(dir) = &a.data {
        anyhow::ensure!(!a.source.is_empty(), "--data needs --source");
        let samples = ctsdg_sim::dataset::read_domains(dir, &a.source).with_context(|| format!("reading {}", dir.display()))?;
        jobs.push((dir.display().to_string(), a.source.clone(), samples));
    }
    if let Some(n) = a.synthetic_per_domain {
        let samples = ctsdg_sim::nn::synthetic::synthetic_domains(&["S-1", "S-2"], n, 0);
        jobs.push((format!("synthetic ({n} per domain)"), vec!["S-1".to_string(), "S-2".to_string()], samples));
    }
    let mut shares = Vec::new();
    if a.share_epochs > 0 && !jobs.is_empty() {
        outln!();
        outln!("Where an epoch's time goes ({} epochs, batch {}, seed 0; CPU seconds of the process, summed over the epochs)", a.share_epochs, a.batch_size);
        outln!("| data | method | train/val windows | updates s | begin_epoch s | shuffle s | validate s | select s | overhead share |");
        outln!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    }
    for (label, sources, samples) in jobs.iter().filter(|_| a.share_epochs > 0) {
        for m in &a.methods {
            let s = ctsdg_sim::perf::train::epoch_shares(samples, sources, m, &Default::default(), a.batch_size, a.share_epochs, 0)?;
            outln!(
                "| {label} | {m} | {}/{} | {:.3} | {:.3} | {:.4} | {:.3} | {:.4} | {:.1}% |",
                s.n_train,
                s.n_val,
                s.updates_s,
                s.begin_epoch_s,
                s.shuffle_s,
                s.validate_s,
                s.select_s,
                100.0 * s.overhead_s() / s.total_s()
            );
            shares.push(s);
        }
    }
    for (label, sources, samples) in jobs.iter().filter(|_| !a.no_full_runs) {
        for m in &a.methods {
            let d = TrainOptions::default();
            let spec = TrainSpec {
                method: m.clone(),
                hparams: Default::default(),
                seed: 0,
                source_domains: sources.clone(),
                options: TrainOptions { max_epochs: a.epochs.unwrap_or(d.max_epochs), ..d },
            };
            let t = model::train(samples, &spec, &mut NoProgress)?;
            let c = &t.config;
            outln!(
                "full run {m} on {label} ({}): {} train windows, {} epochs{}, {:.1} s",
                sources.join(","),
                c.n_train,
                c.epochs_run,
                if c.stopped_early { " (early stop)" } else { "" },
                c.wall_time_s
            );
            runs.push(serde_json::json!({"data": label, "method": m, "n_train": c.n_train, "epochs": c.epochs_run, "wall_time_s": c.wall_time_s}));
        }
    }
    if let Some(p) = &a.json {
        let v = serde_json::json!({"steps": rows, "inference_paths": paths, "epoch_shares": shares, "full_runs": runs});
        ctsdg_sim::util::write_atomic(p, &serde_json::to_vec_pretty(&v)?)?;
    }
    Ok(())
}
