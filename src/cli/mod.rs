//! Command-line wiring: one file per subcommand, each with its own `Args` and `run()`.
//! Library modules never reach back into this one.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod bench;
mod bench_collect;
mod bench_slurm;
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
            if let Some(io) = e.downcast_ref::<std::io::Error>() {
                if io.kind() == std::io::ErrorKind::BrokenPipe {
                    return ExitCode::SUCCESS;
                }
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
