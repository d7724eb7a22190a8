//! Candidate conflict zones of a lanelet map: every **crossing** (two lanelets'
//! centerlines intersect away from their ends, neither following the other) and every
//! **merge** (two lanelets lead into the same lanelet). Path A is the lower-priority
//! approach, from the map's regulatory elements (on the zone's lanelets or up to
//! [`RULE_UPSTREAM`] lanelets upstream, where stop lines usually sit; see
//! [`rule_between`]); a zone no element covers has rule `none` and A from the lanelets'
//! `path_role` tags, else chosen by geometry (see [`Zone::rule`]).
//!
//! **Movements.** A zone is listed once per pair of *movements*: a movement is a
//! lanelet route that vehicles drive from their entry (at most [`UPSTREAM_M`] of
//! lanelets before the zone's lanelet) to past the conflict point (the zone's lanelet;
//! for a merge also the lanelet merged into). Each matched track through the zone's
//! lanelet gives its *run*: the successor-connected lanelets of its matched sequence
//! that lead into the zone's lanelet (short lanelets it skips bridged, [`bridge`]), cut
//! as a route is. The movements of a lanelet are
//! the runs that are not the tail of a longer run; a track drives every movement its
//! run is the tail of (a track first seen after the routes split counts on each).
//!
//! **Movement sets.** A side with two or more movements also gets the set of all of
//! them, `A*` / `B*` (e.g. `A1B*`: movement A1 against every vehicle through lanelet B,
//! wherever it entered; on a roundabout ring, all circulating traffic): its path follows
//! the busiest movement's route, and the vehicles of every movement are on it from
//! where they join that route's lanelets. This is what a simulated domain's path is (a
//! route follows a path when it drives the path's conflict edges), so the export names
//! `A*B*`. A `*` row is listed but never ranked for `auto:N`; a `*` named for a side
//! with one movement is that movement.
//!
//! **Duplicates.** Raw zones are merged into one (see [`MERGE_RULE`]) when they name
//! the same lanelet pair, or when they are of one kind, lie within [`SAME_ZONE_M`] of
//! each other and each approach of one is the same lanelet as an approach of the other,
//! follows it, or runs within [`NEAR_PARALLEL_DEG`] of it; a crossing at less than
//! [`NEAR_PARALLEL_DEG`] is not a conflict (two lanelets drawn over each other) and is
//! dropped. The zone kept is the one with more tracks on its two lanelets.
//!
//! **Counts** are per recording: every recording's clock starts at 0, so pairs are
//! counted between tracks of the same recording only.
use super::lanelet::{sign_kind, LaneletMap, SignKind};
use super::matching::Matched;
use super::tracks::Track;
use crate::math::{angle_between_deg, cumulative_lengths, dir_deg, segment_intersection, Vec2};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// How many lanelets upstream of a zone lanelet a regulatory element is looked for.
pub const RULE_UPSTREAM: usize = 2;
/// Crossings within this distance of a lanelet's end are seams, not crossings, metres.
pub const END_CLEARANCE_M: f64 = 1.0;
/// Two zones of the same kind closer than this are one zone, metres.
pub const SAME_ZONE_M: f64 = 2.0;
/// Approaches whose directions differ by less than this are near-parallel (one lane
/// drawn twice, or side by side): their zones are one, a crossing between them is none,
/// degrees.
pub const NEAR_PARALLEL_DEG: f64 = 3.0;
/// A movement's route reaches this far upstream of its zone lanelet (the lanelets
/// before it add up to at least this, unless its vehicles enter later), metres. The
/// reference paths extend as far ([`super::replay::UPSTREAM_M`]).
pub const UPSTREAM_M: f64 = 120.0;
/// Two tracks make a candidate pair when they reach the conflict point at most this
/// far apart (in the same recording), seconds.
pub const PAIR_WINDOW_S: f64 = 5.0;
/// An A vehicle *stops* when its speed drops below this ...
pub const STOP_SPEED_MPS: f64 = 0.5;
/// ... on its movement's lanelets within this distance (front bumper to the conflict
/// point) before its closest approach to the point, metres.
pub const STOP_WITHIN_M: f64 = 30.0;
/// `--zone-at X,Y` takes the nearest zone within this distance of the point, metres.
pub const ZONE_AT_MAX_M: f64 = 10.0;

/// How duplicate zones are merged, as printed under the zone table.
pub const MERGE_RULE: &str = "merged: the same lanelet pair twice, or one kind within 2 m where each approach is the same lanelet as one of the other's, a successor of it, or within 3 deg of it (near-parallel); crossings at < 3 deg are dropped; the zone kept is the one with more tracks on its two lanelets";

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

