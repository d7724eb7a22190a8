//! Recorded tracks replayed through the simulator seam: a zone's two reference paths
//! (lanelet chains through its two lanelets) and a [`Recorded`] backend that reports
//! each matched vehicle as an [`Observation`] on them, so the same [`Extractor`] that
//! runs on SUMO labels recorded pairs; [`write_domain`] writes the dataset domain.
//!
//! Positions are front bumpers (centre + half the length along the yaw), as in SUMO. A
//! vehicle is on a path while its matched lanelet is one of the path's lanelets, and
//! through gaps of up to [`BRIDGE_FRAMES`] between two such frames (off the lanelets,
//! or on one outside the path, where the matcher loses a driver cutting across); its
//! route follows path A (B) when it drives the zone's movement A (B) (its run through
//! the zone's lanelet is the tail of the movement's route, [`super::zones`]); vehicles
//! of other movements are on the path only where they share its lanelets. Vehicles on
//! neither whose track passes within [`CONFLICT_RADIUS_M`] of the conflict point are
//! foes, `s` measured along their own track.
use super::lanelet::LaneletMap;
use super::refpath::{reference_path, PathReference, RefPathConfig};
use super::zones::{bridge, every_movement, tracks_on_route, tracks_through, Zone, ZoneKind};
use super::{Import, ImportError};
use crate::extract::{Counts, ExtractConfig, Extractor};
use crate::math::frenet::FrenetPath;
use crate::math::{cumulative_lengths, segment_intersection, Vec2};
use crate::sim::{Backend, Observation, OnPath, PathId, SimError, CONFLICT_RADIUS_M};
use serde::Serialize;
use std::collections::{BTreeSet, HashMap};
use std::path::Path;

/// Reference paths extend at least this far upstream of the conflict point, metres.
pub const UPSTREAM_M: f64 = 120.0;
/// ... and this far downstream, metres.
pub const DOWNSTREAM_M: f64 = 30.0;
/// Recorded frames are 10 Hz.
pub const STEP_S: f64 = 0.1;
/// A vehicle's frames off a path's lanelets between two frames on them at most this
/// many frames apart are on the path: the matcher's gaps (off every lanelet, or on a
/// lanelet outside the path, while a driver cuts across a ring's lanelets) do not
/// break its observation, as a simulated vehicle never leaves its lanes (2 s).
pub const BRIDGE_FRAMES: usize = 20;
/// Time between the end of one recording and the start of the next in the replay,
/// seconds (longer than the extractor's default `max_resolve_s`).
pub const RECORDING_GAP_S: f64 = 120.0;

/// One reference path of a zone.
#[derive(Debug, Clone, Serialize)]
pub struct ZonePath {
    /// The movement (`A1`, `B2`, see [`Zone::movement`]; `A-`: no vehicle drives it).
    pub movement: String,
    /// The movement's route: the lanelets its vehicles drive from their entry to past
    /// the conflict point ([`super::zones::movements`]).
    pub route: Vec<i64>,
    /// Matched tracks that drive the route.
    pub route_vehicles: usize,
    /// The path's lanelets: the route, then the lanelets most of its vehicles drive on
    /// until [`DOWNSTREAM_M`] lies past the zone's lanelet.
    pub lanelets: Vec<i64>,
    pub polyline: Vec<[f64; 2]>,
    /// Arc length of the conflict point from the path's start, metres.
    pub conflict_s_m: f64,
    /// Centerline or the vehicles' mean path, and how far the path moved.
    pub reference: PathReference,
}

