//! `collect`: turns a benchmark directory's plan (`bench.json`) and results
//! (`results.jsonl`) into tables (Markdown in `README.md`, and `tables/*.{md,csv,tex}`)
//! and plots (`plots/*.{svg,png}`). Reads nothing else but the trained models needed
//! for the t-SNE figure and the simulated datasets' `domain.json` (the datasets line);
//! never trains or simulates.
pub mod plots;
pub mod stats;
pub mod strata;
pub mod table;
pub mod tsne;

use crate::bench::{self, JobKind, JobResult, Plan, Status};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
pub use stats::Run;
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
    /// (target, method) -> [(seed index, result)] of in-domain jobs.
    pub in_domain: BTreeMap<(String, String), Vec<(u64, JobResult)>>,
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
                Some(r) if r.status == Status::Ok && r.offline.is_some() && j.spec.kind == JobKind::InDomain => {
                    s.in_domain.entry((j.spec.target.join(","), j.spec.method.clone())).or_default().push((j.spec.seed_index, r.clone()));
                }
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
        for v in s.cells.values_mut().chain(s.closed.values_mut()).chain(s.in_domain.values_mut()) {
            v.sort_by_key(|(i, _)| *i);
        }
        s
    }

    /// One closed-loop metric of a cell as runs (no training flags: the model is the
    /// offline twin's, whose flags the offline tables show).
    pub fn closed_runs(&self, split: &str, method: &str, f: impl Fn(&bench::job::ClosedLoopMetrics) -> Option<f64>) -> Vec<Run> {
        self.closed
            .get(&(split.to_string(), method.to_string()))
            .map(|v| {
                v.iter()
                    .filter_map(|(i, r)| Some(Run { split: r.split.clone(), seed: *i, value: f(r.closed_loop.as_ref()?)?, converged: None, degenerate: None }))
                    .collect()
            })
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
        self.cells.values().chain(self.closed.values()).chain(self.in_domain.values()).map(Vec::len).sum()
    }

    /// Offline runs of a cell: target accuracy (all targets, or `domain` only).
    pub fn runs(&self, split: &str, method: &str, domain: Option<&str>) -> Vec<Run> {
        offline_runs(self.cells.get(&(split.to_string(), method.to_string())), |o| match domain {
            None => Some(o.accuracy),
            Some(d) => o.per_domain.get(d).map(|x| x.accuracy),
        })
    }

    /// In-domain runs of a method on `target` (held-out accuracy).
    pub fn in_domain_runs(&self, target: &str, method: &str) -> Vec<Run> {
        offline_runs(self.in_domain.get(&(target.to_string(), method.to_string())), |o| Some(o.accuracy))
    }

    /// Every offline and in-domain run: (runs with a `converged` flag, of which not
    /// converged, runs with a `degenerate` flag, of which degenerate).
    pub fn flag_counts(&self) -> FlagCounts {
        let mut c = FlagCounts::default();
        for (_, r) in self.cells.values().chain(self.in_domain.values()).flatten() {
            let Some(o) = &r.offline else { continue };
            c.runs += 1;
            if let Some(conv) = converged(o) {
                c.with_converged += 1;
                c.not_converged += usize::from(!conv);
            }
            if let Some(d) = o.degenerate {
                c.with_degenerate += 1;
                c.degenerate += usize::from(d);
            }
        }
        c
    }
}

/// Runs that recorded the convergence rule's early-plateau check, of which restarted,
/// and of which still on a plateau after it (flagged).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RestartCounts {
    pub checked: usize,
    pub restarted: usize,
    pub flagged: usize,
}

impl Summary {
    /// Every offline and in-domain run trained by epochs (see [`RestartCounts`]).
    pub fn restart_counts(&self) -> RestartCounts {
        let mut c = RestartCounts::default();
        for (_, r) in self.cells.values().chain(self.in_domain.values()).flatten() {
            let Some(o) = &r.offline else { continue };
            let Some(restarted) = o.restarted else { continue };
            c.checked += 1;
            c.restarted += usize::from(restarted);
            c.flagged += usize::from(o.plateau == Some(true));
        }
        c
    }
}

/// The README's line on the convergence rule and the share of runs it restarted.
fn convergence_line(s: &Summary) -> String {
    use crate::model::train::{MIN_EPOCHS, PLATEAU_EPOCHS, PLATEAU_MARGIN};
    let c = s.restart_counts();
    if c.checked == 0 {
        return String::new();
    }
    format!(
        "Convergence: a run is converged when early stopping ended it (its validation loss did not improve for `patience` epochs) after at least {MIN_EPOCHS} epochs and not on an early plateau (best epoch within the first {PLATEAU_EPOCHS}, validation accuracy at most {:.0} points above the class prior); a run on an early plateau is restarted once from a seed derived from its own, and flagged when still on one. Restarted: {} of {} trained runs ({:.1}%); still on a plateau after the restart (flagged): {}.\n\n",
        PLATEAU_MARGIN * 100.0,
        c.restarted,
        c.checked,
        100.0 * c.restarted as f64 / c.checked as f64,
        c.flagged
    )
}

