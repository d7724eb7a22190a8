//! The `ctsdg-sim` binary: parses arguments and hands over to `cli`.
use std::process::ExitCode;

fn main() -> ExitCode {
    ctsdg_sim_cli::main()
}

#[path = "cli/mod.rs"]
mod ctsdg_sim_cli;
