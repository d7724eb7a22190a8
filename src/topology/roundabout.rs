//! A single-lane (or multi-lane) roundabout, driven counter-clockwise. Legs sit at the
//! given positions around the ring (degrees counter-clockwise from east). Every leg
//! has an entry and an exit at its ring junction; the interacting leg's entry meets the
//! ring at the domain's intersect angle (the angle between the entry's heading and the
//! ring's heading there: 90 = radial, small = tangential, over 90 = against the flow).
//! Path A enters from the interacting leg; path B circulates on the ring through that
//! leg's junction (from two legs upstream; or, with `path_b_leg`, from that leg's entry:
//! a twin measured from a map, whose path B enters the ring where the recorded one
//! does, `calibrate`). Ring edges run straight along the ring's tangent for a few metres at
//! both ends, so that the ring's heading at the junction is exactly its tangent.
use super::{node, round_cm, rule_not_allowed, PlainEdge, PlainNet, RouteDef, Topology};
use crate::math::{dir_deg, Vec2};
use super::{Rule, TopologyParams};
use crate::validate::{check_range, FieldError};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoundaboutSpec {
    /// Ring radius (centreline), metres.
    pub radius_m: f64,
    /// Positions of the legs around the ring, degrees counter-clockwise from east.
    pub legs_deg: Vec<f64>,
    /// Index into `legs_deg` of the leg whose entry is path A (default 0).
    #[serde(default)]
    pub conflict_leg: usize,
    /// Length of the other legs (and of every exit), metres.
    pub approach_length_m: f64,
    /// Lanes on the ring and on every leg (default 1).
    #[serde(default = "one")]
    pub lanes: u32,
    /// Index into `legs_deg` of the leg whose entry path B starts on (it then enters
    /// the ring there and circulates to the conflict leg); default: path B is the two
    /// ring edges upstream of the conflict leg. SUMO only (highway-env's road keeps
    /// the default path B).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_b_leg: Option<usize>,
}

fn one() -> u32 {
    1
}

/// Straight run along the tangent at each end of a ring edge, metres.
fn tangent_run(radius: f64, gap_deg: f64) -> f64 {
    (radius * gap_deg.to_radians() / 5.0).min(8.0)
}

impl RoundaboutSpec {
    /// Legs sorted counter-clockwise, with the conflict leg's index in that order.
    fn sorted_legs(&self) -> (Vec<f64>, usize) {
        let conflict = self.legs_deg[self.conflict_leg].rem_euclid(360.0);
        let mut legs: Vec<f64> = self.legs_deg.iter().map(|a| a.rem_euclid(360.0)).collect();
        legs.sort_by(|a, b| a.total_cmp(b));
        let c = legs.iter().position(|&a| a == conflict).unwrap();
        (legs, c)
    }
}

impl RoundaboutSpec {
    /// The position of leg `k` (an index into `legs_deg`) in counter-clockwise order.
    fn sorted_index(&self, k: usize) -> usize {
        let a = self.legs_deg[k].rem_euclid(360.0);
        self.sorted_legs().0.iter().position(|&x| x == a).unwrap()
    }
}

impl Topology for RoundaboutSpec {
    fn turn_names(&self) -> Vec<String> {
        (1..self.legs_deg.len()).map(|k| format!("exit{k}")).collect()
    }

