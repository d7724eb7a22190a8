//! Result tables and their exporters (hyperfine's shape): the summarising code builds
//! a [`Table`] of numbers (and decides which cell is best); each [`Exporter`] only
//! formats one. Accuracies are in percent; a cell is `mean (std) n=k` over seeds, std
//! being the sample standard deviation (n - 1; 0 for a single seed), or
//! `mean [lo, hi] n=k` with a 95% bootstrap interval for paired differences.
use super::stats::{self, Run};
use std::collections::BTreeMap;

/// Mean and sample standard deviation of a cell (in percent for accuracies), the
/// number of runs, and marks for runs that did not converge or are degenerate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub mean: f64,
    pub std: f64,
    /// Seeds that finished.
    pub n: usize,
    /// Seeds planned.
    pub planned: usize,
    /// Runs of the cell that hit the epoch cap (`converged == false`).
    pub not_converged: usize,
    /// Runs of the cell whose validation accuracy sat at the class prior.
    pub degenerate: usize,
    /// 95% bootstrap interval of the mean (paired differences), same unit as `mean`.
    pub ci: Option<(f64, f64)>,
}

impl Cell {
    /// From accuracies in 0..1 (`None` when empty).
    pub fn from_fractions(xs: &[f64], planned: usize) -> Option<Cell> {
        Cell::from_values(&xs.iter().map(|x| x * 100.0).collect::<Vec<_>>(), planned)
    }

    /// From values already in the table's unit (`None` when empty).
    pub fn from_values(xs: &[f64], planned: usize) -> Option<Cell> {
        if xs.is_empty() {
            return None;
        }
        Some(Cell { mean: stats::mean(xs), std: stats::sample_std(xs), n: xs.len(), planned, not_converged: 0, degenerate: 0, ci: None })
    }

    /// From runs, their values multiplied by `scale` (100 for accuracies), with the
    /// runs' flags counted.
    pub fn from_runs(runs: &[Run], planned: usize, scale: f64) -> Option<Cell> {
        let xs: Vec<f64> = runs.iter().map(|r| r.value * scale).collect();
        Cell::from_values(&xs, planned).map(|c| Cell {
            not_converged: runs.iter().filter(|r| r.converged == Some(false)).count(),
            degenerate: runs.iter().filter(|r| r.degenerate == Some(true)).count(),
            ..c
        })
    }

    pub fn complete(&self) -> bool {
        self.n >= self.planned
    }
    /// Whether a run of the cell did not converge or is degenerate.
    pub fn flagged(&self) -> bool {
        self.not_converged > 0 || self.degenerate > 0
    }
}

/// A row of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Row {
    /// One split (or swept value, or method): a cell per column. `notes` replace the
    /// dash of an empty cell (column -> text, e.g. "needs >= 2 sources"); `best` is the
    /// column to mark (bold), set by the summarising code only where it is
    /// significant.
    Data { label: String, cells: Vec<Option<Cell>>, notes: BTreeMap<usize, String>, best: Option<usize> },
    /// Mean of the cell means of the data rows above it in its group; `None` where a
    /// column has no data; `complete` is false when a cell was missing or partial.
    Average { label: String, values: Vec<Option<f64>>, complete: Vec<bool>, best: Option<usize> },
    /// A signed difference per column (e.g. in-domain minus leave-one-domain-out).
    Gap { label: String, values: Vec<Option<f64>> },
}

impl Row {
    /// A data row without notes or best mark.
    pub fn data(label: impl Into<String>, cells: Vec<Option<Cell>>) -> Row {
        Row::Data { label: label.into(), cells, notes: BTreeMap::new(), best: None }
    }
}

/// A table: a corner label, column headers, rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// File stem under `tables/` (`accuracy`, `ablation`, ...).
    pub id: String,
    pub title: String,
    pub corner: String,
    pub columns: Vec<String>,
    pub rows: Vec<Row>,
    /// Show the rows' best marks; off for tables where larger is not better (e.g.
    /// collision counts).
    pub highlight: bool,
}

