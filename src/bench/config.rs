//! The `[benchmark]` section of a scenario file: which splits, methods, seeds, size
//! preset and training options a benchmark grid runs. Parsed from the raw TOML (the
//! scenario parser ignores this table), then validated against the suite's domains and
//! the algorithm registry, so that code after [`BenchConfig::resolve`] never re-checks
//! raw input.
//!
//! ```toml
//! [benchmark]
//! seeds = 3                       # or a list of seed indices, e.g. [0, 1, 2] (default 3)
//! methods = "all"                 # or a list of registry names (default: every one)
//! exclude = []                    # registry names to leave out of "all"
//! preset = "quick"                # extraction + training preset (CLI --preset sets both,
//!                                 # --data-preset / --train-preset one each)
//! ablation_base = "ctsdg"         # optional; default: every method M with
//!                                 # registered variants named "M-..."
//! features = ["raw", "tta"]       # optional: each learned method at each input
//!                                 # representation (nn::features), as M, M@tta,
//!                                 # M@raw+tta; default ["raw"]. A method may also
//!                                 # be listed as "M@tta" itself
//!
//! [[benchmark.split]]             # leave-one-domain-out: each in turn is the target
//! leave_one_out = ["FT-1", "FT-2", "FT-3"]
//! [[benchmark.split]]             # every subset of >= min_size sources -> one target
//! subsets_of = ["FT-1", "FT-2", "FT-3"]
//! min_size = 2                    # default 2
//! target = ["ZS"]
//! [[benchmark.split]]             # one explicit split
//! source = ["FT-1", "FT-2"]
//! target = ["FT-3"]
//! [[benchmark.split]]             # one split per target (sweep suites)
//! source = ["angle-90"]
//! each_target = "others"          # or a list of domains
//! # every split table also takes `group = "..."` (rows averaged together)
//!
//! [benchmark.training.quick]      # shared training loop options per preset
//! max_epochs = 20                 # defaults: `quick` as here, else the paper's
//! patience = 5                    # loop (model::TrainOptions: 500, 20, 16, 0.2)
//! batch_size = 32
//! val_fraction = 0.2
//! hparams = { phase1_epochs = 4 } # applied to every method that has these keys
//!
//! [benchmark.hparams.erm]         # per-method overrides, every preset
//! lr = 0.001
//!
//! [benchmark.tsne]                # t-SNE figure of learned latents
//! methods = ["ctsdg"]             # default: the ablation bases (else the first method)
//! split = "FT-1,FT-2 / FT-3"      # a split's name or index (default: the first)
//! points_per_domain = 200         # default 200
//!
//! [benchmark.in_domain]           # optional: the in-domain ceiling of each target
//! methods = ["erm"]               # or "all" (the benchmark's methods); a method that
//!                                 # needs several source domains is shown as such
//! train_fraction = 0.7            # share of each class trained on (default 0.7)
//! targets = ["FT-1"]              # default: every single target of the splits
//!
//! [benchmark.closed_loop]         # optional: also stream the trained models in SUMO
//! methods = ["ctsdg", "erm"]      # which methods (default: the ablation bases and erm)
//! duration_s = 600                # simulated seconds on each target domain
//! react = true                    # also the reactive-vehicle run (safety, delay)
//!
//! # (in [benchmark]) windows with a cv-tta margin below this many seconds, or on
//! # which cv-tta is wrong, form the interactive column (default 1; `strata`)
//! interactive_margin_s = 1.0
//! ```
//!
//! Splits (and in-domain targets) may name the suite's recorded domains (`[[recorded]]`
//! entries, see `scenario::RecordedDomain`) like simulated ones. Closed-loop jobs need a
//! simulator: a split with a recorded target gets none (listed in
//! [`ClosedLoopSpec::skipped_splits`], said in the report); the in-domain ceiling needs
//! only windows and runs on recorded targets too.
//!
//! Without a `[benchmark]` section a suite runs leave-one-domain-out over all its
//! domains (recorded ones included) with every registered method and 3 seeds.
use crate::algorithms::{self, ALGORITHMS};
use crate::model::TrainOptions;
use crate::scenario::Suite;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// A bad `[benchmark]` section: the file, the dotted field and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{}: {field}: {msg}", file.display())]
pub struct ConfigError {
    pub file: PathBuf,
    pub field: String,
    pub msg: String,
}

/// Raw `[benchmark]` table as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBench {
    seeds: Option<toml::Value>,
    methods: Option<toml::Value>,
    #[serde(default)]
    exclude: Vec<String>,
    preset: Option<String>,
    ablation_base: Option<String>,
    features: Option<Vec<String>>,
    #[serde(default)]
    split: Vec<RawSplit>,
    #[serde(default)]
    training: BTreeMap<String, RawTraining>,
    #[serde(default)]
    hparams: BTreeMap<String, toml::Table>,
    tsne: Option<RawTsne>,
    closed_loop: Option<RawClosedLoop>,
    in_domain: Option<RawInDomain>,
    interactive_margin_s: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInDomain {
    methods: Option<toml::Value>,
    train_fraction: Option<f64>,
    targets: Option<Vec<String>>,
}

