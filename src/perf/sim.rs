//! Throughput benchmark of the simulate-and-extract pipeline: the `sim-worker` process
//! (libsumo via pyo3, streaming extraction, dataset files) against plain `sumo` running
//! the same sumocfg with no client, alternated in one run, as wall-time and CPU-time
//! ratios and vehicle-steps per second, with the libsumo calls the pipeline made per
//! step. A third side, alternated with the two, is the **floor**: the venv's Python
//! stepping libsumo on the same sumocfg as many steps as the pipeline ran, reading
//! nothing ([`FLOOR_SCRIPT`]). No client of libsumo can be faster than it, so
//! pipeline / floor is what reading and extraction cost, and floor / plain what running
//! SUMO as libsumo costs before anything is read. CPU time (user + system of the
//! child process, from `getrusage`) is the figure to trust on a shared machine: wall
//! time also counts the time other processes held the cores.
use crate::pyenv::SumoEnv;
use crate::scenario::Suite;
use crate::dataset::generate::{self as simulate, RunError};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// CPU time (user + system) used so far by this process's waited-for children, seconds.
fn children_cpu_s() -> f64 {
    // SAFETY: getrusage fills the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimBenchReport {
    pub domain: String,
    pub simulated_s: f64,
    pub repeats: usize,
    /// Wall times of plain `sumo`, seconds.
    pub plain_s: Vec<f64>,
    /// Wall times of the pipeline (one `sim-worker` process), seconds.
    pub pipeline_s: Vec<f64>,
    /// Median pipeline time / median plain time.
    pub ratio: f64,
    /// CPU times (user + system) of plain `sumo` and of the pipeline, seconds.
    #[serde(default)]
    pub plain_cpu_s: Vec<f64>,
    #[serde(default)]
    pub pipeline_cpu_s: Vec<f64>,
    /// Median pipeline CPU time / median plain CPU time.
    #[serde(default)]
    pub cpu_ratio: f64,
    /// Wall and CPU times of the floor (libsumo stepped by Python, nothing read), seconds.
    #[serde(default)]
    pub floor_s: Vec<f64>,
    #[serde(default)]
    pub floor_cpu_s: Vec<f64>,
    /// Simulated seconds the floor reached (equal to `simulated_s`, checked).
    #[serde(default)]
    pub floor_simulated_s: f64,
    /// Median floor CPU time / median plain CPU time: what libsumo costs over the binary.
    #[serde(default)]
    pub floor_cpu_ratio: f64,
    /// Median pipeline CPU time / median floor CPU time: what reading and extraction cost.
    #[serde(default)]
    pub pipeline_over_floor_cpu_ratio: f64,
    /// libsumo calls the pipeline made per simulation step.
    #[serde(default)]
    pub api_calls_per_step: f64,
    /// Vehicle-steps simulated (SUMO's UPS x its duration).
    pub vehicle_steps: f64,
    /// Mean vehicles on the road per step.
    pub mean_vehicles: f64,
    pub plain_vehicle_steps_per_s: f64,
    pub pipeline_vehicle_steps_per_s: f64,
    pub samples_found: u64,
}

/// The floor: start libsumo on `sys.argv[1]` (the sumocfg, with the options the
/// pipeline's worker passes to SUMO's start), then `sys.argv[2]` simulation steps, and
/// nothing read; prints the simulation time it reached, which must be the pipeline's.
pub const FLOOR_SCRIPT: &str = "import sys\nimport libsumo\n\
libsumo.start(['sumo', '-c', sys.argv[1], '--no-step-log', 'true', '--no-warnings', 'true', '--duration-log.disable', 'true', '--duration-log.statistics', 'false'])\n\
for _ in range(int(sys.argv[2])):\n    libsumo.simulationStep()\n\
print(libsumo.simulation.getTime())\nlibsumo.close()\n";

