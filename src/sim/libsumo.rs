//! SUMO in-process through libsumo, embedded with pyo3: the raw calls the SUMO
//! adapter ([`super::sumo`]) makes. Start-up puts the project's venv site-packages on
//! `sys.path` and sets `SUMO_HOME`; each step calls the SWIG functions of
//! `libsumo._libsumo` directly (measured faster than the Python wrappers and than
//! subscriptions, see DESIGN.md) and reads only the lanes it is asked for.
use super::SimError;
use crate::math::Vec2;
use crate::pyenv::{EnvError, SumoEnv};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};
use std::path::Path;

/// Handles to the libsumo functions used per step.
struct Funcs {
    lib: Py<PyAny>,
    step: Py<PyAny>,
    lane_vehicles: Py<PyAny>,
    position: Py<PyAny>,
    speed: Py<PyAny>,
    lane_pos: Py<PyAny>,
    set_speed: Py<PyAny>,
    set_speed_mode: Py<PyAny>,
    colliding: Py<PyAny>,
    length: Py<PyAny>,
    route_id: Py<PyAny>,
    min_expected: Py<PyAny>,
}

/// Runs `f` with the process's stdout (fd 1) sent to /dev/null: libsumo prints SUMO's
/// loading and end-of-run messages there, which would mix with our own output (and
/// with the JSON lines a worker process writes).
fn quiet_stdout<T>(f: impl FnOnce() -> T) -> Result<T, SimError> {
    use std::io::Write;
    let _ = std::io::stdout().flush();
    // SAFETY: plain POSIX fd calls on fds this process owns; fd 1 is restored below.
    unsafe {
        let saved = libc::dup(1);
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_WRONLY);
        if saved < 0 || null < 0 {
            if saved >= 0 {
                libc::close(saved);
            }
            if null >= 0 {
                libc::close(null);
            }
            return Ok(f());
        }
        // A failed dup2 leaves fd 1 as it was: run `f` unsilenced rather than lose stdout.
        let silenced = libc::dup2(null, 1) >= 0;
        libc::close(null);
        let out = f();
        if silenced && libc::dup2(saved, 1) < 0 {
            // fd 1 still points at /dev/null: every later line of ours would be lost.
            let e = std::io::Error::last_os_error();
            libc::close(saved);
            return Err(SimError::Python { call: "dup2 (restoring stdout)".into(), msg: e.to_string() });
        }
        libc::close(saved);
        Ok(out)
    }
}

/// One libsumo simulation (libsumo allows one per process).
#[derive(Default)]
pub struct Libsumo {
    f: Option<Funcs>,
    /// libsumo functions called so far (a cost measure for `perf sim`).
    calls: u64,
}

fn py_err(call: &str, py: Python<'_>, e: PyErr) -> SimError {
    let tb = e.traceback(py).and_then(|t| t.format().ok()).unwrap_or_default();
    let msg = format!("{}{}", e.value(py), if tb.is_empty() { String::new() } else { format!(" ({})", tb.trim().replace('\n', " | ")) });
    SimError::Python { call: call.to_string(), msg }
}

/// Imports libsumo into the embedded interpreter (venv on `sys.path`, `SUMO_HOME` set).
fn import(env: &SumoEnv) -> Result<Funcs, SimError> {
    // A no-op in the binary, which exported it before starting any thread.
    env.export_sumo_home();
    Python::attach(|py| {
        let sys = py.import("sys").map_err(|e| py_err("import sys", py, e))?;
        let path = sys.getattr("path").map_err(|e| py_err("sys.path", py, e))?;
        let path = path.cast::<PyList>().map_err(|_| SimError::Python { call: "sys.path".into(), msg: "not a list".into() })?;
        path.insert(0, env.site_packages.display().to_string()).map_err(|e| py_err("sys.path.insert", py, e))?;
        let lib = py
            .import("libsumo")
            .map_err(|e| SimError::Env(EnvError::NoLibsumo(e.value(py).to_string())))?;
        let raw = py.import("libsumo._libsumo").map_err(|e| py_err("import libsumo._libsumo", py, e))?;
        let get = |name: &str| raw.getattr(name).map(|f| f.unbind()).map_err(|e| py_err(name, py, e));
        Ok(Funcs {
            lib: lib.into_any().unbind(),
            step: get("simulation_step")?,
            lane_vehicles: get("lane_getLastStepVehicleIDs")?,
            position: get("vehicle_getPosition")?,
            speed: get("vehicle_getSpeed")?,
            lane_pos: get("vehicle_getLanePosition")?,
            set_speed: get("vehicle_setSpeed")?,
            set_speed_mode: get("vehicle_setSpeedMode")?,
            colliding: get("simulation_getCollidingVehiclesIDList")?,
            length: get("vehicle_getLength")?,
            route_id: get("vehicle_getRouteID")?,
            min_expected: get("simulation_getMinExpectedNumber")?,
        })
    })
}

