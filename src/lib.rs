//! ctsdg-sim: a closed-loop SUMO evaluator for domain generalisation of vehicle
//! intention prediction.
//!
//! Data flow (one module per step; the CLI in `src/cli/` only wires them):
//! `scenario` (parse + validate) -> `netgen` (SUMO networks per domain, built by
//! `topology`) -> `sim` (libsumo via pyo3) -> `extract` (streaming two-vehicle
//! interactions) -> `dataset` (CSV files) -> `model` / `algorithms` (training,
//! evaluation) -> `bench` / `report` (grids, tables, plots).

pub mod dataset;
pub mod math;
pub mod pyenv;
pub mod scenario;
pub mod topology;
pub mod netgen;
pub mod util;
pub mod model;
pub mod algorithms;
pub mod sim;
pub mod extract;
pub mod simulate;
pub mod bench;
pub mod report;
