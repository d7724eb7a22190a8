//! Surrogate safety measures (TTC, PET, collisions) and time loss computed in Rust
//! from the observed tracks, so that every simulator backend has them.
//!
//! [`Ssm::step`] consumes each step's [`Observation`]s (the vehicles on the two
//! reference paths' lanes near the conflict point, see [`crate::sim::Backend::observe`])
//! and nothing else. Definitions, with `s` the Frenét arc length of a vehicle's *front
//! bumper* on its path (negative before the conflict point), `v` its speed, `L` its
//! length and `w` the vehicle width [`SsmConfig::vehicle_width_m`]:
//!
//! - **Conflict area** of a path: `s` in `[-h, +h]`. For crossing paths `h = w / 2`
//!   (the area a foe of width `w` covers, as SUMO's SSM device approximates it); for
//!   merging paths (roundabout entries, on-ramps) `h = 0`: the merge point, after
//!   which both paths share the lane. A vehicle *occupies* the area from the moment
//!   its front reaches `-h` (**entry**) until its rear passes `+h` (**exit**: front at
//!   `h + L`); both times are interpolated linearly between steps.
//! - **Encounters** are unordered vehicle pairs of two kinds:
//!   - *conflict*: a vehicle whose route follows path A and one whose route follows
//!     path B (the pair that meets at the conflict point), opened when both are
//!     observed at the same step and neither has exited the conflict area;
//!   - *following*: consecutive vehicles (any route) on one path's lanes, the leader
//!     ahead, that are not a conflict pair; opened at the first step with a TTC below
//!     the logging threshold.
//! - **TTC** (time to collision) at a step: the time until the two would collide if
//!   both kept their current speeds, from the observations of that step alone.
//!   - conflict pair, crossing paths: the earliest `τ >= 0` at which both occupy their
//!     conflict area at once (`s_k + v_k τ >= -h` and `s_k - L_k + v_k τ <= h` for both
//!     `k`); already both inside gives 0;
//!   - conflict pair, merging paths: the earliest `τ >= 0` at which both fronts are at
//!     or past the merge point and the two footprints overlap along the shared lane
//!     (`s_i - L_i + v_i τ <= s_j + v_j τ` and the same with `i`, `j` swapped): this is
//!     the follower reaching the merge point while the leader's rear is not past it,
//!     or the follower catching up with the leader on the shared lane;
//!   - following pair: `gap / (v_f - v_l)` when the follower is faster, with
//!     `gap = s_l - L_l - s_f` (bumper to bumper along the path);
//!   - undefined when no collision lies ahead at constant speeds. An encounter's
//!     **min TTC** is the smallest TTC over the steps both were observed.
//! - **PET** (post-encroachment time) of a conflict pair: the entry time of the
//!   vehicle that entered the conflict area second minus the exit time of the one
//!   that entered first (0 if the second entered before the first had left); only
//!   when both times were observed.
//! - **Collision**: the two footprints overlap at a step. A footprint is the rectangle
//!   `L x w` behind the front bumper, aligned with the tangent of the vehicle's path at
//!   its `s` (its route path, else the path whose lanes it is on): the observed heading
//!   comes from the displacement between steps and turns sideways when a crawling
//!   vehicle drifts laterally (sublane model), which would make queues "collide".
//! - **Time loss** of a vehicle whose route follows a path, over the stretch on which it
//!   was observed on that path: `(t_last - t_first) - (s_last - s_first) / v_free`,
//!   with `v_free` the vehicle's own highest observed speed (its desired speed, as
//!   SUMO's `timeLoss` uses it), but at least [`FREE_SPEED_FLOOR`] x the path's
//!   approach speed limit. Vehicles still in the zone when the run ends count with
//!   the stretch observed so far (`finished = false`).
//!
//! An encounter is kept (logged) when its min TTC is below [`SsmConfig::ttc_log_s`],
//! its PET below [`SsmConfig::pet_log_s`], or it collided: SUMO's SSM device's default
//! thresholds (3 s, 2 s). Besides its results (one record per logged encounter and per
//! vehicle, and the ids seen), memory holds only the vehicles in the zone and the open
//! encounters.
//! `tests/integration/stream.rs` compares these with SUMO's SSM device and tripinfo on the same run.
use crate::math::frenet::FrenetPath;
use crate::math::Vec2;
use crate::sim::{Observation, PathId};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// The free-flow speed of a vehicle is its highest observed speed, but at least this
/// fraction of its path's approach speed limit (a queued vehicle that never reached its
/// desired speed while observed still counts its delay).
pub const FREE_SPEED_FLOOR: f64 = 0.8;

