//! Lanelet2 OSM maps: nodes (lat/lon, projected with [`UtmProjector`]), ways, lanelet
//! relations (left and right bound) and regulatory elements: `right_of_way` (its
//! `right_of_way` and `yield` lanelets and the signs it `refers` to), and the sign rules
//! `traffic_sign` (on the lanelets that reference it) and `all_way_stop` (its `yield`
//! lanelets and those that reference it), each with the subtypes of its `refers` ways
//! (`type=traffic_sign`); [`sign_kind`] reads German, US and Chinese sign types.
//! Lanelet centerlines and the successor graph.
//!
//! **Direction.** A lanelet is driven along its bounds; where the bounds disagree with
//! their roles (the left bound lies to the right of the bounds' direction, as in some
//! hand-made maps), the lanelet is driven the other way, so that its `left` bound is
//! always on the driver's left.
use super::projection::UtmProjector;
use super::ImportError;
use crate::math::Vec2;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Centerline points are at most this far apart, metres.
pub const RESAMPLE_M: f64 = 1.0;
/// A lanelet follows another when the first's centerline ends within this distance of
/// the second's start, metres (shared bound endpoints are the same node, or nearly).
pub const SUCCESSOR_GAP_M: f64 = 1.0;
/// ... and their directions there differ by at most this, degrees.
pub const SUCCESSOR_TURN_DEG: f64 = 60.0;

/// One lanelet, geometry in the local metric frame.
#[derive(Debug, Clone)]
pub struct Lanelet {
    pub id: i64,
    /// `subtype` tag (`road`, `highway`, `crosswalk`, ...).
    pub subtype: String,
    pub one_way: bool,
    /// Bounds, oriented in the direction of travel.
    pub left: Vec<Vec2>,
    pub right: Vec<Vec2>,
    /// Mean of the bounds (vertex by vertex where the bounds have as many vertices, else
    /// at equal fractions of their lengths), with points at most [`RESAMPLE_M`] apart
    /// (its own vertices kept), in the direction of travel.
    pub centerline: Vec<Vec2>,
    /// Mean distance between the bounds, metres.
    pub width_m: f64,
    /// Regulatory elements the lanelet refers to.
    pub regulatory: Vec<i64>,
    /// `path_role` tag (`a` or `b`): which reference path the lanelet's approach is at
    /// a zone where neither approach has priority (see [`PATH_ROLE_TAG`]).
    pub path_role: Option<String>,
}

/// A lanelet tag (a custom attribute, as lanelet2 allows) naming the role of an
/// approach lanelet at a zone that no `right_of_way` element covers (equal priority:
/// a zipper merge, an all-way stop): `a` for path A, `b` for path B. `export
/// interaction` writes it on the zone's two lanelets with the simulated roles; the
/// importer's zones use it before their geometric choice ([`super::zones::Zone::rule`]).
pub const PATH_ROLE_TAG: &str = "path_role";

impl Lanelet {
    pub fn length_m(&self) -> f64 {
        crate::math::polyline_length(&self.centerline)
    }
}

/// A right-of-way regulatory element.
#[derive(Debug, Clone, PartialEq)]
pub struct RightOfWay {
    pub id: i64,
    pub right_of_way: Vec<i64>,
    pub yield_to: Vec<i64>,
    /// Traffic sign types its `refers` members carry (`de206` stop, `de205` yield,
    /// `usR1-1` stop, `usR1-2` yield, ...; see [`sign_kind`]).
    pub signs: Vec<String>,
}

/// A sign rule without right-of-way roles: a `traffic_sign` element (stop or yield
/// signs on the lanelets that reference it) or an `all_way_stop` element.
#[derive(Debug, Clone, PartialEq)]
pub struct SignRule {
    pub id: i64,
    /// `traffic_sign` or `all_way_stop`.
    pub subtype: String,
    /// The lanelets it applies to: those that reference it (`regulatory_element`
    /// members), and for `all_way_stop` also its `yield` lanelets.
    pub lanelets: Vec<i64>,
    /// Sign types of its `refers` ways (and its own `sign_type` tag, if any).
    pub signs: Vec<String>,
}

/// What a sign type means for priority.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SignKind {
    Yield,
    Stop,
    /// An all-way stop plaque (`usR1-3P`, "ALL WAY"), or a sign type naming one.
    AllWay,
}

