//! Candidate conflict zones of a lanelet map: every **crossing** (two lanelets'
//! centerlines intersect away from their ends, neither following the other) and every
//! **merge** (two lanelets lead into the same lanelet). Path A is the lower-priority
//! approach, from the map's `right_of_way` regulatory elements (on the zone's lanelets
//! or up to [`RULE_UPSTREAM`] lanelets upstream, where stop lines usually sit); a zone
//! no element covers has rule `none` and A from the lanelets' `path_role` tags, else
//! chosen by geometry (see [`Zone::rule`]).
use super::lanelet::LaneletMap;
use super::matching::Matched;
use super::tracks::Track;
use crate::math::{angle_between_deg, cumulative_lengths, dir_deg, segment_intersection, Vec2};
use serde::Serialize;
use std::collections::BTreeSet;

/// How many lanelets upstream of a zone lanelet a right-of-way element is looked for.
pub const RULE_UPSTREAM: usize = 2;
/// Crossings within this distance of a lanelet's end are seams, not crossings, metres.
pub const END_CLEARANCE_M: f64 = 1.0;
/// Two zones of the same kind closer than this are one zone, metres.
pub const SAME_ZONE_M: f64 = 2.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoneKind {
    Crossing,
    Merge,
}

impl ZoneKind {
    pub fn name(&self) -> &'static str {
        match self {
            ZoneKind::Crossing => "crossing",
            ZoneKind::Merge => "merge",
        }
    }
}

/// A candidate conflict zone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Zone {
    /// `Z01`, `Z02`, ... in order of (kind, lanelet ids).
    pub id: String,
    pub kind: ZoneKind,
    /// The conflict point, metres (local map frame).
    pub point: [f64; 2],
    /// Lanelet of path A (lower priority) and of path B at the conflict point.
    pub lanelet_a: i64,
    pub lanelet_b: i64,
    /// Angle between the two directions of travel at the point, degrees in [0, 180].
    pub angle_deg: f64,
    /// `yield` or `stop` (from a right-of-way element; `stop` where its sign is a stop
    /// sign), or `none` (no element: A is the lanelet tagged `path_role=a`, or the
    /// other one of a lanelet tagged `path_role=b` ([`super::lanelet::PATH_ROLE_TAG`]);
    /// without tags, for a merge the lanelet that turns more into the common
    /// successor, for a crossing the one with the lower id).
    pub rule: String,
    /// Matched tracks that drive lanelet A / lanelet B.
    pub tracks_a: usize,
    pub tracks_b: usize,
    /// Pairs (one track of each) that reach the point at most 5 s apart.
    pub pairs_5s: usize,
}

fn dir_at(p: &[Vec2], s: f64) -> Vec2 {
    dir_deg(crate::math::frenet::FrenetPath::new(p.to_vec(), 0.0).heading_deg_at(s))
}

/// The lanelet itself and its predecessors up to `depth` levels.
fn upstream(map: &LaneletMap, id: i64, depth: usize) -> BTreeSet<i64> {
    let mut out = BTreeSet::from([id]);
    let mut front = vec![id];
    for _ in 0..depth {
        front = front.iter().flat_map(|&l| map.predecessors(l)).filter(|l| out.insert(*l)).collect();
    }
    out
}

/// Rule between lanelets `x` and `y`: Some((rule, x_yields)).
fn rule_between(map: &LaneletMap, x: i64, y: i64) -> Option<(String, bool)> {
    let (ux, uy) = (upstream(map, x, RULE_UPSTREAM), upstream(map, y, RULE_UPSTREAM));
    for r in &map.right_of_way {
        let has = |set: &BTreeSet<i64>, v: &[i64]| v.iter().any(|l| set.contains(l));
        let name = if r.signs.iter().any(|s| s.contains("206") || s.to_ascii_lowercase().contains("stop")) { "stop" } else { "yield" };
        if has(&ux, &r.yield_to) && has(&uy, &r.right_of_way) {
            return Some((name.into(), true));
        }
        if has(&uy, &r.yield_to) && has(&ux, &r.right_of_way) {
            return Some((name.into(), false));
        }
    }
    None
}