/// Settings of the safety measures (documented defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SsmConfig {
    /// Width of every vehicle's footprint, metres (default 1.8, SUMO's passenger car).
    pub vehicle_width_m: f64,
    /// Keep an encounter whose min TTC is below this, seconds (default 3.0).
    pub ttc_log_s: f64,
    /// Keep a conflict encounter whose PET is below this, seconds (default 2.0).
    pub pet_log_s: f64,
    /// A conflict encounter stays open this long after one of its vehicles left the
    /// zone, waiting for the other's entry into the conflict area, seconds (default 10).
    pub pet_horizon_s: f64,
}

impl Default for SsmConfig {
    fn default() -> Self {
        SsmConfig { vehicle_width_m: 1.8, ttc_log_s: 3.0, pet_log_s: 2.0, pet_horizon_s: 10.0 }
    }
}

/// What kind of pair an encounter is (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EncounterKind {
    Conflict,
    Following,
}

/// One logged encounter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Encounter {
    pub kind: EncounterKind,
    /// Conflict: [path-A vehicle, path-B vehicle]; following: [leader, follower] at the
    /// encounter's first step.
    pub veh: [String; 2],
    /// Route path of each vehicle.
    pub route_path: [Option<PathId>; 2],
    /// First and last step at which the pair was observed together, seconds.
    pub begin_s: f64,
    pub end_s: f64,
    pub min_ttc_s: Option<f64>,
    /// Step time of the min TTC, seconds.
    pub min_ttc_time_s: Option<f64>,
    /// Conflict encounters: entry and exit of the conflict area per vehicle, seconds.
    pub entry_s: [Option<f64>; 2],
    pub exit_s: [Option<f64>; 2],
    pub pet_s: Option<f64>,
    pub collision: bool,
}

/// Time loss of one vehicle over its observed stretch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehicleDelay {
    pub id: String,
    pub route_path: PathId,
    pub first_s: f64,
    pub last_s: f64,
    /// Distance driven along its path while observed, metres.
    pub distance_m: f64,
    pub free_speed_mps: f64,
    pub time_loss_s: f64,
    /// Whether it left the zone before the run ended.
    pub finished: bool,
}

/// Summary of a run's safety and delay.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SsmSummary {
    /// Vehicles observed, and of those the ones whose route follows path A.
    pub vehicles: usize,
    pub path_a_vehicles: usize,
    /// Observed time of all vehicles in the zone, hours.
    pub vehicle_hours: f64,
    /// Distinct vehicles whose footprints overlapped another's.
    pub collision_vehicles: usize,
    /// Logged encounters involving a path-A vehicle.
    pub encounters: usize,
    /// Of those, encounters with min TTC < 1.5 s, and their min TTC.
    pub ttc_below_1_5_s: usize,
    pub min_ttc_s: Option<f64>,
    /// Conflict encounters with PET < 1 s, and the smallest PET of conflict encounters.
    pub pet_below_1_s: usize,
    pub min_pet_s: Option<f64>,
    /// Mean time loss of path-A vehicles, and of every vehicle following a path
    /// (finished and unfinished trips), seconds.
    pub mean_time_loss_a_s: Option<f64>,
    pub mean_time_loss_all_s: Option<f64>,
    pub unfinished_vehicles: usize,
}

struct Veh {
    route_path: Option<PathId>,
    length_m: f64,
    seen_step: u64,
    last_t: f64,
    /// Latest (t, s) on its route path.
    own: Option<(f64, f64)>,
    entry: Option<f64>,
    exit: Option<f64>,
    /// First (t, s) on its route path, and highest speed.
    first: Option<(f64, f64)>,
    max_v: f64,
}

