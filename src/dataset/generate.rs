//! Dataset runs: one domain simulated in-process with extraction ([`run_domain`]),
//! and several domains at once in `sim-worker` processes of the shared pool
//! ([`run_pool`], [`crate::worker`]; libsumo holds one simulation per process). Each
//! run writes `<out>/<domain>/` with `interactions.csv`, `windows.csv`, `domain.json`,
//! `rejections.csv` (every rejected candidate pair and why) and a self-contained
//! replay (`sim.sumocfg`, `net.net.xml`, `routes.rou.xml`):
//! `sumo -c sim.sumocfg` replays the same vehicles.
use crate::dataset::{self, DatasetRecord};
use crate::extract::{ExtractConfig, Extractor};
use crate::netgen::{self, DomainNet, DomainRecord};
use crate::scenario::{Domain, Preset};
use crate::sim::highway_env::{HighwayEnv, HwyRun, HwyZone};
use crate::sim::sumo::{Sumo, SumoRun, SumoZone};
use crate::sim::{Backend, Observation, SimError};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Netgen(#[from] netgen::NetgenError),
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
    #[error("{path}: {msg}")]
    Io { path: PathBuf, msg: String },
    #[error("domain {domain}: worker failed: {msg}")]
    Worker { domain: String, msg: String },
}

fn io(path: &Path, e: impl std::fmt::Display) -> RunError {
    RunError::Io { path: path.to_path_buf(), msg: e.to_string() }
}

/// Progress of a running domain.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Progress {
    pub domain: String,
    pub t_s: f64,
    pub limit_s: f64,
    pub kept: [u64; 2],
    pub wanted: usize,
    /// Steps simulated and calls into the simulator's API so far (see `perf sim`).
    #[serde(default)]
    pub steps: u64,
    #[serde(default)]
    pub api_calls: u64,
}

/// Reads route id -> edges from a routes file.
pub fn read_routes(path: &Path) -> Result<HashMap<String, Vec<String>>, RunError> {
    let text = std::fs::read_to_string(path).map_err(|e| io(path, e))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| io(path, e))?;
    Ok(doc
        .descendants()
        .filter(|n| n.has_tag_name("route"))
        .filter_map(|n| Some((n.attribute("id")?.to_string(), n.attribute("edges")?.split_whitespace().map(str::to_string).collect())))
        .collect())
}

/// A directory prepared for one simulation of a built domain.
pub struct RunDir {
    pub rec: DomainRecord,
    /// The `sim.sumocfg` written into the directory.
    pub cfg: PathBuf,
    pub seed: u32,
    /// The domain's extraction settings under the preset (its overrides applied).
    pub extraction: ExtractConfig,
    /// How to start the domain's backend.
    pub backend: Prepared,
}

/// A backend ready to start on a run directory.
pub enum Prepared {
    Sumo { run: SumoRun, zone: SumoZone },
    HighwayEnv { run: HwyRun, zone: HwyZone },
}

impl RunDir {
    /// The conflict point, recorded in every sample.
    pub fn conflict(&self) -> crate::math::Vec2 {
        crate::math::Vec2::new(self.rec.geometry.conflict_x_m, self.rec.geometry.conflict_y_m)
    }

    /// Reads only what extraction needs (SUMO: vehicles up to
    /// [`crate::sim::sumo::EXTRACTION_PAST_M`] past the conflict point, see
    /// [`SumoZone::extraction_only`]); the closed loop keeps the whole zone.
    pub fn for_extraction(mut self) -> RunDir {
        if let Prepared::Sumo { zone, .. } = &mut self.backend {
            *zone = zone.clone().extraction_only(crate::sim::sumo::EXTRACTION_PAST_M);
        }
        self
    }

    /// Starts the domain's backend. `sumo_extra`: extra SUMO command-line options
    /// (output devices), ignored by other backends.
    pub fn start(&self, sumo_extra: &[String]) -> Result<Box<dyn Backend>, SimError> {
        match &self.backend {
            Prepared::Sumo { run, zone } => {
                let mut run = run.clone();
                run.extra.extend(sumo_extra.iter().cloned());
                Ok(Box::new(Sumo::start(&run, zone.clone())?))
            }
            Prepared::HighwayEnv { run, zone } => Ok(Box::new(HighwayEnv::start(run, zone.clone(), netgen::STEP_S)?)),
        }
    }
}

