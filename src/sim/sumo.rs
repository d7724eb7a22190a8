//! The SUMO adapter of the seam: translates SUMO's lanes, lane positions, routes and
//! speed modes into [`Observation`]s and neutral control.
//!
//! Each step it reads the lanes of both reference paths from the observation distance
//! upstream of the conflict point to the lane after it ([`SumoZone`]), puts each
//! vehicle in the Frenét frame of every path whose lane it is on (the projection is
//! restricted to that lane's arc-length range, which resolves self-approaching paths),
//! and tells from its route which path it follows (read once per vehicle). Time is the
//! step count times the step length (no `getTime` call). Heading comes from the
//! vehicle's displacement since the last step (from the lane's direction when it has
//! not moved), so it costs no call either.
use super::libsumo::{LaneVehicle, Libsumo};
use super::{Backend, Observation, OnPath, PathId, SimError};
use crate::math::frenet::FrenetPath;
use crate::math::Vec2;
use crate::netxml::{Geometry, RefPath};
use std::collections::HashMap;
use std::path::PathBuf;

/// SUMO speed mode of a controlled vehicle: regard the leader, acceleration and
/// deceleration limits and red lights, but not the right of way at or within
/// intersections (bits 0, 1, 2, 4, 5 = 55).
pub const SPEED_MODE_CONTROLLED: i32 = 55;
/// SUMO's default speed mode (regard everything).
pub const SPEED_MODE_DEFAULT: i32 = 31;

/// One reference path as SUMO lanes.
#[derive(Clone)]
struct ZonePath {
    frenet: FrenetPath,
    /// Lanes of the path: (lane id, arc-length range from the path's start).
    lanes: Vec<(String, f64, f64)>,
    /// The two edges around the conflict junction (a route follows the path if it has
    /// them in a row).
    key_edges: (String, String),
}

/// What a step reads in SUMO: the union of both paths' lanes, and which path each is on.
#[derive(Clone)]
pub struct SumoZone {
    /// Lanes read each step, with the lane position (m) below which vehicles are
    /// farther than the observation distance upstream of the conflict point.
    lanes: Vec<(String, f64)>,
    /// For each zone lane: (path, index into that path's lanes).
    lane_paths: Vec<Vec<(PathId, usize)>>,
    paths: [ZonePath; 2],
    /// Route id -> path the route follows through the conflict point.
    routes: HashMap<String, Option<PathId>>,
}

impl SumoZone {
    /// The zone of a built domain's geometry and its routes (id -> edges); vehicles are
    /// read up to `observe_m` upstream of the conflict point.
    pub fn new(g: &Geometry, routes: &HashMap<String, Vec<String>>, observe_m: f64) -> SumoZone {
        let mk = |p: &RefPath| {
            let len = crate::math::polyline_length(&p.points());
            let lanes: Vec<(String, f64, f64)> = p
                .lanes
                .iter()
                .enumerate()
                .map(|(i, l)| (l.clone(), p.lane_offsets_m[i], p.lane_offsets_m.get(i + 1).copied().unwrap_or(len)))
                .collect();
            // Downstream, only the lane holding the conflict point and the one after it
            // are read: enough to see every vehicle once past the point.
            let k = lanes.iter().position(|(_, _, to)| *to > p.conflict_s_m).unwrap_or(lanes.len() - 1);
            let lanes = lanes.into_iter().take(k + 2).collect();
            let n = p.edges.len();
            ZonePath { frenet: FrenetPath::new(p.points(), p.conflict_s_m), lanes, key_edges: (p.edges[n - 2].clone(), p.edges[n - 1].clone()) }
        };
        let paths = [mk(&g.path_a), mk(&g.path_b)];
        let mut lanes: Vec<(String, f64)> = Vec::new();
        let mut lane_paths: Vec<Vec<(PathId, usize)>> = Vec::new();
        for (pid, p) in [(PathId::A, &paths[0]), (PathId::B, &paths[1])] {
            let cutoff = p.frenet.origin_m - observe_m;
            for (i, (l, from, to)) in p.lanes.iter().enumerate() {
                if *to < cutoff {
                    continue;
                }
                let min_pos = (cutoff - from).max(0.0);
                match lanes.iter().position(|x| &x.0 == l) {
                    Some(k) => {
                        lane_paths[k].push((pid, i));
                        lanes[k].1 = lanes[k].1.min(min_pos);
                    }
                    None => {
                        lanes.push((l.clone(), min_pos));
                        lane_paths.push(vec![(pid, i)]);
                    }
                }
            }
        }
        let follows = |edges: &[String], key: &(String, String)| edges.windows(2).any(|w| w[0] == key.0 && w[1] == key.1);
        let routes = routes
            .iter()
            .map(|(id, e)| {
                let p = if follows(e, &paths[0].key_edges) {
                    Some(PathId::A)
                } else if follows(e, &paths[1].key_edges) {
                    Some(PathId::B)
                } else {
                    None
                };
                (id.clone(), p)
            })
            .collect();
        SumoZone { lanes, lane_paths, paths, routes }
    }

    /// Frenét (s, d) of a point on lane `k` of path `p`.
    fn frenet(&self, p: PathId, k: usize, pos: Vec2) -> (f64, f64) {
        let zp = &self.paths[p as usize];
        let (_, from, to) = zp.lanes[k];
        zp.frenet.project_in(pos, from - 0.5, to + 0.5)
    }
}

/// What the adapter remembers of a vehicle between steps.
struct Known {
    route_path: Option<PathId>,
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
            let mut on_path: [Option<OnPath>; 2] = [None, None];
            let mut tangent: Option<f64> = None;
            for &(p, k) in &self.zone.lane_paths[lv.lane] {
                if on_path[p as usize].is_some() {
                    continue;
                }
                let (s, d) = self.zone.frenet(p, k, lv.pos);
                on_path[p as usize] = Some(OnPath { s_m: s, d_m: d });
                let zp = &self.zone.paths[p as usize];
                tangent.get_or_insert_with(|| zp.frenet.heading_deg_at(s + zp.frenet.origin_m));
            }
            let known = match self.known.get_mut(&lv.id) {
                Some(k) => k,
                None => {
                    let route = self.lib.route_id(&lv.id)?;
                    let route_path = self.zone.routes.get(&route).copied().flatten();
                    let length_m = self.lib.length(&lv.id)?;
                    self.known.entry(lv.id.clone()).or_insert(Known { route_path, length_m, pos: lv.pos, seen_step: step })
                }
            };
            let moved = lv.pos - known.pos;
            let heading_deg = if moved.norm() > 1e-3 { moved.y.atan2(moved.x).to_degrees() } else { tangent.unwrap_or(0.0) };
            known.pos = lv.pos;
            known.seen_step = step;
            out.push(Observation { id: lv.id.clone(), route_path: known.route_path, pos: lv.pos, speed_mps: lv.speed_mps, heading_deg, length_m: known.length_m, on_path });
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
}
