//! Scores by difficulty (`strata`): per group of splits (and per in-domain
//! target, and for the closed-loop trigger scores), every method's accuracy on the
//! windows of each cv-tta margin stratum and on the interactive windows, with the
//! windows each column holds in its header; and accuracy against the margin as one line
//! per method.
use super::stats;
use super::table::{Cell, Row, Table};
use super::{column_label, groups, main_methods, Summary};
use crate::strata::{StratumScore, Strata, N_STRATA, STRATUM_NAMES};
use crate::bench::{JobResult, Plan};

/// Columns of a strata table: the strata, the interactive windows, all windows.
pub const N_COLUMNS: usize = N_STRATA + 2;

/// The score of column `k` ([`N_COLUMNS`]) of a run's strata.
fn column(s: &Strata, k: usize) -> StratumScore {
    match k {
        k if k < N_STRATA => s.bins[k],
        k if k == N_STRATA => s.interactive,
        _ => s.bins.iter().fold(StratumScore::default(), |a, b| StratumScore { n: a.n + b.n, correct: a.correct + b.correct, cv_correct: a.cv_correct + b.cv_correct }),
    }
}

/// Runs of one method in one table: per unit (a split, or an in-domain target), the
/// strata of each seed's run.
type Units<'a> = Vec<Vec<&'a Strata>>;

/// Windows of column `k` over the units: per unit the mean over its seeds (the same
/// windows for every seed of an offline split; in-domain splits hold out other windows
/// per seed).
fn windows(units: &Units, k: usize) -> f64 {
    units.iter().filter(|u| !u.is_empty()).map(|u| u.iter().map(|s| column(s, k).n as f64).sum::<f64>() / u.len() as f64).sum()
}

fn count_text(x: f64) -> String {
    if (x - x.round()).abs() < 1e-9 { format!("{x:.0}") } else { format!("{x:.1}") }
}

/// The header of column `k` with its windows (and share of all windows).
fn header(k: usize, units: &Units, threshold_s: f64) -> String {
    let (n, all) = (windows(units, k), windows(units, N_STRATA + 1));
    let pct = if all > 0.0 { 100.0 * n / all } else { 0.0 };
    match k {
        k if k < N_STRATA => format!("{} ({} windows, {pct:.1}%)", STRATUM_NAMES[k], count_text(n)),
        k if k == N_STRATA => format!("interactive: cv-tta wrong or < {threshold_s} s ({} windows, {pct:.1}%)", count_text(n)),
        _ => format!("all ({} windows)", count_text(n)),
    }
}

/// One table: a row per (label, units); the cells hold the accuracy (%) of each run
/// on the column's windows, mean (std) n over every (unit, seed) run that has windows
/// there. `cv_row`: a last row with cv-tta's accuracy on the same windows (from the
/// tags of the first row's runs), for grids without `cv-tta` among the methods.
fn table(id: &str, title: String, rows: &[(String, Units)], threshold_s: f64, cv_row: bool) -> Option<Table> {
    let first = rows.iter().find(|(_, u)| u.iter().any(|x| !x.is_empty()))?;
    let columns = (0..N_COLUMNS).map(|k| header(k, &first.1, threshold_s)).collect();
    let mut t = Table { id: id.into(), title, corner: "Method".into(), columns, rows: Vec::new(), highlight: true };
    // n counts the runs with windows in the column; a run without any there is not
    // a missing seed (no partial mark).
    let cells = |units: &Units, f: fn(&StratumScore) -> Option<f64>| -> Vec<Option<Cell>> {
        (0..N_COLUMNS)
            .map(|k| {
                let v: Vec<f64> = units.iter().flatten().filter_map(|s| f(&column(s, k))).map(|a| a * 100.0).collect();
                Cell::from_values(&v, v.len())
            })
            .collect()
    };
    for (label, units) in rows {
        t.rows.push(Row::data(label.clone(), cells(units, StratumScore::accuracy)));
    }
    if cv_row {
        t.rows.push(Row::data("cv-tta rule on the same windows", cells(&first.1, StratumScore::cv_accuracy)));
    }
    // The best mark per column is not a row's: leave the table unmarked.
    t.highlight = false;
    Some(t)
}

fn strata_of(v: Option<&Vec<(u64, JobResult)>>, closed: bool) -> Vec<&Strata> {
    v.map(|v| {
        v.iter()
            .filter_map(|(_, r)| match closed {
                false => r.offline.as_ref()?.strata.as_ref(),
                true => r.closed_loop.as_ref()?.trigger_strata.as_ref(),
            })
            .collect()
    })
    .unwrap_or_default()
}