/// The centerline of `chain`: (points, (lanelet, from, to) arc-length ranges, arc
/// length of `lane`'s start).
fn chain_polyline(map: &LaneletMap, chain: &[i64], lane: i64) -> (Vec<Vec2>, Vec<(i64, f64, f64)>, f64) {
    let mut pts: Vec<Vec2> = Vec::new();
    let mut ranges = Vec::new();
    let mut lane_from = 0.0;
    for l in chain {
        let from = crate::math::polyline_length(&pts);
        if *l == lane {
            lane_from = from;
        }
        for p in &map.lanelets[l].centerline {
            if pts.last().is_none_or(|q| (q - p).norm() > 1e-6) {
                pts.push(*p);
            }
        }
        ranges.push((*l, from, crate::math::polyline_length(&pts)));
    }
    (pts, ranges, lane_from)
}

/// The path of a movement through `lane`: its `route`, then, until [`DOWNSTREAM_M`]
/// of lanelets lies after `lane`, the successor that most of `tracks` drive next (ties:
/// the lower id); it ends where none of them drives on.
pub fn movement_chain(map: &LaneletMap, matched: &[super::matching::Matched], tracks: &[usize], lane: i64, route: &[i64]) -> Vec<i64> {
    let mut chain = route.to_vec();
    let at = chain.iter().position(|l| *l == lane).unwrap_or(0);
    let mut down: f64 = chain[at + 1..].iter().map(|l| map.lanelets[l].length_m()).sum();
    while down < DOWNSTREAM_M {
        let last = *chain.last().unwrap();
        let mut next: std::collections::BTreeMap<i64, usize> = std::collections::BTreeMap::new();
        // The next lanelet each track drives after `last` (or after the lanelet it
        // skipped to, bridged over the skipped ones).
        for &t in tracks {
            let seq = &matched[t].sequence;
            let Some(j) = seq.iter().position(|l| *l == lane) else { continue };
            let k = seq[j..].iter().position(|l| *l == last).map(|k| j + k + 1).or_else(|| (j + 1..seq.len()).find(|&i| bridge(map, last, seq[i]).is_some()));
            let n = k.and_then(|k| seq.get(k).copied());
            if let Some(n) = n.filter(|n| !chain.contains(n)) {
                if let Some(mid) = bridge(map, last, n) {
                    *next.entry(mid.first().copied().unwrap_or(n)).or_default() += 1;
                }
            }
        }
        let Some((&n, _)) = next.iter().max_by(|x, y| x.1.cmp(y.1).then(y.0.cmp(x.0))) else { break };
        down += map.lanelets[&n].length_m();
        chain.push(n);
    }
    chain
}

/// The chain through `lane` on the map alone (no vehicle consulted: for a lanelet no
/// vehicle drives, where nothing is replayed): first predecessors (lowest id) until
/// `UPSTREAM_M` of length lies before it, first successors until `DOWNSTREAM_M` after.
fn map_chain(map: &LaneletMap, lane: i64) -> Vec<i64> {
    let mut chain = vec![lane];
    let mut up = 0.0;
    while up < UPSTREAM_M {
        match map.predecessors(chain[0]).into_iter().find(|p| !chain.contains(p)) {
            Some(p) => {
                up += map.lanelets[&p].length_m();
                chain.insert(0, p);
            }
            None => break,
        }
    }
    let mut down = 0.0;
    while down < DOWNSTREAM_M {
        match map.successors[chain.last().unwrap()].iter().find(|s| !chain.contains(s)) {
            Some(&s) => {
                down += map.lanelets[&s].length_m();
                chain.push(s);
            }
            None => break,
        }
    }
    chain
}

/// The map-only chain through `lane` on its centerlines ([`map_chain`]: no vehicle
/// consulted, for lanelets no vehicle drives; [`zone_paths`] follows the vehicles).
pub fn zone_path(map: &LaneletMap, lane: i64, point: Vec2) -> ZonePath {
    let chain = map_chain(map, lane);
    let (pts, _, lane_from) = chain_polyline(map, &chain, lane);
    let fp = FrenetPath::new(pts.clone(), 0.0);
    let (s, _) = fp.project_in(point, lane_from, lane_from + map.lanelets[&lane].length_m() + 1e-6);
    ZonePath {
        movement: String::new(),
        route: Vec::new(),
        route_vehicles: 0,
        lanelets: chain,
        polyline: pts.iter().map(|p| [p.x, p.y]).collect(),
        conflict_s_m: s,
        reference: PathReference::centerline("the map's centerline (vehicles not consulted)"),
    }
}

