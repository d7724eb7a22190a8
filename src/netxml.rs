//! Reads a built `.net.xml` (lanes, connections, junctions) and measures what the
//! tests and `nets show` check: reference-path polylines through the internal lanes,
//! the conflict point, the intersect angle, speed limits and link states.
//! A leaf (it needs only `math`): `netgen` measures the nets it builds with it, the SUMO
//! adapter and the closed loop read reference paths from it.
use crate::math::{angle_between_deg, first_crossing, Vec2};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum NetError {
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    #[error("{0}: not valid XML: {1}")]
    Xml(String, roxmltree::Error),
    #[error("{file}: {msg}")]
    Bad { file: String, msg: String },
}

#[derive(Debug, Clone)]
pub struct Lane {
    pub id: String,
    pub edge: String,
    pub index: u32,
    pub speed_mps: f64,
    pub shape: Vec<Vec2>,
}

#[derive(Debug, Clone)]
pub struct Connection {
    pub from: String,
    pub to: String,
    pub from_lane: u32,
    pub to_lane: u32,
    pub via: Option<String>,
    pub state: String,
}

#[derive(Debug, Clone)]
pub struct EdgeInfo {
    pub from: Option<String>,
    pub to: Option<String>,
    pub internal: bool,
    pub lanes: Vec<String>,
    /// The edge's own geometry (`shape`, uncut, ending at its junctions), if not straight.
    pub shape: Option<Vec<Vec2>>,
}

/// The parts of a SUMO network this tool reads.
#[derive(Debug, Clone)]
pub struct Net {
    pub file: String,
    pub lanes: HashMap<String, Lane>,
    pub edges: HashMap<String, EdgeInfo>,
    pub connections: Vec<Connection>,
    pub junctions: HashMap<String, (String, Vec2)>,
}

/// A reference path measured on the built net.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RefPath {
    /// Edges, upstream first.
    pub edges: Vec<String>,
    /// Lanes in driving order, internal lanes included.
    pub lanes: Vec<String>,
    /// Arc length along the path at which each lane starts, metres.
    pub lane_offsets_m: Vec<f64>,
    /// Polyline in net coordinates, metres.
    pub polyline: Vec<[f64; 2]>,
    /// Arc length of the conflict point along this path, metres.
    pub conflict_s_m: f64,
    /// Heading of the path's incoming edge where it reaches the conflict junction
    /// (last segment of the edge geometry), degrees counter-clockwise from east.
    pub entry_heading_deg: f64,
    /// Link state (SUMO) of the path's link through the conflict junction.
    pub link_state: String,
    /// Speed limit of the path's approach lane, m/s.
    pub approach_speed_mps: f64,
}

impl RefPath {
    pub fn points(&self) -> Vec<Vec2> {
        self.polyline.iter().map(|p| Vec2::new(p[0], p[1])).collect()
    }
}

/// Conflict point and both paths.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Geometry {
    pub conflict_node: String,
    pub conflict_x_m: f64,
    pub conflict_y_m: f64,
    /// Whether the paths merge into a shared lane (else they cross).
    pub merging: bool,
    pub intersect_angle_deg: f64,
    pub path_a: RefPath,
    pub path_b: RefPath,
}

fn parse_shape(s: &str) -> Vec<Vec2> {
    s.split_whitespace()
        .filter_map(|p| {
            let mut it = p.split(',');
            Some(Vec2::new(it.next()?.parse().ok()?, it.next()?.parse().ok()?))
        })
        .collect()
}

