//! `calibrate`: fits the driver population of a start domain so that its simulated
//! dataset (the twin's) matches a recorded domain's, and writes the twin. One module
//! per step of the data flow:
//!
//! ```text
//! target (the recorded domain and its provenance) ----------------------+
//! params (the fitted parameters, their ranges, a point -> a twin domain) |
//!   -> search (argmin's particle swarm, seeded, a generation at a time)  |
//!        -> evaluate (cache by hash; simulate through the worker pool;   |
//!                     compare with the target) <------------------------+
//!             -> objective (compare's distances, normalised, weighted)
//!   -> output (twin.toml, calibration.json, objective.png, overlay.png)
//! ```
//!
//! Measured and not fitted: geometry, speed limit, rule and demand, from the recorded
//! zone's map and tracks ([`geometry`]; the start domain's when the recorded domain has
//! no map). docs/calibrate.md is the guide.
pub mod evaluate;
pub mod geometry;
pub mod objective;
pub mod output;
pub mod params;
pub mod search;
pub mod target;

use crate::scenario::{Domain, ExtractionOverride, Preset};
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    #[error("{}: {msg}", .path.display())]
    Recorded { path: PathBuf, msg: String },
    #[error("{option} {item}: {msg}")]
    Option { option: &'static str, item: String, msg: String },
    #[error("{}: {msg}", .path.display())]
    Io { path: PathBuf, msg: String },
    #[error("simulating the twins: {0}")]
    Simulation(String),
    #[error("interrupted after {done} evaluation(s), cached in {}: run the same command again to resume", .dir.display())]
    Interrupted { done: usize, dir: PathBuf },
}

/// What to calibrate, as the command line gives it.
#[derive(Debug, Clone)]
pub struct Config {
    /// The `ctsdg-sim` binary (its `sim-worker`s simulate the twins).
    pub exe: PathBuf,
    /// The recorded dataset domain (DATASET/DOMAIN).
    pub recorded: PathBuf,
    /// The start domain, and where it was read (`SUITE.toml:DOMAIN`, for messages and
    /// provenance).
    pub start: Domain,
    pub start_place: String,
    /// The seed of the start domain's suite (the twin's suite gets it).
    pub suite_seed: u64,
    pub out: PathBuf,
    pub budget: usize,
    pub seed: u64,
    pub workers: usize,
    /// Parameters to fit (empty: [`params::default_fit`]).
    pub fit: Vec<String>,
    pub ranges: Vec<params::RangeArg>,
    /// Each evaluation's extraction preset: windows per class and simulated-time limit.
    pub samples_per_class: usize,
    pub time_limit_s: f64,
    /// Particles per generation (default: 4 + the number of fitted parameters).
    pub particles: Option<usize>,
}

/// A checked calibration, ready to run.
pub struct Prepared {
    pub target: target::Target,
    pub space: params::Space,
    /// The start domain as the twins derive from it (its extraction overrides and
    /// samples per class cleared: the preset below decides them).
    pub start: Domain,
    pub preset: Preset,
    pub plan: search::Plan,
    /// Where the twin's road (geometry, speed limit, rule, demand) came from.
    pub road: geometry::Road,
}

/// Checks the configuration: the budget, the parameters and their ranges against the
/// start domain, the recorded domain and its provenance; sets the start domain's road
/// from the recorded zone's map and checks it on a net built in a temporary directory
/// ([`geometry`]). Nothing is written to the output directory.
pub fn prepare(cfg: &Config) -> Result<Prepared, CalibrateError> {
    if cfg.budget == 0 {
        return Err(CalibrateError::Option { option: "--budget", item: "0".into(), msg: "must be at least 1 (the start domain's evaluation)".into() });
    }
    if cfg.samples_per_class == 0 {
        return Err(CalibrateError::Option { option: "--samples-per-class", item: "0".into(), msg: "must be at least 1".into() });
    }
    if !(cfg.time_limit_s.is_finite() && cfg.time_limit_s >= 10.0) {
        return Err(CalibrateError::Option { option: "--time-limit", item: cfg.time_limit_s.to_string(), msg: "must be at least 10 simulated seconds".into() });
    }
    if cfg.particles == Some(0) {
        return Err(CalibrateError::Option { option: "--particles", item: "0".into(), msg: "must be at least 1".into() });
    }
    let space = params::Space::new(&cfg.start, &cfg.start_place, &cfg.fit, &cfg.ranges)?;
    let target = target::read(&cfg.recorded)?;
    let measured = crate::recorded::geometry::measure(&cfg.recorded).map_err(|msg| CalibrateError::Recorded { path: cfg.recorded.clone(), msg })?;
    let (start, road) = match measured {
        None => (cfg.start.clone(), geometry::Road::kept()),
        Some(g) => {
            let (d, provenance) = geometry::from_map(&cfg.start, &cfg.start_place, &g)?;
            let (d, check) = geometry::settle(d, &g)?;
            (d, geometry::Road { provenance, geometry: Some(g), check: Some(check) })
        }
    };
    let preset = Preset { samples_per_class: cfg.samples_per_class, time_limit_s: cfg.time_limit_s, extraction: target.extraction.clone() };
    let mut start = start;
    start.extraction = ExtractionOverride::default();
    start.samples_per_class = None;
    let plan = search::plan(cfg.budget, space.dims(), cfg.particles);
    Ok(Prepared { target, space, start, preset, plan, road })
}

/// What a finished calibration found.
pub struct Summary {
    pub start: evaluate::Evaluation,
    pub best: evaluate::Evaluation,
    pub evaluations: usize,
    /// Evaluations found in the cache (of an earlier, interrupted run).
    pub cached: usize,
    /// The files written, in `cfg.out`.
    pub files: Vec<PathBuf>,
}

/// Runs a prepared calibration into `cfg.out` (locked meanwhile): the start point,
/// then the swarm; then the outputs. `on` sees the evaluator's events.
pub fn run(cfg: &Config, p: &Prepared, on: &mut dyn FnMut(evaluate::Event)) -> Result<Summary, CalibrateError> {
    std::fs::create_dir_all(&cfg.out).map_err(|e| CalibrateError::Io { path: cfg.out.clone(), msg: e.to_string() })?;
    let _lock = crate::dirlock::lock_dir(&cfg.out).map_err(|e| CalibrateError::Io { path: cfg.out.clone(), msg: e.to_string() })?;
    let mut ev = evaluate::Evaluator {
        exe: cfg.exe.clone(),
        out: cfg.out.clone(),
        workers: cfg.workers.max(1),
        start: p.start.clone(),
        space: p.space.clone(),
        preset: p.preset.clone(),
        target: &p.target,
        evaluations: Vec::new(),
    };
    ev.batch(&[p.space.start_values()], on)?;
    search::run(&mut ev, p.plan, cfg.seed, on)?;
    if crate::worker::stop_requested() {
        return Err(ev.interrupted());
    }
    let files = output::write(cfg, p, &ev)?;
    let best = ev.best().expect("the start point was evaluated").clone();
    let cached = ev.evaluations.iter().filter(|e| e.cached).count();
    Ok(Summary { start: ev.evaluations[0].clone(), best, evaluations: ev.evaluations.len(), cached, files })
}