/// The tracks on the zone's two movements (A, B) ([`super::zones::tracks_on_route`]; a
/// movement set, `A*` or `B*`, has every track through the lanelet,
/// [`super::zones::tracks_through`]).
pub fn movement_tracks(imp: &Import, zone: &Zone) -> [Vec<usize>; 2] {
    [(zone.lanelet_a, &zone.route_a, 'A'), (zone.lanelet_b, &zone.route_b, 'B')].map(|(lane, route, tag)| {
        if every_movement(&zone.movement, tag) {
            tracks_through(&imp.map, &imp.matched, lane, zone.lanelet_after)
        } else {
            tracks_on_route(&imp.map, &imp.matched, lane, zone.lanelet_after, route)
        }
    })
}

/// A zone's two reference paths (A, B) along its two movements: each movement's route
/// and the lanelets its vehicles drive on ([`movement_chain`]; a lanelet no vehicle
/// drives gets the map's chain, [`zone_path`]), on its centerline or on the mean path
/// of the movement's vehicles as `cfg` decides ([`super::refpath`]). Where a path
/// moved, the conflict point's arc length is taken where the two final paths cross
/// nearest the zone's point (crossings), else at the same station of the centerline
/// (merges, or no crossing within 10 m).
pub fn zone_paths(imp: &Import, zone: &Zone, cfg: &RefPathConfig) -> [ZonePath; 2] {
    let pt = Vec2::new(zone.point[0], zone.point[1]);
    let on = movement_tracks(imp, zone);
    let sides = [(zone.lanelet_a, &zone.route_a, &on[0], 'A'), (zone.lanelet_b, &zone.route_b, &on[1], 'B')];
    let built = sides.map(|(lane, route, tracks, tag)| {
        let chain = if route.is_empty() { map_chain(&imp.map, lane) } else { movement_chain(&imp.map, &imp.matched, tracks, lane, route) };
        let (pts, ranges, lane_from) = chain_polyline(&imp.map, &chain, lane);
        let fp = FrenetPath::new(pts.clone(), 0.0);
        let (cs, _) = fp.project_in(pt, lane_from, lane_from + imp.map.lanelets[&lane].length_m() + 1e-6);
        let set: BTreeSet<i64> = chain.iter().copied().collect();
        let vehicles: BTreeSet<usize> = tracks.iter().copied().collect();
        let (poly, rep) = reference_path(imp, &vehicles, &set, &pts, &ranges, cfg);
        // The same station on the moved path (its points are the stations).
        let new_s = if rep.source == "vehicles" {
            let cum = cumulative_lengths(&poly);
            let x = cs / fp.length_m() * (poly.len() - 1) as f64;
            let i = (x.floor() as usize).min(poly.len() - 2);
            cum[i] + (cum[i + 1] - cum[i]) * (x - i as f64)
        } else {
            cs
        };
        let mv = zone.movement.find('B').map_or(String::new(), |b| if tag == 'A' { zone.movement[..b].to_string() } else { zone.movement[b..].to_string() });
        (chain, poly, new_s, rep, (mv, route.clone(), tracks.len()))
    });
    let mut s = [built[0].2, built[1].2];
    if zone.kind == ZoneKind::Crossing && (built[0].3.source == "vehicles" || built[1].3.source == "vehicles") {
        let (pa, pb) = (&built[0].1, &built[1].1);
        let (ca, cb) = (cumulative_lengths(pa), cumulative_lengths(pb));
        let mut best: Option<(f64, f64, f64)> = None;
        for i in 0..pa.len() - 1 {
            for j in 0..pb.len() - 1 {
                if let Some((t, u)) = segment_intersection(pa[i], pa[i + 1], pb[j], pb[j + 1]) {
                    let x = pa[i] + (pa[i + 1] - pa[i]) * t;
                    let dist = (x - pt).norm();
                    if dist <= 10.0 && best.is_none_or(|b| dist < b.0) {
                        best = Some((dist, ca[i] + t * (ca[i + 1] - ca[i]), cb[j] + u * (cb[j + 1] - cb[j])));
                    }
                }
            }
        }
        if let Some((_, sa, sb)) = best {
            s = [sa, sb];
        }
    }
    let [a, b] = built;
    type Built = (Vec<i64>, Vec<Vec2>, f64, PathReference, (String, Vec<i64>, usize));
    let mk = |(chain, poly, _, rep, (movement, route, n)): Built, s: f64| ZonePath { movement, route, route_vehicles: n, lanelets: chain, polyline: poly.iter().map(|p| [p.x, p.y]).collect(), conflict_s_m: s, reference: rep };
    [mk(a, s[0]), mk(b, s[1])]
}