impl Net {
    pub fn load(path: &Path) -> Result<Net, NetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| NetError::Io(file.clone(), e))?;
        let doc = roxmltree::Document::parse(&text).map_err(|e| NetError::Xml(file.clone(), e))?;
        let mut lanes = HashMap::new();
        let mut edges = HashMap::new();
        let mut connections = Vec::new();
        let mut junctions = HashMap::new();
        for n in doc.root_element().children().filter(|n| n.is_element()) {
            match n.tag_name().name() {
                "edge" => {
                    let id = n.attribute("id").unwrap_or_default().to_string();
                    let mut info = EdgeInfo {
                        from: n.attribute("from").map(str::to_string),
                        to: n.attribute("to").map(str::to_string),
                        internal: n.attribute("function") == Some("internal"),
                        lanes: vec![],
                        shape: n.attribute("shape").map(parse_shape),
                    };
                    for l in n.children().filter(|c| c.has_tag_name("lane")) {
                        let lid = l.attribute("id").unwrap_or_default().to_string();
                        info.lanes.push(lid.clone());
                        lanes.insert(
                            lid.clone(),
                            Lane {
                                id: lid,
                                edge: id.clone(),
                                index: l.attribute("index").and_then(|v| v.parse().ok()).unwrap_or(0),
                                speed_mps: l.attribute("speed").and_then(|v| v.parse().ok()).unwrap_or(0.0),
                                shape: parse_shape(l.attribute("shape").unwrap_or_default()),
                            },
                        );
                    }
                    edges.insert(id, info);
                }
                "connection" => connections.push(Connection {
                    from: n.attribute("from").unwrap_or_default().into(),
                    to: n.attribute("to").unwrap_or_default().into(),
                    from_lane: n.attribute("fromLane").and_then(|v| v.parse().ok()).unwrap_or(0),
                    to_lane: n.attribute("toLane").and_then(|v| v.parse().ok()).unwrap_or(0),
                    via: n.attribute("via").map(str::to_string),
                    state: n.attribute("state").unwrap_or_default().into(),
                }),
                "junction" => {
                    let id = n.attribute("id").unwrap_or_default().to_string();
                    let x = n.attribute("x").and_then(|v| v.parse().ok()).unwrap_or(0.0);
                    let y = n.attribute("y").and_then(|v| v.parse().ok()).unwrap_or(0.0);
                    junctions.insert(id, (n.attribute("type").unwrap_or_default().to_string(), Vec2::new(x, y)));
                }
                _ => {}
            }
        }
        Ok(Net { file, lanes, edges, connections, junctions })
    }

    fn bad(&self, msg: String) -> NetError {
        NetError::Bad { file: self.file.clone(), msg }
    }

    /// The lane sequence (internal lanes included) along `edges`, choosing at each step
    /// the lowest-index lane that connects onward.
    pub fn lane_sequence(&self, edges: &[String]) -> Result<(Vec<String>, Vec<String>), NetError> {
        let mut out = Vec::new();
        let mut states = Vec::new();
        let mut cur: Option<String> = None;
        for w in edges.windows(2) {
            let (from, to) = (&w[0], &w[1]);
            let cands: Vec<&Connection> = self
                .connections
                .iter()
                .filter(|c| &c.from == from && &c.to == to)
                .filter(|c| cur.as_ref().is_none_or(|l| self.lanes.get(l).is_some_and(|ln| ln.index == c.from_lane)))
                .collect();
            let c = cands
                .iter()
                .min_by_key(|c| (c.from_lane, c.to_lane))
                .ok_or_else(|| self.bad(format!("no connection from edge {from} to {to}")))?;
            let from_lane = format!("{from}_{}", c.from_lane);
            if cur.is_none() {
                out.push(from_lane.clone());
            }
            states.push(c.state.clone());
            // Follow the chain of internal lanes.
            let mut via = c.via.clone();
            while let Some(v) = via {
                let ln = self.lanes.get(&v).ok_or_else(|| self.bad(format!("internal lane {v} missing")))?;
                out.push(v.clone());
                via = self
                    .connections
                    .iter()
                    .find(|k| k.from == ln.edge && k.from_lane == ln.index)
                    .and_then(|k| k.via.clone().or_else(|| k.to.starts_with(':').then(|| format!("{}_{}", k.to, k.to_lane))));
            }
            let to_lane = format!("{to}_{}", c.to_lane);
            out.push(to_lane.clone());
            cur = Some(to_lane);
        }
        Ok((out, states))
    }

    /// Polyline and lane start offsets of a lane sequence (consecutive duplicate points dropped).
    pub fn polyline(&self, lanes: &[String]) -> (Vec<Vec2>, Vec<f64>) {
        let mut pts: Vec<Vec2> = Vec::new();
        let mut offsets = Vec::new();
        for l in lanes {
            let shape = &self.lanes[l].shape;
            let start_len = crate::math::polyline_length(&pts)
                + pts.last().zip(shape.first()).map(|(a, b)| (b - a).norm()).unwrap_or(0.0);
            offsets.push(start_len);
            for p in shape {
                if pts.last().is_none_or(|q: &Vec2| (q - p).norm() > 1e-6) {
                    pts.push(*p);
                }
            }
        }
        (pts, offsets)
    }

    /// Measures both reference paths and their conflict point.
    pub fn geometry(&self, conflict_node: &str, edges_a: &[String], edges_b: &[String]) -> Result<Geometry, NetError> {
        let (la, sa) = self.lane_sequence(edges_a)?;
        let (lb, sb) = self.lane_sequence(edges_b)?;
        let (pa, oa) = self.polyline(&la);
        let (pb, ob) = self.polyline(&lb);
        // The lane entering the conflict junction and the state of its link there.
        let entry = |edges: &[String], lanes: &[String], states: &[String]| -> Result<(usize, String, String), NetError> {
            let k = edges
                .iter()
                .position(|e| self.edges.get(e).and_then(|i| i.to.as_deref()) == Some(conflict_node))
                .ok_or_else(|| self.bad(format!("path {edges:?} does not pass junction {conflict_node}")))?;
            let lane = lanes
                .iter()
                .find(|l| self.lanes.get(*l).is_some_and(|x| x.edge == edges[k]))
                .cloned()
                .ok_or_else(|| self.bad(format!("no lane of edge {}", edges[k])))?;
            Ok((k, lane, states.get(k).cloned().unwrap_or_default()))
        };
        let (_, lane_a, state_a) = entry(edges_a, &la, &sa)?;
        let (_, lane_b, state_b) = entry(edges_b, &lb, &sb)?;
        // Heading of an edge where it reaches its junction: the last segment of its
        // geometry (uncut, unlike lane shapes, which netconvert trims at junctions).
        let heading = |lane: &str| -> f64 {
            let e = &self.edges[&self.lanes[lane].edge];
            let end = e.to.as_ref().and_then(|j| self.junctions.get(j)).map(|j| j.1);
            let d = match (&e.shape, end) {
                (Some(s), _) if s.len() >= 2 => s[s.len() - 1] - s[s.len() - 2],
                (_, Some(end)) => {
                    let start = e.from.as_ref().and_then(|j| self.junctions.get(j)).map(|j| j.1).unwrap_or(end);
                    end - start
                }
                _ => {
                    let s = &self.lanes[lane].shape;
                    s[s.len() - 1] - s[s.len() - 2]
                }
            };
            d.y.atan2(d.x).to_degrees()
        };
        let (ha, hb) = (heading(&lane_a), heading(&lane_b));
        let angle = angle_between_deg(crate::math::dir_deg(ha), crate::math::dir_deg(hb));
        // Conflict point: start of the first shared lane (merge), else the first crossing.
        let shared = la.iter().position(|l| lb.contains(l));
        let (point, ca, cb, merging) = if let Some(ia) = shared {
            // Merging paths converge tangentially: the conflict point is where they
            // meet, the first point of A within MEET_M of B (at the latest, the start
            // of the shared lane).
            let ib = lb.iter().position(|l| *l == la[ia]).unwrap();
            let found = crate::math::frenet::first_meeting(&pa, &pb, oa[ia], ob[ib] + 0.5, MEET_M).unwrap_or((self.lanes[&la[ia]].shape[0], oa[ia], ob[ib]));
            (found.0, found.1, found.2, true)
        } else {
            let (p, sa_, sb_) = first_crossing(&pa, &pb)
                .ok_or_else(|| self.bad(format!("reference paths {edges_a:?} and {edges_b:?} neither cross nor merge")))?;
            (p, sa_, sb_, false)
        };
        let mk = |edges: &[String], lanes: Vec<String>, offs: Vec<f64>, pts: &[Vec2], cs: f64, h: f64, st: String, entry_lane: &str| RefPath {
            edges: edges.to_vec(),
            lanes,
            lane_offsets_m: offs.iter().map(|v| r3(*v)).collect(),
            polyline: pts.iter().map(|p| [r3(p.x), r3(p.y)]).collect(),
            conflict_s_m: r3(cs),
            entry_heading_deg: r3(h),
            link_state: st,
            approach_speed_mps: self.lanes[entry_lane].speed_mps,
        };
        Ok(Geometry {
            conflict_node: conflict_node.to_string(),
            conflict_x_m: r3(point.x),
            conflict_y_m: r3(point.y),
            merging,
            intersect_angle_deg: r3(angle),
            path_a: mk(edges_a, la, oa, &pa, ca, ha, state_a, &lane_a),
            path_b: mk(edges_b, lb, ob, &pb, cb, hb, state_b, &lane_b),
        })
    }
}

/// Two merging paths meet where they come within this distance, metres.
pub const MEET_M: f64 = 0.5;

fn r3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}
