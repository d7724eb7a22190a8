//! `export interaction`: a simulated dataset domain written as recorded traffic, in
//! INTERACTION's formats, so that it can be imported back ([`super::replay`]) as the
//! project's own test data.
//!
//! - **Tracks** (`vehicle_tracks_000.csv`): the domain's run replayed with plain `sumo`
//!   from the dataset's own `sim.sumocfg` (same net, routes, seed and end time as the
//!   simulated run), with FCD output at 6 decimals. Per vehicle and 0.1 s step: the
//!   centre (SUMO reports the front bumper: centre = front - length/2 along the
//!   heading), `psi_rad` = (90 - SUMO angle) in radians (SUMO: degrees clockwise from
//!   north; INTERACTION: radians counter-clockwise from east), velocity = speed along
//!   `psi_rad`, length and width from the vehicle's vType (SUMO's passenger default
//!   5 x 1.8 m). Track ids 1, 2, ... in order of first appearance (the SUMO ids are in
//!   `export.json`); `frame_id` = time / 0.1 s, `timestamp_ms` = time in ms, where the
//!   time is the one the simulated dataset saw (libsumo's time after the step: FCD
//!   labels the same state with the step's start, 0.1 s earlier), so the import replays
//!   the vehicles at their simulated times.
//! - **Map** (`<domain>.osm`): the SUMO net as a lanelet2 map ([`super::export_map`]),
//!   nodes at lat/lon through the inverse of INTERACTION's projection.
//! - **`export.json`**: source files and their hashes, the vehicle ids, the lanelet of
//!   each lane and the importer's zone of the domain's conflict (found by reading the
//!   written map back with the importer's own code), as `--zone` takes it: `Z01:A*B*`,
//!   every movement through each of its lanelets, as a simulated path takes every
//!   route through its conflict edges.
//!
//! Only SUMO domains with 0.1 s steps are exported (INTERACTION is 10 Hz).
use super::export_map::{self, LaneletOfLane};
use super::lanelet;
use super::projection::UtmProjector;
use super::zones::{self, ZoneKind};
use crate::math::Vec2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The track file an export writes.
pub const TRACKS_FILE: &str = "vehicle_tracks_000.csv";
/// What the export records about itself.
pub const EXPORT_JSON: &str = "export.json";
/// INTERACTION's frame period, seconds.
pub const FRAME_S: f64 = 0.1;
/// SUMO's default passenger car size (vType without `length` / `width`), metres.
pub const DEFAULT_LENGTH_M: f64 = 5.0;
pub const DEFAULT_WIDTH_M: f64 = 1.8;

#[derive(Debug, thiserror::Error)]
#[error("{path}: {msg}")]
pub struct ExportError {
    pub path: PathBuf,
    pub msg: String,
}

fn err(path: &Path, msg: impl std::fmt::Display) -> ExportError {
    ExportError { path: path.to_path_buf(), msg: msg.to_string() }
}

/// A track id and the SUMO vehicle it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehicleId {
    pub track_id: u64,
    pub sumo_id: String,
}

/// A file and its SHA-256.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hashed {
    pub path: String,
    pub sha256: String,
}

/// `export.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportRecord {
    pub domain: String,
    pub rule: String,
    /// The dataset domain's files the export read.
    pub sources: Vec<Hashed>,
    pub tracks_file: String,
    pub map_file: String,
    pub vehicles: Vec<VehicleId>,
    pub frames: usize,
    pub lanelets: Vec<LaneletOfLane>,
    pub right_of_way_elements: usize,
    /// The domain's conflict point (SUMO geometry), metres.
    pub conflict_point: [f64; 2],
    /// The importer's zone of that conflict as `--zone` takes it (`Z01:A*B*`: every
    /// movement on each side), then its kind, point, lanelets of A and B.
    pub zone: String,
    pub zone_kind: String,
    pub zone_point: [f64; 2],
    pub zone_lanelet_a: i64,
    pub zone_lanelet_b: i64,
}

/// One FCD row.
#[derive(Debug, Clone, Copy)]
struct Fcd {
    t_ms: u64,
    x: f64,
    y: f64,
    angle_deg: f64,
    speed: f64,
}