/// The in-domain ceiling: each listed method trained on a seeded, class-stratified
/// share `train_fraction` of one target domain (per seed) and scored on the rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InDomainSpec {
    /// Methods that can train on one domain (registry order); each gets jobs.
    pub methods: Vec<String>,
    /// Methods listed that cannot train on a single domain, with the number of source
    /// domains they need (from the registry's typed `TooFewDomains`); no jobs, the
    /// tables say so.
    pub needs_sources: BTreeMap<String, usize>,
    /// Share of each class of the domain trained on, in (0, 1).
    pub train_fraction: f64,
    /// Target domains, suite order.
    pub targets: Vec<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawClosedLoop {
    methods: Option<Vec<String>>,
    duration_s: Option<f64>,
    react: Option<bool>,
}

/// Closed-loop jobs: each listed method's model, trained on a split's sources, streamed
/// on each target domain in SUMO (`stream`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopSpec {
    pub methods: Vec<String>,
    pub duration_s: f64,
    pub react: bool,
    /// Splits with a recorded target domain: no closed-loop jobs (there is no simulator
    /// to stream on), the report says so.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skipped_splits: Vec<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSplit {
    leave_one_out: Option<Vec<String>>,
    subsets_of: Option<Vec<String>>,
    min_size: Option<usize>,
    source: Option<Vec<String>>,
    target: Option<Vec<String>>,
    each_target: Option<toml::Value>,
    group: Option<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTraining {
    max_epochs: Option<usize>,
    patience: Option<usize>,
    batch_size: Option<usize>,
    val_fraction: Option<f64>,
    #[serde(default)]
    hparams: toml::Table,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTsne {
    methods: Option<Vec<String>>,
    split: Option<toml::Value>,
    points_per_domain: Option<usize>,
}

/// Which `[[benchmark.split]]` form made a split: the report compares each target's
/// in-domain ceiling with the splits of one kind at a time (a "gap" row per kind), so
/// that a leave-one-domain-out gap never mixes in other splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SplitKind {
    /// `leave_one_out`: each listed domain in turn is the target, the others the sources.
    LeaveOneOut,
    /// `subsets_of` + `target`: every subset of at least `min_size` sources.
    Subsets,
    /// `source` + `each_target`: one split per target.
    EachTarget,
    /// `source` + `target`: one split as written.
    Explicit,
    /// A plan written before the kinds were recorded, whose splits
    /// [`infer_split_kinds`] could not place.
    #[default]
    Unknown,
}

/// One source/target split of the grid.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitSpec {
    /// Table label, e.g. `FT-1,FT-2 / FT-3`.
    pub name: String,
    /// Rows of one group are averaged together (e.g. `FT` and `ZS` in the paper).
    pub group: String,
    pub source: Vec<String>,
    pub target: Vec<String>,
    /// The form that made the split (absent from plans written before it existed:
    /// `Unknown` until [`infer_split_kinds`]).
    #[serde(default)]
    pub kind: SplitKind,
}

impl SplitSpec {
    fn new(source: Vec<String>, target: Vec<String>, group: String, kind: SplitKind) -> SplitSpec {
        SplitSpec { name: format!("{} / {}", source.join(","), target.join(",")), group, source, target, kind }
    }
}

/// Gives the splits of a plan written before split kinds were recorded (kind
/// `Unknown`) the kind of the form that makes exactly that group of splits: a group
/// whose splits each leave one domain of the same domain set out, every domain once,
/// is `LeaveOneOut`; a group of two or more splits with the same targets whose sources
/// are every subset of at least the smallest source size of their union is `Subsets`.
/// Other groups stay `Unknown`. Plans that record kinds are left as they are.
pub fn infer_split_kinds(splits: &mut [SplitSpec]) {
    let mut groups: Vec<String> = Vec::new();
    for s in splits.iter() {
        if !groups.contains(&s.group) {
            groups.push(s.group.clone());
        }
    }
    for g in groups {
        let idx: Vec<usize> = (0..splits.len()).filter(|&i| splits[i].group == g).collect();
        if idx.iter().any(|&i| splits[i].kind != SplitKind::Unknown) {
            continue;
        }
        let sorted = |v: &[String]| {
            let mut v = v.to_vec();
            v.sort();
            v
        };
        let of = |i: usize| &splits[i];
        // Leave-one-domain-out: the same domain set, each domain the one target once.
        let all = |i: usize| sorted(&[of(i).source.clone(), of(i).target.clone()].concat());
        let mut targets: Vec<String> = idx.iter().filter_map(|&i| of(i).target.first().cloned()).collect();
        targets.sort();
        let lodo = idx.len() >= 2
            && idx.iter().all(|&i| of(i).target.len() == 1 && all(i) == all(idx[0]))
            && targets == all(idx[0])
            && targets.windows(2).all(|w| w[0] != w[1]);
        // Subsets: the same targets, sources = every subset of their union of at least
        // the smallest size.
        let union = {
            let mut u: Vec<String> = idx.iter().flat_map(|&i| of(i).source.clone()).collect();
            u.sort();
            u.dedup();
            u
        };
        let min = idx.iter().map(|&i| of(i).source.len()).min().unwrap_or(0);
        let n = union.len();
        let expected: usize = (min..=n).map(|k| n_choose_k(n, k)).sum();
        let mut sources: Vec<Vec<String>> = idx.iter().map(|&i| sorted(&of(i).source)).collect();
        sources.sort();
        sources.dedup();
        let subsets = !lodo
            && idx.len() >= 2
            && min >= 1
            && n <= 12
            && idx.iter().all(|&i| sorted(&of(i).target) == sorted(&of(idx[0]).target) && of(i).source.iter().all(|d| !of(i).target.contains(d)))
            && sources.len() == idx.len()
            && idx.len() == expected;
        let kind = if lodo {
            SplitKind::LeaveOneOut
        } else if subsets {
            SplitKind::Subsets
        } else {
            continue;
        };
        for &i in &idx {
            splits[i].kind = kind;
        }
    }
}

