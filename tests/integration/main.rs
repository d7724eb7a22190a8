//! Every integration test of the project, in one test binary (`cargo nextest run
//! --release` runs them all; one file's tests: `cargo nextest run --release -E
//! 'test(/^stream::/)'`). One binary instead of one per file: each of them linked the
//! whole crate again, which was about a sixth of a build from scratch.
//!
//! Shared helpers: `common` (the SUMO environment, paths, the binary), `bench_support`
//! (a tiny benchmark suite, running the binary), `fuzz_support` (property-test
//! configuration and input mutations).
mod bench_support;
mod common;
mod fuzz_support;

mod accuracy_axis_chance;
mod backend_seam_same_bytes;
mod bad_inputs;
mod bench_bad_dataset;
mod bench_closed_loop;
mod bench_config;
mod bench_end_to_end;
mod bench_in_domain;
mod bench_job_keys;
mod bench_kill_resume;
mod bench_recorded;
mod bench_report;
mod bench_strata;
mod bench_shared_model;
mod calibrate;
mod calibrate_geometry;
mod compare;
mod complete_foes;
mod environment;
mod extract_replay;
mod extract_scripted;
mod first_hour;
mod fuzz_dataset;
mod fuzz_model_dir;
mod fuzz_scenario;
mod highway_env;
mod import_cycles;
mod import_extraction;
mod import_interaction;
mod import_movements;
mod interaction_roundtrip;
mod interrupt_resume;
mod model_algorithms;
mod model_diagnosis;
mod model_plateau;
mod model_end_to_end;
mod model_features;
mod model_references;
mod model_store;
mod netgen;
mod newcomer_errors;
mod perf_sim;
mod report_gaps;
mod report_paired;
mod report_sweep;
mod scenario_errors;
mod simulate_determinism;
mod simulate_horizon;
mod simulate_lateral_sampling;
mod simulate_quick;
mod slurm_skip;
mod source_checks;
mod stream;
mod stream_labels;
mod stream_ssm_vs_sumo;
mod weights_finite;