/// A candidate conflict zone at one pair of movements (one row of the zone table).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Zone {
    /// `Z01`, `Z02`, ... in order of (kind, lanelet ids), after merging; every
    /// movement pair of one zone has the zone's id.
    pub id: String,
    /// The movement pair, `A1B2`: the first movement on A and the second on B, each side
    /// numbered by vehicles (most first, ties by route). `A-`/`B-`: no vehicle drives
    /// that lanelet (listed, never replayed).
    pub movement: String,
    pub kind: ZoneKind,
    /// The conflict point, metres (local map frame).
    pub point: [f64; 2],
    /// Lanelet of path A (lower priority) and of path B at the conflict point.
    pub lanelet_a: i64,
    pub lanelet_b: i64,
    /// For a merge, the lanelet both lead into (the conflict point is its start).
    pub lanelet_after: Option<i64>,
    /// Angle between the two directions of travel at the point, degrees in [0, 180].
    pub angle_deg: f64,
    /// `yield`, `stop` or `all_way_stop` (from a regulatory element, see
    /// [`rule_between`]), or `none` (no element). Where no element gives one approach
    /// priority (none, or an all-way stop), A is the lanelet tagged `path_role=a`, or
    /// the other one of a lanelet tagged `path_role=b`
    /// ([`super::lanelet::PATH_ROLE_TAG`]); without tags, for a merge the lanelet that
    /// turns more into the common successor, for a crossing the one with the lower id.
    pub rule: String,
    /// Which element (and signs) gave the rule, in words.
    pub rule_source: String,
    /// The movements' routes: lanelets from the entry to past the conflict point (empty:
    /// no vehicle drives the lanelet).
    pub route_a: Vec<i64>,
    pub route_b: Vec<i64>,
    /// Matched tracks that drive movement A / movement B.
    pub tracks_a: usize,
    pub tracks_b: usize,
    /// Matched tracks through lanelet A / B, all movements.
    pub lanelet_tracks_a: usize,
    pub lanelet_tracks_b: usize,
    /// Pairs (one track of each movement, in the same recording) that reach the point
    /// at most [`PAIR_WINDOW_S`] apart: the candidate pairs.
    pub pairs_5s: usize,
    /// Tracks of movement A that stop ([`STOP_SPEED_MPS`], [`STOP_WITHIN_M`]) before
    /// the conflict point, and their share of `tracks_a` (none without tracks).
    pub stopped_a: usize,
    pub stop_share_a: Option<f64>,
    /// The raw zones merged into this one (kind, lanelets, distance), see [`MERGE_RULE`].
    pub merged: Vec<String>,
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

/// The strongest sign kind among `signs` (all-way plaque > stop > yield).
fn strongest(signs: &[String]) -> Option<SignKind> {
    signs.iter().filter_map(|s| sign_kind(s)).max()
}

/// The rule between lanelets `x` and `y`: Some((rule, x yields (None: equal
/// priority), source)). In order:
/// 1. a `right_of_way` element with one lanelet (or one up to [`RULE_UPSTREAM`]
///    upstream) among its `yield` lanelets and the other among its `right_of_way`
///    lanelets: that one yields; rule `stop` when a sign it refers to is a stop sign
///    ([`sign_kind`]), else `yield`. Both among its `yield` lanelets (an all-way stop
///    drawn as right of way): `all_way_stop`, equal priority.
/// 2. sign rules (`traffic_sign`, `all_way_stop` elements) on the two approaches: both
///    with a stop sign (or an all-way plaque, or an `all_way_stop` element):
///    `all_way_stop`, equal priority; only one with a stop or yield sign: it yields
///    (`stop` or `yield`); both with a yield sign: `yield`, equal priority.
pub fn rule_between(map: &LaneletMap, x: i64, y: i64) -> Option<(String, Option<bool>, String)> {
    let (ux, uy) = (upstream(map, x, RULE_UPSTREAM), upstream(map, y, RULE_UPSTREAM));
    let has = |set: &BTreeSet<i64>, v: &[i64]| v.iter().any(|l| set.contains(l));
    for r in &map.right_of_way {
        let k = strongest(&r.signs);
        let name = if k >= Some(SignKind::Stop) { "stop" } else { "yield" };
        let src = format!("right_of_way {} (signs: {})", r.id, if r.signs.is_empty() { "none".to_string() } else { r.signs.join(" ") });
        if has(&ux, &r.yield_to) && has(&uy, &r.right_of_way) {
            return Some((name.into(), Some(true), src));
        }
        if has(&uy, &r.yield_to) && has(&ux, &r.right_of_way) {
            return Some((name.into(), Some(false), src));
        }
        if has(&ux, &r.yield_to) && has(&uy, &r.yield_to) && k >= Some(SignKind::Stop) {
            return Some(("all_way_stop".into(), None, src));
        }
    }
    // The strongest sign rule on each approach, with the element that gives it.
    let sign_on = |set: &BTreeSet<i64>| -> Option<(SignKind, String)> {
        map.sign_rules
            .iter()
            .filter(|r| has(set, &r.lanelets))
            .filter_map(|r| {
                let k = if r.subtype == "all_way_stop" { Some(SignKind::AllWay) } else { strongest(&r.signs) };
                k.map(|k| (k, format!("{} {} (signs: {})", r.subtype, r.id, if r.signs.is_empty() { "none".to_string() } else { r.signs.join(" ") })))
            })
            .max_by(|a, b| a.0.cmp(&b.0))
    };
    let name = |k: SignKind| if k >= SignKind::Stop { "stop" } else { "yield" };
    match (sign_on(&ux), sign_on(&uy)) {
        (None, None) => None,
        (Some((kx, sx)), Some((ky, sy))) if kx >= SignKind::Stop && ky >= SignKind::Stop => Some(("all_way_stop".into(), None, format!("{sx}; {sy}"))),
        (Some((SignKind::AllWay, sx)), None) | (None, Some((SignKind::AllWay, sx))) => Some(("all_way_stop".into(), None, sx)),
        (Some((kx, sx)), None) => Some((name(kx).into(), Some(true), sx)),
        (None, Some((ky, sy))) => Some((name(ky).into(), Some(false), sy)),
        (Some((kx, sx)), Some((ky, sy))) => Some((name(kx.max(ky)).into(), None, format!("{sx}; {sy}"))),
    }
}

