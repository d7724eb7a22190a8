//! `compare A B`: two dataset domains side by side with a distance for each measure
//! (`dataset::compare` computes; this only wires).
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
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let c = ctsdg_sim::dataset::compare::compare(&a.a, &a.b)?;
    // The file first: a reader that stops early (`| head`) must not cost it.
    if let Some(p) = &a.json {
        let text = serde_json::to_vec_pretty(&c).expect("comparison serialises");
        ctsdg_sim::util::write_atomic(p, &text).with_context(|| format!("writing {}", p.display()))?;
    }
    out!("{}", c.render());
    if let Some(p) = &a.json {
        outln!("wrote {}", p.display());
    }
    Ok(())
}
