//! The datasets a grid reads: every domain a split uses is simulated (nets built
//! first) unless its dataset directory already holds a run of the same domain
//! parameters and extraction preset. Each domain's files are fingerprinted; the
//! fingerprints go into the job keys. Recorded domains (`[[recorded]]`) are never
//! simulated: [`check_recorded`] reads and fingerprints them where they are.
use super::BenchError;
use crate::dataset::DatasetError;
use crate::sample::Sample;
use crate::scenario::{recorded_item, Domain, Preset, RecordedDomain, ScenarioError, Suite};
use crate::dataset::generate::{self as simulate, WorkerMsg};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What [`ensure`] found or made.
#[derive(Debug, Clone, Default)]
pub struct DataStatus {
    /// Domain -> SHA-256 of its `interactions.csv` and `windows.csv`.
    pub fingerprints: BTreeMap<String, String>,
    /// Domains simulated by this call.
    pub simulated: Vec<String>,
    /// Domains whose simulation failed twice, with the error.
    pub failed: BTreeMap<String, String>,
}

/// Simulated seconds per wall-clock second of one simulation worker, measured on the
/// quick paper datasets with SUMO's sublane model (4 domains, 169 460 s simulated in
/// 246 s on 2 cores at load 5-12, 2026-12-15: about 344; an idle machine is faster).
pub const SIM_S_PER_WALL_S: f64 = 400.0;
/// Simulated seconds per balanced sample (per class) on the paper's domains: 169 460 s
/// for 4 x 250 (FT-2, the slowest, needed 83 500 s for its 250 "pass" windows).
pub const SIM_S_PER_SAMPLE: f64 = 170.0;

/// Wall seconds a domain's simulation costs before its first step (building the net,
/// starting the worker's interpreter and SUMO).
pub const START_WALL_S: f64 = 2.0;

/// Rough wall time of simulating `n` domains with `workers` processes, seconds: the
/// typical case (samples found at the paper domains' rate) and the worst (every domain
/// runs to its time limit).
pub fn estimate_wall_s(n: usize, workers: usize, preset: &Preset) -> (f64, f64) {
    let rounds = n.div_ceil(workers.max(1)) as f64;
    let typical = (preset.samples_per_class as f64 * SIM_S_PER_SAMPLE).min(preset.time_limit_s);
    (rounds * (START_WALL_S + typical / SIM_S_PER_WALL_S), rounds * (START_WALL_S + preset.time_limit_s / SIM_S_PER_WALL_S))
}

/// SHA-256 of a dataset domain's two CSV files.
pub fn fingerprint(dir: &Path) -> Result<String, BenchError> {
    let mut bytes = Vec::new();
    for f in [crate::dataset::INTERACTIONS_CSV, crate::dataset::WINDOWS_CSV] {
        let p = dir.join(f);
        bytes.extend(std::fs::read(&p).map_err(|e| BenchError::Io { path: p.clone(), msg: e.to_string() })?);
        bytes.push(0);
    }
    Ok(crate::util::sha256_hex(&bytes))
}

