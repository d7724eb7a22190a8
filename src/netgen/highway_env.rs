//! highway-env domains: what the backend can express ([`check_expressible`]), the
//! driver population mapped onto IDM/MOBIL parameters ([`IdmDriver`]), and the domain
//! directory: `road.json` (the road of [`super::hwy_road`], its routes and Poisson
//! rates, the yield points, the drawn drivers, the seed: everything a run loads),
//! `domain.json` (the same [`Geometry`] as a SUMO domain: conflict point, both
//! reference paths as polylines with their lanes) and `map.svg`/`map.png`.
use super::hwy_road::{self, Lane, Road, Route, YieldPoint};
use super::netxml::Geometry;
use super::{DomainRecord, Files, NetgenError, DOMAIN_JSON};
use crate::math::Vec2;
use crate::pyenv::SumoEnv;
use crate::scenario::{Domain, Drawn};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use crate::sim::highway_env::ROAD_FILE;

/// One driver type as highway-env parameters (see the README's mapping table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdmDriver {
    /// Desired speed as a multiple of the lane's speed limit (`speedFactor`).
    pub speed_factor: f64,
    /// Std of the per-vehicle speed factor, relative (`speedDev`).
    pub speed_dev: f64,
    /// IDM `TIME_WANTED`, s (`tau`).
    pub time_wanted_s: f64,
    /// IDM `COMFORT_ACC_MAX`, m/s^2 (`accel`).
    pub comfort_acc_mps2: f64,
    /// IDM `-COMFORT_ACC_MIN`, m/s^2 (`decel`).
    pub comfort_dec_mps2: f64,
    /// Bumper-to-bumper standstill gap, m (`minGap`; IDM `DISTANCE_WANTED` = this + length).
    pub min_gap_m: f64,
    /// Random deceleration (Krauss-like dawdling): each step, with this weight, the
    /// acceleration is lowered by up to `sigma x accel` (`sigma`).
    pub dawdle: f64,
    /// Accepted time gap to a foe at a yield or stop line, s (`jmTimegapMinor`).
    pub accept_gap_s: f64,
    /// Waiting shrinks the accepted gap: by `impatience x min(wait / 10 s, 1)` (`impatience`).
    pub impatience: f64,
    /// Time stopped at a stop line, s (`jmStopSignWait`).
    pub stop_wait_s: f64,
    /// Probability of ignoring a foe slower than `ignore_foe_speed_mps` (`jmIgnoreFoeProb`).
    pub ignore_foe_prob: f64,
    pub ignore_foe_speed_mps: f64,
    /// MOBIL `POLITENESS` (`lcCooperative`).
    pub politeness: f64,
    /// MOBIL `LANE_CHANGE_MAX_BRAKING_IMPOSED`, m/s^2 (2 x `lcAssertive`).
    pub lc_max_braking_mps2: f64,
}

