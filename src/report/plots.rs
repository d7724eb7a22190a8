//! Figures of a benchmark (plotters, each as SVG and PNG): accuracy bars per split with
//! error bars per method, and accuracy against the swept factor for sweep suites (with
//! the references and the in-domain ceiling on the same axes).
use super::{Cell, Summary};
use crate::bench::Plan;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

type DynErr = Box<dyn std::error::Error>;

/// A colour per series.
pub fn colour(i: usize) -> RGBColor {
    const C: [(u8, u8, u8); 12] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
        (0, 0, 128),
        (128, 128, 0),
    ];
    let (r, g, b) = C[i % C.len()];
    if i < C.len() {
        RGBColor(r, g, b)
    } else {
        RGBColor(r / 2, g / 2, b / 2)
    }
}

/// Draws `paint` into `<stem>.svg` and `<stem>.png`.
pub fn both(stem: &Path, size: (u32, u32), paint: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Result<(), DynErr>, paint_png: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), DynErr>) -> Result<(), String> {
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        paint(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        paint_png(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(())
}

struct Bars {
    title: String,
    splits: Vec<String>,
    methods: Vec<String>,
    /// [split][method] -> (mean %, std %).
    values: Vec<Vec<Option<(f64, f64)>>>,
}

fn bars_data(plan: &Plan, s: &Summary, methods: &[String]) -> Bars {
    let values = plan
        .splits()
        .iter()
        .map(|sp| methods.iter().map(|m| super::Cell::from_fractions(&s.accuracies(&sp.name, m), 1).map(|c| (c.mean, c.std))).collect())
        .collect();
    Bars { title: String::new(), splits: plan.splits().iter().map(|s| s.name.clone()).collect(), methods: methods.iter().map(|m| super::column_label(plan, m)).collect(), values }
}

fn paint_bars<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, b: &Bars) -> Result<(), DynErr>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    // The legend gets its own strip on the right, so it never hides a bar.
    let (w, _) = root.dim_in_pixel();
    let (root, legend) = root.split_horizontally(w.saturating_sub(170));
    for (j, name) in b.methods.iter().enumerate() {
        let y = 60 + 22 * j as i32;
        legend.draw(&Rectangle::new([(8, y - 6), (22, y + 6)], colour(j).filled()))?;
        legend.draw(&Text::new(name.clone(), (30, y - 7), ("sans-serif", 14).into_font()))?;
    }
    let root = &root;
    let lo = b.values.iter().flatten().flatten().map(|(m, s)| m - s).fold(100.0f64, f64::min);
    let y0 = accuracy_axis_start(lo);
    let n = b.splits.len() as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(b.title.clone(), ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(70)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..n, y0..100.0)?;
    chart.configure_mesh().disable_x_mesh().disable_x_axis().y_desc("accuracy (%)").draw()?;
    chance_line(&mut chart, 0.0, n)?;
    let m = b.methods.len().max(1) as f64;
    let w = 0.8 / m;
    for (j, name) in b.methods.iter().enumerate() {
        let col = colour(j);
        let rects: Vec<Rectangle<(f64, f64)>> = b
            .values
            .iter()
            .enumerate()
            .filter_map(|(i, row)| row[j].map(|(mean, _)| (i, mean)))
            .map(|(i, mean)| {
                let x = i as f64 + 0.1 + w * j as f64;
                Rectangle::new([(x, y0), (x + w * 0.9, mean.max(y0))], col.filled())
            })
            .collect();
        chart.draw_series(rects)?;
        let _ = name;
        let errs: Vec<PathElement<(f64, f64)>> = b
            .values
            .iter()
            .enumerate()
            .filter_map(|(i, row)| row[j].map(|(mean, sd)| (i, mean, sd)))
            .flat_map(|(i, mean, sd)| {
                let xc = i as f64 + 0.1 + w * j as f64 + w * 0.45;
                let (a, z) = ((mean - sd).max(y0), (mean + sd).min(100.0));
                let cap = w * 0.25;
                vec![
                    PathElement::new(vec![(xc, a), (xc, z)], BLACK.stroke_width(1)),
                    PathElement::new(vec![(xc - cap, a), (xc + cap, a)], BLACK.stroke_width(1)),
                    PathElement::new(vec![(xc - cap, z), (xc + cap, z)], BLACK.stroke_width(1)),
                ]
            })
            .collect();
        chart.draw_series(errs)?;
    }
    let style = TextStyle::from(("sans-serif", 14).into_font()).color(&BLACK).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    ));
    for (i, name) in b.splits.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64 + 0.5, y0));
        root.draw(&Text::new(name.clone(), (px, py + 8), style.clone()))?;
    }
    Ok(())
}

