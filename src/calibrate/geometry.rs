//! The twin's road, measured and not fitted: from the recorded zone's map and tracks
//! ([`crate::recorded::geometry`]) the start domain takes the geometry (a roundabout's
//! ring radius, leg positions, conflict leg, path B's entry leg, approach length and
//! lanes; the intersect angle; path A's length), the speed limit, the rule and the
//! demand. The twin's net is then built and measured with the net measurement every
//! built domain records (`netxml`, as `nets show` prints it) and corrected until it
//! measures within [`ANGLE_TOL_DEG`] of the recorded intersect angle and
//! [`PATH_TOL_M`] of both recorded path lengths (to the conflict point), at most
//! [`MAX_BUILDS`] builds: netconvert's junction shapes shift the measured values by a
//! few metres and degrees from the parameters, so each build's residual is added to
//! the parameter it measures. A recorded domain without a map (a simulated one) keeps
//! the start domain's road.
use super::CalibrateError;
use crate::recorded::geometry::ZoneGeometry;
use crate::scenario::{Domain, Speed};
use crate::topology::{Rule, TopologySpec};
use serde::{Deserialize, Serialize};

pub const ANGLE_TOL_DEG: f64 = 3.0;
pub const PATH_TOL_M: f64 = 5.0;
pub const MAX_BUILDS: usize = 4;

/// The twin's net measured against the recorded zone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetCheck {
    pub recorded_angle_deg: f64,
    pub twin_angle_deg: f64,
    pub recorded_path_a_m: f64,
    pub twin_path_a_m: f64,
    pub recorded_path_b_m: f64,
    pub twin_path_b_m: f64,
    /// Within both tolerances.
    pub within: bool,
    /// Nets built to get there.
    pub builds: usize,
}

impl NetCheck {
    pub fn summary(&self) -> String {
        format!(
            "intersect angle {:.1} deg (recorded {:.1}), path A {:.1} m (recorded {:.1}), path B {:.1} m (recorded {:.1}): {} ({} net build(s); tolerances {ANGLE_TOL_DEG} deg, {PATH_TOL_M} m)",
            self.twin_angle_deg,
            self.recorded_angle_deg,
            self.twin_path_a_m,
            self.recorded_path_a_m,
            self.twin_path_b_m,
            self.recorded_path_b_m,
            if self.within { "within tolerance" } else { "OUT OF TOLERANCE" },
            self.builds
        )
    }
}

/// What the twin's road came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Road {
    /// One line per value: what it is and where it came from.
    pub provenance: Vec<String>,
    pub geometry: Option<ZoneGeometry>,
    pub check: Option<NetCheck>,
}

impl Road {
    pub fn kept() -> Road {
        Road { provenance: vec!["geometry, speed limit, rule, demand: the start domain's (the recorded domain has no map: not an import)".into()], geometry: None, check: None }
    }
}

fn r2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