struct Veh {
    id: String,
    route: Option<PathId>,
    length_m: f64,
    /// Step index of the first frame.
    k0: i64,
    frames: Vec<(Vec2, f64, f64, Option<i64>)>,
    /// Foe: arc length along the track of each frame, minus that of its closest approach.
    foe_s: Option<Vec<f64>>,
    /// Per path, per frame: on the path (its lanelets, gaps bridged, [`BRIDGE_FRAMES`]).
    on: [Vec<bool>; 2],
}

/// Per frame, whether `lanes` puts it on `set`, with runs of frames off it between two
/// frames on it at most [`BRIDGE_FRAMES`] apart filled in.
fn on_path_frames(lanes: &[Option<i64>], set: &BTreeSet<i64>) -> Vec<bool> {
    let mut on: Vec<bool> = lanes.iter().map(|l| l.is_some_and(|l| set.contains(&l))).collect();
    let mut last: Option<usize> = None;
    for i in 0..on.len() {
        if on[i] {
            if let Some(j) = last.filter(|&j| i - j > 1 && i - j <= BRIDGE_FRAMES) {
                on[j + 1..i].iter_mut().for_each(|x| *x = true);
            }
            last = Some(i);
        }
    }
    on
}

/// The replaying backend of one zone.
pub struct Recorded {
    paths: [FrenetPath; 2],
    vehicles: Vec<Veh>,
    k: i64,
    k_end: i64,
    /// Each recording's (track file stem's) start in the replay, steps.
    offsets: HashMap<String, i64>,
}

impl Recorded {
    /// The replay on the default reference paths ([`zone_paths`] with
    /// [`RefPathConfig::default`]).
    pub fn new(imp: &Import, zone: &Zone) -> Recorded {
        Recorded::with_paths(imp, zone, &zone_paths(imp, zone, &RefPathConfig::default()))
    }

