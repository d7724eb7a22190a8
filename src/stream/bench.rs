//! Speed of the streaming loop: the same simulation + extraction loop run with a
//! trained predictor and with a constant one (no model work), alternated, as a
//! wall-time and CPU-time ratio; the model both as the loop runs it (every live window
//! predicted afresh each step, in one batch) and through the per-pair cache of
//! [`super::live`]; plus the model's raw throughput at large batches.
use super::{ConstantPredictor, ModelPredictor, Predictor, StreamError, StreamOptions, Window};
use crate::scenario::Preset;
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
    /// The model through the per-pair cache of [`super::live`].
    #[serde(default)]
    pub loop_model_cached_s: Vec<f64>,
    /// Median model loop / median constant loop.
    pub ratio: f64,
    /// Median cached-model loop / median constant loop.
    #[serde(default)]
    pub ratio_cached: f64,
    /// The same in CPU seconds of the process over each loop (SUMO included), which
    /// other jobs on a shared machine do not inflate.
    #[serde(default)]
    pub loop_constant_cpu_s: Vec<f64>,
    #[serde(default)]
    pub loop_model_cpu_s: Vec<f64>,
    #[serde(default)]
    pub loop_model_cached_cpu_s: Vec<f64>,
    #[serde(default)]
    pub ratio_cpu: f64,
    #[serde(default)]
    pub ratio_cached_cpu: f64,
    /// Prediction CPU time per step with live pairs (the loop's thread), microseconds.
    #[serde(default)]
    pub latency_cpu_us_p50: f64,
    #[serde(default)]
    pub latency_cpu_us_p99: f64,
    #[serde(default)]
    pub cached_latency_cpu_us_p50: f64,
    #[serde(default)]
    pub cached_latency_cpu_us_p99: f64,
    pub mean_live_pairs: f64,
    pub max_live_pairs: usize,
    pub latency_us_p50: f64,
    pub latency_us_p99: f64,
    /// The same through the cache.
    #[serde(default)]
    pub cached_latency_us_p50: f64,
    #[serde(default)]
    pub cached_latency_us_p99: f64,
    /// Through the cache: the share of the live windows equal to the pair's window at
    /// the last step (prediction reused), and window steps projected per changed window.
    #[serde(default)]
    pub reused_share: f64,
    #[serde(default)]
    pub steps_projected_per_changed_window: f64,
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
    let (mut lc, mut lm, mut lf) = (Vec::new(), Vec::new(), Vec::new());
    let (mut cc, mut cm, mut cf) = (Vec::new(), Vec::new(), Vec::new());
    let (mut last, mut last_cached) = (None, None);
    for _ in 0..repeats.max(1) {
        let mut c: Vec<Box<dyn Predictor>> = vec![Box::new(ConstantPredictor { name: "constant".into(), p_pass: 1.0 })];
        let sc = super::run(net_dir, &work.join("constant"), preset, &mut c, &opts)?;
        lc.push(sc.timing.loop_s);
        cc.push(sc.timing.loop_cpu_s);
        let mut m: Vec<Box<dyn Predictor>> = vec![Box::new(ModelPredictor { name: "model".into(), model: load()? })];
        let s = super::run(net_dir, &work.join("model"), preset, &mut m, &opts)?;
        lm.push(s.timing.loop_s);
        cm.push(s.timing.loop_cpu_s);
        let mut f: Vec<Box<dyn Predictor>> = vec![Box::new(Cached(ModelPredictor { name: "model".into(), model: load()? }))];
        let sf = super::run(net_dir, &work.join("cached"), preset, &mut f, &opts)?;
        lf.push(sf.timing.loop_s);
        cf.push(sf.timing.loop_cpu_s);
        // Same demand and seed: the same live pairs, the same predictions (to rounding
        // for models predicted in batches of another composition; CTSDG's are equal).
        same_predictions(&work.join("model/pairs.jsonl"), &work.join("cached/pairs.jsonl"))?;
        last = Some(s);
        last_cached = Some(sf);
    }
    let (s, sf) = (last.unwrap(), last_cached.unwrap());
    let t = &sf.timing;
    let changed = t.windows.saturating_sub(t.windows_reused);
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
        ratio_cached: crate::util::median(&lf) / crate::util::median(&lc),
        ratio_cpu: crate::util::median(&cm) / crate::util::median(&cc),
        ratio_cached_cpu: crate::util::median(&cf) / crate::util::median(&cc),
        loop_constant_cpu_s: cc,
        loop_model_cpu_s: cm,
        loop_model_cached_cpu_s: cf,
        latency_cpu_us_p50: s.timing.latency_cpu_us_p50,
        latency_cpu_us_p99: s.timing.latency_cpu_us_p99,
        cached_latency_cpu_us_p50: t.latency_cpu_us_p50,
        cached_latency_cpu_us_p99: t.latency_cpu_us_p99,
        loop_constant_s: lc,
        loop_model_s: lm,
        loop_model_cached_s: lf,
        cached_latency_us_p50: t.latency_us_p50,
        cached_latency_us_p99: t.latency_us_p99,
        reused_share: if t.windows > 0 { t.windows_reused as f64 / t.windows as f64 } else { 0.0 },
        steps_projected_per_changed_window: if changed > 0 { t.steps_projected as f64 / changed as f64 } else { 0.0 },
        mean_live_pairs: s.timing.mean_live_pairs,
        max_live_pairs: s.timing.max_live_pairs,
        latency_us_p50: s.timing.latency_us_p50,
        latency_us_p99: s.timing.latency_us_p99,
        loop_windows_per_s: s.timing.windows_per_s,
        raw_windows_per_s: raw,
    })
}