/// Every candidate zone of `map`, with counts from the matched tracks.
pub fn find_zones(map: &LaneletMap, tracks: &[Track], matched: &[Matched]) -> Vec<Zone> {
    // (kind, x, y, point, dir x, dir y, turn x, turn y)
    let mut raw: Vec<(ZoneKind, i64, i64, Vec2, Vec2, Vec2, f64, f64)> = Vec::new();
    let ids: Vec<i64> = map.lanelets.keys().copied().collect();
    let related = |a: i64, b: i64| map.successors[&a].contains(&b) || map.successors[&b].contains(&a);
    for (i, &a) in ids.iter().enumerate() {
        let la = &map.lanelets[&a].centerline;
        let ca = cumulative_lengths(la);
        for &b in &ids[i + 1..] {
            if related(a, b) {
                continue;
            }
            let lb = &map.lanelets[&b].centerline;
            let cb = cumulative_lengths(lb);
            for p in 0..la.len() - 1 {
                for q in 0..lb.len() - 1 {
                    if let Some((t, u)) = segment_intersection(la[p], la[p + 1], lb[q], lb[q + 1]) {
                        let (sa, sb) = (ca[p] + t * (ca[p + 1] - ca[p]), cb[q] + u * (cb[q + 1] - cb[q]));
                        let clear = |s: f64, c: &[f64]| s > END_CLEARANCE_M && s < c.last().unwrap() - END_CLEARANCE_M;
                        if clear(sa, &ca) && clear(sb, &cb) {
                            raw.push((ZoneKind::Crossing, a, b, la[p] + t * (la[p + 1] - la[p]), dir_at(la, sa), dir_at(lb, sb), 0.0, 0.0));
                        }
                    }
                }
            }
        }
    }
    for (&c, lc) in &map.lanelets {
        let preds = map.predecessors(c);
        let dc = dir_at(&lc.centerline, 0.0);
        for (i, &a) in preds.iter().enumerate() {
            for &b in &preds[i + 1..] {
                let (pa, pb) = (&map.lanelets[&a].centerline, &map.lanelets[&b].centerline);
                let (da, db) = (dir_at(pa, f64::MAX), dir_at(pb, f64::MAX));
                raw.push((ZoneKind::Merge, a, b, lc.centerline[0], da, db, angle_between_deg(da, dc), angle_between_deg(db, dc)));
            }
        }
    }
    // One zone per place and pair of approaches.
    let mut kept: Vec<(ZoneKind, i64, i64, Vec2, Vec2, Vec2, f64, f64)> = Vec::new();
    for z in raw {
        if !kept.iter().any(|k| k.0 == z.0 && (k.3 - z.3).norm() < SAME_ZONE_M && (map.successors[&k.1].contains(&z.1) || map.successors[&z.1].contains(&k.1) || k.1 == z.1 || map.successors[&k.2].contains(&z.2) || map.successors[&z.2].contains(&k.2) || k.2 == z.2)) {
            kept.push(z);
        }
    }
    kept.sort_by(|x, y| (x.0 as u8, x.1, x.2).cmp(&(y.0 as u8, y.1, y.2)));
    kept.iter()
        .enumerate()
        .map(|(i, &(kind, x, y, pt, dx, dy, tx, ty))| {
            let role = |l: i64| map.lanelets[&l].path_role.as_deref();
            let (rule, x_yields) = match (rule_between(map, x, y), role(x), role(y)) {
                (Some(r), _, _) => r,
                (None, Some("a"), _) | (None, None, Some("b")) => ("none".to_string(), true),
                (None, Some("b"), _) | (None, None, Some("a")) => ("none".to_string(), false),
                (None, _, _) => ("none".to_string(), kind == ZoneKind::Crossing || tx >= ty),
            };
            let (a, b) = if x_yields { (x, y) } else { (y, x) };
            let (tracks_a, tracks_b, pairs_5s) = counts(tracks, matched, a, b, pt);
            Zone { id: format!("Z{:02}", i + 1), kind, point: [pt.x, pt.y], lanelet_a: a, lanelet_b: b, angle_deg: angle_between_deg(dx, dy), rule, tracks_a, tracks_b, pairs_5s }
        })
        .collect()
}

/// Tracks on lanelet `a` and on `b`, and pairs of them whose times of closest approach
/// to `pt` (over their frames on that lanelet) are at most 5 s apart.
fn counts(tracks: &[Track], matched: &[Matched], a: i64, b: i64, pt: Vec2) -> (usize, usize, usize) {
    let times = |lane: i64| -> Vec<f64> {
        tracks
            .iter()
            .zip(matched)
            .filter_map(|(t, m)| {
                t.frames.iter().zip(&m.per_frame).filter(|(_, l)| **l == Some(lane)).min_by(|x, y| (x.0.pos - pt).norm().total_cmp(&(y.0.pos - pt).norm())).map(|(f, _)| f.t_s)
            })
            .collect()
    };
    let (ta, tb) = (times(a), times(b));
    let pairs = ta.iter().map(|x| tb.iter().filter(|y| (x - *y).abs() <= 5.0).count()).sum();
    (ta.len(), tb.len(), pairs)
}

/// What "busy" means for `--zone auto:N`, as printed under the zone table.
pub const BUSY_RULE: &str = "busy = pairs_5s (pairs of one track on A and one on B reaching the point at most 5 s apart: the candidate pairs); ties: more tracks_a + tracks_b, then lower id";