    /// The replay on the given reference paths (A, B).
    pub fn with_paths(imp: &Import, zone: &Zone, zp: &[ZonePath; 2]) -> Recorded {
        let pt = Vec2::new(zone.point[0], zone.point[1]);
        let paths = [0, 1].map(|i| FrenetPath::new(zp[i].polyline.iter().map(|p| Vec2::new(p[0], p[1])).collect(), zp[i].conflict_s_m));
        let sets = [0, 1].map(|i| zp[i].lanelets.iter().copied().collect::<BTreeSet<i64>>());
        let mut vehicles: Vec<Veh> = Vec::new();
        // A vehicle's route follows a path when it drives that path's movement.
        let [on_a, on_b] = movement_tracks(imp, zone).map(|v| v.into_iter().collect::<BTreeSet<usize>>());
        // Each recording (track file) starts at its own time 0: they are replayed one
        // after the other, RECORDING_GAP_S apart, so no pair mixes two recordings.
        let (mut file, mut offset_k, mut end_k) = (None, 0i64, 0i64);
        let mut offsets = HashMap::new();
        for (i, (t, m)) in imp.tracks.iter().zip(&imp.matched).enumerate() {
            let Some(first) = t.frames.first() else { continue };
            let rec = imp.recording.get(i).copied();
            if rec != file {
                if file.is_some() {
                    offset_k = end_k + (RECORDING_GAP_S / STEP_S).round() as i64;
                }
                file = rec;
                offsets.insert(t.id.rsplit_once(':').map_or("", |x| x.0).to_string(), offset_k);
            }
            let route = if on_a.contains(&i) {
                Some(PathId::A)
            } else if on_b.contains(&i) {
                Some(PathId::B)
            } else {
                None
            };
            let front = |f: &super::tracks::Frame| f.pos + Vec2::new(f.psi_rad.cos(), f.psi_rad.sin()) * (t.length_m / 2.0);
            let fronts: Vec<Vec2> = t.frames.iter().map(front).collect();
            let foe_s = if route.is_none() {
                let (ci, cd) = fronts.iter().enumerate().map(|(i, p)| (i, (p - pt).norm())).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
                (cd <= CONFLICT_RADIUS_M).then(|| {
                    let cum = cumulative_lengths(&fronts);
                    cum.iter().map(|c| c - cum[ci]).collect()
                })
            } else {
                None
            };
            let frames = t.frames.iter().zip(&fronts).zip(&m.per_frame).map(|((f, p), l)| (*p, f.vel.norm(), f.psi_rad.to_degrees(), *l)).collect();
            let on = [0, 1].map(|p| on_path_frames(&m.per_frame, &sets[p]));
            let k0 = offset_k + (first.t_s / STEP_S).round() as i64;
            end_k = end_k.max(k0 + t.frames.len() as i64);
            vehicles.push(Veh { id: t.id.clone(), route, length_m: t.length_m, k0, frames, foe_s, on });
        }
        let k_start = vehicles.iter().map(|v| v.k0).min().unwrap_or(0) - 1;
        let k_end = vehicles.iter().map(|v| v.k0 + v.frames.len() as i64).max().unwrap_or(0);
        Recorded { paths, vehicles, k: k_start, k_end, offsets }
    }

    /// A replayed vehicle in its recording's terms: (track file stem, track id, the
    /// replay's time `t_s` on that recording's clock).
    pub fn in_recording<'a>(&self, veh: &'a str, t_s: f64) -> (&'a str, &'a str, f64) {
        let (stem, id) = veh.rsplit_once(':').unwrap_or(("", veh));
        let off = self.offsets.get(stem).copied().unwrap_or(0);
        (stem, id, t_s - off as f64 * STEP_S)
    }

    fn refuse(&self, what: &str) -> SimError {
        SimError::Backend { backend: "recorded".into(), msg: format!("recorded traffic cannot be controlled ({what})") }
    }
}