/// The meaning of a traffic sign type, case-insensitive: stop = `de206`, `usR1-1`,
/// Chinese 停车让行, or any type containing `stop`; yield = `de205`, `usR1-2`, Chinese
/// 减速让行, or any type containing `yield` or `give_way`; all-way plaque = `usR1-3`,
/// `usR1-3P`, or a type containing `all_way`, `allway`, `all-way` or `4-way` (checked
/// first, so `all_way_stop` is one). Other types (speed limits, `usR4-7` keep right,
/// ...) are `None`.
pub fn sign_kind(sign: &str) -> Option<SignKind> {
    let s = sign.trim().to_ascii_lowercase();
    let code = s.strip_prefix("us").unwrap_or(&s);
    if code == "r1-3" || code == "r1-3p" || ["all_way", "allway", "all-way", "4-way", "4way"].iter().any(|k| s.contains(k)) {
        Some(SignKind::AllWay)
    } else if s == "de206" || code == "r1-1" || s.contains("stop") || sign.contains("停车让行") {
        Some(SignKind::Stop)
    } else if s == "de205" || code == "r1-2" || s.contains("yield") || s.contains("give_way") || s.contains("giveway") || sign.contains("减速让行") {
        Some(SignKind::Yield)
    } else {
        None
    }
}

/// A parsed map.
#[derive(Debug, Clone)]
pub struct LaneletMap {
    /// By id.
    pub lanelets: BTreeMap<i64, Lanelet>,
    pub right_of_way: Vec<RightOfWay>,
    /// `traffic_sign` and `all_way_stop` elements with their signs.
    pub sign_rules: Vec<SignRule>,
    /// Lanelet id -> the lanelets that follow it, sorted.
    pub successors: BTreeMap<i64, Vec<i64>>,
    /// Bounding box of all lanelet bounds: (min, max), metres.
    pub bbox: (Vec2, Vec2),
}

fn attr<'a>(path: &Path, n: roxmltree::Node<'a, 'a>, name: &str) -> Result<&'a str, ImportError> {
    n.attribute(name).ok_or_else(|| ImportError::map(path, format!("{} at byte {}: missing attribute {name}", n.tag_name().name(), n.range().start)))
}

fn id_of(path: &Path, n: roxmltree::Node) -> Result<i64, ImportError> {
    let s = attr(path, n, "id")?;
    s.parse().map_err(|_| ImportError::map(path, format!("{} id {s:?} is not an integer", n.tag_name().name())))
}

fn tags<'a>(n: roxmltree::Node<'a, 'a>) -> HashMap<&'a str, &'a str> {
    n.children().filter(|c| c.has_tag_name("tag")).filter_map(|c| Some((c.attribute("k")?, c.attribute("v")?))).collect()
}

/// Reads a lanelet2 OSM map, projecting with INTERACTION's projector.
pub fn read_map(path: &Path) -> Result<LaneletMap, ImportError> {
    let text = std::fs::read_to_string(path).map_err(|e| ImportError::io(path, e))?;
    parse_map(path, &text, &UtmProjector::interaction())
}