/// Chance accuracy of the two-class task on class-balanced data, %.
pub const CHANCE_PCT: f64 = 50.0;

/// Where an accuracy axis starts: at chance when every value (minus its error bar) is
/// at or above it, else at 0. Never anywhere in between, where a bar's length would
/// no longer show its accuracy (86% drawn from a 70% axis looks like a third of 100%).
pub fn accuracy_axis_start(lowest_pct: f64) -> f64 {
    if lowest_pct >= CHANCE_PCT { CHANCE_PCT } else { 0.0 }
}

/// A dashed horizontal line at chance across `x0..x1`, labelled.
fn chance_line<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    x0: f64,
    x1: f64,
) -> Result<(), DynErr>
where
    DB::ErrorType: 'static,
{
    let grey = RGBColor(110, 110, 110);
    let steps = 60;
    let dash = (x1 - x0) / steps as f64;
    chart.draw_series((0..steps).step_by(2).map(|i| PathElement::new(vec![(x0 + dash * i as f64, CHANCE_PCT), (x0 + dash * (i + 1) as f64, CHANCE_PCT)], grey.stroke_width(1))))?;
    chart.draw_series(std::iter::once(Text::new(format!("chance ({CHANCE_PCT:.0}%)"), (x0 + dash, CHANCE_PCT + 0.5), ("sans-serif", 12).into_font().color(&grey))))?;
    Ok(())
}

/// Grouped bars: one group per split, one bar per method, error bars = std over seeds.
pub fn accuracy_bars(plan: &Plan, s: &Summary, methods: &[String], title: &str, stem: &Path) -> Result<(), String> {
    let mut b = bars_data(plan, s, methods);
    b.title = title.to_string();
    let width = (170 + 160 * b.splits.len() as u32 + 12 * (b.splits.len() * b.methods.len()) as u32).clamp(870, 2600);
    both(stem, (width, 560), |r| paint_bars(r, &b), |r| paint_bars(r, &b))
}

struct Lines {
    vary: String,
    /// (series label, [(x, mean %, std %)]).
    series: Vec<(String, Vec<(f64, f64, f64)>)>,
}

