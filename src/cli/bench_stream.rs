//! `bench-stream`: cost of a trained predictor in the streaming loop.
use ctsdg_sim::pyenv::SumoEnv;
use ctsdg_sim::{scenario, simulate, stream};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Trained model directory.
    #[arg(long)]
    pub model: PathBuf,
    #[arg(long, default_value = "scenarios/bench-sim.toml")]
    pub scenario: PathBuf,
    /// Domain (default: the first).
    #[arg(long)]
    pub domain: Option<String>,
    #[arg(long, default_value = "bench")]
    pub preset: String,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 300.0)]
    pub duration: f64,
    #[arg(long, default_value_t = 2)]
    pub repeats: usize,
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let suite = scenario::load(&a.scenario)?;
    let preset = suite.preset(&a.preset)?.clone();
    let d = match &a.domain {
        Some(n) => suite.domain(n).ok_or_else(|| anyhow::anyhow!("{}: no domain '{n}'", a.scenario.display()))?,
        None => &suite.domains[0],
    };
    let jobs = simulate::ensure_nets(&SumoEnv::discover()?, &a.nets, &suite, &[d])?;
    let work = tempfile::tempdir()?;
    eprintln!("bench-stream: {} s of {}, constant vs model, {} repetition(s) ...", a.duration, d.name, a.repeats);
    let r = stream::bench::run(&jobs[0].net_dir, work.path(), &preset, &a.model, a.duration, a.repeats)?;
    println!("domain {}: {} s simulated per run, {:.1} live pairs per step on average (max {})", r.domain, r.duration_s, r.mean_live_pairs, r.max_live_pairs);
    let r2 = |v: &[f64]| v.iter().map(|x| (x * 100.0).round() / 100.0).collect::<Vec<_>>();
    println!("loop wall time, constant predictor: {:?} s", r2(&r.loop_constant_s));
    println!("loop wall time, {} (every window afresh, batched): {:?} s", r.model, r2(&r.loop_model_s));
    println!("loop wall time, the model through the per-pair cache: {:?} s", r2(&r.loop_model_cached_s));
    println!("ratio (model / constant): {:.3}x; prediction latency per step p50 {:.0} us, p99 {:.0} us; {:.0} windows/s in the loop", r.ratio, r.latency_us_p50, r.latency_us_p99, r.loop_windows_per_s);
    println!("ratio through the cache / constant: {:.3}x; latency p50 {:.0} us, p99 {:.0} us", r.ratio_cached, r.cached_latency_us_p50, r.cached_latency_us_p99);
    println!("  of the live windows {:.1}% unchanged since the last step (prediction reused by the cache), {:.2} of 10 steps projected per changed window", 100.0 * r.reused_share, r.steps_projected_per_changed_window);
    println!("loop CPU seconds (process, SUMO included): constant {:?}, model {:?}, cached {:?}", r2(&r.loop_constant_cpu_s), r2(&r.loop_model_cpu_s), r2(&r.loop_model_cached_cpu_s));
    println!("CPU ratio (model / constant): {:.3}x, cached {:.3}x; prediction CPU time per step p50 {:.0} us, p99 {:.0} us (cached p50 {:.0} us, p99 {:.0} us)", r.ratio_cpu, r.ratio_cached_cpu, r.latency_cpu_us_p50, r.latency_cpu_us_p99, r.cached_latency_cpu_us_p50, r.cached_latency_cpu_us_p99);
    for (b, w) in &r.raw_windows_per_s {
        println!("raw throughput at batch {b:>4}: {w:>9.0} windows/s");
    }
    if let Some(p) = a.json {
        ctsdg_sim::util::write_atomic(&p, (serde_json::to_string_pretty(&r)? + "\n").as_bytes())?;
    }
    Ok(())
}
