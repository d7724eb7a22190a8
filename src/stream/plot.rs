//! Accuracy against time before the first crossing, one line per model (SVG + PNG).
use super::metrics::ModelMetrics;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

pub fn accuracy_vs_horizon(models: &[ModelMetrics], domain: &str, svg: &Path, png: &Path) -> Result<(), String> {
    let size = (800u32, 500u32);
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        paint(&root, models, domain).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    let root = BitMapBackend::new(png, size).into_drawing_area();
    paint(&root, models, domain).map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

fn paint<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, models: &[ModelMetrics], domain: &str) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(format!("{domain}: accuracy vs time before the first crossing"), ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(super::metrics::MAX_HORIZON_S..0.0, 0.0..1.0)?;
    chart.configure_mesh().x_desc("horizon (s before the first vehicle crosses)").y_desc("accuracy (each pair once per bin)").draw()?;
    for (i, m) in models.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let pts: Vec<(f64, f64)> = m.by_horizon.iter().filter_map(|b| b.pair_accuracy.map(|a| ((b.from_s + b.to_s) / 2.0, a))).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
            .label(m.model.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))?;
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.9)).border_style(BLACK).position(SeriesLabelPosition::LowerLeft).draw()?;
    Ok(())
}