impl Backend for Recorded {
    fn name(&self) -> &'static str {
        "recorded"
    }
    fn step(&mut self) -> Result<f64, SimError> {
        self.k += 1;
        Ok(self.k as f64 * STEP_S)
    }
    fn observe(&mut self, out: &mut Vec<Observation>) -> Result<(), SimError> {
        for v in &self.vehicles {
            let i = self.k - v.k0;
            if i < 0 || i >= v.frames.len() as i64 {
                continue;
            }
            let (pos, speed, heading_deg, _) = v.frames[i as usize];
            let mut on_path = [None, None];
            for p in PathId::BOTH {
                if v.on[p as usize][i as usize] {
                    let (s, d) = self.paths[p as usize].project(pos);
                    on_path[p as usize] = Some(OnPath { s_m: s, d_m: d });
                }
            }
            let foe = v.foe_s.as_ref().map(|s| OnPath { s_m: s[i as usize], d_m: 0.0 });
            if on_path.iter().all(|o| o.is_none()) && foe.is_none() {
                continue;
            }
            out.push(Observation { id: v.id.clone(), route_path: v.route, pos, speed_mps: speed, heading_deg, length_m: v.length_m, on_path, foe });
        }
        Ok(())
    }
    fn demand_left(&mut self) -> Result<bool, SimError> {
        Ok(self.k < self.k_end)
    }
    fn take_control(&mut self, _veh: &str) -> Result<(), SimError> {
        Err(self.refuse("take_control"))
    }
    fn set_target_speed(&mut self, _veh: &str, _v: Option<f64>) -> Result<(), SimError> {
        Err(self.refuse("set_target_speed"))
    }
    fn release(&mut self, _veh: &str) -> Result<(), SimError> {
        Err(self.refuse("release"))
    }
    fn collisions(&mut self) -> Result<Vec<String>, SimError> {
        Ok(Vec::new())
    }
    fn close(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

/// A source file and its SHA-256.
#[derive(Debug, Clone, Serialize)]
pub struct SourceFile {
    pub path: String,
    pub sha256: String,
}

/// `domain.json` of a recorded dataset domain.
#[derive(Debug, Clone, Serialize)]
pub struct RecordedRecord {
    pub domain: String,
    pub source: &'static str,
    pub tracks: Vec<SourceFile>,
    pub map: SourceFile,
    pub zone: Zone,
    pub path_a: ZonePath,
    pub path_b: ZonePath,
    /// The settings that chose each path's reference (see `path_a.reference`).
    pub reference_paths: RefPathConfig,
    pub extraction: ExtractConfig,
    pub samples_per_class: usize,
    /// How the classes were balanced, with the kept counts before and after.
    pub balance: BalanceRecord,
    pub vehicles: usize,
    /// Rejections by filter (`rejected_*`, one row each in `rejections.csv`) and the
    /// kept counts after balancing.
    pub counts: Counts,
    pub lateral: crate::sample::LateralSpread,
}

pub use crate::extract::settings::Balance;

/// Samples kept per class of one zone, and the balancing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    pub per_class: usize,
    pub balance: Balance,
}

/// `domain.json`'s `balance`: the mode, and the kept counts per class ([yield, pass])
/// before balancing (the reservoirs) and after (as in `counts.kept`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BalanceRecord {
    pub mode: Balance,
    pub before: [u64; 2],
    pub after: [u64; 2],
}

fn source(p: &Path) -> Result<SourceFile, ImportError> {
    let b = std::fs::read(p).map_err(|e| ImportError::io(p, e))?;
    Ok(SourceFile { path: p.display().to_string(), sha256: crate::util::sha256_hex(&b) })
}

/// Replays `zone` through the extractor and writes `out_root/<domain>/`
/// (`interactions.csv`, `windows.csv`, `rejections.csv`, `domain.json`) in a temporary
/// directory renamed into place, so nothing half-written is left.
pub fn write_domain(imp: &Import, zone: &Zone, domain: &str, out_root: &Path, cfg: &ExtractConfig, per_class: usize) -> Result<RecordedRecord, ImportError> {
    write_domain_with(imp, zone, domain, out_root, cfg, &Sampling { per_class, balance: Balance::None }, &RefPathConfig::default())
}

