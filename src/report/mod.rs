//! `collect`: turns a benchmark directory's plan (`bench.json`) and results
//! (`results.jsonl`) into tables (Markdown in `README.md`, and `tables/*.{md,csv,tex}`)
//! and plots (`plots/*.{svg,png}`). Reads nothing else but the trained models needed
//! for the t-SNE figure; never trains or simulates.
pub mod plots;
pub mod table;
pub mod tsne;

use crate::bench::{self, JobResult, Plan, Status};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
pub use table::{Cell, Exporter, Row, Table};

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Bench(#[from] bench::BenchError),
    #[error("{path}: {msg}")]
    Io { path: PathBuf, msg: String },
}

/// The ok results of the plan's jobs, by (split, method), ordered by seed index.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// (split, method) -> [(seed index, result)] of offline jobs.
    pub cells: BTreeMap<(String, String), Vec<(u64, JobResult)>>,
    /// The same for closed-loop jobs.
    pub closed: BTreeMap<(String, String), Vec<(u64, JobResult)>>,
    /// Jobs whose latest line is a failure.
    pub failed: Vec<JobResult>,
    /// Jobs with no line yet.
    pub missing: usize,
    pub total: usize,
}

impl Summary {
    /// Joins the latest result line of each planned job.
    pub fn new(plan: &Plan, lines: Vec<JobResult>) -> Summary {
        let latest = bench::latest_results(lines);
        let mut s = Summary { total: plan.jobs.len(), ..Default::default() };
        for j in &plan.jobs {
            match latest.get(&j.key) {
                Some(r) if r.status == Status::Ok && r.offline.is_some() => {
                    s.cells.entry((j.spec.split.clone(), j.spec.method.clone())).or_default().push((j.spec.seed_index, r.clone()));
                }
                Some(r) if r.status == Status::Ok && r.closed_loop.is_some() => {
                    s.closed.entry((j.spec.split.clone(), j.spec.method.clone())).or_default().push((j.spec.seed_index, r.clone()));
                }
                Some(r) => s.failed.push(r.clone()),
                None => s.missing += 1,
            }
        }
        for v in s.cells.values_mut().chain(s.closed.values_mut()) {
            v.sort_by_key(|(i, _)| *i);
        }
        s
    }

    /// One closed-loop metric of a cell, by seed.
    pub fn closed_values(&self, split: &str, method: &str, f: impl Fn(&bench::job::ClosedLoopMetrics) -> Option<f64>) -> Vec<f64> {
        self.closed
            .get(&(split.to_string(), method.to_string()))
            .map(|v| v.iter().filter_map(|(_, r)| r.closed_loop.as_ref().and_then(&f)).collect())
            .unwrap_or_default()
    }

    /// Target accuracies (0..1) of a cell, by seed.
    pub fn accuracies(&self, split: &str, method: &str) -> Vec<f64> {
        self.cells
            .get(&(split.to_string(), method.to_string()))
            .map(|v| v.iter().filter_map(|(_, r)| r.offline.as_ref().map(|o| o.accuracy)).collect())
            .unwrap_or_default()
    }

    /// Accuracies on one target domain of a cell, by seed.
    pub fn domain_accuracies(&self, split: &str, method: &str, domain: &str) -> Vec<f64> {
        self.cells
            .get(&(split.to_string(), method.to_string()))
            .map(|v| v.iter().filter_map(|(_, r)| r.offline.as_ref().and_then(|o| o.per_domain.get(domain)).map(|d| d.accuracy)).collect())
            .unwrap_or_default()
    }

    pub fn ok(&self) -> usize {
        self.cells.values().chain(self.closed.values()).map(Vec::len).sum()
    }
}

/// Methods of the main table: every method that is not an ablation variant.
pub fn main_methods(plan: &Plan) -> Vec<String> {
    let variants: Vec<&String> = plan.config.ablations.iter().flat_map(|a| &a.variants).collect();
    plan.config.methods.iter().filter(|m| !variants.contains(m)).cloned().collect()
}

