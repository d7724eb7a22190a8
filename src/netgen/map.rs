//! A picture of a built network: every lane in grey, reference path A in red, path B in
//! blue, the conflict point as a black ring. Written as SVG and PNG (plotters).
use crate::netxml::{Geometry, Net};
use crate::scenario::Domain;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Draws the map of `net` to `svg` and `png`.
pub fn draw(net: &Net, g: &Geometry, d: &Domain, svg: &Path, png: &Path) -> Result<(), String> {
    let mut lanes: Vec<_> = net.lanes.values().collect();
    lanes.sort_by(|a, b| a.id.cmp(&b.id));
    let lines: Vec<(String, Vec<crate::math::Vec2>)> = lanes.iter().map(|l| (l.id.clone(), l.shape.clone())).collect();
    draw_lanes(&lines, g, d, svg, png)
}

/// Draws lanes given as (lane id, centre line), in the given order; ids starting with
/// `:` are junction-internal lanes (drawn lighter).
pub fn draw_lanes(net: &[(String, Vec<crate::math::Vec2>)], g: &Geometry, d: &Domain, svg: &Path, png: &Path) -> Result<(), String> {
    let size = (900u32, 900u32);
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        paint(&root, net, g, d).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        paint(&root, net, g, d).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn paint<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, lanes: &[(String, Vec<crate::math::Vec2>)], g: &Geometry, d: &Domain) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (_, shape) in lanes {
        for p in shape {
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
    }
    // Equal scale on both axes.
    let span = (x1 - x0).max(y1 - y0) * 1.08 + 1.0;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let title = format!(
        "{}: {} {:.0}°, {:.0} m paths, {}, {:?}",
        d.name,
        d.topology.kind(),
        d.intersect_angle_deg,
        d.path_length_m,
        String::from(d.speed_limit),
        d.rule
    );
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d((cx - span / 2.0)..(cx + span / 2.0), (cy - span / 2.0)..(cy + span / 2.0))?;
    chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").light_line_style(WHITE).draw()?;
    for (id, shape) in lanes {
        let style = if id.starts_with(':') { RGBColor(200, 200, 200) } else { RGBColor(150, 150, 150) };
        chart.draw_series(LineSeries::new(shape.iter().map(|p| (p.x, p.y)), style.stroke_width(6)))?;
    }
    for (path, color, label) in [(&g.path_a, RED, "path A (lower priority)"), (&g.path_b, BLUE, "path B")] {
        chart
            .draw_series(LineSeries::new(path.polyline.iter().map(|p| (p[0], p[1])), color.stroke_width(2)))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
    }
    chart.draw_series(std::iter::once(Circle::new((g.conflict_x_m, g.conflict_y_m), 7, BLACK.stroke_width(3))))?
        .label(format!("conflict point, {:.1}°", g.intersect_angle_deg))
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
    chart.configure_series_labels().background_style(WHITE.mix(0.9)).border_style(BLACK).position(SeriesLabelPosition::UpperLeft).draw()?;
    Ok(())
}