struct Open {
    enc: Encounter,
    /// Last step at which each vehicle was observed (for closing).
    gone_at: [Option<f64>; 2],
}

/// The safety measures of one run, fed step by step.
pub struct Ssm {
    cfg: SsmConfig,
    merging: bool,
    /// Free-flow speed limit of each path, m/s.
    limit_mps: [f64; 2],
    /// The reference paths (footprint headings).
    paths: [FrenetPath; 2],
    step_no: u64,
    last_t: f64,
    veh: HashMap<String, Veh>,
    open: BTreeMap<(String, String), Open>,
    pub encounters: Vec<Encounter>,
    pub delays: Vec<VehicleDelay>,
    collided: BTreeSet<String>,
    seen: BTreeSet<String>,
    seen_a: BTreeSet<String>,
    vehicle_s: f64,
}

/// Key of an unordered pair.
fn key(a: &str, b: &str) -> (String, String) {
    if a <= b {
        (a.to_string(), b.to_string())
    } else {
        (b.to_string(), a.to_string())
    }
}

/// Earliest `τ >= 0` with `a + b τ >= 0` for every `(a, b)`, if any.
fn earliest(conds: &[(f64, f64)]) -> Option<f64> {
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    for &(a, b) in conds {
        if b.abs() < 1e-12 {
            if a < 0.0 {
                return None;
            }
        } else if b > 0.0 {
            lo = lo.max(-a / b);
        } else {
            hi = hi.min(-a / b);
        }
    }
    (lo <= hi && lo.is_finite()).then_some(lo)
}

/// Front-bumper state of a vehicle on a path: (s, v, L).
#[derive(Clone, Copy)]
struct Kin {
    s: f64,
    v: f64,
    l: f64,
}

/// TTC of a conflict pair on crossing paths (conflict areas of half-length `h`).
fn ttc_crossing(i: Kin, j: Kin, h: f64) -> Option<f64> {
    earliest(&[(i.s + h, i.v), (h + i.l - i.s, -i.v), (j.s + h, j.v), (h + j.l - j.s, -j.v)])
}

/// TTC of a conflict pair on merging paths (merge point at s = 0, shared lane after).
fn ttc_merging(i: Kin, j: Kin) -> Option<f64> {
    earliest(&[(i.s, i.v), (j.s, j.v), (j.s - i.s + i.l, j.v - i.v), (i.s - j.s + j.l, i.v - j.v)])
}

/// TTC of a follower behind a leader on one path.
fn ttc_following(leader: Kin, follower: Kin) -> Option<f64> {
    let gap = leader.s - leader.l - follower.s;
    (follower.v > leader.v && gap >= 0.0).then(|| gap / (follower.v - leader.v))
}

/// Whether two footprints (front bumper `p`, unit heading `u`, length, width) overlap
/// (separating-axis test on the two rectangles).
fn footprints_overlap(p1: Vec2, u1: Vec2, l1: f64, p2: Vec2, u2: Vec2, l2: f64, w: f64) -> bool {
    let c1 = p1 - u1 * (l1 / 2.0);
    let c2 = p2 - u2 * (l2 / 2.0);
    let d = c2 - c1;
    if d.norm() > (l1 + l2) / 2.0 + w {
        return false;
    }
    let n1 = Vec2::new(-u1.y, u1.x);
    let n2 = Vec2::new(-u2.y, u2.x);
    let half = |axis: &Vec2, u: &Vec2, n: &Vec2, l: f64| (l / 2.0) * axis.dot(u).abs() + (w / 2.0) * axis.dot(n).abs();
    for axis in [u1, n1, u2, n2] {
        if d.dot(&axis).abs() > half(&axis, &u1, &n1, l1) + half(&axis, &u2, &n2, l2) {
            return false;
        }
    }
    true
}

