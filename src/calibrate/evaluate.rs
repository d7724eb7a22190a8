//! Evaluations: a point of the search box becomes a twin domain (the start domain with
//! the point's driver parameters), the twin is simulated into `OUT/data/` through the
//! worker pool ([`crate::bench::data::ensure`], as `bench` simulates its datasets),
//! compared with the target, and scored ([`super::objective`]). Each evaluation is
//! cached in `OUT/evals/<hash>.json`, the hash being of everything that decides its
//! result (the twin domain but its name, the extraction preset, the target's
//! fingerprint): an interrupted run that is started again replays the same search and
//! finds its evaluations there.
use super::objective::{self, TermValue};
use super::params::Space;
use super::target::{pass_share, Target};
use super::CalibrateError;
use crate::dataset::generate::WorkerMsg;
use crate::scenario::{Domain, Preset, Suite};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The suite name twin domains are simulated under (their nets: `OUT/nets/calibrate/`).
pub const SUITE: &str = "calibrate";
/// The extraction preset's name in the twin's records.
pub const PRESET: &str = "calibrate";

/// What one evaluation found (the cached record).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    pub hash: String,
    /// The twin domain's name (its dataset: `OUT/data/<domain>/`).
    pub domain: String,
    /// Fitted parameter -> value.
    pub params: BTreeMap<String, f64>,
    pub objective: f64,
    /// Term key -> distance and normalised value (empty when it failed).
    pub terms: BTreeMap<String, TermValue>,
    /// Windows kept per class [yield, pass], and pairs found before balancing.
    pub windows: [u64; 2],
    pub found: [u64; 2],
    pub simulated_s: f64,
    /// Why it has no comparison (its objective is then [`objective::FAILED`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// One evaluation of a run, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub index: usize,
    /// Whether this run found it in the cache (not written to calibration.json).
    #[serde(skip)]
    pub cached: bool,
    #[serde(flatten)]
    pub outcome: Outcome,
}

/// What the evaluator reports while it works.
pub enum Event<'a> {
    /// `n` twins are about to be simulated.
    Simulating { n: usize },
    /// A simulation worker's message about twin `domain`.
    Sim { domain: &'a str, msg: &'a WorkerMsg },
    /// An evaluation is complete (`best`: the lowest objective so far).
    Evaluated { eval: &'a Evaluation, best: f64 },
}

/// Runs the evaluations of a calibration and keeps them in order.
pub struct Evaluator<'t> {
    /// The `ctsdg-sim` binary (its `sim-worker`s simulate the twins).
    pub exe: PathBuf,
    pub out: PathBuf,
    pub workers: usize,
    pub start: Domain,
    pub space: Space,
    pub preset: Preset,
    pub target: &'t Target,
    pub evaluations: Vec<Evaluation>,
}

/// SHA-256 of what decides an evaluation's result.
pub fn hash(twin: &Domain, preset: &Preset, target_fingerprint: &str) -> String {
    let mut d = twin.clone();
    d.name = String::new();
    let key = serde_json::json!({ "version": 1, "domain": d, "preset": preset, "target": target_fingerprint });
    crate::util::sha256_hex(key.to_string().as_bytes())
}

impl<'t> Evaluator<'t> {
    pub fn data_dir(&self) -> PathBuf {
        self.out.join("data")
    }
    fn cache_path(&self, hash: &str) -> PathBuf {
        self.out.join("evals").join(format!("{hash}.json"))
    }

    /// The lowest objective so far (+inf before any).
    pub fn best(&self) -> Option<&Evaluation> {
        // The first of equal objectives: stable for the same sequence.
        self.evaluations.iter().fold(None, |b: Option<&Evaluation>, e| match b {
            Some(b) if b.outcome.objective <= e.outcome.objective => Some(b),
            _ => Some(e),
        })
    }

    /// The twin at parameter values `values`, named after its hash.
    pub fn twin(&self, values: &[f64]) -> (Domain, String) {
        let mut d = self.space.apply(&self.start, values);
        let h = hash(&d, &self.preset, &self.target.fingerprint);
        d.name = format!("{}-{}", self.start.name, &h[..12]);
        (d, h)
    }

