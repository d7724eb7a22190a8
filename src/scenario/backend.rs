//! What each simulator backend can express of a scenario: checked once, while the
//! scenario is validated, so a run never starts on fields its backend would ignore.
use super::DriverPopulation;
use crate::topology::{Rule, TopologySpec};
use crate::validate::FieldError;

/// Driver parameters the highway-env backend maps onto its vehicle model (the table in
/// the README); every other parameter is rejected for highway-env domains.
pub const MAPPED_PARAMS: &[&str] = &[
    "sigma", "tau", "accel", "decel", "speedFactor", "speedDev", "minGap", "impatience", "jmTimegapMinor", "jmIgnoreFoeProb",
    "jmIgnoreFoeSpeed", "jmStopSignWait", "lcCooperative", "lcAssertive",
];

/// Rejects, for a highway-env domain, what the backend cannot express: rules other
/// than yield and stop (no all-way stop, zipper or priority-to-the-right logic in
/// highway-env), multi-lane roads, a roundabout's `path_b_leg` (its path B always starts
/// two legs upstream), and driver parameters without an IDM/MOBIL
/// counterpart (lateral sublane parameters among them: highway-env vehicles track
/// the lane centre).
pub fn check_expressible(t: &TopologySpec, rule: Rule, drivers: &DriverPopulation) -> Result<(), FieldError> {
    if !matches!(rule, Rule::Yield | Rule::Stop) {
        return Err(FieldError::new(
            "rule",
            format!("{rule:?} cannot be expressed by the highway-env backend (it implements yield and stop signs on the minor approach; use backend = \"sumo\")").to_lowercase(),
        ));
    }
    let lanes = match t {
        TopologySpec::Roundabout(r) => ("topology.lanes", r.lanes),
        TopologySpec::Crossing(c) => ("topology.lanes", c.lanes),
        TopologySpec::Merge(m) => ("topology.lanes_before", m.lanes_before.max(m.lanes_after)),
    };
    if lanes.1 != 1 {
        return Err(FieldError::new(lanes.0, format!("the highway-env backend builds single-lane roads, got {}", lanes.1)));
    }
    if let TopologySpec::Roundabout(r) = t {
        if let Some(k) = r.path_b_leg {
            return Err(FieldError::new(
                "topology.path_b_leg",
                format!("the highway-env backend starts path B two legs upstream of the conflict leg, got path_b_leg = {k} (use backend = \"sumo\", or leave path_b_leg out)"),
            ));
        }
    }
    for k in drivers.params.keys() {
        if !MAPPED_PARAMS.contains(&k.as_str()) {
            return Err(FieldError::new(
                format!("drivers.{k}"),
                format!("has no counterpart in highway-env's IDM/MOBIL vehicles (the backend maps: {})", MAPPED_PARAMS.join(", ")),
            ));
        }
    }
    Ok(())
}