/// A matched sequence may skip short lanelets (a driver cutting across a ring's short
/// lanelets is matched to the lanelets on either side): a step from one lanelet to
/// another that follows it within this many lanelets of the successor graph is bridged
/// by them ([`bridge`]); other steps (lane changes) end a run.
pub const MAX_BRIDGE: usize = 4;

/// The lanelets between `from` and `to` on the shortest successor path (empty when `to`
/// follows `from`), at most [`MAX_BRIDGE`] of them; None when `to` is not that close
/// downstream of `from`. Breadth first over sorted successors: deterministic.
pub fn bridge(map: &LaneletMap, from: i64, to: i64) -> Option<Vec<i64>> {
    let mut paths: Vec<Vec<i64>> = vec![vec![from]];
    let mut seen = BTreeSet::from([from]);
    for _ in 0..=MAX_BRIDGE {
        let mut next = Vec::new();
        for p in &paths {
            for &s in map.successors.get(p.last().unwrap()).map_or(&[][..], |v| &v[..]) {
                if s == to {
                    return Some(p[1..].to_vec());
                }
                if seen.insert(s) {
                    let mut q = p.clone();
                    q.push(s);
                    next.push(q);
                }
            }
        }
        paths = next;
    }
    None
}

/// The run of a matched track through `lane`: the lanelets of its sequence that lead
/// into `lane` (each step a successor, or bridged over skipped lanelets, [`bridge`];
/// predecessors added while less than [`UPSTREAM_M`] lies before `lane`), `lane`, and
/// `after` when given (a merge: the track must continue into it, or past it within
/// [`MAX_BRIDGE`] lanelets). None when the track does not drive `lane` (then `after`).
pub fn run_through(map: &LaneletMap, m: &Matched, lane: i64, after: Option<i64>) -> Option<Vec<i64>> {
    let seq = &m.sequence;
    let goes_on = |j: usize| match after {
        None => true,
        Some(a) => seq.get(j + 1).is_some_and(|&n| n == a || bridge(map, a, n).is_some()),
    };
    let j = (0..seq.len()).find(|&j| seq[j] == lane && goes_on(j))?;
    let mut run = vec![lane];
    let (mut k, mut up) = (j, 0.0);
    while k > 0 && up < UPSTREAM_M {
        let (prev, cur) = (seq[k - 1], run[0]);
        let Some(mid) = bridge(map, prev, cur) else { break };
        if run.contains(&prev) || mid.iter().any(|l| run.contains(l)) {
            break;
        }
        for l in mid.iter().rev() {
            if up >= UPSTREAM_M {
                break;
            }
            up += map.lanelets[l].length_m();
            run.insert(0, *l);
        }
        if up >= UPSTREAM_M {
            break;
        }
        up += map.lanelets[&prev].length_m();
        run.insert(0, prev);
        k -= 1;
    }
    run.extend(after);
    Some(run)
}

/// One movement through a zone lanelet: its route and the tracks that drive it.
#[derive(Debug, Clone, PartialEq)]
pub struct Movement {
    pub route: Vec<i64>,
    /// Indices into the tracks.
    pub tracks: Vec<usize>,
}

/// The movements through `lane` (and into `after`, for a merge), most tracks first
/// (ties: by route), and the number of tracks through `lane` at all.
pub fn movements(map: &LaneletMap, matched: &[Matched], lane: i64, after: Option<i64>) -> (Vec<Movement>, usize) {
    let runs: Vec<(usize, Vec<i64>)> = matched.iter().enumerate().filter_map(|(i, m)| run_through(map, m, lane, after).map(|r| (i, r))).collect();
    let through = matched.iter().filter(|m| m.sequence.contains(&lane)).count();
    let distinct: BTreeSet<&Vec<i64>> = runs.iter().map(|r| &r.1).collect();
    let mut out: Vec<Movement> = distinct
        .iter()
        .filter(|r| !distinct.iter().any(|o| o.len() > r.len() && o.ends_with(r)))
        .map(|route| Movement { route: (*route).clone(), tracks: runs.iter().filter(|(_, r)| route.ends_with(r)).map(|(i, _)| *i).collect() })
        .collect();
    out.sort_by(|x, y| y.tracks.len().cmp(&x.tracks.len()).then(x.route.cmp(&y.route)));
    (out, through)
}

/// Whether side `tag` (`'A'` or `'B'`) of the movement pair `movement` is the set of
/// every movement through its lanelet (`A*`, `B*`).
pub fn every_movement(movement: &str, tag: char) -> bool {
    movement.contains(&format!("{tag}*"))
}

/// A domain label's form of a movement pair: `*` (every movement) written `all`.
pub fn movement_label(movement: &str) -> String {
    movement.replace('*', "all")
}