/// The zones in order of busyness (see [`BUSY_RULE`]): most pairs first; ties by more
/// tracks on the two lanelets, then by id. Deterministic.
pub fn by_busyness(zones: &[Zone]) -> Vec<&Zone> {
    let mut v: Vec<&Zone> = zones.iter().collect();
    v.sort_by(|x, y| y.pairs_5s.cmp(&x.pairs_5s).then((y.tracks_a + y.tracks_b).cmp(&(x.tracks_a + x.tracks_b))).then(x.id.cmp(&y.id)));
    v
}

/// Busyness rank of each zone (1 = busiest), in the order of `zones`.
pub fn busy_ranks(zones: &[Zone]) -> Vec<usize> {
    let order = by_busyness(zones);
    zones.iter().map(|z| 1 + order.iter().position(|o| o.id == z.id).unwrap()).collect()
}

/// A bad `--zone` value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ZoneSelectError {
    #[error("--zone {value:?}: {msg}")]
    Malformed { value: String, msg: String },
    #[error("{map}: no zone {id} ({known})")]
    Unknown { map: String, id: String, known: String },
}

/// The zones a `--zone` list names, in the order given, duplicates dropped: zone ids
/// (`Z01`), or `auto:N`, the N busiest zones ([`by_busyness`]; all of them when the map
/// has fewer). Every item is checked before any is returned; `map` names the map in
/// errors about unknown ids.
pub fn select<'z>(zones: &'z [Zone], items: &[String], map: &str) -> Result<Vec<&'z Zone>, ZoneSelectError> {
    let mut out: Vec<&Zone> = Vec::new();
    for item in items {
        let item_t = item.trim();
        let picked: Vec<&Zone> = if let Some(n) = item_t.strip_prefix("auto:") {
            let n: usize = n.trim().parse().map_err(|_| ZoneSelectError::Malformed { value: item.clone(), msg: format!("N in auto:N must be a positive integer, got {n:?}") })?;
            if n == 0 {
                return Err(ZoneSelectError::Malformed { value: item.clone(), msg: "N in auto:N must be at least 1".into() });
            }
            if zones.is_empty() {
                return Err(ZoneSelectError::Unknown { map: map.into(), id: item.clone(), known: "the map has no crossing or merge".into() });
            }
            by_busyness(zones).into_iter().take(n).collect()
        } else if item_t.is_empty() || item_t.starts_with("auto") {
            return Err(ZoneSelectError::Malformed { value: item.clone(), msg: "expected a zone id (Z01, ...) or auto:N".into() });
        } else {
            let known = if zones.is_empty() { "the map has no crossing or merge".to_string() } else { format!("zones: {}", zones.iter().map(|z| z.id.as_str()).collect::<Vec<_>>().join(", ")) };
            vec![zones.iter().find(|z| z.id == item_t).ok_or_else(|| ZoneSelectError::Unknown { map: map.into(), id: item_t.into(), known })?]
        };
        for z in picked {
            if !out.iter().any(|o| o.id == z.id) {
                out.push(z);
            }
        }
    }
    Ok(out)
}

/// The zone table as text (one header line, one line per zone, the busy rule last).
pub fn format_table(zones: &[Zone]) -> String {
    let mut s = format!("{:<4} {:<8} {:>7} {:<5} {:>9} {:>9} {:>8} {:>8} {:>8} {:>4}\n", "id", "kind", "angle", "rule", "lanelet_a", "lanelet_b", "tracks_a", "tracks_b", "pairs_5s", "busy");
    for (z, r) in zones.iter().zip(busy_ranks(zones)) {
        s += &format!("{:<4} {:<8} {:>7.1} {:<5} {:>9} {:>9} {:>8} {:>8} {:>8} {:>4}\n", z.id, z.kind.name(), z.angle_deg, z.rule, z.lanelet_a, z.lanelet_b, z.tracks_a, z.tracks_b, z.pairs_5s, r);
    }
    s += &format!("(busy: rank for --zone auto:N; {BUSY_RULE})\n");
    s
}

/// The zone table as CSV (`busy_rank`: 1 = busiest, see [`BUSY_RULE`]).
pub fn csv_bytes(zones: &[Zone]) -> Vec<u8> {
    let mut s = String::from("id,kind,x_m,y_m,angle_deg,rule,lanelet_a,lanelet_b,tracks_a,tracks_b,pairs_5s,busy_rank\n");
    for (z, r) in zones.iter().zip(busy_ranks(zones)) {
        s += &format!("{},{},{:.3},{:.3},{:.2},{},{},{},{},{},{},{}\n", z.id, z.kind.name(), z.point[0], z.point[1], z.angle_deg, z.rule, z.lanelet_a, z.lanelet_b, z.tracks_a, z.tracks_b, z.pairs_5s, r);
    }
    s.into_bytes()
}
