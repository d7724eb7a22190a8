//! `bench --executor slurm` (submit, then watch until the jobs leave the queue and
//! collect), `bench status`, `bench cancel`, and the hidden `bench-slurm` subcommand
//! the generated scripts run (`prepare`: nets, datasets and plan; `task`: one array
//! task's chunk of jobs). The work is `ctsdg_sim::bench::slurm`.
use anyhow::Context;
use ctsdg_sim::bench::{self, runner::PoolEvent, slurm, BenchEvent};
use ctsdg_sim::dataset::generate::WorkerMsg;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct SlurmArgs {
    /// Slurm partition of every job (--executor slurm).
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit of every job, Slurm's format, e.g. 2:00:00 (--executor slurm).
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per Slurm task, also the workers each task runs at once (--executor slurm;
    /// default 1).
    #[arg(long)]
    pub cpus_per_task: Option<usize>,
    /// At most this many tasks of an array at once (--executor slurm).
    #[arg(long)]
    pub max_parallel: Option<usize>,
    /// An extra argument for every sbatch call, e.g. --sbatch-arg=--account=x
    /// (repeatable; --executor slurm).
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    pub sbatch_arg: Vec<String>,
    /// Submit and return instead of watching the jobs (--executor slurm).
    #[arg(long)]
    pub no_wait: bool,
}

impl SlurmArgs {
    pub fn options(&self) -> slurm::SlurmOptions {
        slurm::SlurmOptions {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task.unwrap_or(1),
            max_parallel: self.max_parallel,
            sbatch_args: self.sbatch_arg.clone(),
        }
    }

    /// The Slurm options mean nothing to the local executor: one clear error.
    pub fn reject_without_slurm(&self) -> anyhow::Result<()> {
        let given = [
            ("--partition", self.partition.is_some()),
            ("--time", self.time.is_some()),
            ("--cpus-per-task", self.cpus_per_task.is_some()),
            ("--max-parallel", self.max_parallel.is_some()),
            ("--sbatch-arg", !self.sbatch_arg.is_empty()),
            ("--no-wait", self.no_wait),
        ];
        if let Some((name, _)) = given.iter().find(|(_, g)| *g) {
            anyhow::bail!("{name} needs --executor slurm");
        }
        Ok(())
    }
}

#[derive(clap::Subcommand)]
pub enum SlurmWorkerCmd {
    /// Nets, datasets, plan and task lists (the prepare job).
    Prepare {
        /// `PrepareArgs` as JSON, or `@FILE`.
        args: String,
    },
    /// One array task: its chunk of a task list, through the worker pool.
    Task {
        list: PathBuf,
        /// Task index (default: $SLURM_ARRAY_TASK_ID).
        index: Option<usize>,
    },
}

pub fn worker(c: SlurmWorkerCmd) -> anyhow::Result<()> {
    match c {
        SlurmWorkerCmd::Prepare { args } => {
            let text = match args.strip_prefix('@') {
                Some(p) => std::fs::read_to_string(p).with_context(|| format!("reading {p}"))?,
                None => args,
            };
            let a: slurm::PrepareArgs = serde_json::from_str(&text).context("not valid prepare arguments")?;
            let sizes = slurm::run_prepare(&a, |ev| match ev {
                BenchEvent::Simulating { domains, .. } => eprintln!("simulating {} domain(s): {}", domains.len(), domains.join(", ")),
                BenchEvent::Importing { line } => eprintln!("{line}"),
                BenchEvent::Sim { domain, msg: WorkerMsg::Done(_) } => eprintln!("{domain}: done"),
                BenchEvent::Sim { domain, msg: WorkerMsg::Failed(e) } => eprintln!("{domain}: FAILED: {e}"),
                _ => {}
            })?;
            eprintln!(
                "prepared: {} training job(s) in {} task(s), {} closed-loop job(s) to run",
                sizes.train_jobs, sizes.train_tasks, sizes.closed_loop_jobs
            );
            Ok(())
        }
        SlurmWorkerCmd::Task { list, index } => {
            let index = match index {
                Some(i) => i,
                None => std::env::var("SLURM_ARRAY_TASK_ID")
                    .context("no task index given and SLURM_ARRAY_TASK_ID is not set")?
                    .parse()
                    .context("SLURM_ARRAY_TASK_ID is not a number")?,
            };
            let workers = std::env::var("SLURM_CPUS_PER_TASK").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
            let (ok, failed) = slurm::run_task(&list, index, workers, |ev| match ev {
                PoolEvent::Started { job, attempt } => eprintln!("start {} ({}), attempt {attempt}", job.key, job.label),
                PoolEvent::Retrying { job, error } => eprintln!("retrying {}: {error}", job.key),
                PoolEvent::Finished { job, result } => eprintln!("{} {}: {:?}{}", job.key, job.label, result.status, result.error.as_deref().map(|e| format!(": {e}")).unwrap_or_default()),
                PoolEvent::Tick { .. } => {}
            })?;
            eprintln!("task {index}: {ok} ok, {failed} failed");
            if failed > 0 {
                anyhow::bail!("{failed} job(s) failed");
            }
            Ok(())
        }
    }
}

fn counts(states: &[(bench::plan::PlannedJob, slurm::JobState)]) -> [usize; 5] {
    let mut c = [0; 5];
    for (_, s) in states {
        c[*s as usize] += 1;
    }
    c
}

fn counts_line(c: [usize; 5]) -> String {
    format!("{} done, {} running, {} pending, {} failed, {} not done", c[0], c[2], c[3], c[1], c[4])
}

/// Submits, then (unless `no_wait`) watches the queue until the submitted jobs are
/// gone, merges their results and collects.
pub fn submit_and_watch(opts: &bench::RunOptions, s: &slurm::SlurmOptions, no_wait: bool, no_collect: bool) -> anyhow::Result<()> {
    let out = &opts.out;
    let sum = slurm::submit(opts, s, |ev| {
        match ev {
            BenchEvent::Simulating { domains, .. } => eprintln!("simulating {} domain(s) first", domains.len()),
            BenchEvent::Importing { line } => eprintln!("{line}"),
            _ => {}
        }
    })?;
    let sd = out.join(slurm::SLURM_DIR);
    if sum.submitted.jobs.is_empty() && !bench::stop_requested() {
        outln!("{} jobs, all done: nothing to submit", sum.total);
    }
    for j in &sum.submitted.jobs {
        let what = match j.tasks {
            0 => "nets and datasets".to_string(),
            n => format!("array of {n} task(s)"),
        };
        outln!("submitted {} (Slurm job {}): {what}; script {}", j.name, j.id, j.script.display());
    }
    let ids = sum.submitted.ids().join(", ");
    if bench::stop_requested() {
        outln!("interrupted while submitting: the jobs submitted so far ({ids}) stay queued; `ctsdg-sim bench status {0}` shows them, `ctsdg-sim bench cancel {0}` cancels them", out.display());
        std::process::exit(130);
    }
    if !sum.submitted.jobs.is_empty() {
        let done = if sum.prepare { "the prepare job finds which are done".to_string() } else { format!("{} already done", sum.done) };
        outln!("{}: {} jobs ({done}); scripts, task lists and logs in {}", out.display(), sum.total, sd.display());
    }
    if no_wait {
        outln!("not waiting: `ctsdg-sim bench status {0}` shows progress, `ctsdg-sim bench collect {0}` makes the tables when they are done", out.display());
        return Ok(());
    }
    let ids = sum.submitted.ids();
    let mut last = String::new();
    loop {
        if bench::stop_requested() {
            outln!(
                "stopped watching; the submitted Slurm jobs ({}) keep running: `ctsdg-sim bench status {1}` shows them, `ctsdg-sim bench cancel {1}` cancels them, `ctsdg-sim bench collect {1}` makes the tables",
                ids.join(", "),
                out.display()
            );
            std::process::exit(130);
        }
        let Some(queue) = slurm::squeue(&ids)? else {
            outln!("squeue is not installed: cannot watch; `ctsdg-sim bench status {0}` and `ctsdg-sim bench collect {0}` work once the jobs are done", out.display());
            return Ok(());
        };
        if out.join(bench::plan::PLAN_FILE).is_file() {
            if let Ok((states, _)) = slurm::job_states(out) {
                let line = counts_line(counts(&states));
                if line != last {
                    eprintln!("slurm: {line}");
                    last = line;
                }
            }
        }
        if queue.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1000));
    }
    if !out.join(bench::plan::PLAN_FILE).is_file() {
        anyhow::bail!("the prepare job left no plan in {}: see its log in {}", out.display(), sd.join("logs").display());
    }
    let added = slurm::merge_job_results(out)?;
    let (states, _) = slurm::job_states(out)?;
    let c = counts(&states);
    outln!("{} jobs: {}; {added} new result(s) merged into {}", states.len(), counts_line(c), out.join(bench::plan::RESULTS_FILE).display());
    if !no_collect {
        super::bench_collect::collect(out)?;
    }
    if c[1] > 0 || c[4] > 0 {
        anyhow::bail!("{} job(s) failed and {} did not run (logs in {}); run the same command again to retry them", c[1], c[4], sd.join("logs").display());
    }
    Ok(())
}

