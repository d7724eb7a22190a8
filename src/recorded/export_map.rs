//! A lanelet2 OSM map of a SUMO net, as [`super::lanelet`] reads it back.
//!
//! - **Lanelets.** One per lane, internal (junction) lanes included, `one_way=yes`,
//!   `subtype=road`, `location=urban`; left and right bounds (`line_thin` ways) at
//!   +-width/2 from the lane's shape (mitred offsets), nodes shared where bounds meet at
//!   the same point (to the millimetre), so consecutive lanelets share their end nodes
//!   as lanelet2's routing graph expects. Ids: the lanelets of path A first, then those
//!   of path B, then every other lane by SUMO id, so wherever the importer picks a
//!   predecessor by lowest id it follows the domain's reference paths.
//! - **Merges.** SUMO's merge conflict point is where the two paths come within
//!   [`crate::netxml::MEET_M`] of each other, inside the junction, not where the shared
//!   lane starts. So that the importer's merge zone (where two lanelets lead into one)
//!   lies there too, the two internal lanes holding the point are cut there: A's and B's
//!   lanes each end at one point (within about 0.25 m of A's point and of its foot on
//!   B, placed so both paths keep SUMO's arc length to it), B's lane continues as one more lanelet from it (within half a
//!   metre of A's lane, whose own remainder is left out), which both lead into.
//! - **Right of way.** For every junction with minor links (SUMO link states `m`, `s`),
//!   one `right_of_way` regulatory element: `yield` the approach lanelets with minor
//!   links and no major one, `right_of_way` those with a major link (`M`), `refers` a
//!   traffic sign (`de206` stop where a minor link is `s`, else `de205` yield) and
//!   `ref_line` the stop lines at the yielding lanelets' ends. Junctions of equal
//!   priority (zipper `Z`, all-way stop `w`, right before left `=`) get none.
//! - **Roles without priority.** Where no right-of-way element names both of the
//!   zone's lanelets, they carry the tag `path_role` (`a` on path A's, `b` on path
//!   B's; [`super::lanelet::PATH_ROLE_TAG`]), which the importer reads before its
//!   geometric choice: geometry alone cannot say which of two equal approaches the
//!   simulated extraction called A (after the merge cut, the lanelet that turns more
//!   into the common one is path B's on the zipper merge).
use super::projection::UtmProjector;
use crate::math::frenet::FrenetPath;
use crate::math::{cumulative_lengths, Vec2};
use crate::netxml::{Geometry, Net};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt::Write as _;

/// SUMO's default lane width, metres (a lane without a `width` attribute).
pub const SUMO_DEFAULT_LANE_WIDTH_M: f64 = 3.2;
/// A merge lane cut at the conflict point runs straight for this long before it, metres.
pub const CUT_RUN_M: f64 = 2.0;

/// Which lanelet a SUMO lane (or part of one) became.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneletOfLane {
    pub lanelet: i64,
    pub lane: String,
    /// `whole`, `before_conflict` or `after_conflict` (a merge lane cut at the point).
    pub part: String,
}

/// The written map and what the round trip needs to know about it.
#[derive(Debug, Clone)]
pub struct MapOut {
    pub osm: String,
    pub lanelets: Vec<LaneletOfLane>,
    /// Lanelets of path A and of path B at the conflict point (the importer's zone).
    pub zone_lanelets: (i64, i64),
    /// Whether that zone is a merge (else a crossing).
    pub merging: bool,
    pub right_of_way_elements: usize,
}

struct Piece {
    lane: String,
    part: &'static str,
    shape: Vec<Vec2>,
    width_m: f64,
}

/// Lane widths of a `.net.xml` (lanes without `width` have SUMO's default).
pub fn lane_widths(net_xml: &str) -> Result<HashMap<String, f64>, String> {
    let doc = roxmltree::Document::parse(net_xml).map_err(|e| format!("not valid XML: {e}"))?;
    let mut out = HashMap::new();
    for l in doc.descendants().filter(|n| n.has_tag_name("lane")) {
        let id = l.attribute("id").unwrap_or_default().to_string();
        let w = match l.attribute("width") {
            None => SUMO_DEFAULT_LANE_WIDTH_M,
            Some(s) => s.parse::<f64>().ok().filter(|w| w.is_finite() && *w > 0.0).ok_or_else(|| format!("lane {id}: width {s:?} is not a positive number"))?,
        };
        out.insert(id, w);
    }
    Ok(out)
}

