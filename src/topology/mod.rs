//! Road topologies: each file turns a topology's parameters (plus the domain's
//! intersect angle, path length, speed limit and rule: [`TopologyParams`]) into a plain network
//! ([`PlainNet`]: nodes, edges, routes and the two interacting reference paths) that
//! `netgen` writes as SUMO plain XML. Adding a topology is one new file implementing
//! [`Topology`] and one variant of [`TopologySpec`].
//!
//! **Intersect angle**, as built and as measured (`netxml`): the angle between
//! the two paths' headings where they enter the conflict junction, i.e. between the
//! final segments of their approach lanes. On a crossing this equals the crossing
//! angle; on a merge and a roundabout entry (where SUMO's internal lanes bend so that
//! the paths join tangentially) it is the angle at which the approaches meet.
mod crossing;
mod merge;
mod roundabout;
pub use roundabout::{ring_routes, RingRoute};
mod rule;

pub use crossing::CrossingSpec;
pub use merge::MergeSpec;
pub use roundabout::RoundaboutSpec;
pub use rule::Rule;

use crate::math::Polyline;
use crate::validate::FieldError;
use serde::{Deserialize, Serialize};

/// A junction of the plain network.
#[derive(Debug, Clone)]
pub struct PlainNode {
    pub id: String,
    pub x: f64,
    pub y: f64,
    /// SUMO node type (`priority`, `priority_stop`, `allway_stop`, `zipper`, ...).
    pub kind: &'static str,
}

/// A road of the plain network.
#[derive(Debug, Clone)]
pub struct PlainEdge {
    pub id: String,
    pub from: String,
    pub to: String,
    pub lanes: u32,
    pub speed_mps: f64,
    pub priority: i32,
    /// Geometry from `from` to `to` (both endpoints included), if not straight.
    pub shape: Option<Polyline>,
}

/// A route and its share of its origin's demand.
#[derive(Debug, Clone)]
pub struct RouteDef {
    pub id: String,
    /// Approach the route starts on (one Poisson stream of `veh_per_hour` per origin).
    pub origin: String,
    pub edges: Vec<String>,
    pub share: f64,
}

/// A plain network and the two interacting paths.
#[derive(Debug, Clone)]
pub struct PlainNet {
    pub nodes: Vec<PlainNode>,
    pub edges: Vec<PlainEdge>,
    /// Roundabouts: (ring node ids, ring edge ids).
    pub roundabouts: Vec<(Vec<String>, Vec<String>)>,
    pub routes: Vec<RouteDef>,
    /// The junction where the two paths conflict.
    pub conflict_node: String,
    /// Edges of reference path A (the lower-priority approach), upstream first; the
    /// path passes `conflict_node` between two consecutive edges.
    pub path_a: Vec<String>,
    /// Edges of reference path B (the higher-priority approach).
    pub path_b: Vec<String>,
}

/// The road parameters of a domain that a topology builds from (the rest of a
/// `scenario::Domain`, drivers, demand rates, durations, is none of its business).
#[derive(Debug, Clone, PartialEq)]
pub struct TopologyParams {
    /// Angle between the two paths where they meet, degrees (module doc).
    pub intersect_angle_deg: f64,
    /// Length of each reference path's approach, metres.
    pub path_length_m: f64,
    /// Speed limit on every road, m/s.
    pub speed_limit_mps: f64,
    /// Right-of-way rule at the conflict junction.
    pub rule: Rule,
    /// `demand.turn_shares` of the scenario file, if given.
    pub turn_shares: Option<Vec<f64>>,
}

/// What every topology provides.
pub trait Topology {
    /// Names of the turns a `demand.turn_shares` entry refers to, in order.
    fn turn_names(&self) -> Vec<String>;
    /// Rejects parameters this topology cannot build, naming the field.
    fn validate(&self, intersect_angle_deg: f64, path_length_m: f64, rule: Rule) -> Result<(), FieldError>;
    /// Builds the plain network of a validated domain's road parameters.
    fn build(&self, d: &TopologyParams) -> PlainNet;
}

/// `[domain.topology]`, selected by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TopologySpec {
    Roundabout(RoundaboutSpec),
    Merge(MergeSpec),
    Crossing(CrossingSpec),
}

impl TopologySpec {
    pub fn get(&self) -> &dyn Topology {
        match self {
            TopologySpec::Roundabout(t) => t,
            TopologySpec::Merge(t) => t,
            TopologySpec::Crossing(t) => t,
        }
    }
    pub fn kind(&self) -> &'static str {
        match self {
            TopologySpec::Roundabout(_) => "roundabout",
            TopologySpec::Merge(_) => "merge",
            TopologySpec::Crossing(_) => "crossing",
        }
    }
    pub fn n_turns(&self) -> usize {
        self.get().turn_names().len()
    }
    pub fn turn_names(&self) -> Vec<String> {
        self.get().turn_names()
    }
    pub fn validate(&self, angle: f64, len: f64, rule: Rule) -> Result<(), FieldError> {
        self.get().validate(angle, len, rule)
    }
    pub fn build(&self, d: &TopologyParams) -> PlainNet {
        self.get().build(d)
    }
}

/// Turn shares of a domain, or `default` if the file gives none.
pub(crate) fn shares(d: &TopologyParams, default: Vec<f64>) -> Vec<f64> {
    d.turn_shares.clone().unwrap_or(default)
}

/// Rejects a rule the topology cannot implement.
pub(crate) fn rule_not_allowed(rule: Rule, topo: &str, why: &str) -> FieldError {
    FieldError::new("rule", format!("{rule:?} cannot be built on a {topo} ({why})").to_lowercase())
}

pub(crate) fn node(id: impl Into<String>, p: crate::math::Vec2, kind: &'static str) -> PlainNode {
    PlainNode { id: id.into(), x: round_cm(p.x), y: round_cm(p.y), kind }
}

/// Coordinates are rounded to 1 cm so that files are stable across platforms.
pub(crate) fn round_cm(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}
