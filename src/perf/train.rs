//! Training and inference speed of the registry's algorithms on synthetic data: the
//! numbers behind `ctsdg-sim perf train`. Measures only; formatting is the caller's.
use crate::nn::data::{windows_tensor, TrainData};
use crate::model::{init_threads, ModelError};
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
    /// The same per CPU second of the thread (other jobs on a shared machine do not
    /// count).
    pub infer_windows_per_cpu_s: Vec<(usize, f64)>,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Times `steps` updates (after `warmup` more) of `method` at `epoch` (which selects
/// the phase for CTSDG) and prediction at `infer_batches`.
pub fn measure(method: &str, hparams: &serde_json::Map<String, serde_json::Value>, epoch: usize, batch_size: usize, steps: usize, warmup: usize, infer_batches: &[usize]) -> Result<SpeedReport, ModelError> {
    init_threads();
    let samples = crate::nn::synthetic::synthetic_domains(&["A", "B"], 256, 1);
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
    let (mut infer, mut infer_cpu) = (Vec::new(), Vec::new());
    for &b in infer_batches {
        let windows: Vec<_> = (0..b).map(|i| data.train.x[i % n].clone()).collect();
        let x = windows_tensor(windows.iter(), b)?;
        alg.predict(&x, b)?; // warm-up
        let reps = (100_000 / b).max(5);
        let (t0, c0) = (Instant::now(), crate::util::thread_cpu_s());
        for _ in 0..reps {
            // Includes building the input tensor, as a caller would.
            let x = windows_tensor(windows.iter(), b)?;
            alg.predict(&x, b)?;
        }
        infer.push((b, (reps * b) as f64 / t0.elapsed().as_secs_f64()));
        infer_cpu.push((b, (reps * b) as f64 / (crate::util::thread_cpu_s() - c0)));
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
        infer_windows_per_cpu_s: infer_cpu,
    })
}

/// Prediction throughput of CTSDG's two inference paths at one batch size, timed
/// side by side (interleaved repetitions, so that load on the machine affects both).
#[derive(Debug, Clone, serde::Serialize)]
pub struct InferenceComparison {
    pub batch: usize,
    /// `nn::fast` (what `Algorithm::predict` runs), windows per second.
    pub fast_windows_per_s: f64,
    /// Candle's `Vrnn::forward` + classifier + softmax, windows per second.
    pub candle_windows_per_s: f64,
    /// `nn::fast` one window at a time through every layer (before blocking).
    pub fast_unblocked_windows_per_s: f64,
    /// `Algorithm::predict` of a registry-built CTSDG (same network, other weights)
    /// with its input tensor built per call from windows, as callers run it.
    pub predict_windows_per_s: f64,
    /// Largest absolute difference of the two paths' probabilities.
    pub max_abs_diff: f32,
}

/// Times both inference paths of an untrained CTSDG (the cost does not depend on the
/// weights) on synthetic windows at each batch size, best of `rounds` interleaved
/// rounds of about `windows_per_round` windows each, in CPU time of the thread (so
/// that other jobs on a shared machine count less; cache sharing still does).
pub fn compare_inference(batches: &[usize], rounds: usize, windows_per_round: usize) -> Result<Vec<InferenceComparison>, ModelError> {
    use crate::nn::frontend::Classifier;
    use crate::nn::vrnn::{normal_noise, Vrnn, H_DIM};
    init_threads();
    let mut rng = algorithms::rng_for(0, "bench-infer");
    let mut p = crate::nn::params::Params::new();
    let vrnn = Vrnn::new(&mut p, &mut rng)?;
    let phi = Classifier::new(&mut p, "phi", H_DIM, 2, &mut rng)?;
    let fast = crate::nn::fast::FastCtsdg::new(&vrnn, &phi)?;
    let entry = algorithms::find("ctsdg")?;
    let alg = (entry.build)(&InputSpec::default(), 2, &entry.resolve_hparams(&Default::default()), 0)?;
    let mut out = Vec::new();
    for &b in batches {
        let x = normal_noise(crate::sample::WINDOW_STEPS * b, crate::sample::N_FEATURES, &mut rng)?;
        let xs = x.flatten_all()?.to_vec1::<f32>()?;
        let candle = || -> candle_core::Result<Vec<f32>> {
            let logits = phi.forward(&vrnn.forward(&x, b, None, false)?.rep)?;
            candle_nn::ops::softmax_last_dim(&logits)?.flatten_all()?.to_vec1::<f32>()
        };
        let max_abs_diff = fast.predict(&xs, b).iter().zip(candle()?).map(|(a, c)| (a - c).abs()).fold(0f32, f32::max);
        let reps = (windows_per_round / b).max(3);
        // The same windows window-major, as a caller holds them.
        let nf = crate::sample::N_FEATURES;
        let windows: Vec<crate::nn::data::Input> = (0..b).map(|i| (0..crate::sample::WINDOW_STEPS).flat_map(|t| xs[(t * b + i) * nf..(t * b + i + 1) * nf].to_vec()).collect()).collect();
        let (mut best_fast, mut best_candle, mut best_one, mut best_predict) = (f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::INFINITY);
        for _ in 0..rounds {
            let t0 = crate::util::thread_cpu_s();
            for _ in 0..reps {
                std::hint::black_box(fast.predict(std::hint::black_box(&xs), b));
            }
            best_fast = best_fast.min(crate::util::thread_cpu_s() - t0);
            let t0 = crate::util::thread_cpu_s();
            for _ in 0..reps {
                let x = windows_tensor(std::hint::black_box(&windows).iter(), b)?;
                std::hint::black_box(alg.predict(&x, b)?);
            }
            best_predict = best_predict.min(crate::util::thread_cpu_s() - t0);
            let t0 = crate::util::thread_cpu_s();
            for _ in 0..reps {
                std::hint::black_box(fast.predict_in_blocks_of::<1>(std::hint::black_box(&xs), b));
            }
            best_one = best_one.min(crate::util::thread_cpu_s() - t0);
            let t0 = crate::util::thread_cpu_s();
            for _ in 0..reps {
                std::hint::black_box(candle()?);
            }
            best_candle = best_candle.min(crate::util::thread_cpu_s() - t0);
        }
        let w = (reps * b) as f64;
        out.push(InferenceComparison { batch: b, fast_windows_per_s: w / best_fast, candle_windows_per_s: w / best_candle, fast_unblocked_windows_per_s: w / best_one, predict_windows_per_s: w / best_predict, max_abs_diff });
    }
    Ok(out)
}

