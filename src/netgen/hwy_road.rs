//! The road of a highway-env domain, built from the same scenario fields as the SUMO
//! net: lanes as straight segments and circular arcs (highway-env's `StraightLane` and
//! `CircularLane`), connected by named nodes, with SUMO-like ids (`in0_0`, `ring2_0`;
//! lanes inside a junction start with `:` as SUMO's internal lanes do). Every road is
//! single-lane per direction, 4 m wide (highway-env's default), right-hand traffic.
//!
//! - **roundabout**: a counter-clockwise ring of the domain's radius; each leg has an
//!   entry and an exit joined to the ring by fillet arcs (radius [`FILLET_M`]) tangent
//!   to both, so vehicles merge and diverge smoothly. The conflict leg's entry line
//!   meets the ring at the intersect angle (measured between the entry's heading and
//!   the ring's tangent at the leg), as in `topology::roundabout`.
//! - **merge**: main road west to east, the ramp along the intersect angle joining it
//!   through an arc tangent to both.
//! - **crossing**: two two-way roads, connectors for every movement (straight lanes,
//!   turns as arcs tangent to both roads).
//!
//! Also derived here: which connector yields to which ([`YieldPoint`]: for every pair
//! of conflicting connectors, the lower-ranked one yields at its start, the stop line),
//! and the demand (one Poisson stream per route, the rates of SUMO's flows).
use crate::math::frenet::{first_meeting, FrenetPath};
use crate::math::{angle_between_deg, dir_deg, first_crossing, Vec2};
use crate::netxml::{Geometry, RefPath, MEET_M};
use crate::scenario::{Domain, Rule};
use crate::topology::TopologySpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Lane width, metres (highway-env's `AbstractLane.DEFAULT_WIDTH`).
pub const LANE_WIDTH_M: f64 = 4.0;
/// Radius of the arcs joining entries and exits to a roundabout ring, metres.
pub const FILLET_M: f64 = 10.0;
/// Lateral acceleration that limits the speed on curved connectors, m/s^2 (SUMO's
/// `--junctions.limit-turn-speed` default).
pub const TURN_LAT_ACC: f64 = 5.5;
/// How far upstream of a conflict point a yielding vehicle looks for foes, metres.
pub const FOE_LOOKAHEAD_M: f64 = 150.0;

/// A lane's centre line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LaneShape {
    Straight { start: [f64; 2], end: [f64; 2] },
    /// Arc around `center`; counter-clockwise when `end_rad > start_rad`.
    Arc { center: [f64; 2], radius_m: f64, start_rad: f64, end_rad: f64 },
}

impl LaneShape {
    pub fn length_m(&self) -> f64 {
        match self {
            LaneShape::Straight { start, end } => (v(*end) - v(*start)).norm(),
            LaneShape::Arc { radius_m, start_rad, end_rad, .. } => radius_m * (end_rad - start_rad).abs(),
        }
    }
    /// The centre line as a polyline (arcs sampled at most 1 m and 6 degrees apart).
    pub fn points(&self) -> Vec<Vec2> {
        match self {
            LaneShape::Straight { start, end } => vec![v(*start), v(*end)],
            LaneShape::Arc { center, radius_m, start_rad, end_rad } => {
                let sweep = (end_rad - start_rad).abs();
                let n = ((radius_m * sweep).ceil() as usize).max((sweep.to_degrees() / 6.0).ceil() as usize).max(2);
                (0..=n).map(|k| v(*center) + *radius_m * unit(start_rad + (end_rad - start_rad) * k as f64 / n as f64)).collect()
            }
        }
    }
}

/// One lane of the road (one lane per road: highway-env lane index `(from, to, 0)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lane {
    /// SUMO-style lane id (`<edge>_0`).
    pub id: String,
    pub edge: String,
    pub from: String,
    pub to: String,
    pub speed_mps: f64,
    pub shape: LaneShape,
}

/// A route (edges, upstream first) and its Poisson arrival rate, vehicles per second.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    pub id: String,
    pub edges: Vec<String>,
    pub rate_per_s: f64,
}

/// A foe stream of a conflict: a foe on lane `lane` at longitudinal position `s` is
/// `offset_m - s` metres from the conflict point; `via` is the foe connector it must
/// be routed through to be a foe at all.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Foe {
    pub lane: String,
    pub offset_m: f64,
    pub via: String,
}

/// One conflict of a yielding connector: the conflict point `at_m` metres along the
/// connector, and the foes that reach it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conflict {
    pub at_m: f64,
    pub foes: Vec<Foe>,
}

/// A connector whose vehicles give way at its start (the stop line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct YieldPoint {
    pub lane: String,
    /// `true`: a stop sign (come to a halt first); else a yield sign.
    pub stop: bool,
    pub conflicts: Vec<Conflict>,
}

