//! `perf sim`: throughput of simulate-and-extract against plain SUMO, or
//! (`--highway-env`) of the highway-env backend against plain highway-env.
use ctsdg_sim::perf::sim as simbench;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub on: super::On,
    /// Measure the highway-env backend instead (default domain: HE-FT-2 of
    /// scenarios/sim-shift.toml when --scenario is not given).
    #[arg(long)]
    pub highway_env: bool,
    /// Steps per repetition (highway-env only).
    #[arg(long, default_value_t = 6000)]
    pub steps: u64,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.highway_env {
        return run_highway_env(a);
    }
    let (suite, domain) = a.on.load()?;
    let work = tempfile::tempdir()?;
    let exe = std::env::current_exe()?;
    eprintln!("perf sim: {domain}, {} repetition(s) of the pipeline, plain sumo and the floor (libsumo stepping alone) ...", a.on.repeats);
    let r = simbench::run(&exe, &suite, &domain, &a.on.preset, &a.on.nets, work.path(), a.on.repeats)?;
    outln!("domain {}: {:.0} s simulated, {:.0} vehicles on the road on average, {:.2e} vehicle-steps", r.domain, r.simulated_s, r.mean_vehicles, r.vehicle_steps);
    let med = ctsdg_sim::util::median;
    let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(" ");
    outln!("{:<24} {:>14} {:>12} {:>16}   (wall s each; cpu s each)", "", "median wall s", "median cpu s", "vehicle-steps/s");
    outln!("{:<24} {:>14.2} {:>12.2} {:>16.0}   ({}; {})", "plain sumo (no client)", med(&r.plain_s), med(&r.plain_cpu_s), r.plain_vehicle_steps_per_s, fmt(&r.plain_s), fmt(&r.plain_cpu_s));
    outln!("{:<24} {:>14.2} {:>12.2} {:>16.0}   ({}; {})", "simulate + extract", med(&r.pipeline_s), med(&r.pipeline_cpu_s), r.pipeline_vehicle_steps_per_s, fmt(&r.pipeline_s), fmt(&r.pipeline_cpu_s));
    outln!("{:<24} {:>14.2} {:>12.2} {:>16.0}   ({}; {})", "floor (libsumo, no read)", med(&r.floor_s), med(&r.floor_cpu_s), r.vehicle_steps / med(&r.floor_s), fmt(&r.floor_s), fmt(&r.floor_cpu_s));
    outln!("ratio pipeline / plain: wall {:.3}x, cpu {:.3}x   libsumo calls per step: {:.1}   samples found: {}", r.ratio, r.cpu_ratio, r.api_calls_per_step, r.samples_found);
    outln!("cpu ratios: floor / plain {:.3}x (libsumo over the sumo binary, nothing read), pipeline / floor {:.3}x (reading and extraction)", r.floor_cpu_ratio, r.pipeline_over_floor_cpu_ratio);
    if let Some(p) = a.on.json {
        ctsdg_sim::util::write_atomic(&p, (serde_json::to_string_pretty(&r)? + "\n").as_bytes())?;
    }
    Ok(())
}

fn run_highway_env(mut a: Args) -> anyhow::Result<()> {
    if a.on.scenario == PathBuf::from("scenarios/bench-sim.toml") {
        a.on.scenario = PathBuf::from("scenarios/sim-shift.toml");
        a.on.domain.get_or_insert_with(|| "HE-FT-2".into());
    }
    let (suite, domain) = a.on.load()?;
    let work = tempfile::tempdir()?;
    eprintln!("perf sim --highway-env: {domain}, {} step(s), {} repetition(s) of plain highway-env and the backend ...", a.steps, a.on.repeats);
    let r = simbench::run_highway_env(&suite, &domain, &a.on.nets, work.path(), a.steps, a.on.repeats)?;
    let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(" ");
    outln!("domain {}: {} steps of 0.1 s, {} vehicles on the road at the end, {:.1} observed per step", r.domain, r.steps, r.vehicles_at_end, r.mean_observed);
    outln!("{:<40} {:>12}   wall s", "", "steps/s");
    outln!("{:<40} {:>12.0}   ({})", "plain highway-env (road.act + road.step)", r.plain_steps_per_s, fmt(&r.plain_s));
    outln!("{:<40} {:>12.0}   ({})", "backend + extraction (pyo3)", r.backend_steps_per_s, fmt(&r.backend_s));
    outln!("ratio (median backend / median plain): {:.3}x", r.ratio);
    if let Some(p) = a.on.json {
        ctsdg_sim::util::write_atomic(&p, (serde_json::to_string_pretty(&r)? + "\n").as_bytes())?;
    }
    Ok(())
}