/// The tracks that drive any movement through `lane` (and into `after`).
pub fn tracks_through(map: &LaneletMap, matched: &[Matched], lane: i64, after: Option<i64>) -> Vec<usize> {
    matched.iter().enumerate().filter(|(_, m)| run_through(map, m, lane, after).is_some()).map(|(i, _)| i).collect()
}

/// The tracks that drive `route` through `lane` (their run is its tail).
pub fn tracks_on_route(map: &LaneletMap, matched: &[Matched], lane: i64, after: Option<i64>, route: &[i64]) -> Vec<usize> {
    if route.is_empty() {
        return Vec::new();
    }
    matched.iter().enumerate().filter(|(_, m)| run_through(map, m, lane, after).is_some_and(|r| route.ends_with(&r))).map(|(i, _)| i).collect()
}

/// The recording of each track: the part of its id before the last `:` (the file stem,
/// `<file stem>:<track_id>`), numbered in order of first appearance.
pub fn recordings_by_id(tracks: &[Track]) -> Vec<usize> {
    let mut seen: Vec<&str> = Vec::new();
    tracks
        .iter()
        .map(|t| {
            let stem = t.id.rsplit_once(':').map_or("", |x| x.0);
            seen.iter().position(|s| *s == stem).unwrap_or_else(|| {
                seen.push(stem);
                seen.len() - 1
            })
        })
        .collect()
}

/// Every candidate zone of `map` at every movement pair, with counts from the matched
/// tracks; a track's recording is its id's file stem ([`recordings_by_id`]).
pub fn find_zones(map: &LaneletMap, tracks: &[Track], matched: &[Matched]) -> Vec<Zone> {
    find_zones_in(map, tracks, matched, &recordings_by_id(tracks))
}

type Raw = (ZoneKind, i64, i64, Vec2, Vec2, Vec2, f64, f64, Option<i64>);