/// The README's minimum detectable difference: per row kind of the paired table
/// against ERM (else cv-tta), the number of pairs and the half-width of the paired 95%
/// interval, median (and range) over the methods.
pub fn detectable_line(tabs: &[Table]) -> String {
    let Some(t) = PAIRED_BASES.iter().find_map(|(_, id, _)| tabs.iter().find(|t| t.id == *id)) else { return String::new() };
    // (row label, n pairs, half-widths)
    let mut rows: Vec<(String, usize, Vec<f64>)> = Vec::new();
    for r in &t.rows {
        let Row::Data { label, cells, .. } = r else { continue };
        for c in cells.iter().flatten() {
            if let Some((lo, hi)) = c.ci {
                match rows.iter_mut().find(|x| &x.0 == label) {
                    Some(x) => x.2.push((hi - lo) / 2.0),
                    None => rows.push((label.clone(), c.n, vec![(hi - lo) / 2.0])),
                }
            }
        }
    }
    let pooled: Vec<&(String, usize, Vec<f64>)> = rows.iter().filter(|r| r.0.starts_with("pooled")).collect();
    let shown: Vec<&(String, usize, Vec<f64>)> = if pooled.is_empty() { rows.iter().collect() } else { pooled };
    if shown.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = shown
        .iter()
        .map(|(label, n, hw)| {
            let mut v = hw.clone();
            v.sort_by(f64::total_cmp);
            let med = if v.len() % 2 == 1 { v[v.len() / 2] } else { (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0 };
            format!("{label}: ±{med:.2} points with n={n} pairs (range ±{:.2} to ±{:.2} over the methods)", v[0], v[v.len() - 1])
        })
        .collect();
    let single: Vec<usize> = rows.iter().filter(|r| !r.0.starts_with("pooled")).map(|r| r.1).collect();
    let per_split = match (single.iter().min(), single.iter().max()) {
        (Some(a), Some(b)) if a == b => format!(" A single split has n={a} pairs."),
        (Some(a), Some(b)) => format!(" A single split has n={a} to {b} pairs."),
        _ => String::new(),
    };
    format!(
        "Minimum detectable difference (the half-width of the paired 95% bootstrap interval of table `{}`, median over the methods): {}. A difference smaller than this cannot be told from zero.{per_split}\n\n",
        t.id,
        parts.join("; ")
    )
}

/// Counts of flagged offline runs (see [`Summary::flag_counts`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FlagCounts {
    pub runs: usize,
    pub with_converged: usize,
    pub not_converged: usize,
    pub with_degenerate: usize,
    pub degenerate: usize,
}

/// A run's `converged` flag; lines written before the field existed fall back to
/// `stopped_early` (the same condition: early stopping ended it before the cap). A run
/// fitted without epochs (a reference rule) has no convergence to report (`None`).
fn converged(o: &bench::job::OfflineMetrics) -> Option<bool> {
    o.converged.or((o.epochs_run > 0).then_some(o.stopped_early))
}

fn offline_runs(v: Option<&Vec<(u64, JobResult)>>, value: impl Fn(&bench::job::OfflineMetrics) -> Option<f64>) -> Vec<Run> {
    v.map(|v| {
        v.iter()
            .filter_map(|(i, r)| {
                let o = r.offline.as_ref()?;
                Some(Run { split: r.split.clone(), seed: *i, value: value(o)?, converged: converged(o), degenerate: o.degenerate })
            })
            .collect()
    })
    .unwrap_or_default()
}

/// A method's column header: references are labelled as such.
pub fn column_label(plan: &Plan, method: &str) -> String {
    if plan.config.is_reference(method) {
        format!("{method} (reference)")
    } else {
        method.to_string()
    }
}

/// Methods of the main table: every method that is not an ablation variant.
pub fn main_methods(plan: &Plan) -> Vec<String> {
    let variants: Vec<&String> = plan.config.ablations.iter().flat_map(|a| &a.variants).collect();
    plan.config.methods.iter().filter(|m| !variants.contains(m)).cloned().collect()
}

/// The main table: rows = splits (grouped, with an average per group and overall when
/// there are several groups), columns = methods; then, with an in-domain ceiling, an
/// `in-domain` row and a gap row per target.
pub fn accuracy_table(plan: &Plan, s: &Summary, methods: &[String], id: &str, title: &str) -> Table {
    let mut t = split_table(plan, methods, id, title, 100.0, |sp, m| s.runs(sp, m, None));
    add_in_domain_rows(&mut t, plan, s, methods);
    t
}

/// `method`'s runs on `target` (its accuracy on that domain) over every split whose
/// targets include it, pooled over (split, seed).
fn target_runs(plan: &Plan, s: &Summary, method: &str, target: &str) -> Vec<Run> {
    plan.splits().iter().filter(|sp| sp.target.iter().any(|t| t == target)).flat_map(|sp| s.runs(&sp.name, method, Some(target))).collect()
}

