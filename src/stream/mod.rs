//! Closed-loop evaluation: a domain runs in SUMO with one or more predictors in the
//! loop. Every step, each live candidate pair with a full 1 s window (the extraction
//! code of the offline datasets, [`Extractor::live_pairs`]) is predicted, batched across
//! pairs; when the pair resolves (its first vehicle crosses the conflict point), every
//! prediction made for it is scored against what happened ([`metrics`]). With `react`,
//! the same demand runs again once per predictor and once with the
//! [`OraclePredictor`], each handing path A's front vehicle to that controller
//! ([`react::Reactor`]); every run's safety and delay come from the observed tracks
//! ([`ssm`]), so the controllers compare side by side with SUMO's own behaviour.
//!
//! Outputs in the output directory: `pairs.jsonl` (one [`metrics::PairRecord`] per
//! resolved pair of the default run; `pairs-react-<k>.jsonl` and
//! `pairs-react-oracle.jsonl` for the reactive runs), `safety-<mode>.json` (every
//! logged encounter and every vehicle's time loss, [`ssm`]), `summary.json`,
//! `summary.md`, `accuracy-horizon.svg/.png`, and with `record_windows` also
//! `live_windows.csv` (every predicted window, in the dataset's windows.csv columns).
//!
//! A live window holding a non-finite value (NaN or infinite, e.g. a vehicle with a
//! broken position) is not predicted (nor recorded): the pair's finite windows still
//! are, a pair with none is never scored, and the first such window of each pair
//! gets a warning naming the pair, the step and the field.
pub mod metrics;
pub mod plot;
pub mod react;
pub mod ssm;

use crate::sample::{WindowStep, N_FEATURES, WINDOW_STEPS};
use crate::extract::{ExtractConfig, Extractor, LivePair};
use crate::scenario::Preset;
use crate::sim::{Observation, SimError};
use crate::dataset::generate::{prepare_run_dir, RunError};
use metrics::{ModelMetrics, PairRecord};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;
use std::time::Instant;

/// A predictor input: `[WINDOW_STEPS][N_FEATURES]` = (s_A, d_A, s_B, d_B) per step.
pub type Window = [[f32; N_FEATURES]; WINDOW_STEPS];

#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("predictor {name}: {msg}")]
    Predictor { name: String, msg: String },
    #[error("{path}: {msg}")]
    Io { path: String, msg: String },
}

fn io(path: &Path, e: impl std::fmt::Display) -> StreamError {
    StreamError::Io { path: path.display().to_string(), msg: e.to_string() }
}

/// Something that predicts `p_pass` for a batch of windows.
pub trait Predictor {
    fn name(&self) -> &str;
    fn predict(&mut self, windows: &[Window]) -> Result<Vec<f32>, StreamError>;
    /// Predictions for live pairs (`windows[i]` is `pairs[i]`'s window). Predictors
    /// that look only at the window (every model) keep this default.
    fn predict_pairs(&mut self, pairs: &[LivePair], windows: &[Window]) -> Result<Vec<f32>, StreamError> {
        let _ = pairs;
        self.predict(windows)
    }
}

/// The oracle controller: knows the crossing order SUMO's default behaviour produced
/// for the same vehicles (same demand and seed, the default run) and says "pass" for a
/// pair exactly when A crossed the conflict point before B there (B never crossing
/// counts as after; A never crossing is "yield"). It has no window model
/// ([`Predictor::predict`] refuses), so it only drives the reactive vehicle: the upper
/// bound of a predictor that is always right about what SUMO would do.
pub struct OraclePredictor {
    /// Vehicle -> time it crossed the conflict point in the default run, seconds.
    pub crossings: HashMap<String, f64>,
}

impl Predictor for OraclePredictor {
    fn name(&self) -> &str {
        "oracle"
    }
    fn predict(&mut self, _windows: &[Window]) -> Result<Vec<f32>, StreamError> {
        Err(StreamError::Predictor { name: "oracle".into(), msg: "the oracle predicts live pairs from the default run's crossings, not windows".into() })
    }
    fn predict_pairs(&mut self, pairs: &[LivePair], _windows: &[Window]) -> Result<Vec<f32>, StreamError> {
        Ok(pairs
            .iter()
            .map(|p| match (self.crossings.get(&p.a), self.crossings.get(&p.b)) {
                (Some(a), Some(b)) => (a < b) as u8 as f32,
                (Some(_), None) => 1.0,
                _ => 0.0,
            })
            .collect())
    }
}