/// The part of polyline `p` between arc lengths `from` and `to`.
fn cut(p: &[Vec2], from: f64, to: f64) -> Vec<Vec2> {
    let cum = cumulative_lengths(p);
    let fp = FrenetPath::new(p.to_vec(), 0.0);
    let mut out = vec![fp.point_at(from)];
    for (q, c) in p.iter().zip(&cum) {
        if *c > from + 1e-9 && *c < to - 1e-9 {
            out.push(*q);
        }
    }
    out.push(fp.point_at(to));
    out
}

/// Polyline offset by `off` metres to the left (negative: right), mitred at vertices.
fn offset(p: &[Vec2], off: f64) -> Vec<Vec2> {
    let normal = |a: Vec2, b: Vec2| {
        let d = (b - a).normalize();
        Vec2::new(-d.y, d.x)
    };
    let k = p.len();
    (0..k)
        .map(|i| {
            let n = if i == 0 {
                normal(p[0], p[1])
            } else if i == k - 1 {
                normal(p[k - 2], p[k - 1])
            } else {
                let (n1, n2) = (normal(p[i - 1], p[i]), normal(p[i], p[i + 1]));
                let m = (n1 + n2).normalize();
                m / m.dot(&n1).max(0.5)
            };
            p[i] + n * off
        })
        .collect()
}

fn dedup(p: &[Vec2]) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::new();
    for q in p {
        if out.last().is_none_or(|l| (l - q).norm() > 1e-6) {
            out.push(*q);
        }
    }
    out
}

/// Index of the lane of `lanes` (with start offsets `offs`) holding arc length `s`.
fn lane_at(lanes: &[String], offs: &[f64], s: f64) -> usize {
    (0..lanes.len()).rev().find(|&i| offs[i] <= s).unwrap_or(0)
}

