//! Datasets: their files and loading (here), their `domain.json` record ([`record`]),
//! their generation by simulation ([`generate`]), their freshness ([`fresh`]) and the
//! comparison of two of them ([`compare`]).
//!
//! Dataset files: one directory per domain holding `interactions.csv` (one row per
//! sample) and `windows.csv` (one row per sample and step), plus the `domain.json`
//! written by extraction. A *dataset directory* (what `train --data` takes) is a folder
//! of such domain directories, e.g. `results/datasets/paper-quick/FT-1/`.
//!
//! Labels: class 1 = `pass` (vehicle A crosses the conflict point first), class 0 =
//! `yield` (B crosses first). Frenét coordinates are defined in `math::frenet`.
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub mod compare;
pub mod fresh;
pub mod generate;
pub mod record;

pub use record::{load_record, DatasetRecord};

use crate::sample::{Label, Sample, WindowStep, WINDOW_STEPS};

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: {cause}")]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("{path}: {cause}")]
    Csv { path: PathBuf, cause: csv::Error },
    #[error("{path}: sample {sample}: {msg}")]
    Bad { path: PathBuf, sample: String, msg: String },
    #[error("{path}: {msg}")]
    Json { path: PathBuf, msg: String },
    #[error("{dir} holds data of another preset or suite ({found}), not {wanted}: give another --data directory, choose that preset with --data-preset, or pass --force to overwrite it")]
    Foreign { dir: PathBuf, wanted: String, found: String },
    #[error("dataset {dir}: no domain '{domain}' (available: {available})")]
    MissingDomain { dir: PathBuf, domain: String, available: String },
    #[error("dataset {dir}: domain '{domain}' is named twice (each domain counts once)")]
    DuplicateDomain { dir: PathBuf, domain: String },
    #[error("domain {domain}: no windows (its interactions.csv has no rows)")]
    NoWindows { domain: String },
    #[error("domain {domain}: {n_pass} pass and {n_yield} yield windows, not both classes")]
    SingleClass { domain: String, n_pass: usize, n_yield: usize },
}

