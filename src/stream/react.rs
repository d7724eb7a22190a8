//! The reactive vehicle: in `--react` mode the front vehicle of path A (the
//! lower-priority approach) is taken out of its simulator's right-of-way logic at the
//! conflict junction and instead goes or waits according to the predictor's output for
//! its pair with the nearest approaching B vehicle (the seam's neutral control,
//! [`Backend::take_control`]). [`ModeOutcome`] holds the safety and delay of a run.
use crate::extract::{Extractor, LivePair};
use crate::netgen::netxml::RefPath;
use crate::sim::{Backend, SimError};
use serde::{Deserialize, Serialize};
use super::ssm::SsmSummary;
use std::collections::HashSet;

/// Controls path A's front vehicle.
pub struct Reactor {
    /// Frenét s of path A's stop line (entry of the conflict junction), metres (< 0).
    stop_s: f64,
    /// Deceleration used to bring a waiting vehicle to the stop line, m/s^2.
    decel: f64,
    controlled: Option<String>,
    /// Every path-A vehicle that was under the predictor's control.
    pub reactive: HashSet<String>,
    pub go_decisions: u64,
    pub wait_decisions: u64,
}

impl Reactor {
    pub fn new(path_a: &RefPath) -> Reactor {
        // The first internal lane of path A starts at the junction's entry.
        let entry = path_a
            .lanes
            .iter()
            .position(|l| l.starts_with(':'))
            .map(|i| path_a.lane_offsets_m[i])
            .unwrap_or(path_a.conflict_s_m);
        Reactor { stop_s: (entry - path_a.conflict_s_m).min(-0.5), decel: 3.0, controlled: None, reactive: HashSet::new(), go_decisions: 0, wait_decisions: 0 }
    }

    fn release(&mut self, sim: &mut dyn Backend, ex: &Extractor) -> Result<(), SimError> {
        if let Some(v) = self.controlled.take() {
            if ex.is_tracked(&v) {
                sim.release(&v)?;
            }
        }
        Ok(())
    }

    /// One step of control: `pairs` are this step's live pairs and `p_pass` the
    /// predictor's outputs for them.
    pub fn act(&mut self, sim: &mut dyn Backend, ex: &Extractor, pairs: &[LivePair], p_pass: &[f32]) -> Result<(), SimError> {
        let front = ex.path_a_vehicles().into_iter().find(|(_, s, _)| *s < 0.0);
        let Some((a, s, v)) = front else { return self.release(sim, ex) };
        if self.controlled.as_deref() != Some(a.as_str()) {
            self.release(sim, ex)?;
        }
        // The pair with the B vehicle nearest to the conflict point.
        let best = pairs
            .iter()
            .zip(p_pass)
            .filter(|(p, _)| p.a == a)
            .max_by(|x, y| x.0.window.last().unwrap().s_b_m.total_cmp(&y.0.window.last().unwrap().s_b_m));
        let Some((_, &p)) = best else { return self.release(sim, ex) };
        if self.controlled.is_none() {
            sim.take_control(&a)?;
            self.controlled = Some(a.clone());
            self.reactive.insert(a.clone());
        }
        if p >= 0.5 {
            self.go_decisions += 1;
            sim.set_target_speed(&a, None)?;
        } else {
            self.wait_decisions += 1;
            let gap = (self.stop_s - 1.0 - s).max(0.0);
            let v_stop = (2.0 * self.decel * gap).sqrt().min(v.max(0.0) + 0.5);
            sim.set_target_speed(&a, Some(v_stop))?;
        }
        Ok(())
    }
}

/// Safety and delay of one run (one mode), from the measures computed on the observed
/// tracks ([`super::ssm`], definitions there), the same for every backend.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct ModeOutcome {
    pub mode: String,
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