/// A trained model (its saved normaliser is applied to raw windows), predicting every
/// live window of a step afresh in one batch (CTSDG through the blocked plain-Rust
/// path).
pub struct ModelPredictor {
    pub name: String,
    pub model: crate::model::TrainedModel,
}

impl Predictor for ModelPredictor {
    fn name(&self) -> &str {
        &self.name
    }
    fn predict(&mut self, windows: &[Window]) -> Result<Vec<f32>, StreamError> {
        let p = self.model.predict_proba(windows).map_err(|e| StreamError::Predictor { name: self.name.clone(), msg: e.to_string() })?;
        Ok(p.into_iter().map(|r| r[1]).collect())
    }
}

/// A reference predictor that always says the same (`p_pass` = 1 is "always pass").
pub struct ConstantPredictor {
    pub name: String,
    pub p_pass: f32,
}

impl Predictor for ConstantPredictor {
    fn name(&self) -> &str {
        &self.name
    }
    fn predict(&mut self, windows: &[Window]) -> Result<Vec<f32>, StreamError> {
        Ok(vec![self.p_pass; windows.len()])
    }
}

/// Options of a stream run.
#[derive(Debug, Clone)]
pub struct StreamOptions {
    /// Simulated duration, seconds.
    pub duration_s: f64,
    /// Also run the reactive mode and compare.
    pub react: bool,
    /// Write every predicted window to `live_windows.csv`.
    pub record_windows: bool,
    /// Also run SUMO's own SSM device and tripinfo output (`ssm-<mode>.xml`,
    /// `tripinfo-<mode>.xml`), to compare with the measures computed here
    /// ([`ssm`]); SUMO only (the `stream` command refuses it for other backends). The
    /// results never depend on it.
    pub sumo_ssm: bool,
    /// How the reactive vehicle treats the stop line and the junction.
    pub policy: react::Policy,
}

/// Timing of the predictors in the loop.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Timing {
    pub steps: u64,
    pub steps_with_pairs: u64,
    pub windows: u64,
    pub mean_live_pairs: f64,
    pub max_live_pairs: usize,
    /// Prediction time per step with live pairs (all predictors), microseconds.
    pub latency_us_p50: f64,
    pub latency_us_p99: f64,
    pub windows_per_s: f64,
    /// Wall time of the whole loop, and the part spent predicting, seconds.
    pub loop_s: f64,
    pub predict_s: f64,
    /// CPU seconds of the process over the loop (SUMO runs in it too), and of the
    /// loop's thread predicting; the prediction CPU time per step with live pairs,
    /// microseconds. On a shared machine these do not count the other jobs' time.
    #[serde(default)]
    pub loop_cpu_s: f64,
    #[serde(default)]
    pub predict_cpu_s: f64,
    #[serde(default)]
    pub latency_cpu_us_p50: f64,
    #[serde(default)]
    pub latency_cpu_us_p99: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StreamSummary {
    pub domain: String,
    pub duration_s: f64,
    pub sumo_seed: u32,
    pub extraction: ExtractConfig,
    pub pairs_resolved: usize,
    /// Pairs that left the zone before either vehicle crossed.
    pub pairs_dropped: usize,
    pub models: Vec<ModelMetrics>,
    pub timing: Timing,
    /// The default run (controller "sumo" or "highway-env": the simulator's own driver
    /// model) and, with `react`, one reactive run per
    /// predictor (`react-<k>` files) and one of the oracle (`react-oracle` files).
    pub modes: Vec<react::ModeOutcome>,
}

struct Open {
    preds: BTreeMap<String, Vec<(f64, f32)>>,
}

fn window_features(w: &[WindowStep]) -> Window {
    let mut x = [[0f32; N_FEATURES]; WINDOW_STEPS];
    for (row, s) in x.iter_mut().zip(w) {
        *row = [s.s_a_m as f32, s.d_a_m as f32, s.s_b_m as f32, s.d_b_m as f32];
    }
    x
}

struct ModeRun {
    records: Vec<PairRecord>,
    dropped: usize,
    timing: Timing,
    outcome: react::ModeOutcome,
    /// Vehicle -> time it crossed the conflict point.
    crossings: HashMap<String, f64>,
}

