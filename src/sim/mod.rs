//! Simulators behind one trait. [`libsumo::Libsumo`] runs SUMO in-process through
//! libsumo embedded with pyo3 (one simulation per process: parallel domains run in
//! worker processes, see `simulate`). Python errors become [`SimError`]s here and never
//! leak further.
pub mod libsumo;

use crate::math::Vec2;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Env(#[from] crate::pyenv::EnvError),
    #[error("SUMO (libsumo) error in {call}: {msg}")]
    Python { call: String, msg: String },
    #[error("simulation not started")]
    NotStarted,
}

/// What extraction reads of one vehicle at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleState {
    pub id: String,
    /// Index of the lane (in the list passed to `vehicles_on_lanes`) the vehicle is on.
    pub lane: usize,
    pub pos: Vec2,
    pub speed_mps: f64,
}

/// A microscopic simulator stepped by the caller.
pub trait Simulator {
    /// Loads a sumocfg (extra command-line options appended) and prepares to step.
    fn start(&mut self, cfg: &Path, extra: &[String]) -> Result<(), SimError>;
    /// Advances one step; returns the new simulation time, seconds.
    fn step(&mut self) -> Result<f64, SimError>;
    /// Appends the vehicles currently on each of `lanes` to `out`, skipping those whose
    /// position along the lane is below the lane's given minimum, metres.
    fn vehicles_on_lanes(&mut self, lanes: &[(String, f64)], out: &mut Vec<VehicleState>) -> Result<(), SimError>;
    /// The route id of a vehicle (read once per vehicle).
    fn route_id(&mut self, veh: &str) -> Result<String, SimError>;
    /// Vehicles still to come or on the road; 0 once the demand is exhausted.
    fn min_expected(&mut self) -> Result<i64, SimError>;
    /// Imposes a speed on a vehicle (m/s; negative hands control back to the model).
    fn set_speed(&mut self, veh: &str, v_mps: f64) -> Result<(), SimError>;
    /// Sets SUMO's speed mode bits of a vehicle (31 = default: regard right of way).
    fn set_speed_mode(&mut self, veh: &str, mode: i32) -> Result<(), SimError>;
    /// Vehicles involved in a collision during the last step.
    fn colliding_vehicles(&mut self) -> Result<Vec<String>, SimError>;
    /// Ends the simulation.
    fn close(&mut self) -> Result<(), SimError>;
}
