//! Streaming extraction of labelled two-vehicle interactions at a domain's conflict
//! point, as the simulation runs, in memory that does not grow with simulated time.
//!
//! Each step, [`Extractor::step`] takes the backend's observations of the vehicles on
//! the reference paths' lanes (the simulator seam, [`crate::sim`]: each vehicle in the
//! Frenét frame of the paths it is on, [`crate::math::frenet`]), and:
//! - **candidate pair**: the front vehicle of path A and the front vehicle of path B,
//!   both approaching (s < 0). "Front" means no other vehicle, of any route, is between
//!   it and the conflict point on its path's lanes; a pair whose front is a vehicle that
//!   does not follow the path is no candidate. Vehicles are followed on every lane of
//!   a path (across lane changes), but only those within the conflict area's lateral
//!   band (|d| <= [`CONFLICT_RADIUS_M`]) can be the front vehicle or cross the point;
//! - **window**: the last [`WINDOW_STEPS`] steps ending at the first step at which the
//!   earlier vehicle's time-to-arrival (TTA = -s / max(v, `tta_speed_floor_mps`)) is at
//!   most `trigger_tta_s` (a pair that only becomes a candidate later than
//!   `trigger_tolerance_s` after that is dropped); the TTA at that moment is recorded
//!   per sample;
//! - **filters** ([`ExtractConfig`]): interactive (the two reach the conflict point
//!   at most `max_arrival_gap_s` apart), both observed on their path over the whole
//!   window, no third vehicle crossing the conflict point between the two (a vehicle
//!   of either path, or a foe: a vehicle whose route crosses the conflict area on
//!   neither path, such as turning traffic or another approach of a crossing),
//!   resolved within `max_resolve_s`. Each rejected candidate is counted by its
//!   [`Filter`] and, when asked ([`Extractor::with_rejections`]), reported as a
//!   [`Rejection`] (the pair, the filter, the value that failed it, the threshold);
//! - **label**: `pass` if A crosses the conflict point (s reaches 0, interpolated
//!   between steps) before B, else `yield`. A is always the vehicle on path A, the
//!   lower-priority approach (minor road, roundabout entry, merging ramp); for rules
//!   with equal priority (all-way stop, zipper, priority to the right) A keeps the same
//!   geometric role. Crossing times use `s` only (the projection onto the vehicle's
//!   path), so they hold for vehicles off the centre line (sublane model: `d` != 0);
//!   `tests/integration/extract_replay.rs` checks them against raw FCD positions;
//! - **balance**: at most `samples_per_class` samples of each class are kept, each
//!   class by reservoir sampling (Algorithm R, seeded) over every accepted pair of the
//!   run, so a kept sample's simulated time does not depend on its class. A run stops
//!   once the rarer class has its quota; the commoner class is then a uniform sample of
//!   the same simulated time. Kept samples are ordered by window end time and numbered.
//! - **interactivity measurement** ([`GapBin`]): for every accepted pair, by 1 s bins
//!   of the arrival gap, whether the second vehicle to cross (the one that gave way)
//!   slowed down: its lowest speed from the window's first step until it reached the
//!   conflict point is at most [`SLOWED_FRACTION`] of its speed at the window's first
//!   step; the same for the first vehicle, as the baseline of slowing without a foe.
use crate::sample::{Label, Sample, WindowStep, WINDOW_STEPS};
use crate::math::Vec2;
use crate::sim::{Observation, PathId, CONFLICT_RADIUS_M};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet, VecDeque};

pub mod settings;

/// A vehicle "slowed down" for a pair if its lowest speed before it reached the
/// conflict point is at most this fraction of its speed at the window's first step.
pub const SLOWED_FRACTION: f64 = 0.7;

/// Accepted pairs with an arrival gap in `[gap_from_s, gap_to_s)`, and how many of
/// them had their second (first) vehicle slow down (see [`SLOWED_FRACTION`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GapBin {
    pub gap_from_s: f64,
    pub gap_to_s: f64,
    pub pairs: u64,
    pub second_slowed: u64,
    pub first_slowed: u64,
}

/// How far upstream of the conflict point extraction must see, metres: a window ends
/// at most `trigger_tta_s` before arrival and spans 1 s, so a vehicle at twice the
/// speed limit covers `(trigger_tta_s + 1 s + 1 s margin) x 2 v_max`, plus 20 m.
pub fn observe_distance_m(cfg: &ExtractConfig, speed_limit_mps: f64) -> f64 {
    (cfg.trigger_tta_s + 2.0) * 2.0 * speed_limit_mps + 20.0
}

