//! `bench-sim`: throughput of simulate-and-extract against plain SUMO, or
//! (`--highway-env`) of the highway-env backend against plain highway-env.
use ctsdg_sim::{scenario, simbench};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario with the benchmark network.
    #[arg(long, default_value = "scenarios/bench-sim.toml")]
    pub scenario: PathBuf,
    /// Domain to run (default: the first).
    #[arg(long)]
    pub domain: Option<String>,
    /// Extraction preset whose time limit sets the simulated duration.
    #[arg(long, default_value = "bench")]
    pub preset: String,
    /// Alternating repetitions of each side.
    #[arg(long, default_value_t = 2)]
    pub repeats: usize,
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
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
    let suite = scenario::load(&a.scenario)?;
    let domain = a.domain.clone().unwrap_or_else(|| suite.domains[0].name.clone());
    let work = tempfile::tempdir()?;
    let exe = std::env::current_exe()?;
    eprintln!("bench-sim: {domain}, {} repetition(s) of plain sumo and the pipeline ...", a.repeats);
    let r = simbench::run(&exe, &suite, &domain, &a.preset, &a.nets, work.path(), a.repeats)?;
    println!("domain {}: {:.0} s simulated, {:.0} vehicles on the road on average, {:.2e} vehicle-steps", r.domain, r.simulated_s, r.mean_vehicles, r.vehicle_steps);
    println!("{:<28} {:>10} {:>18}", "", "wall s", "vehicle-steps/s");
    let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(" ");
    println!("{:<28} {:>10} {:>18.0}   ({})", "plain sumo (no client)", fmt(&[r.plain_s.iter().cloned().fold(f64::NAN, f64::min)]), r.plain_vehicle_steps_per_s, fmt(&r.plain_s));
    println!("{:<28} {:>10} {:>18.0}   ({})", "simulate + extract", fmt(&[r.pipeline_s.iter().cloned().fold(f64::NAN, f64::min)]), r.pipeline_vehicle_steps_per_s, fmt(&r.pipeline_s));
    println!("ratio (median pipeline / median plain): {:.3}x   samples found: {}", r.ratio, r.samples_found);
    if let Some(p) = a.json {
        ctsdg_sim::util::write_atomic(&p, (serde_json::to_string_pretty(&r)? + "\n").as_bytes())?;
    }
    Ok(())
}

fn run_highway_env(mut a: Args) -> anyhow::Result<()> {
    if a.scenario == PathBuf::from("scenarios/bench-sim.toml") {
        a.scenario = PathBuf::from("scenarios/sim-shift.toml");
        a.domain.get_or_insert_with(|| "HE-FT-2".into());
    }
    let suite = scenario::load(&a.scenario)?;
    let domain = a.domain.clone().unwrap_or_else(|| suite.domains[0].name.clone());
    let work = tempfile::tempdir()?;
    eprintln!("bench-sim --highway-env: {domain}, {} step(s), {} repetition(s) of plain highway-env and the backend ...", a.steps, a.repeats);
    let r = simbench::run_highway_env(&suite, &domain, &a.nets, work.path(), a.steps, a.repeats)?;
    let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(" ");
    println!("domain {}: {} steps of 0.1 s, {} vehicles on the road at the end, {:.1} observed per step", r.domain, r.steps, r.vehicles_at_end, r.mean_observed);
    println!("{:<40} {:>12}   wall s", "", "steps/s");
    println!("{:<40} {:>12.0}   ({})", "plain highway-env (road.act + road.step)", r.plain_steps_per_s, fmt(&r.plain_s));
    println!("{:<40} {:>12.0}   ({})", "backend + extraction (pyo3)", r.backend_steps_per_s, fmt(&r.backend_s));
    println!("ratio (median backend / median plain): {:.3}x", r.ratio);
    if let Some(p) = a.json {
        ctsdg_sim::util::write_atomic(&p, (serde_json::to_string_pretty(&r)? + "\n").as_bytes())?;
    }
    Ok(())
}
