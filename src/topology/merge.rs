//! A merge: a main road (west to east) and an on-ramp joining it from the right at the
//! domain's intersect angle, both ending at the merge junction, followed by one
//! downstream road. Path A is the ramp (the merging lane, lower priority; also for a
//! zipper, where both have equal priority), path B the main road. The merge (ramp)
//! and main approach lengths are the domain's path length.
use super::{node, rule_not_allowed, PlainEdge, PlainNet, RouteDef, Topology};
use crate::math::{dir_deg, Vec2};
use super::{Rule, TopologyParams};
use crate::validate::{check_range, FieldError};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MergeSpec {
    /// Lanes of the main road before the merge (default 1).
    #[serde(default = "one")]
    pub lanes_before: u32,
    /// Lanes after the merge (default 1); must be at most `lanes_before` so that the
    /// ramp's lane has to merge.
    #[serde(default = "one")]
    pub lanes_after: u32,
    /// Length of the road after the merge, metres (default 150).
    #[serde(default = "down")]
    pub downstream_length_m: f64,
}

fn one() -> u32 {
    1
}
fn down() -> f64 {
    150.0
}

impl Topology for MergeSpec {
    fn turn_names(&self) -> Vec<String> {
        vec!["through".into()]
    }

    fn validate(&self, angle: f64, _len: f64, rule: Rule) -> Result<(), FieldError> {
        check_range("paths.intersect_angle_deg", angle, 5.0, 60.0)
            .map_err(|e| FieldError { msg: format!("{} (a merge joins at 5 to 60 degrees; use a crossing for wider angles)", e.msg), ..e })?;
        if !(1..=3).contains(&self.lanes_before) {
            return Err(FieldError::new("topology.lanes_before", format!("must be in [1, 3], got {}", self.lanes_before)));
        }
        if self.lanes_after < 1 || self.lanes_after > self.lanes_before {
            return Err(FieldError::new(
                "topology.lanes_after",
                format!("must be in [1, lanes_before = {}] so that the ramp merges, got {}", self.lanes_before, self.lanes_after),
            ));
        }
        check_range("topology.downstream_length_m", self.downstream_length_m, 20.0, 2000.0)?;
        if rule == Rule::AllwayStop {
            return Err(rule_not_allowed(rule, "merge", "all-way stops are for crossings and roundabouts"));
        }
        Ok(())
    }

    fn build(&self, d: &TopologyParams) -> PlainNet {
        let len = d.path_length_m;
        let ramp_dir = dir_deg(d.intersect_angle_deg);
        let nodes = vec![
            node("j", Vec2::zeros(), d.rule.sumo_node_type()),
            node("main0", Vec2::new(-len, 0.0), "priority"),
            node("ramp0", -len * ramp_dir, "priority"),
            node("end", Vec2::new(self.downstream_length_m, 0.0), "priority"),
        ];
        let v = d.speed_limit_mps;
        let edges = vec![
            PlainEdge { id: "main_in".into(), from: "main0".into(), to: "j".into(), lanes: self.lanes_before, speed_mps: v, priority: 2, shape: None },
            PlainEdge { id: "ramp_in".into(), from: "ramp0".into(), to: "j".into(), lanes: 1, speed_mps: v, priority: 1, shape: None },
            PlainEdge { id: "main_out".into(), from: "j".into(), to: "end".into(), lanes: self.lanes_after, speed_mps: v, priority: 2, shape: None },
        ];
        let routes = vec![
            RouteDef { id: "main".into(), origin: "main".into(), edges: vec!["main_in".into(), "main_out".into()], share: 1.0 },
            RouteDef { id: "ramp".into(), origin: "ramp".into(), edges: vec!["ramp_in".into(), "main_out".into()], share: 1.0 },
        ];
        PlainNet {
            nodes,
            edges,
            roundabouts: vec![],
            routes,
            conflict_node: "j".into(),
            path_a: vec!["ramp_in".into(), "main_out".into()],
            path_b: vec!["main_in".into(), "main_out".into()],
        }
    }
}