/// The road and where the two reference paths run.
#[derive(Debug, Clone, PartialEq)]
pub struct Road {
    pub lanes: Vec<Lane>,
    pub routes: Vec<Route>,
    pub yields: Vec<YieldPoint>,
    pub conflict_node: String,
    /// Edges of path A (lower priority) and B, upstream first.
    pub path_a: Vec<String>,
    pub path_b: Vec<String>,
    /// Point whose direction on path B defines the measured intersect angle (the leg's
    /// ring point on a roundabout; the conflict point elsewhere).
    pub angle_ref: Vec2,
}

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}
fn a2(p: Vec2) -> [f64; 2] {
    [r6(p.x), r6(p.y)]
}
fn r6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}
fn unit(rad: f64) -> Vec2 {
    Vec2::new(rad.cos(), rad.sin())
}
fn right(h: Vec2) -> Vec2 {
    Vec2::new(h.y, -h.x)
}
fn left(h: Vec2) -> Vec2 {
    Vec2::new(-h.y, h.x)
}
fn ang(p: Vec2) -> f64 {
    p.y.atan2(p.x)
}
fn turn_speed(v_max: f64, radius: f64) -> f64 {
    v_max.min((TURN_LAT_ACC * radius).sqrt())
}

struct Builder {
    lanes: Vec<Lane>,
    v: f64,
}

impl Builder {
    fn add(&mut self, edge: &str, from: &str, to: &str, speed: f64, shape: LaneShape) {
        self.lanes.push(Lane { id: format!("{edge}_0"), edge: edge.into(), from: from.into(), to: to.into(), speed_mps: r6(speed), shape });
    }
    fn straight(&mut self, edge: &str, from: &str, to: &str, a: Vec2, b: Vec2) {
        let v = self.v;
        self.add(edge, from, to, v, LaneShape::Straight { start: a2(a), end: a2(b) });
    }
    /// An arc from phase `p0` to `p1` (signed sweep) around `c`; a connector's speed is
    /// limited by its curvature.
    fn arc(&mut self, edge: &str, from: &str, to: &str, c: Vec2, r: f64, p0: f64, p1: f64, limit: bool) {
        let s = if limit { turn_speed(self.v, r) } else { self.v };
        self.add(edge, from, to, s, LaneShape::Arc { center: a2(c), radius_m: r6(r), start_rad: r6(p0), end_rad: r6(p1) });
    }
    /// A connector from point `a` heading `ha` to point `b` heading `hb`: a straight lane
    /// if they are aligned, else a tangent arc plus straight stubs (nodes `from`, `to`,
    /// intermediate nodes `<edge>.k`).
    fn connect(&mut self, edge: &str, from: &str, to: &str, a: Vec2, ha: Vec2, b: Vec2, hb: Vec2) {
        let cross = ha.x * hb.y - ha.y * hb.x;
        if cross.abs() < 1e-6 {
            self.straight(edge, from, to, a, b);
            return;
        }
        // Intersection X of the two lines: a + t*ha = b - u*hb.
        let d = b - a;
        let t = (d.x * hb.y - d.y * hb.x) / cross;
        let u = (ha.x * d.y - ha.y * d.x) / cross;
        let x = a + t * ha;
        let k = t.min(u);
        if k <= 0.5 {
            self.straight(edge, from, to, a, b);
            return;
        }
        let phi = cross.atan2(ha.dot(&hb)); // signed turn, > 0 left
        let r = k / (phi.abs() / 2.0).tan();
        let (s0, s1) = (x - k * ha, x + k * hb);
        let n = if phi > 0.0 { left(ha) } else { right(ha) };
        let c = s0 + r * n;
        let p0 = ang(s0 - c);
        let p1 = p0 + phi;
        let mut nodes = vec![from.to_string()];
        let mut pieces: Vec<(Vec2, Vec2, bool)> = Vec::new(); // (start, end, is_arc)
        if (s0 - a).norm() > 0.05 {
            pieces.push((a, s0, false));
        }
        pieces.push((s0, s1, true));
        if (b - s1).norm() > 0.05 {
            pieces.push((s1, b, false));
        }
        for k in 1..pieces.len() {
            nodes.push(format!("{edge}.{k}"));
        }
        nodes.push(to.to_string());
        let n_p = pieces.len();
        for (i, (p, q, is_arc)) in pieces.into_iter().enumerate() {
            let e = if n_p == 1 { edge.to_string() } else { format!("{edge}.{i}") };
            if is_arc {
                self.arc(&e, &nodes[i], &nodes[i + 1], c, r, p0, p1, true);
            } else {
                let s = turn_speed(self.v, r);
                self.add(&e, &nodes[i], &nodes[i + 1], s, LaneShape::Straight { start: a2(p), end: a2(q) });
            }
        }
    }
}

