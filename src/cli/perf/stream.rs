//! `perf stream`: cost of a trained predictor in the streaming loop.
use ctsdg_sim::pyenv::SumoEnv;
use ctsdg_sim::perf;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Trained model directory.
    #[arg(long)]
    pub model: PathBuf,
    #[command(flatten)]
    pub on: super::On,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 300.0)]
    pub duration: f64,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let (suite, name) = a.on.load()?;
    let preset = suite.preset(&a.on.preset)?.clone();
    let d = suite.domain(&name).expect("On::load returns a domain of the suite");
    let jobs = ctsdg_sim::netgen::ensure_nets(&SumoEnv::discover()?, &a.on.nets, &suite, &[d])?;
    let work = tempfile::tempdir()?;
    eprintln!("perf stream: {} s of {}, constant vs model, {} repetition(s) ...", a.duration, d.name, a.on.repeats);
    let r = perf::stream::run(&jobs[0].net_dir, work.path(), &preset, &a.model, a.duration, a.on.repeats)?;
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
    if let Some(p) = a.on.json {
        ctsdg_sim::util::write_atomic(&p, (serde_json::to_string_pretty(&r)? + "\n").as_bytes())?;
    }
    Ok(())
}