/// The main table: rows = splits (grouped, with an average per group and overall when
/// there are several groups), columns = methods.
pub fn accuracy_table(plan: &Plan, s: &Summary, methods: &[String], id: &str, title: &str) -> Table {
    split_table(plan, methods, id, title, |sp, m| Cell::from_fractions(&s.accuracies(sp, m), plan.config.seeds.len()))
}

/// A table of any per-(split, method) cell, rows grouped and averaged as in
/// [`accuracy_table`].
pub fn split_table(plan: &Plan, methods: &[String], id: &str, title: &str, cell: impl Fn(&str, &str) -> Option<Cell>) -> Table {
    let mut t = Table { id: id.into(), title: title.into(), corner: "Source / Target".into(), columns: methods.to_vec(), rows: Vec::new(), highlight: true };
    let mut groups: Vec<String> = Vec::new();
    for sp in plan.splits() {
        if !groups.contains(&sp.group) {
            groups.push(sp.group.clone());
        }
    }
    let mut all = Vec::new();
    for g in &groups {
        let mut idx = Vec::new();
        for sp in plan.splits().iter().filter(|sp| &sp.group == g) {
            idx.push(t.rows.len());
            let cells = methods.iter().map(|m| cell(&sp.name, m)).collect();
            t.rows.push(Row::Data { label: sp.name.clone(), cells });
        }
        all.extend(idx.iter().copied());
        t.push_average(&if groups.len() > 1 { format!("Average ({g})") } else { "Average".to_string() }, &idx);
    }
    if groups.len() > 1 {
        t.push_average("Average (all)", &all);
    }
    t
}

/// For sweep suites: rows = swept value of the target domain (splits with one target
/// that is a sweep member), columns = methods.
pub fn sweep_table(plan: &Plan, s: &Summary) -> Option<Table> {
    let sw = plan.sweep.as_ref()?;
    let planned = plan.config.seeds.len();
    let mut rows: Vec<(Option<f64>, String, String, String)> = Vec::new(); // value, label, split, domain
    let repeated = targets_repeat(plan);
    for sp in plan.splits() {
        if let [t] = sp.target.as_slice() {
            if let Some((label, v)) = sw.members.get(t) {
                let src = if repeated {
                    format!("{label} (from {})", sp.source.join(","))
                } else {
                    label.clone()
                };
                rows.push((*v, src, sp.name.clone(), t.clone()));
            }
        }
    }
    if rows.is_empty() {
        return None;
    }
    rows.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal).then(a.1.cmp(&b.1)));
    let methods = plan.config.methods.clone();
    let mut t = Table { id: "sweep".into(), title: format!("Target accuracy (%) by {}", sw.vary), corner: sw.vary.clone(), columns: methods.clone(), rows: Vec::new(), highlight: true };
    for (_, label, split, dom) in &rows {
        let cells = methods.iter().map(|m| Cell::from_fractions(&s.domain_accuracies(split, m, dom), planned)).collect();
        t.rows.push(Row::Data { label: label.clone(), cells });
    }
    let idx: Vec<usize> = (0..t.rows.len()).collect();
    t.push_average("Average", &idx);
    Some(t)
}

/// Whether some single target domain is the target of more than one split (then
/// sweep rows and lines are told apart by their sources).
pub fn targets_repeat(plan: &Plan) -> bool {
    let mut seen = std::collections::BTreeSet::new();
    plan.splits().iter().filter(|sp| sp.target.len() == 1).any(|sp| !seen.insert(sp.target[0].clone()))
}