/// `value` of the sumocfg option element `name`.
fn cfg_value(doc: &roxmltree::Document, name: &str) -> Option<String> {
    doc.descendants().find(|n| n.has_tag_name(name)).and_then(|n| n.attribute("value")).map(str::to_string)
}

/// vType id -> (length, width) from a routes file.
fn vtype_sizes(path: &Path) -> Result<HashMap<String, (f64, f64)>, ExportError> {
    let text = std::fs::read_to_string(path).map_err(|e| err(path, e))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| err(path, format!("not valid XML: {e}")))?;
    let mut out = HashMap::new();
    for t in doc.descendants().filter(|n| n.has_tag_name("vType")) {
        let id = t.attribute("id").unwrap_or_default().to_string();
        let num = |k: &str, dflt: f64| -> Result<f64, ExportError> {
            match t.attribute(k) {
                None => Ok(dflt),
                Some(s) => s.parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0).ok_or_else(|| err(path, format!("vType {id}: {k} {s:?} is not a positive number"))),
            }
        };
        if let Some(c) = t.attribute("vClass").filter(|c| *c != "passenger") {
            if t.attribute("length").is_none() {
                return Err(err(path, format!("vType {id}: vClass {c} without a length (only passenger defaults are known here)")));
            }
        }
        out.insert(id.clone(), (num("length", DEFAULT_LENGTH_M)?, num("width", DEFAULT_WIDTH_M)?));
    }
    Ok(out)
}

/// Replays the run of `dir` with FCD output; (vehicle id, vType, rows) in order of first appearance.
fn replay_fcd(env: &crate::pyenv::SumoEnv, dir: &Path, cfg_file: &str) -> Result<Vec<(String, String, Vec<Fcd>)>, ExportError> {
    let tmp = tempfile::tempdir().map_err(|e| err(dir, format!("temporary directory: {e}")))?;
    let fcd = tmp.path().join("fcd.xml");
    let out = env
        .command("sumo")
        .current_dir(dir)
        .args(["-c", cfg_file, "--fcd-output"])
        .arg(&fcd)
        .args(["--precision", "6", "--fcd-output.attributes", "x,y,angle,speed,type", "--no-step-log", "true", "--duration-log.statistics", "false"])
        .output()
        .map_err(|e| err(&dir.join(cfg_file), format!("running sumo: {e}")))?;
    if !out.status.success() {
        return Err(err(&dir.join(cfg_file), format!("sumo failed: {}", String::from_utf8_lossy(&out.stderr).trim())));
    }
    let text = std::fs::read_to_string(&fcd).map_err(|e| err(&fcd, e))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| err(&fcd, format!("not valid XML: {e}")))?;
    let mut order: Vec<(String, String, Vec<Fcd>)> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for ts in doc.root_element().children().filter(|n| n.has_tag_name("timestep")) {
        let t: f64 = ts.attribute("time").and_then(|v| v.parse().ok()).ok_or_else(|| err(&fcd, "timestep without a time"))?;
        // FCD labels a step's state with the time the step began; libsumo, and so the
        // simulated dataset, with the time after it: one step later.
        let t_ms = ((t + FRAME_S) * 1000.0).round() as u64;
        for v in ts.children().filter(|n| n.has_tag_name("vehicle")) {
            let id = v.attribute("id").unwrap_or_default().to_string();
            let num = |k: &str| v.attribute(k).and_then(|s| s.parse::<f64>().ok()).ok_or_else(|| err(&fcd, format!("time {t}: vehicle {id}: no {k}")));
            let row = Fcd { t_ms, x: num("x")?, y: num("y")?, angle_deg: num("angle")?, speed: num("speed")? };
            let i = *index.entry(id.clone()).or_insert_with(|| {
                order.push((id.clone(), v.attribute("type").unwrap_or_default().to_string(), Vec::new()));
                order.len() - 1
            });
            order[i].2.push(row);
        }
    }
    Ok(order)
}

