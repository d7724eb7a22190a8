//! `bench-sim`: throughput of simulate-and-extract against plain SUMO.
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
}

pub fn run(a: Args) -> anyhow::Result<()> {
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