/// [`find_zones`] with each track's recording given (`recording[i]` of track `i`):
/// pairs are counted within a recording only.
pub fn find_zones_in(map: &LaneletMap, tracks: &[Track], matched: &[Matched], recording: &[usize]) -> Vec<Zone> {
    // (kind, x, y, point, dir x, dir y, turn x, turn y, merged into)
    let mut raw: Vec<Raw> = Vec::new();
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
                            raw.push((ZoneKind::Crossing, a, b, la[p] + t * (la[p + 1] - la[p]), dir_at(la, sa), dir_at(lb, sb), 0.0, 0.0, None));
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
                raw.push((ZoneKind::Merge, a, b, lc.centerline[0], da, db, angle_between_deg(da, dc), angle_between_deg(db, dc), Some(c)));
            }
        }
    }
    // Tracks through each lanelet: which duplicate is kept.
    let mut through: BTreeMap<i64, usize> = BTreeMap::new();
    for m in matched {
        for l in m.sequence.iter().collect::<BTreeSet<_>>() {
            *through.entry(*l).or_default() += 1;
        }
    }
    let traffic = |z: &Raw| through.get(&z.1).copied().unwrap_or(0) + through.get(&z.2).copied().unwrap_or(0);
    // Crossings of near-parallel lanelets are none.
    raw.retain(|z| z.0 == ZoneKind::Merge || angle_between_deg(z.4, z.5) >= NEAR_PARALLEL_DEG);
    // One zone per place and pair of approaches (see MERGE_RULE): busiest first, so the
    // kept one is the one with more traffic (ties: the first by kind and ids).
    let mut order: Vec<usize> = (0..raw.len()).collect();
    order.sort_by(|&i, &j| traffic(&raw[j]).cmp(&traffic(&raw[i])).then((raw[i].0 as u8, raw[i].1, raw[i].2).cmp(&(raw[j].0 as u8, raw[j].1, raw[j].2))));
    let same_side = |l: i64, dl: Vec2, k: i64, dk: Vec2| l == k || related(l, k) || angle_between_deg(dl, dk) < NEAR_PARALLEL_DEG;
    let dup = |k: &Raw, z: &Raw| {
        let pair = |x: &Raw| (x.1.min(x.2), x.1.max(x.2));
        pair(k) == pair(z)
            || (k.0 == z.0
                && (k.3 - z.3).norm() < SAME_ZONE_M
                && ((same_side(k.1, k.4, z.1, z.4) && same_side(k.2, k.5, z.2, z.5)) || (same_side(k.1, k.4, z.2, z.5) && same_side(k.2, k.5, z.1, z.4))))
    };
    let mut kept: Vec<(Raw, Vec<String>)> = Vec::new();
    for &i in &order {
        let z = raw[i];
        match kept.iter_mut().find(|k| dup(&k.0, &z)) {
            Some(k) => {
                let why = if (k.0 .1.min(k.0 .2), k.0 .1.max(k.0 .2)) == (z.1.min(z.2), z.1.max(z.2)) { "the same lanelet pair" } else { "same place, each approach the same lanelet, a successor or near-parallel" };
                let note = format!("{} {}/{} at {:.1} m ({why})", z.0.name(), z.1, z.2, (k.0 .3 - z.3).norm());
                // One seam (consecutive segments' intersection found twice) is no merge.
                if !((k.0 .3 - z.3).norm() < 1e-6 && (k.0 .1, k.0 .2, k.0 .0) == (z.1, z.2, z.0)) {
                    k.1.push(note);
                }
            }
            None => kept.push((z, Vec::new())),
        }
    }
    kept.sort_by(|x, y| (x.0 .0 as u8, x.0 .1, x.0 .2).cmp(&(y.0 .0 as u8, y.0 .1, y.0 .2)));
    let mut out = Vec::new();
    for (i, ((kind, x, y, pt, dx, dy, tx, ty, after), merged)) in kept.into_iter().enumerate() {
        let role = |l: i64| map.lanelets[&l].path_role.as_deref();
        let (rule, x_yields, rule_source) = match rule_between(map, x, y) {
            Some((r, Some(xy), src)) => (r, xy, src),
            found => {
                let (r, src) = found.map_or(("none".to_string(), "no regulatory element".to_string()), |f| (f.0, f.2 + "; equal priority"));
                let xy = match (role(x), role(y)) {
                    (Some("a"), _) | (None, Some("b")) => true,
                    (Some("b"), _) | (None, Some("a")) => false,
                    _ => kind == ZoneKind::Crossing || tx >= ty,
                };
                (r, xy, src)
            }
        };
        let (a, b) = if x_yields { (x, y) } else { (y, x) };
        let id = format!("Z{:02}", i + 1);
        let (ma, na) = movements(map, matched, a, after);
        let (mb, nb) = movements(map, matched, b, after);
        // Each movement, then (with two or more) the set of all: the busiest route
        // (its path's geometry) and every movement's tracks; `stop_on` is the lanelets
        // on which a stop counts (every route's).
        let sides = |ms: &[Movement], tag: char| -> Vec<(String, Option<Movement>, Vec<i64>)> {
            if ms.is_empty() {
                return vec![(format!("{tag}-"), None, Vec::new())];
            }
            let mut v: Vec<(String, Option<Movement>, Vec<i64>)> = ms.iter().enumerate().map(|(k, m)| (format!("{tag}{}", k + 1), Some(m.clone()), m.route.clone())).collect();
            if ms.len() >= 2 {
                let tracks: BTreeSet<usize> = ms.iter().flat_map(|m| m.tracks.iter().copied()).collect();
                let stop_on: BTreeSet<i64> = ms.iter().flat_map(|m| m.route.iter().copied()).collect();
                v.push((format!("{tag}*"), Some(Movement { route: ms[0].route.clone(), tracks: tracks.into_iter().collect() }), stop_on.into_iter().collect()));
            }
            v
        };
        let times_a = approach_times(tracks, matched, recording, a, pt);
        let times_b = approach_times(tracks, matched, recording, b, pt);
        for (la, mva, stop_on) in sides(&ma, 'A') {
            for (lb, mvb, _) in sides(&mb, 'B') {
                let va = mva.as_ref().map_or(&[][..], |m| &m.tracks[..]);
                let vb = mvb.as_ref().map_or(&[][..], |m| &m.tracks[..]);
                let pairs = count_pairs(va, vb, &times_a, &times_b);
                let stopped = mva.as_ref().map_or(0, |m| m.tracks.iter().filter(|&&t| stops_before(&tracks[t], &matched[t], &stop_on, a, pt)).count());
                out.push(Zone {
                    id: id.clone(),
                    movement: format!("{la}{lb}"),
                    kind,
                    point: [pt.x, pt.y],
                    lanelet_a: a,
                    lanelet_b: b,
                    lanelet_after: after,
                    angle_deg: angle_between_deg(dx, dy),
                    rule: rule.clone(),
                    rule_source: rule_source.clone(),
                    route_a: mva.as_ref().map_or(Vec::new(), |m| m.route.clone()),
                    route_b: mvb.as_ref().map_or(Vec::new(), |m| m.route.clone()),
                    tracks_a: va.len(),
                    tracks_b: vb.len(),
                    lanelet_tracks_a: na,
                    lanelet_tracks_b: nb,
                    pairs_5s: pairs,
                    stopped_a: stopped,
                    stop_share_a: (!va.is_empty()).then(|| stopped as f64 / va.len() as f64),
                    merged: merged.clone(),
                });
            }
        }
    }
    out
}

/// Per track: (recording, time of its closest approach to `pt` over its frames on
/// `lane`), None when it does not drive `lane`.
fn approach_times(tracks: &[Track], matched: &[Matched], recording: &[usize], lane: i64, pt: Vec2) -> Vec<Option<(usize, f64)>> {
    tracks
        .iter()
        .zip(matched)
        .zip(recording)
        .map(|((t, m), &r)| {
            t.frames.iter().zip(&m.per_frame).filter(|(_, l)| **l == Some(lane)).min_by(|x, y| (x.0.pos - pt).norm().total_cmp(&(y.0.pos - pt).norm())).map(|(f, _)| (r, f.t_s))
        })
        .collect()
}

/// Pairs of one track of `a` and one of `b`, in the same recording, whose approach
/// times are at most [`PAIR_WINDOW_S`] apart.
fn count_pairs(a: &[usize], b: &[usize], ta: &[Option<(usize, f64)>], tb: &[Option<(usize, f64)>]) -> usize {
    let mut by_rec: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
    for &j in b {
        if let Some((r, t)) = tb[j] {
            by_rec.entry(r).or_default().push(t);
        }
    }
    for v in by_rec.values_mut() {
        v.sort_by(|x, y| x.total_cmp(y));
    }
    a.iter()
        .filter_map(|&i| ta[i])
        .map(|(r, t)| by_rec.get(&r).map_or(0, |v| v.partition_point(|x| *x <= t + PAIR_WINDOW_S) - v.partition_point(|x| *x < t - PAIR_WINDOW_S)))
        .sum()
}