/// Runs the benchmark on `domain` of `suite` with preset `preset` (its time limit is
/// the simulated duration; its samples per class should be large so that the run is
/// never cut short). `exe` is the `ctsdg-sim` binary.
pub fn run(
    exe: &Path,
    suite: &Suite,
    domain: &str,
    preset: &str,
    nets_root: &Path,
    work: &Path,
    repeats: usize,
) -> Result<SimBenchReport, RunError> {
    let env = SumoEnv::discover().map_err(crate::sim::SimError::from)?;
    let d = suite.domain(domain).ok_or_else(|| RunError::Io { path: suite.file.clone(), msg: format!("no domain '{domain}'") })?;
    let p = suite.preset(preset).map_err(|e| RunError::Io { path: suite.file.clone(), msg: e.to_string() })?.clone();
    let jobs = crate::netgen::ensure_nets(&env, nets_root, suite, &[d])?;
    let mut plain = Vec::new();
    let mut pipe = Vec::new();
    let mut ups_steps = Vec::new();
    let (mut plain_cpu, mut pipe_cpu) = (Vec::new(), Vec::new());
    let (mut floor, mut floor_cpu) = (Vec::new(), Vec::new());
    let mut floor_simulated = 0.0;
    let mut calls_per_step = 0.0;
    let mut found = 0;
    let mut simulated = 0.0;
    for _ in 0..repeats.max(1) {
        // The pipeline first: it writes the sumocfg (and routes) that plain sumo replays.
        let (t0, c0) = (Instant::now(), children_cpu_s());
        let r = simulate::run_pool(exe, &jobs, work, preset, &p, 1, 1, &|| false, |_, m| {
            if let simulate::WorkerMsg::Progress(pr) = m {
                calls_per_step = pr.api_calls as f64 / pr.steps.max(1) as f64;
            }
        });
        pipe.push(t0.elapsed().as_secs_f64());
        pipe_cpu.push(children_cpu_s() - c0);
        let rec = r.into_iter().next().unwrap()?;
        found = rec.counts.found.iter().sum();
        simulated = rec.simulated_s;
        let dir = work.join(&d.name);
        let (t0, c0) = (Instant::now(), children_cpu_s());
        let out = env
            .command("sumo")
            .current_dir(&dir)
            .args(["-c", crate::netgen::CFG_FILE, "--duration-log.statistics", "true", "--no-step-log", "true"])
            .output()
            .map_err(|e| RunError::Io { path: env.bin("sumo"), msg: e.to_string() })?;
        plain.push(t0.elapsed().as_secs_f64());
        plain_cpu.push(children_cpu_s() - c0);
        let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
        let num = |key: &str| text.lines().find_map(|l| l.trim().strip_prefix(key)).and_then(|s| s.trim().trim_end_matches('s').parse::<f64>().ok());
        if let (Some(ups), Some(dur)) = (num("UPS:"), num("Duration:")) {
            ups_steps.push(ups * dur);
        }
        let steps = (simulated / crate::netgen::STEP_S).round() as u64;
        let python = env.venv.join("bin").join("python");
        let (t0, c0) = (Instant::now(), children_cpu_s());
        let out = std::process::Command::new(&python)
            .env("SUMO_HOME", &env.sumo_home)
            .current_dir(&dir)
            .args(["-c", FLOOR_SCRIPT, crate::netgen::CFG_FILE, &steps.to_string()])
            .output()
            .map_err(|e| RunError::Io { path: python.clone(), msg: e.to_string() })?;
        floor.push(t0.elapsed().as_secs_f64());
        floor_cpu.push(children_cpu_s() - c0);
        if !out.status.success() {
            return Err(RunError::Io { path: python, msg: format!("the floor run (libsumo stepping alone) failed: {}", String::from_utf8_lossy(&out.stderr).trim()) });
        }
        let reached = String::from_utf8_lossy(&out.stdout).lines().filter_map(|l| l.trim().parse::<f64>().ok()).last();
        match reached {
            Some(t) if (t - simulated).abs() < 0.5 * crate::netgen::STEP_S => floor_simulated = t,
            _ => return Err(RunError::Io { path: python, msg: format!("the floor run reached {reached:?} simulated s, the pipeline {simulated} s") }),
        }
    }
    let vehicle_steps = ups_steps.first().copied().unwrap_or(0.0);
    let (mp, mq) = (crate::util::median(&plain), crate::util::median(&pipe));
    Ok(SimBenchReport {
        domain: d.name.clone(),
        simulated_s: simulated,
        repeats: repeats.max(1),
        ratio: mq / mp,
        cpu_ratio: crate::util::median(&pipe_cpu) / crate::util::median(&plain_cpu),
        floor_cpu_ratio: crate::util::median(&floor_cpu) / crate::util::median(&plain_cpu),
        pipeline_over_floor_cpu_ratio: crate::util::median(&pipe_cpu) / crate::util::median(&floor_cpu),
        floor_s: floor,
        floor_simulated_s: floor_simulated,
        floor_cpu_s: floor_cpu,
        api_calls_per_step: calls_per_step,
        plain_cpu_s: plain_cpu,
        pipeline_cpu_s: pipe_cpu,
        vehicle_steps,
        mean_vehicles: vehicle_steps / (simulated / crate::netgen::STEP_S).max(1.0),
        plain_vehicle_steps_per_s: vehicle_steps / mp,
        pipeline_vehicle_steps_per_s: vehicle_steps / mq,
        samples_found: found,
        plain_s: plain,
        pipeline_s: pipe,
    })
}