/// The edges a connector from `edge` consists of (one, or `edge.0`, `edge.1`, ...).
fn connector_edges(lanes: &[Lane], edge: &str) -> Vec<String> {
    if lanes.iter().any(|l| l.edge == edge) {
        return vec![edge.to_string()];
    }
    let mut out = Vec::new();
    for i in 0.. {
        let e = format!("{edge}.{i}");
        if !lanes.iter().any(|l| l.edge == e) {
            break;
        }
        out.push(e);
    }
    out
}

/// Builds the road of a validated highway-env domain.
pub fn build(d: &Domain) -> Result<Road, String> {
    let mut road = match &d.topology {
        TopologySpec::Roundabout(t) => roundabout(d, t)?,
        TopologySpec::Merge(t) => merge(d, t),
        TopologySpec::Crossing(t) => crossing(d, t),
    };
    // Expand connector edge names into their pieces.
    let lanes = road.lanes.clone();
    let expand = |edges: &[String]| edges.iter().flat_map(|e| connector_edges(&lanes, e)).collect::<Vec<_>>();
    road.path_a = expand(&road.path_a);
    road.path_b = expand(&road.path_b);
    for r in &mut road.routes {
        r.edges = expand(&r.edges);
    }
    for e in road.path_a.iter().chain(&road.path_b).chain(road.routes.iter().flat_map(|r| &r.edges)) {
        if !lanes.iter().any(|l| &l.edge == e) {
            return Err(format!("internal: edge {e} not built"));
        }
    }
    Ok(road)
}

/// Entry (`exit = false`) or exit fillet between a counter-clockwise ring (centre 0,
/// radius `r`) and the line through `q` with direction `h` (the direction of travel):
/// (circle centre, line tangent point, ring tangent point).
fn ring_fillet(r: f64, q: Vec2, h: Vec2, exit: bool) -> Result<(Vec2, Vec2, Vec2), String> {
    let rf = FILLET_M;
    let m = q + rf * right(h);
    let b = m.dot(&h);
    let disc = b * b - (m.norm_squared() - (r + rf).powi(2));
    if disc < 0.0 {
        return Err("the leg's line does not reach the ring".into());
    }
    let s = if exit { -b + disc.sqrt() } else { -b - disc.sqrt() };
    let f = m + s * h;
    let on_line = q + s * h;
    let on_ring = f * (r / f.norm());
    Ok((f, on_line, on_ring))
}

/// A clockwise (right-turn) arc's phases from `p` to `q` around `c`.
fn cw_phases(c: Vec2, p: Vec2, q: Vec2) -> (f64, f64) {
    let p0 = ang(p - c);
    let mut p1 = ang(q - c);
    while p1 > p0 {
        p1 -= std::f64::consts::TAU;
    }
    while p1 < p0 - std::f64::consts::TAU {
        p1 += std::f64::consts::TAU;
    }
    (p0, p1)
}