/// Options of the t-SNE figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TsneSpec {
    pub methods: Vec<String>,
    /// Index into the plan's splits.
    pub split: usize,
    /// Windows drawn per domain (source and target alike).
    pub points_per_domain: usize,
}

/// Which methods form the ablation table: the base and its registered variants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ablation {
    pub base: String,
    pub variants: Vec<String>,
}

/// A validated benchmark section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchConfig {
    pub splits: Vec<SplitSpec>,
    /// Registry order.
    pub methods: Vec<String>,
    /// Seed indices; each job's training seed is derived from the suite seed and this.
    pub seeds: Vec<u64>,
    /// Extraction preset of the datasets.
    pub preset: String,
    /// Training preset: whose `[benchmark.training.*]` table (or built-in loop) gives
    /// `options` (an extraction preset's name; by default the same as `preset`).
    #[serde(default)]
    pub train_preset: String,
    /// Training options for the chosen training preset.
    pub options: TrainOptions,
    /// Hyperparameter overrides per method (preset-wide keys merged in, for methods
    /// that have them).
    pub hparams: BTreeMap<String, serde_json::Map<String, serde_json::Value>>,
    pub ablations: Vec<Ablation>,
    pub tsne: TsneSpec,
    #[serde(default)]
    pub closed_loop: Option<ClosedLoopSpec>,
    #[serde(default)]
    pub in_domain: Option<InDomainSpec>,
    /// Methods of the grid that are reference predictors (registry `reference`), in
    /// grid order: labelled as references in every table and plot.
    #[serde(default)]
    pub references: Vec<String>,
    /// The recorded (`[[recorded]]`) domains among the splits' and in-domain domains,
    /// suite order: read as they are, never simulated, marked in the tables.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recorded: Vec<String>,
    /// Windows whose cv-tta margin is below this (seconds), or on which cv-tta is
    /// wrong, are *interactive* (`strata`; default 1 s).
    #[serde(default = "default_interactive_margin")]
    pub interactive_margin_s: f64,
}

fn default_interactive_margin() -> f64 {
    crate::strata::DEFAULT_INTERACTIVE_MARGIN_S
}

/// The preset's training options when the file does not give them: the paper's loop
/// for `full`, and for `quick` a short run that keeps the whole paper grid within
/// minutes on two cores (see the README's measured figures).
pub fn default_training(preset: &str) -> (TrainOptions, serde_json::Map<String, serde_json::Value>) {
    let d = TrainOptions::default();
    match preset {
        "quick" => {
            let mut h = serde_json::Map::new();
            h.insert("phase1_epochs".into(), serde_json::json!(4));
            (TrainOptions { max_epochs: 20, patience: 5, batch_size: 32, ..d }, h)
        }
        _ => (d, serde_json::Map::new()),
    }
}

/// The suite's `[benchmark]` table, checked against its schema (absent: `None`).
fn read_raw(suite: &Suite) -> Result<Option<RawBench>, ConfigError> {
    let Some(v) = &suite.benchmark else { return Ok(None) };
    let raw: RawBench = serde_path_to_error::deserialize(v.clone()).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { "benchmark".to_string() } else { format!("benchmark.{path}") };
        ConfigError { file: suite.file.clone(), field, msg: e.into_inner().to_string().lines().next().unwrap_or("").to_string() }
    })?;
    Ok(Some(raw))
}

fn toml_to_json(t: &toml::Table) -> serde_json::Map<String, serde_json::Value> {
    match serde_json::to_value(t).expect("TOML values convert to JSON") {
        serde_json::Value::Object(m) => m,
        _ => unreachable!(),
    }
}