fn paint_lines<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, l: &Lines) -> Result<(), DynErr>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let pts = l.series.iter().flat_map(|(_, p)| p.iter());
    let (mut x0, mut x1, mut lo) = (f64::MAX, f64::MIN, 100.0f64);
    for &(x, m, s) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        lo = lo.min(m - s);
    }
    let pad = ((x1 - x0) * 0.05).max(1.0);
    let y0 = accuracy_axis_start(lo);
    let mut chart = ChartBuilder::on(root)
        .caption(format!("Target accuracy against {}", l.vary), ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), y0..100.0)?;
    chart.configure_mesh().x_desc(l.vary.clone()).y_desc("accuracy (%)").draw()?;
    chance_line(&mut chart, x0 - pad, x1 + pad)?;
    for (j, (name, p)) in l.series.iter().enumerate() {
        let col = colour(j);
        chart.draw_series(LineSeries::new(p.iter().map(|&(x, m, _)| (x, m)), col.stroke_width(2)))?.label(name.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], col.stroke_width(2)));
        let cap = pad * 0.15;
        chart.draw_series(p.iter().flat_map(|&(x, m, s)| {
            let (a, z) = ((m - s).max(y0), (m + s).min(100.0));
            [
                PathElement::new(vec![(x, a), (x, z)], col.stroke_width(1)),
                PathElement::new(vec![(x - cap, a), (x + cap, a)], col.stroke_width(1)),
                PathElement::new(vec![(x - cap, z), (x + cap, z)], col.stroke_width(1)),
            ]
        }))?;
        chart.draw_series(p.iter().map(|&(x, m, _)| Circle::new((x, m), 3, col.filled())))?;
    }
    chart.configure_series_labels().position(SeriesLabelPosition::LowerLeft).background_style(WHITE.mix(0.85)).border_style(BLACK).label_font(("sans-serif", 13)).draw()?;
    Ok(())
}

/// Accuracy on each sweep member (as target) against its swept value, a line per
/// method (and per source set when splits differ in sources; references labelled as
/// such), plus a line per in-domain method (its ceiling on each member). `Ok(false)`: nothing to
/// draw (no split has a numeric sweep member as its single target).
pub fn sweep_lines(plan: &Plan, s: &Summary, stem: &Path) -> Result<bool, String> {
    let Some(sw) = plan.sweep.as_ref() else { return Ok(false) };
    // One line per method; per method and source set only when a target repeats.
    let by_source = super::targets_repeat(plan);
    let sources: std::collections::BTreeSet<Vec<String>> =
        if by_source { plan.splits().iter().map(|x| x.source.clone()).collect() } else { [Vec::new()].into_iter().collect() };
    let mut series = Vec::new();
    for m in &plan.config.methods {
        for src in &sources {
            let mut p = Vec::new();
            for sp in plan.splits().iter().filter(|x| !by_source || &x.source == src) {
                if let [t] = sp.target.as_slice() {
                    if let Some((_, Some(v))) = sw.members.get(t) {
                        if let Some(c) = super::Cell::from_fractions(&s.domain_accuracies(&sp.name, m, t), 1) {
                            p.push((*v, c.mean, c.std));
                        }
                    }
                }
            }
            p.sort_by(|a, b| a.0.total_cmp(&b.0));
            if !p.is_empty() {
                let name = super::column_label(plan, m);
                let label = if by_source { format!("{name} (from {})", src.join(",")) } else { name };
                series.push((label, p));
            }
        }
    }
    // The in-domain ceiling of each member, on the same axes.
    for m in plan.config.in_domain.iter().flat_map(|d| &d.methods) {
        let mut p: Vec<(f64, f64, f64)> = sw
            .members
            .iter()
            .filter_map(|(dom, (_, v))| Some((v.as_ref()?, Cell::from_runs(&s.in_domain_runs(dom, m), 1, 100.0)?)))
            .map(|(v, c)| (*v, c.mean, c.std))
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !p.is_empty() {
            series.push((format!("{m} (in-domain)"), p));
        }
    }
    if series.is_empty() {
        return Ok(false);
    }
    let l = Lines { vary: sw.vary.clone(), series };
    both(stem, (900, 560), |r| paint_lines(r, &l), |r| paint_lines(r, &l))?;
    Ok(true)
}

/// Accuracy against the cv-tta margin (`report::strata`): one line per method, `series`
/// = (label, [(x s, mean %, std %)]).
pub fn margin_lines(stem: &Path, series: Vec<(String, Vec<(f64, f64, f64)>)>) -> Result<bool, String> {
    if series.is_empty() {
        return Ok(false);
    }
    // Strata < 0.5, 0.5-1 and 1-2 s at their midpoints, > 2 s at 3 s.
    let l = Lines { vary: "the cv-tta margin (s)".into(), series };
    both(stem, (900, 560), |r| paint_lines(r, &l), |r| paint_lines(r, &l))?;
    Ok(true)
}