/// Where the time of training epochs goes: the mini-batch updates against the
/// per-epoch work around them (`begin_epoch`, which for CTSDG embeds the training set
/// and searches the matches; the shuffle; validation; the weight snapshot of model
/// selection). CPU seconds of the process ([`process_cpu_s`], so that other jobs on a
/// shared machine do not count), summed over the epochs run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EpochShares {
    pub method: String,
    pub epochs: usize,
    pub n_train: usize,
    pub n_val: usize,
    pub updates_s: f64,
    pub begin_epoch_s: f64,
    pub shuffle_s: f64,
    pub validate_s: f64,
    pub select_s: f64,
}

impl EpochShares {
    /// Everything but the updates.
    pub fn overhead_s(&self) -> f64 {
        self.begin_epoch_s + self.shuffle_s + self.validate_s + self.select_s
    }
    pub fn total_s(&self) -> f64 {
        self.updates_s + self.overhead_s()
    }
}

/// Runs `epochs` epochs of the shared loop (`train::fit`'s steps in its order, without
/// early stopping) of `method` on `samples` from `sources`, timing each part.
pub fn epoch_shares(samples: &[crate::sample::Sample], sources: &[String], method: &str, hparams: &serde_json::Map<String, serde_json::Value>, batch_size: usize, epochs: usize, seed: u64) -> Result<EpochShares, ModelError> {
    use rand::seq::SliceRandom;
    init_threads();
    let data = TrainData::from_samples(samples, sources, 0.2, &mut algorithms::rng_for(seed, "split"))?;
    let entry = algorithms::find(method)?;
    let mut alg: Box<dyn Algorithm> = (entry.build)(&InputSpec::default(), sources.len(), &entry.resolve_hparams(hparams), seed)?;
    if !alg.trains_by_epochs() {
        return Err(ModelError::Config(format!("{method} is a reference rule fitted without epochs")));
    }
    alg.attach_normalizer(&data.normalizer);
    let mut shuffle = algorithms::rng_for(seed, "shuffle");
    let mut order: Vec<usize> = (0..data.train.len()).collect();
    let mut s = EpochShares { method: method.to_string(), epochs, n_train: data.train.len(), n_val: data.val.len(), updates_s: 0.0, begin_epoch_s: 0.0, shuffle_s: 0.0, validate_s: 0.0, select_s: 0.0 };
    let mut best = f64::INFINITY;
    for epoch in 0..epochs {
        let t0 = crate::util::process_cpu_s();
        alg.begin_epoch(epoch, &data.train)?;
        let t1 = crate::util::process_cpu_s();
        order.shuffle(&mut shuffle);
        let t2 = crate::util::process_cpu_s();
        for idx in order.chunks(batch_size) {
            alg.update(&Batch { data: &data.train, idx })?;
        }
        let t3 = crate::util::process_cpu_s();
        let (val_loss, _) = crate::model::train::validate(alg.as_ref(), &data.val)?;
        let t4 = crate::util::process_cpu_s();
        if alg.selects_model(epoch) && val_loss < best {
            best = val_loss;
            std::hint::black_box(alg.state()?);
        }
        let t5 = crate::util::process_cpu_s();
        s.begin_epoch_s += t1 - t0;
        s.shuffle_s += t2 - t1;
        s.updates_s += t3 - t2;
        s.validate_s += t4 - t3;
        s.select_s += t5 - t4;
    }
    Ok(s)
}
