//! The geometry of a recorded zone, measured from its lanelet2 map and its reference
//! paths (an imported dataset domain's `domain.json`), so that a synthetic twin can be
//! built with it (`calibrate`):
//!
//! - **intersect angle**: the zone's (`zones::Zone::angle_deg`, the two lanelets'
//!   directions at the conflict point);
//! - **path lengths**: each reference path's arc length from its start (its movement's
//!   entry, at most [`super::replay::UPSTREAM_M`] upstream) to the conflict point;
//! - **ring** (a roundabout): the shortest cycle of the successor graph whose fitted
//!   circle (least squares over its centerlines) passes the conflict point within
//!   [`RING_NEAR_M`] (or a quarter of its radius): centre, radius, driving direction;
//!   the **legs**: the angles around the centre where lanelets from outside join the
//!   ring (entries), those closer than [`LEG_GAP_M`] of ring merged into one; the
//!   **conflict leg** at the conflict point's angle, and the leg where path B's route
//!   joins the ring (none when its route lies on the ring only);
//! - **lanes**: 1, or 2 when another lanelet runs beside path B's at the point;
//! - **speed limit**: the map's `speed_limit` regulatory element (or a lanelet's
//!   `speed_limit` tag), when it has one;
//! - **rule**: the zone's (from the map's regulatory elements, issue 18);
//! - **demand**: tracks through each of the zone's lanelets per hour of recording
//!   (each recording from its first to its last frame).
use super::lanelet::{read_map, LaneletMap};
use crate::math::Vec2;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};

/// A ring's fitted circle must pass the conflict point within this (or a quarter of
/// its radius, if more), metres.
pub const RING_NEAR_M: f64 = 4.0;
/// Entries closer than this along the ring are one leg, metres (the parametric
/// roundabout needs 12 m of ring between junctions).
pub const LEG_GAP_M: f64 = 13.0;
/// A cycle of more lanelets than this is not looked for.
const MAX_CYCLE: usize = 40;

/// A roundabout's ring, as measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ring {
    /// The ring's lanelets, in driving order.
    pub lanelets: Vec<i64>,
    pub centre: [f64; 2],
    pub radius_m: f64,
    /// RMS distance of the ring's centerline points from the circle, metres.
    pub rms_m: f64,
    /// Whether it is driven counter-clockwise (right-hand traffic).
    pub counter_clockwise: bool,
    /// Leg positions, degrees counter-clockwise from east around the centre, sorted;
    /// **as driven counter-clockwise**: a clockwise ring's angles are mirrored (negated),
    /// so that the twin (always counter-clockwise) is its mirror image.
    pub legs_deg: Vec<f64>,
    /// Index into `legs_deg` of the conflict point's leg.
    pub conflict_leg: usize,
    /// Index into `legs_deg` of the leg where path B's route joins the ring.
    pub path_b_leg: Option<usize>,
    /// Ring arc from path B's leg to the conflict leg (driving direction), metres.
    pub path_b_ring_m: Option<f64>,
}

/// A recorded zone's geometry and what else the map and the tracks give.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoneGeometry {
    pub domain_json: PathBuf,
    pub map: PathBuf,
    pub zone: String,
    pub movement: String,
    /// `crossing` or `merge` (the zone's), and `roundabout` when a ring holds it.
    pub zone_kind: String,
    pub topology_kind: String,
    pub intersect_angle_deg: f64,
    pub path_a_m: f64,
    pub path_b_m: f64,
    pub ring: Option<Ring>,
    pub lanes: u32,
    /// The map's speed limit as written (e.g. `25mph`), if any.
    pub speed_limit: Option<String>,
    /// Where it came from, in words.
    pub speed_limit_source: String,
    /// `yield`, `stop`, `all_way_stop` or `none`, and its source.
    pub rule: String,
    pub rule_source: String,
    /// Tracks through lanelet A / lanelet B (all movements), per hour of recording.
    pub flow_a_veh_h: f64,
    pub flow_b_veh_h: f64,
    /// Recorded time, summed over the recordings, seconds.
    pub recorded_s: f64,
    pub recordings: usize,
}

fn err(path: &Path, msg: impl Into<String>) -> String {
    format!("{}: {}", path.display(), msg.into())
}

