//! Result tables and their exporters (hyperfine's shape): the summarising code builds
//! a [`Table`] of numbers; each [`Exporter`] only formats one. Accuracies are in
//! percent; a cell is `mean (std)` over seeds, std being the sample standard deviation
//! (n - 1; 0 for a single seed).

/// Mean and sample standard deviation of a cell, in percent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub mean: f64,
    pub std: f64,
    /// Seeds that finished.
    pub n: usize,
    /// Seeds planned.
    pub planned: usize,
}

impl Cell {
    /// From accuracies in 0..1 (`None` when empty).
    pub fn from_fractions(xs: &[f64], planned: usize) -> Option<Cell> {
        if xs.is_empty() {
            return None;
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n * 100.0;
        let var = if xs.len() > 1 { xs.iter().map(|x| (x * 100.0 - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
        Some(Cell { mean, std: var.sqrt(), n: xs.len(), planned })
    }
    pub fn complete(&self) -> bool {
        self.n >= self.planned
    }
}

/// A row of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Row {
    /// One split (or swept value): a cell per column.
    Data { label: String, cells: Vec<Option<Cell>> },
    /// Mean of the cell means of the data rows above it in its group; `None` where a
    /// column has no data; `complete` is false when a cell was missing or partial.
    Average { label: String, values: Vec<Option<f64>>, complete: Vec<bool> },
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
    /// Bold the best (largest) value of each row; off for tables where larger is not
    /// better (e.g. collision counts).
    pub highlight: bool,
}

impl Table {
    /// Adds an average row over `data` rows (indices into `self.rows`).
    pub fn push_average(&mut self, label: &str, data: &[usize]) {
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
        self.rows.push(Row::Average { label: label.to_string(), values, complete });
    }

    /// Column index of the highest value in a row (ties: the first).
    fn best(values: &[Option<f64>]) -> Option<usize> {
        values.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, v))).fold(None, |b: Option<(usize, f64)>, (i, v)| match b {
            Some((_, bv)) if bv >= v => b,
            _ => Some((i, v)),
        }).map(|(i, _)| i)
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

fn cell_text(c: &Option<Cell>) -> String {
    match c {
        None => "–".into(),
        Some(c) => format!("{:.2} ({:.2}){}", c.mean, c.std, if c.complete() { "" } else { PARTIAL }),
    }
}

fn avg_text(v: &Option<f64>, complete: bool) -> String {
    match v {
        None => "–".into(),
        Some(v) => format!("{v:.2}{}", if complete { "" } else { PARTIAL }),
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
            let (label, texts, best) = match r {
                Row::Data { label, cells } => {
                    let means: Vec<Option<f64>> = cells.iter().map(|c| c.map(|c| c.mean)).collect();
                    (label.clone(), cells.iter().map(cell_text).collect::<Vec<_>>(), Table::best(&means))
                }
                Row::Average { label, values, complete } => {
                    (format!("**{label}**"), values.iter().zip(complete).map(|(v, &c)| avg_text(v, c)).collect(), Table::best(values))
                }
            };
            let texts: Vec<String> = texts.into_iter().enumerate().map(|(i, x)| if Some(i) == best && t.highlight && t.columns.len() > 1 { format!("**{x}**") } else { x }).collect();
            s += &format!("| {} | {} |\n", esc(&label), texts.join(" | "));
        }
        s
    }
}

/// CSV: one row per table row; per column a mean and a std field (empty when absent),
/// plus the number of seeds.
pub struct Csv;

impl Exporter for Csv {
    fn extension(&self) -> &'static str {
        "csv"
    }
    fn render(&self, t: &Table) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec![t.corner.clone(), "row".to_string()];
        for c in &t.columns {
            header.extend([format!("{c} mean"), format!("{c} std"), format!("{c} n")]);
        }
        w.write_record(&header).expect("in-memory CSV");
        for r in &t.rows {
            let mut rec = Vec::new();
            match r {
                Row::Data { label, cells } => {
                    rec.extend([label.clone(), "data".into()]);
                    for c in cells {
                        match c {
                            Some(c) => rec.extend([format!("{:.4}", c.mean), format!("{:.4}", c.std), c.n.to_string()]),
                            None => rec.extend([String::new(), String::new(), "0".into()]),
                        }
                    }
                }
                Row::Average { label, values, .. } => {
                    rec.extend([label.clone(), "average".into()]);
                    for v in values {
                        rec.extend([v.map(|v| format!("{v:.4}")).unwrap_or_default(), String::new(), String::new()]);
                    }
                }
            }
            w.write_record(&rec).expect("in-memory CSV");
        }
        String::from_utf8(w.into_inner().expect("in-memory CSV")).expect("UTF-8")
    }
}

/// A LaTeX `tabular` (booktabs), best value of each row in bold.
pub struct Latex;

fn tex_escape(s: &str) -> String {
    s.replace('\\', "\\textbackslash{}").replace('&', "\\&").replace('%', "\\%").replace('_', "\\_").replace('#', "\\#").replace('$', "\\$").replace('†', "$^\\dagger$")
}

impl Exporter for Latex {
    fn extension(&self) -> &'static str {
        "tex"
    }
    fn render(&self, t: &Table) -> String {
        let mut s = format!("% {}\n\\begin{{tabular}}{{l|{}}}\n\\toprule\n", t.title, "c".repeat(t.columns.len()));
        s += &format!("{} & {} \\\\\n\\midrule\n", tex_escape(&t.corner), t.columns.iter().map(|c| tex_escape(c)).collect::<Vec<_>>().join(" & "));
        for r in &t.rows {
            let (label, texts, best, avg) = match r {
                Row::Data { label, cells } => {
                    let means: Vec<Option<f64>> = cells.iter().map(|c| c.map(|c| c.mean)).collect();
                    (label.clone(), cells.iter().map(cell_text).collect::<Vec<_>>(), Table::best(&means), false)
                }
                Row::Average { label, values, complete } => (label.clone(), values.iter().zip(complete).map(|(v, &c)| avg_text(v, c)).collect(), Table::best(values), true),
            };
            if avg {
                s += "\\midrule\n";
            }
            let texts: Vec<String> = texts
                .into_iter()
                .enumerate()
                .map(|(i, x)| if Some(i) == best && t.highlight && t.columns.len() > 1 { format!("\\textbf{{{}}}", tex_escape(&x)) } else { tex_escape(&x) })
                .collect();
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
