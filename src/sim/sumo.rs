//! The SUMO adapter of the seam: translates SUMO's lanes, lane positions, routes and
//! speed modes into [`Observation`]s and neutral control.
//!
//! Each step it reads the lanes of both reference paths and of the foe routes from the
//! observation distance upstream of the conflict point to the lane after it
//! ([`SumoZone`]), puts each vehicle in the Frenét frame of every path whose lane it is
//! on (the projection is restricted to that lane's arc-length range, which resolves
//! self-approaching paths) and of its own route if that is a foe route, and tells from
//! its route which path it follows (read once per vehicle). Time is the
//! step count times the step length (no `getTime` call). Heading comes from the
//! vehicle's displacement since the last step (from the lane's direction when it has
//! not moved), so it costs no call either.
use super::libsumo::{LaneVehicle, Libsumo, ZoneLane};
use super::{Backend, Observation, OnPath, PathId, SimError, CONFLICT_RADIUS_M};
use crate::math::frenet::FrenetPath;
use crate::math::Vec2;
use crate::netxml::{Geometry, Net, RefPath};
use std::collections::HashMap;
use std::path::PathBuf;

/// How far past the conflict point extraction reads vehicles, metres
/// ([`SumoZone::extraction_only`]).
pub const EXTRACTION_PAST_M: f64 = 30.0;

/// SUMO speed mode of a controlled vehicle: regard the leader, acceleration and
/// deceleration limits and red lights, but not the right of way at or within
/// intersections (bits 0, 1, 2, 4, 5 = 55).
pub const SPEED_MODE_CONTROLLED: i32 = 55;
/// SUMO's default speed mode (regard everything).
pub const SPEED_MODE_DEFAULT: i32 = 31;

/// What a zone lane is part of: a reference path or a foe route, with the arc-length
/// range (from the path's or route's start) that the lane covers.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Part {
    Path(PathId),
    Foe(usize),
}

/// A reference path or foe route as a Frenét frame and its SUMO lanes.
#[derive(Clone)]
struct ZonePath {
    frenet: FrenetPath,
    /// Reference lanes along the path: (lane id, arc-length range from its start).
    lanes: Vec<(String, f64, f64)>,
}

/// The route-level role of a vehicle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Role {
    path: Option<PathId>,
    foe: Option<usize>,
}

/// What a step reads in SUMO: every lane of both reference paths (all lanes of their
/// edges, and every internal lane between them, so vehicles are followed across lane
/// changes) and of the foe routes (routes that follow neither path but cross the
/// conflict area, e.g. turning traffic and the other approaches of a crossing), from
/// the observation distance upstream of the conflict point to the lane after it.
#[derive(Clone)]
pub struct SumoZone {
    /// Lanes read each step: the lane position (m) below which vehicles are farther
    /// than the observation distance upstream of the conflict point, and the one beyond
    /// which they are farther downstream than [`SumoZone::extraction_only`] needs.
    lanes: Vec<ZoneLane>,
    /// For each zone lane: what it is part of, with its arc-length range.
    lane_parts: Vec<Vec<(Part, f64, f64)>>,
    paths: [ZonePath; 2],
    foes: Vec<ZonePath>,
    /// Route id -> the path it follows through the conflict point, or its foe route.
    routes: HashMap<String, Role>,
}

/// The lanes of a lane sequence with their arc-length ranges along its polyline, cut
/// downstream after the lane that follows the one holding `origin_m`.
fn ranged_lanes(lanes: &[String], offsets: &[f64], len: f64, origin_m: f64) -> Vec<(String, f64, f64)> {
    let ranged: Vec<(String, f64, f64)> = lanes.iter().enumerate().map(|(i, l)| (l.clone(), offsets[i], offsets.get(i + 1).copied().unwrap_or(len))).collect();
    // Downstream, only the lane holding the conflict point and the one after it are
    // read: enough to see every vehicle once past the point.
    let k = ranged.iter().position(|(_, _, to)| *to > origin_m).unwrap_or(ranged.len() - 1);
    ranged.into_iter().take(k + 2).collect()
}