/// Extraction settings (documented defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExtractConfig {
    /// The window ends when the earlier vehicle's TTA falls to this, seconds (default 2.0).
    pub trigger_tta_s: f64,
    /// A pair that becomes a candidate only when its TTA is already below
    /// `trigger_tta_s - trigger_tolerance_s` is dropped, so every window is cut at about
    /// the same moment, seconds (default 0.5).
    pub trigger_tolerance_s: f64,
    /// Speed floor in the TTA, m/s, so that a stopped vehicle has a finite TTA (default 1.0).
    pub tta_speed_floor_mps: f64,
    /// Interactivity: largest gap between the two crossing times, seconds (default 5.0).
    pub max_arrival_gap_s: f64,
    /// A pair whose second vehicle has not crossed this long after the window's end is
    /// dropped, seconds (default 60).
    pub max_resolve_s: f64,
}

impl Default for ExtractConfig {
    fn default() -> Self {
        ExtractConfig { trigger_tta_s: 2.0, trigger_tolerance_s: 0.5, tta_speed_floor_mps: 1.0, max_arrival_gap_s: 5.0, max_resolve_s: 60.0 }
    }
}

/// Checks a prediction horizon (`extraction.trigger_tta_s`, seconds): the one place its
/// range is stated, for presets and for a domain's own override.
pub fn check_trigger_tta_s(t: f64) -> Result<(), crate::validate::FieldError> {
    crate::validate::check_range("extraction.trigger_tta_s", t, 0.1, 30.0)
}

impl ExtractConfig {
    /// The settings' keys as a suite's `[extraction.NAME]` table and an `--extraction`
    /// file write them (the field names: one definition).
    pub fn keys() -> Vec<String> {
        match serde_json::to_value(ExtractConfig::default()) {
            Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
            _ => unreachable!("ExtractConfig serialises to an object"),
        }
    }

    pub fn validate(&self) -> Result<(), crate::validate::FieldError> {
        use crate::validate::check_range;
        check_trigger_tta_s(self.trigger_tta_s)?;
        check_range("extraction.trigger_tolerance_s", self.trigger_tolerance_s, 0.0, self.trigger_tta_s)?;
        check_range("extraction.tta_speed_floor_mps", self.tta_speed_floor_mps, 0.1, 10.0)?;
        check_range("extraction.max_arrival_gap_s", self.max_arrival_gap_s, 0.0, 60.0)?;
        check_range("extraction.max_resolve_s", self.max_resolve_s, 1.0, 600.0)?;
        Ok(())
    }
}

/// Counts of what extraction saw, by outcome.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Counts {
    /// Pairs whose window was cut (candidates at their trigger moment).
    pub candidates: u64,
    pub rejected_not_interactive: u64,
    pub rejected_not_observed: u64,
    /// Pairs that became candidates too late (TTA already below the tolerance band).
    pub rejected_late: u64,
    pub rejected_crossed_between: u64,
    pub rejected_unresolved: u64,
    /// Accepted samples per class found (kept or not): [yield, pass].
    pub found: [u64; 2],
    /// Samples kept per class after balancing: [yield, pass].
    pub kept: [u64; 2],
    /// Vehicles seen on the zone's lanes over the run.
    pub vehicles_seen: u64,
    /// Largest number of live items (tracks, pending pairs, decided pairs, recent
    /// crossings) held at once: bounded by traffic density, not by simulated time.
    pub peak_live: u64,
    /// Accepted pairs (kept or not) by 1 s bins of their arrival gap, up to
    /// `max_arrival_gap_s`: who slowed down.
    #[serde(default)]
    pub by_arrival_gap: Vec<GapBin>,
}

impl Counts {
    /// Candidates rejected by `f`.
    pub fn rejected(&self, f: Filter) -> u64 {
        match f {
            Filter::NotInteractive => self.rejected_not_interactive,
            Filter::NotObserved => self.rejected_not_observed,
            Filter::Late => self.rejected_late,
            Filter::CrossedBetween => self.rejected_crossed_between,
            Filter::Unresolved => self.rejected_unresolved,
        }
    }

    fn rejected_mut(&mut self, f: Filter) -> &mut u64 {
        match f {
            Filter::NotInteractive => &mut self.rejected_not_interactive,
            Filter::NotObserved => &mut self.rejected_not_observed,
            Filter::Late => &mut self.rejected_late,
            Filter::CrossedBetween => &mut self.rejected_crossed_between,
            Filter::Unresolved => &mut self.rejected_unresolved,
        }
    }
}