/// Parses a lanelet2 OSM document (`path` names it in errors).
pub fn parse_map(path: &Path, text: &str, proj: &UtmProjector) -> Result<LaneletMap, ImportError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| ImportError::map(path, format!("not XML: {e}")))?;
    let root = doc.root_element();
    if !root.has_tag_name("osm") {
        return Err(ImportError::map(path, format!("root element is <{}>, not <osm>", root.tag_name().name())));
    }
    let mut nodes: HashMap<i64, Vec2> = HashMap::new();
    let mut ways: HashMap<i64, (Vec<i64>, HashMap<&str, &str>)> = HashMap::new();
    for n in root.children().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "node" => {
                let id = id_of(path, n)?;
                let coord = |k: &str| -> Result<f64, ImportError> {
                    let s = attr(path, n, k)?;
                    s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| ImportError::map(path, format!("node {id}: {k} {s:?} is not a number")))
                };
                let (lat, lon) = (coord("lat")?, coord("lon")?);
                let (x, y) = proj.forward(lat, lon);
                nodes.insert(id, Vec2::new(x, y));
            }
            "way" => {
                let id = id_of(path, n)?;
                let mut refs = Vec::new();
                for nd in n.children().filter(|c| c.has_tag_name("nd")) {
                    let r = attr(path, nd, "ref")?;
                    refs.push(r.parse::<i64>().map_err(|_| ImportError::map(path, format!("way {id}: node ref {r:?} is not an integer")))?);
                }
                ways.insert(id, (refs, tags(n)));
            }
            _ => {}
        }
    }
    let way_pts = |rel: i64, wid: i64| -> Result<Vec<Vec2>, ImportError> {
        let (refs, _) = ways.get(&wid).ok_or_else(|| ImportError::map(path, format!("relation {rel}: way {wid} is not in the map")))?;
        let pts = refs
            .iter()
            .map(|r| nodes.get(r).copied().ok_or_else(|| ImportError::map(path, format!("way {wid}: node {r} is not in the map"))))
            .collect::<Result<Vec<_>, _>>()?;
        if pts.len() < 2 {
            return Err(ImportError::map(path, format!("relation {rel}: way {wid} has fewer than 2 nodes")));
        }
        Ok(pts)
    };
    let mut lanelets = BTreeMap::new();
    let mut right_of_way = Vec::new();
    let mut sign_rules = Vec::new();
    for r in root.children().filter(|n| n.has_tag_name("relation")) {
        let id = id_of(path, r)?;
        let t = tags(r);
        let members: Vec<(&str, &str, i64)> = r
            .children()
            .filter(|c| c.has_tag_name("member"))
            .map(|m| {
                let rf = attr(path, m, "ref")?;
                let rf = rf.parse::<i64>().map_err(|_| ImportError::map(path, format!("relation {id}: member ref {rf:?} is not an integer")))?;
                Ok((m.attribute("type").unwrap_or(""), m.attribute("role").unwrap_or(""), rf))
            })
            .collect::<Result<_, ImportError>>()?;
        match t.get("type").copied() {
            Some("lanelet") => {
                let bound = |role: &str| -> Result<Vec<Vec2>, ImportError> {
                    let wid = members.iter().find(|m| m.0 == "way" && m.1 == role).map(|m| m.2).ok_or_else(|| ImportError::map(path, format!("lanelet {id}: no {role} bound")))?;
                    way_pts(id, wid)
                };
                let (left, right) = (bound("left")?, bound("right")?);
                let regulatory = members.iter().filter(|m| m.1 == "regulatory_element").map(|m| m.2).collect();
                let one_way = t.get("one_way").is_none_or(|v| *v != "no");
                let role = match t.get(PATH_ROLE_TAG).copied() {
                    None => None,
                    Some(v @ ("a" | "b")) => Some(v.to_string()),
                    Some(v) => return Err(ImportError::map(path, format!("lanelet {id}: tag {PATH_ROLE_TAG}={v:?} is neither \"a\" nor \"b\""))),
                };
                let mut l = make_lanelet(id, t.get("subtype").unwrap_or(&"road").to_string(), one_way, left, right, regulatory);
                l.path_role = role;
                lanelets.insert(id, l);
            }
            Some("regulatory_element") => {
                let role = |name: &str| members.iter().filter(|m| m.1 == name && m.0 == "relation").map(|m| m.2).collect::<Vec<_>>();
                let mut signs: Vec<String> = members
                    .iter()
                    .filter(|m| m.1 == "refers" && m.0 == "way")
                    .filter_map(|m| ways.get(&m.2))
                    .filter_map(|(_, wt)| wt.get("subtype").map(|s| s.to_string()))
                    .collect();
                match t.get("subtype").copied() {
                    Some("right_of_way") => right_of_way.push(RightOfWay { id, right_of_way: role("right_of_way"), yield_to: role("yield"), signs }),
                    Some(sub @ ("traffic_sign" | "all_way_stop")) => {
                        if let Some(st) = t.get("sign_type") {
                            signs.push(st.to_string());
                        }
                        sign_rules.push(SignRule { id, subtype: sub.to_string(), lanelets: if sub == "all_way_stop" { role("yield") } else { Vec::new() }, signs });
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
    // Sign rules apply to the lanelets that reference them.
    for r in &mut sign_rules {
        r.lanelets.extend(lanelets.values().filter(|l| l.regulatory.contains(&r.id)).map(|l| l.id));
        r.lanelets.sort();
        r.lanelets.dedup();
    }
    lanelets.retain(|_, l| l.subtype != "crosswalk" && l.subtype != "walkway");
    if lanelets.is_empty() {
        return Err(ImportError::map(path, "no lanelets (relations with type=lanelet) in the map"));
    }
    let mut lo = Vec2::new(f64::MAX, f64::MAX);
    let mut hi = Vec2::new(f64::MIN, f64::MIN);
    for p in lanelets.values().flat_map(|l| l.left.iter().chain(&l.right)) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let successors = successor_graph(&lanelets);
    Ok(LaneletMap { lanelets, right_of_way, sign_rules, successors, bbox: (lo, hi) })
}

/// The polyline with points inserted so that no segment is longer than `step`; its
/// own vertices are kept, so the result is the same line (no corner is cut).
pub fn densify(p: &[Vec2], step: f64) -> Vec<Vec2> {
    let mut out = vec![p[0]];
    for w in p.windows(2) {
        let k = ((w[1] - w[0]).norm() / step).ceil().max(1.0) as usize;
        out.extend((1..=k).map(|i| w[0] + (w[1] - w[0]) * (i as f64 / k as f64)));
    }
    out
}

fn make_lanelet(id: i64, subtype: String, one_way: bool, mut left: Vec<Vec2>, mut right: Vec<Vec2>, regulatory: Vec<i64>) -> Lanelet {
    // Align the right bound with the left one.
    let (l0, l1) = (left[0], *left.last().unwrap());
    if (right[0] - l0).norm() + (*right.last().unwrap() - l1).norm() > (*right.last().unwrap() - l0).norm() + (right[0] - l1).norm() {
        right.reverse();
    }
    // Mean of the bounds: vertex by vertex where they have as many vertices (bounds
    // offset from one line, as `export interaction` writes them: the mean is that line
    // exactly, where equal fractions of two bounds of different lengths drift along a
    // curve), else sampled at the same fractions of their lengths.
    let n = 2 + ((crate::math::polyline_length(&left).max(crate::math::polyline_length(&right))) / RESAMPLE_M).ceil() as usize;
    let (fl, fr) = (crate::math::frenet::FrenetPath::new(left.clone(), 0.0), crate::math::frenet::FrenetPath::new(right.clone(), 0.0));
    let mut center: Vec<Vec2> = if left.len() == right.len() {
        let mut c: Vec<Vec2> = Vec::with_capacity(left.len());
        for p in left.iter().zip(&right).map(|(l, r)| (l + r) / 2.0) {
            if c.last().is_none_or(|q| (q - p).norm() > 1e-9) {
                c.push(p);
            }
        }
        if c.len() < 2 { vec![(left[0] + right[0]) / 2.0, (*left.last().unwrap() + *right.last().unwrap()) / 2.0] } else { c }
    } else {
        (0..n).map(|i| {
            let u = i as f64 / (n - 1) as f64;
            (fl.point_at(u * fl.length_m()) + fr.point_at(u * fr.length_m())) / 2.0
        }).collect()
    };
    // The left bound must lie to the left of travel.
    let (nc, mid) = (center.len(), center.len() / 2);
    let dir = center[(mid + 1).min(nc - 1)] - center[mid.saturating_sub(1)];
    let off = fl.point_at(0.5 * fl.length_m()) - fr.point_at(0.5 * fr.length_m());
    if dir.x * off.y - dir.y * off.x < 0.0 {
        center.reverse();
        left.reverse();
        right.reverse();
    }
    let width_m = (0..n).map(|i| {
        let u = i as f64 / (n - 1) as f64;
        (fl.point_at(u * fl.length_m()) - fr.point_at(u * fr.length_m())).norm()
    }).sum::<f64>() / n as f64;
    let centerline = densify(&center, RESAMPLE_M);
    Lanelet { id, subtype, one_way, left, right, centerline, width_m, regulatory, path_role: None }
}

fn end_dir(p: &[Vec2], start: bool) -> Vec2 {
    let k = p.len();
    let d = if start { p[1] - p[0] } else { p[k - 1] - p[k - 2] };
    d / d.norm().max(1e-12)
}

fn successor_graph(lanelets: &BTreeMap<i64, Lanelet>) -> BTreeMap<i64, Vec<i64>> {
    let mut out = BTreeMap::new();
    for (&a, la) in lanelets {
        let end = *la.centerline.last().unwrap();
        let da = end_dir(&la.centerline, false);
        let succ: Vec<i64> = lanelets
            .iter()
            .filter(|(&b, lb)| b != a && (lb.centerline[0] - end).norm() <= SUCCESSOR_GAP_M && crate::math::angle_between_deg(da, end_dir(&lb.centerline, true)) <= SUCCESSOR_TURN_DEG)
            .map(|(&b, _)| b)
            .collect();
        out.insert(a, succ);
    }
    out
}

impl LaneletMap {
    /// The lanelets that lead into `id`, sorted.
    pub fn predecessors(&self, id: i64) -> Vec<i64> {
        self.successors.iter().filter(|(_, s)| s.contains(&id)).map(|(&p, _)| p).collect()
    }
}