impl InteractionRow {
    /// The first numeric field that is not finite, with its value.
    fn non_finite_field(&self) -> Option<(&'static str, f64)> {
        [
            ("conflict_x_m", self.conflict_x_m),
            ("conflict_y_m", self.conflict_y_m),
            ("window_end_s", self.window_end_s),
            ("window_end_tta_s", self.window_end_tta_s),
            ("t_cross_a_s", self.t_cross_a_s),
            ("t_cross_b_s", self.t_cross_b_s),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
    }
}

#[derive(Serialize, Deserialize)]
struct InteractionRow {
    sample_id: String,
    domain: String,
    veh_a: String,
    veh_b: String,
    conflict_x_m: f64,
    conflict_y_m: f64,
    window_end_s: f64,
    window_end_tta_s: f64,
    t_cross_a_s: f64,
    t_cross_b_s: f64,
    label: Label,
}

#[derive(Serialize, Deserialize)]
struct WindowRow {
    sample_id: String,
    step: usize,
    t_s: f64,
    s_a_m: f64,
    d_a_m: f64,
    s_b_m: f64,
    d_b_m: f64,
    v_a_mps: f64,
    v_b_mps: f64,
}

impl WindowRow {
    fn new(sample_id: &str, step: usize, w: &WindowStep) -> WindowRow {
        WindowRow {
            sample_id: sample_id.to_string(),
            step,
            t_s: w.t_s,
            s_a_m: w.s_a_m,
            d_a_m: w.d_a_m,
            s_b_m: w.s_b_m,
            d_b_m: w.d_b_m,
            v_a_mps: w.v_a_mps,
            v_b_mps: w.v_b_mps,
        }
    }
    fn step(&self) -> WindowStep {
        WindowStep { t_s: self.t_s, s_a_m: self.s_a_m, d_a_m: self.d_a_m, s_b_m: self.s_b_m, d_b_m: self.d_b_m, v_a_mps: self.v_a_mps, v_b_mps: self.v_b_mps }
    }
}

pub const INTERACTIONS_CSV: &str = "interactions.csv";
pub const WINDOWS_CSV: &str = "windows.csv";

fn csv_bytes<T: Serialize>(rows: impl Iterator<Item = T>) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// Writes `interactions.csv` and `windows.csv` into `dir` (atomically, each).
pub fn write_domain(dir: &Path, samples: &[Sample]) -> Result<(), DatasetError> {
    let ip = dir.join(INTERACTIONS_CSV);
    let wp = dir.join(WINDOWS_CSV);
    let inter = csv_bytes(samples.iter().map(|s| InteractionRow {
        sample_id: s.sample_id.clone(),
        domain: s.domain.clone(),
        veh_a: s.veh_a.clone(),
        veh_b: s.veh_b.clone(),
        conflict_x_m: s.conflict_x_m,
        conflict_y_m: s.conflict_y_m,
        window_end_s: s.window_end_s,
        window_end_tta_s: s.window_end_tta_s,
        t_cross_a_s: s.t_cross_a_s,
        t_cross_b_s: s.t_cross_b_s,
        label: s.label,
    }))
    .map_err(|cause| DatasetError::Csv { path: ip.clone(), cause })?;
    let win = csv_bytes(samples.iter().flat_map(|s| {
        s.window.iter().enumerate().map(|(i, w)| WindowRow::new(&s.sample_id, i, w))
    }))
    .map_err(|cause| DatasetError::Csv { path: wp.clone(), cause })?;
    crate::util::write_atomic(&wp, &win).map_err(|cause| DatasetError::Io { path: wp, cause })?;
    crate::util::write_atomic(&ip, &inter).map_err(|cause| DatasetError::Io { path: ip, cause })?;
    Ok(())
}

/// `rejections.csv` of a domain directory: one row per rejected candidate pair.
pub const REJECTIONS_CSV: &str = "rejections.csv";

/// Writes a domain's `rejections.csv` row by row, as extraction rejects pairs. Columns:
/// `veh_a, veh_b, t_s, filter, value, threshold, unit, detail` (see
/// [`crate::extract::Filter`]); a recorded domain's file starts with `recording` (the
/// track file) and names the vehicles by their `track_id` in it, `t_s` on its clock.
pub struct RejectionsWriter {
    path: PathBuf,
    w: csv::Writer<std::fs::File>,
    recorded: bool,
    rows: u64,
}

impl RejectionsWriter {
    /// Creates `dir/rejections.csv` (with the `recording` column when `recorded`).
    pub fn create(dir: &Path, recorded: bool) -> Result<RejectionsWriter, DatasetError> {
        let path = dir.join(REJECTIONS_CSV);
        let mut w = csv::Writer::from_path(&path).map_err(|cause| DatasetError::Csv { path: path.clone(), cause })?;
        let head = ["veh_a", "veh_b", "t_s", "filter", "value", "threshold", "unit", "detail"];
        let r = if recorded { w.write_record(std::iter::once("recording").chain(head)) } else { w.write_record(head) };
        r.map_err(|cause| DatasetError::Csv { path: path.clone(), cause })?;
        Ok(RejectionsWriter { path, w, recorded, rows: 0 })
    }

    /// One row; `recording` is the track file of a recorded domain's pair (ids and time
    /// already in its terms).
    pub fn write(&mut self, recording: Option<&str>, r: &crate::extract::Rejection) -> Result<(), DatasetError> {
        let num = |v: f64| format!("{}", (v * 1e3).round() / 1e3);
        let detail = if r.others.is_empty() { r.detail.clone() } else { r.others.join(" ") };
        let row = [r.a.clone(), r.b.clone(), num(r.t_s), r.filter.name().to_string(), num(r.value), num(r.threshold), r.filter.unit().to_string(), detail];
        let res = if self.recorded { self.w.write_record(std::iter::once(recording.unwrap_or("").to_string()).chain(row)) } else { self.w.write_record(row) };
        res.map_err(|cause| DatasetError::Csv { path: self.path.clone(), cause })?;
        self.rows += 1;
        Ok(())
    }