/// The filter that rejected a candidate pair; its name is the `rejected_<name>` count
/// of [`Counts`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Filter {
    /// The two reached the conflict point more than `max_arrival_gap_s` apart (value:
    /// the gap, or, while the second has not crossed yet, the time since the first did).
    NotInteractive,
    /// Not both observed on their paths over the whole window (value: the steps both
    /// were, of [`WINDOW_STEPS`]).
    NotObserved,
    /// A candidate only when its TTA was already below `trigger_tta_s -
    /// trigger_tolerance_s` (value: that TTA).
    Late,
    /// Other vehicles crossed the conflict point between the two (value: how many;
    /// threshold 0).
    CrossedBetween,
    /// Not both crossed: one left the zone without crossing, or `max_resolve_s` passed
    /// (value: the time since the window's end).
    Unresolved,
}

impl Filter {
    pub const ALL: [Filter; 5] = [Filter::NotInteractive, Filter::NotObserved, Filter::Late, Filter::CrossedBetween, Filter::Unresolved];

    pub fn name(self) -> &'static str {
        match self {
            Filter::NotInteractive => "not_interactive",
            Filter::NotObserved => "not_observed",
            Filter::Late => "late",
            Filter::CrossedBetween => "crossed_between",
            Filter::Unresolved => "unresolved",
        }
    }

    /// The unit of its value and threshold.
    pub fn unit(self) -> &'static str {
        match self {
            Filter::NotInteractive | Filter::Late | Filter::Unresolved => "s",
            Filter::NotObserved => "steps",
            Filter::CrossedBetween => "vehicles",
        }
    }
}

/// One rejected candidate pair: A and B, the moment it became a candidate (its window's
/// end, simulation time), the filter, the value that failed it and the threshold
/// ([`Filter`] says what each means), and a short detail (which vehicle, the third
/// vehicles' ids).
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    pub a: String,
    pub b: String,
    pub t_s: f64,
    pub filter: Filter,
    pub value: f64,
    pub threshold: f64,
    pub detail: String,
    /// Other vehicles involved (the third vehicles of [`Filter::CrossedBetween`]).
    pub others: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Obs {
    t: f64,
    s: f64,
    d: f64,
    v: f64,
}

struct Track {
    path: Option<PathId>,
    hist: VecDeque<Obs>,
    /// A foe's last observation on its own route (see [`Observation::foe`]).
    foe_last: Option<Obs>,
    crossed_at: Option<f64>,
    seen_step: u64,
    /// Time and `s` of its first observation on its route's path in the current
    /// unbroken run of observations (what a late rejection reports, [`Extractor::late_cause`]).
    on_since: Option<(f64, f64)>,
}

/// The latest change of a path's front vehicle: when, and the front before it (its id,
/// whether its route follows the path, whether it had crossed the conflict point).
#[derive(Clone, Debug, Default)]
struct FrontChange {
    t: f64,
    before: Option<(String, bool, bool)>,
}

struct Pending {
    a: String,
    b: String,
    window_a: Vec<Obs>,
    window_b: Vec<Obs>,
    tta: f64,
    t_end: f64,
    cross_a: Option<f64>,
    cross_b: Option<f64>,
    /// Lowest speed of A (B) from the window's first step until it crossed, m/s.
    min_v_a: f64,
    min_v_b: f64,
}

/// The streaming extractor of one domain.
pub struct Extractor {
    /// The conflict point, recorded in every sample.
    conflict: Vec2,
    cfg: ExtractConfig,
    domain: String,
    wanted_per_class: usize,
    step_no: u64,
    tracks: HashMap<String, Track>,
    /// Pairs already decided at their trigger moment (pruned as vehicles leave).
    decided: HashSet<(String, String)>,
    pending: Vec<Pending>,
    /// Recent conflict-point crossings by path vehicles: (time, vehicle).
    crossings: VecDeque<(f64, String)>,
    pub counts: Counts,
    /// Kept samples per class (reservoirs of at most `wanted_per_class`): [yield, pass].
    kept: [Vec<Sample>; 2],
    rng: rand::rngs::StdRng,
    /// Rejections not yet taken ([`Extractor::drain_rejections`]); `None` unless asked for.
    rejections: Option<Vec<Rejection>>,
    /// Each path's front vehicle at the last step, and when it last changed.
    front_prev: [Option<String>; 2],
    front_change: [FrontChange; 2],
}