/// Writes a PNG drawn by `paint` to `path` through a temporary file in the same
/// directory and a rename, so that a failed or killed run leaves no half-drawn figure.
pub fn png_atomic(path: &Path, size: (u32, u32), paint: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), DynErr>) -> Result<(), String> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    // The temporary name ends in .png: the backend picks the format from it.
    let tmp = tempfile::Builder::new().prefix(".plot-").suffix(".png").tempfile_in(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    {
        let root = BitMapBackend::new(tmp.path(), size).into_drawing_area();
        paint(&root).map_err(|e| format!("{}: {e}", path.display()))?;
        root.present().map_err(|e| format!("{}: {e}", path.display()))?;
    }
    tmp.persist(path).map_err(|e| format!("{}: {}", path.display(), e.error))?;
    Ok(())
}

/// One panel of [`distribution_overlay`]: a measure's values on each side (sorted).
pub struct Overlay {
    /// The measure and its unit, e.g. `speed of B at the window's end (m/s)`.
    pub title: String,
    /// A line under the title (e.g. the distances).
    pub note: String,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

/// Bins of both sides of a panel: `BINS` equal bins from the smaller 0.5% quantile to
/// the larger 99.5% one (values beyond go into the edge bins), as densities (each
/// side's bars have area 1). Returns (lo, width, density a, density b).
fn overlay_bins(o: &Overlay) -> (f64, f64, Vec<f64>, Vec<f64>) {
    const BINS: usize = 30;
    let q = |v: &[f64], p: f64| if v.is_empty() { f64::NAN } else { v[((v.len() - 1) as f64 * p).round() as usize] };
    let lo = q(&o.a, 0.005).min(q(&o.b, 0.005));
    let hi = q(&o.a, 0.995).max(q(&o.b, 0.995));
    let (lo, hi) = if !(lo.is_finite() && hi.is_finite()) { (0.0, 1.0) } else if hi - lo < 1e-9 { (lo - 0.5, hi + 0.5) } else { (lo, hi) };
    let w = (hi - lo) / BINS as f64;
    let dens = |v: &[f64]| {
        let mut c = vec![0.0; BINS];
        for x in v {
            c[(((x - lo) / w).floor().max(0.0) as usize).min(BINS - 1)] += 1.0;
        }
        let n = v.len().max(1) as f64;
        c.iter().map(|k| k / (n * w)).collect::<Vec<f64>>()
    };
    (lo, w, dens(&o.a), dens(&o.b))
}

fn paint_overlay<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, label_a: &str, label_b: &str, panels: &[Overlay]) -> Result<(), DynErr>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let cols = 2usize;
    let rows = panels.len().div_ceil(cols).max(1);
    for (o, area) in panels.iter().zip(root.split_evenly((rows, cols))) {
        let (lo, w, da, db) = overlay_bins(o);
        let top = da.iter().chain(&db).cloned().fold(0.0f64, f64::max).max(1e-9) * 1.15;
        let hi = lo + w * da.len() as f64;
        let (head, body) = area.split_vertically(44);
        head.draw(&Text::new(o.title.clone(), (60, 6), ("sans-serif", 16).into_font()))?;
        head.draw(&Text::new(o.note.clone(), (60, 26), ("sans-serif", 13).into_font().color(&RGBColor(80, 80, 80))))?;
        let mut chart = ChartBuilder::on(&body)
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(lo..hi, 0.0..top)?;
        chart.configure_mesh().disable_x_mesh().y_desc("density").x_labels(8).draw()?;
        for (j, (dens, label, n)) in [(&da, label_a, o.a.len()), (&db, label_b, o.b.len())].into_iter().enumerate() {
            let col = colour(j);
            chart.draw_series(dens.iter().enumerate().map(|(i, &y)| {
                let x = lo + w * i as f64;
                Rectangle::new([(x, 0.0), (x + w, y)], col.mix(0.3).filled())
            }))?;
            // The outline as a step line, so overlapping bars stay readable.
            let mut step = vec![(lo, 0.0)];
            for (i, &y) in dens.iter().enumerate() {
                step.push((lo + w * i as f64, y));
                step.push((lo + w * (i + 1) as f64, y));
            }
            step.push((hi, 0.0));
            chart
                .draw_series(std::iter::once(PathElement::new(step, col.stroke_width(2))))?
                .label(format!("{label} (n = {n})"))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], col.mix(0.6).filled()));
        }
        chart.configure_series_labels().position(SeriesLabelPosition::UpperRight).background_style(WHITE.mix(0.85)).border_style(BLACK).label_font(("sans-serif", 13)).draw()?;
    }
    Ok(())
}