/// SUMO angle (degrees clockwise from north) -> yaw (radians counter-clockwise from
/// east) in (-pi, pi].
pub fn psi_of_sumo_angle(angle_deg: f64) -> f64 {
    let mut a = (90.0 - angle_deg).rem_euclid(360.0);
    if a > 180.0 {
        a -= 360.0;
    }
    a.to_radians()
}

fn hashed(p: &Path) -> Result<Hashed, ExportError> {
    let b = std::fs::read(p).map_err(|e| err(p, e))?;
    Ok(Hashed { path: p.display().to_string(), sha256: crate::util::sha256_hex(&b) })
}

/// Exports the simulated dataset domain in `domain_dir` into `out` (see the module
/// docs); returns what `export.json` records.
pub fn export_domain(env: &crate::pyenv::SumoEnv, domain_dir: &Path, out: &Path) -> Result<ExportRecord, ExportError> {
    let json = domain_dir.join(crate::netgen::DOMAIN_JSON);
    let rec = crate::dataset::load_record(domain_dir).map_err(|e| err(&json, format!("not a simulated dataset domain: {e}")))?;
    let d = &rec.domain;
    if !d.backend.is_sumo() {
        return Err(err(&json, format!("domain {} runs on backend {}: export interaction needs a SUMO run (its net and FCD output)", d.name, d.backend.name())));
    }
    let cfg_path = domain_dir.join(crate::netgen::CFG_FILE);
    let cfg_text = std::fs::read_to_string(&cfg_path).map_err(|e| err(&cfg_path, e))?;
    let cfg = roxmltree::Document::parse(&cfg_text).map_err(|e| err(&cfg_path, format!("not valid XML: {e}")))?;
    let step: f64 = cfg_value(&cfg, "step-length").unwrap_or_else(|| "1".into()).parse().map_err(|_| err(&cfg_path, "step-length is not a number"))?;
    if (step - FRAME_S).abs() > 1e-9 {
        return Err(err(&cfg_path, format!("step-length is {step} s: INTERACTION tracks are 10 Hz, export needs 0.1 s steps")));
    }
    let net_file = cfg_value(&cfg, "net-file").ok_or_else(|| err(&cfg_path, "no net-file"))?;
    let routes_file = cfg_value(&cfg, "route-files").ok_or_else(|| err(&cfg_path, "no route-files"))?;
    let (net_path, routes_path) = (domain_dir.join(&net_file), domain_dir.join(&routes_file));
    let net_text = std::fs::read_to_string(&net_path).map_err(|e| err(&net_path, e))?;
    let net = crate::netxml::Net::load(&net_path).map_err(|e| err(&net_path, e))?;
    let widths = export_map::lane_widths(&net_text).map_err(|e| err(&net_path, e))?;
    let sizes = vtype_sizes(&routes_path)?;

    // The map, read back with the importer's own code to find the conflict's zone.
    let proj = UtmProjector::interaction();
    let map = export_map::build(&net, &widths, &rec.geometry, &proj).map_err(|e| err(&net_path, e))?;
    let map_name = format!("{}.osm", d.name);
    let map_path = out.join(&map_name);
    let parsed = lanelet::parse_map(&map_path, &map.osm, &proj).map_err(|e| err(&net_path, format!("the written map does not read back: {e}")))?;
    let found = zones::find_zones(&parsed, &[], &[]);
    let (za, zb) = map.zone_lanelets;
    let kind = if map.merging { ZoneKind::Merge } else { ZoneKind::Crossing };
    let conflict = Vec2::new(rec.geometry.conflict_x_m, rec.geometry.conflict_y_m);
    let zone = found
        .iter()
        .filter(|z| z.kind == kind && [z.lanelet_a, z.lanelet_b].contains(&za) && [z.lanelet_a, z.lanelet_b].contains(&zb))
        .min_by(|x, y| (Vec2::new(x.point[0], x.point[1]) - conflict).norm().total_cmp(&(Vec2::new(y.point[0], y.point[1]) - conflict).norm()))
        .ok_or_else(|| err(&net_path, format!("the map has no {} zone of lanelets {za} (path A) and {zb} (path B) at the conflict point ({:.2}, {:.2})", kind.name(), conflict.x, conflict.y)))?
        .clone();
    if zone.lanelet_a != za {
        return Err(err(&net_path, format!("zone {}: the importer would take lanelet {} (path B) as the lower-priority approach (rule {})", zone.id, zone.lanelet_a, zone.rule)));
    }

    // The tracks.
    let fcd = replay_fcd(env, domain_dir, crate::netgen::CFG_FILE)?;
    let mut csv = format!("{}\n", super::tracks::COLUMNS.join(","));
    let mut vehicles = Vec::new();
    let mut frames = 0;
    for (k, (id, vtype, rows)) in fcd.iter().enumerate() {
        let track_id = k as u64 + 1;
        let (length, width) = sizes.get(vtype).copied().unwrap_or((DEFAULT_LENGTH_M, DEFAULT_WIDTH_M));
        for r in rows {
            if r.t_ms % 100 != 0 {
                return Err(err(&cfg_path, format!("vehicle {id} at {} ms: not on the 0.1 s grid", r.t_ms)));
            }
            let psi = psi_of_sumo_angle(r.angle_deg);
            let dir = Vec2::new(psi.cos(), psi.sin());
            let c = Vec2::new(r.x, r.y) - dir * (length / 2.0);
            let _ = writeln!(
                csv,
                "{track_id},{},{},car,{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}",
                r.t_ms / 100,
                r.t_ms,
                c.x,
                c.y,
                r.speed * dir.x,
                r.speed * dir.y,
                psi,
                length,
                width
            );
            frames += 1;
        }
        vehicles.push(VehicleId { track_id, sumo_id: id.clone() });
    }
    let mut sources = vec![hashed(&json)?, hashed(&cfg_path)?, hashed(&net_path)?, hashed(&routes_path)?];
    sources.iter_mut().for_each(|s| s.path = Path::new(&s.path).file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default());
    let record = ExportRecord {
        domain: d.name.clone(),
        rule: serde_json::to_value(d.rule).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default(),
        sources,
        tracks_file: TRACKS_FILE.into(),
        map_file: map_name,
        vehicles,
        frames,
        lanelets: map.lanelets.clone(),
        right_of_way_elements: map.right_of_way_elements,
        conflict_point: [conflict.x, conflict.y],
        // A simulated path takes every route through its conflict edges: on the import's
        // side, every movement through each lanelet (a movement set, `A*`/`B*`).
        zone: format!("{}:A*B*", zone.id),
        zone_kind: zone.kind.name().into(),
        zone_point: zone.point,
        zone_lanelet_a: zone.lanelet_a,
        zone_lanelet_b: zone.lanelet_b,
    };
    // Everything is computed; each file is written atomically.
    std::fs::create_dir_all(out).map_err(|e| err(out, e))?;
    let write = |p: &Path, b: &[u8]| crate::util::write_atomic(p, b).map_err(|e| err(p, e));
    write(&out.join(TRACKS_FILE), csv.as_bytes())?;
    write(&map_path, map.osm.as_bytes())?;
    write(&out.join(EXPORT_JSON), (serde_json::to_string_pretty(&record).unwrap() + "\n").as_bytes())?;
    Ok(record)
}

/// Loads an export's `export.json`.
pub fn load_record(out: &Path) -> Result<ExportRecord, ExportError> {
    let p = out.join(EXPORT_JSON);
    let text = std::fs::read_to_string(&p).map_err(|e| err(&p, e))?;
    serde_json::from_str(&text).map_err(|e| err(&p, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sumo_angle_to_interaction_yaw() {
        // North (0 deg clockwise) is +pi/2, east (90) is 0, south (180) -pi/2, west (270) pi.
        for (a, psi) in [(0.0, std::f64::consts::FRAC_PI_2), (90.0, 0.0), (180.0, -std::f64::consts::FRAC_PI_2), (270.0, std::f64::consts::PI), (45.0, std::f64::consts::FRAC_PI_4)] {
            assert!((psi_of_sumo_angle(a) - psi).abs() < 1e-12, "{a}: {}", psi_of_sumo_angle(a));
        }
    }
}
