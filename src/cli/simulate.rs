//! `simulate`: build nets if needed, then simulate every domain with extraction in
//! worker processes, with a progress bar per domain and a summary table.
//! `sim-worker` (hidden) is one such process.
use ctsdg_sim::pyenv::SumoEnv;
use ctsdg_sim::scenario;
use ctsdg_sim::dataset::generate::{self as simulate, WorkerMsg};
use ctsdg_sim::dataset::DatasetRecord;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::path::PathBuf;
use super::progress::{sim_fraction, sim_plan_line, SimProgress};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Dataset directory (default results/datasets/<suite>-<preset>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Extraction preset: quick, full, or one defined in the scenario's [extraction.*].
    #[arg(long, visible_alias = "data-preset", default_value = "quick")]
    pub preset: String,
    /// Only these domains (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub domain: Vec<String>,
    /// Worker processes (default: the number of cores).
    #[arg(long, value_parser = super::at_least_one)]
    pub jobs: Option<usize>,
    /// Root of the built nets.
    #[arg(long, default_value = "sumo_nets")]
    pub nets: PathBuf,
    /// Simulate every domain again, also those whose dataset in --out is complete and
    /// current (same domain, suite and preset: kept by default), and write into --out
    /// even when it holds another preset's or suite's datasets (they are overwritten).
    #[arg(long)]
    pub force: bool,
    /// Also print, per domain and 1 s bin of the arrival gap, the share of accepted
    /// pairs whose second (first) vehicle slowed down (the interactivity measurement).
    #[arg(long)]
    pub stats: bool,
}