/// Every SUMO lane that carries a vehicle along `reference` (lanes in driving order
/// with their ranges): all lanes of each normal edge, and every internal lane of the
/// connections between two consecutive edges (with the range of the whole passage).
fn all_lanes(net: &Net, reference: &[(String, f64, f64)]) -> Vec<(String, f64, f64)> {
    let mut out: Vec<(String, f64, f64)> = Vec::new();
    let push = |out: &mut Vec<(String, f64, f64)>, id: &str, from: f64, to: f64| {
        if !out.iter().any(|(l, _, _)| l == id) {
            out.push((id.to_string(), from, to));
        }
    };
    let edge_of = |lane: &str| net.lanes.get(lane).map(|l| l.edge.clone());
    let mut i = 0;
    while i < reference.len() {
        let (lane, from, to) = &reference[i];
        if !lane.starts_with(':') {
            match edge_of(lane).and_then(|e| net.edges.get(&e)) {
                Some(e) => e.lanes.iter().for_each(|l| push(&mut out, l, *from, *to)),
                None => push(&mut out, lane, *from, *to),
            }
            i += 1;
            continue;
        }
        // A run of internal lanes between the normal edges before and after it.
        let j = (i..reference.len()).find(|&j| !reference[j].0.starts_with(':')).unwrap_or(reference.len());
        let (r_from, r_to) = (*from, reference[j - 1].2);
        for (l, _, _) in &reference[i..j] {
            push(&mut out, l, r_from, r_to);
        }
        let before = i.checked_sub(1).and_then(|k| edge_of(&reference[k].0));
        let after = reference.get(j).and_then(|r| edge_of(&r.0));
        if let (Some(e1), Some(e2)) = (before, after) {
            for c in net.connections.iter().filter(|c| c.from == e1 && c.to == e2) {
                let mut via = c.via.clone();
                while let Some(v) = via {
                    let Some(ln) = net.lanes.get(&v) else { break };
                    push(&mut out, &v, r_from, r_to);
                    via = net
                        .connections
                        .iter()
                        .find(|k| k.from == ln.edge && k.from_lane == ln.index)
                        .and_then(|k| k.via.clone().or_else(|| k.to.starts_with(':').then(|| format!("{}_{}", k.to, k.to_lane))));
                }
            }
        }
        i = j;
    }
    out
}

impl SumoZone {
    /// The zone of a built domain (its net, geometry and routes: id -> edges); vehicles
    /// are read up to `observe_m` upstream of the conflict point.
    pub fn new(net: &Net, g: &Geometry, routes: &HashMap<String, Vec<String>>, observe_m: f64) -> SumoZone {
        let conflict = Vec2::new(g.conflict_x_m, g.conflict_y_m);
        let mk = |p: &RefPath| {
            let len = crate::math::polyline_length(&p.points());
            ZonePath { frenet: FrenetPath::new(p.points(), p.conflict_s_m), lanes: ranged_lanes(&p.lanes, &p.lane_offsets_m, len, p.conflict_s_m) }
        };
        let paths = [mk(&g.path_a), mk(&g.path_b)];
        let key = |p: &RefPath| {
            let n = p.edges.len();
            (p.edges[n - 2].clone(), p.edges[n - 1].clone())
        };
        let keys = [key(&g.path_a), key(&g.path_b)];
        let follows = |edges: &[String], key: &(String, String)| edges.windows(2).any(|w| w[0] == key.0 && w[1] == key.1);
        // Routes by id, sorted, so that foe numbering does not depend on hash order.
        let mut ids: Vec<&String> = routes.keys().collect();
        ids.sort();
        let mut foes: Vec<ZonePath> = Vec::new();
        let mut foe_edges: Vec<&[String]> = Vec::new();
        let mut roles = HashMap::new();
        for id in ids {
            let e = &routes[id];
            let path = PathId::BOTH.into_iter().find(|p| follows(e, &keys[*p as usize]));
            let mut foe = None;
            if path.is_none() {
                if let Some(k) = foe_edges.iter().position(|f| *f == e.as_slice()) {
                    foe = Some(k);
                } else if let Ok((lanes, _)) = net.lane_sequence(e) {
                    let (pts, offsets) = net.polyline(&lanes);
                    if pts.len() >= 2 {
                        let (s, d) = FrenetPath::new(pts.clone(), 0.0).project(conflict);
                        if d.abs() <= CONFLICT_RADIUS_M {
                            let len = crate::math::polyline_length(&pts);
                            foes.push(ZonePath { frenet: FrenetPath::new(pts, s), lanes: ranged_lanes(&lanes, &offsets, len, s) });
                            foe_edges.push(e.as_slice());
                            foe = Some(foes.len() - 1);
                        }
                    }
                }
            }
            roles.insert(id.clone(), Role { path, foe });
        }
        let mut lanes: Vec<ZoneLane> = Vec::new();
        let mut lane_parts: Vec<Vec<(Part, f64, f64)>> = Vec::new();
        let parts = [(Part::Path(PathId::A), &paths[0]), (Part::Path(PathId::B), &paths[1])].into_iter().chain(foes.iter().enumerate().map(|(k, f)| (Part::Foe(k), f)));
        for (part, p) in parts {
            let cutoff = p.frenet.origin_m - observe_m;
            for (l, from, to) in all_lanes(net, &p.lanes) {
                if to < cutoff {
                    continue;
                }
                let min_pos = (cutoff - from).max(0.0);
                match lanes.iter().position(|x| x.id == l) {
                    Some(k) => {
                        lane_parts[k].push((part, from, to));
                        lanes[k].min_pos_m = lanes[k].min_pos_m.min(min_pos);
                    }
                    None => {
                        lanes.push(ZoneLane { id: l, min_pos_m: min_pos, max_pos_m: f64::INFINITY });
                        lane_parts.push(vec![(part, from, to)]);
                    }
                }
            }
        }
        SumoZone { lanes, lane_parts, paths, foes, routes: roles }
    }