/// One simulation of the domain in `dir` (prepared by `prepare_run_dir`); `mode` names
/// its output files (`pairs.jsonl` for "default", else `pairs-<mode>.jsonl`,
/// `safety-<mode>.json`, ...); `reactive`: the first predictor drives path A's front vehicle.
#[allow(clippy::too_many_arguments)]
fn run_mode(
    rd: &crate::dataset::generate::RunDir,
    dir: &Path,
    predictors: &mut [Box<dyn Predictor>],
    opts: &StreamOptions,
    reactive: bool,
    mode: &str,
    windows_csv: Option<&Path>,
) -> Result<ModeRun, StreamError> {
    let d = &rd.rec.domain;
    let jsonl = &if mode == "default" { dir.join("pairs.jsonl") } else { dir.join(format!("pairs-{mode}.jsonl")) };
    let mut ex = Extractor::new(rd.conflict(), rd.extraction.clone(), &d.name, usize::MAX);
    let mut extra: Vec<String> = Vec::new();
    if opts.sumo_ssm {
        let abs = |name: String| std::path::absolute(dir.join(name)).unwrap_or_default().display().to_string();
        let (ssm, trip) = (abs(format!("ssm-{mode}.xml")), abs(format!("tripinfo-{mode}.xml")));
        extra.extend(["--device.ssm.probability", "1", "--device.ssm.measures", "TTC PET", "--device.ssm.file", &ssm, "--tripinfo-output", &trip, "--tripinfo-output.write-unfinished", "true"].map(String::from));
    }
    let g = &rd.rec.geometry;
    let frenet = |p: &crate::netxml::RefPath| crate::math::frenet::FrenetPath::new(p.points(), p.conflict_s_m);
    let mut safety = ssm::Ssm::new(ssm::SsmConfig::default(), g.merging, [g.path_a.approach_speed_mps, g.path_b.approach_speed_mps], [frenet(&g.path_a), frenet(&g.path_b)]);
    let mut sim = rd.start(&extra)?;
    let mut obs: Vec<Observation> = Vec::new();
    let must_halt = matches!(d.rule, crate::scenario::Rule::Stop | crate::scenario::Rule::AllwayStop);
    let mut reactor = reactive.then(|| react::Reactor::new(&rd.rec.geometry, must_halt, if rd.rec.geometry.merging { 0.0 } else { ssm::SsmConfig::default().vehicle_width_m / 2.0 }, opts.policy));
    let mut wout = match windows_csv {
        Some(p) => Some(csv::Writer::from_path(p).map_err(|e| io(p, e))?),
        None => None,
    };
    let mut open: BTreeMap<(String, String), Open> = BTreeMap::new();
    let mut records = Vec::new();
    let mut dropped = 0;
    let mut timing = Timing::default();
    let mut lat = Vec::new();
    let mut collided: HashSet<String> = HashSet::new();
    let mut n_pairs_total = 0usize;
    let mut non_finite: HashSet<(String, String)> = HashSet::new();
    let mut crossings: HashMap<String, f64> = HashMap::new();
    // Kept across steps: each predictor's output, the windows.
    let mut outs: Vec<Vec<f32>> = vec![Vec::new(); predictors.len()];
    let mut xs: Vec<Window> = Vec::new();
    let mut lat_cpu = Vec::new();
    let cpu_loop = crate::util::process_cpu_s();
    let t_loop = Instant::now();
    loop {
        let t = sim.step()?;
        obs.clear();
        sim.observe(&mut obs)?;
        ex.step(t, &obs);
        safety.step(t, &obs);
        for o in &obs {
            if let Some(tc) = ex.crossed_at(&o.id) {
                crossings.entry(o.id.clone()).or_insert(tc);
            }
        }
        timing.steps += 1;
        let mut pairs = ex.live_pairs(t);
        pairs.retain(|p| {
            let Some((i, (field, v))) = p.window.iter().enumerate().find_map(|(i, w)| w.non_finite_field().map(|f| (i, f))) else { return true };
            if non_finite.insert((p.a.clone(), p.b.clone())) {
                tracing::warn!("{} t {t:.1} s: pair {}|{} not predicted: window step {i}: field {field} is {v}, not a finite number", d.name, p.a, p.b);
            }
            false
        });
        let mut p0: &[f32] = &[];
        if !pairs.is_empty() {
            xs.clear();
            xs.extend(pairs.iter().map(|p| window_features(&p.window)));
            let (t0, c0) = (Instant::now(), crate::util::thread_cpu_s());
            for (pr, out) in predictors.iter_mut().zip(&mut outs) {
                *out = pr.predict_pairs(&pairs, &xs)?;
            }
            let dt = t0.elapsed().as_secs_f64();
            let dc = crate::util::thread_cpu_s() - c0;
            lat_cpu.push(dc * 1e6);
            timing.predict_cpu_s += dc;
            lat.push(dt * 1e6);
            timing.predict_s += dt;
            timing.steps_with_pairs += 1;
            timing.windows += (xs.len() * predictors.len()) as u64;
            timing.max_live_pairs = timing.max_live_pairs.max(pairs.len());
            n_pairs_total += pairs.len();
            for (k, p) in pairs.iter().enumerate() {
                let o = open.entry((p.a.clone(), p.b.clone())).or_insert_with(|| Open { preds: BTreeMap::new() });
                for (pr, ps) in predictors.iter().zip(&outs) {
                    if !ps[k].is_finite() {
                        return Err(StreamError::Predictor { name: pr.name().into(), msg: format!("p_pass {} for pair {}|{} at t {t:.1} s, not a finite number: not scored", ps[k], p.a, p.b) });
                    }
                    o.preds.entry(pr.name().to_string()).or_default().push((t, ps[k]));
                }
                if let Some(w) = wout.as_mut() {
                    for (i, s) in p.window.iter().enumerate() {
                        w.write_record([format!("{}|{}", p.a, p.b), i.to_string(), s.t_s.to_string(), s.s_a_m.to_string(), s.d_a_m.to_string(), s.s_b_m.to_string(), s.d_b_m.to_string(), s.v_a_mps.to_string(), s.v_b_mps.to_string()]).map_err(|e| io(Path::new("live_windows.csv"), e))?;
                    }
                }
            }
            p0 = &outs[0];
        }
        if let Some(r) = reactor.as_mut() {
            r.act(sim.as_mut(), &ex, &obs, &pairs, p0)?;
        }
        collided.extend(sim.collisions()?);
        // Resolve pairs whose first vehicle crossed; drop those that left uncrossed.
        let keys: Vec<(String, String)> = open.keys().cloned().collect();
        for key in keys {
            let (ca, cb) = (ex.crossed_at(&key.0), ex.crossed_at(&key.1));
            let first = match (ca, cb) {
                // The offline tie rule: pass iff A crosses strictly before B.
                (Some(x), Some(y)) => Some((x.min(y), x < y)),
                (Some(x), None) => Some((x, true)),
                (None, Some(y)) => Some((y, false)),
                (None, None) => None,
            };
            if let Some((tc, a_first)) = first {
                let o = open.remove(&key).unwrap();
                let rec = PairRecord {
                    pair_id: format!("{}-{:06}", d.name, records.len()),
                    domain: d.name.clone(),
                    veh_a: key.0.clone(),
                    veh_b: key.1.clone(),
                    t_first_cross_s: (tc * 1000.0).round() / 1000.0,
                    label: if a_first { "pass" } else { "yield" }.into(),
                    predictions: o.preds,
                    offline_trigger_s: None,
                    trigger_margin_s: None,
                    trigger_cv_correct: None,
                };
                records.push(rec);
            } else if !ex.is_tracked(&key.0) || !ex.is_tracked(&key.1) {
                open.remove(&key);
                dropped += 1;
            }
        }
        if t >= opts.duration_s - 1e-9 {
            break;
        }
    }
    timing.loop_s = t_loop.elapsed().as_secs_f64();
    timing.loop_cpu_s = crate::util::process_cpu_s() - cpu_loop;
    sim.close()?;
    // Mark the pairs that pass the offline filters with their trigger moment (the
    // extractor kept every accepted pair: no class quota in the loop).
    let (accepted, _) = ex.into_samples();
    let trig: HashMap<(&str, &str), (f64, crate::strata::Tag)> =
        accepted.iter().map(|s| ((s.veh_a.as_str(), s.veh_b.as_str()), (s.window_end_s, crate::strata::tag(&s.features(), s.label.class() == 1)))).collect();
    for r in records.iter_mut() {
        let t = trig.get(&(r.veh_a.as_str(), r.veh_b.as_str()));
        r.offline_trigger_s = t.map(|t| t.0);
        r.trigger_margin_s = t.map(|t| t.1.margin_s);
        r.trigger_cv_correct = t.map(|t| t.1.cv_correct);
    }
    let mut text = String::new();
    for r in &records {
        text.push_str(&serde_json::to_string(r).unwrap());
        text.push('\n');
    }
    crate::util::write_atomic(jsonl, text.as_bytes()).map_err(|e| io(jsonl, e))?;
    if let Some(mut w) = wout {
        w.flush().map_err(|e| io(Path::new("live_windows.csv"), e))?;
    }
    dropped += open.len();
    timing.latency_us_p50 = metrics::percentile(&lat, 50.0);
    timing.latency_us_p99 = metrics::percentile(&lat, 99.0);
    timing.latency_cpu_us_p50 = metrics::percentile(&lat_cpu, 50.0);
    timing.latency_cpu_us_p99 = metrics::percentile(&lat_cpu, 99.0);
    timing.windows_per_s = if timing.predict_s > 0.0 { timing.windows as f64 / timing.predict_s } else { 0.0 };
    timing.mean_live_pairs = if timing.steps_with_pairs > 0 { n_pairs_total as f64 / timing.steps_with_pairs as f64 } else { 0.0 };
    safety.finish();
    let safety_json = dir.join(format!("safety-{mode}.json"));
    let doc = serde_json::json!({ "config": ssm::SsmConfig::default(), "encounters": safety.encounters, "vehicles": safety.delays });
    crate::util::write_atomic(&safety_json, (serde_json::to_string_pretty(&doc).unwrap() + "\n").as_bytes()).map_err(|e| io(&safety_json, e))?;
    let backend_collisions = collided.iter().filter(|v| safety.seen().contains(*v)).count();
    let mut outcome = react::ModeOutcome::from_ssm(if reactive { "react" } else { "default" }, &safety.summary(), backend_collisions);
    // The default run's vehicles follow the simulator's own driver model.
    outcome.controller = if reactive { predictors[0].name().to_string() } else { d.backend.name().into() };
    if let Some(r) = &reactor {
        outcome.controlled_vehicles = r.reactive.len();
        outcome.go_decisions = r.go_decisions;
        outcome.wait_decisions = r.wait_decisions;
    }
    Ok(ModeRun { records, dropped, timing, outcome, crossings })
}