impl Extractor {
    /// An extractor keeping `wanted_per_class` samples per class; the reservoirs' seed is
    /// derived from the domain's name (set it with [`Extractor::with_seed`]).
    pub fn new(conflict: Vec2, cfg: ExtractConfig, domain: &str, wanted_per_class: usize) -> Extractor {
        let n_bins = cfg.max_arrival_gap_s.ceil().max(1.0) as usize;
        let by_arrival_gap = (0..n_bins).map(|i| GapBin { gap_from_s: i as f64, gap_to_s: ((i + 1) as f64).min(cfg.max_arrival_gap_s.max(1.0)), ..Default::default() }).collect();
        Extractor {
            conflict,
            cfg,
            domain: domain.to_string(),
            wanted_per_class,
            step_no: 0,
            tracks: HashMap::new(),
            decided: HashSet::new(),
            pending: Vec::new(),
            crossings: VecDeque::new(),
            counts: Counts { by_arrival_gap, ..Default::default() },
            kept: [Vec::new(), Vec::new()],
            rng: rand::rngs::StdRng::seed_from_u64(crate::util::derive_seed(0, domain)),
            rejections: None,
            front_prev: [None, None],
            front_change: [FrontChange::default(), FrontChange::default()],
        }
    }

    /// Reports every rejected candidate as a [`Rejection`]; the caller takes them with
    /// [`Extractor::drain_rejections`] (after each step, so that memory stays bounded).
    pub fn with_rejections(mut self) -> Extractor {
        self.rejections = Some(Vec::new());
        self
    }