impl BenchConfig {
    /// Reads and validates the `[benchmark]` section of `suite.file` for `preset`
    /// (`None`: the section's `preset`, else `quick`).
    pub fn load(suite: &Suite, preset: Option<&str>) -> Result<BenchConfig, ConfigError> {
        Self::load_presets(suite, preset, preset)
    }

    /// Like [`Self::load`], with the extraction (`data`) and training (`train`) presets
    /// chosen apart; each defaults to the section's `preset`, else `quick`.
    pub fn load_presets(suite: &Suite, data: Option<&str>, train: Option<&str>) -> Result<BenchConfig, ConfigError> {
        let raw = read_raw(suite)?.unwrap_or_default();
        Self::resolve(raw, suite, data, train)
    }

    fn resolve(raw: RawBench, suite: &Suite, preset: Option<&str>, train: Option<&str>) -> Result<BenchConfig, ConfigError> {
        let file = &suite.file;
        let err = |field: &str, msg: String| ConfigError { file: file.clone(), field: format!("benchmark.{field}"), msg };
        let names: Vec<&str> = suite.all_domain_names();
        let check_domains = |field: &str, ds: &[String]| -> Result<(), ConfigError> {
            if ds.is_empty() {
                return Err(err(field, "is empty".into()));
            }
            for d in ds {
                if !names.contains(&d.as_str()) {
                    return Err(err(field, format!("no domain '{d}' in the suite (domains: {})", names.join(", "))));
                }
            }
            let mut seen = ds.to_vec();
            seen.sort();
            seen.dedup();
            if seen.len() != ds.len() {
                return Err(err(field, "names a domain twice".into()));
            }
            Ok(())
        };

        // Splits.
        let mut splits: Vec<SplitSpec> = Vec::new();
        let raw_splits = if raw.split.is_empty() {
            vec![RawSplit { leave_one_out: Some(names.iter().map(|s| s.to_string()).collect()), ..Default::default() }]
        } else {
            raw.split.clone()
        };
        for (i, s) in raw_splits.iter().enumerate() {
            let f = |k: &str| format!("split[{i}].{k}");
            let forms = [s.leave_one_out.is_some(), s.subsets_of.is_some(), s.each_target.is_some(), s.source.is_some() && s.subsets_of.is_none() && s.each_target.is_none()];
            let n_forms = forms.iter().filter(|&&b| b).count();
            if n_forms != 1 {
                return Err(err(&format!("split[{i}]"), "give exactly one of `leave_one_out`, `subsets_of` (with `target`), `source` + `each_target`, or `source` + `target`".into()));
            }
            if let Some(ds) = &s.leave_one_out {
                check_domains(&f("leave_one_out"), ds)?;
                if ds.len() < 2 {
                    return Err(err(&f("leave_one_out"), format!("needs at least 2 domains, got {}", ds.len())));
                }
                if s.source.is_some() || s.target.is_some() || s.min_size.is_some() {
                    return Err(err(&format!("split[{i}]"), "`leave_one_out` takes no `source`, `target` or `min_size`".into()));
                }
                let group = s.group.clone().unwrap_or_else(|| "leave-one-domain-out".into());
                for t in ds {
                    let src: Vec<String> = ds.iter().filter(|d| *d != t).cloned().collect();
                    splits.push(SplitSpec::new(src, vec![t.clone()], group.clone(), SplitKind::LeaveOneOut));
                }
            } else if let Some(ds) = &s.subsets_of {
                check_domains(&f("subsets_of"), ds)?;
                let target = s.target.clone().ok_or_else(|| err(&f("target"), "missing (subsets_of needs a target)".into()))?;
                check_domains(&f("target"), &target)?;
                if let Some(t) = target.iter().find(|t| ds.contains(t)) {
                    return Err(err(&f("target"), format!("'{t}' is also in subsets_of")));
                }
                let min = s.min_size.unwrap_or(2);
                if min == 0 || min > ds.len() {
                    return Err(err(&f("min_size"), format!("must be in [1, {}], got {min}", ds.len())));
                }
                if ds.len() > 12 {
                    return Err(err(&f("subsets_of"), format!("at most 12 domains, got {}", ds.len())));
                }
                let group = s.group.clone().unwrap_or_else(|| target.join(","));
                // Subsets by size, then in the order the domains are listed.
                for size in min..=ds.len() {
                    for mask in 0u32..(1 << ds.len()) {
                        if mask.count_ones() as usize == size {
                            let src: Vec<String> = ds.iter().enumerate().filter(|(j, _)| mask & (1 << j) != 0).map(|(_, d)| d.clone()).collect();
                            splits.push(SplitSpec::new(src, target.clone(), group.clone(), SplitKind::Subsets));
                        }
                    }
                }
                // Within a size, lexicographic order of the listed positions.
                let start = splits.len() - (min..=ds.len()).map(|k| n_choose_k(ds.len(), k)).sum::<usize>();
                let pos = |d: &String| ds.iter().position(|x| x == d).unwrap();
                splits[start..].sort_by(|a, b| a.source.len().cmp(&b.source.len()).then_with(|| a.source.iter().map(pos).cmp(b.source.iter().map(pos))));
            } else if let Some(each) = &s.each_target {
                let source = s.source.clone().unwrap_or_default();
                check_domains(&f("source"), &source)?;
                if s.target.is_some() {
                    return Err(err(&format!("split[{i}]"), "give `each_target` or `target`, not both".into()));
                }
                let targets: Vec<String> = match each {
                    toml::Value::String(x) if x == "others" => names.iter().filter(|d| !source.iter().any(|s| s == *d)).map(|s| s.to_string()).collect(),
                    toml::Value::Array(a) => a
                        .iter()
                        .map(|v| v.as_str().map(str::to_string).ok_or_else(|| err(&f("each_target"), "must be \"others\" or a list of domain names".into())))
                        .collect::<Result<_, _>>()?,
                    _ => return Err(err(&f("each_target"), "must be \"others\" or a list of domain names".into())),
                };
                check_domains(&f("each_target"), &targets)?;
                let group = s.group.clone().unwrap_or_else(|| format!("from {}", source.join(",")));
                for t in targets {
                    if source.contains(&t) {
                        return Err(err(&f("each_target"), format!("'{t}' is also a source")));
                    }
                    splits.push(SplitSpec::new(source.clone(), vec![t], group.clone(), SplitKind::EachTarget));
                }
            } else {
                let source = s.source.clone().unwrap_or_default();
                check_domains(&f("source"), &source)?;
                let target = s.target.clone().ok_or_else(|| err(&f("target"), "missing".into()))?;
                check_domains(&f("target"), &target)?;
                if let Some(t) = target.iter().find(|t| source.contains(t)) {
                    return Err(err(&f("target"), format!("'{t}' is also a source")));
                }
                splits.push(SplitSpec::new(source, target, s.group.clone().unwrap_or_else(|| "splits".into()), SplitKind::Explicit));
            }
        }
        for (i, a) in splits.iter().enumerate() {
            if splits[..i].iter().any(|b| b.name == a.name) {
                return Err(err("split", format!("split '{}' appears twice", a.name)));
            }
        }

        // Methods, in registry order.
        let registry: Vec<&str> = ALGORITHMS.iter().map(|e| e.name).collect();
        let known = |field: &str, m: &str| -> Result<(), ConfigError> {
            algorithms::find(m).map(|_| ()).map_err(|e| err(field, e.to_string()))
        };
        let chosen: Vec<String> = match &raw.methods {
            None => registry.iter().map(|s| s.to_string()).collect(),
            Some(toml::Value::String(s)) if s == "all" => registry.iter().map(|s| s.to_string()).collect(),
            Some(toml::Value::Array(a)) => {
                let mut out = Vec::new();
                for v in a {
                    let m = v.as_str().ok_or_else(|| err("methods", "must be \"all\" or a list of method names".into()))?;
                    known("methods", m)?;
                    if out.iter().any(|x| x == m) {
                        return Err(err("methods", format!("'{m}' is listed twice")));
                    }
                    out.push(m.to_string());
                }
                out
            }
            Some(_) => return Err(err("methods", "must be \"all\" or a list of method names".into())),
        };
        for m in &raw.exclude {
            known("exclude", m)?;
        }
        let methods: Vec<String> = chosen.into_iter().filter(|m| !raw.exclude.contains(m)).collect();
        let methods = expand_features(&methods, raw.features.as_deref(), &err)?;
        if methods.is_empty() {
            return Err(err("methods", "no methods left to run".into()));
        }

        // Seeds.
        let seeds: Vec<u64> = match &raw.seeds {
            None => (0..3).collect(),
            Some(toml::Value::Integer(n)) if (1..=1000).contains(n) => (0..*n as u64).collect(),
            Some(toml::Value::Integer(n)) => return Err(err("seeds", format!("must be in [1, 1000], got {n}"))),
            Some(toml::Value::Array(a)) if !a.is_empty() => {
                let mut out = Vec::new();
                for v in a {
                    match v.as_integer() {
                        Some(i) if i >= 0 && !out.contains(&(i as u64)) => out.push(i as u64),
                        _ => return Err(err("seeds", format!("must hold distinct non-negative integers, got {v}"))),
                    }
                }
                out
            }
            Some(_) => return Err(err("seeds", "must be a count (e.g. 3) or a non-empty list of seed indices".into())),
        };

        // Preset and training options.
        let preset = preset.map(str::to_string).or(raw.preset.clone()).unwrap_or_else(|| "quick".into());
        let train_preset = train.map(str::to_string).or(raw.preset.clone()).unwrap_or_else(|| "quick".into());
        for (p, what) in [(&preset, "extraction"), (&train_preset, "training")] {
            if !suite.presets.contains_key(p) {
                return Err(err("preset", format!("no {what} preset '{p}' (available: {})", suite.presets.keys().cloned().collect::<Vec<_>>().join(", "))));
            }
        }
        for k in raw.training.keys() {
            if !suite.presets.contains_key(k) {
                return Err(err(&format!("training.{k}"), format!("no extraction preset '{k}' (available: {})", suite.presets.keys().cloned().collect::<Vec<_>>().join(", "))));
            }
        }
        let (mut options, mut preset_hparams) = default_training(&train_preset);
        if let Some(t) = raw.training.get(&train_preset) {
            let f = |k: &str| format!("training.{train_preset}.{k}");
            options.max_epochs = t.max_epochs.unwrap_or(options.max_epochs);
            options.patience = t.patience.unwrap_or(options.patience);
            options.batch_size = t.batch_size.unwrap_or(options.batch_size);
            options.val_fraction = t.val_fraction.unwrap_or(options.val_fraction);
            options.validate().map_err(|e| match e {
                crate::model::ModelError::OptionRange { field, msg } => err(&f(field), format!("{field} {msg}")),
                e => err(&f("(table)"), e.to_string()),
            })?;
            for (k, v) in toml_to_json(&t.hparams) {
                if !ALGORITHMS.iter().any(|e| e.accepts(&k)) {
                    return Err(err(&f(&format!("hparams.{k}")), "no registered method has this hyperparameter".into()));
                }
                preset_hparams.insert(k, v);
            }
        }
        for k in raw.hparams.keys() {
            known(&format!("hparams.{k}"), k)?;
        }
        let mut hparams = BTreeMap::new();
        for m in &methods {
            let entry = algorithms::find(m).expect("checked above");
            let mut h = serde_json::Map::new();
            for (k, v) in &preset_hparams {
                if entry.accepts(k) {
                    h.insert(k.clone(), v.clone());
                }
            }
            // A representation variant `M@F` takes M's table, then its own.
            let base = m.split_once('@').map_or(m.as_str(), |(b, _)| b);
            let tables = if base == m { vec![m.as_str()] } else { vec![base, m.as_str()] };
            for name in tables {
                let Some(t) = raw.hparams.get(name) else { continue };
                for (k, v) in toml_to_json(t) {
                    if !entry.accepts(&k) {
                        return Err(err(&format!("hparams.{name}.{k}"), format!("'{m}' has no such hyperparameter")));
                    }
                    h.insert(k, v);
                }
            }
            // Build once on dummy sizes so that bad values fail here, naming the field.
            let resolved = entry.resolve_hparams(&h);
            if let Err(e) = (entry.build)(&algorithms::InputSpec::default(), 2, &resolved, 0) {
                return Err(err(&format!("hparams.{m}"), e.to_string()));
            }
            hparams.insert(m.clone(), h);
        }

        // Ablations: a base and its registered `base-*` variants that are in the grid.
        let bases: Vec<String> = match &raw.ablation_base {
            Some(b) => {
                known("ablation_base", b)?;
                vec![b.clone()]
            }
            None => methods.iter().filter(|m| methods.iter().any(|v| v.starts_with(&format!("{m}-")))).cloned().collect(),
        };
        let ablations: Vec<Ablation> = bases
            .into_iter()
            .filter(|b| methods.contains(b))
            .map(|b| Ablation { variants: methods.iter().filter(|v| v.starts_with(&format!("{b}-"))).cloned().collect(), base: b })
            .filter(|a| !a.variants.is_empty())
            .collect();

        // t-SNE.
        let rt = raw.tsne.clone().unwrap_or_default();
        let tsne_methods = match rt.methods {
            Some(ms) => {
                for m in &ms {
                    if !methods.contains(m) {
                        return Err(err("tsne.methods", format!("'{m}' is not among the benchmark's methods ({})", methods.join(", "))));
                    }
                }
                ms
            }
            None if !ablations.is_empty() => ablations.iter().map(|a| a.base.clone()).collect(),
            None => vec![methods[0].clone()],
        };
        let tsne_split = match &rt.split {
            None => 0,
            Some(toml::Value::Integer(i)) if *i >= 0 && (*i as usize) < splits.len() => *i as usize,
            Some(toml::Value::String(name)) => splits.iter().position(|s| &s.name == name).ok_or_else(|| {
                err("tsne.split", format!("no split '{name}' (splits: {})", splits.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join("; ")))
            })?,
            Some(v) => return Err(err("tsne.split", format!("must be a split name or an index in [0, {}), got {v}", splits.len()))),
        };
        let ppd = rt.points_per_domain.unwrap_or(200);
        if !(10..=5000).contains(&ppd) {
            return Err(err("tsne.points_per_domain", format!("must be in [10, 5000], got {ppd}")));
        }
        // Closed loop.
        let closed_loop = match &raw.closed_loop {
            None => None,
            Some(c) => {
                let ms = match &c.methods {
                    Some(ms) => {
                        for m in ms {
                            if !methods.contains(m) {
                                return Err(err("closed_loop.methods", format!("'{m}' is not among the benchmark's methods ({})", methods.join(", "))));
                            }
                        }
                        ms.clone()
                    }
                    None => methods.iter().filter(|m| ablations.iter().any(|a| &a.base == *m) || *m == "erm").cloned().collect(),
                };
                if ms.is_empty() {
                    return Err(err("closed_loop.methods", "no methods to stream".into()));
                }
                let d = c.duration_s.unwrap_or(600.0);
                if !(30.0..=86_400.0).contains(&d) {
                    return Err(err("closed_loop.duration_s", format!("must be in [30, 86400], got {d}")));
                }
                let skipped_splits = splits.iter().filter(|s| s.target.iter().any(|t| suite.recorded_domain(t).is_some())).map(|s| s.name.clone()).collect();
                Some(ClosedLoopSpec { methods: ms, duration_s: d, react: c.react.unwrap_or(true), skipped_splits })
            }
        };
        let in_domain = match &raw.in_domain {
            None => None,
            Some(r) => Some(resolve_in_domain(r, &splits, &methods, &hparams, suite, &err)?),
        };
        let references = methods.iter().filter(|m| algorithms::find(m).is_ok_and(|e| e.reference)).cloned().collect();
        let interactive_margin_s = raw.interactive_margin_s.unwrap_or(crate::strata::DEFAULT_INTERACTIVE_MARGIN_S);
        if !(interactive_margin_s > 0.0 && interactive_margin_s <= crate::strata::MARGIN_CAP_S) {
            return Err(err("interactive_margin_s", format!("must be in (0, {}] seconds, got {interactive_margin_s}", crate::strata::MARGIN_CAP_S)));
        }
        let in_domain_uses = |d: &String| in_domain.as_ref().is_some_and(|i: &InDomainSpec| i.targets.contains(d));
        let recorded = suite
            .recorded
            .iter()
            .map(|r| &r.name)
            .filter(|d| in_domain_uses(d) || splits.iter().any(|s| s.source.contains(d) || s.target.contains(d)))
            .cloned()
            .collect();
        Ok(BenchConfig {
            splits,
            methods,
            seeds,
            preset,
            train_preset,
            options,
            hparams,
            ablations,
            tsne: TsneSpec { methods: tsne_methods, split: tsne_split, points_per_domain: ppd },
            closed_loop,
            in_domain,
            references,
            recorded,
            interactive_margin_s,
        })
    }