/// The distributions of two domains overlaid, one panel per measure (histograms as
/// densities, side A and side B in two colours), as a PNG at `path`.
pub fn distribution_overlay(path: &Path, title: &str, label_a: &str, label_b: &str, panels: &[Overlay]) -> Result<(), String> {
    let rows = panels.len().div_ceil(2).max(1) as u32;
    png_atomic(path, (1200, 60 + 380 * rows), |r| paint_overlay(r, title, label_a, label_b, panels))
}

/// The panels of a comparison's distribution measures: the values of `a` and `b`
/// (the samples `c` was computed on), with its W1 and KS under each title.
pub fn comparison_panels(c: &crate::dataset::compare::Comparison, a: &[crate::sample::Sample], b: &[crate::sample::Sample]) -> Vec<Overlay> {
    crate::dataset::compare::MEASURES
        .iter()
        .zip(&c.distributions)
        .map(|(m, d)| Overlay {
            title: format!("{} ({})", m.name, m.unit),
            note: format!("W1 {:.3} {}, KS {:.3}; medians {:.2} / {:.2}", d.wasserstein1, d.unit, d.ks, d.a.median, d.b.median),
            a: m.values(a),
            b: m.values(b),
        })
        .collect()
}

fn paint_trace<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, objectives: &[f64], clip: f64) -> Result<(), DynErr>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let shown: Vec<f64> = objectives.iter().map(|&o| o.min(clip)).collect();
    let top = shown.iter().cloned().fold(0.0f64, f64::max).max(1e-6) * 1.08;
    let n = objectives.len().max(2) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.5..(n - 0.5), 0.0..top)?;
    chart.configure_mesh().x_desc("evaluation").y_desc("objective (weighted mean of normalised distances)").draw()?;
    let (pts, best) = (colour(0), colour(3));
    chart
        .draw_series(shown.iter().enumerate().map(|(i, &o)| Circle::new((i as f64, o), 3, pts.filled())))?
        .label("evaluation")
        .legend(move |(x, y)| Circle::new((x + 7, y), 3, pts.filled()));
    let mut low = f64::INFINITY;
    let line: Vec<(f64, f64)> = shown.iter().enumerate().map(|(i, &o)| {
        low = low.min(o);
        (i as f64, low)
    }).collect();
    chart.draw_series(LineSeries::new(line, best.stroke_width(2)))?.label("best so far").legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], best.stroke_width(2)));
    chart.configure_series_labels().position(SeriesLabelPosition::UpperRight).background_style(WHITE.mix(0.85)).border_style(BLACK).label_font(("sans-serif", 13)).draw()?;
    Ok(())
}

/// A calibration's objective over its evaluations (points) and the best so far (a
/// line), as a PNG at `path`. Objectives above `clip` (failed evaluations) are drawn at
/// `clip`.
pub fn objective_trace(path: &Path, title: &str, objectives: &[f64], clip: f64) -> Result<(), String> {
    png_atomic(path, (900, 520), |r| paint_trace(r, title, objectives, clip))
}