impl Ssm {
    /// Safety measures for a domain whose paths merge (`merging`) or cross, with the
    /// approach speed limits of paths A and B (m/s).
    pub fn new(cfg: SsmConfig, merging: bool, limit_mps: [f64; 2], paths: [FrenetPath; 2]) -> Ssm {
        Ssm {
            cfg,
            merging,
            limit_mps,
            paths,
            step_no: 0,
            last_t: 0.0,
            veh: HashMap::new(),
            open: BTreeMap::new(),
            encounters: Vec::new(),
            delays: Vec::new(),
            collided: BTreeSet::new(),
            seen: BTreeSet::new(),
            seen_a: BTreeSet::new(),
            vehicle_s: 0.0,
        }
    }

    /// Half-length of the conflict area along a path, metres.
    fn h(&self) -> f64 {
        if self.merging {
            0.0
        } else {
            self.cfg.vehicle_width_m / 2.0
        }
    }

    /// Advances by the step at time `t` whose observations are `obs`.
    pub fn step(&mut self, t: f64, obs: &[Observation]) {
        self.step_no += 1;
        let dt = (t - self.last_t).max(0.0);
        self.last_t = t;
        let h = self.h();
        let step_no = self.step_no;
        // Vehicle states, conflict-area entry and exit.
        let mut now: Vec<&Observation> = Vec::with_capacity(obs.len());
        for o in obs {
            let v = self.veh.entry(o.id.clone()).or_insert_with(|| Veh {
                route_path: o.route_path,
                length_m: o.length_m,
                seen_step: 0,
                last_t: t,
                own: None,
                entry: None,
                exit: None,
                first: None,
                max_v: 0.0,
            });
            if v.seen_step == step_no {
                continue;
            }
            v.seen_step = step_no;
            v.last_t = t;
            now.push(o);
            self.vehicle_s += dt;
            if self.seen.insert(o.id.clone()) && o.route_path == Some(PathId::A) {
                self.seen_a.insert(o.id.clone());
            }
            let Some(p) = o.route_path else { continue };
            let Some(on) = o.on_path[p as usize] else { continue };
            let s = on.s_m;
            v.max_v = v.max_v.max(o.speed_mps);
            v.first.get_or_insert((t, s));
            if let Some((t0, s0)) = v.own {
                let cross = |edge: f64| (s0 < edge && s >= edge).then(|| t0 + (t - t0) * (edge - s0) / (s - s0));
                if v.entry.is_none() {
                    v.entry = cross(-h);
                }
                if v.exit.is_none() {
                    v.exit = cross(h + v.length_m);
                }
            }
            v.own = Some((t, s));
        }
        // Vehicles that left the zone: their time loss.
        let gone: Vec<String> = self.veh.iter().filter(|(_, v)| v.seen_step != step_no).map(|(k, _)| k.clone()).collect();
        for g in gone {
            let v = self.veh.remove(&g).unwrap();
            self.push_delay(&g, &v, true);
            for o in self.open.values_mut() {
                for k in 0..2 {
                    if o.enc.veh[k] == g && o.gone_at[k].is_none() {
                        o.gone_at[k] = Some(v.last_t);
                    }
                }
            }
        }
        let kin = |o: &Observation, p: PathId| o.on_path[p as usize].map(|on| Kin { s: on.s_m, v: o.speed_mps, l: o.length_m });
        // Collisions: footprint overlap among every observed pair.
        let w = self.cfg.vehicle_width_m;
        let heading: Vec<Vec2> = now
            .iter()
            .map(|o| {
                let p = o.route_path.filter(|p| o.on_path[*p as usize].is_some()).or_else(|| PathId::BOTH.into_iter().find(|p| o.on_path[*p as usize].is_some()));
                let deg = match p {
                    Some(p) => {
                        let fp = &self.paths[p as usize];
                        fp.heading_deg_at(o.on_path[p as usize].unwrap().s_m + fp.origin_m)
                    }
                    None => o.heading_deg,
                };
                crate::math::dir_deg(deg)
            })
            .collect();
        let mut hits: Vec<(usize, usize)> = Vec::new();
        for i in 0..now.len() {
            for j in i + 1..now.len() {
                let (a, b) = (now[i], now[j]);
                if footprints_overlap(a.pos, heading[i], a.length_m, b.pos, heading[j], b.length_m, w) {
                    hits.push((i, j));
                }
            }
        }
        // Conflict pairs: path-A route x path-B route, both on their own path.
        let own = |o: &Observation| o.route_path.and_then(|p| kin(o, p));
        let a_side: Vec<&Observation> = now.iter().copied().filter(|o| o.route_path == Some(PathId::A) && own(o).is_some()).collect();
        let b_side: Vec<&Observation> = now.iter().copied().filter(|o| o.route_path == Some(PathId::B) && own(o).is_some()).collect();
        for a in &a_side {
            for b in &b_side {
                let (ka, kb) = (own(a).unwrap(), own(b).unwrap());
                let k = key(&a.id, &b.id);
                let exited = |id: &str| self.veh.get(id).is_some_and(|v| v.exit.is_some());
                if !self.open.contains_key(&k) && (exited(&a.id) || exited(&b.id)) {
                    continue;
                }
                let ttc = if self.merging { ttc_merging(ka, kb) } else { ttc_crossing(ka, kb, h) };
                let o = self.open.entry(k).or_insert_with(|| Open { enc: new_encounter(EncounterKind::Conflict, [&a.id, &b.id], [a.route_path, b.route_path], t), gone_at: [None, None] });
                update(&mut o.enc, t, ttc);
            }
        }
        // Following pairs on each path's lanes.
        for p in PathId::BOTH {
            let mut on: Vec<(&Observation, Kin)> = now.iter().filter_map(|o| kin(o, p).map(|k| (*o, k))).collect();
            on.sort_by(|x, y| y.1.s.total_cmp(&x.1.s).then(x.0.id.cmp(&y.0.id)));
            for w2 in on.windows(2) {
                let ((lo, lk), (fo, fk)) = (w2[0], w2[1]);
                let conflict_pair = matches!((lo.route_path, fo.route_path), (Some(x), Some(y)) if x != y);
                if conflict_pair {
                    continue;
                }
                let ttc = ttc_following(lk, fk);
                let k = key(&lo.id, &fo.id);
                if !self.open.contains_key(&k) && !ttc.is_some_and(|x| x < self.cfg.ttc_log_s) {
                    continue;
                }
                let o = self.open.entry(k).or_insert_with(|| Open { enc: new_encounter(EncounterKind::Following, [&lo.id, &fo.id], [lo.route_path, fo.route_path], t), gone_at: [None, None] });
                if o.enc.kind == EncounterKind::Following {
                    update(&mut o.enc, t, ttc);
                }
            }
        }
        for (i, j) in hits {
            let (a, b) = (now[i], now[j]);
            self.collided.insert(a.id.clone());
            self.collided.insert(b.id.clone());
            let k = key(&a.id, &b.id);
            let kind = match (a.route_path, b.route_path) {
                (Some(x), Some(y)) if x != y => EncounterKind::Conflict,
                _ => EncounterKind::Following,
            };
            let (first, second) = match (kind, a.route_path) {
                (EncounterKind::Conflict, Some(PathId::B)) => (b, a),
                _ => (a, b),
            };
            let o = self.open.entry(k).or_insert_with(|| Open { enc: new_encounter(kind, [&first.id, &second.id], [first.route_path, second.route_path], t), gone_at: [None, None] });
            o.enc.collision = true;
            update(&mut o.enc, t, Some(0.0));
        }
        // Copy conflict-area times into open conflict encounters; close finished ones.
        let mut close: Vec<(String, String)> = Vec::new();
        for (k, o) in self.open.iter_mut() {
            for i in 0..2 {
                if let Some(v) = self.veh.get(&o.enc.veh[i]) {
                    o.enc.entry_s[i] = o.enc.entry_s[i].or(v.entry);
                    o.enc.exit_s[i] = o.enc.exit_s[i].or(v.exit);
                }
            }
            let done = match o.enc.kind {
                EncounterKind::Following => o.gone_at.iter().any(Option::is_some),
                EncounterKind::Conflict => {
                    let both_in = o.enc.entry_s.iter().all(Option::is_some);
                    let late = o.gone_at.iter().flatten().any(|g| t - g > self.cfg.pet_horizon_s);
                    o.gone_at.iter().all(Option::is_some) || late || (both_in && o.enc.exit_s.iter().all(Option::is_some))
                }
            };
            if done {
                close.push(k.clone());
            }
        }
        for k in close {
            let o = self.open.remove(&k).unwrap();
            self.finish_encounter(o.enc);
        }
    }

