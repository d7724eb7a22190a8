//! `perf`: speed measurements of the tool itself (the perf wing, [`ctsdg_sim::perf`]),
//! one file per measurement. Nothing here is part of a benchmark grid.
use clap::Subcommand;
use std::path::PathBuf;

mod sim;
mod stream;
mod train;

/// What `perf sim` and `perf stream` run on, and where their report goes.
#[derive(clap::Args)]
pub struct On {
    /// Scenario file holding the domain to run.
    #[arg(long, default_value = "scenarios/bench-sim.toml")]
    pub scenario: PathBuf,
    /// Domain to run (default: the scenario's first).
    #[arg(long)]
    pub domain: Option<String>,
    /// Extraction preset of the scenario file: its time limit is `perf sim`'s simulated
    /// duration, its trigger and filters are the streaming loop's.
    #[arg(long, default_value = "bench")]
    pub preset: String,
    /// Alternating repetitions of each side.
    #[arg(long, default_value_t = 2)]
    pub repeats: usize,
    /// Directory of built networks (built there if missing, as `nets build` does).
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

impl On {
    /// The scenario file and the domain to run (given, else its first; a domain the
    /// file lacks is an error naming both).
    pub fn load(&self) -> anyhow::Result<(ctsdg_sim::scenario::Suite, String)> {
        let suite = ctsdg_sim::scenario::load(&self.scenario)?;
        let name = match &self.domain {
            Some(n) => suite.domain(n).ok_or_else(|| anyhow::anyhow!("{}: no domain '{n}'", self.scenario.display()))?.name.clone(),
            None => suite.domains.first().ok_or_else(|| anyhow::anyhow!("{}: no simulated domain ([[domain]]) to run", self.scenario.display()))?.name.clone(),
        };
        Ok((suite, name))
    }
}

#[derive(Subcommand)]
pub enum PerfCmd {
    /// Throughput of simulate-and-extract against plain SUMO (and the libsumo floor) on a large network.
    Sim(sim::Args),
    /// Cost of a trained predictor in the streaming loop, and its raw throughput.
    Stream(stream::Args),
    /// Time training steps and inference of CTSDG and ERM (and optionally full runs).
    Train(train::Args),
}

pub fn run(c: PerfCmd) -> anyhow::Result<()> {
    match c {
        PerfCmd::Sim(a) => sim::run(a),
        PerfCmd::Stream(a) => stream::run(a),
        PerfCmd::Train(a) => train::run(a),
    }
}