/// Makes sure every domain in `domains` has a current dataset in `data_dir`,
/// simulating the others in up to `workers` processes of `exe` (one retry for a
/// crashed worker), with `data_dir` locked meanwhile. `on_msg` sees the simulation workers' messages.
#[allow(clippy::too_many_arguments)]
pub fn ensure(
    exe: &Path,
    suite: &Suite,
    domains: &[&Domain],
    preset_name: &str,
    preset: &Preset,
    data_dir: &Path,
    nets_root: &Path,
    workers: usize,
    mut on_msg: impl FnMut(&str, &WorkerMsg),
) -> Result<DataStatus, BenchError> {
    let mut status = DataStatus::default();
    let stale: Vec<&Domain> = domains.iter().copied().filter(|d| !crate::dataset::fresh::is_current(data_dir, suite, d, preset_name, preset)).collect();
    if !stale.is_empty() {
        // One run simulates into a dataset directory at a time (see crate::dirlock).
        let _lock = crate::dirlock::lock_dir(data_dir)?;
        let env = crate::pyenv::SumoEnv::discover().map_err(|e| BenchError::Simulation(e.to_string()))?;
        let jobs = crate::netgen::ensure_nets(&env, nets_root, suite, &stale).map_err(|e| BenchError::Simulation(e.to_string()))?;
        let workers = workers.min(jobs.len()).max(1);
        let results = simulate::run_pool(exe, &jobs, data_dir, preset_name, preset, workers, 2, &super::stop_requested, |i, m| on_msg(&jobs[i].domain, m));
        for (j, r) in jobs.iter().zip(results) {
            match r {
                Ok(_) => status.simulated.push(j.domain.clone()),
                Err(e) => {
                    status.failed.insert(j.domain.clone(), e.to_string());
                }
            }
        }
    }
    for d in domains {
        if status.failed.contains_key(&d.name) {
            continue;
        }
        status.fingerprints.insert(d.name.clone(), fingerprint(&data_dir.join(&d.name))?);
    }
    Ok(status)
}

/// Samples of `domains` in the order given: a name in `recorded` from its own
/// directory, relabelled with that name (the suite's name of the domain, which need
/// not be the one its files were written with), every other from `data_dir/<name>`.
pub fn read_domains(data_dir: &Path, recorded: &BTreeMap<String, PathBuf>, domains: &[String]) -> Result<Vec<Sample>, DatasetError> {
    let mut out = Vec::new();
    for d in domains {
        match recorded.get(d) {
            Some(dir) => {
                let mut s = crate::dataset::read_domain(dir)?;
                for x in &mut s {
                    x.domain = d.clone();
                }
                out.extend(s);
            }
            None => out.extend(crate::dataset::read_domains(data_dir, std::slice::from_ref(d))?),
        }
    }
    Ok(out)
}

/// A recorded domain as `bench` found it.
#[derive(Debug, Clone)]
pub struct RecordedStatus {
    /// The domain directory, absolute when it could be resolved.
    pub dir: PathBuf,
    /// SHA-256 of its `interactions.csv` and `windows.csv` (as [`fingerprint`]).
    pub fingerprint: String,
    /// Windows per class (yield, pass).
    pub counts: [usize; 2],
}

/// `<data>/<name>/import.json` of a `[[recorded]]` entry with raw inputs: what `bench`
/// imported it from ([`ImportStamp`]); an import whose stamp differs is made again.
pub const IMPORT_STAMP: &str = "import.json";

/// What an imported entry depends on: the SHA-256 of every track file (in the order
/// the importer reads them) and of the map, the zone as written, the extraction
/// settings, the samples kept per class and the balancing (written only when it is not
/// `none`, so that older stamps stay valid). Its bytes go into the domain's
/// fingerprint, and so into the job keys.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImportStamp {
    pub tracks_sha256: Vec<String>,
    pub map_sha256: String,
    pub zone: String,
    pub extraction: crate::extract::ExtractConfig,
    pub samples_per_class: usize,
    #[serde(default = "no_balance", skip_serializing_if = "is_no_balance")]
    pub balance: crate::recorded::replay::Balance,
}

fn no_balance() -> crate::recorded::replay::Balance {
    crate::recorded::replay::Balance::None
}

fn is_no_balance(b: &crate::recorded::replay::Balance) -> bool {
    *b == crate::recorded::replay::Balance::None
}

