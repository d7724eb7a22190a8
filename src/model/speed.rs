//! Training and inference speed of the registry's algorithms on synthetic data: the
//! numbers behind `ctsdg-sim bench-train`. Measures only; formatting is the caller's.
use super::data::{windows_tensor, TrainData};
use super::{init_threads, ModelError};
use crate::algorithms::{self, Algorithm, Batch, InputSpec};
use std::time::Instant;

/// Timings of one algorithm.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SpeedReport {
    pub method: String,
    /// Training phase measured (from `Algorithm::phase`).
    pub phase: String,
    pub n_params: usize,
    pub batch_size: usize,
    /// Median and 10th/90th percentiles of one training step (forward, backward,
    /// Adam), milliseconds.
    pub step_ms_median: f64,
    pub step_ms_p10: f64,
    pub step_ms_p90: f64,
    /// Prediction throughput (windows per second) at each batch size.
    pub infer_windows_per_s: Vec<(usize, f64)>,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Times `steps` updates (after `warmup` more) of `method` at `epoch` (which selects
/// the phase for CTSDG) and prediction at `infer_batches`.
pub fn measure(method: &str, hparams: &serde_json::Map<String, serde_json::Value>, epoch: usize, batch_size: usize, steps: usize, warmup: usize, infer_batches: &[usize]) -> Result<SpeedReport, ModelError> {
    init_threads();
    let samples = super::synthetic::synthetic_domains(&["A", "B"], 256, 1);
    let domains = vec!["A".to_string(), "B".to_string()];
    let data = TrainData::from_samples(&samples, &domains, 0.2, &mut algorithms::rng_for(0, "split"))?;
    let entry = algorithms::find(method)?;
    let mut alg: Box<dyn Algorithm> = (entry.build)(&InputSpec::default(), 2, &entry.resolve_hparams(hparams), 0)?;
    if !alg.trains_by_epochs() {
        return Err(ModelError::Config(format!("{method} is a reference rule fitted without a training step: there is no update to time")));
    }
    // Bring the algorithm to `epoch` (CTSDG: match function initialised; refreshed
    // only as the loop would).
    alg.begin_epoch(0, &data.train)?;
    if epoch > 0 {
        alg.begin_epoch(epoch, &data.train)?;
    }
    let n = data.train.len();
    let mut times = Vec::with_capacity(steps);
    for s in 0..warmup + steps {
        let start = (s * batch_size) % (n - batch_size);
        let idx: Vec<usize> = (start..start + batch_size).collect();
        let t0 = Instant::now();
        alg.update(&Batch { data: &data.train, idx: &idx })?;
        if s >= warmup {
            times.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    times.sort_by(f64::total_cmp);
    let mut infer = Vec::new();
    for &b in infer_batches {
        let windows: Vec<_> = (0..b).map(|i| data.train.x[i % n]).collect();
        let x = windows_tensor(windows.iter(), b)?;
        alg.predict(&x, b)?; // warm-up
        let reps = (100_000 / b).max(5);
        let t0 = Instant::now();
        for _ in 0..reps {
            // Includes building the input tensor, as a caller would.
            let x = windows_tensor(windows.iter(), b)?;
            alg.predict(&x, b)?;
        }
        infer.push((b, (reps * b) as f64 / t0.elapsed().as_secs_f64()));
    }
    Ok(SpeedReport {
        method: method.to_string(),
        phase: alg.phase(epoch).to_string(),
        n_params: alg.n_params(),
        batch_size,
        step_ms_median: percentile(&times, 0.5),
        step_ms_p10: percentile(&times, 0.1),
        step_ms_p90: percentile(&times, 0.9),
        infer_windows_per_s: infer,
    })
}
