//! The highway-env adapter of the seam: the Python side (`highway_env.py`, embedded
//! with `include_str!` and loaded into the pyo3 interpreter with the venv on
//! `sys.path`) builds the domain's road from `road.json` and steps highway-env's
//! `Road` directly; one Python call per step returns every vehicle on the zone's
//! lanes as a plain tuple (id, zone lane, front-bumper position, speed, heading,
//! length, reference path of its route), the crashed vehicles and whether demand is
//! left. The Frenét projection is done here ([`HwyZone`], as the SUMO adapter does it:
//! each lane's arc-length range on each path).
use super::{Backend, Observation, OnPath, PathId, SimError};
use crate::math::frenet::FrenetPath;
use crate::math::Vec2;
use crate::netxml::{Geometry, RefPath};
use crate::pyenv::SumoEnv;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyModule};
use std::path::{Path, PathBuf};

/// The road description a highway-env run loads (written by `nets build`).
pub const ROAD_FILE: &str = "road.json";

/// The Python side.
const PY_SOURCE: &str = include_str!("highway_env.py");

/// What a step reads: the lanes of both paths near the conflict point.
#[derive(Clone)]
pub struct HwyZone {
    /// Lane ids read each step.
    pub lanes: Vec<String>,
    /// For each zone lane: (path, arc-length range of the lane on that path).
    lane_paths: Vec<Vec<(PathId, f64, f64)>>,
    paths: [FrenetPath; 2],
    observe_m: f64,
}

impl HwyZone {
    /// The zone of a domain's geometry; vehicles are reported up to `observe_m` upstream
    /// of the conflict point.
    pub fn new(g: &Geometry, observe_m: f64) -> HwyZone {
        let mk = |p: &RefPath| FrenetPath::new(p.points(), p.conflict_s_m);
        let paths = [mk(&g.path_a), mk(&g.path_b)];
        let mut lanes: Vec<String> = Vec::new();
        let mut lane_paths: Vec<Vec<(PathId, f64, f64)>> = Vec::new();
        for (pid, p) in [(PathId::A, &g.path_a), (PathId::B, &g.path_b)] {
            let len = crate::math::polyline_length(&p.points());
            let cutoff = p.conflict_s_m - observe_m;
            let k_conf = (0..p.lanes.len()).find(|&i| p.lane_offsets_m.get(i + 1).copied().unwrap_or(len) > p.conflict_s_m).unwrap_or(p.lanes.len() - 1);
            for (i, l) in p.lanes.iter().enumerate().take(k_conf + 2) {
                let (from, to) = (p.lane_offsets_m[i], p.lane_offsets_m.get(i + 1).copied().unwrap_or(len));
                if to < cutoff {
                    continue;
                }
                match lanes.iter().position(|x| x == l) {
                    Some(k) => lane_paths[k].push((pid, from, to)),
                    None => {
                        lanes.push(l.clone());
                        lane_paths.push(vec![(pid, from, to)]);
                    }
                }
            }
        }
        HwyZone { lanes, lane_paths, paths, observe_m }
    }
}

/// How to start one highway-env run.
#[derive(Debug, Clone)]
pub struct HwyRun {
    /// The run's `road.json`.
    pub road: PathBuf,
}

/// One raw vehicle tuple of the Python side.
type RawObs = (String, usize, f64, f64, f64, f64, f64, i64);

/// highway-env through pyo3, seen through the seam.
pub struct HighwayEnv {
    sim: Py<PyAny>,
    step_fn: Py<PyAny>,
    zone: HwyZone,
    step_no: u64,
    step_ms: u64,
    raw: Vec<RawObs>,
    crashed: Vec<String>,
    demand_left: bool,
}

fn py_err(call: &str, py: Python<'_>, e: PyErr) -> SimError {
    let tb = e.traceback(py).and_then(|t| t.format().ok()).unwrap_or_default();
    let msg = format!("{}{}", e.value(py), if tb.is_empty() { String::new() } else { format!(" ({})", tb.trim().replace('\n', " | ")) });
    SimError::Backend { backend: "highway-env".into(), msg: format!("{call}: {msg}") }
}

/// Loads the Python side (venv on `sys.path`, highway-env imported).
fn module<'py>(py: Python<'py>, env: &SumoEnv) -> Result<Bound<'py, PyModule>, SimError> {
    let sys = py.import("sys").map_err(|e| py_err("import sys", py, e))?;
    let path = sys.getattr("path").map_err(|e| py_err("sys.path", py, e))?;
    let path = path.cast::<PyList>().map_err(|_| SimError::Backend { backend: "highway-env".into(), msg: "sys.path is not a list".into() })?;
    let sp = env.site_packages.display().to_string();
    if !path.contains(&sp).unwrap_or(false) {
        path.insert(0, sp).map_err(|e| py_err("sys.path.insert", py, e))?;
    }
    if let Ok(m) = py.import("ctsdg_highway_env") {
        return Ok(m);
    }
    let code = std::ffi::CString::new(PY_SOURCE).expect("no NUL in the embedded source");
    let m = PyModule::from_code(py, &code, c"ctsdg_highway_env.py", c"ctsdg_highway_env")
        .map_err(|e| py_err("loading the highway-env side (is highway-env installed? run `make venv`)", py, e))?;
    // Registered, so that a second start in the same process reuses it.
    let modules = sys.getattr("modules").map_err(|e| py_err("sys.modules", py, e))?;
    modules.set_item("ctsdg_highway_env", &m).map_err(|e| py_err("sys.modules", py, e))?;
    Ok(m)
}

