//! Command-line wiring: one file per subcommand, each with its own `Args` and `run()`.
//! Library modules never reach back into this one.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// `println!` that returns the write error (`?`) instead of panicking: a closed pipe
/// (`| head`) then ends the command quietly through `main` (as ripgrep does).
macro_rules! outln {
    () => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock())?;
    }};
    ($($t:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($t)*)?;
    }};
}

/// `print!` that returns the write error; see [`outln!`].
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($t)*)?;
    }};
}

mod bench;
mod bench_collect;
mod bench_slurm;
mod calibrate;
mod compare;
mod evaluate;
mod export;
mod import;
mod nets;
mod perf;
mod progress;
mod simulate;
mod stream;
mod train;

#[derive(Parser)]
#[command(name = "ctsdg-sim", version, about = "Closed-loop SUMO evaluator for domain generalisation of vehicle intention prediction")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Build or inspect SUMO networks for the domains of a scenario file.
    #[command(subcommand)]
    Nets(nets::NetsCmd),
    /// Simulate domains in SUMO and extract labelled interactions into a dataset.
    Simulate(simulate::Args),
    /// Run a domain with trained predictors in the loop (closed-loop evaluation).
    Stream(stream::Args),
    /// One simulation worker process (used by `simulate`).
    #[command(hide = true)]
    SimWorker(simulate::WorkerArgs),
    /// Import recorded traffic (INTERACTION tracks on a lanelet2 map).
    #[command(subcommand)]
    Import(import::ImportCmd),
    /// Compare two dataset domains (e.g. synthetic against recorded), each measure with a distance.
    Compare(compare::Args),
    /// Fit a domain's driver population to a recorded domain: its calibrated twin.
    Calibrate(calibrate::Args),
    /// Export a simulated domain as recorded traffic (INTERACTION tracks on a lanelet2 map).
    #[command(subcommand)]
    Export(export::ExportCmd),
    /// Train a predictor on source domains of a dataset.
    Train(train::Args),
    /// Evaluate a trained model on target domains of a dataset.
    Evaluate(evaluate::Args),
    /// Run (or resume) a benchmark grid and collect its tables and plots; `bench collect DIR` only collects.
    Bench(bench::Args),
    /// One benchmark job's process (used by `bench`).
    #[command(hide = true)]
    BenchWorker(bench::WorkerArgs),
    /// What the scripts of `bench --executor slurm` run.
    #[command(hide = true, subcommand)]
    BenchSlurm(bench_slurm::SlurmWorkerCmd),
    /// Speed of the tool itself: `perf sim`, `perf stream`, `perf train`.
    #[command(subcommand)]
    Perf(perf::PerfCmd),
}

pub fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_env("CTSDG_LOG"))
        .with_writer(std::io::stderr)
        .init();
    // Environment variables are set here, before any thread exists (set_var is unsound
    // while another thread may read the environment): one candle/rayon thread, SUMO_HOME.
    ctsdg_sim::model::init_threads();
    if let Ok(env) = ctsdg_sim::pyenv::SumoEnv::discover() {
        env.export_sumo_home();
    }
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Nets(c) => nets::run(c),
        Cmd::Simulate(a) => simulate::run(a),
        Cmd::SimWorker(a) => simulate::worker(a),
        Cmd::Stream(a) => stream::run(a),
        Cmd::Train(a) => train::run(a),
        Cmd::Import(c) => import::run(c),
        Cmd::Compare(a) => compare::run(a),
        Cmd::Calibrate(a) => calibrate::run(a),
        Cmd::Export(c) => export::run(c),
        Cmd::Evaluate(a) => evaluate::run(a),
        Cmd::Perf(c) => perf::run(c),
        Cmd::Bench(a) => bench::run(a),
        Cmd::BenchWorker(a) => bench::worker(a),
        Cmd::BenchSlurm(c) => bench_slurm::worker(c),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // A reader that stopped reading (`| head`) is not an error, wherever in the
            // chain the failed write is.
            if e.chain().any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)) {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {}", chain_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined with `: ` (anyhow's `{:#}`), each cause once: a cause
/// whose text an outer message already shows (a library message that quotes its
/// source) is not printed again.
fn chain_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if out.contains(&c) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&c);
    }
    out
}

/// A count option that must be at least 1 (`--epochs`, `--repeats`, ...).
pub fn at_least_one(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("must be at least 1, got 0".into()),
        Ok(n) => Ok(n),
        Err(_) if !s.trim().is_empty() && s.trim().bytes().all(|b| b.is_ascii_digit()) => Err(format!("{s} is too large (at most {})", usize::MAX)),
        Err(_) => Err(format!("'{s}' is not a whole number >= 1")),
    }
}

/// A duration option in seconds: a finite number above 0 (not NaN, not negative).
pub fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a finite number of seconds above 0, got {v}")),
        Err(_) => Err(format!("'{s}' is not a number of seconds")),
    }
}

/// [`ctsdg_sim::dataset::check_domains`] for `train` and `evaluate`, naming the flag
/// where it helps (a one-class domain; a domain without windows stays an error).
pub fn check_domains(samples: &[ctsdg_sim::sample::Sample], names: &[String], allow_single_class: bool, role: &str, data: &std::path::Path, verb: &str) -> anyhow::Result<()> {
    use ctsdg_sim::dataset::DatasetError;
    match ctsdg_sim::dataset::check_domains(samples, names, allow_single_class) {
        Ok(()) => Ok(()),
        Err(e @ DatasetError::SingleClass { .. }) => anyhow::bail!("{role} domains in {}: {e}; pass --allow-single-class to {verb} on it anyway", data.display()),
        Err(e) => anyhow::bail!("{role} domains in {}: {e}", data.display()),
    }
}

/// An `--out` directory that already exists as something else (a file) is refused
/// before any work, naming the option.
pub fn check_out_dir(out: &std::path::Path) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        anyhow::bail!("--out {}: exists and is not a directory", out.display());
    }
    Ok(())
}

/// The error for a domain name a scenario does not have, listing those it has.
pub fn no_domain(scenario: &std::path::Path, suite: &ctsdg_sim::scenario::Suite, name: &str) -> anyhow::Error {
    anyhow::anyhow!("{}: no domain '{name}' (available: {})", scenario.display(), suite.domains.iter().map(|d| d.name.as_str()).collect::<Vec<_>>().join(", "))
}
