//! The simulator seam. Extraction and the closed loop speak the domain's language:
//! each step a [`Backend`] reports [`Observation`]s of the vehicles near the conflict
//! zone (which reference path their route follows, position, speed, heading, and
//! their Frenét `(s, d)` on each reference path whose lanes they are on), and the
//! reactive vehicle is driven through neutral control (take control, set a target
//! speed, release). Each backend translates: [`sumo::Sumo`] runs SUMO in-process
//! through libsumo ([`libsumo`]) and [`scripted::Scripted`] replays hand-written tracks
//! (SUMO-free tests of extraction). Python errors become [`SimError`]s here and never
//! leak further.
pub mod highway_env;
pub mod libsumo;
pub mod scripted;
pub mod sumo;

use crate::math::Vec2;
use serde::{Deserialize, Serialize};

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Env(#[from] crate::pyenv::EnvError),
    #[error("SUMO (libsumo) error in {call}: {msg}")]
    Python { call: String, msg: String },
    #[error("{backend}: {msg}")]
    Backend { backend: String, msg: String },
    #[error("simulation not started")]
    NotStarted,
}

/// The conflict area is the part of the road within this lateral distance of the
/// conflict point, metres: a vehicle whose centre passes within it (a car's body,
/// half-width about 0.9 m, then overlaps the disk of half a lane width, 1.6 m, around
/// the point) crosses the conflict point. A route crosses the conflict area when its
/// centre line passes within it; a vehicle on another lane of a multi-lane path
/// (|d| about a lane width) does not.
pub const CONFLICT_RADIUS_M: f64 = 2.5;

/// One of a domain's two reference paths: A is the lower-priority approach (minor
/// road, roundabout entry, merging ramp), B the other.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum PathId {
    A = 0,
    B = 1,
}

impl PathId {
    pub const BOTH: [PathId; 2] = [PathId::A, PathId::B];
}

/// Frenét coordinates on a reference path (sign convention in [`crate::math::frenet`]:
/// `s < 0` before the conflict point, `d > 0` to the left), metres.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct OnPath {
    pub s_m: f64,
    pub d_m: f64,
}

/// What a backend reports of one vehicle near the conflict zone at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub id: String,
    /// The reference path this vehicle's route follows through the conflict point
    /// (`None`: its route crosses neither, e.g. turning traffic or other approaches).
    pub route_path: Option<PathId>,
    /// Position in the domain's coordinates, metres.
    pub pos: Vec2,
    pub speed_mps: f64,
    /// Direction of travel, degrees counter-clockwise from east.
    pub heading_deg: f64,
    /// Vehicle length, metres (front bumper at `pos`, as in SUMO).
    pub length_m: f64,
    /// Frenét `(s, d)` on each reference path (indexed by [`PathId`]) whose lanes the
    /// vehicle is on now; `None` where it is not on that path's lanes.
    pub on_path: [Option<OnPath>; 2],
    /// For a vehicle whose route follows neither path but crosses the conflict area
    /// (turning traffic, the other approaches of a crossing): its Frenét `(s, d)` on
    /// its own route, with `s = 0` where the route passes closest to the conflict point.
    pub foe: Option<OnPath>,
}

/// Which simulator runs a domain (scenario field `backend`, default `"sumo"`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BackendKind {
    #[default]
    Sumo,
    HighwayEnv,
}

impl BackendKind {
    pub fn is_sumo(&self) -> bool {
        *self == BackendKind::Sumo
    }
    pub fn name(&self) -> &'static str {
        match self {
            BackendKind::Sumo => "sumo",
            BackendKind::HighwayEnv => "highway-env",
        }
    }
}

/// A microscopic simulator stepped by the caller, seen through the seam.
pub trait Backend {
    /// Short name for messages ("sumo", "highway-env", "scripted").
    fn name(&self) -> &'static str;
    /// Advances one step; returns the new simulation time, seconds.
    fn step(&mut self) -> Result<f64, SimError>;
    /// Appends the vehicles near the conflict zone at the current step to `out`: every
    /// vehicle on any lane of either reference path, or on a route that crosses the
    /// conflict area, from the observation distance upstream of the conflict point to
    /// just past it.
    fn observe(&mut self, out: &mut Vec<Observation>) -> Result<(), SimError>;
    /// Whether vehicles are still to come or on the road (false once the demand is
    /// exhausted).
    fn demand_left(&mut self) -> Result<bool, SimError>;
    /// Takes a vehicle out of its model's right-of-way logic: from now on it follows
    /// [`Backend::set_target_speed`] (still keeping its distance to the leader and its
    /// acceleration limits).
    fn take_control(&mut self, veh: &str) -> Result<(), SimError>;
    /// Target speed of a controlled vehicle, m/s; `None` lets its car-following model
    /// choose the speed (without right-of-way checks).
    fn set_target_speed(&mut self, veh: &str, v_mps: Option<f64>) -> Result<(), SimError>;
    /// Hands a controlled vehicle back to its model.
    fn release(&mut self, veh: &str) -> Result<(), SimError>;
    /// Vehicles involved in a collision during the last step.
    fn collisions(&mut self) -> Result<Vec<String>, SimError>;
    /// Ends the simulation.
    fn close(&mut self) -> Result<(), SimError>;
    /// Calls into the simulator's API so far (a cost measure for `perf sim`; 0 where
    /// the backend does not count them).
    fn api_calls(&self) -> u64 {
        0
    }
}
