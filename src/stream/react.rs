//! The reactive vehicle: in `--react` mode the front vehicle of path A (the
//! lower-priority approach) is taken out of its simulator's right-of-way logic at the
//! conflict junction (the seam's neutral control, [`Backend::take_control`]) and goes
//! or waits according to a predictor's output for its pair with the nearest
//! approaching B vehicle. It is a fair driver, not a blind one:
//! - **stop line**: under a stop rule (`stop`, `allway_stop`) it first comes to a halt
//!   at the stop line (the start of its path's internal lane of the conflict junction),
//!   whatever the prediction;
//! - **commit point**: the stop line. Before it, "wait" brakes to a stop at the line
//!   (at most [`COMFORT_DECEL_MPS2`]) and "go" drives on; a "wait" that can no longer
//!   stop before the line (braking distance at [`MAX_DECEL_MPS2`]) becomes "go". Past
//!   the line the vehicle is committed: it goes, it never waits for a prediction, and
//!   it is never told to stop inside the conflict area;
//! - **vehicles in the junction**: before the stop line it does not go while a vehicle
//!   on path B's lanes that has entered the junction has not cleared the conflict area
//!   by its rear (rear past the area plus [`CLEAR_MARGIN_M`]); past the line it stops
//!   before the conflict area (if it can) while such a vehicle is inside the area
//!   itself (not merely in the junction: one behind it must not hold it there);
//! - it stays under control until its own rear has cleared the conflict area, then is
//!   handed back to its model.
//!
//! [`Policy::Blind`] drops the stop-line halt and both junction checks (it still
//! stops at the line for "wait"): the reactive vehicle of earlier versions, kept as a
//! stress test that makes collisions happen.
//!
//! [`ModeOutcome`] holds the safety and delay of a run.
use super::ssm::SsmSummary;
use crate::extract::{Extractor, LivePair};
use crate::netxml::Geometry;
use crate::sim::{Backend, Observation, PathId, SimError};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};

/// Deceleration used to bring a waiting vehicle to its stop point, m/s^2.
pub const COMFORT_DECEL_MPS2: f64 = 3.0;
/// Hardest braking assumed possible when deciding whether a stop still fits, m/s^2
/// (SUMO's default passenger `decel`, 4.5).
pub const MAX_DECEL_MPS2: f64 = 4.5;
/// A foe has cleared the conflict area once its rear is this far past it, metres.
pub const CLEAR_MARGIN_M: f64 = 1.0;
/// Speed below which a vehicle at its stop line counts as halted, m/s.
const HALT_MPS: f64 = 0.2;

/// How the reactive vehicle treats the rules it is taken out of.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    /// Stop line, commit point and vehicles in the junction respected (module docs).
    #[default]
    Fair,
    /// Only the prediction: no halt at a stop sign, no look at the junction.
    Blind,
}

/// One controlled vehicle.
#[derive(Debug, Default, Clone)]
struct Ctl {
    /// Halted at the stop line (stop rules), or no halt needed.
    halted: bool,
    /// Past the stop line: it goes.
    committed: bool,
}

/// Controls path A's front vehicle (and keeps committed ones until they clear).
pub struct Reactor {
    /// Frenét s of path A's stop line (its first internal lane of the conflict junction), metres (< 0).
    stop_s: f64,
    /// Frenét s of path B's entry into the conflict junction, metres (< 0).
    entry_b_s: f64,
    /// Half-length of the conflict area along the paths, metres (as [`super::ssm`]).
    h: f64,
    /// Whether the rule makes path A halt at the stop line first.
    must_halt: bool,
    policy: Policy,
    controlled: BTreeMap<String, Ctl>,
    /// Every path-A vehicle that was under the predictor's control.
    pub reactive: HashSet<String>,
    pub go_decisions: u64,
    pub wait_decisions: u64,
}

/// Frenét s (relative to the conflict point) where a path enters the conflict junction.
fn junction_entry_s(p: &crate::netxml::RefPath, node: &str) -> f64 {
    let prefix = format!(":{node}_");
    p.lanes.iter().position(|l| l.starts_with(&prefix)).map(|i| p.lane_offsets_m[i]).unwrap_or(p.conflict_s_m) - p.conflict_s_m
}