/// Copies the net into `dir`, writes routes whose flows last until the preset's time
/// limit (so that runs of different lengths see the same vehicles) and a sumocfg
/// ending at `end_s`, and builds the extraction zone.
pub fn prepare_run_dir(net_dir: &Path, dir: &Path, preset: &Preset, end_s: f64) -> Result<RunDir, RunError> {
    let rec = DomainRecord::load(net_dir)?;
    if rec.domain.backend == crate::sim::BackendKind::HighwayEnv {
        return prepare_highway_env(rec, net_dir, dir, preset);
    }
    let d = &rec.domain;
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    std::fs::copy(net_dir.join(&rec.files.net), dir.join(&rec.files.net)).map_err(|e| io(&net_dir.join(&rec.files.net), e))?;
    let mut long = d.clone();
    long.duration_s = preset.time_limit_s;
    let routes_xml = netgen::xml_routes(&long, &d.topology.build(&d.topology_params()));
    std::fs::write(dir.join(&rec.files.routes), routes_xml).map_err(|e| io(&dir.join(&rec.files.routes), e))?;
    let seed = netgen::sumo_seed(d);
    let cfg = dir.join(netgen::CFG_FILE);
    std::fs::write(&cfg, netgen::xml_sumocfg(&rec.files.net, &rec.files.routes, end_s, seed)).map_err(|e| io(&cfg, e))?;
    let routes = read_routes(&dir.join(&rec.files.routes))?;
    let extraction = d.extract_config(preset);
    let net_path = dir.join(&rec.files.net);
    let net = crate::netxml::Net::load(&net_path).map_err(|e| io(&net_path, e))?;
    let zone = SumoZone::new(&net, &rec.geometry, &routes, crate::extract::observe_distance_m(&extraction, d.speed_limit_mps));
    let run = SumoRun { cfg: cfg.clone(), step_s: netgen::STEP_S, extra: Vec::new() };
    Ok(RunDir { rec, cfg, seed, extraction, backend: Prepared::Sumo { run, zone } })
}

/// A highway-env run directory: the domain's `road.json` with vehicles arriving until
/// the preset's time limit (so that runs of different lengths see the same vehicles).
fn prepare_highway_env(rec: DomainRecord, net_dir: &Path, dir: &Path, preset: &Preset) -> Result<RunDir, RunError> {
    let d = &rec.domain;
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let mut rf = netgen::highway_env::load_road(net_dir)?;
    rf.demand_end_s = preset.time_limit_s;
    let cfg = crate::sim::highway_env::road_path(dir);
    crate::util::write_atomic(&cfg, (serde_json::to_string_pretty(&rf).unwrap() + "\n").as_bytes()).map_err(|e| io(&cfg, e))?;
    let extraction = d.extract_config(preset);
    let zone = HwyZone::new(&rec.geometry, crate::extract::observe_distance_m(&extraction, d.speed_limit_mps));
    let seed = rf.seed;
    Ok(RunDir { rec, cfg: cfg.clone(), seed, extraction, backend: Prepared::HighwayEnv { run: HwyRun { road: cfg }, zone } })
}

/// Samples wanted per class for a domain under a preset.
pub fn wanted(d: &Domain, p: &Preset) -> usize {
    d.samples_per_class.unwrap_or(p.samples_per_class)
}