/// Steps per second of the highway-env backend (pyo3, one Python call per step,
/// observations into Rust, Frenét projection and streaming extraction) against plain
/// highway-env stepping the same road with the same seed on the Python side
/// (`road.act(); road.step(dt)` plus demand, no observations), alternated.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HwyBenchReport {
    pub domain: String,
    pub steps: u64,
    pub repeats: usize,
    /// Wall times of plain highway-env stepping, seconds.
    pub plain_s: Vec<f64>,
    /// Wall times of the backend with extraction, seconds.
    pub backend_s: Vec<f64>,
    pub plain_steps_per_s: f64,
    pub backend_steps_per_s: f64,
    /// Median backend time / median plain time.
    pub ratio: f64,
    /// Vehicles on the road at the end of the plain run.
    pub vehicles_at_end: usize,
    /// Observations reported per step, on average (vehicles on the zone's lanes).
    pub mean_observed: f64,
}

/// Runs the highway-env benchmark on `domain` (a highway-env domain of `suite`).
pub fn run_highway_env(suite: &Suite, domain: &str, nets_root: &Path, work: &Path, steps: u64, repeats: usize) -> Result<HwyBenchReport, RunError> {
    let env = SumoEnv::discover().map_err(crate::sim::SimError::from)?;
    let d = suite.domain(domain).ok_or_else(|| RunError::Io { path: suite.file.clone(), msg: format!("no domain '{domain}'") })?;
    if d.backend != crate::sim::BackendKind::HighwayEnv {
        return Err(RunError::Io { path: suite.file.clone(), msg: format!("domain '{domain}' does not run in highway-env (backend = \"highway-env\")") });
    }
    let jobs = crate::netgen::ensure_nets(&env, nets_root, suite, &[d])?;
    let mut preset = crate::scenario::Preset::builtin("quick").unwrap();
    preset.time_limit_s = steps as f64 * crate::netgen::STEP_S + 10.0;
    let rd = simulate::prepare_run_dir(&jobs[0].net_dir, work, &preset, preset.time_limit_s)?;
    let crate::dataset::generate::Prepared::HighwayEnv { run, zone } = &rd.backend else { unreachable!("a highway-env domain") };
    let (mut plain, mut backend) = (Vec::new(), Vec::new());
    let (mut at_end, mut observed) = (0, 0u64);
    for _ in 0..repeats.max(1) {
        let mut sim = crate::sim::highway_env::HighwayEnv::start(run, zone.clone(), crate::netgen::STEP_S)?;
        let t0 = Instant::now();
        at_end = sim.run_plain(steps)?;
        plain.push(t0.elapsed().as_secs_f64());
        let mut sim = rd.start(&[])?;
        let mut ex = crate::extract::Extractor::new(rd.conflict(), rd.extraction.clone(), &d.name, usize::MAX);
        let mut obs = Vec::new();
        observed = 0;
        let t0 = Instant::now();
        for _ in 0..steps {
            let t = sim.step()?;
            obs.clear();
            sim.observe(&mut obs)?;
            observed += obs.len() as u64;
            ex.step(t, &obs);
        }
        backend.push(t0.elapsed().as_secs_f64());
        sim.close()?;
    }
    let (mp, mb) = (crate::util::median(&plain), crate::util::median(&backend));
    Ok(HwyBenchReport {
        domain: d.name.clone(),
        steps,
        repeats: repeats.max(1),
        plain_steps_per_s: steps as f64 / mp,
        backend_steps_per_s: steps as f64 / mb,
        ratio: mb / mp,
        vehicles_at_end: at_end,
        mean_observed: observed as f64 / steps.max(1) as f64,
        plain_s: plain,
        backend_s: backend,
    })
}