/// Which splits a gap row compares the in-domain ceiling with: the splits of one
/// kind. A leave-one-domain-out split is `Lodo` whatever its domains; a split of
/// another form whose targets are all recorded and whose sources are all simulated is
/// `SimToReal`; the others go by their form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapFamily {
    Lodo,
    SimToReal,
    Subsets,
    Listed,
    Unknown,
}

impl GapFamily {
    /// The family of a split.
    pub fn of(plan: &Plan, sp: &bench::SplitSpec) -> GapFamily {
        use bench::SplitKind as K;
        match sp.kind {
            K::LeaveOneOut => GapFamily::Lodo,
            _ if sp.target.iter().all(|t| plan.is_recorded(t)) && !sp.source.iter().any(|d| plan.is_recorded(d)) => GapFamily::SimToReal,
            K::Subsets => GapFamily::Subsets,
            K::EachTarget | K::Explicit => GapFamily::Listed,
            K::Unknown => GapFamily::Unknown,
        }
    }

    /// The gap row's label for `target` (already marked if recorded):
    /// `gap T (in-domain - LODO)`, `sim-to-real gap T (in-domain - sim-to-real)`, ...
    pub fn gap_label(self, target: &str) -> String {
        let (prefix, what) = match self {
            GapFamily::Lodo => ("", "LODO"),
            GapFamily::SimToReal => ("sim-to-real ", "sim-to-real"),
            GapFamily::Subsets => ("subsets ", "source subsets"),
            GapFamily::Listed => ("listed-splits ", "listed splits"),
            GapFamily::Unknown => ("cross-domain ", "cross-domain"),
        };
        format!("{prefix}gap {target} (in-domain - {what})")
    }
}

/// Per in-domain target: `in-domain T` (methods that cannot train on one domain say
/// so) and one gap row per family of the splits with target T ([`GapFamily`], in order
/// of first use): in-domain minus the mean over that family's (split, seed) runs on T.
fn add_in_domain_rows(t: &mut Table, plan: &Plan, s: &Summary, methods: &[String]) {
    let Some(d) = &plan.config.in_domain else { return };
    let planned = plan.config.seeds.len();
    for target in &d.targets {
        let label = bench::plan::in_domain_label(&domain_label(plan, target));
        let runs: Vec<Vec<Run>> = methods.iter().map(|m| s.in_domain_runs(target, m)).collect();
        let cells: Vec<Option<Cell>> = runs.iter().map(|r| Cell::from_runs(r, planned, 100.0)).collect();
        let notes = methods.iter().enumerate().filter_map(|(i, m)| d.needs_sources.get(m).map(|n| (i, format!("needs >= {n} sources")))).collect();
        let means: Vec<Option<f64>> = cells.iter().map(|c| c.map(|c| c.mean)).collect();
        let best = stats::significant_best(&means, &runs, &format!("{}/{label}", t.id));
        let with_target: Vec<&bench::SplitSpec> = plan.splits().iter().filter(|sp| sp.target.iter().any(|x| x == target)).collect();
        let mut families: Vec<GapFamily> = Vec::new();
        for sp in &with_target {
            let f = GapFamily::of(plan, sp);
            if !families.contains(&f) {
                families.push(f);
            }
        }
        let mut gap_rows = Vec::new();
        for f in families {
            let gaps = methods
                .iter()
                .zip(&cells)
                .map(|(m, c)| {
                    let other: Vec<Run> = with_target.iter().filter(|sp| GapFamily::of(plan, sp) == f).flat_map(|sp| s.runs(&sp.name, m, Some(target))).collect();
                    c.filter(|_| !other.is_empty()).map(|c| c.mean - 100.0 * stats::mean(&other.iter().map(|r| r.value).collect::<Vec<_>>()))
                })
                .collect();
            gap_rows.push(Row::Gap { label: f.gap_label(&domain_label(plan, target)), values: gaps });
        }
        t.rows.push(Row::Data { label, cells, notes, best });
        t.rows.extend(gap_rows);
    }
}

/// Mark of a recorded domain in table labels.
pub const RECORDED_MARK: &str = " (recorded)";

/// A domain's name in table labels: recorded domains carry [`RECORDED_MARK`].
pub fn domain_label(plan: &Plan, domain: &str) -> String {
    if plan.is_recorded(domain) { format!("{domain}{RECORDED_MARK}") } else { domain.to_string() }
}

/// A split's row label: its name, with its recorded domains marked
/// (`A,B / int-rec (recorded)`).
pub fn split_label(plan: &Plan, sp: &bench::SplitSpec) -> String {
    if !sp.source.iter().chain(&sp.target).any(|d| plan.is_recorded(d)) {
        return sp.name.clone();
    }
    let side = |ds: &[String]| ds.iter().map(|d| domain_label(plan, d)).collect::<Vec<_>>().join(",");
    format!("{} / {}", side(&sp.source), side(&sp.target))
}