/// Every table of a benchmark: main, ablations, sweep.
pub fn tables(plan: &Plan, s: &Summary) -> Vec<Table> {
    let mut out = vec![accuracy_table(plan, s, &main_methods(plan), "accuracy", "Target accuracy (%), mean (std) over seeds")];
    for a in &plan.config.ablations {
        let mut cols = a.variants.clone();
        cols.push(a.base.clone());
        let id = if plan.config.ablations.len() == 1 { "ablation".to_string() } else { format!("ablation-{}", a.base) };
        out.push(accuracy_table(plan, s, &cols, &id, &format!("Ablation of {}: target accuracy (%), mean (std) over seeds", a.base)));
    }
    if let Some(t) = sweep_table(plan, s) {
        out.push(t);
    }
    if let Some(cl) = &plan.config.closed_loop {
        let planned = plan.config.seeds.len();
        let frac = |f: fn(&bench::job::ClosedLoopMetrics) -> Option<f64>| move |sp: &str, m: &str| Cell::from_fractions(&s.closed_values(sp, m, f), planned);
        out.push(split_table(plan, &cl.methods, "closed-loop", "Closed loop: accuracy of every online prediction on the target domains (%), mean (std) over seeds", frac(|c| Some(c.accuracy))));
        out.push(split_table(plan, &cl.methods, "closed-loop-first", "Closed loop: accuracy of each pair's first prediction (%), mean (std) over seeds", frac(|c| Some(c.first_prediction_accuracy))));
        if cl.react {
            // Counts, not percentages: vehicles in collisions with the model driving path A,
            // and in the same demand under SUMO's own right-of-way logic.
            let counts = |sp: &str, m: &str, f: fn(&bench::job::ReactMetrics) -> usize| {
                let xs = s.closed_values(sp, m, |c| c.react.as_ref().map(|r| f(r) as f64));
                Cell::from_fractions(&xs, planned).map(|c| Cell { mean: c.mean / 100.0, std: c.std / 100.0, ..c })
            };
            let mut cols = cl.methods.clone();
            cols.push("SUMO default".into());
            let first = cl.methods[0].clone();
            let mut t = split_table(plan, &cols, "closed-loop-react", "Closed loop, reactive vehicle: vehicles in collisions on the target domains, mean (std) over seeds", |sp, m| {
                if m == "SUMO default" { counts(sp, &first, |r| r.default_collision_vehicles) } else { counts(sp, m, |r| r.collision_vehicles) }
            });
            t.highlight = false;
            out.push(t);
        }
    }
    out
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |e| ReportError::Io { path: path.to_path_buf(), msg: e.to_string() }
}

/// What `collect` wrote.
#[derive(Debug, Clone, Default)]
pub struct Collected {
    pub readme: PathBuf,
    pub tables: Vec<PathBuf>,
    pub plots: Vec<PathBuf>,
    /// Figures that could not be drawn, with the reason.
    pub warnings: Vec<String>,
    pub ok: usize,
    pub failed: usize,
    pub missing: usize,
    pub total: usize,
}

/// Writes tables, plots and `README.md` for the benchmark in `out`.
pub fn collect(out: &Path) -> Result<Collected, ReportError> {
    let plan = bench::read_plan(out)?;
    let lines = bench::read_results(&out.join(bench::plan::RESULTS_FILE))?;
    let s = Summary::new(&plan, lines);
    let tabs = tables(&plan, &s);
    let mut c = Collected { ok: s.ok(), failed: s.failed.len(), missing: s.missing, total: s.total, ..Default::default() };
    let tdir = out.join("tables");
    std::fs::create_dir_all(&tdir).map_err(io(&tdir))?;
    for t in &tabs {
        for e in table::exporters() {
            let p = tdir.join(format!("{}.{}", t.id, e.extension()));
            crate::util::write_atomic(&p, e.render(t).as_bytes()).map_err(io(&p))?;
            c.tables.push(p);
        }
    }
    let pdir = out.join("plots");
    std::fs::create_dir_all(&pdir).map_err(io(&pdir))?;
    let mut figures: Vec<(String, PathBuf)> = Vec::new();
    let main_methods = main_methods(&plan);
    match plots::accuracy_bars(&plan, &s, &main_methods, "Target accuracy per split (mean, std over seeds)", &pdir.join("accuracy")) {
        Ok(()) => figures.push(("Target accuracy per split (mean and std over seeds)".into(), PathBuf::from("plots/accuracy.svg"))),
        Err(e) => c.warnings.push(format!("accuracy bars: {e}")),
    }
    for a in &plan.config.ablations {
        let mut cols = a.variants.clone();
        cols.push(a.base.clone());
        let stem = format!("ablation-{}", a.base);
        match plots::accuracy_bars(&plan, &s, &cols, &format!("Ablation of {}: target accuracy per split", a.base), &pdir.join(&stem)) {
            Ok(()) => figures.push((format!("Ablation of {}", a.base), PathBuf::from(format!("plots/{stem}.svg")))),
            Err(e) => c.warnings.push(format!("ablation bars: {e}")),
        }
    }
    if plan.sweep.is_some() {
        match plots::sweep_lines(&plan, &s, &pdir.join("sweep")) {
            Ok(true) => figures.push(("Target accuracy against the swept factor".into(), PathBuf::from("plots/sweep.svg"))),
            Ok(false) => {}
            Err(e) => c.warnings.push(format!("sweep plot: {e}")),
        }
    }
    match tsne::figures(out, &plan, &s, &pdir) {
        Ok((figs, warns)) => {
            figures.extend(figs);
            c.warnings.extend(warns);
        }
        Err(e) => c.warnings.push(format!("t-SNE: {e}")),
    }
    for (_, p) in &figures {
        c.plots.push(out.join(p));
        c.plots.push(out.join(p.with_extension("png")));
    }
    let readme = render_readme(out, &plan, &s, &tabs, &figures, &c.warnings);
    let rp = out.join("README.md");
    crate::util::write_atomic(&rp, readme.as_bytes()).map_err(io(&rp))?;
    c.readme = rp;
    Ok(c)
}