    fn validate(&self, angle: f64, len: f64, rule: Rule) -> Result<(), FieldError> {
        check_range("topology.radius_m", self.radius_m, 8.0, 200.0)?;
        check_range("topology.approach_length_m", self.approach_length_m, 20.0, 2000.0)?;
        if !(3..=8).contains(&self.legs_deg.len()) {
            return Err(FieldError::new("topology.legs_deg", format!("needs 3 to 8 legs, got {}", self.legs_deg.len())));
        }
        if let Some(a) = self.legs_deg.iter().find(|a| !a.is_finite()) {
            return Err(FieldError::new("topology.legs_deg", format!("must be finite angles in degrees, got {a}")));
        }
        if self.conflict_leg >= self.legs_deg.len() {
            return Err(FieldError::new("topology.conflict_leg", format!("must index legs_deg (0..{}), got {}", self.legs_deg.len(), self.conflict_leg)));
        }
        if !(1..=2).contains(&self.lanes) {
            return Err(FieldError::new("topology.lanes", format!("must be 1 or 2, got {}", self.lanes)));
        }
        if let Some(k) = self.path_b_leg {
            if k >= self.legs_deg.len() || k == self.conflict_leg {
                return Err(FieldError::new("topology.path_b_leg", format!("must index legs_deg (0..{}) and differ from conflict_leg {}, got {k}", self.legs_deg.len(), self.conflict_leg)));
            }
        }
        let (legs, _) = self.sorted_legs();
        for i in 0..legs.len() {
            let gap = (legs[(i + 1) % legs.len()] - legs[i]).rem_euclid(360.0);
            // Ring edges shorter than ~12 m leave no room between junctions.
            if gap * self.radius_m * std::f64::consts::PI / 180.0 < 12.0 || gap == 0.0 {
                return Err(FieldError::new(
                    "topology.legs_deg",
                    format!("legs at {} and {} degrees are too close on a ring of radius {} m", legs[i], legs[(i + 1) % legs.len()], self.radius_m),
                ));
            }
        }
        check_range("paths.intersect_angle_deg", angle, 10.0, 160.0).map_err(|e| FieldError {
            msg: format!("{} (a roundabout entry meets the ring at 10 to 160 degrees)", e.msg),
            ..e
        })?;
        let _ = len;
        match rule {
            Rule::Yield | Rule::Stop | Rule::AllwayStop => Ok(()),
            Rule::Zipper => Err(rule_not_allowed(rule, "roundabout", "zipper merging needs a merge")),
            Rule::Priority => Err(rule_not_allowed(rule, "roundabout", "with priority to the right circulating traffic would yield to entering traffic")),
        }
    }

