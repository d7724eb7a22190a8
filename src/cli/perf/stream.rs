//! `perf stream`: cost of a trained predictor in the streaming loop.
use ctsdg_sim::pyenv::SumoEnv;
use ctsdg_sim::{perf, scenario};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Trained model directory.
    #[arg(long)]
    pub model: PathBuf,
    /// Scenario file holding the domain to run.
    #[arg(long, default_value = "scenarios/bench-sim.toml")]
    pub scenario: PathBuf,
    /// Domain (default: the first).
    #[arg(long)]
    pub domain: Option<String>,
    /// Extraction preset of the scenario file (trigger, filters) the loop uses.
    #[arg(long, default_value = "bench")]
    pub preset: String,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 300.0)]
    pub duration: f64,
    /// Alternating repetitions of each side (constant predictor, model).
    #[arg(long, default_value_t = 2)]
    pub repeats: usize,
    /// Directory of built networks (built there if missing, as `nets build` does).
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let suite = scenario::load(&a.scenario)?;
    let preset = suite.preset(&a.preset)?.clone();
    let d = match &a.domain {
        Some(n) => suite.domain(n).ok_or_else(|| anyhow::anyhow!("{}: no domain '{n}'", a.scenario.display()))?,
        None => suite.domains.first().ok_or_else(|| anyhow::anyhow!("{}: no simulated domain ([[domain]]) to stream", a.scenario.display()))?,
    };
    let jobs = ctsdg_sim::netgen::ensure_nets(&SumoEnv::discover()?, &a.nets, &suite, &[d])?;
    let work = tempfile::tempdir()?;
    eprintln!("perf stream: {} s of {}, constant vs model, {} repetition(s) ...", a.duration, d.name, a.repeats);
    let r = perf::stream::run(&jobs[0].net_dir, work.path(), &preset, &a.model, a.duration, a.repeats)?;
    outln!("domain {}: {} s simulated per run, {:.1} live pairs per step on average (max {})", r.domain, r.duration_s, r.mean_live_pairs, r.max_live_pairs);
    let r2 = |v: &[f64]| v.iter().map(|x| (x * 100.0).round() / 100.0).collect::<Vec<_>>();
    outln!("loop wall time, constant predictor: {:?} s", r2(&r.loop_constant_s));
    outln!("loop wall time, {} (every window afresh, batched): {:?} s", r.model, r2(&r.loop_model_s));
    outln!("ratio (model / constant): {:.3}x; prediction latency per step p50 {:.0} us, p99 {:.0} us; {:.0} windows/s in the loop", r.ratio, r.latency_us_p50, r.latency_us_p99, r.loop_windows_per_s);
    outln!("loop CPU seconds (process, SUMO included): constant {:?}, model {:?}", r2(&r.loop_constant_cpu_s), r2(&r.loop_model_cpu_s));
    outln!("CPU ratio (model / constant): {:.3}x; prediction CPU time per step p50 {:.0} us, p99 {:.0} us", r.ratio_cpu, r.latency_cpu_us_p50, r.latency_cpu_us_p99);
    for (b, w) in &r.raw_windows_per_s {
        outln!("raw throughput at batch {b:>4}: {w:>9.0} windows/s");
    }
    if let Some(p) = a.json {
        ctsdg_sim::util::write_atomic(&p, (serde_json::to_string_pretty(&r)? + "\n").as_bytes())?;
    }
    Ok(())
}