impl Table {
    /// Adds an average row over `data` rows (indices into `self.rows`); its index.
    pub fn push_average(&mut self, label: &str, data: &[usize]) -> usize {
        let mut values = Vec::new();
        let mut complete = Vec::new();
        for c in 0..self.columns.len() {
            let cells: Vec<Option<Cell>> = data
                .iter()
                .filter_map(|&i| match &self.rows[i] {
                    Row::Data { cells, .. } => Some(cells[c]),
                    _ => None,
                })
                .collect();
            let present: Vec<f64> = cells.iter().flatten().map(|x| x.mean).collect();
            values.push(if present.is_empty() { None } else { Some(present.iter().sum::<f64>() / present.len() as f64) });
            complete.push(cells.iter().all(|x| x.is_some_and(|x| x.complete())));
        }
        self.rows.push(Row::Average { label: label.to_string(), values, complete, best: None });
        self.rows.len() - 1
    }

    /// Whether any cell of the table has an interval (the CSV then has its bounds).
    fn has_ci(&self) -> bool {
        self.rows.iter().any(|r| matches!(r, Row::Data { cells, .. } if cells.iter().flatten().any(|c| c.ci.is_some())))
    }
}

/// Formats a table.
pub trait Exporter {
    /// File extension (`md`, `csv`, `tex`).
    fn extension(&self) -> &'static str;
    fn render(&self, t: &Table) -> String;
}

/// Mark of a cell with fewer seeds than planned (failed jobs).
pub const PARTIAL: &str = "†";
/// Mark of a cell with a run that hit the epoch cap (did not converge).
pub const NOT_CONVERGED: &str = "°";
/// Mark of a cell with a degenerate run (validation accuracy at the class prior).
pub const DEGENERATE: &str = "‡";

fn marks(c: &Cell) -> String {
    let mut m = String::new();
    if !c.complete() {
        m += PARTIAL;
    }
    if c.not_converged > 0 {
        m += NOT_CONVERGED;
    }
    if c.degenerate > 0 {
        m += DEGENERATE;
    }
    m
}

fn cell_text(c: &Option<Cell>, note: Option<&String>) -> String {
    match (c, note) {
        (None, Some(n)) => n.clone(),
        (None, None) => "–".into(),
        (Some(c), _) => match c.ci {
            Some((lo, hi)) => format!("{:+.2} [{lo:+.2}, {hi:+.2}] n={}{}", c.mean, c.n, marks(c)),
            None => format!("{:.2} ({:.2}) n={}{}", c.mean, c.std, c.n, marks(c)),
        },
    }
}

fn avg_text(v: &Option<f64>, complete: bool) -> String {
    match v {
        None => "–".into(),
        Some(v) => format!("{v:.2}{}", if complete { "" } else { PARTIAL }),
    }
}

fn gap_text(v: &Option<f64>) -> String {
    v.map(|v| format!("{v:+.2}")).unwrap_or_else(|| "–".into())
}

/// A row's label, texts and marked column, for the text exporters.
fn row_texts(t: &Table, r: &Row) -> (String, Vec<String>, Option<usize>) {
    let best = |b: &Option<usize>| if t.highlight { *b } else { None };
    match r {
        Row::Data { label, cells, notes, best: b } => (label.clone(), cells.iter().enumerate().map(|(i, c)| cell_text(c, notes.get(&i))).collect(), best(b)),
        Row::Average { label, values, complete, best: b } => (label.clone(), values.iter().zip(complete).map(|(v, &c)| avg_text(v, c)).collect(), best(b)),
        Row::Gap { label, values } => (label.clone(), values.iter().map(gap_text).collect(), None),
    }
}

/// GitHub Markdown; the best value of each row in bold.
pub struct Markdown;

impl Exporter for Markdown {
    fn extension(&self) -> &'static str {
        "md"
    }
    fn render(&self, t: &Table) -> String {
        let esc = |s: &str| s.replace('|', "\\|");
        let mut s = format!("| {} | {} |\n", esc(&t.corner), t.columns.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | "));
        s += &format!("| --- |{}\n", " ---: |".repeat(t.columns.len()));
        for r in &t.rows {
            let (label, texts, best) = row_texts(t, r);
            let label = if matches!(r, Row::Data { .. }) { label } else { format!("**{label}**") };
            let texts: Vec<String> = texts.into_iter().enumerate().map(|(i, x)| if Some(i) == best { format!("**{x}**") } else { x }).collect();
            s += &format!("| {} | {} |\n", esc(&label), texts.join(" | "));
        }
        s
    }
}