    fn build(&self, d: &TopologyParams) -> PlainNet {
        let (legs, c) = self.sorted_legs();
        let n = legs.len();
        let r = self.radius_m;
        let v = d.speed_limit_mps;
        let kind = d.rule.sumo_node_type();
        let mut nodes = Vec::new();
        let mut edges = Vec::new();
        let ring_node = |i: usize| format!("r{i}");
        for (i, &a) in legs.iter().enumerate() {
            let p = r * dir_deg(a);
            nodes.push(node(ring_node(i), p, kind));
            let outward = dir_deg(a);
            // Exit: radial, outward; on a skewed conflict leg it turns away from the
            // entry (at least 60 degrees between the two roads) so that they never cross.
            let exit_dir = if i == c && (d.intersect_angle_deg - 90.0).abs() > 1e-9 {
                let sep = (d.intersect_angle_deg - 90.0).abs();
                let turn = (60.0 - sep).max(0.0);
                let sign = if d.intersect_angle_deg < 90.0 { 1.0 } else { -1.0 };
                dir_deg(a + sign * turn)
            } else {
                outward
            };
            nodes.push(node(format!("x{i}"), p + self.approach_length_m * exit_dir, "priority"));
            edges.push(PlainEdge { id: format!("out{i}"), from: ring_node(i), to: format!("x{i}"), lanes: self.lanes, speed_mps: v, priority: 1, shape: None });
            // Entry: radial except on the conflict leg.
            let tangent = dir_deg(a + 90.0);
            let inward = -outward;
            let (heading, len) = if i == c {
                let th = d.intersect_angle_deg.to_radians();
                (th.cos() * tangent + th.sin() * inward, d.path_length_m)
            } else {
                (inward, self.approach_length_m)
            };
            // An entry on the same line as its exit shares its outer node.
            if i == c && (d.intersect_angle_deg - 90.0).abs() > 1e-9 {
                nodes.push(node(format!("e{i}"), p - len * heading, "priority"));
                edges.push(PlainEdge { id: format!("in{i}"), from: format!("e{i}"), to: ring_node(i), lanes: self.lanes, speed_mps: v, priority: 1, shape: None });
            } else {
                let _ = len;
                edges.push(PlainEdge { id: format!("in{i}"), from: format!("x{i}"), to: ring_node(i), lanes: self.lanes, speed_mps: v, priority: 1, shape: None });
            }
        }
        // Ring edges i -> i+1 (counter-clockwise).
        for i in 0..n {
            let a0 = legs[i];
            let mut a1 = legs[(i + 1) % n];
            if a1 <= a0 {
                a1 += 360.0;
            }
            let gap = a1 - a0;
            let run = tangent_run(r, gap);
            let p0 = r * dir_deg(a0);
            let p1 = r * dir_deg(a1);
            let mut shape = vec![p0, p0 + run * dir_deg(a0 + 90.0)];
            // Arc strictly between the tangent runs.
            let skip = (run / r).to_degrees();
            let steps = ((gap - 2.0 * skip) / 5.0).ceil().max(1.0) as usize;
            for k in 1..steps {
                let a = a0 + skip + (gap - 2.0 * skip) * k as f64 / steps as f64;
                shape.push(r * dir_deg(a));
            }
            shape.push(p1 - run * dir_deg(a1 + 90.0));
            shape.push(p1);
            let shape: Vec<Vec2> = shape.into_iter().map(|p| Vec2::new(round_cm(p.x), round_cm(p.y))).collect();
            edges.push(PlainEdge { id: format!("ring{i}"), from: ring_node(i), to: ring_node((i + 1) % n), lanes: self.lanes, speed_mps: v, priority: 2, shape: Some(shape) });
        }
        let routes = ring_routes(n, d.turn_shares.as_deref())
            .into_iter()
            .map(|t| {
                let mut e = vec![format!("in{}", t.entry)];
                e.extend(t.ring.iter().map(|j| format!("ring{j}")));
                e.push(format!("out{}", t.exit));
                RouteDef { id: t.id, origin: format!("leg{}", t.entry), edges: e, share: t.share }
            })
            .collect();
        let prev = |k: usize| (k + n - 1) % n;
        PlainNet {
            nodes,
            edges,
            roundabouts: vec![((0..n).map(ring_node).collect(), (0..n).map(|i| format!("ring{i}")).collect())],
            routes,
            conflict_node: ring_node(c),
            path_a: vec![format!("in{c}"), format!("ring{c}")],
            path_b: match self.path_b_leg {
                None => vec![format!("ring{}", prev(prev(c))), format!("ring{}", prev(c)), format!("ring{c}")],
                Some(k) => {
                    let k = self.sorted_index(k);
                    let mut e = vec![format!("in{k}")];
                    let mut j = k;
                    while j != c {
                        e.push(format!("ring{j}"));
                        j = (j + 1) % n;
                    }
                    e.push(format!("ring{c}"));
                    e
                }
            },
        }
    }
}

/// One route through a roundabout of `n` legs: from leg `entry` over the ring edges
/// `ring` (ring edge `j` runs from leg `j` to leg `j + 1`, counter-clockwise) to leg
/// `exit`, with its share of the entry's demand.
#[derive(Debug, Clone, PartialEq)]
pub struct RingRoute {
    /// `leg<entry>_exit<k>`: the k-th exit after the entry.
    pub id: String,
    pub entry: usize,
    pub exit: usize,
    pub ring: Vec<usize>,
    pub share: f64,
}

/// Every route of a roundabout of `n` legs: from each leg to each of the `n - 1` other
/// legs, the k-th exit taking share `shares[k - 1]` of the leg's demand (default: equal
/// shares); exits with share 0 get no route. Both backends (SUMO's net here and
/// highway-env's road in `netgen::hwy_road`) name their edges from these.
pub fn ring_routes(n: usize, shares: Option<&[f64]>) -> Vec<RingRoute> {
    let default = vec![1.0 / (n - 1) as f64; n - 1];
    let sh = shares.unwrap_or(&default);
    let mut routes = Vec::new();
    for entry in 0..n {
        for (k, &share) in sh.iter().enumerate() {
            if share <= 0.0 {
                continue;
            }
            let ring = (0..=k).map(|j| (entry + j) % n).collect();
            routes.push(RingRoute { id: format!("leg{entry}_exit{}", k + 1), entry, exit: (entry + k + 1) % n, ring, share });
        }
    }
    routes
}