/// Imports every entry of `recorded` that names raw inputs into `data_dir/<name>/` at
/// its extraction settings under `preset` (the preset's, with the entry's overrides),
/// its `samples_per_class` and `balance`, unless that directory already holds an import
/// with the same [`ImportStamp`]. Entries on the same tracks and map load them once.
/// `progress` gets one line per step (loading, each entry's counts). Returns the
/// entries imported now. Errors name the suite file, the entry and its field.
pub fn import_recorded(suite: &Suite, recorded: &[&RecordedDomain], preset: &Preset, data_dir: &Path, mut progress: impl FnMut(&str)) -> Result<Vec<String>, ScenarioError> {
    let mut imported = Vec::new();
    // The last scene loaded: (tracks, map) -> the loaded tracks on the map.
    let mut loaded: Option<((Vec<PathBuf>, PathBuf), crate::recorded::Import, Vec<crate::recorded::zones::Zone>)> = None;
    let todo: Vec<(&RecordedDomain, &crate::scenario::RecordedInputs)> = recorded.iter().filter_map(|r| r.raw.as_ref().map(|i| (*r, i))).collect();
    for (n, (r, inputs)) in todo.iter().enumerate() {
        let err = |field: &str, msg: String| ScenarioError { file: suite.file.clone(), domain: Some(recorded_item(&r.name)), field: field.into(), msg };
        let files = crate::recorded::tracks::track_files(&inputs.tracks).map_err(|e| err("tracks", e.to_string()))?;
        let sha = |p: &Path, field: &str| std::fs::read(p).map(|b| crate::util::sha256_hex(&b)).map_err(|e| err(field, format!("{}: {e}", p.display())));
        let stamp = ImportStamp {
            tracks_sha256: files.iter().map(|f| sha(f, "tracks")).collect::<Result<_, _>>()?,
            map_sha256: sha(&inputs.map, "map")?,
            zone: inputs.zone.clone(),
            extraction: r.extract_config(preset),
            samples_per_class: inputs.samples_per_class.unwrap_or(preset.samples_per_class),
            balance: inputs.balance,
        };
        let dir = data_dir.join(&r.name);
        let current = std::fs::read(dir.join(IMPORT_STAMP)).ok().and_then(|b| serde_json::from_slice::<ImportStamp>(&b).ok()).is_some_and(|s| s == stamp)
            && [crate::dataset::INTERACTIONS_CSV, crate::dataset::WINDOWS_CSV].iter().all(|f| dir.join(f).is_file());
        if current {
            continue;
        }
        let scene = (inputs.tracks.clone(), inputs.map.clone());
        if loaded.as_ref().is_none_or(|(k, _, _)| *k != scene) {
            progress(&format!("importing [[recorded]] {} ({}/{}): loading {} track file(s) on {}", r.name, n + 1, todo.len(), files.len(), inputs.map.display()));
            let t0 = std::time::Instant::now();
            let imp = crate::recorded::Import::load(&inputs.tracks, &inputs.map).map_err(|e| err("tracks", e.to_string()))?;
            let zs = imp.zones();
            progress(&format!("  {} tracks matched to {} lanelets, {} movement pair(s) listed, in {:.1} s", imp.tracks.len(), imp.map.lanelets.len(), zs.len(), t0.elapsed().as_secs_f64()));
            loaded = Some((scene, imp, zs));
        }
        let (_, imp, zs) = loaded.as_ref().expect("loaded above");
        let t0 = std::time::Instant::now();
        let rec = import_one(imp, zs, inputs, &r.name, data_dir, &stamp).map_err(|(field, msg)| err(field, msg))?;
        let c = &rec.counts;
        progress(&format!(
            "  [[recorded]] {}: zone {} {} at trigger_tta_s {} s: {} candidates, kept {} yield / {} pass{} in {:.1} s",
            r.name,
            rec.zone.id,
            rec.zone.movement,
            stamp.extraction.trigger_tta_s,
            c.candidates,
            c.kept[0],
            c.kept[1],
            if stamp.balance == crate::recorded::replay::Balance::Min { format!(" (balanced from {} / {})", rec.balance.before[0], rec.balance.before[1]) } else { String::new() },
            t0.elapsed().as_secs_f64()
        ));
        let p = dir.join(IMPORT_STAMP);
        crate::util::write_atomic(&p, &serde_json::to_vec_pretty(&stamp).expect("stamp serialises")).map_err(|e| err("dataset", format!("{}: {e}", p.display())))?;
        imported.push(r.name.clone());
    }
    Ok(imported)
}

