//! Speed of the streaming loop: the same simulation + extraction loop run with a
//! trained predictor and with a constant one (no model work), alternated, as a
//! wall-time and CPU-time ratio (the model as the loop runs it: every live window
//! predicted afresh each step, in one batch), plus the model's raw throughput at large
//! batches. Measures only; `ctsdg-sim perf stream` prints it.
use crate::scenario::Preset;
use crate::stream::{self, ConstantPredictor, ModelPredictor, Predictor, StreamError, StreamOptions, Window};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StreamBenchReport {
    pub domain: String,
    pub duration_s: f64,
    pub model: String,
    /// Loop wall times with the constant predictor and with the model, seconds.
    pub loop_constant_s: Vec<f64>,
    pub loop_model_s: Vec<f64>,
    /// Median model loop / median constant loop.
    pub ratio: f64,
    /// The same in CPU seconds of the process over each loop (SUMO included), which
    /// other jobs on a shared machine do not inflate.
    pub loop_constant_cpu_s: Vec<f64>,
    pub loop_model_cpu_s: Vec<f64>,
    pub ratio_cpu: f64,
    /// Prediction CPU time per step with live pairs (the loop's thread), microseconds.
    pub latency_cpu_us_p50: f64,
    pub latency_cpu_us_p99: f64,
    pub mean_live_pairs: f64,
    pub max_live_pairs: usize,
    /// Prediction wall time per step with live pairs, microseconds.
    pub latency_us_p50: f64,
    pub latency_us_p99: f64,
    /// Model windows/s inside the loop.
    pub loop_windows_per_s: f64,
    /// Raw model throughput, windows/s, by batch size.
    pub raw_windows_per_s: Vec<(usize, f64)>,
}

/// Runs the benchmark on the built domain `net_dir` with the model in `model_dir`.
pub fn run(net_dir: &Path, work: &Path, preset: &Preset, model_dir: &Path, duration_s: f64, repeats: usize) -> Result<StreamBenchReport, StreamError> {
    let load = || {
        crate::model::TrainedModel::load(model_dir).map_err(|e| StreamError::Predictor { name: model_dir.display().to_string(), msg: e.to_string() })
    };
    let opts = StreamOptions { duration_s, react: false, record_windows: false, sumo_ssm: false, policy: Default::default() };
    let (mut lc, mut lm) = (Vec::new(), Vec::new());
    let (mut cc, mut cm) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let mut c: Vec<Box<dyn Predictor>> = vec![Box::new(ConstantPredictor { name: "constant".into(), p_pass: 1.0 })];
        let sc = stream::run(net_dir, &work.join("constant"), preset, &mut c, &opts)?;
        lc.push(sc.timing.loop_s);
        cc.push(sc.timing.loop_cpu_s);
        let mut m: Vec<Box<dyn Predictor>> = vec![Box::new(ModelPredictor { name: "model".into(), model: load()? })];
        let s = stream::run(net_dir, &work.join("model"), preset, &mut m, &opts)?;
        lm.push(s.timing.loop_s);
        cm.push(s.timing.loop_cpu_s);
        last = Some(s);
    }
    let s = last.expect("at least one repeat");
    // Raw throughput on windows taken from a real distribution of scales.
    let model = load()?;
    let mut raw = Vec::new();
    for &b in &[1usize, 16, 256, 1024] {
        let windows: Vec<Window> = (0..b)
            .map(|i| {
                let mut w = [[0f32; 4]; 10];
                for (k, row) in w.iter_mut().enumerate() {
                    *row = [-40.0 + k as f32 + i as f32 % 7.0, 0.1, -35.0 + k as f32, -0.1];
                }
                w
            })
            .collect();
        let reps = (20_000 / b).clamp(5, 2000);
        model.predict_proba(&windows).map_err(|e| StreamError::Predictor { name: "model".into(), msg: e.to_string() })?;
        let t0 = Instant::now();
        for _ in 0..reps {
            model.predict_proba(&windows).map_err(|e| StreamError::Predictor { name: "model".into(), msg: e.to_string() })?;
        }
        raw.push((b, (b * reps) as f64 / t0.elapsed().as_secs_f64()));
    }
    Ok(StreamBenchReport {
        domain: s.domain.clone(),
        duration_s,
        model: format!("{} ({})", model.config.method, model_dir.display()),
        ratio: crate::util::median(&lm) / crate::util::median(&lc),
        ratio_cpu: crate::util::median(&cm) / crate::util::median(&cc),
        loop_constant_cpu_s: cc,
        loop_model_cpu_s: cm,
        latency_cpu_us_p50: s.timing.latency_cpu_us_p50,
        latency_cpu_us_p99: s.timing.latency_cpu_us_p99,
        loop_constant_s: lc,
        loop_model_s: lm,
        mean_live_pairs: s.timing.mean_live_pairs,
        max_live_pairs: s.timing.max_live_pairs,
        latency_us_p50: s.timing.latency_us_p50,
        latency_us_p99: s.timing.latency_us_p99,
        loop_windows_per_s: s.timing.windows_per_s,
        raw_windows_per_s: raw,
    })
}
