//! INTERACTION's `vehicle_tracks_NNN.csv`: one row per vehicle and frame (10 Hz),
//! columns `track_id, frame_id, timestamp_ms, agent_type, x, y, vx, vy, psi_rad,
//! length, width`; x/y in the map's local metric frame (see [`super::projection`]).
use super::ImportError;
use crate::math::Vec2;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The header INTERACTION's vehicle files carry, in order.
pub const COLUMNS: [&str; 11] = ["track_id", "frame_id", "timestamp_ms", "agent_type", "x", "y", "vx", "vy", "psi_rad", "length", "width"];

/// One frame of one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub frame_id: u64,
    /// Time since the recording's start, seconds.
    pub t_s: f64,
    /// Centre of the vehicle, metres (local map frame).
    pub pos: Vec2,
    /// Velocity, m/s.
    pub vel: Vec2,
    /// Yaw, radians counter-clockwise from east.
    pub psi_rad: f64,
}

/// One vehicle's track, frames in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// `<file stem>:<track_id>` (ids are unique per file only).
    pub id: String,
    pub agent_type: String,
    pub length_m: f64,
    pub width_m: f64,
    pub frames: Vec<Frame>,
}

/// The vehicle track files named on the command line: files as they are, directories
/// searched (not recursively) for `vehicle_tracks_*.csv` (pedestrian/bicycle files,
/// `pedestrian_tracks_*.csv`, are ignored). Sorted, deduplicated.
pub fn track_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, ImportError> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let rd = std::fs::read_dir(p).map_err(|e| ImportError::io(p, e))?;
            for ent in rd {
                let ent = ent.map_err(|e| ImportError::io(p, e))?;
                let name = ent.file_name().to_string_lossy().to_string();
                if name.starts_with("vehicle_tracks_") && name.ends_with(".csv") {
                    out.push(ent.path());
                }
            }
        } else if p.is_file() {
            out.push(p.clone());
        } else {
            return Err(ImportError::io(p, "no such file or directory"));
        }
    }
    out.sort();
    out.dedup();
    if out.is_empty() {
        return Err(ImportError::NoTracks { inputs: inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ") });
    }
    Ok(out)
}

/// Reads one vehicle track file; tracks sorted by id, frames by frame id.
pub fn read_tracks(path: &Path) -> Result<Vec<Track>, ImportError> {
    let bytes = std::fs::read(path).map_err(|e| ImportError::io(path, e))?;
    parse_tracks(path, &bytes)
}

/// Parses the bytes of a vehicle track file (`path` names it in errors).
pub fn parse_tracks(path: &Path, bytes: &[u8]) -> Result<Vec<Track>, ImportError> {
    let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(bytes);
    let header = rdr.headers().map_err(|e| ImportError::Csv { path: path.to_path_buf(), line: 1, msg: e.to_string() })?.clone();
    let got: Vec<&str> = header.iter().collect();
    if got != COLUMNS {
        return Err(ImportError::Csv { path: path.to_path_buf(), line: 1, msg: format!("header must be {}, got {}", COLUMNS.join(","), got.join(",")) });
    }
    let mut by_id: BTreeMap<u64, Track> = BTreeMap::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line()).unwrap_or(0);
            ImportError::Csv { path: path.to_path_buf(), line, msg: e.to_string() }
        })?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let bad = |col: usize, what: &str| ImportError::Csv { path: path.to_path_buf(), line, msg: format!("column {}: {what}, got {:?}", COLUMNS[col], &rec[col]) };
        let int = |col: usize| rec[col].parse::<u64>().map_err(|_| bad(col, "expected a non-negative integer"));
        let num = |col: usize| match rec[col].parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(bad(col, "expected a finite number")),
        };
        let track_id = int(0)?;
        let frame = Frame { frame_id: int(1)?, t_s: int(2)? as f64 / 1000.0, pos: Vec2::new(num(4)?, num(5)?), vel: Vec2::new(num(6)?, num(7)?), psi_rad: num(8)? };
        let (length_m, width_m) = (num(9)?, num(10)?);
        if length_m <= 0.0 || width_m <= 0.0 {
            return Err(bad(if length_m <= 0.0 { 9 } else { 10 }, "expected a positive size"));
        }
        let tr = by_id.entry(track_id).or_insert_with(|| Track { id: format!("{stem}:{track_id}"), agent_type: rec[3].to_string(), length_m, width_m, frames: Vec::new() });
        if tr.frames.last().is_some_and(|f| f.frame_id >= frame.frame_id) {
            return Err(ImportError::Csv { path: path.to_path_buf(), line, msg: format!("track {track_id}: frame {} not after frame {}", frame.frame_id, tr.frames.last().unwrap().frame_id) });
        }
        tr.frames.push(frame);
    }
    Ok(by_id.into_values().collect())
}