/// Simulates one built domain (`net_dir`) with extraction until both classes are full
/// or the preset's time limit, writing `out_root/<domain>/`. Calls `progress` about
/// every 10 simulated seconds.
pub fn run_domain(
    net_dir: &Path,
    out_root: &Path,
    preset_name: &str,
    preset: &Preset,
    mut progress: impl FnMut(&Progress),
) -> Result<DatasetRecord, RunError> {
    let d = DomainRecord::load(net_dir)?.domain;
    let want = wanted(&d, preset);
    std::fs::create_dir_all(out_root).map_err(|e| io(out_root, e))?;
    let tmp = crate::util::temp_dir_in(out_root, &format!(".{}.", d.name)).map_err(|e| io(out_root, e))?;
    let dir = tmp.path();
    let rd = prepare_run_dir(net_dir, dir, preset, preset.time_limit_s)?.for_extraction();
    let mut ex = Extractor::new(rd.conflict(), rd.extraction.clone(), &d.name, want).with_seed(crate::util::derive_seed(d.seed, "reservoir")).with_rejections();
    let mut rejections = dataset::RejectionsWriter::create(dir, false)?;
    let mut sim = rd.start(&[])?;
    let RunDir { rec, cfg, seed, extraction, .. } = rd;
    let mut obs: Vec<Observation> = Vec::new();
    let mut t;
    let mut next_report = 0.0;
    let mut steps = 0u64;
    let stopped = loop {
        t = sim.step()?;
        steps += 1;
        obs.clear();
        sim.observe(&mut obs)?;
        ex.step(t, &obs);
        for r in ex.drain_rejections() {
            rejections.write(None, &r)?;
        }
        if t >= next_report {
            progress(&Progress { domain: d.name.clone(), t_s: t, limit_s: preset.time_limit_s, kept: ex.counts.kept, wanted: want, steps, api_calls: sim.api_calls() });
            next_report = t + 10.0;
            if !sim.demand_left()? {
                break "demand_exhausted";
            }
        }
        if ex.done() {
            break "complete";
        }
        if t >= preset.time_limit_s - 1e-9 {
            break "time_limit";
        }
    };
    let api_calls = sim.api_calls();
    sim.close()?;
    progress(&Progress { domain: d.name.clone(), t_s: t, limit_s: preset.time_limit_s, kept: ex.counts.kept, wanted: want, steps, api_calls });
    let (samples, counts) = ex.into_samples();
    // The replay config ends where the run stopped (a highway-env run keeps its road
    // file: its demand lasts until the preset's time limit).
    if rec.domain.backend.is_sumo() {
        std::fs::write(&cfg, netgen::xml_sumocfg(&rec.files.net, &rec.files.routes, (t * 10.0).round() / 10.0, seed)).map_err(|e| io(&cfg, e))?;
    }
    dataset::write_domain(dir, &samples)?;
    rejections.finish()?;
    let lateral = crate::sample::LateralSpread::of(&samples);
    let out = DatasetRecord {
        suite: rec.suite.clone(),
        domain: d.clone(),
        preset_name: preset_name.to_string(),
        preset: preset.clone(),
        extraction,
        sumo_seed: seed,
        sumo_version: rec.sumo_version.clone(),
        samples_per_class: want,
        simulated_s: (t * 10.0).round() / 10.0,
        stopped: stopped.to_string(),
        counts,
        lateral,
        geometry: rec.geometry.clone(),
    };
    let json = dir.join(netgen::DOMAIN_JSON);
    std::fs::write(&json, serde_json::to_string_pretty(&out).unwrap() + "\n").map_err(|e| io(&json, e))?;
    let final_dir = out_root.join(&d.name);
    crate::util::replace_dir(tmp, &final_dir).map_err(|e| io(&final_dir, e))?;
    Ok(out)
}

/// Whether `name` is the name of a temporary directory [`run_domain`] makes for
/// `domain` (`.<domain>.` and tempfile's 6 random characters).
fn is_temp_dir_of(name: &str, domain: &str) -> bool {
    name.strip_prefix('.').and_then(|r| r.strip_prefix(domain)).and_then(|r| r.strip_prefix('.')).is_some_and(|r| r.len() == 6 && r.chars().all(|c| c.is_ascii_alphanumeric()))
}

/// Removes the temporary directories of `domain` in `out_root` that a killed or
/// interrupted worker left (its run never reached the rename); returns how many. Only
/// call it while holding `out_root`'s lock ([`crate::dirlock`]): then no worker of
/// another run is writing there.
pub fn remove_temp_dirs(out_root: &Path, domain: &str) -> Result<usize, RunError> {
    let rd = match std::fs::read_dir(out_root) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(io(out_root, e)),
    };
    let mut n = 0;
    for e in rd.flatten() {
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if is_dir && e.file_name().to_str().is_some_and(|name| is_temp_dir_of(name, domain)) {
            std::fs::remove_dir_all(e.path()).map_err(|err| io(&e.path(), err))?;
            n += 1;
        }
    }
    Ok(n)
}