    /// Number of foe routes (routes crossing the conflict area that follow neither path).
    pub fn foe_routes(&self) -> usize {
        self.foes.len()
    }

    /// The lanes read each step.
    pub fn lane_ids(&self) -> Vec<&str> {
        self.lanes.iter().map(|l| l.id.as_str()).collect()
    }

    /// The zone that extraction needs: downstream, vehicles are read only up to
    /// `past_m` beyond the conflict point along every path or foe route whose lane they
    /// are on (instead of to the end of the lane after the point, which on long exit
    /// roads holds most of the network's vehicles). Extraction uses a vehicle past the
    /// point only at the first step it is seen there (its crossing time), which at any
    /// road speed and step length is within a few metres: `past_m` of
    /// [`EXTRACTION_PAST_M`] leaves the samples unchanged (the safety measures of
    /// `stream`, which watch the whole exit lane, keep the full zone).
    pub fn extraction_only(mut self, past_m: f64) -> SumoZone {
        for (lane, parts) in self.lanes.iter_mut().zip(&self.lane_parts) {
            // A lane position is at most the arc length past the lane's range start
            // (internal passages share one range), so the cut is conservative.
            let needed = parts.iter().map(|&(part, from, to)| {
                let reach = match part {
                    Part::Path(p) => self.paths[p as usize].frenet.origin_m,
                    Part::Foe(k) => self.foes[k].frenet.origin_m,
                } + past_m;
                if reach >= to { f64::INFINITY } else { reach - from }
            });
            lane.max_pos_m = needed.fold(f64::NEG_INFINITY, f64::max);
        }
        self
    }

    fn frame(&self, part: Part) -> &FrenetPath {
        match part {
            Part::Path(p) => &self.paths[p as usize].frenet,
            Part::Foe(k) => &self.foes[k].frenet,
        }
    }
}

/// What the adapter remembers of a vehicle between steps.
struct Known {
    role: Role,
    length_m: f64,
    pos: Vec2,
    seen_step: u64,
}

/// How to start one SUMO run.
#[derive(Debug, Clone)]
pub struct SumoRun {
    /// The run's `sim.sumocfg`.
    pub cfg: PathBuf,
    /// Step length, seconds (the config's `step-length`).
    pub step_s: f64,
    /// Extra command-line options (output devices).
    pub extra: Vec<String>,
}