fn roundabout(d: &Domain, t: &crate::topology::RoundaboutSpec) -> Result<Road, String> {
    let conflict = t.legs_deg[t.conflict_leg].rem_euclid(360.0);
    let mut legs: Vec<f64> = t.legs_deg.iter().map(|a| a.rem_euclid(360.0)).collect();
    legs.sort_by(|a, b| a.total_cmp(b));
    let c = legs.iter().position(|&a| a == conflict).unwrap();
    let n = legs.len();
    let r = t.radius_m;
    let mut b = Builder { lanes: Vec::new(), v: d.speed_limit_mps };
    let hw = LANE_WIDTH_M / 2.0;
    // Ring nodes: (angle, node id), diverge points `d{i}` and merge points `m{i}`.
    let mut ring_nodes: Vec<(f64, String, usize)> = Vec::new();
    // Per leg: where its entry crosses its exit movement (arc along the entry
    // connector, arc along the exit fillet + exit), if it does.
    let mut crossings: Vec<Option<(f64, f64)>> = Vec::new();
    for (i, &a) in legs.iter().enumerate() {
        let p = r * dir_deg(a);
        let outward = dir_deg(a);
        let tangent = dir_deg(a + 90.0);
        let skew = i == c && (d.intersect_angle_deg - 90.0).abs() > 1e-9;
        let (heading, len) = if i == c {
            let th = d.intersect_angle_deg.to_radians();
            ((th.cos() * tangent - th.sin() * outward).normalize(), d.path_length_m)
        } else {
            (-outward, t.approach_length_m)
        };
        // Exit direction as in topology::roundabout (turned away from a skewed entry).
        let exit_dir = if skew {
            let sep = (d.intersect_angle_deg - 90.0).abs();
            let turn = (60.0 - sep).max(0.0);
            let sign = if d.intersect_angle_deg < 90.0 { 1.0 } else { -1.0 };
            dir_deg(a + sign * turn)
        } else {
            outward
        };
        // Entry: the lane runs hw to the right of the leg's centre line through p (on
        // a skewed leg, entry and exit are separate roads through p: no offset, so
        // that they diverge from p and never cross).
        let off = if skew { 0.0 } else { hw };
        let q_in = p + off * right(heading);
        // Exit first: the entry's stop line must lie before any crossing with it.
        let q_out = p + off * right(exit_dir);
        let (fo, l1, t_out) = ring_fillet(r, q_out, exit_dir, true).map_err(|e| format!("leg {i} exit: {e}"))?;
        let (po0, po1) = cw_phases(fo, t_out, l1);
        b.arc(&format!(":r{i}_out"), &format!("d{i}"), &format!("o{i}"), fo, FILLET_M, po0, po1, true);
        b.straight(&format!("out{i}"), &format!("o{i}"), &format!("x{i}"), l1, q_out + t.approach_length_m * exit_dir);
        ring_nodes.push((ang(t_out), format!("d{i}"), i));
        let (f, l0, t_ring) = ring_fillet(r, q_in, heading, false).map_err(|e| format!("leg {i} entry: {e}"))?;
        let start = q_in - len * heading;
        let (p0, p1) = cw_phases(f, l0, t_ring);
        let fillet = LaneShape::Arc { center: a2(f), radius_m: FILLET_M, start_rad: p0, end_rad: p1 };
        // Where the entry (its last 60 m and the fillet) crosses the exit movement (the
        // exit fillet and the exit's first 30 m), if it does (a skewed entry can).
        let mut entry_line = vec![l0 - 60.0 * heading];
        entry_line.extend(fillet.points());
        let mut exit_line = LaneShape::Arc { center: a2(fo), radius_m: FILLET_M, start_rad: po0, end_rad: po1 }.points();
        exit_line.push(l1 + 30.0 * exit_dir);
        let crossing = crate::math::first_crossing(&entry_line, &exit_line);
        // The stop line: the fillet's start, or 6 m before the crossing (a straight
        // piece of the junction up to the fillet).
        let stop = match crossing {
            Some((_, sa, _)) if sa < 60.0 + 3.0 => l0 - (60.0 - sa + 6.0) * heading,
            _ => l0,
        };
        if (stop - start).dot(&heading) < 10.0 {
            return Err(format!("leg {i}: the entry is too short for its junction"));
        }
        b.straight(&format!("in{i}"), &format!("e{i}"), &format!("s{i}"), start, stop);
        if stop != l0 {
            b.straight(&format!(":r{i}_in.0"), &format!("s{i}"), &format!("s{i}.1"), stop, l0);
            b.arc(&format!(":r{i}_in.1"), &format!("s{i}.1"), &format!("m{i}"), f, FILLET_M, p0, p1, true);
        } else {
            b.arc(&format!(":r{i}_in"), &format!("s{i}"), &format!("m{i}"), f, FILLET_M, p0, p1, true);
        }
        ring_nodes.push((ang(t_ring), format!("m{i}"), i));
        crossings.push(crossing.map(|(_, sa, sb)| ((stop - l0).norm() + sa - 60.0, sb)));
    }
    // Ring pieces between consecutive nodes, counter-clockwise from each leg's diverge
    // point: d_i -> m_i is inside leg i's junction (`:r{i}_ring`), m_i -> d_{i+1} is
    // the ring edge `ring{i}`.
    for i in 0..n {
        let di = ring_nodes.iter().find(|x| x.1 == format!("d{i}")).unwrap().0;
        let mi = ring_nodes.iter().find(|x| x.1 == format!("m{i}")).unwrap().0;
        let dn = ring_nodes.iter().find(|x| x.1 == format!("d{}", (i + 1) % n)).unwrap().0;
        let span = |a0: f64, a1: f64| (a1 - a0).rem_euclid(std::f64::consts::TAU);
        let (s1, s2) = (span(di, mi), span(mi, dn));
        if s1 < 0.01 || s2 < 0.5 / r || (s1 + s2 - span(di, dn)).abs() > 1e-6 {
            return Err(format!("legs too close on the ring: leg {i}'s entry and the next leg's exit overlap (radius {r} m)"));
        }
        b.arc(&format!(":r{i}_ring"), &format!("d{i}"), &format!("m{i}"), Vec2::zeros(), r, di, di + s1, false);
        b.arc(&format!("ring{i}"), &format!("m{i}"), &format!("d{}", (i + 1) % n), Vec2::zeros(), r, mi, mi + s2, false);
    }
    // The roundabout's routes (topology::roundabout), with highway-env's connector
    // lanes between the ring edges.
    let routes = crate::topology::ring_routes(n, d.demand.turn_shares.as_deref())
        .into_iter()
        .map(|t| {
            let mut e = vec![format!("in{}", t.entry), format!(":r{}_in", t.entry)];
            for (k, leg) in t.ring.iter().enumerate() {
                if k > 0 {
                    e.push(format!(":r{leg}_ring"));
                }
                e.push(format!("ring{leg}"));
            }
            e.push(format!(":r{}_out", t.exit));
            e.push(format!("out{}", t.exit));
            Route { id: t.id, edges: e, rate_per_s: d.demand.veh_per_hour * t.share / 3600.0 }
        })
        .collect::<Vec<_>>();
    let prev = |k: usize| (k + n - 1) % n;
    let lanes = b.lanes;
    let sign = d.rule == Rule::Stop;
    let yields = (0..n)
        .map(|i| {
            // Entry i merges at m_i with ring traffic coming through `:r{i}_ring`, and
            // may cross the traffic leaving at its own leg.
            let conn: Vec<&Lane> = connector_edges(&lanes, &format!(":r{i}_in")).iter().map(|e| lane_of(&lanes, e)).collect();
            let conn_len: f64 = conn.iter().map(|l| l.shape.length_m()).sum();
            let mut own: Vec<String> = conn.iter().map(|l| l.id.clone()).collect();
            own.push(format!("in{i}_0"));
            let ring = lane_of(&lanes, &format!(":r{i}_ring"));
            let foes = upstream_foes(&lanes, &ring.id, ring.shape.length_m(), &ring.id, &own);
            let mut conflicts = vec![Conflict { at_m: r6(conn_len), foes }];
            if let Some((at, on_exit)) = crossings[i] {
                let fil = lane_of(&lanes, &format!(":r{i}_out"));
                let fl = fil.shape.length_m();
                let (lane, off) = if on_exit <= fl { (fil.id.clone(), on_exit) } else { (format!("out{i}_0"), on_exit - fl) };
                conflicts.push(Conflict { at_m: r6(at.max(0.0)), foes: upstream_foes(&lanes, &lane, off, &fil.id, &own) });
            }
            YieldPoint { lane: conn[0].id.clone(), stop: sign, conflicts }
        })
        .collect();
    Ok(Road {
        lanes,
        routes,
        yields,
        conflict_node: format!("r{c}"),
        path_a: vec![format!("in{c}"), format!(":r{c}_in"), format!("ring{c}")],
        path_b: vec![format!("ring{}", prev(prev(c))), format!(":r{}_ring", prev(c)), format!("ring{}", prev(c)), format!(":r{c}_ring"), format!("ring{c}")],
        angle_ref: r * dir_deg(legs[c]),
    })
}