/// Whether a track comes to a stop ([`STOP_SPEED_MPS`]) on `route`'s lanelets within
/// [`STOP_WITHIN_M`] (front bumper) of `pt`, before its closest approach to `pt` on
/// `lane`.
fn stops_before(t: &Track, m: &Matched, route: &[i64], lane: i64, pt: Vec2) -> bool {
    let Some(closest) = t.frames.iter().zip(&m.per_frame).enumerate().filter(|(_, (_, l))| **l == Some(lane)).min_by(|x, y| (x.1 .0.pos - pt).norm().total_cmp(&(y.1 .0.pos - pt).norm())).map(|(k, _)| k) else {
        return false;
    };
    t.frames[..=closest].iter().zip(&m.per_frame).any(|(f, l)| {
        let front = f.pos + Vec2::new(f.psi_rad.cos(), f.psi_rad.sin()) * (t.length_m / 2.0);
        l.is_some_and(|l| route.contains(&l)) && (front - pt).norm() <= STOP_WITHIN_M && f.vel.norm() < STOP_SPEED_MPS
    })
}

/// What "busy" means for `--zone auto:N`, as printed under the zone table.
pub const BUSY_RULE: &str = "busy = pairs_5s (pairs of one track on movement A and one on movement B, in the same recording, reaching the point at most 5 s apart: the candidate pairs); ties: more tracks_a + tracks_b, then lower id and movement; auto:N takes the N busiest zones, each at its busiest movement pair; movement sets (A*, B*: every movement through the lanelet) are not ranked";

/// The zone rows of single movements in order of busyness (see [`BUSY_RULE`]): most
/// pairs first; ties by more tracks on the two movements, then by id and movement.
/// Movement sets (`A*`, `B*`) are left out. Deterministic.
pub fn by_busyness(zones: &[Zone]) -> Vec<&Zone> {
    let mut v: Vec<&Zone> = zones.iter().filter(|z| !z.movement.contains('*')).collect();
    v.sort_by(|x, y| y.pairs_5s.cmp(&x.pairs_5s).then((y.tracks_a + y.tracks_b).cmp(&(x.tracks_a + x.tracks_b))).then(x.id.cmp(&y.id)).then(x.movement.cmp(&y.movement)));
    v
}

/// Busyness rank of each row (1 = busiest; None for a movement set), in the order of `zones`.
pub fn busy_ranks(zones: &[Zone]) -> Vec<Option<usize>> {
    let order = by_busyness(zones);
    zones.iter().map(|z| order.iter().position(|o| o.id == z.id && o.movement == z.movement).map(|p| p + 1)).collect()
}

/// A bad `--zone` or `--zone-at` value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ZoneSelectError {
    #[error("--zone {value:?}: {msg}")]
    Malformed { value: String, msg: String },
    #[error("{map}: no zone {id} ({known})")]
    Unknown { map: String, id: String, known: String },
    #[error("{map}: zone {id} has no movement pair {movement} (its movement pairs: {known})")]
    UnknownMovement { map: String, id: String, movement: String, known: String },
    #[error("{map}: zone {id} {movement}: no vehicle drives lanelet {lanelet} (path {path}), so it has no movement to replay")]
    NotDriven { map: String, id: String, movement: String, lanelet: i64, path: char },
    #[error("--zone-at {value:?}: the nearest zone, {id} at ({x:.1}, {y:.1}), is {dist:.1} m away, more than {max} m")]
    Far { value: String, id: String, x: f64, y: f64, dist: f64, max: f64 },
}

/// One zone row chosen, and the label its domain is named by: the zone id, with
/// `-A1B2` when the movement pair was named.
#[derive(Debug, Clone, PartialEq)]
pub struct Chosen<'z> {
    pub zone: &'z Zone,
    pub label: String,
}

/// The zones a `--zone` list names (see [`select_all`]), as rows.
pub fn select<'z>(zones: &'z [Zone], items: &[String], map: &str) -> Result<Vec<&'z Zone>, ZoneSelectError> {
    Ok(select_all(zones, items, None, map)?.into_iter().map(|c| c.zone).collect())
}