/// SUMO through libsumo, seen through the seam.
pub struct Sumo {
    lib: Libsumo,
    zone: SumoZone,
    step_no: u64,
    step_ms: u64,
    known: HashMap<String, Known>,
    buf: Vec<LaneVehicle>,
}

impl Sumo {
    /// Starts SUMO on `run` (libsumo allows one simulation per process).
    pub fn start(run: &SumoRun, zone: SumoZone) -> Result<Sumo, SimError> {
        let mut lib = Libsumo::new();
        lib.start(&run.cfg, &run.extra)?;
        Ok(Sumo { lib, zone, step_no: 0, step_ms: (run.step_s * 1000.0).round() as u64, known: HashMap::new(), buf: Vec::new() })
    }
}

impl Backend for Sumo {
    fn name(&self) -> &'static str {
        "sumo"
    }

    fn step(&mut self) -> Result<f64, SimError> {
        self.lib.step()?;
        self.step_no += 1;
        // As SUMO computes it: integer milliseconds over 1000.
        Ok((self.step_no * self.step_ms) as f64 / 1000.0)
    }

    fn observe(&mut self, out: &mut Vec<Observation>) -> Result<(), SimError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        self.lib.vehicles_on_lanes(&self.zone.lanes, &mut buf)?;
        let step = self.step_no;
        for lv in &buf {
            let known = match self.known.get_mut(&lv.id) {
                Some(k) => k,
                None => {
                    let route = self.lib.route_id(&lv.id)?;
                    let role = self.zone.routes.get(&route).copied().unwrap_or_default();
                    let length_m = self.lib.length(&lv.id)?;
                    self.known.entry(lv.id.clone()).or_insert(Known { role, length_m, pos: lv.pos, seen_step: step })
                }
            };
            let mut on_path: [Option<OnPath>; 2] = [None, None];
            let mut foe: Option<OnPath> = None;
            let mut tangent: Option<f64> = None;
            for &(part, from, to) in &self.zone.lane_parts[lv.lane] {
                let slot = match part {
                    Part::Path(p) => &mut on_path[p as usize],
                    Part::Foe(k) if known.role.foe == Some(k) => &mut foe,
                    Part::Foe(_) => continue,
                };
                if slot.is_some() {
                    continue;
                }
                let frame = self.zone.frame(part);
                let (s, d) = frame.project_in(lv.pos, from - 0.5, to + 0.5);
                *slot = Some(OnPath { s_m: s, d_m: d });
                tangent.get_or_insert_with(|| frame.heading_deg_at(s + frame.origin_m));
            }
            let moved = lv.pos - known.pos;
            let heading_deg = if moved.norm() > 1e-3 { moved.y.atan2(moved.x).to_degrees() } else { tangent.unwrap_or(0.0) };
            known.pos = lv.pos;
            known.seen_step = step;
            out.push(Observation { id: lv.id.clone(), route_path: known.role.path, pos: lv.pos, speed_mps: lv.speed_mps, heading_deg, length_m: known.length_m, on_path, foe });
        }
        self.known.retain(|_, k| k.seen_step == step);
        self.buf = buf;
        Ok(())
    }

    fn demand_left(&mut self) -> Result<bool, SimError> {
        Ok(self.lib.min_expected()? > 0)
    }

    fn take_control(&mut self, veh: &str) -> Result<(), SimError> {
        self.lib.set_speed_mode(veh, SPEED_MODE_CONTROLLED)
    }

    fn set_target_speed(&mut self, veh: &str, v_mps: Option<f64>) -> Result<(), SimError> {
        self.lib.set_speed(veh, v_mps.unwrap_or(-1.0))
    }

    fn release(&mut self, veh: &str) -> Result<(), SimError> {
        self.lib.set_speed_mode(veh, SPEED_MODE_DEFAULT)?;
        self.lib.set_speed(veh, -1.0)
    }

    fn collisions(&mut self) -> Result<Vec<String>, SimError> {
        self.lib.colliding_vehicles()
    }

    fn close(&mut self) -> Result<(), SimError> {
        self.lib.close()
    }

    fn api_calls(&self) -> u64 {
        self.lib.calls()
    }
}