/// Least-squares circle (Kåsa) through `pts`: (centre, radius, rms residual).
pub fn fit_circle(pts: &[Vec2]) -> Option<(Vec2, f64, f64)> {
    if pts.len() < 3 {
        return None;
    }
    // Centred coordinates for conditioning.
    let n = pts.len() as f64;
    let m = pts.iter().fold(Vec2::new(0.0, 0.0), |a, p| a + *p) / n;
    let (mut suu, mut svv, mut suv, mut suuu, mut svvv, mut suvv, mut svuu) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in pts {
        let (u, v) = (p.x - m.x, p.y - m.y);
        suu += u * u;
        svv += v * v;
        suv += u * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    let det = suu * svv - suv * suv;
    if det.abs() < 1e-9 {
        return None;
    }
    let (b1, b2) = (0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let uc = (b1 * svv - b2 * suv) / det;
    let vc = (suu * b2 - suv * b1) / det;
    let r = (uc * uc + vc * vc + (suu + svv) / n).sqrt();
    let c = Vec2::new(uc + m.x, vc + m.y);
    let rms = (pts.iter().map(|p| ((*p - c).norm() - r).powi(2)).sum::<f64>() / n).sqrt();
    Some((c, r, rms))
}

/// The shortest cycle of the successor graph through `start` (in driving order).
fn shortest_cycle(map: &LaneletMap, start: i64) -> Option<Vec<i64>> {
    let mut prev: BTreeMap<i64, i64> = BTreeMap::new();
    let mut queue = VecDeque::from([(start, 0usize)]);
    while let Some((l, depth)) = queue.pop_front() {
        if depth > MAX_CYCLE {
            break;
        }
        for &s in map.successors.get(&l).map_or(&[][..], |v| &v[..]) {
            if s == start {
                let mut cyc = vec![l];
                while let Some(&p) = prev.get(cyc.last().unwrap()) {
                    cyc.push(p);
                }
                cyc.reverse();
                return Some(cyc);
            }
            if s != start && !prev.contains_key(&s) {
                prev.insert(s, l);
                queue.push_back((s, depth + 1));
            }
        }
    }
    None
}

fn angle_deg(c: Vec2, p: Vec2) -> f64 {
    (p.y - c.y).atan2(p.x - c.x).to_degrees().rem_euclid(360.0)
}

/// The ring through (or near) `point`, with the legs.
fn ring_of(map: &LaneletMap, point: Vec2, route_b: &[i64], lanelet_b: i64) -> Option<Ring> {
    let mut cycles: BTreeSet<Vec<i64>> = BTreeSet::new();
    for &l in map.lanelets.keys() {
        if let Some(mut c) = shortest_cycle(map, l) {
            // Canonical rotation: the lowest id first.
            let k = (0..c.len()).min_by_key(|&i| c[i]).unwrap();
            c.rotate_left(k);
            cycles.insert(c);
        }
    }
    let mut best: Option<(f64, Vec<i64>, Vec2, f64, f64)> = None;
    for c in cycles {
        let pts: Vec<Vec2> = c.iter().flat_map(|l| map.lanelets[l].centerline.iter().copied()).collect();
        let Some((centre, r, rms)) = fit_circle(&pts) else { continue };
        if !(8.0..=200.0).contains(&r) {
            continue;
        }
        let off = ((point - centre).norm() - r).abs();
        if off <= RING_NEAR_M.max(0.25 * r) && best.as_ref().is_none_or(|b| off < b.0) {
            best = Some((off, c, centre, r, rms));
        }
    }
    let (_, cycle, centre, r, rms) = best?;
    // Driving direction: the signed area of the ring's centerline polygon.
    let poly: Vec<Vec2> = cycle.iter().flat_map(|l| map.lanelets[l].centerline.iter().copied()).collect();
    let area: f64 = (0..poly.len()).map(|i| {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        p.x * q.y - q.x * p.y
    }).sum::<f64>() / 2.0;
    let ccw = area > 0.0;
    let on: BTreeSet<i64> = cycle.iter().copied().collect();
    let as_driven = |a: f64| if ccw { a } else { (-a).rem_euclid(360.0) };
    // Entries: lanelets off the ring that lead onto it, at their end's angle.
    let mut entries: Vec<f64> = map
        .lanelets
        .iter()
        .filter(|(id, _)| !on.contains(id))
        .filter(|(id, _)| map.successors.get(id).is_some_and(|s| s.iter().any(|x| on.contains(x))))
        .map(|(_, l)| as_driven(angle_deg(centre, *l.centerline.last().unwrap())))
        .collect();
    entries.sort_by(|a, b| a.total_cmp(b));
    let conflict = as_driven(angle_deg(centre, point));
    // Path B's leg: where its route joins the ring (the last lanelet of it off the
    // ring before lanelet B).
    let upto = route_b.iter().position(|l| *l == lanelet_b).map_or(route_b.len(), |k| k + 1);
    let b_entry = route_b[..upto]
        .windows(2)
        .filter(|w| !on.contains(&w[0]) && on.contains(&w[1]))
        .last()
        .map(|w| as_driven(angle_deg(centre, *map.lanelets[&w[0]].centerline.last().unwrap())));
    // Legs: the conflict point's and B's first, then the other entries, skipping any
    // within LEG_GAP_M of ring of a leg already kept.
    let gap_deg = (LEG_GAP_M / r).to_degrees();
    let close = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d) < gap_deg
    };
    let mut legs: Vec<f64> = vec![conflict];
    if let Some(b) = b_entry {
        if !close(b, conflict) {
            legs.push(b);
        }
    }
    for e in entries {
        if !legs.iter().any(|l| close(*l, e)) {
            legs.push(e);
        }
    }
    let b_leg = b_entry.map(|b| legs.iter().enumerate().min_by(|x, y| {
        let d = |a: f64| { let d = (a - b).rem_euclid(360.0); d.min(360.0 - d) };
        d(*x.1).total_cmp(&d(*y.1))
    }).unwrap().0).filter(|&k| k != 0);
    let round = |a: f64| (a * 100.0).round() / 100.0;
    let legs: Vec<f64> = legs.into_iter().map(round).collect();
    let mut order: Vec<usize> = (0..legs.len()).collect();
    order.sort_by(|&i, &j| legs[i].total_cmp(&legs[j]));
    let sorted: Vec<f64> = order.iter().map(|&i| legs[i]).collect();
    let pos = |k: usize| order.iter().position(|&i| i == k).unwrap();
    let path_b_ring_m = b_leg.map(|k| (legs[0] - legs[k]).rem_euclid(360.0).to_radians() * r);
    let round_m = |v: f64| (v * 100.0).round() / 100.0;
    Some(Ring {
        lanelets: cycle,
        centre: [round_m(centre.x), round_m(centre.y)],
        radius_m: round_m(r),
        rms_m: round_m(rms),
        counter_clockwise: ccw,
        legs_deg: sorted,
        conflict_leg: pos(0),
        path_b_leg: b_leg.map(pos),
        path_b_ring_m: path_b_ring_m.map(round_m),
    })
}