/// Streams the built domain `net_dir` with `predictors` in the loop, writing into `out`.
pub fn run(net_dir: &Path, out: &Path, preset: &Preset, predictors: &mut [Box<dyn Predictor>], opts: &StreamOptions) -> Result<StreamSummary, StreamError> {
    if predictors.is_empty() {
        return Err(StreamError::Predictor { name: "-".into(), msg: "no predictor given".into() });
    }
    // Predictions are keyed by name: two predictors of one name would merge.
    for (i, p) in predictors.iter().enumerate() {
        if predictors[..i].iter().any(|q| q.name() == p.name()) {
            return Err(StreamError::Predictor { name: p.name().into(), msg: "two predictors have this name; each needs its own (their predictions would share one key)".into() });
        }
    }
    crate::model::init_threads();
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    let rd = prepare_run_dir(net_dir, out, preset, opts.duration_s)?;
    let windows_csv = opts.record_windows.then(|| out.join("live_windows.csv"));
    let base = run_mode(&rd, out, predictors, opts, false, "default", windows_csv.as_deref())?;
    let mut modes = vec![base.outcome.clone()];
    if opts.react {
        // Controllers side by side on the same demand: each predictor, then the oracle.
        for k in 0..predictors.len() {
            let r = run_mode(&rd, out, &mut predictors[k..k + 1], opts, true, &format!("react-{k}"), None)?;
            modes.push(r.outcome);
        }
        let mut oracle: Vec<Box<dyn Predictor>> = vec![Box::new(OraclePredictor { crossings: base.crossings.clone() })];
        let r = run_mode(&rd, out, &mut oracle, opts, true, "react-oracle", None)?;
        modes.push(r.outcome);
    }
    let models: Vec<ModelMetrics> = predictors.iter().map(|p| metrics::compute(p.name(), &base.records)).collect();
    let summary = StreamSummary {
        domain: rd.rec.domain.name.clone(),
        duration_s: opts.duration_s,
        sumo_seed: rd.seed,
        extraction: rd.extraction.clone(),
        pairs_resolved: base.records.len(),
        pairs_dropped: base.dropped,
        models,
        timing: base.timing,
        modes,
    };
    crate::util::write_atomic(&out.join("summary.json"), (serde_json::to_string_pretty(&summary).unwrap() + "\n").as_bytes()).map_err(|e| io(out, e))?;
    crate::util::write_atomic(&out.join("summary.md"), markdown(&summary).as_bytes()).map_err(|e| io(out, e))?;
    plot::accuracy_vs_horizon(&summary.models, &summary.domain, &out.join("accuracy-horizon.svg"), &out.join("accuracy-horizon.png")).map_err(|e| io(out, e))?;
    Ok(summary)
}

