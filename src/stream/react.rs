//! The reactive vehicle: in `--react` mode the front vehicle of path A (the
//! lower-priority approach) is taken out of its simulator's right-of-way logic at the
//! conflict junction and instead goes or waits according to the predictor's output for
//! its pair with the nearest approaching B vehicle (the seam's neutral control,
//! [`Backend::take_control`]). Also reads the safety and delay outputs (SSM device,
//! tripinfo) that compare the two modes.
use crate::extract::{Extractor, LivePair};
use crate::netxml::RefPath;
use crate::sim::{Backend, SimError};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::Path;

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

/// Safety and delay of one run (one mode).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct ModeOutcome {
    pub mode: String,
    /// Vehicles that drove on path A (the lower-priority approach).
    pub path_a_vehicles: usize,
    /// Of those, vehicles that were under the predictor's control (react mode).
    pub controlled_vehicles: usize,
    /// Distinct vehicles involved in collisions.
    pub collision_vehicles: usize,
    /// SSM encounters involving a path-A vehicle (TTC < 3 s or PET < 2 s logged).
    pub ssm_conflicts: usize,
    pub ttc_below_1_5_s: usize,
    pub min_ttc_s: Option<f64>,
    pub min_pet_s: Option<f64>,
    pub pet_below_1_s: usize,
    /// Mean time loss of the path-A vehicles (tripinfo), seconds.
    pub mean_time_loss_s: Option<f64>,
    pub go_decisions: u64,
    pub wait_decisions: u64,
}

/// Reads the SSM and tripinfo outputs for the path-A vehicles in `reactive`.
pub fn read_outcome(mode: &str, ssm: &Path, tripinfo: &Path, reactive: &HashSet<String>, collision_vehicles: usize) -> ModeOutcome {
    let mut o = ModeOutcome { mode: mode.into(), path_a_vehicles: reactive.len(), collision_vehicles, ..Default::default() };
    if let Ok(text) = std::fs::read_to_string(ssm) {
        if let Ok(doc) = roxmltree::Document::parse(&text) {
            for c in doc.descendants().filter(|n| n.has_tag_name("conflict")) {
                let ego = c.attribute("ego").unwrap_or_default();
                let foe = c.attribute("foe").unwrap_or_default();
                if !reactive.contains(ego) && !reactive.contains(foe) {
                    continue;
                }
                o.ssm_conflicts += 1;
                let val = |tag: &str| c.children().find(|n| n.has_tag_name(tag)).and_then(|n| n.attribute("value")).and_then(|v| v.parse::<f64>().ok());
                if let Some(ttc) = val("minTTC") {
                    o.min_ttc_s = Some(o.min_ttc_s.map_or(ttc, |m: f64| m.min(ttc)));
                    o.ttc_below_1_5_s += (ttc < 1.5) as usize;
                }
                if let Some(pet) = val("PET") {
                    o.min_pet_s = Some(o.min_pet_s.map_or(pet, |m: f64| m.min(pet)));
                    o.pet_below_1_s += (pet < 1.0) as usize;
                }
            }
        }
    }
    if let Ok(text) = std::fs::read_to_string(tripinfo) {
        if let Ok(doc) = roxmltree::Document::parse(&text) {
            let losses: Vec<f64> = doc
                .descendants()
                .filter(|n| n.has_tag_name("tripinfo") && n.attribute("id").is_some_and(|id| reactive.contains(id)))
                .filter_map(|n| n.attribute("timeLoss").and_then(|v| v.parse().ok()))
                .collect();
            if !losses.is_empty() {
                o.mean_time_loss_s = Some(losses.iter().sum::<f64>() / losses.len() as f64);
            }
        }
    }
    o
}