/// The start domain with the road of the recorded zone `g`. Refuses a start domain of
/// another topology kind than the zone's (one error, naming both).
pub fn from_map(start: &Domain, place: &str, g: &ZoneGeometry) -> Result<(Domain, Vec<String>), CalibrateError> {
    let zone = format!("{} {} of {}", g.zone, g.movement, g.map.display());
    if start.topology.kind() != g.topology_kind {
        return Err(CalibrateError::Option {
            option: "--start",
            item: place.to_string(),
            msg: format!(
                "is a {} domain, but the recorded zone ({zone}) is a {}{}: start from a domain of the zone's kind, whose road the calibration then sets from the map",
                start.topology.kind(),
                g.topology_kind,
                if g.topology_kind == "roundabout" { String::new() } else { format!(" (no ring of the map passes its conflict point; the zone is a {})", g.zone_kind) }
            ),
        });
    }
    let mut d = start.clone();
    let mut prov = Vec::new();
    let src = g.domain_json.display();
    d.intersect_angle_deg = r2(g.intersect_angle_deg);
    prov.push(format!("intersect angle {} deg: the zone's, at its conflict point on the map ({src})", d.intersect_angle_deg));
    d.path_length_m = r2(g.path_a_m.max(20.0));
    prov.push(format!("path A length {} m: the recorded path A to the conflict point ({:.2} m; corrected below to measure so on the net)", d.path_length_m, g.path_a_m));
    if let (TopologySpec::Roundabout(t), Some(ring)) = (&mut d.topology, &g.ring) {
        // SUMO lays an edge's lanes to the right of its line (outward on a
        // counter-clockwise ring): the edge's radius is the driven lanes' less half
        // their width.
        let half_width = g.lanes as f64 * crate::recorded::export_map::SUMO_DEFAULT_LANE_WIDTH_M / 2.0;
        t.radius_m = r2(ring.radius_m - half_width);
        t.legs_deg = ring.legs_deg.clone();
        t.conflict_leg = ring.conflict_leg;
        t.path_b_leg = ring.path_b_leg;
        t.lanes = g.lanes;
        prov.push(format!(
            "ring radius {} m (edge line; its lane's centre at {} m): circle fitted to the ring's {} lanelets, centre ({}, {}) (rms {} m, {})",
            t.radius_m,
            ring.radius_m,
            ring.lanelets.len(),
            ring.centre[0],
            ring.centre[1],
            ring.rms_m,
            if ring.counter_clockwise { "driven counter-clockwise" } else { "driven clockwise: the twin is its mirror image" }
        ));
        prov.push(format!("legs {:?} deg (conflict leg {}): where lanelets join the ring on the map, entries within 13 m of ring merged", ring.legs_deg, ring.conflict_leg));
        match (ring.path_b_leg, ring.path_b_ring_m) {
            (Some(k), Some(arc)) => {
                t.approach_length_m = r2((g.path_b_m - arc).max(20.0));
                prov.push(format!(
                    "path B enters at leg {k} (where its route joins the ring); approach length {} m: the recorded path B ({:.2} m) less the ring arc to the conflict leg ({arc} m), every other leg and exit the same",
                    t.approach_length_m, g.path_b_m
                ));
            }
            _ => prov.push(format!("path B: two ring edges upstream (its route lies on the ring); approach length {} m: the start domain's", t.approach_length_m)),
        }
        prov.push(format!("lanes {}: lanelets side by side at the conflict point on the map", g.lanes));
    }
    match &g.speed_limit {
        Some(s) => {
            let sp = Speed::try_from(s.clone()).map_err(|e| CalibrateError::Recorded { path: g.map.clone(), msg: format!("{}: {e}", g.speed_limit_source) })?;
            d.speed_limit = sp;
            d.speed_limit_mps = sp.mps();
            prov.push(format!("speed limit {}: {}", String::from(sp), g.speed_limit_source));
        }
        None => prov.push(format!("speed limit {}: the start domain's ({})", String::from(d.speed_limit), g.speed_limit_source)),
    }
    let rule = match g.rule.as_str() {
        "yield" => Some(Rule::Yield),
        "stop" => Some(Rule::Stop),
        "all_way_stop" => Some(Rule::AllwayStop),
        _ => None,
    };
    match (rule, g.topology_kind.as_str()) {
        (Some(r), _) => {
            d.rule = r;
            prov.push(format!("rule {}: the map's ({})", g.rule, g.rule_source));
        }
        (None, "roundabout") => {
            d.rule = Rule::Yield;
            prov.push(format!("rule yield: the map gives {} ({}); a roundabout entry yields to the ring", g.rule, g.rule_source));
        }
        (None, _) => prov.push(format!("rule {:?}: the start domain's (the map gives {}: {})", d.rule, g.rule, g.rule_source).to_lowercase()),
    }
    // Demand: one rate on every leg. At a roundabout the rate is the one that makes the
    // ring's flow through the conflict junction (path B, the traffic A yields to) the
    // recorded one; elsewhere the entry's (path A's) flow.
    let ring_factor = match &d.topology {
        TopologySpec::Roundabout(t) => {
            let n = t.legs_deg.len();
            let shares = d.demand.turn_shares.clone().unwrap_or_else(|| vec![1.0 / (n - 1) as f64; n - 1]);
            // A vehicle from j legs upstream drives through the junction when it leaves
            // at a later exit than the j-th.
            Some((1..n).map(|j| shares.iter().skip(j).sum::<f64>()).sum::<f64>())
        }
        _ => None,
    };
    match ring_factor {
        Some(f) if g.flow_b_veh_h > 0.0 && f > 0.0 => {
            d.demand.veh_per_hour = r2(g.flow_b_veh_h / f);
            prov.push(format!(
                "demand {} veh/h per leg: the recorded flow through lanelet B ({} veh/h, tracks per hour of recording: {} recordings, {:.0} s) over the share of each leg's traffic that drives through the conflict junction on the ring ({f:.3}, from the legs and the turn shares {:?}); the entry's recorded flow, {} veh/h through lanelet A, is not matched (one rate for every leg)",
                d.demand.veh_per_hour, g.flow_b_veh_h, g.recordings, g.recorded_s, d.demand.turn_shares, g.flow_a_veh_h
            ));
        }
        _ if g.flow_a_veh_h > 0.0 => {
            d.demand.veh_per_hour = g.flow_a_veh_h;
            prov.push(format!(
                "demand {} veh/h per approach: the tracks through lanelet A per hour of recording ({} recordings, {:.0} s); through lanelet B: {} veh/h",
                g.flow_a_veh_h, g.recordings, g.recorded_s, g.flow_b_veh_h
            ));
        }
        _ => prov.push(format!("demand {} veh/h: the start domain's (no recorded flow)", d.demand.veh_per_hour)),
    }
    d.topology.validate(d.intersect_angle_deg, d.path_length_m, d.rule).map_err(|e| CalibrateError::Option {
        option: "--start",
        item: place.to_string(),
        msg: format!("the road measured from {zone} cannot be built as a {}: {} {}", d.topology.kind(), e.field, e.msg),
    })?;
    Ok((d, prov))
}