    /// Domains any split (or the in-domain ceiling) uses, in suite order.
    pub fn domains_used<'a>(&self, suite: &'a Suite) -> Vec<&'a crate::scenario::Domain> {
        let in_domain = |d: &String| self.in_domain.as_ref().is_some_and(|i| i.targets.contains(d));
        suite.domains.iter().filter(|d| in_domain(&d.name) || self.splits.iter().any(|s| s.source.contains(&d.name) || s.target.contains(&d.name))).collect()
    }

    /// The recorded domains any split (or the in-domain ceiling) uses, suite order.
    pub fn recorded_used<'a>(&self, suite: &'a Suite) -> Vec<&'a crate::scenario::RecordedDomain> {
        suite.recorded.iter().filter(|r| self.recorded.contains(&r.name)).collect()
    }

    /// Whether `domain` is a recorded domain of this grid.
    pub fn is_recorded(&self, domain: &str) -> bool {
        self.recorded.iter().any(|r| r == domain)
    }

    /// Whether `method` is a reference predictor.
    pub fn is_reference(&self, method: &str) -> bool {
        self.references.iter().any(|r| r == method)
    }
}

/// Validates `[benchmark.in_domain]`: methods among the grid's, each probed on one
/// source domain (a typed `TooFewDomains` moves it to `needs_sources`), the fraction,
/// and the targets (default: every single target of the splits, in suite order).
fn resolve_in_domain(
    r: &RawInDomain,
    splits: &[SplitSpec],
    methods: &[String],
    hparams: &BTreeMap<String, serde_json::Map<String, serde_json::Value>>,
    suite: &Suite,
    err: &dyn Fn(&str, String) -> ConfigError,
) -> Result<InDomainSpec, ConfigError> {
    let listed: Vec<String> = match &r.methods {
        None => vec!["erm".to_string()],
        Some(toml::Value::String(s)) if s == "all" => methods.to_vec(),
        Some(toml::Value::Array(a)) => {
            let mut out: Vec<String> = Vec::new();
            for v in a {
                let m = v.as_str().ok_or_else(|| err("in_domain.methods", "must be \"all\" or a list of method names".into()))?;
                if !methods.iter().any(|x| x == m) {
                    return Err(err("in_domain.methods", format!("'{m}' is not among the benchmark's methods ({})", methods.join(", "))));
                }
                if out.iter().any(|x| x == m) {
                    return Err(err("in_domain.methods", format!("'{m}' is listed twice")));
                }
                out.push(m.to_string());
            }
            out
        }
        Some(_) => return Err(err("in_domain.methods", "must be \"all\" or a list of method names".into())),
    };
    if !methods.iter().any(|m| listed.contains(m)) {
        return Err(err("in_domain.methods", format!("none of the listed methods is in the grid ({})", methods.join(", "))));
    }
    let mut trainable = Vec::new();
    let mut needs_sources = BTreeMap::new();
    for m in methods.iter().filter(|m| listed.contains(m)) {
        let entry = algorithms::find(m).expect("grid methods are registered");
        let resolved = entry.resolve_hparams(hparams.get(m).unwrap_or(&serde_json::Map::new()));
        match (entry.build)(&algorithms::InputSpec::default(), 1, &resolved, 0) {
            Err(algorithms::AlgorithmError::TooFewDomains { needed, .. }) => {
                needs_sources.insert(m.clone(), needed);
            }
            Ok(_) => trainable.push(m.clone()),
            Err(e) => return Err(err(&format!("in_domain.methods.{m}"), e.to_string())),
        }
    }
    let train_fraction = r.train_fraction.unwrap_or(0.7);
    if !(train_fraction > 0.0 && train_fraction < 1.0) {
        return Err(err("in_domain.train_fraction", format!("must be in (0, 1), got {train_fraction}")));
    }
    let names: Vec<&str> = suite.all_domain_names();
    let targets: Vec<String> = match &r.targets {
        Some(ts) => {
            if ts.is_empty() {
                return Err(err("in_domain.targets", "is empty".into()));
            }
            for t in ts {
                if !names.contains(&t.as_str()) {
                    return Err(err("in_domain.targets", format!("no domain '{t}' in the suite (domains: {})", names.join(", "))));
                }
            }
            names.iter().filter(|d| ts.iter().any(|t| t == *d)).map(|d| d.to_string()).collect()
        }
        None => names.iter().filter(|d| splits.iter().any(|s| s.target.len() == 1 && s.target[0] == **d)).map(|d| d.to_string()).collect(),
    };
    if targets.is_empty() {
        return Err(err("in_domain.targets", "no split has a single target domain; list the targets".into()));
    }
    Ok(InDomainSpec { methods: trainable, needs_sources, train_fraction, targets })
}

