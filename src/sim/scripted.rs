//! A backend that replays hand-written tracks: SUMO-free tests of extraction (the
//! filters, the trigger and the labels, case by case) and of anything else that only
//! needs the seam.
//!
//! The scripted world has two straight reference paths crossing at the origin: path A
//! along the x axis (eastbound), path B along the y axis (northbound), so a vehicle at
//! `s` on A is at `(s, d)` and at `s` on B is at `(-d, s)`. Each [`ScriptTrack`] drives
//! one vehicle along one path with a speed profile; the control calls are recorded in
//! [`Scripted::log`] and a controlled vehicle's target speed replaces its profile.
use super::{Backend, Observation, OnPath, PathId, SimError};
use crate::math::Vec2;

/// One scripted vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptTrack {
    pub id: String,
    /// The path the vehicle drives on.
    pub path: PathId,
    /// The path its route follows (`None`: a vehicle on the path's lanes whose route
    /// turns off before the conflict point, i.e. no candidate).
    pub route_path: Option<PathId>,
    /// First step at which it is on the road (step 1 is the first `step()`).
    pub enter_step: u64,
    /// Its `s` at `enter_step`, metres.
    pub s0_m: f64,
    /// Lateral offset, metres.
    pub d_m: f64,
    /// Speed from `enter_step` on, one value per step (the last one repeats), m/s.
    pub speeds_mps: Vec<f64>,
    /// Steps (absolute) at which the backend does not report it (occlusion).
    pub hidden_steps: Vec<u64>,
    /// It leaves the road once past this `s`, metres.
    pub exit_s_m: f64,
    /// Its route crosses the conflict area but follows neither path (turning traffic):
    /// reported as a foe ([`Observation::foe`]), not on `path`'s lanes.
    pub foe: bool,
}

impl ScriptTrack {
    /// A vehicle on `path` (its route follows it) entering at `enter_step` at `s0_m`
    /// with constant speed `v_mps`, leaving 50 m past the conflict point.
    pub fn constant(id: &str, path: PathId, enter_step: u64, s0_m: f64, v_mps: f64) -> ScriptTrack {
        ScriptTrack { id: id.into(), path, route_path: Some(path), enter_step, s0_m, d_m: 0.0, speeds_mps: vec![v_mps], hidden_steps: Vec::new(), exit_s_m: 50.0, foe: false }
    }
}

/// A control call the scripted backend received: (step, vehicle, call).
#[derive(Debug, Clone, PartialEq)]
pub enum Control {
    Take,
    Target(Option<f64>),
    Release,
}

struct Live {
    track: ScriptTrack,
    s: f64,
    /// Steps driven since entering.
    k: usize,
    target: Option<Option<f64>>,
    done: bool,
}

/// The scripted backend.
pub struct Scripted {
    step_s: f64,
    step_no: u64,
    vehicles: Vec<Live>,
    /// Every control call, in order.
    pub log: Vec<(u64, String, Control)>,
}

impl Scripted {
    /// Replays `tracks` with steps of `step_s` seconds.
    pub fn new(step_s: f64, tracks: Vec<ScriptTrack>) -> Scripted {
        let vehicles = tracks.into_iter().map(|t| Live { s: t.s0_m, track: t, k: 0, target: None, done: false }).collect();
        Scripted { step_s, step_no: 0, vehicles, log: Vec::new() }
    }

    fn live_mut(&mut self, veh: &str) -> Result<&mut Live, SimError> {
        self.vehicles
            .iter_mut()
            .find(|v| v.track.id == veh && v.k > 0 && !v.done)
            .ok_or_else(|| SimError::Backend { backend: "scripted".into(), msg: format!("no vehicle {veh} on the road") })
    }
}

impl Backend for Scripted {
    fn name(&self) -> &'static str {
        "scripted"
    }

    fn step(&mut self) -> Result<f64, SimError> {
        self.step_no += 1;
        let dt = self.step_s;
        for v in self.vehicles.iter_mut().filter(|v| !v.done && self.step_no >= v.track.enter_step) {
            if v.k > 0 {
                let profile = v.track.speeds_mps[(v.k - 1).min(v.track.speeds_mps.len() - 1)];
                let speed = v.target.flatten().unwrap_or(profile);
                v.s += speed * dt;
            }
            v.k += 1;
            if v.s > v.track.exit_s_m {
                v.done = true;
            }
        }
        Ok(self.step_no as f64 * dt)
    }

    fn observe(&mut self, out: &mut Vec<Observation>) -> Result<(), SimError> {
        for v in self.vehicles.iter().filter(|v| v.k > 0 && !v.done && !v.track.hidden_steps.contains(&self.step_no)) {
            let t = &v.track;
            let speed = v.target.flatten().unwrap_or(t.speeds_mps[(v.k - 1).min(t.speeds_mps.len() - 1)]);
            let (pos, heading_deg) = match t.path {
                PathId::A => (Vec2::new(v.s, t.d_m), 0.0),
                PathId::B => (Vec2::new(-t.d_m, v.s), 90.0),
            };
            let here = Some(OnPath { s_m: v.s, d_m: t.d_m });
            let (mut on_path, mut foe) = ([None, None], None);
            if t.foe {
                foe = here;
            } else {
                on_path[t.path as usize] = here;
            }
            let route_path = if t.foe { None } else { t.route_path };
            out.push(Observation { id: t.id.clone(), route_path, pos, speed_mps: speed, heading_deg, length_m: 5.0, on_path, foe });
        }
        Ok(())
    }

    fn demand_left(&mut self) -> Result<bool, SimError> {
        Ok(self.vehicles.iter().any(|v| !v.done))
    }

    fn take_control(&mut self, veh: &str) -> Result<(), SimError> {
        let step = self.step_no;
        self.live_mut(veh)?.target = Some(None);
        self.log.push((step, veh.into(), Control::Take));
        Ok(())
    }

    fn set_target_speed(&mut self, veh: &str, v_mps: Option<f64>) -> Result<(), SimError> {
        let step = self.step_no;
        self.live_mut(veh)?.target = Some(v_mps);
        self.log.push((step, veh.into(), Control::Target(v_mps)));
        Ok(())
    }

    fn release(&mut self, veh: &str) -> Result<(), SimError> {
        let step = self.step_no;
        self.live_mut(veh)?.target = None;
        self.log.push((step, veh.into(), Control::Release));
        Ok(())
    }

    fn collisions(&mut self) -> Result<Vec<String>, SimError> {
        Ok(Vec::new())
    }

    fn close(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}