/// The row of zone `id` at `movement` (its busiest row when None).
fn row_of<'z>(zones: &'z [Zone], id: &str, movement: Option<&str>, map: &str) -> Result<&'z Zone, ZoneSelectError> {
    let rows: Vec<&Zone> = zones.iter().filter(|z| z.id == id).collect();
    if rows.is_empty() {
        let mut ids: Vec<&str> = zones.iter().map(|z| z.id.as_str()).collect();
        ids.dedup();
        let known = if zones.is_empty() { "the map has no crossing or merge".to_string() } else { format!("zones: {}", ids.join(", ")) };
        return Err(ZoneSelectError::Unknown { map: map.into(), id: id.into(), known });
    }
    // `*` on a side with one movement is that movement.
    let movement = movement.map(|mv| {
        let mut mv = mv.to_ascii_uppercase();
        for tag in ['A', 'B'] {
            let set = format!("{tag}*");
            if mv.contains(&set) && !rows.iter().any(|z| z.movement.contains(&set)) {
                mv = mv.replace(&set, &format!("{tag}1"));
            }
        }
        mv
    });
    let row = match movement.as_deref() {
        None => by_busyness(zones).into_iter().find(|z| z.id == id).unwrap_or(rows[0]),
        Some(mv) => rows.iter().copied().find(|z| z.movement.eq_ignore_ascii_case(mv)).ok_or_else(|| ZoneSelectError::UnknownMovement {
            map: map.into(),
            id: id.into(),
            movement: mv.into(),
            known: rows.iter().map(|z| z.movement.as_str()).collect::<Vec<_>>().join(", "),
        })?,
    };
    for (path, route, lanelet) in [('A', &row.route_a, row.lanelet_a), ('B', &row.route_b, row.lanelet_b)] {
        if route.is_empty() {
            return Err(ZoneSelectError::NotDriven { map: map.into(), id: id.into(), movement: row.movement.clone(), lanelet, path });
        }
    }
    Ok(row)
}

/// The zone rows a `--zone` list and `--zone-at` name, in the order given, duplicates
/// dropped. An item is a zone id (`Z01`: its busiest movement pair), a zone id and
/// movement pair (`Z01:A2B1`), a lanelet pair (`30027/30031`, either order, optionally
/// `:A2B1`), or `auto:N`, the N busiest zones ([`by_busyness`], each at its busiest
/// movement pair; all of them when the map has fewer). `zone_at` (`X,Y`, optionally
/// `:A2B1`) is the zone whose conflict point is nearest, within [`ZONE_AT_MAX_M`].
/// A chosen movement pair that no vehicle drives on one side is an error. Every item is
/// checked before any is returned; `map` names the map in errors.
pub fn select_all<'z>(zones: &'z [Zone], items: &[String], zone_at: Option<&str>, map: &str) -> Result<Vec<Chosen<'z>>, ZoneSelectError> {
    let mut out: Vec<Chosen> = Vec::new();
    let split = |s: &str| -> (String, Option<String>) {
        match s.split_once(':') {
            Some((a, b)) => (a.trim().to_string(), Some(b.trim().to_string())),
            None => (s.trim().to_string(), None),
        }
    };
    let label = |z: &Zone, mv: &Option<String>| if mv.is_some() { format!("{}-{}", z.id, movement_label(&z.movement)) } else { z.id.clone() };
    for item in items {
        let item_t = item.trim();
        let picked: Vec<Chosen> = if let Some(n) = item_t.strip_prefix("auto:") {
            let n: usize = n.trim().parse().map_err(|_| ZoneSelectError::Malformed { value: item.clone(), msg: format!("N in auto:N must be a positive integer, got {n:?}") })?;
            if n == 0 {
                return Err(ZoneSelectError::Malformed { value: item.clone(), msg: "N in auto:N must be at least 1".into() });
            }
            if zones.is_empty() {
                return Err(ZoneSelectError::Unknown { map: map.into(), id: item.clone(), known: "the map has no crossing or merge".into() });
            }
            let mut ids: Vec<&str> = Vec::new();
            for z in by_busyness(zones) {
                if !ids.contains(&z.id.as_str()) && ids.len() < n {
                    ids.push(&z.id);
                }
            }
            ids.iter().map(|id| row_of(zones, id, None, map).map(|z| Chosen { zone: z, label: z.id.clone() })).collect::<Result<_, _>>()?
        } else if item_t.is_empty() || item_t.starts_with("auto") {
            return Err(ZoneSelectError::Malformed { value: item.clone(), msg: "expected a zone id (Z01, ...) or auto:N, a zone and movement pair (Z01:A1B2) or a lanelet pair (30027/30031)".into() });
        } else {
            let (what, mv) = split(item_t);
            let id = if let Some((x, y)) = what.split_once('/') {
                let lane = |v: &str| v.trim().parse::<i64>().map_err(|_| ZoneSelectError::Malformed { value: item.clone(), msg: format!("a lanelet pair is two lanelet ids X/Y, got {v:?}") });
                let (x, y) = (lane(x)?, lane(y)?);
                zones
                    .iter()
                    .find(|z| (z.lanelet_a, z.lanelet_b) == (x, y) || (z.lanelet_a, z.lanelet_b) == (y, x))
                    .map(|z| z.id.clone())
                    .ok_or_else(|| {
                        let mut pairs: Vec<String> = zones.iter().map(|z| format!("{} {}/{}", z.id, z.lanelet_a, z.lanelet_b)).collect();
                        pairs.dedup();
                        ZoneSelectError::Unknown { map: map.into(), id: format!("of lanelets {x} and {y}"), known: if pairs.is_empty() { "the map has no crossing or merge".into() } else { format!("zones: {}", pairs.join(", ")) } }
                    })?
            } else {
                what.clone()
            };
            let z = row_of(zones, &id, mv.as_deref(), map)?;
            vec![Chosen { zone: z, label: label(z, &mv) }]
        };
        for c in picked {
            if !out.iter().any(|o| o.zone.id == c.zone.id && o.zone.movement == c.zone.movement) {
                out.push(c);
            }
        }
    }
    if let Some(v) = zone_at {
        let (xy, mv) = split(v);
        let bad = || ZoneSelectError::Malformed { value: v.to_string(), msg: "--zone-at takes a point X,Y in the map's metres (optionally :A1B2)".into() };
        let (x, y) = xy.split_once(',').ok_or_else(bad)?;
        let (x, y) = (x.trim().parse::<f64>().map_err(|_| bad())?, y.trim().parse::<f64>().map_err(|_| bad())?);
        if !x.is_finite() || !y.is_finite() {
            return Err(bad());
        }
        let near = zones
            .iter()
            .map(|z| (z, (Vec2::new(z.point[0], z.point[1]) - Vec2::new(x, y)).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.id.cmp(&b.0.id)))
            .ok_or_else(|| ZoneSelectError::Unknown { map: map.into(), id: format!("at {x}, {y}"), known: "the map has no crossing or merge".into() })?;
        if near.1 > ZONE_AT_MAX_M {
            return Err(ZoneSelectError::Far { value: v.to_string(), id: near.0.id.clone(), x: near.0.point[0], y: near.0.point[1], dist: near.1, max: ZONE_AT_MAX_M });
        }
        let z = row_of(zones, &near.0.id, mv.as_deref(), map)?;
        if !out.iter().any(|o| o.zone.id == z.id && o.zone.movement == z.movement) {
            out.push(Chosen { zone: z, label: label(z, &mv) });
        }
    }
    Ok(out)
}