/// The grid's methods with each learned method followed by its representation
/// variants `M@F` for every `F` of `features` other than `raw` (`raw` keeps `M`
/// itself; without `raw` the plain `M` is dropped). `None`: the methods as listed.
fn expand_features(methods: &[String], features: Option<&[String]>, err: &dyn Fn(&str, String) -> ConfigError) -> Result<Vec<String>, ConfigError> {
    let Some(fs) = features else { return Ok(methods.to_vec()) };
    if fs.is_empty() {
        return Err(err("features", "is empty (default [\"raw\"])".into()));
    }
    let mut parsed = Vec::new();
    for f in fs {
        let v: crate::nn::features::Features = serde_json::from_value(serde_json::Value::String(f.clone())).map_err(|_| err("features", format!("'{f}' is not an input representation (raw, tta, raw+tta)")))?;
        if parsed.contains(&v) {
            return Err(err("features", format!("'{f}' is listed twice")));
        }
        parsed.push(v);
    }
    let mut out: Vec<String> = Vec::new();
    for m in methods {
        let entry = algorithms::find(m).map_err(|e| err("methods", e.to_string()))?;
        if entry.reference || !entry.features.is_raw() {
            out.push(m.clone());
            continue;
        }
        for f in &parsed {
            let v = algorithms::variant_name(m, *f);
            if !out.contains(&v) {
                out.push(v);
            }
        }
    }
    Ok(out)
}