/// A table of any per-(split, method) runs, rows grouped and averaged as in
/// [`accuracy_table`]; values times `scale` (100 for accuracies). The best mark goes to
/// the highest mean only where its paired bootstrap interval against the runner-up
/// excludes 0 (average rows: pairs pooled over the group's splits).
pub fn split_table(plan: &Plan, methods: &[String], id: &str, title: &str, scale: f64, runs: impl Fn(&str, &str) -> Vec<Run>) -> Table {
    let planned = plan.config.seeds.len();
    let columns = methods.iter().map(|m| column_label(plan, m)).collect();
    let mut t = Table { id: id.into(), title: title.into(), corner: "Source / Target".into(), columns, rows: Vec::new(), highlight: true };
    let groups = groups(plan);
    let mut all = Vec::new();
    let mut all_runs: Vec<Vec<Run>> = vec![Vec::new(); methods.len()];
    let set_best = |t: &mut Table, row: usize, pooled: &[Vec<Run>]| {
        let (means, label): (Vec<Option<f64>>, String) = match &t.rows[row] {
            Row::Data { cells, label, .. } => (cells.iter().map(|c| c.map(|c| c.mean)).collect(), label.clone()),
            Row::Average { values, label, .. } => (values.clone(), label.clone()),
            Row::Gap { .. } => return,
        };
        let b = stats::significant_best(&means, pooled, &format!("{id}/{label}"));
        match &mut t.rows[row] {
            Row::Data { best, .. } | Row::Average { best, .. } => *best = b,
            Row::Gap { .. } => {}
        }
    };
    for g in &groups {
        let mut idx = Vec::new();
        let mut group_runs: Vec<Vec<Run>> = vec![Vec::new(); methods.len()];
        for sp in plan.splits().iter().filter(|sp| &sp.group == g) {
            idx.push(t.rows.len());
            let rs: Vec<Vec<Run>> = methods.iter().map(|m| runs(&sp.name, m)).collect();
            let cells = rs.iter().map(|r| Cell::from_runs(r, planned, scale)).collect();
            t.rows.push(Row::data(split_label(plan, sp), cells));
            set_best(&mut t, idx[idx.len() - 1], &rs);
            for (acc, r) in group_runs.iter_mut().zip(rs) {
                acc.extend(r);
            }
        }
        all.extend(idx.iter().copied());
        let row = t.push_average(&if groups.len() > 1 { format!("Average ({g})") } else { "Average".to_string() }, &idx);
        set_best(&mut t, row, &group_runs);
        for (acc, r) in all_runs.iter_mut().zip(group_runs) {
            acc.extend(r);
        }
    }
    if groups.len() > 1 {
        let row = t.push_average("Average (all)", &all);
        set_best(&mut t, row, &all_runs);
    }
    t
}

/// The methods every paired table compares the others with, in this order, with the
/// table ids and the names in their titles: ERM (the learned baseline) and `cv-tta`
/// (the constant-velocity rule: "better than the physics rule?").
pub const PAIRED_BASES: [(&str, &str, &str); 2] = [("erm", "paired-erm", "ERM"), ("cv-tta", "paired-cv-tta", "cv-tta")];

/// Every method against `base` (one of [`PAIRED_BASES`]) on the same (split, seed)
/// pairs: mean difference of target accuracy in points with a 95% bootstrap interval
/// (seeded by `<table id>/<row>/<method>`), per split and pooled per group (`None`
/// without `base` in the grid).
pub fn paired_table(plan: &Plan, s: &Summary, base: &str) -> Option<Table> {
    let (_, id, name) = PAIRED_BASES.iter().copied().find(|(b, _, _)| *b == base)?;
    if !plan.config.methods.iter().any(|m| m == base) {
        return None;
    }
    let others: Vec<String> = plan.config.methods.iter().filter(|m| *m != base).cloned().collect();
    if others.is_empty() {
        return None;
    }
    let mut t = Table {
        id: id.into(),
        title: format!("Paired difference to {name}: target accuracy minus {name}'s on the same (split, seed) pairs (points), mean [95% bootstrap interval] n"),
        corner: "Source / Target".into(),
        columns: others.iter().map(|m| column_label(plan, m)).collect(),
        rows: Vec::new(),
        highlight: false,
    };
    let planned = plan.config.seeds.len();
    let cell = |label: &str, m: &str, a: &[Run], b: &[Run], planned: usize| -> Option<Cell> {
        let d: Vec<f64> = stats::paired(a, b).into_iter().map(|x| x * 100.0).collect();
        Cell::from_values(&d, planned).map(|c| Cell { ci: stats::bootstrap_ci(&d, stats::seed_for(&format!("{id}/{label}/{m}"))), ..c })
    };
    let groups = groups(plan);
    for g in &groups {
        let splits: Vec<&bench::SplitSpec> = plan.splits().iter().filter(|sp| &sp.group == g).collect();
        for sp in &splits {
            let b = s.runs(&sp.name, base, None);
            let cells = others.iter().map(|m| cell(&sp.name, m, &s.runs(&sp.name, m, None), &b, planned)).collect();
            t.rows.push(Row::data(split_label(plan, sp), cells));
        }
        if splits.len() > 1 {
            let label = format!("pooled ({g})");
            let b: Vec<Run> = splits.iter().flat_map(|sp| s.runs(&sp.name, base, None)).collect();
            let cells = others
                .iter()
                .map(|m| {
                    let a: Vec<Run> = splits.iter().flat_map(|sp| s.runs(&sp.name, m, None)).collect();
                    cell(&label, m, &a, &b, planned * splits.len())
                })
                .collect();
            t.rows.push(Row::data(label, cells));
        }
    }
    Some(t)
}

