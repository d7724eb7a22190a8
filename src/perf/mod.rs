//! The perf wing: speed measurements of the tool's own hot paths, each side by side
//! with the baseline it is judged against, in one run ([`sim`]: simulate-and-extract
//! against plain SUMO and the libsumo floor; [`stream`]: a model in the closed loop
//! against a constant predictor; [`train`]: training steps and inference of the
//! registry's methods). Measures only: the `perf` subcommands format the reports.
//! Nothing in the product depends on this module.
pub mod sim;
pub mod stream;
pub mod train;