fn lane_of<'a>(lanes: &'a [Lane], edge: &str) -> &'a Lane {
    lanes.iter().find(|l| l.edge == edge).unwrap_or_else(|| panic!("lane {edge}"))
}

/// Foes of a conflict `offset_m` metres along lane `start` (whose vehicles are foes if
/// routed through `via`): that lane and every lane upstream of it within
/// [`FOE_LOOKAHEAD_M`], except `exclude` (the yielding vehicle's own lanes).
fn upstream_foes(lanes: &[Lane], start: &str, offset_m: f64, via: &str, exclude: &[String]) -> Vec<Foe> {
    let mut out = vec![Foe { lane: start.into(), offset_m: r6(offset_m), via: via.into() }];
    let mut frontier = vec![(start.to_string(), offset_m)];
    while let Some((id, off)) = frontier.pop() {
        let l = lanes.iter().find(|l| l.id == id).unwrap();
        for p in lanes.iter().filter(|p| p.to == l.from) {
            if exclude.contains(&p.id) || out.iter().any(|f| f.lane == p.id) {
                continue;
            }
            let o = off + p.shape.length_m();
            out.push(Foe { lane: p.id.clone(), offset_m: r6(o), via: via.into() });
            if o < FOE_LOOKAHEAD_M {
                frontier.push((p.id.clone(), o));
            }
        }
    }
    out
}