#[derive(clap::Args)]
pub struct WorkerArgs {
    /// The task as JSON (`ctsdg_sim::worker::WorkerArgs` of a `SimTask`), or `@FILE`.
    pub args: String,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let suite = scenario::load(&a.scenario)?;
    let preset = suite.preset(&a.preset)?.clone();
    for d in &a.domain {
        if suite.domain(d).is_none() {
            return Err(super::no_domain(&a.scenario, &suite, d));
        }
    }
    let domains: Vec<_> = suite.domains.iter().filter(|d| a.domain.is_empty() || a.domain.contains(&d.name)).collect();
    if domains.is_empty() {
        anyhow::bail!("{}: no simulated domain ([[domain]]): nothing to simulate (recorded domains come from `import`)", a.scenario.display());
    }
    let out = a.out.unwrap_or_else(|| PathBuf::from(format!("results/datasets/{}-{}", suite.name, a.preset)));
    super::check_out_dir(&out)?;
    super::progress::stop_on_interrupt()?;
    // One run per dataset directory (held until this process ends); then no other
    // run's worker writes here, and temporary directories left by a killed run go.
    let _lock = ctsdg_sim::dirlock::lock_dir(&out)?;
    // Resume: a domain whose dataset is complete and current is kept (bench's test).
    let (kept, domains): (Vec<_>, Vec<_>) = domains.into_iter().partition(|d| !a.force && ctsdg_sim::dataset::fresh::is_current(&out, &suite, d, &a.preset, &preset));
    let kept: Vec<(String, DatasetRecord)> = kept.iter().map(|d| Ok((d.name.clone(), ctsdg_sim::dataset::load_record(&out.join(&d.name))?))).collect::<Result<_, ctsdg_sim::dataset::DatasetError>>()?;
    if !kept.is_empty() {
        let names: Vec<&str> = kept.iter().map(|(n, _)| n.as_str()).collect();
        eprintln!(
            "{} domain(s) already simulated into {} with preset '{}', kept: {} (--force simulates them again)",
            kept.len(),
            out.display(),
            a.preset,
            names.join(", ")
        );
    }
    let names: Vec<&str> = domains.iter().map(|d| d.name.as_str()).collect();
    ctsdg_sim::dataset::fresh::check_not_foreign(&out, &suite.name, &names, &a.preset, a.force)?;
    let workers = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    let jobs = if domains.is_empty() {
        Vec::new()
    } else {
        eprintln!("{}", sim_plan_line(&names, &out, &a.preset, &preset, workers));
        let env = SumoEnv::discover()?;
        match ctsdg_sim::netgen::ensure_nets(&env, &a.nets, &suite, &domains) {
            Ok(jobs) => jobs,
            // netconvert shares the terminal's Ctrl-C: its failure is the interrupt.
            Err(_) if ctsdg_sim::worker::stop_requested() => {
                eprintln!("interrupted while building the nets: no domain was simulated; run the same command again to resume");
                std::process::exit(130);
            }
            Err(e) => return Err(e.into()),
        }
    };
    let mp = MultiProgress::new();
    let style = ProgressStyle::with_template("{prefix:>10} [{bar:25}] {msg}").unwrap().progress_chars("=> ");
    let bars: Vec<ProgressBar> = jobs
        .iter()
        .map(|j| {
            let pb = mp.add(ProgressBar::new(1000));
            pb.set_style(style.clone());
            pb.set_prefix(j.domain.clone());
            pb.set_message("waiting");
            pb
        })
        .collect();
    let exe = std::env::current_exe()?;
    let mut plain = SimProgress::new("simulate", jobs.iter().map(|j| j.domain.clone()).collect());
    let results = simulate::run_pool(&exe, &jobs, &out, &a.preset, &preset, workers, 1, &ctsdg_sim::worker::stop_requested, |i, m| {
        plain.on_msg(i, m);
        match m {
            WorkerMsg::Progress(p) => {
                bars[i].set_position((sim_fraction(p) * 1000.0) as u64);
                bars[i].set_message(format!("t {:>6.0}/{:.0} s  yield {}/{}  pass {}/{}", p.t_s, p.limit_s, p.kept[0], p.wanted, p.kept[1], p.wanted));
            }
            WorkerMsg::Done(_) => bars[i].finish(),
            WorkerMsg::Failed(e) => bars[i].abandon_with_message(format!("FAILED: {e}")),
        }
    });
    plain.finish();
    mp.clear().ok();
    let interrupted = ctsdg_sim::worker::stop_requested();
    // The summary in the scenario's domain order, kept domains marked.
    let mut rows: Vec<(String, Result<DatasetRecord, String>, bool)> = jobs.iter().zip(results).map(|(j, r)| (j.domain.clone(), r.map_err(|e| e.to_string()), false)).collect();
    rows.extend(kept.into_iter().map(|(n, r)| (n, Ok(r), true)));
    rows.sort_by_key(|(n, _, _)| suite.domains.iter().position(|d| &d.name == n));
    outln!("dataset {}  (preset {}, {} per class wanted)", out.display(), a.preset, preset.samples_per_class);
    outln!("{:<12} {:>9} {:>10} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}  {}", "domain", "sim s", "candidates", "found Y", "found P", "kept Y", "kept P", "sd dA m", "sd dB m", "stopped");
    let mut failed = Vec::new();
    let mut unfinished = Vec::new();
    for (domain, r, was_kept) in &rows {
        match r {
            Ok(r) => outln!(
                "{:<12} {:>9.0} {:>10} {:>8} {:>8} {:>8} {:>8} {:>8.3} {:>8.3}  {}{}",
                domain,
                r.simulated_s,
                r.counts.candidates,
                r.counts.found[0],
                r.counts.found[1],
                r.counts.kept[0],
                r.counts.kept[1],
                r.lateral.std_d_a_m,
                r.lateral.std_d_b_m,
                r.stopped,
                if *was_kept { " (kept from an earlier run)" } else { "" }
            ),
            Err(e) if interrupted && e.ends_with(": interrupted") => {
                outln!("{domain:<12} interrupted");
                unfinished.push(domain.clone());
            }
            Err(e) => {
                outln!("{domain:<12} failed: {e}");
                failed.push(domain.clone());
            }
        }
    }
    for (domain, r, _) in &rows {
        let Ok(r) = r else { continue };
        for (c, class) in [(0, "yield"), (1, "pass")] {
            if (r.counts.kept[c] as usize) < r.samples_per_class {
                eprintln!("{}", short_class_warning(domain, class, r.counts.kept[c], r, &a.preset));
            }
        }
    }
    if a.stats {
        outln!("\naccepted pairs by arrival gap: share whose second (first) vehicle slowed to <= {:.0}% of its speed at the window's start", 100.0 * ctsdg_sim::extract::SLOWED_FRACTION);
        outln!("{:<12} {:>9} {:>8} {:>12} {:>12}", "domain", "gap s", "pairs", "2nd slowed %", "1st slowed %");
        for (domain, r, _) in &rows {
            let Ok(r) = r else { continue };
            for b in &r.counts.by_arrival_gap {
                let pct = |k: u64| if b.pairs > 0 { format!("{:.1}", 100.0 * k as f64 / b.pairs as f64) } else { "-".into() };
                outln!("{:<12} {:>9} {:>8} {:>12} {:>12}", domain, format!("{}-{}", b.gap_from_s, b.gap_to_s), b.pairs, pct(b.second_slowed), pct(b.first_slowed));
            }
        }
    }
    if interrupted {
        let done: Vec<&str> = rows.iter().filter(|(_, r, _)| r.is_ok()).map(|(n, _, _)| n.as_str()).collect();
        let done = if done.is_empty() { "none".to_string() } else { done.join(", ") };
        eprintln!(
            "interrupted: {} of {} domain(s) are done ({done}); not finished: {}; run the same command again to resume (the done domains are kept)",
            rows.len() - unfinished.len() - failed.len(),
            rows.len(),
            unfinished.join(", ")
        );
        std::process::exit(130);
    }
    if !failed.is_empty() {
        anyhow::bail!("{} domain(s) failed: {}", failed.len(), failed.join(", "));
    }
    Ok(())
}

/// The warning for a class that kept fewer windows than wanted, with how to get more.
fn short_class_warning(domain: &str, class: &str, kept: u64, r: &DatasetRecord, preset: &str) -> String {
    let how = format!(
        "it stopped at {:.0} s ({}): raise time_limit_s in [extraction.{preset}] of the scenario (now {:.0} s) or demand.veh_per_hour of domain {domain} (now {})",
        r.simulated_s, r.stopped, r.preset.time_limit_s, r.domain.demand.veh_per_hour
    );
    let refuse = if kept == 0 { "; train and evaluate refuse this domain unless --allow-single-class" } else { "" };
    format!("warning: {domain}: kept {kept} of {} {class} windows wanted; {how}{refuse}", r.samples_per_class)
}

pub fn worker(a: WorkerArgs) -> anyhow::Result<()> {
    let args = ctsdg_sim::worker::WorkerArgs::<simulate::SimTask>::parse(&a.args)?;
    let t = args.task;
    ctsdg_sim::worker::serve(|emit: &mut dyn FnMut(&WorkerMsg)| {
        match simulate::run_domain(&t.net_dir, &t.out, &t.preset_name, &t.preset, |p| emit(&WorkerMsg::Progress(p.clone()))) {
            Ok(r) => {
                emit(&WorkerMsg::Done(Box::new(r)));
                Ok(())
            }
            Err(e) => {
                emit(&WorkerMsg::Failed(e.to_string()));
                Err(e.into())
            }
        }
    })
}