/// A table id's part for a group or domain name (`FT`, `in-domain-FT-1`).
fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '-' }).collect()
}

fn title(what: &str, threshold_s: f64) -> String {
    format!(
        "Scores by difficulty, {what}: accuracy (%) per cv-tta margin stratum (|TTA_A - TTA_B| at the window's last step) and on the interactive windows (cv-tta wrong, or margin < {threshold_s} s), mean (std) n over (split, seed) runs; headers: windows per split (mean over seeds) summed over the splits"
    )
}

/// The offline strata tables: one per group of splits, then one per in-domain target.
pub fn offline_tables(plan: &Plan, s: &Summary) -> Vec<Table> {
    let thr = plan.config.interactive_margin_s;
    let methods = main_methods(plan);
    let cv_row = !methods.iter().any(|m| m == "cv-tta");
    let mut out = Vec::new();
    for g in groups(plan) {
        let splits: Vec<String> = plan.splits().iter().filter(|sp| sp.group == g).map(|sp| sp.name.clone()).collect();
        let rows: Vec<(String, Units)> = methods.iter().map(|m| (column_label(plan, m), splits.iter().map(|sp| strata_of(s.cells.get(&(sp.clone(), m.clone())), false)).collect())).collect();
        out.extend(table(&format!("strata-{}", slug(&g)), title(&format!("{g} splits ({})", splits.join("; ")), thr), &rows, thr, cv_row));
    }
    if let Some(d) = &plan.config.in_domain {
        for target in &d.targets {
            let rows: Vec<(String, Units)> = d.methods.iter().map(|m| (column_label(plan, m), vec![strata_of(s.in_domain.get(&(target.clone(), m.clone())), false)])).collect();
            let cv = !d.methods.iter().any(|m| m == "cv-tta");
            out.extend(table(&format!("strata-in-domain-{}", slug(target)), title(&format!("in-domain {target} (held-out windows of each seed)"), thr), &rows, thr, cv));
        }
    }
    out
}

/// The closed-loop trigger scores per stratum of the trigger window: one table per
/// group of splits.
pub fn closed_loop_tables(plan: &Plan, s: &Summary) -> Vec<Table> {
    let Some(cl) = &plan.config.closed_loop else { return Vec::new() };
    let thr = plan.config.interactive_margin_s;
    let mut out = Vec::new();
    for g in groups(plan) {
        let splits: Vec<String> = plan.splits().iter().filter(|sp| sp.group == g).map(|sp| sp.name.clone()).collect();
        let rows: Vec<(String, Units)> = cl.methods.iter().map(|m| (column_label(plan, m), splits.iter().map(|sp| strata_of(s.closed.get(&(sp.clone(), m.clone())), true)).collect())).collect();
        let cv_row = !cl.methods.iter().any(|m| m == "cv-tta");
        let what = format!("closed loop at the offline trigger moment, {g} splits ({}; pairs that pass the offline filters, live)", splits.join("; "));
        out.extend(table(&format!("closed-loop-strata-{}", slug(&g)), title(&what, thr).replace("windows per split", "trigger pairs per split (mean over seeds)"), &rows, thr, cv_row));
    }
    out
}

/// x position of each stratum in the accuracy-against-margin plot, seconds (the open
/// last stratum at 3 s).
pub const PLOT_X_S: [f64; N_STRATA] = [0.25, 0.75, 1.5, 3.0];

/// Accuracy against the margin, one line per main method, pooled over every offline
/// (split, seed) run: (label, [(x, mean %, std %)]).
pub fn margin_series(plan: &Plan, s: &Summary) -> Vec<(String, Vec<(f64, f64, f64)>)> {
    main_methods(plan)
        .iter()
        .filter_map(|m| {
            let runs: Vec<&Strata> = plan.splits().iter().flat_map(|sp| strata_of(s.cells.get(&(sp.name.clone(), m.clone())), false)).collect();
            let p: Vec<(f64, f64, f64)> = (0..N_STRATA)
                .filter_map(|k| {
                    let v: Vec<f64> = runs.iter().filter_map(|r| r.bins[k].accuracy()).map(|a| a * 100.0).collect();
                    (!v.is_empty()).then(|| (PLOT_X_S[k], stats::mean(&v), stats::sample_std(&v)))
                })
                .collect();
            (!p.is_empty()).then(|| (column_label(plan, m), p))
        })
        .collect()
}