/// [`write_domain`] with the reference paths chosen by `paths` and the classes balanced
/// as `sampling` says. Every candidate is decided: after the last recording, one empty
/// step lets the pairs still pending end as unresolved, as those of the earlier
/// recordings do in the gap after theirs.
pub fn write_domain_with(imp: &Import, zone: &Zone, domain: &str, out_root: &Path, cfg: &ExtractConfig, sampling: &Sampling, paths: &RefPathConfig) -> Result<RecordedRecord, ImportError> {
    let pt = Vec2::new(zone.point[0], zone.point[1]);
    let [path_a, path_b] = zone_paths(imp, zone, paths);
    let mut be = Recorded::with_paths(imp, zone, &[path_a.clone(), path_b.clone()]);
    let mut ex = Extractor::new(pt, cfg.clone(), domain, sampling.per_class).with_rejections();
    std::fs::create_dir_all(out_root).map_err(|e| ImportError::io(out_root, e))?;
    let tmp = crate::util::temp_dir_in(out_root, &format!(".{domain}.")).map_err(|e| ImportError::io(out_root, e))?;
    let mut rejections = crate::dataset::RejectionsWriter::create(tmp.path(), true).map_err(|e| ImportError::io(tmp.path(), e))?;
    // The track file of each recording (its stem is in the vehicles' ids).
    let files: HashMap<String, String> = imp
        .track_files
        .iter()
        .filter_map(|p| Some((p.file_stem()?.to_string_lossy().to_string(), p.file_name()?.to_string_lossy().to_string())))
        .collect();
    let mut write_rejections = |ex: &mut Extractor, be: &Recorded| -> Result<(), ImportError> {
        for r in ex.drain_rejections() {
            let (stem, a, t_s) = be.in_recording(&r.a, r.t_s);
            let (_, b, _) = be.in_recording(&r.b, r.t_s);
            let others = r.others.iter().map(|o| be.in_recording(o, 0.0).1.to_string()).collect();
            let row = crate::extract::Rejection { a: a.to_string(), b: b.to_string(), t_s, others, ..r.clone() };
            rejections.write(Some(files.get(stem).map_or(stem, |f| f.as_str())), &row).map_err(|e| ImportError::io(tmp.path(), e))?;
        }
        Ok(())
    };
    let mut obs = Vec::new();
    let mut seen: HashMap<String, ()> = HashMap::new();
    let sim = |e: SimError| ImportError::io(out_root, e);
    let mut t = 0.0;
    while be.demand_left().map_err(sim)? {
        t = be.step().map_err(sim)?;
        obs.clear();
        be.observe(&mut obs).map_err(sim)?;
        for o in &obs {
            seen.insert(o.id.clone(), ());
        }
        ex.step(t, &obs);
        write_rejections(&mut ex, &be)?;
    }
    ex.step(t + STEP_S, &[]);
    write_rejections(&mut ex, &be)?;
    drop(write_rejections);
    rejections.finish().map_err(|e| ImportError::io(tmp.path(), e))?;
    let before = ex.counts.kept;
    if sampling.balance == Balance::Min {
        ex.cap_per_class(before[0].min(before[1]) as usize);
    }
    let balance = BalanceRecord { mode: sampling.balance, before, after: ex.counts.kept };
    let (samples, counts) = ex.into_samples();
    crate::dataset::write_domain(tmp.path(), &samples).map_err(|e| ImportError::io(tmp.path(), e))?;
    let rec = RecordedRecord {
        domain: domain.to_string(),
        source: "interaction",
        tracks: imp.track_files.iter().map(|p| source(p)).collect::<Result<_, _>>()?,
        map: source(&imp.map_file)?,
        zone: zone.clone(),
        path_a,
        path_b,
        reference_paths: paths.clone(),
        extraction: cfg.clone(),
        samples_per_class: sampling.per_class,
        balance,
        vehicles: seen.len(),
        lateral: crate::sample::LateralSpread::of(&samples),
        counts,
    };
    let json = tmp.path().join(crate::netgen::DOMAIN_JSON);
    crate::util::write_atomic(&json, (serde_json::to_string_pretty(&rec).unwrap() + "\n").as_bytes()).map_err(|e| ImportError::io(&json, e))?;
    let final_dir = out_root.join(domain);
    crate::util::replace_dir(tmp, &final_dir).map_err(|e| ImportError::io(&final_dir, e))?;
    Ok(rec)
}