pub fn status(dir: &Path) -> anyhow::Result<()> {
    let (states, queue) = slurm::job_states(dir)?;
    outln!("{}: {} jobs: {}", dir.display(), states.len(), counts_line(counts(&states)));
    for (j, s) in &states {
        if *s != slurm::JobState::Done {
            outln!("  {:?}\t{}\t{:?}\t{}\t{}\tseed {}", s, j.key, j.spec.kind, j.spec.split, j.spec.method, j.spec.seed_index);
        }
    }
    let sub = slurm::read_submitted(dir)?;
    if sub.jobs.is_empty() {
        outln!("no Slurm submission recorded (local run, or not submitted)");
        return Ok(());
    }
    for j in &sub.jobs {
        outln!("submitted {} = Slurm job {} ({} task(s))", j.name, j.id, j.tasks);
    }
    match queue {
        None => outln!("squeue: not installed"),
        Some(q) if q.is_empty() => outln!("squeue: none of these jobs is queued or running"),
        Some(q) => {
            outln!("squeue:");
            for (id, st) in q {
                outln!("  {id}\t{st}");
            }
        }
    }
    match slurm::sacct(dir)? {
        Ok(text) => {
            outln!("sacct:");
            for l in text.lines() {
                outln!("  {l}");
            }
        }
        Err(why) => outln!("sacct: unavailable ({why})"),
    }
    Ok(())
}

pub fn cancel(dir: &Path) -> anyhow::Result<()> {
    let ids = slurm::cancel(dir)?;
    outln!("cancelled Slurm job(s) {}; finished jobs keep their results, `ctsdg-sim bench status {}` shows what is left", ids.join(", "), dir.display());
    Ok(())
}