fn merge(d: &Domain, t: &crate::topology::MergeSpec) -> Road {
    let len = d.path_length_m;
    let th = d.intersect_angle_deg;
    let ramp_dir = dir_deg(th);
    // The junction spans J metres on either side of the merge point, enough for the
    // two lanes to be clear of each other where they enter it.
    let j = (2.6 / th.to_radians().sin()).clamp(6.0, 40.0).min(len - 10.0);
    let mut b = Builder { lanes: Vec::new(), v: d.speed_limit_mps };
    b.straight("main_in", "main0", "jm", Vec2::new(-len, 0.0), Vec2::new(-j, 0.0));
    b.straight("ramp_in", "ramp0", "jr", -len * ramp_dir, -j * ramp_dir);
    b.straight(":j_main", "jm", "jo", Vec2::new(-j, 0.0), Vec2::new(j, 0.0));
    b.connect(":j_ramp", "jr", "jo", -j * ramp_dir, ramp_dir, Vec2::new(j, 0.0), Vec2::new(1.0, 0.0));
    b.straight("main_out", "jo", "end", Vec2::new(j, 0.0), Vec2::new(t.downstream_length_m.max(j + 10.0), 0.0));
    let lanes = b.lanes;
    let ramp: Vec<String> = connector_edges(&lanes, ":j_ramp").iter().map(|e| format!("{e}_0")).collect();
    let ramp_len: f64 = ramp.iter().map(|id| lanes.iter().find(|l| &l.id == id).unwrap().shape.length_m()).sum();
    let main_len = 2.0 * j;
    let exclude: Vec<String> = ramp.iter().cloned().chain(["ramp_in_0".to_string()]).collect();
    let foes = upstream_foes(&lanes, ":j_main_0", main_len, ":j_main_0", &exclude);
    let mut yields = vec![];
    yields.push(YieldPoint { lane: ramp[0].clone(), stop: d.rule == Rule::Stop, conflicts: vec![Conflict { at_m: r6(ramp_len), foes }] });
    Road {
        lanes,
        routes: vec![
            Route { id: "main".into(), edges: vec!["main_in".into(), ":j_main".into(), "main_out".into()], rate_per_s: d.demand.veh_per_hour / 3600.0 },
            Route { id: "ramp".into(), edges: vec!["ramp_in".into(), ":j_ramp".into(), "main_out".into()], rate_per_s: d.demand.veh_per_hour / 3600.0 },
        ],
        yields,
        conflict_node: "j".into(),
        path_a: vec!["ramp_in".into(), ":j_ramp".into(), "main_out".into()],
        path_b: vec!["main_in".into(), ":j_main".into(), "main_out".into()],
        angle_ref: Vec2::zeros(),
    }
}

fn crossing(d: &Domain, t: &crate::topology::CrossingSpec) -> Road {
    let th = d.intersect_angle_deg;
    let s = th.to_radians().sin().abs().max(0.2);
    let cot = th.to_radians().cos().abs() / s;
    // Junction half-size along each road: clear of the other road's 8 m width.
    let j = LANE_WIDTH_M / s + LANE_WIDTH_M * cot + 2.0;
    let hw = LANE_WIDTH_M / 2.0;
    // Arms in counter-clockwise order of position (as in topology::crossing): the
    // heading of the road when driving into the junction.
    let arms = [("w", 0.0), ("s", th), ("e", 180.0), ("n", th + 180.0)];
    let mut b = Builder { lanes: Vec::new(), v: d.speed_limit_mps };
    for (name, h) in arms {
        let hin = dir_deg(h);
        let arm_len = if name == "w" || name == "s" { d.path_length_m } else { t.exit_length_m };
        let off_in = hw * right(hin);
        b.straight(&format!("{name}_in"), &format!("{name}0"), &format!("{name}i"), -arm_len * hin + off_in, -j * hin + off_in);
        let hout = -hin;
        let off_out = hw * right(hout);
        b.straight(&format!("{name}_out"), &format!("{name}o"), &format!("{name}1"), j * hout + off_out, arm_len.max(j + 10.0) * hout + off_out);
    }
    let names = ["w", "s", "e", "n"];
    let sh = d.demand.turn_shares.clone().unwrap_or(vec![0.15, 0.7, 0.15]);
    let mut routes = Vec::new();
    // Connector ranks: major straight/right 3, major left 2, minor straight/right 1,
    // minor left 0; a connector yields to every conflicting connector of higher rank.
    let mut ranks: BTreeMap<String, u8> = BTreeMap::new();
    for (i, from) in names.iter().enumerate() {
        let hin = dir_deg(arms[i].1);
        let a = -j * hin + hw * right(hin);
        for (k, to_i) in [(i + 1) % 4, (i + 2) % 4, (i + 3) % 4].iter().enumerate() {
            let to = names[*to_i];
            let hout = -dir_deg(arms[*to_i].1);
            let bpt = j * hout + hw * right(hout);
            let edge = format!(":c_{from}_{to}");
            b.connect(&edge, &format!("{from}i"), &format!("{to}o"), a, hin, bpt, hout);
            let major = *from == "w" || *from == "e";
            ranks.insert(edge.clone(), match (major, k == 2) { (true, false) => 3, (true, true) => 2, (false, false) => 1, (false, true) => 0 });
            if sh[k] > 0.0 {
                routes.push(Route { id: format!("{from}_{to}"), edges: vec![format!("{from}_in"), edge, format!("{to}_out")], rate_per_s: d.demand.veh_per_hour * sh[k] / 3600.0 });
            }
        }
    }
    let lanes = b.lanes;
    let yields = crossing_yields(&lanes, &ranks, d.rule == Rule::Stop);
    Road {
        lanes,
        routes,
        yields,
        conflict_node: "c".into(),
        path_a: vec!["s_in".into(), ":c_s_n".into(), "n_out".into()],
        path_b: vec!["w_in".into(), ":c_w_e".into(), "e_out".into()],
        angle_ref: Vec2::zeros(),
    }
}