/// The model through the per-pair cache of [`super::live`] (reusing what did not change
/// since the last step), to time against the loop's default.
struct Cached(ModelPredictor);

impl Predictor for Cached {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn predict(&mut self, windows: &[Window]) -> Result<Vec<f32>, StreamError> {
        self.0.predict(windows)
    }
    fn predict_live(&mut self, pairs: &[crate::extract::LivePair], windows: &[Window], cache: &mut super::live::LiveCache, out: &mut Vec<f32>) -> Result<(), StreamError> {
        cache.predict(&self.0.model, pairs, windows, out).map_err(|e| StreamError::Predictor { name: self.0.name.clone(), msg: e.to_string() })
    }
}

/// Checks that two runs' `pairs.jsonl` hold the same pairs with the same predictions
/// (to 1e-5).
fn same_predictions(a: &Path, b: &Path) -> Result<(), StreamError> {
    let read = |p: &Path| -> Result<Vec<super::metrics::PairRecord>, StreamError> {
        let text = std::fs::read_to_string(p).map_err(|e| super::io(p, e))?;
        text.lines().enumerate().map(|(i, l)| serde_json::from_str(l).map_err(|e| super::io(p, format!("line {}: {e}", i + 1)))).collect()
    };
    let (ra, rb) = (read(a)?, read(b)?);
    let differ = |msg: String| Err(StreamError::Predictor { name: "model".into(), msg: format!("{} and {}: {msg}", a.display(), b.display()) });
    if ra.len() != rb.len() {
        return differ(format!("{} and {} pairs", ra.len(), rb.len()));
    }
    for (x, y) in ra.iter().zip(&rb) {
        if (&x.veh_a, &x.veh_b) != (&y.veh_a, &y.veh_b) || x.predictions.keys().ne(y.predictions.keys()) {
            return differ(format!("pair {} differs", x.pair_id));
        }
        for (px, py) in x.predictions.values().zip(y.predictions.values()) {
            if px.len() != py.len() || px.iter().zip(py).any(|((tx, qx), (ty, qy))| tx != ty || (qx - qy).abs() > 1e-5) {
                return differ(format!("pair {}: the predictions differ", x.pair_id));
            }
        }
    }
    Ok(())
}