/// A line a worker prints on stdout.
#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorkerMsg {
    Progress(Progress),
    Done(Box<DatasetRecord>),
    Failed(String),
}

/// A `sim-worker` process's task: simulate the domain whose net is in `net_dir` into
/// `out/<domain>/` with extraction preset `preset` (named `preset_name`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimTask {
    pub net_dir: PathBuf,
    pub out: PathBuf,
    pub preset_name: String,
    pub preset: Preset,
}

impl crate::worker::Task for SimTask {
    type Msg = WorkerMsg;
    type Output = DatasetRecord;
    const SUBCOMMAND: &'static str = "sim-worker";
    fn outcome(msg: &WorkerMsg) -> Option<Result<DatasetRecord, String>> {
        match msg {
            WorkerMsg::Progress(_) => None,
            WorkerMsg::Done(r) => Some(Ok((**r).clone())),
            WorkerMsg::Failed(e) => Some(Err(e.clone())),
        }
    }
}

/// Runs `jobs` in up to `workers` `sim-worker` processes of `exe` (the `ctsdg-sim`
/// binary; see [`crate::worker`]), trying a crashed domain up to `max_attempts` times
/// and stopping when `stop()` turns true. `on_msg` sees every message; results come
/// back in job order. The temporary directories of killed, crashed or interrupted
/// workers (and stale ones of an earlier run) are removed: the caller holds `out`'s
/// lock.
#[allow(clippy::too_many_arguments)]
pub fn run_pool(
    exe: &Path,
    jobs: &[DomainNet],
    out: &Path,
    preset_name: &str,
    preset: &Preset,
    workers: usize,
    max_attempts: u32,
    stop: &(dyn Fn() -> bool + Sync),
    mut on_msg: impl FnMut(usize, &WorkerMsg),
) -> Vec<Result<DatasetRecord, RunError>> {
    use crate::worker::{Event, Outcome, PoolOptions};
    let tasks: Vec<SimTask> = jobs.iter().map(|j| SimTask { net_dir: j.net_dir.clone(), out: out.to_path_buf(), preset_name: preset_name.to_string(), preset: preset.clone() }).collect();
    let opts = PoolOptions { exe, workers, max_attempts, stop };
    // Whether the current attempt of each domain has said how it ended.
    let mut said = vec![false; jobs.len()];
    for j in jobs {
        if let Err(e) = remove_temp_dirs(out, &j.domain) {
            return jobs.iter().map(|j| Err(RunError::Worker { domain: j.domain.clone(), msg: format!("not started: removing a stale temporary directory: {e}") })).collect();
        }
    }
    let outcomes = crate::worker::run(&opts, &tasks, |ev| match ev {
        Event::Started { idx, .. } => said[idx] = false,
        Event::Msg { idx, msg } => {
            said[idx] |= !matches!(msg, WorkerMsg::Progress(_));
            on_msg(idx, msg);
        }
        // A worker that died without its last word: say so like a worker that did.
        Event::Finished { idx, outcome: Outcome::Failed { error, .. } } if !said[idx] => on_msg(idx, &WorkerMsg::Failed(error.clone())),
        _ => {}
    });
    outcomes
        .into_iter()
        .zip(jobs)
        .map(|(o, j)| {
            let msg = match o {
                Outcome::Ok(r) => return Ok(r),
                Outcome::Failed { error, .. } => error,
                Outcome::Unfinished => "interrupted".into(),
            };
            match remove_temp_dirs(out, &j.domain) {
                Ok(_) => Err(RunError::Worker { domain: j.domain.clone(), msg }),
                Err(e) => Err(RunError::Worker { domain: j.domain.clone(), msg: format!("{msg}; and its temporary directory stays: {e}") }),
            }
        })
        .collect()
}
