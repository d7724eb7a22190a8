//! `bench`: runs (or resumes) a benchmark grid of a scenario file's `[benchmark]`
//! section, with one progress bar, then collects tables and plots. `bench collect`
//! only collects. `bench-worker` (hidden) is one job's process.
use anyhow::Context;
use ctsdg_sim::bench::{self, runner::PoolEvent, BenchEvent};
use ctsdg_sim::report;
use ctsdg_sim::dataset::generate::WorkerMsg;
use super::progress::{println_above, sim_plan_line, Progress, SimProgress};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    pub cmd: Option<BenchCmd>,
    /// Scenario file (TOML) with an optional [benchmark] section.
    #[arg(required = true)]
    pub suite: Option<PathBuf>,
    /// Output directory (default results/<suite>-<preset>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Processes at once, simulation and training alike (default: the number of cores).
    #[arg(long, value_parser = super::at_least_one)]
    pub jobs: Option<usize>,
    /// Shorthand for `--data-preset P --train-preset P`.
    #[arg(long, conflicts_with_all = ["data_preset", "train_preset"])]
    pub preset: Option<String>,
    /// Extraction preset of the datasets (how many samples, how long to simulate):
    /// quick, full, or one the scenario defines (default: the section's, else quick).
    #[arg(long)]
    pub data_preset: Option<String>,
    /// Training preset: whose training loop (epochs, patience, batch size) the jobs use
    /// (default: the section's, else quick).
    #[arg(long)]
    pub train_preset: Option<String>,
    /// Dataset directory (default results/datasets/<suite>-<data preset>).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Simulate into --data even when it holds another preset's or suite's datasets
    /// (they are overwritten).
    #[arg(long)]
    pub force: bool,
    /// Root of the built SUMO nets.
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
    /// Do not collect tables and plots at the end.
    #[arg(long)]
    pub no_collect: bool,
    /// Where the jobs run: worker processes here, or Slurm jobs (`sbatch`).
    #[arg(long, value_enum, default_value = "local")]
    pub executor: Executor,
    #[command(flatten)]
    pub slurm: super::bench_slurm::SlurmArgs,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Executor {
    Local,
    Slurm,
}

#[derive(clap::Subcommand)]
pub enum BenchCmd {
    /// Write tables (README.md, tables/) and plots (plots/) of a benchmark directory.
    Collect {
        /// A directory written by `bench`.
        dir: PathBuf,
    },
    /// Done, running, pending and failed jobs of a benchmark directory (from the job
    /// directories, and from squeue/sacct when present).
    Status {
        /// A directory written by `bench`.
        dir: PathBuf,
    },
    /// Cancel the Slurm jobs submitted for a benchmark directory (`scancel`).
    Cancel {
        /// A directory written by `bench --executor slurm`.
        dir: PathBuf,
    },
}