/// `run.json` of a benchmark directory: the last `bench` run's wall time and workers.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RunRecord {
    pub wall_s: f64,
    pub workers: usize,
    pub ran: usize,
    pub skipped: usize,
    pub command: String,
}

pub const RUN_FILE: &str = "run.json";

fn render_readme(out: &Path, plan: &Plan, s: &Summary, tabs: &[Table], figures: &[(String, PathBuf)], warnings: &[String]) -> String {
    let mut r = String::new();
    let cfg = &plan.config;
    let _ = writeln!(r, "# Benchmark: {} (preset {})\n", plan.suite, plan.preset);
    let _ = writeln!(
        r,
        "Scenario `{}`; {} splits x {} methods x {} seeds = {} jobs: {} done, {} failed, {} not run yet. \
         Training: at most {} epochs, patience {}, batch {}, validation share {}.\n",
        plan.scenario.display(),
        cfg.splits.len(),
        cfg.methods.len(),
        cfg.seeds.len(),
        s.total,
        s.ok(),
        s.failed.len(),
        s.missing,
        cfg.options.max_epochs,
        cfg.options.patience,
        cfg.options.batch_size,
        cfg.options.val_fraction
    );
    if let Ok(text) = std::fs::read_to_string(out.join(RUN_FILE)) {
        if let Ok(run) = serde_json::from_str::<RunRecord>(&text) {
            let _ = writeln!(r, "Last run: `{}`: {:.0} s wall time with {} workers ({} jobs run, {} already done).\n", run.command, run.wall_s, run.workers, run.ran, run.skipped);
        }
    }
    let _ = writeln!(r, "Cells: target accuracy in %, mean (sample std) over seeds; bold: best in the row; {} : fewer seeds than planned.\n", table::PARTIAL);
    for t in tabs {
        let _ = writeln!(r, "## {}\n", t.title);
        r += &table::Markdown.render(t);
        let _ = writeln!(r, "\n(also [CSV](tables/{0}.csv), [LaTeX](tables/{0}.tex))\n", t.id);
    }
    if !figures.is_empty() {
        let _ = writeln!(r, "## Plots\n");
        for (title, p) in figures {
            let _ = writeln!(r, "### {title}\n\n![{title}]({})\n\n([PNG]({}))\n", p.display(), p.with_extension("png").display());
        }
    }
    if !s.failed.is_empty() {
        let _ = writeln!(r, "## Failed jobs\n\n| split | method | seed | error |\n| --- | --- | ---: | --- |");
        for f in &s.failed {
            let _ = writeln!(r, "| {} | {} | {} | {} |", f.split, f.method, f.seed_index, f.error.as_deref().unwrap_or("").replace('|', "\\|"));
        }
        r.push('\n');
    }
    if !warnings.is_empty() {
        let _ = writeln!(r, "## Notes\n");
        for w in warnings {
            let _ = writeln!(r, "- {w}");
        }
        r.push('\n');
    }
    let _ = writeln!(r, "Made by `ctsdg-sim bench collect` from `bench.json` and `results.jsonl`.");
    r
}