/// Builds `d`'s net in `root` and measures it against the recorded zone `g`.
pub fn check(env: &crate::pyenv::SumoEnv, root: &std::path::Path, d: &Domain, g: &ZoneGeometry, builds: usize) -> Result<NetCheck, CalibrateError> {
    let dir = crate::netgen::build_domain(env, root, "twin-geometry", d).map_err(|e| CalibrateError::Simulation(format!("building the twin's net: {e}")))?;
    let rec = crate::netgen::DomainRecord::load(&dir).map_err(|e| CalibrateError::Simulation(e.to_string()))?;
    let m = &rec.geometry;
    let mut c = NetCheck {
        recorded_angle_deg: r2(g.intersect_angle_deg),
        twin_angle_deg: r2(m.intersect_angle_deg),
        recorded_path_a_m: r2(g.path_a_m),
        twin_path_a_m: r2(m.path_a.conflict_s_m),
        recorded_path_b_m: r2(g.path_b_m),
        twin_path_b_m: r2(m.path_b.conflict_s_m),
        within: false,
        builds,
    };
    c.within = (c.twin_angle_deg - c.recorded_angle_deg).abs() <= ANGLE_TOL_DEG && (c.twin_path_a_m - c.recorded_path_a_m).abs() <= PATH_TOL_M && (c.twin_path_b_m - c.recorded_path_b_m).abs() <= PATH_TOL_M;
    Ok(c)
}

/// [`check`] once, in a temporary directory (`d` as it is, uncorrected).
pub fn check_once(d: &Domain, g: &ZoneGeometry) -> Result<NetCheck, CalibrateError> {
    let env = crate::pyenv::SumoEnv::discover().map_err(|e| CalibrateError::Simulation(e.to_string()))?;
    let tmp = tempfile::tempdir().map_err(|e| CalibrateError::Io { path: std::env::temp_dir(), msg: e.to_string() })?;
    check(&env, tmp.path(), d, g, 1)
}

/// Builds the twin's net in a temporary directory, measures it, and corrects the
/// parameters by the residuals until within 40% of each tolerance (a margin), at most
/// [`MAX_BUILDS`] builds. Path B's length is corrected only where path B starts on a
/// leg's entry (`path_b_leg`: through the approach length).
pub fn settle(mut d: Domain, g: &ZoneGeometry) -> Result<(Domain, NetCheck), CalibrateError> {
    let env = crate::pyenv::SumoEnv::discover().map_err(|e| CalibrateError::Simulation(e.to_string()))?;
    let tmp = tempfile::tempdir().map_err(|e| CalibrateError::Io { path: std::env::temp_dir(), msg: e.to_string() })?;
    let mut builds = 0;
    loop {
        builds += 1;
        let c = check(&env, tmp.path(), &d, g, builds)?;
        let (da, dpa, dpb) = (c.recorded_angle_deg - c.twin_angle_deg, c.recorded_path_a_m - c.twin_path_a_m, c.recorded_path_b_m - c.twin_path_b_m);
        let b_settable = matches!(&d.topology, TopologySpec::Roundabout(t) if t.path_b_leg.is_some());
        let good = da.abs() <= 0.4 * ANGLE_TOL_DEG && dpa.abs() <= 0.4 * PATH_TOL_M && (dpb.abs() <= 0.4 * PATH_TOL_M || !b_settable);
        if good || builds >= MAX_BUILDS {
            return Ok((d, c));
        }
        d.intersect_angle_deg = r2((d.intersect_angle_deg + da).clamp(10.0, 160.0));
        d.path_length_m = r2((d.path_length_m + dpa).max(20.0));
        if let TopologySpec::Roundabout(t) = &mut d.topology {
            if t.path_b_leg.is_some() {
                t.approach_length_m = r2((t.approach_length_m + dpb).max(20.0));
            }
        }
    }
}