#[derive(clap::Args)]
pub struct WorkerArgs {
    /// The task as JSON (`ctsdg_sim::worker::WorkerArgs` of a `JobTask`), or `@FILE`.
    pub args: String,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    match a.cmd {
        Some(BenchCmd::Collect { dir }) => return super::bench_collect::collect(&dir),
        Some(BenchCmd::Status { dir }) => return super::bench_slurm::status(&dir),
        Some(BenchCmd::Cancel { dir }) => return super::bench_slurm::cancel(&dir),
        None => {}
    }
    let slurm = match a.executor {
        Executor::Slurm => Some(a.slurm.options()),
        Executor::Local => {
            a.slurm.reject_without_slurm()?;
            None
        }
    };
    let scenario = a.suite.expect("clap requires the suite");
    let suite = ctsdg_sim::scenario::load(&scenario)?;
    let data_preset = a.preset.clone().or(a.data_preset.clone());
    let train_preset = a.preset.clone().or(a.train_preset.clone());
    let cfg = bench::BenchConfig::load_presets(&suite, data_preset.as_deref(), train_preset.as_deref())?;
    let out = a.out.unwrap_or_else(|| match cfg.train_preset == cfg.preset {
        true => PathBuf::from(format!("results/{}-{}", suite.name, cfg.preset)),
        false => PathBuf::from(format!("results/{}-{}-train-{}", suite.name, cfg.preset, cfg.train_preset)),
    });
    let workers = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    super::progress::stop_on_interrupt()?;
    // One run per output directory (held until this process ends).
    let _lock = ctsdg_sim::dirlock::lock_dir(&out)?;
    let opts = bench::RunOptions {
        scenario: scenario.clone(),
        out: out.clone(),
        preset: Some(cfg.preset.clone()),
        train_preset: Some(cfg.train_preset.clone()),
        force: a.force,
        workers,
        data_dir: a.data.clone(),
        nets_root: a.nets.clone(),
        exe: std::env::current_exe()?,
    };
    if let Some(s) = slurm {
        return super::bench_slurm::submit_and_watch(&opts, &s, a.slurm.no_wait, a.no_collect);
    }
    let sim_bar = ProgressBar::new_spinner();
    sim_bar.set_style(ProgressStyle::with_template("{spinner} simulating [{elapsed_precise}] {msg}").expect("valid template"));
    let mut bar = Progress::new("bench", "jobs", "[{elapsed_precise}] [{bar:30}] {pos}/{len} jobs  {msg}  ETA {eta}");
    bar.bar().set_draw_target(indicatif::ProgressDrawTarget::hidden());
    let mut sims: Option<SimProgress> = None;
    // Each error text is printed once: a job failing like an earlier one names it.
    let mut first_failed: std::collections::HashMap<String, String> = std::collections::HashMap::new();
    let result = bench::run(&opts, |ev| match ev {
        BenchEvent::Simulating { domains, preset, spec, data_dir } => {
            let names: Vec<&str> = domains.iter().map(String::as_str).collect();
            println_above(&sim_bar, sim_plan_line(&names, data_dir, preset, spec, workers));
            sim_bar.enable_steady_tick(std::time::Duration::from_millis(200));
            sim_bar.set_message(format!("{} domain(s): {}", domains.len(), domains.join(", ")));
            sims = Some(SimProgress::new("bench datasets", domains.to_vec()));
        }
        BenchEvent::Importing { line } => println_above(&sim_bar, line.to_string()),
        BenchEvent::Sim { domain, msg } => {
            if let WorkerMsg::Failed(e) = msg {
                println_above(&sim_bar, format!("simulation of {domain} failed: {e}"));
            }
            if let Some(sp) = sims.as_mut() {
                sp.on_domain_msg(domain, msg);
                sim_bar.set_message(sp.summary());
            }
        }
        BenchEvent::Planned { total, done } => {
            sim_bar.finish_and_clear();
            if let Some(mut sp) = sims.take() {
                sp.finish();
            }
            bar.bar().set_draw_target(indicatif::ProgressDrawTarget::stderr());
            bar.println(format!("{}: {total} jobs, {done} already done, {} workers -> {}", suite.name, workers, out.display()));
            bar.start(total as u64, done as u64);
        }
        BenchEvent::Pool(p) => match p {
            PoolEvent::Started { .. } => {}
            PoolEvent::Finished { job, result } => {
                bar.inc(1);
                if result.status == bench::Status::Failed {
                    let error = result.error.clone().unwrap_or_default();
                    match first_failed.get(&error) {
                        Some(first) => bar.println(format!("FAILED {}: the same error as {first}", job.label)),
                        None => {
                            bar.println(format!("FAILED {}: {error}", job.label));
                            first_failed.insert(error, job.label.clone());
                        }
                    }
                }
            }
            PoolEvent::Retrying { job, error } => bar.println(format!("retrying {}: {error}", job.label)),
            PoolEvent::Tick { running, failed, .. } => bar.set_message(format!("running {running}, failed {failed}")),
        },
    });
    bar.finish();
    sim_bar.finish_and_clear();
    let summary = match result {
        Ok(s) => s,
        Err(e @ (bench::BenchError::Interrupted { .. } | bench::BenchError::InterruptedSimulating { .. })) => {
            eprintln!("{e}");
            std::process::exit(130);
        }
        Err(e) => return Err(e.into()),
    };
    outln!(
        "{} jobs: {} run now, {} already done, {} failed; {:.0} s",
        summary.total, summary.ran_ok, summary.skipped, summary.failed, summary.wall_s
    );
    let record = report::RunRecord {
        wall_s: summary.wall_s,
        workers,
        ran: summary.ran_ok + summary.failed,
        skipped: summary.skipped,
        command: std::iter::once("ctsdg-sim".to_string()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" "),
    };
    let rp = out.join(report::RUN_FILE);
    // run.json records the last run that did work: a rerun that ran nothing keeps it,
    // so that the committed outputs stay byte-identical.
    if record.ran > 0 || !rp.is_file() {
        ctsdg_sim::util::write_atomic(&rp, &serde_json::to_vec_pretty(&record)?).with_context(|| format!("writing {}", rp.display()))?;
    }
    if summary.failed > 0 && summary.ran_ok == 0 && summary.skipped == 0 {
        // Nothing to tabulate: one error with each distinct cause once, no README of
        // empty tables.
        let lines = bench::latest_results(bench::read_results(&out.join(bench::plan::RESULTS_FILE))?);
        let mut causes: Vec<String> = Vec::new();
        for r in lines.values().filter(|r| r.status == bench::Status::Failed) {
            let e = r.error.clone().unwrap_or_default();
            if !causes.contains(&e) {
                causes.push(e);
            }
        }
        anyhow::bail!("all {} job(s) failed, so no tables were written: {}", summary.failed, causes.join("; "));
    }
    if !a.no_collect {
        super::bench_collect::collect(&out)?;
    }
    if summary.failed > 0 {
        anyhow::bail!("{} job(s) failed (listed in {}/README.md); run the same command again to retry them", summary.failed, out.display());
    }
    Ok(())
}

pub fn worker(a: WorkerArgs) -> anyhow::Result<()> {
    let args = ctsdg_sim::worker::WorkerArgs::<bench::runner::JobTask>::parse(&a.args)?;
    let dir = args.task.dir;
    ctsdg_sim::worker::serve(|emit: &mut dyn FnMut(&bench::runner::JobMsg)| {
        // A job's own error is its last word (the pool does not retry it); the parent
        // names the job, so the message is the error alone.
        let r = match bench::run_worker(&dir, args.attempt) {
            Ok(r) => r,
            Err(e) => {
                emit(&bench::runner::JobMsg::Failed(e.to_string()));
                return Err(anyhow::Error::new(e).context(format!("job {}", dir.display())));
            }
        };
        if let Some(o) = &r.offline {
            eprintln!("{} {} seed {}: accuracy {:.4} ({} windows), {} epochs, {:.1} s", r.split, r.method, r.seed_index, o.accuracy, o.n, o.epochs_run, o.train_s);
        }
        emit(&bench::runner::JobMsg::Done(r));
        Ok(())
    })
}
