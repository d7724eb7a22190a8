//! Reference paths from the vehicles that drive them. A zone's path is first the chain
//! of its lanelets' centerlines (the mean of the bounds, [`super::replay::zone_paths`]);
//! where drivers do not follow the centerline (roundabout rings often lie metres off)
//! the path is replaced by the **mean path** of the vehicles that drive it:
//!
//! 1. every vehicle that drives the path's movement (the vehicles whose route the
//!    replay puts on that path, [`super::zones::movements`]) is projected, frame by frame (front
//!    bumper, as the replay reports it), onto the centerline, each frame only onto the
//!    part of the path that is its matched lanelet (so a ring that comes back near
//!    itself is not confused);
//! 2. each track is resampled by arc length: its lateral offset `d` interpolated at
//!    stations every [`RefPathConfig::station_m`] along the centerline (moving forward
//!    only; no interpolation across gaps over [`MAX_GAP_M`]);
//! 3. per station, with at least [`RefPathConfig::min_vehicles`] vehicles, a robust
//!    mean: the mean of the offsets within 3 scaled MADs (at least 0.2 m) of their
//!    median, so one vehicle that swerves or is mismatched does not pull the path;
//! 4. stations with too few vehicles are interpolated between observed ones and taper
//!    linearly to the centerline over [`TAPER_M`] beyond the observed part; then a
//!    moving average over +-[`RefPathConfig::smooth_m`];
//! 5. the path is the centerline point at each station moved along the left normal by
//!    the smoothed offset.
//!
//! **Decision per path** ([`MeanPathMode::Auto`], the default): the mean path is used
//! when at least `min_vehicles` vehicles drive the path and it lies at least
//! [`RefPathConfig::min_shift_m`] (0.5 m) off the centerline over at least
//! [`RefPathConfig::min_shifted_m`] (10 m) of the path. Below that the offset is within
//! the drivers' own lateral spread (recorded traffic: std(d) 0.3-0.7 m) and the map's
//! centerline is kept, so paths whose drivers keep to the centre (and the export/import
//! round trip of simulated domains) stay exactly the map's; a local offset such as a
//! ring's is caught even when the rest of the path is centred. [`PathReference`]
//! reports the decision and how far the path moved (max and mean shift).
use super::Import;
use crate::math::frenet::FrenetPath;
use crate::math::Vec2;
use serde::Serialize;
use std::collections::BTreeSet;

/// Beyond the observed stations the offset tapers to zero over this length, metres.
pub const TAPER_M: f64 = 10.0;
/// A track is not interpolated across a gap longer than this, metres of arc length.
pub const MAX_GAP_M: f64 = 5.0;

/// Which reference path to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MeanPathMode {
    /// The vehicles' mean path where it lies off the centerline (see the module docs).
    Auto,
    /// Always the map's centerline.
    Centerline,
    /// The vehicles' mean path whenever enough vehicles drive the path.
    Vehicles,
}

impl std::str::FromStr for MeanPathMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(MeanPathMode::Auto),
            "centerline" => Ok(MeanPathMode::Centerline),
            "vehicles" => Ok(MeanPathMode::Vehicles),
            _ => Err(format!("expected auto, centerline or vehicles, got {s:?}")),
        }
    }
}

/// Mean-path settings (documented defaults).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RefPathConfig {
    pub mode: MeanPathMode,
    /// Vehicles needed on the path, and per station for a station's mean (default 5).
    pub min_vehicles: usize,
    /// Station spacing along the centerline, metres (default 1).
    pub station_m: f64,
    /// Half width of the moving average, metres (default 5).
    pub smooth_m: f64,
    /// Auto: the mean path must lie this far off the centerline ... (default 0.5 m)
    pub min_shift_m: f64,
    /// ... over at least this much of the path, metres (default 10).
    pub min_shifted_m: f64,
}

impl Default for RefPathConfig {
    fn default() -> Self {
        RefPathConfig { mode: MeanPathMode::Auto, min_vehicles: 5, station_m: 1.0, smooth_m: 5.0, min_shift_m: 0.5, min_shifted_m: 10.0 }
    }
}

/// Which reference a path uses and how far the vehicles' mean path lies from the
/// centerline (recorded in `domain.json` as `path_a.reference` / `path_b.reference`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathReference {
    /// `centerline` or `vehicles` (the mean path).
    pub source: String,
    /// Why, in words.
    pub why: String,
    /// Vehicles that drive the path (contribute at least one station).
    pub vehicles: usize,
    /// Length of the path with a station mean (at least `min_vehicles` there), metres.
    pub observed_m: f64,
    /// Shift of the vehicles' mean path from the centerline, max and mean over the
    /// path's stations, metres (computed whichever path is used; 0 without vehicles).
    pub mean_path_max_shift_m: f64,
    pub mean_path_mean_shift_m: f64,
    /// How far the path used moved from the centerline, max and mean, metres (0 for
    /// the centerline).
    pub max_shift_m: f64,
    pub mean_shift_m: f64,
}