    /// Flushes the file; the number of rows written.
    pub fn finish(mut self) -> Result<u64, DatasetError> {
        self.w.flush().map_err(|cause| DatasetError::Io { path: self.path.clone(), cause })?;
        Ok(self.rows)
    }
}

/// Reads one domain directory.
pub fn read_domain(dir: &Path) -> Result<Vec<Sample>, DatasetError> {
    let ip = dir.join(INTERACTIONS_CSV);
    let wp = dir.join(WINDOWS_CSV);
    let mut rd = csv::Reader::from_path(&ip).map_err(|cause| DatasetError::Csv { path: ip.clone(), cause })?;
    let mut samples = Vec::new();
    let mut index = std::collections::HashMap::new();
    for r in rd.deserialize::<InteractionRow>() {
        let r = r.map_err(|cause| DatasetError::Csv { path: ip.clone(), cause })?;
        if let Some((field, v)) = r.non_finite_field() {
            return Err(DatasetError::Bad { path: ip, sample: r.sample_id, msg: format!("field {field} is {v}, not a finite number") });
        }
        if index.contains_key(&r.sample_id) {
            return Err(DatasetError::Bad { path: ip, sample: r.sample_id, msg: "appears twice".into() });
        }
        index.insert(r.sample_id.clone(), samples.len());
        samples.push(Sample {
            sample_id: r.sample_id,
            domain: r.domain,
            veh_a: r.veh_a,
            veh_b: r.veh_b,
            conflict_x_m: r.conflict_x_m,
            conflict_y_m: r.conflict_y_m,
            window_end_s: r.window_end_s,
            window_end_tta_s: r.window_end_tta_s,
            t_cross_a_s: r.t_cross_a_s,
            t_cross_b_s: r.t_cross_b_s,
            label: r.label,
            window: Vec::with_capacity(WINDOW_STEPS),
        });
    }
    let mut rd = csv::Reader::from_path(&wp).map_err(|cause| DatasetError::Csv { path: wp.clone(), cause })?;
    for r in rd.deserialize::<WindowRow>() {
        let r = r.map_err(|cause| DatasetError::Csv { path: wp.clone(), cause })?;
        let Some(&i) = index.get(&r.sample_id) else {
            return Err(DatasetError::Bad { path: wp, sample: r.sample_id, msg: "not in interactions.csv".into() });
        };
        if r.step != samples[i].window.len() {
            return Err(DatasetError::Bad { path: wp, sample: r.sample_id, msg: format!("step {} out of order", r.step) });
        }
        let step = r.step();
        if let Some((field, v)) = step.non_finite_field() {
            return Err(DatasetError::Bad { path: wp, sample: r.sample_id, msg: format!("step {}: field {field} is {v}, not a finite number", r.step) });
        }
        samples[i].window.push(step);
    }
    for s in &samples {
        if s.window.len() != WINDOW_STEPS {
            return Err(DatasetError::Bad {
                path: wp,
                sample: s.sample_id.clone(),
                msg: format!("has {} steps, expected {WINDOW_STEPS}", s.window.len()),
            });
        }
    }
    Ok(samples)
}

/// Domains (sub-directories with an `interactions.csv`) of a dataset directory, sorted.
pub fn list_domains(dir: &Path) -> Result<Vec<String>, DatasetError> {
    let rd = std::fs::read_dir(dir).map_err(|cause| DatasetError::Io { path: dir.to_path_buf(), cause })?;
    let mut out: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join(INTERACTIONS_CSV).is_file())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    out.sort();
    Ok(out)
}

/// Reads the named domains of a dataset directory, in the order given.
pub fn read_domains(dir: &Path, domains: &[String]) -> Result<Vec<Sample>, DatasetError> {
    let available = list_domains(dir)?;
    let mut out = Vec::new();
    for (i, d) in domains.iter().enumerate() {
        if domains[..i].contains(d) {
            return Err(DatasetError::DuplicateDomain { dir: dir.to_path_buf(), domain: d.clone() });
        }
        if !available.contains(d) {
            return Err(DatasetError::MissingDomain {
                dir: dir.to_path_buf(),
                domain: d.clone(),
                available: available.join(", "),
            });
        }
        out.extend(read_domain(&dir.join(d))?);
    }
    Ok(out)
}

/// Checks that each of `domains` has windows in `samples` and, unless
/// `allow_single_class`, windows of both classes: a domain with none trains nothing
/// (while a model's `config.json` would list it), and a single-class domain gives an
/// accuracy that only measures the bias towards that class.
pub fn check_domains(samples: &[Sample], domains: &[String], allow_single_class: bool) -> Result<(), DatasetError> {
    for d in domains {
        let (mut n_pass, mut n_yield) = (0, 0);
        for s in samples.iter().filter(|s| &s.domain == d) {
            match s.label {
                Label::Pass => n_pass += 1,
                Label::Yield => n_yield += 1,
            }
        }
        if n_pass + n_yield == 0 {
            return Err(DatasetError::NoWindows { domain: d.clone() });
        }
        if !allow_single_class && (n_pass == 0 || n_yield == 0) {
            return Err(DatasetError::SingleClass { domain: d.clone(), n_pass, n_yield });
        }
    }
    Ok(())
}