fn n_choose_k(n: usize, k: usize) -> usize {
    (0..k).fold(1, |acc, i| acc * (n - i) / (i + 1))
}

/// For sweep suites: the swept field and, per member domain, its value's label and
/// number (read from the `[[sweep]]` tables' `name` pattern and `vary`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepInfo {
    /// Dotted field, e.g. `paths.intersect_angle_deg`.
    pub vary: String,
    /// Domain -> (label as in the name, numeric value when it parses).
    pub members: BTreeMap<String, (String, Option<f64>)>,
}

/// The suite's first `[[sweep]]` table, if any, with the suite's domains matched to its
/// name pattern.
pub fn sweep_info(suite: &Suite) -> Result<Option<SweepInfo>, ConfigError> {
    let Some(first) = &suite.sweep else { return Ok(None) };
    let (Some(pattern), Some(vary)) = (first.get("name").and_then(|v| v.as_str()), first.get("vary").and_then(|v| v.as_str())) else {
        return Ok(None);
    };
    let (pre, post) = pattern.split_once("{value}").unwrap_or((pattern, ""));
    let mut members = BTreeMap::new();
    for d in suite.all_domain_names() {
        if let Some(label) = d.strip_prefix(pre).and_then(|r| r.strip_suffix(post)) {
            let num = label.trim_end_matches(|c: char| c.is_alphabetic() || c == '/').parse::<f64>().ok();
            members.insert(d.to_string(), (label.to_string(), num));
        }
    }
    Ok(Some(SweepInfo { vary: vary.to_string(), members }))
}