/// Lanes at the conflict point: 2 when another lanelet runs beside path B's (within
/// 20 degrees, 2 to 4.5 m to the side, near the point), else 1.
fn lanes_at(map: &LaneletMap, lanelet_b: i64, point: Vec2, dir: Vec2) -> u32 {
    let normal = Vec2::new(-dir.y, dir.x);
    let beside = map.lanelets.iter().filter(|(id, _)| **id != lanelet_b).any(|(_, l)| {
        l.centerline.windows(2).any(|w| {
            let (p, d) = (w[0], w[1] - w[0]);
            let n = d.norm();
            if n < 1e-9 {
                return false;
            }
            let rel = p - point;
            let along = rel.x * dir.x + rel.y * dir.y;
            let side = (rel.x * normal.x + rel.y * normal.y).abs();
            let cos = (d.x * dir.x + d.y * dir.y) / n;
            along.abs() < 3.0 && (2.0..=4.5).contains(&side) && cos > 20f64.to_radians().cos()
        })
    });
    if beside { 2 } else { 1 }
}

/// The map's speed limit: a `speed_limit` regulatory element's `sign_type` (or
/// `speed_limit`/`max_speed` tag), else a lanelet's `speed_limit` tag.
fn speed_limit(map_file: &Path) -> Result<(Option<String>, String), String> {
    let text = std::fs::read_to_string(map_file).map_err(|e| err(map_file, e.to_string()))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| err(map_file, format!("not valid XML: {e}")))?;
    let tag = |n: roxmltree::Node, k: &str| n.children().find(|c| c.has_tag_name("tag") && c.attribute("k") == Some(k)).and_then(|c| c.attribute("v")).map(str::to_string);
    for r in doc.descendants().filter(|n| n.has_tag_name("relation")) {
        if tag(r, "type").as_deref() == Some("regulatory_element") && tag(r, "subtype").as_deref() == Some("speed_limit") {
            if let Some(v) = tag(r, "sign_type").or_else(|| tag(r, "speed_limit")).or_else(|| tag(r, "max_speed")) {
                return Ok((Some(v), format!("speed_limit regulatory element {} of the map", r.attribute("id").unwrap_or("?"))));
            }
        }
    }
    for r in doc.descendants().filter(|n| n.has_tag_name("relation")) {
        if tag(r, "type").as_deref() == Some("lanelet") {
            if let Some(v) = tag(r, "speed_limit") {
                return Ok((Some(v), format!("speed_limit tag of lanelet {}", r.attribute("id").unwrap_or("?"))));
            }
        }
    }
    Ok((None, "the map has no speed limit".into()))
}