/// The splits' groups, in order of first use.
fn groups(plan: &Plan) -> Vec<String> {
    let mut groups: Vec<String> = Vec::new();
    for sp in plan.splits() {
        if !groups.contains(&sp.group) {
            groups.push(sp.group.clone());
        }
    }
    groups
}

/// Targets of the splits with a single target, in suite-file order of first use.
fn single_targets(plan: &Plan) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for sp in plan.splits() {
        if let [t] = sp.target.as_slice() {
            if !out.contains(t) {
                out.push(t.clone());
            }
        }
    }
    out
}

/// How far every method is from each reference predictor and from the in-domain
/// ceiling, per target: rows = methods, columns = (target, reference or ceiling). A
/// reference column holds the paired difference (method minus reference, points) over
/// the (split, seed) runs of every split with that target, with its bootstrap
/// interval; the ceiling column holds the method's mean minus the best in-domain mean
/// on that target. `None` when the grid has neither references nor a ceiling.
pub fn reference_table(plan: &Plan, s: &Summary) -> Option<Table> {
    let refs = &plan.config.references;
    let in_domain = plan.config.in_domain.as_ref();
    if refs.is_empty() && in_domain.is_none() {
        return None;
    }
    let id = "references";
    let targets = single_targets(plan);
    let mut columns = Vec::new();
    let mut kinds: Vec<(String, Option<String>)> = Vec::new(); // (target, Some(reference) | None = ceiling)
    for t in &targets {
        for r in refs {
            columns.push(format!("{t}: - {r}"));
            kinds.push((t.clone(), Some(r.clone())));
        }
        if in_domain.is_some_and(|d| d.targets.contains(t)) {
            columns.push(format!("{t}: - in-domain"));
            kinds.push((t.clone(), None));
        }
    }
    if columns.is_empty() {
        return None;
    }
    let ceiling = |t: &str| -> Option<f64> {
        let d = in_domain?;
        d.methods.iter().map(|m| s.in_domain_runs(t, m)).filter(|r| !r.is_empty()).map(|r| 100.0 * stats::mean(&r.iter().map(|x| x.value).collect::<Vec<_>>())).fold(None, |b: Option<f64>, v| Some(b.map_or(v, |b| b.max(v))))
    };
    let mut t = Table {
        id: id.into(),
        title: "Distance to the references and to the in-domain ceiling (points): method minus reference on the same (split, seed) pairs, mean [95% bootstrap interval] n; method minus the best in-domain mean, mean (std) n".into(),
        corner: "Method".into(),
        columns,
        rows: Vec::new(),
        highlight: false,
    };
    let planned = plan.config.seeds.len();
    for m in &plan.config.methods {
        let cells = kinds
            .iter()
            .map(|(target, r)| {
                let mine = target_runs(plan, s, m, target);
                let n_splits = plan.splits().iter().filter(|sp| sp.target.iter().any(|x| x == target)).count();
                match r {
                    Some(r) if r == m => None,
                    Some(r) => {
                        let d: Vec<f64> = stats::paired(&mine, &target_runs(plan, s, r, target)).into_iter().map(|x| x * 100.0).collect();
                        Cell::from_values(&d, planned * n_splits).map(|c| Cell { ci: stats::bootstrap_ci(&d, stats::seed_for(&format!("{id}/{m}/{target}/{r}"))), ..c })
                    }
                    None => {
                        let c = ceiling(target)?;
                        Cell::from_values(&mine.iter().map(|x| x.value * 100.0 - c).collect::<Vec<_>>(), planned * n_splits)
                    }
                }
            })
            .collect();
        t.rows.push(Row::data(column_label(plan, m), cells));
    }
    Some(t)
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
    let in_domain: Vec<String> = plan.config.in_domain.as_ref().map(|d| d.methods.clone()).unwrap_or_default();
    let mut columns: Vec<String> = methods.iter().map(|m| column_label(plan, m)).collect();
    columns.extend(in_domain.iter().map(|m| format!("{m} (in-domain)")));
    let mut t = Table { id: "sweep".into(), title: format!("Target accuracy (%) by {}", sw.vary), corner: sw.vary.clone(), columns, rows: Vec::new(), highlight: true };
    for (_, label, split, dom) in &rows {
        let mut runs: Vec<Vec<Run>> = methods.iter().map(|m| s.runs(split, m, Some(dom))).collect();
        runs.extend(in_domain.iter().map(|m| s.in_domain_runs(dom, m)));
        let cells: Vec<Option<Cell>> = runs.iter().map(|r| Cell::from_runs(r, planned, 100.0)).collect();
        // The best mark compares the leave-one-domain-out columns only (in-domain runs
        // see the target and pair with nothing).
        let means: Vec<Option<f64>> = cells.iter().take(methods.len()).map(|c| c.map(|c| c.mean)).collect();
        let best = stats::significant_best(&means, &runs[..methods.len()], &format!("sweep/{label}"));
        t.rows.push(Row::Data { label: label.clone(), cells, notes: BTreeMap::new(), best });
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
    let mut out = vec![accuracy_table(plan, s, &main_methods(plan), "accuracy", "Target accuracy (%), mean (std) n over seeds")];
    for (base, _, _) in PAIRED_BASES {
        out.extend(paired_table(plan, s, base));
    }
    out.extend(reference_table(plan, s));
    for a in &plan.config.ablations {
        let mut cols = a.variants.clone();
        cols.push(a.base.clone());
        let id = if plan.config.ablations.len() == 1 { "ablation".to_string() } else { format!("ablation-{}", a.base) };
        out.push(accuracy_table(plan, s, &cols, &id, &format!("Ablation of {}: target accuracy (%), mean (std) n over seeds", a.base)));
    }
    if let Some(t) = sweep_table(plan, s) {
        out.push(t);
    }
    out.extend(strata::offline_tables(plan, s));
    if let Some(cl) = &plan.config.closed_loop {
        let frac = |f: fn(&bench::job::ClosedLoopMetrics) -> Option<f64>| move |sp: &str, m: &str| s.closed_runs(sp, m, f);
        out.push(split_table(plan, &cl.methods, "closed-loop", "Closed loop, comparable with offline: accuracy at the offline trigger moment on the pairs that pass the offline filters, live on the target domains (%), mean (std) n over seeds", 100.0, frac(|c| c.trigger_accuracy)));
        out.push(split_table(plan, &cl.methods, "closed-loop-all-pairs", "Closed loop, all live pairs (not comparable with offline): accuracy of every online prediction of every approaching A x B pair at every step (%), mean (std) n over seeds", 100.0, frac(|c| Some(c.accuracy))));
        out.push(split_table(plan, &cl.methods, "closed-loop-first", "Closed loop, all live pairs: accuracy of each pair's first prediction (%), mean (std) n over seeds", 100.0, frac(|c| Some(c.first_prediction_accuracy))));
        out.extend(strata::closed_loop_tables(plan, s));
        if cl.react {
            // Controllers side by side on the same demand and seeds: each method driving
            // path A's front vehicle, the oracle (the default run's crossing order) and
            // SUMO's own behaviour; the last two are taken from the first method's jobs
            // (the same demand in every job of a split).
            let mut cols = cl.methods.clone();
            cols.push("oracle".into());
            cols.push("SUMO default".into());
            let first = cl.methods[0].clone();
            let ctl = |sp: &str, m: &str, f: fn(&bench::job::ControllerMetrics) -> Option<f64>| {
                let (job_method, name) = match m {
                    "SUMO default" => (first.as_str(), "sumo"),
                    "oracle" => (first.as_str(), "oracle"),
                    _ => (m, m),
                };
                let name = name.to_string();
                s.closed_runs(sp, job_method, move |c| c.react.as_ref().and_then(|r| r.controllers.get(&name)).and_then(f))
            };
            let specs: [(&str, &str, fn(&bench::job::ControllerMetrics) -> Option<f64>); 6] = [
                ("closed-loop-react", "vehicles in collisions (footprint overlap)", |c| Some(c.collision_vehicles as f64)),
                ("closed-loop-react-collisions-rate", "vehicles in collisions per observed vehicle-hour", |c| c.collisions_per_veh_h()),
                ("closed-loop-react-ttc", "encounters of a path-A vehicle with min TTC < 1.5 s per observed vehicle-hour", |c| c.ttc_below_1_5_per_veh_h()),
                ("closed-loop-react-min-ttc", "minimum TTC of path-A encounters (s)", |c| c.min_ttc_s),
                ("closed-loop-react-min-pet", "minimum PET at the conflict area (s)", |c| c.min_pet_s),
                ("closed-loop-react-time-loss", "mean time loss of path-A vehicles over the observed stretch, unfinished trips included (s)", |c| c.mean_time_loss_s),
            ];
            for (id, what, f) in specs {
                let title = format!("Closed loop, controllers side by side (reactive vehicle on path A; safety from the observed tracks): {what} on the target domains, mean (std) n over seeds");
                let mut t = split_table(plan, &cols, id, &title, 1.0, |sp, m| ctl(sp, m, f));
                t.highlight = false;
                out.push(t);
            }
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
    match plots::margin_lines(&pdir.join("accuracy-margin"), strata::margin_series(&plan, &s)) {
        Ok(true) => figures.push(("Accuracy against the cv-tta margin (every offline split and seed)".into(), PathBuf::from("plots/accuracy-margin.svg"))),
        Ok(false) => {}
        Err(e) => c.warnings.push(format!("margin plot: {e}")),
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

/// The simulated datasets the grid read (from their `domain.json`): windows per class,
/// why each simulation stopped and the simulated time, with a warning for every domain
/// that stopped short of its preset's samples (its rows rest on fewer windows). Empty
/// when the dataset directory is gone.
fn datasets_line(out: &Path, plan: &Plan, sims: &[String]) -> String {
    // `read_plan` has resolved the plan's data directory against `out` already.
    let dir = &plan.data_dir;
    let mut sims = sims.to_vec();
    sims.sort();
    let recs: Vec<(&String, crate::dataset::DatasetRecord)> = sims.iter().filter_map(|d| crate::dataset::load_record(&dir.join(d)).ok().map(|r| (d, r))).collect();
    if recs.is_empty() {
        return String::new();
    }
    let cells: Vec<String> = recs
        .iter()
        .map(|(d, r)| format!("{d} {} yield + {} pass ({}, {:.0} s simulated)", r.counts.kept[0], r.counts.kept[1], r.stopped.replace('_', " "), r.simulated_s))
        .collect();
    let shown = crate::util::relative_path(dir, out).unwrap_or(dir.clone());
    let mut line = format!("Datasets (`{}`, preset {}): {}.", shown.display(), plan.preset, cells.join("; "));
    for (d, r) in &recs {
        if r.counts.kept.iter().any(|&k| (k as usize) < r.samples_per_class) {
            line += &format!(
                " **{d} is short:** it stopped ({}) with {} yield and {} pass windows of the {} per class its preset asks for.",
                r.stopped.replace('_', " "),
                r.counts.kept[0],
                r.counts.kept[1],
                r.samples_per_class
            );
        }
    }
    line + "\n\n"
}

fn render_readme(out: &Path, plan: &Plan, s: &Summary, tabs: &[Table], figures: &[(String, PathBuf)], warnings: &[String]) -> String {
    let mut r = String::new();
    let cfg = &plan.config;
    let _ = writeln!(r, "# Benchmark: {} (preset {})\n", plan.suite, plan.preset);
    let _ = writeln!(
        r,
        "Scenario `{}`; {} splits x {} methods x {} seeds{} = {} jobs: {} done, {} failed, {} not run yet. \
         Training: at most {} epochs, patience {}, batch {}, validation share {}.\n",
        plan.scenario.display(),
        cfg.splits.len(),
        cfg.methods.len(),
        cfg.seeds.len(),
        {
            let count = |k: JobKind| plan.jobs.iter().filter(|j| j.spec.kind == k).count();
            let extra: Vec<String> = [(JobKind::InDomain, "in-domain"), (JobKind::ClosedLoop, "closed-loop")]
                .into_iter()
                .filter(|(k, _)| count(*k) > 0)
                .map(|(k, name)| format!("{} {name}", count(k)))
                .collect();
            if extra.is_empty() { String::new() } else { format!(" (offline) + {} jobs", extra.join(" + ")) }
        },
        s.total,
        s.ok(),
        s.failed.len(),
        s.missing,
        cfg.options.max_epochs,
        cfg.options.patience,
        cfg.options.batch_size,
        cfg.options.val_fraction
    );
    if let Some(d) = &cfg.in_domain {
        let _ = writeln!(
            r,
            "In-domain ceiling: {} trained on a seeded {:.0}% of each class of the target domain itself (per seed) and scored on the rest, for {}{}.\n",
            d.methods.join(", "),
            d.train_fraction * 100.0,
            d.targets.join(", "),
            if d.needs_sources.is_empty() { String::new() } else { format!("; {} need several source domains", d.needs_sources.keys().cloned().collect::<Vec<_>>().join(", ")) }
        );
    }
    let sims: Vec<String> = {
        let mut seen: Vec<String> = Vec::new();
        for sp in plan.splits() {
            for d in sp.source.iter().chain(&sp.target) {
                if !plan.is_recorded(d) && !seen.contains(d) {
                    seen.push(d.clone());
                }
            }
        }
        seen
    };
    if !plan.recorded.is_empty() || !cfg.recorded.is_empty() {
        let rec: Vec<String> = cfg
            .recorded
            .iter()
            .map(|d| match plan.recorded.get(d).and_then(|p| crate::util::relative_path(p, out)) {
                Some(p) => format!("{d} (`{}`)", p.display()),
                None => d.clone(),
            })
            .collect();
        let _ = writeln!(
            r,
            "Domains: recorded (read from their dataset directories as they are, never simulated; marked{RECORDED_MARK} in the tables): {}; simulated: {}.\n",
            rec.join(", "),
            if sims.is_empty() { "none".to_string() } else { sims.join(", ") }
        );
    }
    r += &datasets_line(out, plan, &sims);
    if let Some(cl) = cfg.closed_loop.as_ref().filter(|c| !c.skipped_splits.is_empty()) {
        let _ = writeln!(
            r,
            "Closed loop not run on {} (a recorded target domain has no simulator to stream the predictor in); their closed-loop rows stay empty.\n",
            cl.skipped_splits.join("; ")
        );
    }
    if let Ok(text) = std::fs::read_to_string(out.join(RUN_FILE)) {
        if let Ok(run) = serde_json::from_str::<RunRecord>(&text) {
            let _ = writeln!(r, "Last run: `{}`: {:.0} s wall time with {} workers ({} jobs run, {} already done).\n", run.command, run.wall_s, run.workers, run.ran, run.skipped);
        }
    }
    let _ = writeln!(
        r,
        "Cells: target accuracy in %, mean (sample std) n=runs over seeds; paired tables: mean difference [95% bootstrap interval, {} resamples] n=pairs. \
         Bold: the best in the row, only where the 95% bootstrap interval of its paired difference to the runner-up (same splits and seeds) excludes 0. \
         Marks: {} fewer seeds than planned; {} a run did not converge (hit the epoch cap, stopped before {} epochs, or ended on an early plateau); {} a run is degenerate (source-validation accuracy within {:.0} points of the class prior).{}\n",
        stats::BOOTSTRAP_RESAMPLES,
        table::PARTIAL,
        table::NOT_CONVERGED,
        crate::model::train::MIN_EPOCHS,
        table::DEGENERATE,
        crate::model::train::DEGENERATE_MARGIN * 100.0,
        if cfg.references.is_empty() { String::new() } else { format!(" References (rules, or fitted in one pass without the epoch loop, shown beside the learned methods): {}.", cfg.references.join(", ")) }
    );
    let f = s.flag_counts();
    if f.runs > 0 {
        let pct = |k: usize, of: usize| if of == 0 { 0.0 } else { 100.0 * k as f64 / of as f64 };
        let _ = writeln!(
            r,
            "Flagged runs: {} of {} offline runs with a convergence record did not converge ({:.1}% converged); {}.\n",
            f.not_converged,
            f.with_converged,
            100.0 - pct(f.not_converged, f.with_converged),
            if f.with_degenerate == 0 { "degenerate runs not recorded".to_string() } else { format!("{} of {} are degenerate", f.degenerate, f.with_degenerate) }
        );
    }
    r += &convergence_line(s);
    r += &detectable_line(tabs);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(epochs_run: usize, stopped_early: bool, converged_flag: Option<bool>) -> bench::job::OfflineMetrics {
        bench::job::OfflineMetrics {
            accuracy: 0.9,
            nll: 0.3,
            n: 10,
            per_domain: Default::default(),
            val_acc: Some(0.9),
            epochs_run,
            best_epoch: None,
            stopped_early,
            converged: converged_flag,
            plateau: None,
            restarted: None,
            degenerate: None,
            train_s: 0.0,
            model_from: None,
            strata: None,
        }
    }

    /// The minimum detectable difference is the median half-width of the pooled rows'
    /// intervals, with their pairs.
    #[test]
    fn detectable_difference_is_the_median_half_width_of_the_pooled_intervals() {
        let cell = |lo: f64, hi: f64, n: usize| Some(Cell { mean: 0.0, std: 0.0, n, planned: n, not_converged: 0, degenerate: 0, ci: Some((lo, hi)) });
        let t = Table {
            id: "paired-erm".into(),
            title: String::new(),
            corner: String::new(),
            columns: vec!["a".into(), "b".into(), "c".into()],
            rows: vec![Row::data("A / B", vec![cell(-9.0, 9.0, 3), None, None]), Row::data("pooled (FT)", vec![cell(-1.0, 3.0, 9), cell(-2.0, 2.0, 9), cell(-4.0, 2.0, 9)])],
            highlight: false,
        };
        let line = detectable_line(&[t]);
        assert!(line.contains("pooled (FT): ±2.00 points with n=9 pairs (range ±2.00 to ±3.00 over the methods)"), "{line}");
        assert!(line.contains("A single split has n=3 pairs."), "{line}");
        assert_eq!(detectable_line(&[]), "");
    }

    /// A reference rule (fitted without epochs) is never counted as "did not
    /// converge"; an old line without the field falls back to `stopped_early`.
    #[test]
    fn convergence_of_references_and_old_lines() {
        assert_eq!(converged(&metrics(0, false, None)), None);
        assert_eq!(converged(&metrics(40, false, None)), Some(false));
        assert_eq!(converged(&metrics(40, true, None)), Some(true));
        assert_eq!(converged(&metrics(300, false, Some(false))), Some(false));
        assert_eq!(converged(&metrics(12, true, Some(true))), Some(true));
    }
}
