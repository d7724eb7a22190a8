//! A calibration's outputs in `OUT/`: `calibration.json` (the settings and every
//! evaluation: parameters, each distance, the objective), `twin.toml` (the twin as a
//! scenario file: the start domain with the fitted values, provenance in comments, and
//! the extraction preset the evaluations used), `objective.png` (the objective over
//! the evaluations) and `overlay.png` (the recorded and twin distributions overlaid).
use super::evaluate::{Evaluation, Evaluator, PRESET};
use super::objective::{TERMS, FAILED};
use super::{CalibrateError, Config, Prepared};
use crate::scenario::{Domain, Preset};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

pub const CALIBRATION_JSON: &str = "calibration.json";
pub const TWIN_TOML: &str = "twin.toml";
pub const OBJECTIVE_PNG: &str = "objective.png";
pub const OVERLAY_PNG: &str = "overlay.png";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedInfo {
    pub dir: String,
    pub source: String,
    pub fingerprint: String,
    /// Windows per class [yield, pass], and pairs found before balancing.
    pub windows: [usize; 2],
    pub found: [u64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParam {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    pub start: f64,
    pub fitted: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TermInfo {
    pub key: String,
    pub weight: f64,
    pub what: String,
}

/// `calibration.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub recorded: RecordedInfo,
    /// `SUITE.toml:DOMAIN` as given.
    pub start: String,
    pub seed: u64,
    pub budget: usize,
    pub optimiser: String,
    pub plan: super::search::Plan,
    pub preset: Preset,
    pub parameters: Vec<FittedParam>,
    pub terms: Vec<TermInfo>,
    pub failed_objective: f64,
    /// The twin's domain name in `twin.toml`.
    pub twin: String,
    pub start_evaluation: usize,
    pub best_evaluation: usize,
    pub evaluations: Vec<Evaluation>,
    /// Where the twin's road came from (provenance lines, the recorded zone's measured
    /// geometry, the twin's net measured against it); see `geometry`.
    #[serde(default)]
    pub road: serde_json::Value,
}

/// A value as TOML writes it inline.
fn inline<T: Serialize>(v: &T) -> String {
    toml::Value::try_from(v).expect("a scenario value serialises").to_string()
}

/// The twin as a scenario file.
pub fn twin_toml(cfg: &Config, p: &Prepared, best: &Evaluation, start_eval: &Evaluation, twin_name: &str) -> String {
    let d: Domain = {
        let mut d = p.space.apply(&p.start, &p.space.params.iter().map(|q| best.outcome.params[&q.name]).collect::<Vec<_>>());
        d.name = twin_name.to_string();
        d
    };
    let mut s = String::new();
    let _ = writeln!(s, "# Calibrated twin of the recorded domain {} ({}),", cfg.recorded.display(), p.target.source);
    let _ = writeln!(s, "# windows SHA-256 {}.", p.target.fingerprint);
    let _ = writeln!(s, "# Made by `ctsdg-sim calibrate` from {} (seed {}, budget {}, {} particles x {} generations after the start point).", cfg.start_place, cfg.seed, cfg.budget, p.plan.particles, p.plan.iterations + usize::from(p.plan.particles > 0));
    let _ = writeln!(s, "# Objective (docs/calibrate.md): start {:.4} -> twin {:.4} (evaluation {} of calibration.json).", start_eval.outcome.objective, best.outcome.objective, best.index);
    let _ = writeln!(s, "# Fitted: the centre of each driver parameter's distribution (start -> fitted, [search range]):");
    for q in &p.space.params {
        let _ = writeln!(s, "#   {}: {} -> {} [{}, {}]", q.name, q.start, best.outcome.params[&q.name], q.lo, q.hi);
    }
    let _ = writeln!(s, "# Measured, not fitted (geometry, speed limit, rule, demand):");
    for line in &p.road.provenance {
        let _ = writeln!(s, "#   {line}");
    }
    if let Some(c) = &p.road.check {
        let _ = writeln!(s, "# The twin's net, measured: {}", c.summary());
    }
    let _ = writeln!(s, "# Everything else is the start domain's.");
    let _ = writeln!(s, "# Simulate it as the evaluations did: ctsdg-sim simulate twin.toml --preset {PRESET}\n");
    let _ = writeln!(s, "[suite]\nname = \"twin\"\nseed = {}  # the start suite's\n", cfg.suite_seed);
    let _ = writeln!(s, "[[domain]]\nname = {}", inline(&d.name));
    let desc = format!("calibrated twin of {} (from {})", cfg.recorded.display(), cfg.start_place);
    let _ = writeln!(s, "description = {}", inline(&desc));
    let _ = writeln!(s, "speed_limit = {}", inline(&d.speed_limit));
    let _ = writeln!(s, "rule = {}", inline(&d.rule));
    let _ = writeln!(s, "duration_s = {}", inline(&d.duration_s));
    let _ = writeln!(s, "paths = {{ intersect_angle_deg = {}, length_m = {} }}", inline(&d.intersect_angle_deg), inline(&d.path_length_m));
    let _ = writeln!(s, "topology = {}", inline(&d.topology));
    let _ = writeln!(s, "demand = {}", inline(&d.demand));
    // The start domain's seed, so the twin draws the same drivers and vehicles as its
    // evaluation: written when the start file gave it, else derived again from the same
    // suite seed and name (a derived seed may not fit a TOML integer).
    if d.seed == crate::util::derive_seed(cfg.suite_seed, &d.name) {
        let _ = writeln!(s, "# seed: derived from the suite seed and the name, as the start domain's");
    } else {
        let _ = writeln!(s, "seed = {}  # the start domain's", d.seed);
    }
    if !d.backend.is_sumo() {
        let _ = writeln!(s, "backend = {}", inline(&d.backend));
    }
    let _ = writeln!(s, "\n[domain.drivers]\ntypes = {}", d.drivers.types);
    for (k, v) in &d.drivers.params {
        let note = p.space.params.iter().find(|q| &q.name == k).map(|q| format!("  # fitted (start {})", q.start)).unwrap_or_default();
        let _ = writeln!(s, "{k} = {}{note}", inline(v));
    }
    let _ = writeln!(s, "\n[extraction.{PRESET}]  # the evaluations' preset (the recorded domain's extraction settings)");
    s += &toml::to_string(&p.preset).expect("a preset serialises");
    s
}

/// Writes every output; returns the files.
pub fn write(cfg: &Config, p: &Prepared, ev: &Evaluator) -> Result<Vec<PathBuf>, CalibrateError> {
    let io = |path: &std::path::Path, e: String| CalibrateError::Io { path: path.to_path_buf(), msg: e };
    let best = ev.best().expect("evaluated");
    let start_eval = &ev.evaluations[0];
    // The start domain's name: with the start suite's seed, a derived seed stays the same.
    let twin_name = cfg.start.name.clone();
    let cal = Calibration {
        recorded: RecordedInfo {
            dir: cfg.recorded.display().to_string(),
            source: p.target.source.clone(),
            fingerprint: p.target.fingerprint.clone(),
            windows: {
                let pass = p.target.samples.iter().filter(|s| s.label == crate::sample::Label::Pass).count();
                [p.target.samples.len() - pass, pass]
            },
            found: p.target.found,
        },
        start: cfg.start_place.clone(),
        seed: cfg.seed,
        budget: cfg.budget,
        optimiser: "particle swarm (argmin), on the unit box of the parameter ranges".into(),
        plan: p.plan,
        preset: p.preset.clone(),
        parameters: p.space.params.iter().map(|q| FittedParam { name: q.name.clone(), lo: q.lo, hi: q.hi, start: q.start, fitted: best.outcome.params[&q.name] }).collect(),
        terms: TERMS.iter().map(|t| TermInfo { key: t.key.into(), weight: t.weight, what: t.what.into() }).collect(),
        failed_objective: FAILED,
        twin: twin_name.clone(),
        start_evaluation: 0,
        best_evaluation: best.index,
        evaluations: ev.evaluations.clone(),
        road: serde_json::to_value(&p.road).expect("serialises"),
    };
    let mut files = Vec::new();
    let toml_text = twin_toml(cfg, p, best, start_eval, &twin_name);
    let tp = cfg.out.join(TWIN_TOML);
    // The twin must load as a scenario file (an error here is a bug of this module).
    crate::scenario::parse(&toml_text, &tp).map_err(|e| io(&tp, format!("the twin written does not load: {e}")))?;
    crate::util::write_atomic(&tp, toml_text.as_bytes()).map_err(|e| io(&tp, e.to_string()))?;
    files.push(tp);
    let objectives: Vec<f64> = ev.evaluations.iter().map(|e| e.outcome.objective).collect();
    let op = cfg.out.join(OBJECTIVE_PNG);
    let clip = objectives.iter().cloned().filter(|o| *o < FAILED).fold(0.0f64, f64::max).max(1e-3) * 1.2;
    crate::report::plots::objective_trace(&op, &format!("calibrate {}: objective over {} evaluations", cfg.start.name, objectives.len()), &objectives, clip).map_err(|e| io(&op, e))?;
    files.push(op);
    // The best twin's distributions against the recorded ones (when it has a dataset).
    if best.outcome.error.is_none() {
        let dir = ev.data_dir().join(&best.outcome.domain);
        let twin = crate::dataset::compare::read(&dir).map_err(|e| io(&dir, e.to_string()))?;
        let c = crate::dataset::compare::compare_samples(&dir, &twin, &p.target.dir, &p.target.samples).map_err(|e| io(&dir, e.to_string()))?;
        let panels = crate::report::plots::comparison_panels(&c, &twin, &p.target.samples);
        let vp = cfg.out.join(OVERLAY_PNG);
        let title = format!("twin {} (evaluation {}) against the recorded {}", twin_name, best.index, cfg.recorded.display());
        crate::report::plots::distribution_overlay(&vp, &title, &format!("twin {twin_name}"), &format!("recorded {}", c.b.domain), &panels).map_err(|e| io(&vp, e))?;
        files.push(vp);
    }
    let cp = cfg.out.join(CALIBRATION_JSON);
    crate::util::write_atomic(&cp, (serde_json::to_string_pretty(&cal).expect("serialises") + "\n").as_bytes()).map_err(|e| io(&cp, e.to_string()))?;
    files.push(cp);
    Ok(files)
}