/// Builds the map of `net` (lane `widths`) for the domain geometry `geo`.
pub fn build(net: &Net, widths: &HashMap<String, f64>, geo: &Geometry, proj: &UtmProjector) -> Result<MapOut, String> {
    let (pa, pb) = (&geo.path_a, &geo.path_b);
    let ia = lane_at(&pa.lanes, &pa.lane_offsets_m, pa.conflict_s_m);
    let ib = lane_at(&pb.lanes, &pb.lane_offsets_m, pb.conflict_s_m);
    let (lane_a, lane_b) = (pa.lanes[ia].clone(), pb.lanes[ib].clone());
    // Lane order: path A, path B, the rest by id.
    let mut order: Vec<String> = Vec::new();
    for l in pa.lanes.iter().chain(&pb.lanes) {
        if !order.contains(l) {
            order.push(l.clone());
        }
    }
    let mut rest: Vec<&String> = net.lanes.keys().filter(|l| !order.contains(l)).collect();
    rest.sort();
    order.extend(rest.into_iter().cloned());
    let shape_of = |l: &str| -> Result<Vec<Vec2>, String> {
        let s = dedup(&net.lanes.get(l).ok_or_else(|| format!("lane {l} of a reference path is not in the net"))?.shape);
        if s.len() < 2 {
            return Err(format!("lane {l}: shape has fewer than 2 distinct points"));
        }
        Ok(s)
    };
    // Merge: cut A's and B's lanes at the meeting point. Both end, and B's remainder
    // starts, at one point X, so that neither reference path jumps there (a jump would
    // add its length to the conflict point's arc length on the path that takes it).
    // Each lane keeps its shape up to CUT_RUN_M before its own point and then runs
    // straight to X, where X is CUT_RUN_M from both of those (the circles' intersection
    // next to the two points): the arc length to the conflict point stays SUMO's on
    // both paths (to the chord's difference from the lane over CUT_RUN_M).
    let mut cut_at: HashMap<String, (f64, Vec2)> = HashMap::new();
    let merge_cut = geo.merging && lane_a != lane_b;
    if merge_cut {
        let pt_a = Vec2::new(geo.conflict_x_m, geo.conflict_y_m);
        let pt_b = FrenetPath::new(pb.points(), 0.0).point_at(pb.conflict_s_m);
        let mut back = Vec::new();
        let mut cuts = Vec::new();
        for (lane, pt) in [(&lane_a, pt_a), (&lane_b, pt_b)] {
            let shape = shape_of(lane)?;
            let fp = FrenetPath::new(shape.clone(), 0.0);
            let (s, _) = fp.project(pt);
            let len = crate::math::polyline_length(&shape);
            if s < CUT_RUN_M || s > len - 0.1 {
                return Err(format!("merge point ({:.2}, {:.2}) lies within {CUT_RUN_M} m of an end of lane {lane}: cannot cut it there", pt.x, pt.y));
            }
            back.push(fp.point_at(s - CUT_RUN_M));
            cuts.push((lane.clone(), s));
        }
        let (p, q) = (back[0], back[1]);
        let mid = (pt_a + pt_b) / 2.0;
        let dpq = (q - p).norm();
        let x = if dpq > 1e-6 && dpq < 2.0 * CUT_RUN_M {
            let m = (p + q) / 2.0;
            let h = (CUT_RUN_M * CUT_RUN_M - dpq * dpq / 4.0).sqrt();
            let perp = Vec2::new(-(q - p).y, (q - p).x) / dpq;
            let (x1, x2) = (m + perp * h, m - perp * h);
            if (x1 - mid).norm() <= (x2 - mid).norm() { x1 } else { x2 }
        } else {
            mid
        };
        for (lane, s) in cuts {
            cut_at.insert(lane, (s, x));
        }
    }
    let mut pieces: Vec<Piece> = Vec::new();
    for l in &order {
        let Ok(shape) = shape_of(l) else { continue };
        let width_m = widths.get(l).copied().unwrap_or(SUMO_DEFAULT_LANE_WIDTH_M);
        match cut_at.get(l) {
            Some(&(s, x)) => {
                let len = crate::math::polyline_length(&shape);
                let mut pre = cut(&shape, 0.0, s - CUT_RUN_M);
                pre.push(x);
                pieces.push(Piece { lane: l.clone(), part: "before_conflict", shape: dedup(&pre), width_m });
                if *l == lane_b {
                    let mut post = cut(&shape, s, len);
                    post[0] = x;
                    pieces.push(Piece { lane: l.clone(), part: "after_conflict", shape: dedup(&post), width_m });
                }
            }
            None => pieces.push(Piece { lane: l.clone(), part: "whole", shape, width_m }),
        }
    }
    // Lanelet ids 1.. in piece order; the lanelet a lane's vehicles approach a junction on.
    let lanelet_of = |lane: &str| pieces.iter().position(|p| p.lane == lane).map(|i| i as i64 + 1);
    let zone_lanelets = if geo.merging && !merge_cut {
        // The paths meet where the shared lane starts: the zone is the merge of the lanes before it.
        let before = |lanes: &[String], i: usize| i.checked_sub(1).and_then(|k| lanelet_of(&lanes[k])).ok_or_else(|| format!("merge lane {} has no lane before it", lanes[i]));
        (before(&pa.lanes, ia)?, before(&pb.lanes, ib)?)
    } else {
        (lanelet_of(&lane_a).ok_or("path A's conflict lane has no lanelet")?, lanelet_of(&lane_b).ok_or("path B's conflict lane has no lanelet")?)
    };
    // Right-of-way elements per junction: (yield lanelets, right-of-way lanelets, stop?).
    let mut by_junction: BTreeMap<String, BTreeMap<String, BTreeSet<char>>> = BTreeMap::new();
    for c in &net.connections {
        let Some(e) = net.edges.get(&c.from) else { continue };
        if e.internal || c.via.is_none() {
            continue;
        }
        let Some(j) = e.to.clone() else { continue };
        let lane = format!("{}_{}", c.from, c.from_lane);
        by_junction.entry(j).or_default().entry(lane).or_default().extend(c.state.chars());
    }
    let mut elements: Vec<(Vec<i64>, Vec<i64>, bool)> = Vec::new();
    for lanes in by_junction.values() {
        let (mut yl, mut rl, mut stop) = (Vec::new(), Vec::new(), false);
        for (lane, states) in lanes {
            let Some(id) = lanelet_of(lane) else { continue };
            if states.contains(&'M') {
                rl.push(id);
            } else if states.contains(&'m') || states.contains(&'s') {
                stop |= states.contains(&'s');
                yl.push(id);
            }
        }
        if !yl.is_empty() && !rl.is_empty() {
            elements.push((yl, rl, stop));
        }
    }
    // Whether a right-of-way element names the zone's two approaches: else (equal
    // priority) the lanelets carry their roles as `path_role` tags.
    let zone_covered = elements.iter().any(|(yl, rl, _)| (yl.contains(&zone_lanelets.0) || rl.contains(&zone_lanelets.0)) && (yl.contains(&zone_lanelets.1) || rl.contains(&zone_lanelets.1)));
    // Primitives: ways and nodes numbered after the relations.
    let n_rel = (pieces.len() + elements.len()) as i64;
    let mut next_id = n_rel + 1;
    let mut nodes: BTreeMap<i64, Vec2> = BTreeMap::new();
    let mut node_at: HashMap<(i64, i64), i64> = HashMap::new();
    let mut ways = String::new();
    let mut node_id = |p: Vec2, next_id: &mut i64, nodes: &mut BTreeMap<i64, Vec2>| -> i64 {
        let key = ((p.x * 1000.0).round() as i64, (p.y * 1000.0).round() as i64);
        *node_at.entry(key).or_insert_with(|| {
            let id = *next_id;
            *next_id += 1;
            nodes.insert(id, p);
            id
        })
    };
    let mut way = |pts: &[Vec2], tags: &[(&str, &str)], next_id: &mut i64, nodes: &mut BTreeMap<i64, Vec2>, ways: &mut String| -> i64 {
        let refs: Vec<i64> = pts.iter().map(|p| node_id(*p, next_id, nodes)).collect();
        let id = *next_id;
        *next_id += 1;
        let _ = writeln!(ways, "  <way id=\"{id}\" visible=\"true\" version=\"1\">");
        for r in refs {
            let _ = writeln!(ways, "    <nd ref=\"{r}\"/>");
        }
        for (k, v) in tags {
            let _ = writeln!(ways, "    <tag k=\"{k}\" v=\"{v}\"/>");
        }
        ways.push_str("  </way>\n");
        id
    };
    let line = [("type", "line_thin"), ("subtype", "solid")];
    let mut bounds: Vec<(i64, i64)> = Vec::new();
    let mut ends: Vec<(Vec2, Vec2)> = Vec::new();
    for p in &pieces {
        let (l, r) = (offset(&p.shape, p.width_m / 2.0), offset(&p.shape, -p.width_m / 2.0));
        ends.push((*l.last().unwrap(), *r.last().unwrap()));
        let lw = way(&l, &line, &mut next_id, &mut nodes, &mut ways);
        let rw = way(&r, &line, &mut next_id, &mut nodes, &mut ways);
        bounds.push((lw, rw));
    }
    // Signs and stop lines of each element.
    let mut element_ways: Vec<(i64, Vec<i64>)> = Vec::new();
    for (yl, _, stop) in &elements {
        let code = if *stop { "de206" } else { "de205" };
        let (l0, r0) = ends[(yl[0] - 1) as usize];
        let out = (r0 - l0).normalize();
        let sign = way(&[r0 + out * 1.0, r0 + out * 1.5], &[("type", "traffic_sign"), ("subtype", code)], &mut next_id, &mut nodes, &mut ways);
        let lines = yl.iter().map(|&y| {
            let (l, r) = ends[(y - 1) as usize];
            way(&[l, r], &[("type", "stop_line")], &mut next_id, &mut nodes, &mut ways)
        }).collect();
        element_ways.push((sign, lines));
    }
    // Which elements each lanelet refers to.
    let mut regs: HashMap<i64, Vec<i64>> = HashMap::new();
    for (k, (yl, rl, _)) in elements.iter().enumerate() {
        for l in yl.iter().chain(rl) {
            regs.entry(*l).or_default().push(pieces.len() as i64 + 1 + k as i64);
        }
    }
    let mut osm = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<osm version=\"0.6\" generator=\"lanelet2\">\n");
    for (id, p) in &nodes {
        let (lat, lon) = proj.inverse(p.x, p.y);
        let _ = writeln!(osm, "  <node id=\"{id}\" visible=\"true\" version=\"1\" lat=\"{lat:.12}\" lon=\"{lon:.12}\"/>");
    }
    osm.push_str(&ways);
    let mut table = Vec::new();
    for (i, p) in pieces.iter().enumerate() {
        let id = i as i64 + 1;
        let (lw, rw) = bounds[i];
        let speed = net.lanes.get(&p.lane).map(|l| l.speed_mps * 3.6).unwrap_or(0.0);
        let _ = writeln!(osm, "  <relation id=\"{id}\" visible=\"true\" version=\"1\">");
        let _ = writeln!(osm, "    <member type=\"way\" role=\"left\" ref=\"{lw}\"/>");
        let _ = writeln!(osm, "    <member type=\"way\" role=\"right\" ref=\"{rw}\"/>");
        for r in regs.get(&id).into_iter().flatten() {
            let _ = writeln!(osm, "    <member type=\"relation\" role=\"regulatory_element\" ref=\"{r}\"/>");
        }
        for (k, v) in [("type", "lanelet"), ("subtype", "road"), ("location", "urban"), ("one_way", "yes"), ("speed_limit", &format!("{speed:.0} km/h")), ("sumo_lane", &p.lane)] {
            let _ = writeln!(osm, "    <tag k=\"{k}\" v=\"{v}\"/>");
        }
        // The simulated roles of the zone's approaches, for a zone without priority.
        if !zone_covered {
            if let Some(role) = [(zone_lanelets.0, "a"), (zone_lanelets.1, "b")].iter().find(|z| z.0 == id).map(|z| z.1) {
                let _ = writeln!(osm, "    <tag k=\"{}\" v=\"{role}\"/>", super::lanelet::PATH_ROLE_TAG);
            }
        }
        osm.push_str("  </relation>\n");
        table.push(LaneletOfLane { lanelet: id, lane: p.lane.clone(), part: p.part.to_string() });
    }
    for (k, (yl, rl, _)) in elements.iter().enumerate() {
        let id = pieces.len() as i64 + 1 + k as i64;
        let (sign, lines) = &element_ways[k];
        let _ = writeln!(osm, "  <relation id=\"{id}\" visible=\"true\" version=\"1\">");
        let _ = writeln!(osm, "    <member type=\"way\" role=\"refers\" ref=\"{sign}\"/>");
        for l in lines {
            let _ = writeln!(osm, "    <member type=\"way\" role=\"ref_line\" ref=\"{l}\"/>");
        }
        for r in rl {
            let _ = writeln!(osm, "    <member type=\"relation\" role=\"right_of_way\" ref=\"{r}\"/>");
        }
        for y in yl {
            let _ = writeln!(osm, "    <member type=\"relation\" role=\"yield\" ref=\"{y}\"/>");
        }
        osm.push_str("    <tag k=\"type\" v=\"regulatory_element\"/>\n    <tag k=\"subtype\" v=\"right_of_way\"/>\n  </relation>\n");
    }
    osm.push_str("</osm>\n");
    Ok(MapOut { osm, lanelets: table, zone_lanelets, merging: merge_cut || geo.merging, right_of_way_elements: elements.len() })
}