    fn push_delay(&mut self, id: &str, v: &Veh, finished: bool) {
        let (Some(p), Some((t0, s0)), Some((t1, s1))) = (v.route_path, v.first, v.own) else { return };
        if t1 <= t0 {
            return;
        }
        let free = (FREE_SPEED_FLOOR * self.limit_mps[p as usize]).max(v.max_v).max(0.1);
        let distance_m = (s1 - s0).max(0.0);
        self.delays.push(VehicleDelay { id: id.to_string(), route_path: p, first_s: t0, last_s: t1, distance_m, free_speed_mps: free, time_loss_s: ((t1 - t0) - distance_m / free).max(0.0), finished });
    }

    fn finish_encounter(&mut self, mut e: Encounter) {
        if e.kind == EncounterKind::Conflict {
            if let [Some(ea), Some(eb)] = e.entry_s {
                let (first, second) = if ea <= eb { (0, 1) } else { (1, 0) };
                if let Some(x) = e.exit_s[first] {
                    e.pet_s = Some((e.entry_s[second].unwrap() - x).max(0.0));
                } else {
                    e.pet_s = Some(0.0);
                }
            }
        }
        let keep = e.collision || e.min_ttc_s.is_some_and(|x| x < self.cfg.ttc_log_s) || e.pet_s.is_some_and(|x| x < self.cfg.pet_log_s);
        if keep {
            self.encounters.push(e);
        }
    }