impl Reactor {
    /// A reactor for a domain's geometry; `must_halt` for stop rules; `h` the
    /// half-length of the conflict area, metres.
    pub fn new(g: &Geometry, must_halt: bool, h: f64, policy: Policy) -> Reactor {
        let must_halt = must_halt && policy == Policy::Fair;
        Reactor {
            policy,
            stop_s: junction_entry_s(&g.path_a, &g.conflict_node).min(-0.5),
            entry_b_s: junction_entry_s(&g.path_b, &g.conflict_node).min(-0.5),
            h,
            must_halt,
            controlled: BTreeMap::new(),
            reactive: HashSet::new(),
            go_decisions: 0,
            wait_decisions: 0,
        }
    }

    /// Target speed that stops a vehicle at `s` with speed `v` at `stop_at` (s), if it can.
    fn stop_speed(s: f64, v: f64, stop_at: f64) -> Option<f64> {
        let gap = stop_at - s;
        if gap < 0.0 || v * v / (2.0 * MAX_DECEL_MPS2) > gap + 0.5 {
            return None;
        }
        Some((2.0 * COMFORT_DECEL_MPS2 * (gap - 0.5).max(0.0)).sqrt().min(v.max(0.0) + 0.5))
    }

    /// One step of control: `pairs` are this step's live pairs, `p_pass` the
    /// predictor's outputs for them, `obs` this step's observations.
    pub fn act(&mut self, sim: &mut dyn Backend, ex: &Extractor, obs: &[Observation], pairs: &[LivePair], p_pass: &[f32]) -> Result<(), SimError> {
        let own = |id: &str| obs.iter().find(|o| o.id == id).and_then(|o| o.on_path[PathId::A as usize].map(|on| (on.s_m, o.speed_mps, o.length_m)));
        // Foes on path B's lanes that have not cleared the conflict area by their rear:
        // inside the junction (an approaching vehicle waits for them at the stop line),
        // and inside the conflict area itself (a committed vehicle stops before it).
        let h = self.h;
        let foe = |o: &&Observation| o.route_path != Some(PathId::A);
        let uncleared = |o: &Observation, from: f64| o.on_path[PathId::B as usize].is_some_and(|on| on.s_m >= from && on.s_m - o.length_m <= h + CLEAR_MARGIN_M);
        let fair = self.policy == Policy::Fair;
        // A vehicle of a foe route (turning traffic, another approach of a crossing:
        // `Observation::foe`, s = 0 where its route passes the conflict point) counts
        // while it is inside the conflict area.
        let foe_in_area = |o: &Observation| o.foe.is_some_and(|f| f.s_m >= -h - 0.5 && f.s_m - o.length_m <= h + CLEAR_MARGIN_M);
        let in_junction = fair && obs.iter().filter(foe).any(|o| uncleared(o, self.entry_b_s) || foe_in_area(o));
        let in_area = fair && obs.iter().filter(foe).any(|o| uncleared(o, -h - 0.5) || foe_in_area(o));
        // Hand back vehicles that cleared the area or left.
        let ids: Vec<String> = self.controlled.keys().cloned().collect();
        for id in ids {
            match own(&id) {
                Some((s, _, l)) if s - l <= h => {}
                _ => {
                    self.controlled.remove(&id);
                    if ex.is_tracked(&id) {
                        sim.release(&id)?;
                    }
                }
            }
        }
        let front = ex.path_a_vehicles().into_iter().find(|(_, s, _)| *s < 0.0).map(|(a, _, _)| a);
        // The front vehicle's prediction: its pair with the B vehicle nearest the point.
        let decision = front.as_ref().and_then(|a| {
            pairs.iter().zip(p_pass).filter(|(p, _)| &p.a == a).max_by(|x, y| x.0.window.last().unwrap().s_b_m.total_cmp(&y.0.window.last().unwrap().s_b_m)).map(|(_, &p)| p >= 0.5)
        });
        if let (Some(a), Some(_)) = (&front, decision) {
            if !self.controlled.contains_key(a) {
                sim.take_control(a)?;
                self.controlled.insert(a.clone(), Ctl { halted: !self.must_halt, committed: false });
                self.reactive.insert(a.clone());
            }
        }
        let ids: Vec<String> = self.controlled.keys().cloned().collect();
        for id in ids {
            let Some((s, v, _)) = own(&id) else { continue };
            let is_front = front.as_deref() == Some(id.as_str());
            let ctl = self.controlled.get_mut(&id).unwrap();
            if s > self.stop_s {
                ctl.committed = true;
            }
            if !ctl.halted && s >= self.stop_s - 3.0 && v < HALT_MPS {
                ctl.halted = true;
            }
            let target = if ctl.committed {
                // Past the stop line: go, but do not enter an occupied conflict area.
                if in_area && s < -h {
                    Self::stop_speed(s, v, -h - 0.5)
                } else {
                    None
                }
            } else {
                let go = match (is_front, decision) {
                    (true, Some(d)) => d,
                    // No pair to decide on: nothing approaches on B, go.
                    _ => true,
                };
                if is_front {
                    if go {
                        self.go_decisions += 1;
                    } else {
                        self.wait_decisions += 1;
                    }
                }
                if !go || !ctl.halted || in_junction {
                    // Stop at the line; one that no longer fits is committed to go.
                    Self::stop_speed(s, v, self.stop_s)
                } else {
                    None
                }
            };
            sim.set_target_speed(&id, target)?;
        }
        Ok(())
    }
}

