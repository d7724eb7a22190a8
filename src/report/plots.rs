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