    /// Ends the run: closes every open encounter and records the time loss of the
    /// vehicles still in the zone (unfinished trips).
    pub fn finish(&mut self) {
        let open = std::mem::take(&mut self.open);
        for (_, o) in open {
            self.finish_encounter(o.enc);
        }
        let mut left: Vec<(String, Veh)> = self.veh.drain().collect();
        left.sort_by(|a, b| a.0.cmp(&b.0));
        for (id, v) in left {
            self.push_delay(&id, &v, false);
        }
        self.encounters.sort_by(|a, b| a.begin_s.total_cmp(&b.begin_s).then_with(|| a.veh.cmp(&b.veh)));
    }

    /// Distinct vehicles whose footprints overlapped another's.
    pub fn collided(&self) -> &BTreeSet<String> {
        &self.collided
    }

    /// Every vehicle observed so far.
    pub fn seen(&self) -> &BTreeSet<String> {
        &self.seen
    }

    /// The run's summary (call after [`Ssm::finish`]).
    pub fn summary(&self) -> SsmSummary {
        let involves_a = |e: &Encounter| e.route_path.contains(&Some(PathId::A));
        let with_a: Vec<&Encounter> = self.encounters.iter().filter(|e| involves_a(e)).collect();
        let ttc: Vec<f64> = with_a.iter().filter_map(|e| e.min_ttc_s).collect();
        let pet: Vec<f64> = self.encounters.iter().filter(|e| e.kind == EncounterKind::Conflict).filter_map(|e| e.pet_s).collect();
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let loss_a: Vec<f64> = self.delays.iter().filter(|d| d.route_path == PathId::A).map(|d| d.time_loss_s).collect();
        let loss: Vec<f64> = self.delays.iter().map(|d| d.time_loss_s).collect();
        let min = |v: &[f64]| v.iter().copied().reduce(f64::min);
        SsmSummary {
            vehicles: self.seen.len(),
            path_a_vehicles: self.seen_a.len(),
            vehicle_hours: self.vehicle_s / 3600.0,
            collision_vehicles: self.collided.len(),
            encounters: with_a.len(),
            ttc_below_1_5_s: ttc.iter().filter(|&&x| x < 1.5).count(),
            min_ttc_s: min(&ttc),
            pet_below_1_s: pet.iter().filter(|&&x| x < 1.0).count(),
            min_pet_s: min(&pet),
            mean_time_loss_a_s: mean(&loss_a),
            mean_time_loss_all_s: mean(&loss),
            unfinished_vehicles: self.delays.iter().filter(|d| !d.finished).count(),
        }
    }
}

