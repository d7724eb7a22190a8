//! ctsdg-sim: a closed-loop SUMO evaluator for domain generalisation of vehicle
//! intention prediction.
//!
//! Data flow (one module per step; the CLI in `src/cli/` only wires them):
//! `scenario` (parse + validate) -> `topology` + `netgen` (SUMO networks per domain)
//! -> `sim` (libsumo via pyo3) -> `extract` (streaming two-vehicle interactions) ->
//! `dataset` (CSV files, generated in worker processes by `dataset::generate`) ->
//! `model` / `algorithms` (training, evaluation) -> `stream` (closed loop) -> `bench` /
//! `report` (grids, tables, plots). `recorded` brings INTERACTION traffic in as
//! datasets; `perf` measures the tool's own speed. See docs/ARCHITECTURE.md.

pub mod algorithms;
pub mod bench;
pub mod calibrate;
pub mod dataset;
pub mod dirlock;
pub mod extract;
pub mod math;
pub mod model;
pub mod netgen;
pub mod nn;
pub mod perf;
pub mod netxml;
pub mod pyenv;
pub mod recorded;
pub mod report;
pub mod sample;
pub mod scenario;
pub mod sim;
pub mod strata;
pub mod stream;
pub mod topology;
pub mod util;
pub mod validate;
pub mod worker;