impl IdmDriver {
    /// Maps one drawn driver type (SUMO names); parameters not drawn take SUMO's defaults.
    pub fn from_drawn(t: &[(&'static str, Drawn)]) -> IdmDriver {
        let get = |k: &str, def: f64| t.iter().find(|(n, _)| *n == k).and_then(|(_, v)| if let Drawn::Num(x) = v { Some(*x) } else { None }).unwrap_or(def);
        IdmDriver {
            speed_factor: get("speedFactor", 1.0),
            speed_dev: get("speedDev", 0.1),
            time_wanted_s: get("tau", 1.0),
            comfort_acc_mps2: get("accel", 2.6),
            comfort_dec_mps2: get("decel", 4.5),
            min_gap_m: get("minGap", 2.5),
            dawdle: get("sigma", 0.5),
            accept_gap_s: get("jmTimegapMinor", 1.0),
            impatience: get("impatience", 0.0),
            stop_wait_s: get("jmStopSignWait", 1.0),
            ignore_foe_prob: get("jmIgnoreFoeProb", 0.0),
            ignore_foe_speed_mps: get("jmIgnoreFoeSpeed", 0.0),
            politeness: get("lcCooperative", 1.0),
            lc_max_braking_mps2: 2.0 * get("lcAssertive", 1.0),
        }
    }
}

/// `road.json`: everything a highway-env run loads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoadFile {
    pub domain: String,
    pub step_s: f64,
    pub lane_width_m: f64,
    /// Seed of the run (demand and driver randomness).
    pub seed: u32,
    /// Vehicles arrive until this time, seconds.
    pub demand_end_s: f64,
    pub lanes: Vec<Lane>,
    pub routes: Vec<Route>,
    pub yields: Vec<YieldPoint>,
    pub drivers: Vec<IdmDriver>,
    /// Route id -> reference path it follows through the conflict point (0 = A, 1 = B).
    pub route_paths: std::collections::BTreeMap<String, u8>,
}

/// The highway-env seed of a domain (31 bits, like SUMO's).
pub fn run_seed(d: &Domain) -> u32 {
    (crate::util::derive_seed(d.seed, "highway-env") % (1 << 31)) as u32
}

/// The road file of a domain whose vehicles arrive until `demand_end_s`.
pub fn road_file(d: &Domain, road: &Road, demand_end_s: f64) -> RoadFile {
    let mut rng = rand::rngs::StdRng::seed_from_u64(crate::util::derive_seed(d.seed, "drivers"));
    let drivers = d.drivers.draw(&mut rng).iter().map(|t| IdmDriver::from_drawn(t)).collect();
    let follows = |edges: &[String], path: &[String]| -> bool {
        // The two edges around the conflict point, in a row.
        let k = path.iter().position(|e| e.starts_with(':')).unwrap_or(0);
        let key = (&path[k], &path.get(k + 1).unwrap_or(&path[k]));
        edges.windows(2).any(|w| &w[0] == key.0 && &w[1] == *key.1)
    };
    let key_b = |edges: &[String]| {
        // Path B's last ':' lane (the one through the conflict point) and the next.
        let k = road.path_b.iter().rposition(|e| e.starts_with(':')).unwrap_or(0);
        edges.windows(2).any(|w| w[0] == road.path_b[k] && road.path_b.get(k + 1).is_some_and(|n| &w[1] == n))
    };
    let route_paths = road
        .routes
        .iter()
        .filter_map(|r| {
            if follows(&r.edges, &road.path_a) {
                Some((r.id.clone(), 0))
            } else if key_b(&r.edges) {
                Some((r.id.clone(), 1))
            } else {
                None
            }
        })
        .collect();
    RoadFile {
        domain: d.name.clone(),
        step_s: super::STEP_S,
        lane_width_m: hwy_road::LANE_WIDTH_M,
        seed: run_seed(d),
        demand_end_s,
        lanes: road.lanes.clone(),
        routes: road.routes.clone(),
        yields: road.yields.clone(),
        drivers,
        route_paths,
    }
}

/// highway-env's version as installed in the venv (from its `dist-info`).
pub fn highway_env_version(env: &SumoEnv) -> String {
    std::fs::read_dir(&env.site_packages)
        .ok()
        .and_then(|rd| {
            rd.filter_map(|e| e.ok())
                .filter_map(|e| e.file_name().to_str().map(str::to_string))
                .find_map(|n| n.strip_prefix("highway_env-").and_then(|r| r.strip_suffix(".dist-info")).map(str::to_string))
        })
        .unwrap_or_else(|| "unknown".into())
}

/// Builds a highway-env domain directory under `root/<suite>/<name>` (temporary
/// directory beside it, then renamed). Returns its path.
pub fn build_domain(env: &SumoEnv, root: &Path, suite: &str, d: &Domain) -> Result<PathBuf, NetgenError> {
    let io = |path: &Path, cause| NetgenError::Io { domain: d.name.clone(), path: path.to_path_buf(), cause };
    let final_dir = super::domain_dir(root, suite, &d.name);
    let parent = final_dir.parent().unwrap().to_path_buf();
    std::fs::create_dir_all(&parent).map_err(|e| io(&parent, e))?;
    let tmp = crate::util::temp_dir_in(&parent, &format!(".{}.", d.name)).map_err(|e| io(&parent, e))?;
    let dir = tmp.path();
    let bad = |msg: String| NetgenError::BadDir { path: final_dir.clone(), msg: format!("domain {}: {msg}", d.name) };
    let road = hwy_road::build(d).map_err(bad)?;
    let geometry = hwy_road::geometry(&road, d.speed_limit_mps, d.rule).map_err(bad)?;
    let rf = road_file(d, &road, d.duration_s);
    let write = |name: &str, text: &str| std::fs::write(dir.join(name), text).map_err(|e| io(&dir.join(name), e));
    write(ROAD_FILE, &(serde_json::to_string_pretty(&rf).unwrap() + "\n"))?;
    let lines = lane_lines(&road.lanes);
    super::map::draw_lanes(&lines, &geometry, d, &dir.join("map.svg"), &dir.join("map.png")).map_err(|msg| NetgenError::Map { domain: d.name.clone(), msg })?;
    let rec = DomainRecord {
        suite: suite.to_string(),
        domain: d.clone(),
        sumo_version: format!("highway-env {}", highway_env_version(env)),
        generator: format!("ctsdg-sim {}", env!("CARGO_PKG_VERSION")),
        files: Files { net: ROAD_FILE.into(), routes: ROAD_FILE.into(), sumocfg: ROAD_FILE.into(), map_svg: "map.svg".into(), map_png: "map.png".into() },
        geometry,
    };
    write(DOMAIN_JSON, &(serde_json::to_string_pretty(&rec).unwrap() + "\n"))?;
    crate::util::replace_dir(tmp, &final_dir).map_err(|e| io(&final_dir, e))?;
    Ok(final_dir)
}

/// Every lane as (id, polyline) for the map, sorted by id.
pub fn lane_lines(lanes: &[Lane]) -> Vec<(String, Vec<Vec2>)> {
    let mut v: Vec<(String, Vec<Vec2>)> = lanes.iter().map(|l| (l.id.clone(), l.shape.points())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// Loads a built domain's road file.
pub fn load_road(dir: &Path) -> Result<RoadFile, NetgenError> {
    let p = dir.join(ROAD_FILE);
    let text = std::fs::read_to_string(&p).map_err(|e| NetgenError::BadDir { path: p.clone(), msg: e.to_string() })?;
    serde_json::from_str(&text).map_err(|e| NetgenError::BadDir { path: p, msg: format!("unreadable: {e}") })
}

/// Re-measures a built domain from its road file (for `nets show`): the road's lanes
/// rebuilt into the same [`Geometry`].
pub fn measure(dir: &Path, rec: &DomainRecord) -> Result<Geometry, NetgenError> {
    let rf = load_road(dir)?;
    let road = hwy_road::build(&rec.domain).map_err(|msg| NetgenError::BadDir { path: dir.to_path_buf(), msg })?;
    if road.lanes != rf.lanes {
        return Err(NetgenError::BadDir { path: dir.join(ROAD_FILE), msg: "its lanes differ from what the domain's parameters build (rebuild it with `nets build`)".into() });
    }
    hwy_road::geometry(&road, rec.domain.speed_limit_mps, rec.domain.rule).map_err(|msg| NetgenError::BadDir { path: dir.to_path_buf(), msg })
}