/// A lane read by [`Libsumo::vehicles_on_lanes`], with the range of lane positions
/// (metres from the lane's start) whose vehicles are wanted.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneLane {
    pub id: String,
    pub min_pos_m: f64,
    /// `f64::INFINITY` for the whole lane beyond `min_pos_m`.
    pub max_pos_m: f64,
}

/// A vehicle on one of the lanes read by [`Libsumo::vehicles_on_lanes`].
#[derive(Debug, Clone, PartialEq)]
pub struct LaneVehicle {
    pub id: String,
    /// Index of the lane (in the list passed to `vehicles_on_lanes`) the vehicle is on.
    pub lane: usize,
    pub pos: Vec2,
    pub speed_mps: f64,
}

impl Libsumo {
    pub fn new() -> Libsumo {
        Libsumo { f: None, calls: 0 }
    }

    /// libsumo functions called so far.
    pub fn calls(&self) -> u64 {
        self.calls
    }
    fn f(&self) -> Result<&Funcs, SimError> {
        self.f.as_ref().ok_or(SimError::NotStarted)
    }

    /// Loads a sumocfg (extra command-line options appended) and prepares to step.
    pub fn start(&mut self, cfg: &Path, extra: &[String]) -> Result<(), SimError> {
        let env = SumoEnv::discover()?;
        if self.f.is_none() {
            self.f = Some(import(&env)?);
        }
        let f = self.f()?;
        Python::attach(|py| {
            let mut args: Vec<String> = vec!["sumo".into(), "-c".into(), cfg.display().to_string()];
            args.extend(["--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true", "--duration-log.statistics", "false"].map(String::from));
            args.extend(extra.iter().cloned());
            quiet_stdout(|| f.lib.bind(py).call_method1("start", (args,)))?.map_err(|e| py_err("libsumo.start", py, e))?;
            Ok(())
        })
    }

    /// Advances one step (the caller counts steps: time is the step count times the
    /// step length, no `getTime` call).
    pub fn step(&mut self) -> Result<(), SimError> {
        self.calls += 1;
        let f = self.f()?;
        Python::attach(|py| {
            f.step.bind(py).call1((0.0,)).map_err(|e| py_err("simulation.step", py, e))?;
            Ok(())
        })
    }

