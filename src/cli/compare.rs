//! `compare A B`: two dataset domains side by side with a distance for each measure
//! (`dataset::compare` computes; this only wires), and with `--plot` the
//! distributions overlaid (`report::plots::distribution_overlay`).
use anyhow::Context;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// First dataset domain directory (DATASET/DOMAIN, e.g. a simulated one).
    pub a: PathBuf,
    /// Second dataset domain directory (e.g. a recorded one).
    pub b: PathBuf,
    /// Also write the comparison as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Also draw the two domains' distributions overlaid (speeds of A and B at the
    /// window's end, arrival gap, window-end TTA) into this PNG file.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(p) = &a.plot {
        if p.extension().and_then(|e| e.to_str()).is_none_or(|e| !e.eq_ignore_ascii_case("png")) {
            anyhow::bail!("--plot {}: the figure is a PNG: give a file name ending in .png", p.display());
        }
    }
    let (sa, sb) = (ctsdg_sim::dataset::compare::read(&a.a)?, ctsdg_sim::dataset::compare::read(&a.b)?);
    let c = ctsdg_sim::dataset::compare::compare_samples(&a.a, &sa, &a.b, &sb)?;
    // The files first: a reader that stops early (`| head`) must not cost them.
    if let Some(p) = &a.json {
        let text = serde_json::to_vec_pretty(&c).expect("comparison serialises");
        ctsdg_sim::util::write_atomic(p, &text).with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = &a.plot {
        let panels = ctsdg_sim::report::plots::comparison_panels(&c, &sa, &sb);
        let label = |s: &ctsdg_sim::dataset::compare::Side| format!("{} ({})", s.domain, s.dir.display());
        ctsdg_sim::report::plots::distribution_overlay(p, "compare: distributions overlaid", &label(&c.a), &label(&c.b), &panels).map_err(|e| anyhow::anyhow!("writing the plot {e}"))?;
    }
    out!("{}", c.render());
    if let Some(p) = &a.json {
        outln!("wrote {}", p.display());
    }
    if let Some(p) = &a.plot {
        outln!("wrote {}", p.display());
    }
    Ok(())
}