/// Safety and delay of one run (one mode), from the measures computed on the observed
/// tracks ([`super::ssm`], definitions there), the same for every backend.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct ModeOutcome {
    /// "default" (the simulator's own behaviour) or "react".
    pub mode: String,
    /// Who drove path A's front vehicle: "sumo" (default run), a predictor's name, or "oracle".
    #[serde(default)]
    pub controller: String,
    /// Vehicles whose route follows path A (the lower-priority approach), observed.
    pub path_a_vehicles: usize,
    /// Of those, vehicles that were under the predictor's control (react mode).
    pub controlled_vehicles: usize,
    /// Vehicles observed in the zone (both paths' lanes), and their observed time, hours.
    pub vehicles: usize,
    pub vehicle_hours: f64,
    /// Distinct vehicles whose footprints overlapped another's.
    pub collision_vehicles: usize,
    /// Distinct zone vehicles the simulator itself reported in collisions (a check).
    pub backend_collision_vehicles: usize,
    /// `collision_vehicles` per observed vehicle-hour.
    pub collisions_per_veh_h: f64,
    /// Logged encounters (min TTC < 3 s, PET < 2 s or collision) involving a path-A vehicle.
    pub encounters: usize,
    /// Of those, encounters with min TTC < 1.5 s; and per observed vehicle-hour.
    pub ttc_below_1_5_s: usize,
    pub ttc_below_1_5_per_veh_h: f64,
    pub min_ttc_s: Option<f64>,
    /// Smallest PET of the conflict encounters, and how many are below 1 s.
    pub min_pet_s: Option<f64>,
    pub pet_below_1_s: usize,
    /// Mean time loss over the observed stretch of the path-A vehicles, and of every
    /// vehicle following a path, unfinished trips included, seconds.
    pub mean_time_loss_s: Option<f64>,
    pub mean_time_loss_all_s: Option<f64>,
    /// Vehicles still in the zone when the run ended (counted with their time so far).
    pub unfinished_vehicles: usize,
    pub go_decisions: u64,
    pub wait_decisions: u64,
}

impl ModeOutcome {
    /// The outcome of a run from its safety summary; `backend_collision_vehicles` is
    /// the simulator's own count among the zone's vehicles.
    pub fn from_ssm(mode: &str, s: &SsmSummary, backend_collision_vehicles: usize) -> ModeOutcome {
        let per_h = |n: usize| if s.vehicle_hours > 0.0 { n as f64 / s.vehicle_hours } else { 0.0 };
        ModeOutcome {
            mode: mode.into(),
            controller: String::new(),
            path_a_vehicles: s.path_a_vehicles,
            controlled_vehicles: 0,
            vehicles: s.vehicles,
            vehicle_hours: s.vehicle_hours,
            collision_vehicles: s.collision_vehicles,
            backend_collision_vehicles,
            collisions_per_veh_h: per_h(s.collision_vehicles),
            encounters: s.encounters,
            ttc_below_1_5_s: s.ttc_below_1_5_s,
            ttc_below_1_5_per_veh_h: per_h(s.ttc_below_1_5_s),
            min_ttc_s: s.min_ttc_s,
            min_pet_s: s.min_pet_s,
            pet_below_1_s: s.pet_below_1_s,
            mean_time_loss_s: s.mean_time_loss_a_s,
            mean_time_loss_all_s: s.mean_time_loss_all_s,
            unfinished_vehicles: s.unfinished_vehicles,
            go_decisions: 0,
            wait_decisions: 0,
        }
    }
}
