//! Two two-way roads crossing at one junction. The major road runs west-east; the
//! minor road crosses it at the domain's intersect angle (its heading, counter-clockwise
//! from east). Path A is the minor road straight through (northbound for 90 degrees),
//! path B the major road eastbound straight through.
use super::{node, rule_not_allowed, shares, PlainEdge, PlainNet, RouteDef, Topology};
use crate::math::dir_deg;
use super::{Rule, TopologyParams};
use crate::validate::{check_range, FieldError};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossingSpec {
    /// Lanes per direction on both roads (default 1).
    #[serde(default = "one")]
    pub lanes: u32,
    /// Length of the arms the paths leave on, metres (default 80).
    #[serde(default = "exit_len")]
    pub exit_length_m: f64,
}

fn one() -> u32 {
    1
}
fn exit_len() -> f64 {
    80.0
}

/// Arms in counter-clockwise order of their direction from the centre:
/// (name, heading of the road when driving *into* the junction).
fn arms(theta: f64) -> [(&'static str, f64); 4] {
    // w: from the west heading east (0); s: minor start side, heading theta;
    // e: from the east heading west (180); n: minor far side, heading theta+180.
    [("w", 0.0), ("s", theta), ("e", 180.0), ("n", theta + 180.0)]
}

impl Topology for CrossingSpec {
    fn turn_names(&self) -> Vec<String> {
        vec!["right".into(), "straight".into(), "left".into()]
    }

    fn validate(&self, angle: f64, _len: f64, rule: Rule) -> Result<(), FieldError> {
        check_range("paths.intersect_angle_deg", angle, 20.0, 160.0)
            .map_err(|e| FieldError { msg: format!("{} (a crossing needs the roads at least 20 degrees apart)", e.msg), ..e })?;
        if !(1..=3).contains(&self.lanes) {
            return Err(FieldError::new("topology.lanes", format!("must be in [1, 3], got {}", self.lanes)));
        }
        check_range("topology.exit_length_m", self.exit_length_m, 20.0, 5000.0)?;
        if rule == Rule::Zipper {
            return Err(rule_not_allowed(rule, "crossing", "a zipper needs two lanes merging into one: use a merge"));
        }
        Ok(())
    }

    fn build(&self, d: &TopologyParams) -> PlainNet {
        let theta = d.intersect_angle_deg;
        let len = d.path_length_m;
        let mut nodes = vec![node("c", crate::math::Vec2::zeros(), d.rule.sumo_node_type())];
        let mut edges = Vec::new();
        let arms = arms(theta);
        for (name, heading) in arms {
            // The arm's outer node lies behind the inbound heading.
            // Paths A and B enter on arms s and w (length = the domain's path length)
            // and leave on n and e.
            let arm_len = if name == "w" || name == "s" { len } else { self.exit_length_m };
            let outer = -arm_len * dir_deg(heading);
            nodes.push(node(name, outer, "priority"));
            let major = name == "w" || name == "e";
            let prio = if major { 2 } else { 1 };
            edges.push(PlainEdge { id: format!("{name}_in"), from: name.into(), to: "c".into(), lanes: self.lanes, speed_mps: d.speed_limit_mps, priority: prio, shape: None });
            edges.push(PlainEdge { id: format!("{name}_out"), from: "c".into(), to: name.into(), lanes: self.lanes, speed_mps: d.speed_limit_mps, priority: prio, shape: None });
        }
        // Turns from arm i: the arms in counter-clockwise order of position are
        // w(180°), s(theta+180°), e(0°), n(theta): right = next arm clockwise.
        let sh = shares(d, vec![0.15, 0.7, 0.15]);
        let mut routes = Vec::new();
        let names = ["w", "s", "e", "n"];
        // Position order counter-clockwise: w (west), s (south-ish), e (east), n (north-ish).
        for (i, from) in names.iter().enumerate() {
            let right = names[(i + 1) % 4];
            let straight = names[(i + 2) % 4];
            let left = names[(i + 3) % 4];
            for (k, to) in [right, straight, left].iter().enumerate() {
                if sh[k] > 0.0 {
                    routes.push(RouteDef {
                        id: format!("{from}_{to}"),
                        origin: (*from).into(),
                        edges: vec![format!("{from}_in"), format!("{to}_out")],
                        share: sh[k],
                    });
                }
            }
        }
        PlainNet {
            nodes,
            edges,
            roundabouts: vec![],
            routes,
            conflict_node: "c".into(),
            path_a: vec!["s_in".into(), "n_out".into()],
            path_b: vec!["w_in".into(), "e_out".into()],
        }
    }
}