/// A connector's polyline (its pieces joined) and its lane ids.
fn connector_line(lanes: &[Lane], edge: &str) -> (Vec<Vec2>, Vec<String>) {
    let mut pts: Vec<Vec2> = Vec::new();
    let mut ids = Vec::new();
    for e in connector_edges(lanes, edge) {
        let l = lane_of(lanes, &e);
        ids.push(l.id.clone());
        for p in l.shape.points() {
            if pts.last().is_none_or(|q| (q - p).norm() > 1e-9) {
                pts.push(p);
            }
        }
    }
    (pts, ids)
}

fn crossing_yields(lanes: &[Lane], ranks: &BTreeMap<String, u8>, stop: bool) -> Vec<YieldPoint> {
    let mut out = Vec::new();
    for (mine, &rm) in ranks {
        let (pm, ids_m) = connector_line(lanes, mine);
        let from_m = mine.split('_').nth(1).unwrap().to_string();
        let mut conflicts = Vec::new();
        for (foe, &rf) in ranks {
            if rf <= rm || foe.split('_').nth(1).unwrap() == from_m {
                continue;
            }
            let (pf, ids_f) = connector_line(lanes, foe);
            let same_exit = foe.rsplit('_').next() == mine.rsplit('_').next();
            let hit = crate::math::first_crossing(&pm, &pf).map(|(_, a, b)| (a, b));
            let hit = hit.or_else(|| same_exit.then(|| (crate::math::polyline_length(&pm), crate::math::polyline_length(&pf))));
            let Some((at_m, foe_at)) = hit else { continue };
            // The foe lane holding the conflict point, and its offset.
            let mut acc = 0.0;
            let mut foes = Vec::new();
            for id in &ids_f {
                let len = lanes.iter().find(|l| &l.id == id).unwrap().shape.length_m();
                if foe_at <= acc + len + 1e-9 || id == ids_f.last().unwrap() {
                    let excl: Vec<String> = ids_m.clone();
                    foes = upstream_foes(lanes, id, foe_at - acc, &ids_f[0], &excl);
                    break;
                }
                acc += len;
            }
            conflicts.push(Conflict { at_m: r6(at_m), foes });
        }
        if !conflicts.is_empty() {
            // Minor approaches follow the domain's sign; major left turns give way.
            out.push(YieldPoint { lane: ids_m[0].clone(), stop: stop && rm <= 1, conflicts });
        }
    }
    out
}

// Measurement of a built road: the same `Geometry` record as a SUMO net's.

fn r3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// Lanes and polyline of a path (lane offsets from the path's start).
fn path_line(lanes: &[Lane], edges: &[String]) -> (Vec<String>, Vec<f64>, Vec<Vec2>) {
    let mut ids = Vec::new();
    let mut offs = Vec::new();
    let mut pts: Vec<Vec2> = Vec::new();
    for e in edges {
        let l = lanes.iter().find(|l| &l.edge == e).expect("edge of the road");
        offs.push(crate::math::polyline_length(&pts));
        ids.push(l.id.clone());
        for p in l.shape.points() {
            if pts.last().is_none_or(|q| (q - p).norm() > 1e-6) {
                pts.push(p);
            }
        }
    }
    (ids, offs, pts)
}