/// The summary as a Markdown report.
pub fn markdown(s: &StreamSummary) -> String {
    let mut m = format!("# Closed-loop evaluation: {}\n\n{} s simulated, {} pairs resolved, {} dropped.\n\n", s.domain, s.duration_s, s.pairs_resolved, s.pairs_dropped);
    m.push_str("Online accuracy: **at trigger** = the pairs that pass the offline filters, each scored once by its prediction at the offline trigger moment (comparable with offline accuracy); **every prediction** = every live pair (every approaching A x B vehicle) at every step (not comparable: long waits weigh most).\n\n");
    m.push_str("| model | at trigger (pairs) | every prediction | first prediction | final | stays correct from (s) | flips/pair | Brier | ECE |\n|---|---|---|---|---|---|---|---|---|\n");
    for x in &s.models {
        let trig = x.trigger_accuracy.map(|a| format!("{a:.3} ({})", x.trigger_pairs)).unwrap_or_else(|| "-".into());
        m.push_str(&format!(
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.2} | {:.3} | {:.3} |\n",
            x.model, trig, x.accuracy, x.first_prediction_accuracy, x.final_accuracy, x.mean_stable_correct_horizon_s, x.mean_flips, x.brier, x.ece
        ));
    }
    m.push_str("\nAccuracy by time before the first crossing (s), each pair counted once per bin (mean over pairs of the pair's accuracy in the bin):\n\n| model |");
    if let Some(x) = s.models.first() {
        for b in &x.by_horizon {
            m.push_str(&format!(" {:.1}-{:.1} |", b.from_s, b.to_s));
        }
        m.push_str("\n|---|");
        m.push_str(&"---|".repeat(x.by_horizon.len()));
        m.push('\n');
    }
    for x in &s.models {
        m.push_str(&format!("| {} |", x.model));
        for b in &x.by_horizon {
            m.push_str(&b.pair_accuracy.map(|a| format!(" {a:.3} |")).unwrap_or_else(|| " - |".into()));
        }
        m.push('\n');
    }
    let t = &s.timing;
    m.push_str(&format!(
        "\nPrediction latency per step: p50 {:.0} us, p99 {:.0} us; {:.0} windows/s; {:.1} live pairs per step on average (max {}); predicting took {:.1}% of the loop.\n",
        t.latency_us_p50, t.latency_us_p99, t.windows_per_s, t.mean_live_pairs, t.max_live_pairs, 100.0 * t.predict_s / t.loop_s.max(1e-9)
    ));
    if s.modes.len() > 1 {
        m.push_str("\nSafety and delay, computed from the observed tracks (module `stream::ssm`): collisions = vehicles whose footprints overlapped; encounters with a path-A vehicle; time loss over the observed stretch, unfinished trips included. Simulator-reported = vehicles seen in the zone that the simulator itself flagged as collided (SUMO's collision check; highway-env's `crashed` flag, from its own vehicle rectangles). The two counts differ because they test different things at different moments: highway-env removes a crashed vehicle within the step it crashes, before the step is observed, so its overlap never reaches the tracks (simulator-reported > 0, collisions 0); the track count includes overlaps the simulator does not flag.\n\n");
        m.push_str("| mode | controller | path-A vehicles (controlled) | vehicle-h | collisions (vehicles) | per veh-h | simulator-reported | encounters | TTC < 1.5 s | per veh-h | min TTC (s) | PET < 1 s | min PET (s) | time loss A (s) | time loss all (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for o in &s.modes {
            let f = |v: Option<f64>| v.map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into());
            m.push_str(&format!(
                "| {} | {} | {} ({}) | {:.2} | {} | {:.1} | {} | {} | {} | {:.1} | {} | {} | {} | {} | {} |\n",
                o.mode, o.controller, o.path_a_vehicles, o.controlled_vehicles, o.vehicle_hours, o.collision_vehicles, o.collisions_per_veh_h, o.backend_collision_vehicles, o.encounters, o.ttc_below_1_5_s, o.ttc_below_1_5_per_veh_h, f(o.min_ttc_s), o.pet_below_1_s, f(o.min_pet_s), f(o.mean_time_loss_s), f(o.mean_time_loss_all_s)
            ));
        }
    }
    m
}
