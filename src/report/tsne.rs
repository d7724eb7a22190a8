//! The t-SNE figure of learned latent representations (as in the paper): windows of
//! the source domains and of the target domain of one split, embedded by a trained
//! model (`TrainedModel::embed`), reduced to 2-D with Barnes-Hut t-SNE (the `bhtsne`
//! crate), drawn coloured by domain and by label. The points also go to a CSV beside
//! the figure.
use super::plots::{both, colour};
use super::Summary;
use crate::bench::plan::{job_dir, MODEL_DIR};
use crate::bench::{job, Plan};
use crate::sample::Sample;
use crate::model::TrainedModel;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

type DynErr = Box<dyn std::error::Error>;

/// One embedded window.
#[derive(Debug, Clone)]
pub struct Point {
    pub x: f32,
    pub y: f32,
    pub domain: String,
    pub is_target: bool,
    /// 1 = pass, 0 = yield.
    pub class: usize,
}

/// `min(k, len)` evenly spaced samples of each domain (deterministic).
pub fn subsample(samples: &[Sample], domains: &[String], k: usize) -> Vec<Sample> {
    let mut out = Vec::new();
    for d in domains {
        let of: Vec<&Sample> = samples.iter().filter(|s| &s.domain == d).collect();
        let m = k.min(of.len());
        out.extend((0..m).map(|i| of[i * of.len() / m].clone()));
    }
    out
}

/// 2-D t-SNE of `rows` (all of one dimension), Euclidean, Barnes-Hut with theta 0.5.
pub fn tsne_2d(rows: &[Vec<f32>]) -> Vec<(f32, f32)> {
    let n = rows.len();
    if n < 5 {
        return rows.iter().map(|r| (r.first().copied().unwrap_or(0.0), r.get(1).copied().unwrap_or(0.0))).collect();
    }
    let perplexity = 30.0f32.min((n as f32 - 1.0) / 3.0 - 1.0).max(2.0);
    // A seeded small random start (as t-SNE's usual N(0, 1e-4)), so figures are
    // reproducible.
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(n as u64);
    let init: Vec<f32> = (0..2 * n).map(|_| rng.random_range(-1e-2f32..1e-2)).collect();
    let mut t: bhtsne::tSNE<f32, Vec<f32>> = bhtsne::tSNE::new(rows);
    t.perplexity(perplexity).epochs(1000).initial_embedding(init).barnes_hut(0.5, |a: &Vec<f32>, b: &Vec<f32>| {
        a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
    });
    let e: Vec<f32> = t.embedding();
    e.chunks(2).map(|c| (c[0], c[1])).collect()
}

fn paint<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, pts: &[Point], domains: &[String], title: &str) -> Result<(), DynErr>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let panels = root.split_evenly((1, 2));
    let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for p in pts {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
    }
    let px = ((x1 - x0) * 0.05).max(1e-3);
    let py = ((y1 - y0) * 0.05).max(1e-3);
    let target_colour = RGBColor(214, 39, 40);
    let class_colour = |c: usize| if c == 1 { RGBColor(230, 180, 0) } else { RGBColor(200, 0, 200) };
    for (k, panel) in panels.iter().enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .caption(if k == 0 { "coloured by domain" } else { "coloured by label (hollow: target)" }, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(25)
            .y_label_area_size(35)
            .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))?;
        chart.configure_mesh().disable_mesh().draw()?;
        if k == 0 {
            for (j, d) in domains.iter().enumerate() {
                let is_t = pts.iter().any(|p| &p.domain == d && p.is_target);
                let col = if is_t { target_colour } else { colour(j) };
                let label = if is_t { format!("{d} (target)") } else { format!("{d} (source)") };
                chart
                    .draw_series(pts.iter().filter(|p| &p.domain == d).map(|p| Circle::new((p.x, p.y), 3, col.mix(0.75).filled())))?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 5, y), 4, col.filled()));
            }
        } else {
            for (c, name) in [(1usize, "pass"), (0, "yield")] {
                let col = class_colour(c);
                chart
                    .draw_series(pts.iter().filter(|p| p.class == c).map(|p| {
                        let style = if p.is_target { col.stroke_width(1) } else { col.mix(0.75).filled() };
                        Circle::new((p.x, p.y), 3, style)
                    }))?
                    .label(name)
                    .legend(move |(x, y)| Circle::new((x + 5, y), 4, col.filled()));
            }
        }
        chart.configure_series_labels().position(SeriesLabelPosition::UpperRight).background_style(WHITE.mix(0.85)).border_style(BLACK).label_font(("sans-serif", 13)).draw()?;
    }
    Ok(())
}

/// Draws `plots/tsne-<method>.{svg,png,csv}` for the plan's t-SNE methods on its
/// t-SNE split (first seed). Returns the figures drawn and notes on those skipped.
pub fn figures(out: &Path, plan: &Plan, _s: &Summary, pdir: &Path) -> Result<(Vec<(String, PathBuf)>, Vec<String>), String> {
    let spec = plan.tsne();
    let split = &plan.splits()[spec.split];
    let seed = plan.config.seeds[0];
    let mut figs = Vec::new();
    let mut notes = Vec::new();
    let domains: Vec<String> = split.source.iter().chain(&split.target).cloned().collect();
    let mut samples: Option<Vec<Sample>> = None;
    for m in &spec.methods {
        let Some(j) = plan.jobs.iter().find(|j| j.spec.split == split.name && &j.spec.method == m && j.spec.seed_index == seed) else {
            notes.push(format!("t-SNE of {m}: no job for split {} seed {seed}", split.name));
            continue;
        };
        let dir = job_dir(out, &j.key);
        if !job::is_done(&dir) {
            notes.push(format!("t-SNE of {m}: its job ({}) has not finished", j.key));
            continue;
        }
        let model = TrainedModel::load(&dir.join(MODEL_DIR)).map_err(|e| e.to_string())?;
        if samples.is_none() {
            let all = plan.read_domains(&domains).map_err(|e| e.to_string())?;
            samples = Some(subsample(&all, &domains, spec.points_per_domain));
        }
        let ss = samples.as_ref().unwrap();
        let windows: Vec<_> = ss.iter().map(|s| s.features()).collect();
        let Some(latents) = model.embed(&windows).map_err(|e| e.to_string())? else {
            notes.push(format!("t-SNE of {m}: the method exposes no latent representation"));
            continue;
        };
        let xy = tsne_2d(&latents);
        let pts: Vec<Point> = ss
            .iter()
            .zip(&xy)
            .map(|(s, &(x, y))| Point { x, y, domain: s.domain.clone(), is_target: split.target.contains(&s.domain), class: s.label.class() })
            .collect();
        let stem = pdir.join(format!("tsne-{m}"));
        let mut csv = String::from("x,y,domain,role,label\n");
        for p in &pts {
            csv += &format!("{},{},{},{},{}\n", p.x, p.y, p.domain, if p.is_target { "target" } else { "source" }, if p.class == 1 { "pass" } else { "yield" });
        }
        let cp = stem.with_extension("csv");
        crate::util::write_atomic(&cp, csv.as_bytes()).map_err(|e| format!("{}: {e}", cp.display()))?;
        let title = format!("t-SNE of {m} latents, {} (seed {seed}, {}-D)", split.name, latents.first().map_or(0, Vec::len));
        both(&stem, (1200, 560), |r| paint(r, &pts, &domains, &title), |r| paint(r, &pts, &domains, &title))?;
        figs.push((format!("t-SNE of {m} latent representations ({})", split.name), PathBuf::from(format!("plots/tsne-{m}.svg"))));
    }
    Ok((figs, notes))
}