impl PathReference {
    /// The reference of a path left on its centerline without looking at vehicles.
    pub fn centerline(why: &str) -> PathReference {
        PathReference { source: "centerline".into(), why: why.into(), vehicles: 0, observed_m: 0.0, mean_path_max_shift_m: 0.0, mean_path_mean_shift_m: 0.0, max_shift_m: 0.0, mean_shift_m: 0.0 }
    }
}

/// The stations' offsets of the vehicles' mean path from `centerline`.
pub struct MeanPath {
    /// Arc length of each station along the centerline, metres.
    pub stations_m: Vec<f64>,
    /// Smoothed lateral offset per station, metres (> 0: left of travel).
    pub offset_m: Vec<f64>,
    /// Vehicles per station.
    pub count: Vec<usize>,
    pub vehicles: usize,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// Mean of the values within 3 scaled MADs (at least 0.2 m) of their median.
fn robust_mean(v: &[f64]) -> f64 {
    let mut w = v.to_vec();
    let m = median(&mut w);
    let mut dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    let band = (3.0 * 1.4826 * median(&mut dev)).max(0.2);
    let kept: Vec<f64> = v.iter().copied().filter(|x| (x - m).abs() <= band).collect();
    kept.iter().sum::<f64>() / kept.len() as f64
}

/// The mean path of `tracks_on` (per vehicle: (front bumper position, matched lanelet)
/// per frame) along `centerline`, whose lanelets span the arc-length ranges `ranges`
/// ((lanelet, from, to), metres from the path's start).
pub fn mean_offsets(centerline: &[Vec2], ranges: &[(i64, f64, f64)], tracks_on: &[Vec<(Vec2, Option<i64>)>], cfg: &RefPathConfig) -> MeanPath {
    let fp = FrenetPath::new(centerline.to_vec(), 0.0);
    let len = fp.length_m();
    let n = ((len / cfg.station_m).ceil() as usize).max(1);
    let stations_m: Vec<f64> = (0..=n).map(|k| len * k as f64 / n as f64).collect();
    let mut per: Vec<Vec<f64>> = vec![Vec::new(); n + 1];
    let mut vehicles = 0;
    for frames in tracks_on {
        // (s, d) moving forward only.
        let mut sd: Vec<(f64, f64)> = Vec::new();
        for (p, lane) in frames {
            let Some(&(_, from, to)) = lane.and_then(|l| ranges.iter().find(|r| r.0 == l)) else { continue };
            let (s, d) = fp.project_in(*p, from - 1e-6, to + 1e-6);
            // Points beyond either end of the path project onto its end: not a station.
            if s <= 0.0 || s >= len {
                continue;
            }
            if sd.last().is_none_or(|q| s > q.0 + 1e-6) {
                sd.push((s, d));
            }
        }
        let mut used = false;
        for w in sd.windows(2) {
            let ((s0, d0), (s1, d1)) = (w[0], w[1]);
            if s1 - s0 > MAX_GAP_M {
                continue;
            }
            // Stations in [s0, s1).
            let k0 = (s0 / len * n as f64).ceil() as usize;
            let mut k = k0;
            while k <= n && stations_m[k] < s1 {
                per[k].push(d0 + (d1 - d0) * (stations_m[k] - s0) / (s1 - s0));
                used = true;
                k += 1;
            }
        }
        vehicles += used as usize;
    }
    let count: Vec<usize> = per.iter().map(|v| v.len()).collect();
    let raw: Vec<Option<f64>> = per.iter().map(|v| (v.len() >= cfg.min_vehicles).then(|| robust_mean(v))).collect();
    // Fill: interpolate between observed stations, taper to 0 beyond them.
    let known: Vec<usize> = (0..=n).filter(|&k| raw[k].is_some()).collect();
    let mut filled = vec![0.0; n + 1];
    if let (Some(&first), Some(&last)) = (known.first(), known.last()) {
        for k in 0..=n {
            filled[k] = if let Some(v) = raw[k] {
                v
            } else if k < first {
                raw[first].unwrap() * (1.0 - (stations_m[first] - stations_m[k]) / TAPER_M).max(0.0)
            } else if k > last {
                raw[last].unwrap() * (1.0 - (stations_m[k] - stations_m[last]) / TAPER_M).max(0.0)
            } else {
                let i = known.partition_point(|&j| j < k);
                let (a, b) = (known[i - 1], known[i]);
                let u = (stations_m[k] - stations_m[a]) / (stations_m[b] - stations_m[a]);
                raw[a].unwrap() * (1.0 - u) + raw[b].unwrap() * u
            };
        }
    }
    // Moving average over +-smooth_m (window shrinks at the ends).
    let h = (cfg.smooth_m / (len / n as f64)).round() as usize;
    let offset_m = (0..=n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(h), (k + h).min(n));
            filled[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect();
    MeanPath { stations_m, offset_m, count, vehicles }
}

/// The centerline moved by `offset_m` along its left normal at each station.
pub fn offset_polyline(centerline: &[Vec2], stations_m: &[f64], offset_m: &[f64]) -> Vec<Vec2> {
    let fp = FrenetPath::new(centerline.to_vec(), 0.0);
    let len = fp.length_m();
    stations_m
        .iter()
        .zip(offset_m)
        .map(|(&s, &o)| {
            let t = fp.point_at((s + 0.5).min(len)) - fp.point_at((s - 0.5).max(0.0));
            let t = t / t.norm().max(1e-12);
            fp.point_at(s) + Vec2::new(-t.y, t.x) * o
        })
        .collect()
}

/// Decides the reference of one path: (polyline to use, report). Its vehicles are the
/// tracks `vehicles` (indices into `imp.tracks`: those that drive the path's movement).
pub fn reference_path(imp: &Import, vehicles: &BTreeSet<usize>, chain: &BTreeSet<i64>, centerline: &[Vec2], ranges: &[(i64, f64, f64)], cfg: &RefPathConfig) -> (Vec<Vec2>, PathReference) {
    if cfg.mode == MeanPathMode::Centerline {
        return (centerline.to_vec(), PathReference::centerline("--reference-path centerline"));
    }
    let tracks_on: Vec<Vec<(Vec2, Option<i64>)>> = imp
        .tracks
        .iter()
        .zip(&imp.matched)
        .enumerate()
        .filter(|(i, _)| vehicles.contains(i))
        .map(|(_, (t, m))| {
            t.frames
                .iter()
                .zip(&m.per_frame)
                .map(|(f, l)| (f.pos + Vec2::new(f.psi_rad.cos(), f.psi_rad.sin()) * (t.length_m / 2.0), l.filter(|l| chain.contains(l))))
                .collect()
        })
        .collect();
    let mp = mean_offsets(centerline, ranges, &tracks_on, cfg);
    let step = mp.stations_m.get(1).copied().unwrap_or(0.0);
    let observed_m = mp.count.iter().filter(|&&c| c >= cfg.min_vehicles).count() as f64 * step;
    let abs: Vec<f64> = mp.offset_m.iter().map(|o| o.abs()).collect();
    let max_shift = abs.iter().cloned().fold(0.0, f64::max);
    let mean_shift = abs.iter().sum::<f64>() / abs.len().max(1) as f64;
    let shifted_m = abs.iter().filter(|&&a| a >= cfg.min_shift_m).count() as f64 * step;
    let enough = mp.vehicles >= cfg.min_vehicles && observed_m > 0.0;
    let (use_mean, why) = match cfg.mode {
        MeanPathMode::Vehicles if enough => (true, format!("--reference-path vehicles: {} vehicles", mp.vehicles)),
        MeanPathMode::Vehicles => (false, format!("{} vehicle(s) drive the path, fewer than {} (or none at one station)", mp.vehicles, cfg.min_vehicles)),
        _ if !enough => (false, format!("{} vehicle(s) drive the path, fewer than {} (or none at one station)", mp.vehicles, cfg.min_vehicles)),
        _ if shifted_m >= cfg.min_shifted_m => {
            (true, format!("the mean path of {} vehicles lies >= {} m off the centerline over {:.0} m (>= {} m)", mp.vehicles, cfg.min_shift_m, shifted_m, cfg.min_shifted_m))
        }
        _ => (false, format!("the mean path of {} vehicles lies >= {} m off the centerline over {:.0} m only (< {} m)", mp.vehicles, cfg.min_shift_m, shifted_m, cfg.min_shifted_m)),
    };
    let rep = PathReference {
        source: if use_mean { "vehicles" } else { "centerline" }.into(),
        why,
        vehicles: mp.vehicles,
        observed_m,
        mean_path_max_shift_m: max_shift,
        mean_path_mean_shift_m: mean_shift,
        max_shift_m: if use_mean { max_shift } else { 0.0 },
        mean_shift_m: if use_mean { mean_shift } else { 0.0 },
    };
    let poly = if use_mean { offset_polyline(centerline, &mp.stations_m, &mp.offset_m) } else { centerline.to_vec() };
    (poly, rep)
}