/// CSV: one row per table row; per column a mean, a std and the number of runs
/// (empty when absent; a note in the mean field), the counts of non-converged and
/// degenerate runs, and the interval bounds when the table has intervals.
pub struct Csv;

impl Exporter for Csv {
    fn extension(&self) -> &'static str {
        "csv"
    }
    fn render(&self, t: &Table) -> String {
        let ci = t.has_ci();
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec![t.corner.clone(), "row".to_string()];
        for c in &t.columns {
            header.extend([format!("{c} mean"), format!("{c} std"), format!("{c} n"), format!("{c} not converged"), format!("{c} degenerate")]);
            if ci {
                header.extend([format!("{c} ci low"), format!("{c} ci high")]);
            }
        }
        let width = if ci { 7 } else { 5 };
        w.write_record(&header).expect("in-memory CSV");
        for r in &t.rows {
            let mut rec = Vec::new();
            let value_only = |rec: &mut Vec<String>, kind: &str, label: &str, values: &[Option<f64>]| {
                rec.extend([label.to_string(), kind.to_string()]);
                for v in values {
                    rec.push(v.map(|v| format!("{v:.4}")).unwrap_or_default());
                    rec.extend(std::iter::repeat_n(String::new(), width - 1));
                }
            };
            match r {
                Row::Data { label, cells, notes, .. } => {
                    rec.extend([label.clone(), "data".into()]);
                    for (i, c) in cells.iter().enumerate() {
                        match c {
                            Some(c) => {
                                rec.extend([format!("{:.4}", c.mean), format!("{:.4}", c.std), c.n.to_string(), c.not_converged.to_string(), c.degenerate.to_string()]);
                                if ci {
                                    rec.extend([c.ci.map(|x| format!("{:.4}", x.0)).unwrap_or_default(), c.ci.map(|x| format!("{:.4}", x.1)).unwrap_or_default()]);
                                }
                            }
                            None => {
                                rec.extend([notes.get(&i).cloned().unwrap_or_default(), String::new(), "0".into()]);
                                rec.extend(std::iter::repeat_n(String::new(), width - 3));
                            }
                        }
                    }
                }
                Row::Average { label, values, .. } => value_only(&mut rec, "average", label, values),
                Row::Gap { label, values } => value_only(&mut rec, "gap", label, values),
            }
            w.write_record(&rec).expect("in-memory CSV");
        }
        String::from_utf8(w.into_inner().expect("in-memory CSV")).expect("UTF-8")
    }
}

/// A LaTeX `tabular` (booktabs), best value of each row in bold.
pub struct Latex;

fn tex_escape(s: &str) -> String {
    s.replace('\\', "\\textbackslash{}").replace('&', "\\&").replace('%', "\\%").replace('_', "\\_").replace('#', "\\#").replace('$', "\\$").replace('†', "$^\\dagger$").replace('°', "$^\\circ$").replace('‡', "$^\\ddagger$").replace(">=", "$\\geq$")
}

impl Exporter for Latex {
    fn extension(&self) -> &'static str {
        "tex"
    }
    fn render(&self, t: &Table) -> String {
        let mut s = format!("% {}\n\\begin{{tabular}}{{l|{}}}\n\\toprule\n", t.title, "c".repeat(t.columns.len()));
        s += &format!("{} & {} \\\\\n\\midrule\n", tex_escape(&t.corner), t.columns.iter().map(|c| tex_escape(c)).collect::<Vec<_>>().join(" & "));
        for r in &t.rows {
            let (label, texts, best) = row_texts(t, r);
            let avg = matches!(r, Row::Average { .. });
            if avg {
                s += "\\midrule\n";
            }
            let texts: Vec<String> =
                texts.into_iter().enumerate().map(|(i, x)| if Some(i) == best { format!("\\textbf{{{}}}", tex_escape(&x)) } else { tex_escape(&x) }).collect();
            s += &format!("{} & {} \\\\\n", tex_escape(&label), texts.join(" & "));
            if avg {
                s += "\\midrule\n";
            }
        }
        s += "\\bottomrule\n\\end{tabular}\n";
        s
    }
}

/// All exporters, for writing every format of a table.
pub fn exporters() -> Vec<Box<dyn Exporter>> {
    vec![Box::new(Markdown), Box::new(Csv), Box::new(Latex)]
}
