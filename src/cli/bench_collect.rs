//! `bench collect DIR`: folds a grid's results into tables and plots (also the last
//! step of `bench` and of `bench --executor slurm`). `report::collect` computes.
use anyhow::Context;
use ctsdg_sim::{bench, report};

pub fn collect(dir: &std::path::Path) -> anyhow::Result<()> {
    // A Slurm run's jobs left their results in their own files: fold them in first.
    if dir.join(bench::slurm::SLURM_DIR).is_dir() {
        bench::slurm::merge_job_results(dir).with_context(|| format!("merging the job results of {}", dir.display()))?;
    }
    let c = report::collect(dir).with_context(|| format!("collecting {}", dir.display()))?;
    for w in &c.warnings {
        eprintln!("note: {w}");
    }
    outln!(
        "{}: {}/{} jobs ok, {} failed, {} not run; {} tables, {} plots",
        c.readme.display(),
        c.ok,
        c.total,
        c.failed,
        c.missing,
        c.tables.len(),
        c.plots.len()
    );
    Ok(())
}
