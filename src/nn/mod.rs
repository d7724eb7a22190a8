//! Network building blocks on candle (CPU): parameters with seeded initialisation,
//! Adam, losses, the VRNN of the paper, a plain recurrent front end, the fused CTSDG
//! fast path, the input normaliser and the training tensors. A leaf below
//! `algorithms` (which builds predictors from these) and `model` (which trains and
//! stores them): nothing here knows an algorithm, a training loop or a model directory.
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

pub mod approx;
pub(crate) mod kernels;
pub mod data;
pub mod fast;
pub mod features;
pub mod frontend;
pub mod losses;
pub mod matching;
pub mod normalizer;
pub mod optim;
pub mod params;
pub mod recurrence;
pub mod synthetic;
pub mod vrnn;
pub mod vrnn_grad;

pub use data::{Split, TrainData};
pub use normalizer::Normalizer;

/// Errors of the building blocks.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    #[error("tensor operation failed: {0}")]
    Candle(candle_core::Error),
    #[error("invalid data: {0}")]
    Data(String),
    #[error("invalid option: {0}")]
    Config(String),
}

// By hand rather than `#[from]`: the message already shows the cause, and a `#[from]`
// source would make `{:#}` print it a second time.
impl From<candle_core::Error> for NnError {
    fn from(e: candle_core::Error) -> Self {
        NnError::Candle(e)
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