impl HighwayEnv {
    /// Starts a simulation of `run`'s road file.
    pub fn start(run: &HwyRun, zone: HwyZone, step_s: f64) -> Result<HighwayEnv, SimError> {
        let env = SumoEnv::discover()?;
        let (sim, step_fn) = Python::attach(|py| -> Result<(Py<PyAny>, Py<PyAny>), SimError> {
            let m = module(py, &env)?;
            let sim = m
                .getattr("Sim")
                .and_then(|c| c.call1((run.road.display().to_string(), zone.lanes.clone())))
                .map_err(|e| py_err(&format!("Sim({})", run.road.display()), py, e))?;
            let step = sim.getattr("step").map_err(|e| py_err("Sim.step", py, e))?;
            Ok((sim.unbind(), step.unbind()))
        })?;
        Ok(HighwayEnv { sim, step_fn, zone, step_no: 0, step_ms: (step_s * 1000.0).round() as u64, raw: Vec::new(), crashed: Vec::new(), demand_left: true })
    }

    fn call(&self, name: &str, args: impl for<'py> pyo3::call::PyCallArgs<'py>) -> Result<(), SimError> {
        Python::attach(|py| self.sim.bind(py).call_method1(name, args).map(|_| ()).map_err(|e| py_err(name, py, e)))
    }

    /// Runs `steps` steps of plain highway-env stepping on the Python side (no
    /// observations cross into Rust): the benchmark's baseline. Returns the vehicles
    /// on the road at the end.
    pub fn run_plain(&mut self, steps: u64) -> Result<usize, SimError> {
        Python::attach(|py| self.sim.bind(py).call_method1("run_plain", (steps,)).and_then(|r| r.extract()).map_err(|e| py_err("run_plain", py, e)))
    }
}

impl Backend for HighwayEnv {
    fn name(&self) -> &'static str {
        "highway-env"
    }

    fn step(&mut self) -> Result<f64, SimError> {
        let (raw, crashed, left) = Python::attach(|py| {
            self.step_fn.bind(py).call0().and_then(|r| r.extract::<(Vec<RawObs>, Vec<String>, bool)>()).map_err(|e| py_err("Sim.step", py, e))
        })?;
        self.raw = raw;
        self.crashed = crashed;
        self.demand_left = left;
        self.step_no += 1;
        Ok((self.step_no * self.step_ms) as f64 / 1000.0)
    }

    fn observe(&mut self, out: &mut Vec<Observation>) -> Result<(), SimError> {
        for (id, k, x, y, v, heading, length, path) in &self.raw {
            let pos = Vec2::new(*x, *y);
            let mut on_path: [Option<OnPath>; 2] = [None, None];
            let mut near = false;
            for &(p, from, to) in &self.zone.lane_paths[*k] {
                if on_path[p as usize].is_some() {
                    continue;
                }
                let (s, d) = self.zone.paths[p as usize].project_in(pos, from - 0.5, to + 0.5);
                near |= s >= -self.zone.observe_m;
                on_path[p as usize] = Some(OnPath { s_m: s, d_m: d });
            }
            if !near {
                continue;
            }
            let route_path = match path {
                0 => Some(PathId::A),
                1 => Some(PathId::B),
                _ => None,
            };
            // Foe routes (turning traffic crossing the conflict area on neither path) are
            // not yet reported by this backend: its third-vehicle filter sees path
            // vehicles only (the SUMO adapter's complete foe sets).
            out.push(Observation { id: id.clone(), route_path, pos, speed_mps: *v, heading_deg: heading.to_degrees(), length_m: *length, on_path, foe: None });
        }
        Ok(())
    }

    fn demand_left(&mut self) -> Result<bool, SimError> {
        Ok(self.demand_left)
    }

    fn take_control(&mut self, veh: &str) -> Result<(), SimError> {
        self.call("take_control", (veh,))
    }

    fn set_target_speed(&mut self, veh: &str, v_mps: Option<f64>) -> Result<(), SimError> {
        self.call("set_target_speed", (veh, v_mps))
    }

    fn release(&mut self, veh: &str) -> Result<(), SimError> {
        self.call("release", (veh,))
    }

    fn collisions(&mut self) -> Result<Vec<String>, SimError> {
        Ok(self.crashed.clone())
    }

    fn close(&mut self) -> Result<(), SimError> {
        Ok(())
    }
}

/// The road file of a run directory.
pub fn road_path(dir: &Path) -> PathBuf {
    dir.join(ROAD_FILE)
}