    /// Evaluates every point of `points` (parameter values, in the space's order):
    /// cached ones from the cache, the others simulated together; returns their
    /// objectives in order. Interrupted (a stop request) before it is complete: an
    /// error, and what was evaluated is cached.
    pub fn batch(&mut self, points: &[Vec<f64>], on: &mut dyn FnMut(Event)) -> Result<Vec<f64>, CalibrateError> {
        let twins: Vec<(Domain, String)> = points.iter().map(|p| self.twin(p)).collect();
        let mut known: BTreeMap<String, Outcome> = BTreeMap::new();
        for (_, h) in &twins {
            if let Some(o) = self.read_cached(h)? {
                known.insert(h.clone(), o);
            }
        }
        let mut todo: Vec<&Domain> = Vec::new();
        for (d, h) in &twins {
            if !known.contains_key(h) && !todo.iter().any(|t| t.name == d.name) {
                todo.push(d);
            }
        }
        let fresh: Vec<String> = todo.iter().map(|d| d.name.clone()).collect();
        if !todo.is_empty() {
            on(Event::Simulating { n: todo.len() });
            let suite = Suite {
                name: SUITE.into(),
                seed: 0,
                description: None,
                file: self.out.join("calibration.json"),
                domains: Vec::new(),
                recorded: Vec::new(),
                presets: [(PRESET.to_string(), self.preset.clone())].into_iter().collect(),
                benchmark: None,
                sweep: None,
            };
            let data = self.data_dir();
            let status = crate::bench::data::ensure(&self.exe, &suite, &todo, PRESET, &self.preset, &data, &self.out.join("nets"), self.workers, |d, m| on(Event::Sim { domain: d, msg: m }))
                .map_err(|e| CalibrateError::Simulation(e.to_string()))?;
            for d in &todo {
                let h = twins.iter().find(|(t, _)| t.name == d.name).map(|(_, h)| h.clone()).expect("a twin of this batch");
                let o = match status.failed.get(&d.name) {
                    Some(_) if crate::worker::stop_requested() => return Err(self.interrupted()),
                    Some(e) => self.failed(d, &h, e.clone(), [0, 0], [0, 0], 0.0),
                    None => self.score(d, &h, &data.join(&d.name)),
                };
                known.insert(h.clone(), self.write_cached(&o)?);
            }
        }
        let mut out = Vec::new();
        for (d, h) in &twins {
            let o = known[h].clone();
            let eval = Evaluation { index: self.evaluations.len(), cached: !fresh.contains(&d.name), outcome: o };
            out.push(eval.outcome.objective);
            self.evaluations.push(eval);
            let best = self.best().map_or(f64::INFINITY, |b| b.outcome.objective);
            on(Event::Evaluated { eval: self.evaluations.last().expect("just pushed"), best });
        }
        Ok(out)
    }

    pub fn interrupted(&self) -> CalibrateError {
        CalibrateError::Interrupted { done: self.evaluations.len(), dir: self.out.join("evals") }
    }

    fn params_of(&self, d: &Domain) -> BTreeMap<String, f64> {
        self.space
            .params
            .iter()
            .map(|p| (p.name.clone(), d.drivers.params.get(&p.name).and_then(super::params::centre).map_or(f64::NAN, super::params::round4)))
            .collect()
    }

    fn failed(&self, d: &Domain, hash: &str, error: String, windows: [u64; 2], found: [u64; 2], simulated_s: f64) -> Outcome {
        Outcome { hash: hash.to_string(), domain: d.name.clone(), params: self.params_of(d), objective: objective::FAILED, terms: BTreeMap::new(), windows, found, simulated_s, error: Some(error) }
    }

    /// Compares the twin's dataset in `dir` with the target.
    fn score(&self, d: &Domain, hash: &str, dir: &Path) -> Outcome {
        let rec = match crate::dataset::load_record(dir) {
            Ok(r) => r,
            Err(e) => return self.failed(d, hash, e.to_string(), [0, 0], [0, 0], 0.0),
        };
        let (windows, found) = (rec.counts.kept, rec.counts.found);
        let fail = |e: String| self.failed(d, hash, e, windows, found, rec.simulated_s);
        let twin = match crate::dataset::compare::read(dir) {
            Ok(s) => s,
            Err(e) => return fail(e.to_string()),
        };
        if windows.contains(&0) {
            return fail(format!("one class only ({} yield, {} pass windows)", windows[0], windows[1]));
        }
        let c = match crate::dataset::compare::compare_samples(dir, &twin, &self.target.dir, &self.target.samples) {
            Ok(c) => c,
            Err(e) => return fail(e.to_string()),
        };
        let terms = objective::terms(&c, pass_share(found), pass_share(self.target.found));
        if let Some((k, _)) = terms.iter().find(|(_, v)| !(v.distance.is_finite() && v.normalised.is_finite())) {
            return fail(format!("the term {k} is not a finite number"));
        }
        Outcome { hash: hash.to_string(), domain: d.name.clone(), params: self.params_of(d), objective: objective::objective(&terms), terms, windows, found, simulated_s: rec.simulated_s, error: None }
    }

    fn read_cached(&self, hash: &str) -> Result<Option<Outcome>, CalibrateError> {
        let p = self.cache_path(hash);
        match std::fs::read_to_string(&p) {
            Ok(t) => serde_json::from_str(&t).map(Some).map_err(|e| CalibrateError::Io { path: p, msg: format!("a damaged cached evaluation ({e}): remove it and run again") }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(CalibrateError::Io { path: p, msg: e.to_string() }),
        }
    }

    /// Writes `o` to the cache and returns it as read back from its text, so a run
    /// that computed it and a run that finds it cached hold the same numbers.
    fn write_cached(&self, o: &Outcome) -> Result<Outcome, CalibrateError> {
        let p = self.cache_path(&o.hash);
        let text = serde_json::to_string_pretty(o).expect("an outcome serialises") + "\n";
        crate::util::write_atomic(&p, text.as_bytes()).map_err(|e| CalibrateError::Io { path: p.clone(), msg: e.to_string() })?;
        serde_json::from_str(&text).map_err(|e| CalibrateError::Io { path: p, msg: e.to_string() })
    }
}