/// The conflict point and both reference paths of a road, as `netxml` measures a SUMO
/// net: merging paths (sharing a lane) meet at the first point of A within
/// [`MEET_M`] of B, crossing paths at their first crossing.
pub fn geometry(road: &Road, speed_limit_mps: f64, rule: Rule) -> Result<Geometry, String> {
    let (la, oa, pa) = path_line(&road.lanes, &road.path_a);
    let (lb, ob, pb) = path_line(&road.lanes, &road.path_b);
    let shared = la.iter().position(|l| lb.contains(l));
    let (point, ca, cb, merging) = if let Some(ia) = shared {
        let ib = lb.iter().position(|l| *l == la[ia]).unwrap();
        let found = first_meeting(&pa, &pb, oa[ia], ob[ib] + 0.5, MEET_M).unwrap_or_else(|| (FrenetPath::new(pa.clone(), 0.0).point_at(oa[ia]), oa[ia], ob[ib]));
        (found.0, found.1, found.2, true)
    } else {
        let (p, a, b) = first_crossing(&pa, &pb).ok_or("the reference paths neither cross nor merge")?;
        (p, a, b, false)
    };
    // Headings where the paths enter the junction: A's approach lane end; B at the
    // reference point (the leg's ring point on a roundabout, else the conflict point).
    let ka = la.iter().position(|l| l.starts_with(':')).unwrap_or(1).max(1) - 1;
    let ha = road.lanes.iter().find(|l| l.id == la[ka]).unwrap().shape.points();
    let ha = ha[ha.len() - 1] - ha[ha.len() - 2];
    let fb = FrenetPath::new(pb.clone(), 0.0);
    let refp = if road.angle_ref == Vec2::zeros() { point } else { road.angle_ref };
    let (sb_ref, _) = fb.project(refp);
    let hb = fb.heading_deg_at(sb_ref);
    let ha_deg = ha.y.atan2(ha.x).to_degrees();
    let angle = angle_between_deg(ha, crate::math::dir_deg(hb));
    let speed = |ids: &[String], k: usize| road.lanes.iter().find(|l| l.id == ids[k]).unwrap().speed_mps.min(speed_limit_mps);
    let kb = lb.iter().position(|l| l.starts_with(':')).unwrap_or(1).max(1) - 1;
    let mk = |edges: &[String], lanes: Vec<String>, offs: Vec<f64>, pts: &[Vec2], cs: f64, h: f64, st: &str, k: usize| RefPath {
        edges: edges.to_vec(),
        lane_offsets_m: offs.iter().map(|v| r3(*v)).collect(),
        polyline: pts.iter().map(|p| [r3(p.x), r3(p.y)]).collect(),
        conflict_s_m: r3(cs),
        entry_heading_deg: r3(h),
        link_state: st.to_string(),
        approach_speed_mps: speed(&lanes, k),
        lanes,
    };
    let state_a = if rule == Rule::Stop { "s" } else { "m" };
    Ok(Geometry {
        conflict_node: road.conflict_node.clone(),
        conflict_x_m: r3(point.x),
        conflict_y_m: r3(point.y),
        merging,
        intersect_angle_deg: r3(angle),
        path_a: mk(&road.path_a, la, oa, &pa, ca, ha_deg, state_a, ka),
        path_b: mk(&road.path_b, lb, ob, &pb, cb, hb, "M", kb),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn domain(topology: &str, angle: f64, len: f64) -> Domain {
        let text = format!(
            "[suite]\nname = \"t\"\n[[domain]]\nname = \"D\"\nbackend = \"highway-env\"\nspeed_limit = \"25 mph\"\nrule = \"yield\"\nduration_s = 100\n\
             paths = {{ intersect_angle_deg = {angle}, length_m = {len} }}\ntopology = {topology}\ndemand = {{ veh_per_hour = 100 }}\ndrivers = {{ tau = 1.0 }}\n"
        );
        crate::scenario::parse(&text, std::path::Path::new("t.toml")).unwrap().domains.remove(0)
    }

    /// Every route is one continuous, smooth line: each lane starts where the previous
    /// one ends, heading on (a kink would make highway-env's steering controller cut
    /// corners and its lane search jump).
    #[test]
    fn routes_are_continuous_and_smooth() {
        let cases = [
            ("{ kind = \"roundabout\", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }", 45.0, 80.0),
            ("{ kind = \"roundabout\", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }", 90.0, 80.0),
            ("{ kind = \"roundabout\", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }", 120.0, 40.0),
            ("{ kind = \"roundabout\", radius_m = 30, legs_deg = [10, 130, 250], approach_length_m = 60 }", 70.0, 60.0),
            ("{ kind = \"merge\" }", 10.0, 200.0),
            ("{ kind = \"crossing\" }", 70.0, 80.0),
            ("{ kind = \"crossing\" }", 30.0, 80.0),
        ];
        for (topo, angle, len) in cases {
            let d = domain(topo, angle, len);
            let road = build(&d).unwrap();
            for r in &road.routes {
                let lanes: Vec<&Lane> = r.edges.iter().map(|e| lane_of(&road.lanes, e)).collect();
                for w in lanes.windows(2) {
                    let (a, b) = (w[0].shape.points(), w[1].shape.points());
                    let gap = (a[a.len() - 1] - b[0]).norm();
                    assert!(gap < 0.01, "{topo} {angle}: route {} jumps {gap} m from {} to {}", r.id, w[0].id, w[1].id);
                    let ha = (a[a.len() - 1] - a[a.len() - 2]).normalize();
                    let hb = (b[1] - b[0]).normalize();
                    let kink = crate::math::angle_between_deg(ha, hb);
                    assert!(kink < 3.5, "{topo} {angle}: route {} kinks {kink} deg from {} to {}", r.id, w[0].id, w[1].id);
                    assert_eq!(w[0].to, w[1].from, "{topo}: nodes of {} and {}", w[0].id, w[1].id);
                }
            }
            let g = geometry(&road, d.speed_limit_mps, d.rule).unwrap();
            assert!((g.intersect_angle_deg - angle).abs() < 2.0, "{topo}: measured {} for {angle}", g.intersect_angle_deg);
            assert!(!road.yields.is_empty() && road.yields.iter().all(|y| y.lane.starts_with(':') && y.conflicts.iter().all(|c| !c.foes.is_empty())));
        }
    }
}