/// How many raw zones were merged into others.
pub fn merged_count(zones: &[Zone]) -> usize {
    let mut seen = BTreeSet::new();
    zones.iter().filter(|z| seen.insert(z.id.clone())).map(|z| z.merged.len()).sum()
}

fn route_text(r: &[i64]) -> String {
    if r.is_empty() { "-".into() } else { r.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(" ") }
}

fn share_text(z: &Zone) -> String {
    z.stop_share_a.map_or("-".into(), |s| format!("{:.0}%", 100.0 * s))
}

/// The zone table as text (one header line, one line per movement pair, the busy and
/// merge rules last). `entry` is the first lanelet of each movement's route.
pub fn format_table(zones: &[Zone]) -> String {
    let mut s = format!(
        "{:<4} {:<4} {:<8} {:>6} {:<12} {:>9} {:>9} {:>7} {:>7} {:>8} {:>8} {:>8} {:>5} {:>4}\n",
        "id", "mvmt", "kind", "angle", "rule", "lanelet_a", "lanelet_b", "entry_a", "entry_b", "tracks_a", "tracks_b", "pairs_5s", "stopA", "busy"
    );
    for (z, r) in zones.iter().zip(busy_ranks(zones)) {
        let entry = |v: &[i64], tag: char| if every_movement(&z.movement, tag) { "*".to_string() } else { v.first().map_or("-".to_string(), |l| l.to_string()) };
        s += &format!(
            "{:<4} {:<4} {:<8} {:>6.1} {:<12} {:>9} {:>9} {:>7} {:>7} {:>8} {:>8} {:>8} {:>5} {:>4}\n",
            z.id, z.movement, z.kind.name(), z.angle_deg, z.rule, z.lanelet_a, z.lanelet_b, entry(&z.route_a, 'A'), entry(&z.route_b, 'B'), z.tracks_a, z.tracks_b, z.pairs_5s, share_text(z), r.map_or("-".to_string(), |r| r.to_string())
        );
    }
    s += &format!("(busy: rank for --zone auto:N; {BUSY_RULE})\n");
    s += &format!("(stopA: share of movement A's tracks below {STOP_SPEED_MPS} m/s within {STOP_WITHIN_M} m before the conflict point; routes in zones.csv)\n");
    s += &format!("({} raw zone(s) merged; {MERGE_RULE})\n", merged_count(zones));
    s
}

/// The zone table as CSV, one row per movement pair (`busy_rank`: 1 = busiest, see
/// [`BUSY_RULE`]; routes as lanelet ids separated by spaces, `-` for none; `merged`: the
/// raw zones merged into the zone, separated by `; `).
pub fn csv_bytes(zones: &[Zone]) -> Vec<u8> {
    let mut s = String::from("id,kind,movement,x_m,y_m,angle_deg,route_a,route_b,lanelet_tracks_a,lanelet_tracks_b,stopped_a,stop_share_a,rule_source,merged,rule,lanelet_a,lanelet_b,tracks_a,tracks_b,pairs_5s,busy_rank\n");
    let q = |t: &str| format!("\"{}\"", t.replace('"', "\"\""));
    for (z, r) in zones.iter().zip(busy_ranks(zones)) {
        s += &format!(
            "{},{},{},{:.3},{:.3},{:.2},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            z.id,
            z.kind.name(),
            z.movement,
            z.point[0],
            z.point[1],
            z.angle_deg,
            route_text(&z.route_a),
            route_text(&z.route_b),
            z.lanelet_tracks_a,
            z.lanelet_tracks_b,
            z.stopped_a,
            z.stop_share_a.map_or(String::new(), |v| format!("{v:.4}")),
            q(&z.rule_source),
            q(&z.merged.join("; ")),
            z.rule,
            z.lanelet_a,
            z.lanelet_b,
            z.tracks_a,
            z.tracks_b,
            z.pairs_5s,
            r.map_or(String::new(), |r| r.to_string())
        );
    }
    s.into_bytes()
}
