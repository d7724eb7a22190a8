//! Recorded traffic: INTERACTION vehicle tracks ([`tracks`]) on lanelet2 maps
//! ([`lanelet`], projected with [`projection`]), matched to lanelet sequences
//! ([`matching`]), and the candidate conflict zones where two lanelet paths cross or
//! merge ([`zones`]); reference paths from the vehicles that drive them ([`refpath`]).
//! [`Import::load`] reads and matches everything once; the CLI (`ctsdg-sim import
//! interaction`) lists the zones. [`export`] goes the other way: a simulated SUMO
//! domain as INTERACTION tracks on a lanelet2 map of its net.
pub mod export;
pub mod export_map;
pub mod geometry;
pub mod lanelet;
pub mod matching;
pub mod projection;
pub mod refpath;
pub mod replay;
pub mod tracks;
pub mod zones;

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{path}: {msg}")]
    Io { path: PathBuf, msg: String },
    #[error("{path}: line {line}: {msg}")]
    Csv { path: PathBuf, line: u64, msg: String },
    #[error("{path}: {msg}")]
    Map { path: PathBuf, msg: String },
    #[error("no vehicle_tracks_*.csv in {inputs}")]
    NoTracks { inputs: String },
    #[error("{tracks}: no vehicle rows (the files hold a header only)")]
    NoRows { tracks: String },
    #[error("{tracks}: no track comes within {margin_m} m of the lanelets of {map} (tracks x {tx}, y {ty}; map x {mx}, y {my}): tracks and map do not overlap")]
    NoOverlap { tracks: String, map: PathBuf, margin_m: f64, tx: String, ty: String, mx: String, my: String },
}

impl ImportError {
    pub(crate) fn io(path: &Path, e: impl std::fmt::Display) -> ImportError {
        ImportError::Io { path: path.to_path_buf(), msg: e.to_string() }
    }
    pub(crate) fn map(path: &Path, msg: impl Into<String>) -> ImportError {
        ImportError::Map { path: path.to_path_buf(), msg: msg.into() }
    }
}

/// Recorded tracks on their map, matched.
pub struct Import {
    pub track_files: Vec<PathBuf>,
    pub map_file: PathBuf,
    pub map: lanelet::LaneletMap,
    pub tracks: Vec<tracks::Track>,
    pub matched: Vec<matching::Matched>,
    /// The recording (index into `track_files`) of each track: pairs never mix two.
    pub recording: Vec<usize>,
}

impl Import {
    /// Reads every track file and the map, and matches every track. Fails when no
    /// frame of any track lies within the map's bounding box (grown by 10 m).
    pub fn load(track_inputs: &[PathBuf], map_file: &Path) -> Result<Import, ImportError> {
        let track_files = tracks::track_files(track_inputs)?;
        let map = lanelet::read_map(map_file)?;
        let (mut all, mut recording) = (Vec::new(), Vec::new());
        let mut stems: Vec<String> = Vec::new();
        for (i, f) in track_files.iter().enumerate() {
            let mut t = tracks::read_tracks(f)?;
            // Two recordings of one name (the same file name in two directories): the
            // later one's ids get `@<its position>` after the stem, so ids stay unique.
            let stem = f.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
            if stems.contains(&stem) {
                for tr in &mut t {
                    if let Some((s, id)) = tr.id.rsplit_once(':') {
                        tr.id = format!("{s}@{}:{id}", i + 1);
                    }
                }
            }
            stems.push(stem);
            recording.extend(std::iter::repeat_n(i, t.len()));
            all.extend(t);
        }
        let names = || track_files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ");
        if all.iter().all(|t| t.frames.is_empty()) {
            return Err(ImportError::NoRows { tracks: names() });
        }
        let margin_m = 10.0;
        let (lo, hi) = map.bbox;
        let inside = |p: &crate::math::Vec2| p.x >= lo.x - margin_m && p.x <= hi.x + margin_m && p.y >= lo.y - margin_m && p.y <= hi.y + margin_m;
        if !all.iter().any(|t| t.frames.iter().any(|f| inside(&f.pos))) {
            let span = |get: &dyn Fn(&tracks::Frame) -> f64| {
                let v: Vec<f64> = all.iter().flat_map(|t| t.frames.iter().map(get)).collect();
                format!("{:.1}..{:.1}", v.iter().cloned().fold(f64::MAX, f64::min), v.iter().cloned().fold(f64::MIN, f64::max))
            };
            return Err(ImportError::NoOverlap {
                tracks: names(),
                map: map_file.to_path_buf(),
                margin_m,
                tx: span(&|f| f.pos.x),
                ty: span(&|f| f.pos.y),
                mx: format!("{:.1}..{:.1}", lo.x, hi.x),
                my: format!("{:.1}..{:.1}", lo.y, hi.y),
            });
        }
        let m = matching::Matcher::new(&map, matching::MatchConfig::default());
        let matched = all.iter().map(|t| m.match_track(t)).collect();
        Ok(Import { track_files, map_file: map_file.to_path_buf(), map, tracks: all, matched, recording })
    }

    /// The candidate conflict zones at every movement pair, with their counts (pairs
    /// within each recording).
    pub fn zones(&self) -> Vec<zones::Zone> {
        zones::find_zones_in(&self.map, &self.tracks, &self.matched, &self.recording)
    }
}