/// Measures the zone of the imported dataset domain `dir` (its `domain.json`: zone,
/// reference paths, map and track files). Ok(None) when `domain.json` is not an
/// import's (no `zone` or `map`: e.g. a simulated domain).
pub fn measure(dir: &Path) -> Result<Option<ZoneGeometry>, String> {
    let json = dir.join(crate::netgen::DOMAIN_JSON);
    let text = std::fs::read_to_string(&json).map_err(|e| err(&json, e.to_string()))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(&json, format!("not JSON: {e}")))?;
    let (Some(zone), Some(map_path)) = (v.get("zone"), v.pointer("/map/path").and_then(|p| p.as_str())) else { return Ok(None) };
    let f = |p: &str| v.pointer(p).and_then(|x| x.as_f64()).ok_or_else(|| err(&json, format!("has no number at {p}")));
    let s = |p: &str| v.pointer(p).and_then(|x| x.as_str()).map(str::to_string).ok_or_else(|| err(&json, format!("has no string at {p}")));
    let ids = |p: &str| -> Vec<i64> { v.pointer(p).and_then(|x| x.as_array()).map(|a| a.iter().filter_map(|x| x.as_i64()).collect()).unwrap_or_default() };
    let map_file = PathBuf::from(map_path);
    let map = read_map(&map_file).map_err(|e| format!("{e} (the map {} recorded in {})", map_file.display(), json.display()))?;
    let point = Vec2::new(f("/zone/point/0")?, f("/zone/point/1")?);
    let lanelet_b = zone.get("lanelet_b").and_then(|x| x.as_i64()).ok_or_else(|| err(&json, "has no zone.lanelet_b"))?;
    let ring = ring_of(&map, point, &ids("/zone/route_b"), lanelet_b);
    let zone_kind = s("/zone/kind")?;
    // Path B's direction at the point, for the lanes.
    let pb: Vec<Vec2> = v.pointer("/path_b/polyline").and_then(|x| x.as_array()).map(|a| a.iter().filter_map(|p| Some(Vec2::new(p.get(0)?.as_f64()?, p.get(1)?.as_f64()?))).collect()).unwrap_or_default();
    let path_b_m = f("/path_b/conflict_s_m")?;
    let dir_b = if pb.len() >= 2 {
        let fp = crate::math::frenet::FrenetPath::new(pb.clone(), 0.0);
        crate::math::dir_deg(fp.heading_deg_at(path_b_m))
    } else {
        Vec2::new(1.0, 0.0)
    };
    let (speed, speed_src) = speed_limit(&map_file)?;
    // Recorded time: each track file from its first to its last frame.
    let mut recorded_s = 0.0;
    let files: Vec<String> = v.get("tracks").and_then(|t| t.as_array()).map(|a| a.iter().filter_map(|t| t.get("path").and_then(|p| p.as_str()).map(str::to_string)).collect()).unwrap_or_default();
    for file in &files {
        let tracks = super::tracks::read_tracks(Path::new(file)).map_err(|e| format!("{e} (a track file recorded in {})", json.display()))?;
        let ts = tracks.iter().flat_map(|t| t.frames.iter().map(|fr| fr.t_s));
        let (lo, hi) = ts.fold((f64::MAX, f64::MIN), |(a, b), t| (a.min(t), b.max(t)));
        if hi > lo {
            recorded_s += hi - lo;
        }
    }
    let per_h = |n: f64| if recorded_s > 0.0 { (n / (recorded_s / 3600.0) * 10.0).round() / 10.0 } else { 0.0 };
    Ok(Some(ZoneGeometry {
        domain_json: json.clone(),
        map: map_file,
        zone: s("/zone/id")?,
        movement: s("/zone/movement").unwrap_or_default(),
        topology_kind: if ring.is_some() { "roundabout".into() } else { zone_kind.clone() },
        zone_kind,
        intersect_angle_deg: f("/zone/angle_deg")?,
        path_a_m: f("/path_a/conflict_s_m")?,
        path_b_m,
        lanes: lanes_at(&map, lanelet_b, point, dir_b),
        ring,
        speed_limit: speed,
        speed_limit_source: speed_src,
        rule: s("/zone/rule")?,
        rule_source: s("/zone/rule_source").unwrap_or_else(|_| "the zone's rule".into()),
        flow_a_veh_h: per_h(f("/zone/lanelet_tracks_a").or_else(|_| f("/zone/tracks_a"))?),
        flow_b_veh_h: per_h(f("/zone/lanelet_tracks_b").or_else(|_| f("/zone/tracks_b"))?),
        recorded_s,
        recordings: files.len(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_circle_is_fitted_exactly() {
        let pts: Vec<Vec2> = (0..20).map(|k| Vec2::new(5.0, -3.0) + 17.0 * crate::math::dir_deg(k as f64 * 13.0)).collect();
        let (c, r, rms) = fit_circle(&pts).unwrap();
        assert!((c - Vec2::new(5.0, -3.0)).norm() < 1e-6 && (r - 17.0).abs() < 1e-6 && rms < 1e-6, "{c:?} {r} {rms}");
        assert!(fit_circle(&pts[..2]).is_none());
    }
}