    /// The rejections since the last call (none unless [`Extractor::with_rejections`]).
    pub fn drain_rejections(&mut self) -> std::vec::Drain<'_, Rejection> {
        self.rejections.get_or_insert_with(Vec::new).drain(..)
    }

    /// Counts a rejected candidate (and reports it when asked to).
    #[allow(clippy::too_many_arguments)]
    fn reject(&mut self, a: &str, b: &str, t_s: f64, filter: Filter, value: f64, threshold: f64, detail: String, others: Vec<String>) {
        *self.counts.rejected_mut(filter) += 1;
        if let Some(v) = &mut self.rejections {
            v.push(Rejection { a: a.to_string(), b: b.to_string(), t_s, filter, value, threshold, detail, others });
        }
    }

    /// Balancing after the run: each class's kept samples cut to at most `k`, a uniform
    /// subset drawn with the reservoirs' generator (same seed, same subset), so that a
    /// class keeps what reservoir sampling with `k` would have kept in distribution.
    pub fn cap_per_class(&mut self, k: usize) {
        for c in 0..2 {
            let v = &mut self.kept[c];
            if v.len() > k {
                for i in 0..k {
                    let j = self.rng.random_range(i..v.len());
                    v.swap(i, j);
                }
                v.truncate(k);
            }
            self.counts.kept[c] = v.len() as u64;
        }
    }

    /// Seeds the per-class reservoirs (same seed, same kept samples).
    pub fn with_seed(mut self, seed: u64) -> Extractor {
        self.rng = rand::rngs::StdRng::seed_from_u64(seed);
        self
    }

    /// Whether both classes have their wanted number of samples.
    pub fn done(&self) -> bool {
        self.counts.kept.iter().all(|&k| k as usize >= self.wanted_per_class)
    }

    /// The kept samples of both classes, in order of window end time (then vehicle
    /// ids), numbered `<domain>-00000`, ...; and the counts.
    pub fn into_samples(self) -> (Vec<Sample>, Counts) {
        let [y, p] = self.kept;
        let mut samples: Vec<Sample> = y.into_iter().chain(p).collect();
        samples.sort_by(|a, b| a.window_end_s.total_cmp(&b.window_end_s).then_with(|| a.veh_a.cmp(&b.veh_a)).then_with(|| a.veh_b.cmp(&b.veh_b)));
        for (i, s) in samples.iter_mut().enumerate() {
            s.sample_id = format!("{}-{:05}", self.domain, i);
        }
        (samples, self.counts)
    }

    /// Every live candidate pair at step time `t` (all approaching A vehicles x all
    /// approaching B vehicles with a full window), sorted by vehicle ids.
    pub fn live_pairs(&self, t: f64) -> Vec<LivePair> {
        let ready = |p: PathId| {
            let mut v: Vec<(&String, &Track)> = self
                .tracks
                .iter()
                .filter(|(_, tr)| tr.path == Some(p) && tr.crossed_at.is_none() && tr.hist.len() == WINDOW_STEPS)
                .filter(|(_, tr)| tr.hist.back().is_some_and(|o| o.t == t && o.s < 0.0))
                .collect();
            v.sort_by(|x, y| x.0.cmp(y.0));
            v
        };
        let (va, vb) = (ready(PathId::A), ready(PathId::B));
        let mut out = Vec::with_capacity(va.len() * vb.len());
        for (a, ta) in &va {
            for (b, tb) in &vb {
                out.push(LivePair { a: (*a).clone(), b: (*b).clone(), window: make_window(&ta.hist, &tb.hist) });
            }
        }
        out
    }

    /// When a vehicle reached the conflict point (while it is still tracked).
    pub fn crossed_at(&self, veh: &str) -> Option<f64> {
        self.tracks.get(veh).and_then(|t| t.crossed_at)
    }

    /// Whether a vehicle is still on the zone's lanes.
    pub fn is_tracked(&self, veh: &str) -> bool {
        self.tracks.contains_key(veh)
    }

    /// Vehicles of path A (the lower-priority approach) now on the zone's lanes, with
    /// their latest (s, speed), nearest to the conflict point first.
    pub fn path_a_vehicles(&self) -> Vec<(String, f64, f64)> {
        let mut v: Vec<(String, f64, f64)> = self
            .tracks
            .iter()
            .filter(|(_, tr)| tr.path == Some(PathId::A))
            .filter_map(|(id, tr)| tr.hist.back().map(|o| (id.clone(), o.s, o.v)))
            .collect();
        v.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
        v
    }

    /// Live vehicles tracked (memory check).
    pub fn tracked(&self) -> usize {
        self.tracks.len() + self.pending.len() + self.decided.len() + self.crossings.len()
    }

    /// Advances extraction by the step at time `t`, whose observations are `obs` (one
    /// per vehicle near the conflict zone, see [`crate::sim::Backend::observe`]).
    pub fn step(&mut self, t: f64, obs: &[Observation]) {
        self.step_no += 1;
        // Closest vehicle to the conflict point (s < 0) on each path's lanes, of any route.
        let mut front: [Option<(f64, String)>; 2] = [None, None];
        for st in obs {
            if !self.tracks.contains_key(&st.id) {
                self.counts.vehicles_seen += 1;
                self.tracks.insert(st.id.clone(), Track { path: st.route_path, hist: VecDeque::with_capacity(WINDOW_STEPS + 1), foe_last: None, crossed_at: None, seen_step: 0, on_since: None });
            }
            let tr = self.tracks.get_mut(&st.id).unwrap();
            let continuous = tr.seen_step + 1 == self.step_no;
            if tr.seen_step == self.step_no {
                continue; // a backend reported the vehicle twice: keep the first
            }
            tr.seen_step = self.step_no;
            // A foe (a route crossing the conflict area on neither path) crossing the
            // point is a third vehicle for every pending pair.
            if let Some(f) = st.foe {
                let now = Obs { t, s: f.s_m, d: f.d_m, v: st.speed_mps };
                if let Some(prev) = tr.foe_last.filter(|_| continuous) {
                    if prev.s < 0.0 && now.s >= 0.0 && tr.crossed_at.is_none() {
                        let tc = prev.t + (t - prev.t) * (-prev.s) / (now.s - prev.s);
                        tr.crossed_at = Some(tc);
                        self.crossings.push_back((tc, st.id.clone()));
                    }
                }
                tr.foe_last = Some(now);
            }
            for p in PathId::BOTH {
                let Some(on) = st.on_path[p as usize] else { continue };
                let (s, d) = (on.s_m, on.d_m);
                // Only a vehicle in the conflict area's lateral band can be the front
                // vehicle or cross the point (not one on another lane of the path).
                let in_band = d.abs() <= CONFLICT_RADIUS_M;
                if in_band && s < 0.0 && front[p as usize].as_ref().is_none_or(|(fs, _)| s > *fs) {
                    front[p as usize] = Some((s, st.id.clone()));
                }
                if tr.path != Some(p) {
                    continue;
                }
                if !continuous {
                    tr.hist.clear();
                }
                if tr.hist.is_empty() {
                    tr.on_since = Some((t, s));
                }
                if let Some(prev) = tr.hist.back().copied() {
                    if in_band && prev.s < 0.0 && s >= 0.0 && tr.crossed_at.is_none() {
                        let tc = prev.t + (t - prev.t) * (-prev.s) / (s - prev.s);
                        tr.crossed_at = Some(tc);
                        self.crossings.push_back((tc, st.id.clone()));
                        for pd in self.pending.iter_mut() {
                            if pd.a == st.id {
                                pd.cross_a = Some(tc);
                            } else if pd.b == st.id {
                                pd.cross_b = Some(tc);
                            }
                        }
                    }
                }
                tr.hist.push_back(Obs { t, s, d, v: st.speed_mps });
                if tr.hist.len() > WINDOW_STEPS {
                    tr.hist.pop_front();
                }
            }
        }
        // Lowest speeds of pending pairs' vehicles until they cross.
        for pd in self.pending.iter_mut() {
            for (id, crossed, min_v) in [(&pd.a, pd.cross_a, &mut pd.min_v_a), (&pd.b, pd.cross_b, &mut pd.min_v_b)] {
                if crossed.is_none() {
                    if let Some(o) = self.tracks.get(id).and_then(|tr| tr.hist.back()).filter(|o| o.t == t) {
                        *min_v = min_v.min(o.v);
                    }
                }
            }
        }
        // Front changes (before the vehicles that left are forgotten: the front before
        // may be one of them).
        for p in PathId::BOTH {
            let now = front[p as usize].as_ref().map(|f| f.1.clone());
            if now != self.front_prev[p as usize] {
                let before = self.front_prev[p as usize].take().map(|o| {
                    let tr = self.tracks.get(&o);
                    let on_route = tr.is_some_and(|tr| tr.path == Some(p));
                    let crossed = tr.is_some_and(|tr| tr.crossed_at.is_some());
                    (o, on_route, crossed)
                });
                self.front_change[p as usize] = FrontChange { t, before };
                self.front_prev[p as usize] = now;
            }
        }
        // Vehicles that left the zone.
        let step_no = self.step_no;
        let gone: Vec<String> = self.tracks.iter().filter(|(_, tr)| tr.seen_step != step_no).map(|(k, _)| k.clone()).collect();
        for g in &gone {
            self.tracks.remove(g);
        }
        if !gone.is_empty() {
            self.decided.retain(|(a, b)| !gone.contains(a) && !gone.contains(b));
        }
        self.try_trigger(t, &front);
        self.resolve(t);
        self.counts.peak_live = self.counts.peak_live.max(self.tracked() as u64);
    }

    fn try_trigger(&mut self, t: f64, front: &[Option<(f64, String)>; 2]) {
        let (Some((_, a)), Some((_, b))) = (&front[0], &front[1]) else { return };
        let (ta, tb) = (&self.tracks[a], &self.tracks[b]);
        if ta.path != Some(PathId::A) || tb.path != Some(PathId::B) || a == b {
            return;
        }
        let key = (a.clone(), b.clone());
        if self.decided.contains(&key) {
            return;
        }
        let (Some(la), Some(lb)) = (ta.hist.back(), tb.hist.back()) else { return };
        if la.t != t || lb.t != t || la.s >= 0.0 || lb.s >= 0.0 {
            return;
        }
        let floor = self.cfg.tta_speed_floor_mps;
        let tta_a = -la.s / la.v.max(floor);
        let tta_b = -lb.s / lb.v.max(floor);
        let tta = tta_a.min(tta_b);
        if tta > self.cfg.trigger_tta_s {
            return;
        }
        self.decided.insert(key);
        self.counts.candidates += 1;
        let min_tta = self.cfg.trigger_tta_s - self.cfg.trigger_tolerance_s;
        if tta < min_tta {
            let detail = format!("{}'s TTA (the nearer in time); {}", if tta_a <= tta_b { "A" } else { "B" }, self.late_cause(a, b));
            let (a, b) = (a.clone(), b.clone());
            self.reject(&a, &b, t, Filter::Late, r(tta, 1e3), min_tta, detail, Vec::new());
            return;
        }
        if ta.hist.len() < WINDOW_STEPS || tb.hist.len() < WINDOW_STEPS || ta.hist.iter().zip(&tb.hist).any(|(x, y)| x.t != y.t) {
            // The steps, counted back from now, at which both were observed on their paths.
            let both = ta.hist.iter().rev().zip(tb.hist.iter().rev()).take_while(|(x, y)| x.t == y.t).count();
            let detail = format!("A {} steps, B {} steps on its path", ta.hist.len(), tb.hist.len());
            let (a, b) = (a.clone(), b.clone());
            self.reject(&a, &b, t, Filter::NotObserved, both as f64, WINDOW_STEPS as f64, detail, Vec::new());
            return;
        }
        let window_a: Vec<Obs> = ta.hist.iter().copied().collect();
        let window_b: Vec<Obs> = tb.hist.iter().copied().collect();
        let min_v = |w: &[Obs]| w.iter().map(|o| o.v).fold(f64::INFINITY, f64::min);
        self.pending.push(Pending {
            a: a.clone(),
            b: b.clone(),
            min_v_a: min_v(&window_a),
            min_v_b: min_v(&window_b),
            window_a,
            window_b,
            tta,
            t_end: t,
            cross_a: None,
            cross_b: None,
        });
    }

    /// Why the pair (`a`, `b`) became a candidate only now: the latest of the events that
    /// made it one, in words that start with a keyword (`appeared A`, `front A after a
    /// path vehicle`, `front A after another route's vehicle`, `front A` (no front
    /// before), the same for B), with how long ago and where (`s`, metres).
    fn late_cause(&self, a: &str, b: &str) -> String {
        let mut events: Vec<(f64, String)> = Vec::new();
        for (side, id) in [(PathId::A, a), (PathId::B, b)] {
            let tag = if side == PathId::A { 'A' } else { 'B' };
            let tr = &self.tracks[id];
            let now = tr.hist.back().map_or(0.0, |o| o.t);
            if let Some((t0, s0)) = tr.on_since {
                events.push((t0, format!("appeared {tag}: first on its path {:.1} s before, at s = {:.1} m", now - t0, s0)));
            }
            let fc = &self.front_change[side as usize];
            let what = match &fc.before {
                None => format!("front {tag}: no front vehicle before"),
                Some((_, true, crossed)) => format!("front {tag} after a path vehicle (it {})", if *crossed { "crossed" } else { "left the band or the path" }),
                Some((_, false, crossed)) => format!("front {tag} after another route's vehicle (it {})", if *crossed { "crossed" } else { "left the band or the path" }),
            };
            // A vehicle's first step on the path makes it the front at the same step:
            // the appearance is the cause then.
            if tr.on_since.is_none_or(|(t0, _)| fc.t > t0 + 1e-9) {
                events.push((fc.t, format!("{what}, {:.1} s before", now - fc.t)));
            }
        }
        events.into_iter().max_by(|x, y| x.0.total_cmp(&y.0)).map_or(String::new(), |e| e.1)
    }

    fn resolve(&mut self, t: f64) {
        enum Outcome {
            Crossed(f64, f64),
            Reject(Filter, f64, f64, String),
        }
        let (gap, max_resolve) = (self.cfg.max_arrival_gap_s, self.cfg.max_resolve_s);
        let not_crossed = |pd: &Pending| match (pd.cross_a, pd.cross_b) {
            (None, None) => "neither crossed",
            (None, _) => "A not crossed",
            _ => "B not crossed",
        };
        let mut i = 0;
        while i < self.pending.len() {
            let pd = &self.pending[i];
            let alive = |v: &str| self.tracks.contains_key(v);
            let since_end = t - pd.t_end;
            let outcome = match (pd.cross_a, pd.cross_b) {
                (Some(ca), Some(cb)) => Outcome::Crossed(ca, cb),
                // One crossed and the other is already too late to be interactive.
                (Some(c), None) | (None, Some(c)) if t - c > gap => {
                    Outcome::Reject(Filter::NotInteractive, r(t - c, 1e3), gap, format!("{} crossed first, the other not yet", if pd.cross_a.is_some() { "A" } else { "B" }))
                }
                _ if since_end > max_resolve => Outcome::Reject(Filter::Unresolved, r(since_end, 1e3), max_resolve, not_crossed(pd).to_string()),
                (None, _) if !alive(&pd.a) => Outcome::Reject(Filter::Unresolved, r(since_end, 1e3), max_resolve, "A left without crossing".into()),
                (_, None) if !alive(&pd.b) => Outcome::Reject(Filter::Unresolved, r(since_end, 1e3), max_resolve, "B left without crossing".into()),
                _ => {
                    i += 1;
                    continue;
                }
            };
            let pd = self.pending.swap_remove(i);
            match outcome {
                Outcome::Reject(f, value, threshold, detail) => self.reject(&pd.a, &pd.b, pd.t_end, f, value, threshold, detail, Vec::new()),
                Outcome::Crossed(ca, cb) => {
                    let (lo, hi) = (ca.min(cb), ca.max(cb));
                    if hi - lo > gap {
                        self.reject(&pd.a, &pd.b, pd.t_end, Filter::NotInteractive, r(hi - lo, 1e3), gap, "arrival gap".into(), Vec::new());
                        continue;
                    }
                    let third: Vec<String> = self.crossings.iter().filter(|(tc, v)| *tc > lo && *tc < hi && *v != pd.a && *v != pd.b).map(|(_, v)| v.clone()).collect();
                    if third.is_empty() {
                        self.accept(pd, ca, cb);
                    } else {
                        self.reject(&pd.a, &pd.b, pd.t_end, Filter::CrossedBetween, third.len() as f64, 0.0, String::new(), third);
                    }
                }
            }
        }
        // Crossings older than any pending pair can need.
        let horizon = self.pending.iter().map(|p| p.t_end).fold(t, f64::min) - 1.0;
        while self.crossings.front().is_some_and(|(tc, _)| *tc < horizon) {
            self.crossings.pop_front();
        }
    }

    fn accept(&mut self, pd: Pending, ca: f64, cb: f64) {
        let label = if ca < cb { Label::Pass } else { Label::Yield };
        let c = label.class();
        // Who slowed down, by arrival gap.
        let slowed = |w: &[Obs], min_v: f64| min_v <= SLOWED_FRACTION * w[0].v;
        let (a_slowed, b_slowed) = (slowed(&pd.window_a, pd.min_v_a), slowed(&pd.window_b, pd.min_v_b));
        let (first, second) = if label == Label::Pass { (a_slowed, b_slowed) } else { (b_slowed, a_slowed) };
        // The last bin also holds a gap of exactly `max_arrival_gap_s`.
        let n_bins = self.counts.by_arrival_gap.len();
        if let Some(bin) = self.counts.by_arrival_gap.get_mut(((ca - cb).abs().floor() as usize).min(n_bins.saturating_sub(1))) {
            bin.pairs += 1;
            bin.second_slowed += second as u64;
            bin.first_slowed += first as u64;
        }
        // Reservoir sampling per class (Algorithm R): the i-th accepted sample of a
        // class replaces a random kept one with probability k / (i + 1).
        let i = self.counts.found[c] as usize;
        self.counts.found[c] += 1;
        let k = self.wanted_per_class;
        let slot = if i < k {
            None
        } else {
            let j = self.rng.random_range(0..=i);
            if j >= k {
                return;
            }
            Some(j)
        };
        self.counts.kept[c] = self.counts.found[c].min(k as u64);
        let window = make_window(&pd.window_a, &pd.window_b);
        let sample = Sample {
            sample_id: String::new(),
            domain: self.domain.clone(),
            veh_a: pd.a,
            veh_b: pd.b,
            conflict_x_m: self.conflict.x,
            conflict_y_m: self.conflict.y,
            window_end_s: r(pd.t_end, 1e1),
            window_end_tta_s: r(pd.tta, 1e3),
            t_cross_a_s: r(ca, 1e3),
            t_cross_b_s: r(cb, 1e3),
            label,
            window,
        };
        match slot {
            None => self.kept[c].push(sample),
            Some(j) => self.kept[c][j] = sample,
        }
    }
}

/// The window of a pair from both vehicles' observations (same steps), rounded as
/// written in the dataset files: offline samples and online windows share it.
fn make_window<'a>(a: impl IntoIterator<Item = &'a Obs>, b: impl IntoIterator<Item = &'a Obs>) -> Vec<WindowStep> {
    a.into_iter()
        .zip(b)
        .map(|(a, b)| WindowStep { t_s: r(a.t, 1e1), s_a_m: r(a.s, 1e3), d_a_m: r(a.d, 1e3), s_b_m: r(b.s, 1e3), d_b_m: r(b.d, 1e3), v_a_mps: r(a.v, 1e3), v_b_mps: r(b.v, 1e3) })
        .collect()
}

/// A live candidate pair at the current step (online prediction input): A on path A
/// and B on path B, both approaching, both observed over the last full window.
#[derive(Debug, Clone, PartialEq)]
pub struct LivePair {
    pub a: String,
    pub b: String,
    pub window: Vec<WindowStep>,
}

/// Rounds to 1/scale (stable CSV text).
fn r(v: f64, scale: f64) -> f64 {
    (v * scale).round() / scale
}