/// The one call into the importer: selects the one zone named on the loaded scene and
/// writes the domain `out_root/<name>/` (in a temporary directory renamed into place)
/// as `stamp` says. Errors: (the entry's field, message).
fn import_one(imp: &crate::recorded::Import, zs: &[crate::recorded::zones::Zone], inputs: &crate::scenario::RecordedInputs, name: &str, out_root: &Path, stamp: &ImportStamp) -> Result<crate::recorded::replay::RecordedRecord, (&'static str, String)> {
    use crate::recorded::{refpath::RefPathConfig, replay, zones};
    let chosen = zones::select(zs, std::slice::from_ref(&inputs.zone), &inputs.map.display().to_string()).map_err(|e| ("zone", e.to_string()))?;
    let [z] = chosen.as_slice() else {
        return Err(("zone", format!("'{}' names {} zones; an entry is one domain, so name one zone", inputs.zone, chosen.len())));
    };
    std::fs::create_dir_all(out_root).map_err(|e| ("dataset", format!("{}: {e}", out_root.display())))?;
    let sampling = replay::Sampling { per_class: stamp.samples_per_class, balance: stamp.balance };
    replay::write_domain_with(imp, z, name, out_root, &stamp.extraction, &sampling, &RefPathConfig::default()).map_err(|e| ("tracks", e.to_string()))
}

/// Checks every recorded domain of `recorded` (read as it is, never simulated): the
/// directory exists and holds a readable dataset domain with at least one window.
/// An entry with raw inputs is read from `data_dir/<name>/`, where
/// [`import_recorded`] put it; its fingerprint also covers its [`ImportStamp`].
/// Errors name the suite file, the `[[recorded]]` entry and its `dataset` field.
pub fn check_recorded(suite: &Suite, recorded: &[&RecordedDomain], data_dir: &Path) -> Result<BTreeMap<String, RecordedStatus>, ScenarioError> {
    let mut out = BTreeMap::new();
    for r in recorded {
        let err = |msg: String| ScenarioError { file: suite.file.clone(), domain: Some(recorded_item(&r.name)), field: "dataset".into(), msg };
        let imported = data_dir.join(&r.name);
        let (dataset, shown) = match &r.raw {
            Some(_) => (&imported, format!("the import of its raw inputs ({})", imported.display())),
            None => (&r.dataset, format!("'{}' ({})", r.dataset_as_written, r.dataset.display())),
        };
        if !dataset.is_dir() {
            return Err(err(format!("{shown} is not a directory (give a dataset domain directory, relative to the suite file)")));
        }
        for f in [crate::dataset::INTERACTIONS_CSV, crate::dataset::WINDOWS_CSV] {
            if !dataset.join(f).is_file() {
                return Err(err(format!("{shown} is not a dataset domain: it has no {f} (make one with `ctsdg-sim import interaction`)")));
            }
        }
        let samples = crate::dataset::read_domain(dataset).map_err(|e| err(format!("{shown} is not a readable dataset domain: {e}")))?;
        if samples.is_empty() {
            return Err(err(format!("{shown} holds no windows")));
        }
        let mut counts = [0usize; 2];
        for s in &samples {
            counts[s.label.class()] += 1;
        }
        let mut fingerprint = fingerprint(dataset).map_err(|e| err(e.to_string()))?;
        if r.raw.is_some() {
            let p = dataset.join(IMPORT_STAMP);
            let stamp = std::fs::read(&p).map_err(|e| err(format!("{}: {e}", p.display())))?;
            fingerprint = crate::util::sha256_hex(&[stamp, fingerprint.into_bytes()].concat());
        }
        let dir = std::fs::canonicalize(dataset).unwrap_or(dataset.clone());
        out.insert(r.name.clone(), RecordedStatus { dir, fingerprint, counts });
    }
    Ok(out)
}
