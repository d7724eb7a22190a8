//! `calibrate --recorded DATASET/DOMAIN --start SUITE.toml:DOMAIN --out DIR`: fits the
//! start domain's driver population to the recorded domain (`ctsdg_sim::calibrate`
//! does the work; this only wires the arguments, the progress and the summary).
use super::progress::{fmt_duration, sim_fraction, Progress};
use ctsdg_sim::calibrate::{self, evaluate::Event, params::RangeArg};
use ctsdg_sim::dataset::generate::WorkerMsg;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The recorded dataset domain to match (DATASET/DOMAIN, with its domain.json, e.g.
    /// made by `import interaction --zone`).
    #[arg(long)]
    pub recorded: PathBuf,
    /// The start domain: SUITE.toml:DOMAIN (its geometry, rule, speed limit and demand
    /// are kept; its driver population is fitted).
    #[arg(long, value_name = "SUITE.toml:DOMAIN")]
    pub start: String,
    /// Output directory (twin.toml, calibration.json, objective.png, overlay.png, and
    /// the cached evaluations: evals/, data/, nets/). Running again resumes.
    #[arg(long)]
    pub out: PathBuf,
    /// Evaluations (simulated twins), the start domain's included.
    #[arg(long, default_value_t = 40, value_parser = super::at_least_one)]
    pub budget: usize,
    /// Seed of the search.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulation worker processes (default: the number of cores).
    #[arg(long, value_parser = super::at_least_one)]
    pub workers: Option<usize>,
    /// Driver parameters to fit, comma-separated (default: every fittable one the
    /// start domain sets, and speedFactor).
    #[arg(long, value_delimiter = ',')]
    pub fit: Vec<String>,
    /// A parameter's search range, NAME=LO:HI (repeatable; fits NAME too).
    #[arg(long = "range", value_name = "NAME=LO:HI")]
    pub ranges: Vec<RangeArg>,
    /// Windows per class each evaluation simulates for.
    #[arg(long, default_value_t = 100, value_parser = super::at_least_one)]
    pub samples_per_class: usize,
    /// Simulated-time limit of each evaluation, seconds.
    #[arg(long, default_value_t = 3600.0, value_parser = super::positive_seconds)]
    pub time_limit: f64,
    /// Particles per generation of the swarm (default: 4 + the fitted parameters).
    #[arg(long, value_parser = super::at_least_one)]
    pub particles: Option<usize>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let (file, name) = a.start.rsplit_once(':').ok_or_else(|| anyhow::anyhow!("--start {}: write SUITE.toml:DOMAIN, e.g. scenarios/paper.toml:FT-1", a.start))?;
    let file = PathBuf::from(file);
    let suite = ctsdg_sim::scenario::load(&file)?;
    let start = suite.domain(name).ok_or_else(|| super::no_domain(&file, &suite, name))?.clone();
    super::check_out_dir(&a.out)?;
    let cfg = calibrate::Config {
        exe: std::env::current_exe()?,
        recorded: a.recorded,
        start,
        start_place: format!("{}:{name}", file.display()),
        suite_seed: suite.seed,
        out: a.out,
        budget: a.budget,
        seed: a.seed,
        workers: a.workers.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)),
        fit: a.fit,
        ranges: a.ranges,
        samples_per_class: a.samples_per_class,
        time_limit_s: a.time_limit,
        particles: a.particles,
    };
    let p = calibrate::prepare(&cfg)?;
    let names: Vec<String> = p.space.params.iter().map(|q| format!("{} [{}, {}] from {}", q.name, q.lo, q.hi, q.start)).collect();
    eprintln!(
        "calibrate {} against {} ({} windows, {}): {} evaluation(s) (the start, then {} particle(s) x {} generation(s)), {} per class each, on {} worker(s); fitting {}",
        cfg.start_place,
        cfg.recorded.display(),
        p.target.samples.len(),
        p.target.source,
        p.plan.evaluations(),
        p.plan.particles,
        p.plan.iterations + usize::from(p.plan.particles > 0),
        cfg.samples_per_class,
        cfg.workers,
        names.join(", ")
    );
    for line in &p.road.provenance {
        eprintln!("  road: {line}");
    }
    if let Some(c) = &p.road.check {
        eprintln!("  the twin's net: {}", c.summary());
    }
    super::progress::stop_on_interrupt()?;
    let cached = std::fs::read_dir(cfg.out.join("evals")).map(|r| r.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "json")).count()).unwrap_or(0);
    let total = p.plan.evaluations();
    let mut progress = Progress::new("calibrate", "evaluations", "{prefix} [{bar:25}] {pos}/{len} evaluations, ETA {eta} {msg}");
    progress.bar().set_prefix("calibrate");
    progress.start(total as u64, cached.min(total) as u64);
    let (mut done, mut running): (usize, BTreeMap<String, f64>) = (0, BTreeMap::new());
    let mut best = f64::INFINITY;
    let t0 = std::time::Instant::now();
    let mut on = |e: Event| match e {
        Event::Simulating { n } => progress.set_message(format!("simulating {n} twin(s), best {best:.4}")),
        Event::Sim { domain, msg } => {
            let f = match msg {
                WorkerMsg::Progress(p) => sim_fraction(p),
                _ => 1.0,
            };
            running.insert(domain.to_string(), f);
            progress.update(done as f64 + running.values().sum::<f64>(), format!("simulating {} twin(s), best {best:.4}", running.len()));
        }
        Event::Evaluated { eval, best: b } => {
            done += 1;
            best = b;
            running.remove(&eval.outcome.domain);
            let vals: Vec<String> = eval.outcome.params.iter().map(|(k, v)| format!("{k} {v}")).collect();
            let what = match &eval.outcome.error {
                Some(e) => format!("failed ({e})"),
                None => format!("objective {:.4}", eval.outcome.objective),
            };
            progress.println(format!("evaluation {}/{total}{}: {what}; {}", eval.index + 1, if eval.cached { " (cached)" } else { "" }, vals.join(", ")));
            progress.update(done as f64 + running.values().sum::<f64>(), format!("best {best:.4}"));
        }
    };
    let r = calibrate::run(&cfg, &p, &mut on);
    progress.finish();
    let s = match r {
        Ok(s) => s,
        Err(e @ calibrate::CalibrateError::Interrupted { .. }) => {
            eprintln!("{e}");
            std::process::exit(130);
        }
        Err(e) => return Err(e.into()),
    };
    outln!("calibrated {} against {} in {} ({} evaluations, {} from the cache)", cfg.start_place, cfg.recorded.display(), fmt_duration(t0.elapsed()), s.evaluations, s.cached);
    outln!("{:<12} {:>12} {:>12}", "term", "start", "twin");
    for t in calibrate::objective::TERMS {
        let v = |e: &calibrate::evaluate::Evaluation| e.outcome.terms.get(t.key).map_or("-".to_string(), |x| format!("{:.4}", x.distance));
        outln!("{:<12} {:>12} {:>12}", t.key, v(&s.start), v(&s.best));
    }
    outln!("{:<12} {:>12.4} {:>12.4}", "objective", s.start.outcome.objective, s.best.outcome.objective);
    for q in &p.space.params {
        outln!("{:<16} {:>8} -> {}", q.name, q.start, s.best.outcome.params[&q.name]);
    }
    for f in &s.files {
        outln!("wrote {}", f.display());
    }
    Ok(())
}
