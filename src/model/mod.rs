//! Neural predictors on candle (CPU): the building blocks (parameters with seeded
//! initialisation, Adam, losses, the VRNN of the paper, a plain recurrent front end),
//! the input normaliser, the shared training loop and the model directory on disk.
//!
//! Conventions used by every module here:
//! - sequences are **time-major**: a batch of `B` windows of `T` steps with `F`
//!   features is a `[T * B, F]` tensor whose rows `t * B .. (t + 1) * B` hold step `t`
//!   (so one step is a contiguous `narrow`, and per-step layers run once on all steps);
//! - linear weights are stored `[in, out]` (`y = x W + b`), not PyTorch's `[out, in]`;
//! - all randomness (initial weights, noise, shuffles, matches) comes from seeded
//!   [`rand::rngs::StdRng`]s, never from candle's unseedable CPU generator;
//! - everything runs on one CPU thread ([`init_threads`]), which is both the fastest
//!   setting for a model this small and what makes runs bit-for-bit reproducible.

pub mod data;
pub mod fast;
pub mod frontend;
pub mod losses;
pub mod matching;
pub mod normalizer;
pub mod optim;
pub mod params;
pub mod recurrence;
pub mod speed;
pub mod store;
pub mod synthetic;
pub mod train;
pub mod vrnn;
pub mod vrnn_grad;

pub use data::{Split, TrainData};
pub use normalizer::Normalizer;
pub use store::{EvalReport, TrainedModel, TrainingConfig};
pub use train::{train, Progress, TrainOptions, TrainReport};

use std::path::PathBuf;

/// Errors of the model layer.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("tensor operation failed: {0}")]
    Candle(candle_core::Error),
    #[error("{path}: {cause}")]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("{path}: {msg}")]
    BadFile { path: PathBuf, msg: String },
    #[error("model directory {dir} is missing {file}")]
    MissingFile { dir: PathBuf, file: &'static str },
    #[error("invalid data: {0}")]
    Data(String),
    #[error("invalid option: {0}")]
    Config(String),
    #[error(transparent)]
    Algorithm(#[from] crate::algorithms::AlgorithmError),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
}

// By hand rather than `#[from]`: the message already shows the cause, and a `#[from]`
// source would make `{:#}` print it a second time.
impl From<candle_core::Error> for ModelError {
    fn from(e: candle_core::Error) -> Self {
        ModelError::Candle(e)
    }
}

/// The device every model runs on (CPU).
pub const DEVICE: candle_core::Device = candle_core::Device::Cpu;

/// Makes candle use one CPU thread (`RAYON_NUM_THREADS=1`, `CANDLE_NUM_THREADS=1`).
///
/// candle reads these once, when its thread pools are first used, so this must run
/// before the first tensor operation of the process; training, evaluation and the
/// benchmark call it on entry, and the binary calls it first thing in `main`, before any
/// thread starts (`set_var` is unsound while another thread may read the environment),
/// so that the later calls are no-ops. Set `CTSDG_KEEP_THREADS=1`
/// to keep whatever the environment says instead.
pub fn init_threads() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("CTSDG_KEEP_THREADS").is_none() {
            std::env::set_var("RAYON_NUM_THREADS", "1");
            std::env::set_var("CANDLE_NUM_THREADS", "1");
        }
    });
}