fn new_encounter(kind: EncounterKind, veh: [&String; 2], route_path: [Option<PathId>; 2], t: f64) -> Encounter {
    Encounter {
        kind,
        veh: [veh[0].clone(), veh[1].clone()],
        route_path,
        begin_s: t,
        end_s: t,
        min_ttc_s: None,
        min_ttc_time_s: None,
        entry_s: [None, None],
        exit_s: [None, None],
        pet_s: None,
        collision: false,
    }
}

fn update(e: &mut Encounter, t: f64, ttc: Option<f64>) {
    e.end_s = t;
    if let Some(x) = ttc {
        if e.min_ttc_s.is_none_or(|m| x < m) {
            e.min_ttc_s = Some(x);
            e.min_ttc_time_s = Some(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::OnPath;

    fn kin(s: f64, v: f64) -> Kin {
        Kin { s, v, l: 5.0 }
    }

    #[test]
    fn crossing_ttc_is_the_second_entry_while_the_first_is_inside() {
        // A 10 m before the area's near edge (h = 0.9) at 10 m/s, B 14 m before at 10 m/s:
        // A occupies [1.0, 1.68] s, B [1.4, 2.08] s -> both inside from 1.4 s.
        let t = ttc_crossing(kin(-10.9, 10.0), kin(-14.9, 10.0), 0.9).unwrap();
        assert!((t - 1.4).abs() < 1e-9, "{t}");
        // B 20 m behind: A has left (1.68 s) before B enters (2.0 s): no collision course.
        assert_eq!(ttc_crossing(kin(-10.9, 10.0), kin(-20.9, 10.0), 0.9), None);
        // A stopped before the area: never enters.
        assert_eq!(ttc_crossing(kin(-5.0, 0.0), kin(-20.0, 10.0), 0.9), None);
        // Both inside: 0.
        assert_eq!(ttc_crossing(kin(1.0, 3.0), kin(0.0, 3.0), 0.9), Some(0.0));
    }

    #[test]
    fn merging_ttc_covers_the_merge_point_and_the_shared_lane() {
        // B already 2 m past the merge point at 2 m/s (rear at -3), A 10 m before at 10 m/s:
        // A's front reaches 0 at 1 s, when B's rear is at -1: collision at 1 s.
        let t = ttc_merging(kin(-10.0, 10.0), kin(2.0, 2.0)).unwrap();
        assert!((t - 1.0).abs() < 1e-9, "{t}");
        // B 20 m past at 5 m/s (rear at 15), A 10 m before at 10 m/s: catches up on the
        // shared lane when 10 t - 10 = 15 + 5 t -> t = 5.
        let t = ttc_merging(kin(-10.0, 10.0), kin(20.0, 5.0)).unwrap();
        assert!((t - 5.0).abs() < 1e-9, "{t}");
        // B faster ahead: none.
        assert_eq!(ttc_merging(kin(-10.0, 10.0), kin(20.0, 12.0)), None);
    }

    #[test]
    fn following_ttc_is_gap_over_closing_speed() {
        assert_eq!(ttc_following(kin(20.0, 5.0), kin(5.0, 10.0)), Some(2.0));
        assert_eq!(ttc_following(kin(20.0, 10.0), kin(5.0, 5.0)), None);
    }

    #[test]
    fn footprints_overlap_when_rectangles_do() {
        let e = Vec2::new(1.0, 0.0);
        let n = Vec2::new(0.0, 1.0);
        // Nose to tail with 0.5 m gap: no; with 0.5 m overlap: yes.
        assert!(!footprints_overlap(Vec2::new(10.0, 0.0), e, 5.0, Vec2::new(4.5, 0.0), e, 5.0, 1.8));
        assert!(footprints_overlap(Vec2::new(10.0, 0.0), e, 5.0, Vec2::new(5.5, 0.0), e, 5.0, 1.8));
        // Side by side 2 m apart: no; crossing a T: yes.
        assert!(!footprints_overlap(Vec2::new(0.0, 0.0), e, 5.0, Vec2::new(0.0, 2.0), e, 5.0, 1.8));
        assert!(footprints_overlap(Vec2::new(0.0, 0.0), e, 5.0, Vec2::new(-2.5, 2.0), n, 5.0, 1.8));
    }

    /// Path A along +x, path B along +y, conflict point at the origin.
    fn cross_paths() -> [FrenetPath; 2] {
        [FrenetPath::new(vec![Vec2::new(-100.0, 0.0), Vec2::new(100.0, 0.0)], 100.0), FrenetPath::new(vec![Vec2::new(0.0, -100.0), Vec2::new(0.0, 100.0)], 100.0)]
    }

    fn ob(id: &str, p: PathId, s: f64, v: f64) -> Observation {
        // Path A runs along +x, path B along +y, both through the origin.
        let (pos, heading_deg) = match p {
            PathId::A => (Vec2::new(s, 0.0), 0.0),
            PathId::B => (Vec2::new(0.0, s), 90.0),
        };
        let mut on_path = [None, None];
        on_path[p as usize] = Some(OnPath { s_m: s, d_m: 0.0 });
        Observation { id: id.into(), route_path: Some(p), pos, speed_mps: v, heading_deg, length_m: 5.0, on_path, foe: None }
    }

    #[test]
    fn a_scripted_crossing_gives_the_hand_computed_pet_and_time_loss() {
        // A at 10 m/s from s = -30; B at 10 m/s from s = -45, on crossing paths.
        // A exits (front at 0.9 + 5) at t = 3.59 s; B enters (front at -0.9) at t = 4.41 s.
        let mut ssm = Ssm::new(SsmConfig::default(), false, [10.0, 10.0], cross_paths());
        for k in 1..=80 {
            let t = k as f64 * 0.1;
            let obs = vec![ob("a", PathId::A, -30.0 + 10.0 * t, 10.0), ob("b", PathId::B, -45.0 + 10.0 * t, 10.0)];
            ssm.step(t, &obs);
        }
        ssm.finish();
        assert_eq!(ssm.encounters.len(), 1, "{:?}", ssm.encounters);
        let e = &ssm.encounters[0];
        assert_eq!(e.kind, EncounterKind::Conflict);
        assert!((e.exit_s[0].unwrap() - 3.59).abs() < 1e-9 && (e.entry_s[1].unwrap() - 4.41).abs() < 1e-9, "{e:?}");
        assert!((e.pet_s.unwrap() - 0.82).abs() < 1e-9, "{e:?}");
        assert_eq!(e.min_ttc_s, None, "never on a collision course");
        assert!(!e.collision && ssm.collided().is_empty());
        // Both drove at their free speed: no time loss, trips unfinished at the end.
        let s = ssm.summary();
        assert_eq!((s.vehicles, s.path_a_vehicles, s.unfinished_vehicles), (2, 1, 2));
        assert!(s.mean_time_loss_all_s.unwrap().abs() < 1e-9);
        assert_eq!((s.pet_below_1_s, s.min_pet_s), (1, e.pet_s));
    }

    #[test]
    fn a_scripted_collision_is_found_and_a_stop_costs_its_time() {
        // A and B both reach the crossing at t = 3 s: they collide there. Then A stops
        // for 2 s (time loss 2 s).
        let mut ssm = Ssm::new(SsmConfig::default(), false, [10.0, 10.0], cross_paths());
        for k in 1..=60 {
            let t = k as f64 * 0.1;
            let sa = if t < 4.0 { -30.0 + 10.0 * t } else { 10.0 };
            let va = if t < 4.0 { 10.0 } else { 0.0 };
            ssm.step(t, &[ob("a", PathId::A, sa, va), ob("b", PathId::B, -30.0 + 10.0 * t, 10.0)]);
        }
        ssm.finish();
        let e = ssm.encounters.iter().find(|e| e.kind == EncounterKind::Conflict).unwrap();
        assert!(e.collision && e.min_ttc_s == Some(0.0), "{e:?}");
        assert_eq!(ssm.collided().len(), 2);
        let a = ssm.delays.iter().find(|d| d.id == "a").unwrap();
        assert!((a.time_loss_s - 2.0).abs() < 1e-9, "{a:?}");
    }
}
