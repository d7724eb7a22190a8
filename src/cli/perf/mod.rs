//! `perf`: speed measurements of the tool itself (the perf wing, [`ctsdg_sim::perf`]),
//! one file per measurement. Nothing here is part of a benchmark grid.
use clap::Subcommand;

mod sim;
mod stream;
mod train;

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