    /// Appends the vehicles currently on each of `lanes` to `out`, front first, keeping
    /// those whose position along the lane lies in the lane's `[min_pos_m, max_pos_m]`.
    /// A lane's vehicles are listed from its start to its end, so a lane with only a
    /// minimum is read from the front until the first vehicle below it, and a lane with
    /// only a maximum from the back until the first vehicle beyond it: the lane
    /// positions of vehicles outside the range are read once per lane, not per vehicle.
    pub fn vehicles_on_lanes(&mut self, lanes: &[ZoneLane], out: &mut Vec<LaneVehicle>) -> Result<(), SimError> {
        let f = self.f.as_ref().ok_or(SimError::NotStarted)?;
        let calls = &mut self.calls;
        Python::attach(|py| {
            let (lv, pos, spd, lpos) = (f.lane_vehicles.bind(py), f.position.bind(py), f.speed.bind(py), f.lane_pos.bind(py));
            let lane_pos = |calls: &mut u64, id: &Bound<'_, PyAny>| -> Result<f64, SimError> {
                *calls += 1;
                lpos.call1((id,)).and_then(|v| v.extract()).map_err(|e| py_err("vehicle.getLanePosition", py, e))
            };
            let read = |calls: &mut u64, id: &Bound<'_, PyAny>, lane: usize| -> Result<LaneVehicle, SimError> {
                *calls += 2;
                let p = pos.call1((id,)).map_err(|e| py_err("vehicle.getPosition", py, e))?;
                let (x, y): (f64, f64) = p.extract().map_err(|e| py_err("vehicle.getPosition", py, e))?;
                let v: f64 = spd.call1((id,)).and_then(|v| v.extract()).map_err(|e| py_err("vehicle.getSpeed", py, e))?;
                let id: String = id.extract().map_err(|e| py_err("vehicle id", py, e))?;
                Ok(LaneVehicle { id, lane, pos: Vec2::new(x, y), speed_mps: v })
            };
            for (i, zl) in lanes.iter().enumerate() {
                *calls += 1;
                let ids = lv.call1((zl.id.as_str(),)).map_err(|e| py_err("lane.getLastStepVehicleIDs", py, e))?;
                let ids = ids.cast::<PyTuple>().map_err(|_| SimError::Python { call: "lane.getLastStepVehicleIDs".into(), msg: "not a tuple".into() })?;
                let (has_min, has_max) = (zl.min_pos_m > 0.0, zl.max_pos_m.is_finite());
                if has_max && !has_min {
                    // From the back; pushed front first like the other lanes.
                    let first = out.len();
                    for id in ids.iter() {
                        if lane_pos(calls, &id)? > zl.max_pos_m {
                            break;
                        }
                        out.push(read(calls, &id, i)?);
                    }
                    out[first..].reverse();
                    continue;
                }
                for id in ids.iter().rev() {
                    if has_min || has_max {
                        let lp = lane_pos(calls, &id)?;
                        if lp < zl.min_pos_m {
                            break;
                        }
                        if lp > zl.max_pos_m {
                            continue;
                        }
                    }
                    out.push(read(calls, &id, i)?);
                }
            }
            Ok(())
        })
    }

    /// The route id of a vehicle.
    pub fn route_id(&mut self, veh: &str) -> Result<String, SimError> {
        self.calls += 1;
        let f = self.f()?;
        Python::attach(|py| f.route_id.bind(py).call1((veh,)).and_then(|r| r.extract()).map_err(|e| py_err("vehicle.getRouteID", py, e)))
    }

    /// Length of a vehicle, metres.
    pub fn length(&mut self, veh: &str) -> Result<f64, SimError> {
        self.calls += 1;
        let f = self.f()?;
        Python::attach(|py| f.length.bind(py).call1((veh,)).and_then(|r| r.extract()).map_err(|e| py_err("vehicle.getLength", py, e)))
    }

    /// Vehicles still to come or on the road; 0 once the demand is exhausted.
    pub fn min_expected(&mut self) -> Result<i64, SimError> {
        self.calls += 1;
        let f = self.f()?;
        Python::attach(|py| f.min_expected.bind(py).call0().and_then(|r| r.extract()).map_err(|e| py_err("simulation.getMinExpectedNumber", py, e)))
    }

    /// Imposes a speed on a vehicle (m/s; negative hands control back to the model).
    pub fn set_speed(&mut self, veh: &str, v_mps: f64) -> Result<(), SimError> {
        self.calls += 1;
        let f = self.f()?;
        Python::attach(|py| f.set_speed.bind(py).call1((veh, v_mps)).map(|_| ()).map_err(|e| py_err("vehicle.setSpeed", py, e)))
    }

    /// Sets SUMO's speed mode bits of a vehicle (31 = default: regard right of way).
    pub fn set_speed_mode(&mut self, veh: &str, mode: i32) -> Result<(), SimError> {
        self.calls += 1;
        let f = self.f()?;
        Python::attach(|py| f.set_speed_mode.bind(py).call1((veh, mode)).map(|_| ()).map_err(|e| py_err("vehicle.setSpeedMode", py, e)))
    }

    /// Vehicles involved in a collision during the last step.
    pub fn colliding_vehicles(&mut self) -> Result<Vec<String>, SimError> {
        self.calls += 1;
        let f = self.f()?;
        Python::attach(|py| f.colliding.bind(py).call0().and_then(|r| r.extract()).map_err(|e| py_err("simulation.getCollidingVehiclesIDList", py, e)))
    }

    /// Ends the simulation.
    pub fn close(&mut self) -> Result<(), SimError> {
        let f = self.f()?;
        Python::attach(|py| {
            quiet_stdout(|| f.lib.bind(py).call_method0("close"))?.map_err(|e| py_err("libsumo.close", py, e))?;
            Ok(())
        })
    }
}
