//! `export interaction`: writes a simulated dataset domain as INTERACTION vehicle tracks
//! plus a lanelet2 map of its SUMO net (see `ctsdg_sim::recorded::export`).
use ctsdg_sim::recorded::export;
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum ExportCmd {
    /// A simulated SUMO domain as vehicle_tracks_000.csv, <domain>.osm and export.json.
    Interaction(Args),
}

#[derive(clap::Args)]
pub struct Args {
    /// Dataset directory written by `simulate` (one subdirectory per domain).
    #[arg(long)]
    pub dataset: PathBuf,
    /// The domain to export (a subdirectory of the dataset).
    #[arg(long)]
    pub domain: String,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(c: ExportCmd) -> anyhow::Result<()> {
    let ExportCmd::Interaction(a) = c;
    let dir = a.dataset.join(&a.domain);
    if !dir.join(ctsdg_sim::netgen::DOMAIN_JSON).is_file() {
        let mut known: Vec<String> = std::fs::read_dir(&a.dataset)
            .map(|rd| rd.flatten().filter(|e| e.path().join(ctsdg_sim::netgen::DOMAIN_JSON).is_file()).map(|e| e.file_name().to_string_lossy().to_string()).collect())
            .unwrap_or_default();
        known.sort();
        let known = if known.is_empty() { "it holds no dataset domains".to_string() } else { format!("domains: {}", known.join(", ")) };
        anyhow::bail!("{}: no domain {} ({known})", a.dataset.display(), a.domain);
    }
    let env = ctsdg_sim::pyenv::SumoEnv::discover()?;
    let rec = export::export_domain(&env, &dir, &a.out)?;
    outln!(
        "{}: {} vehicles, {} frames -> {}; {} lanelets, {} right-of-way element(s) -> {}; conflict zone {} ({}, lanelets {} / {}) -> import with --zone {}",
        rec.domain,
        rec.vehicles.len(),
        rec.frames,
        a.out.join(&rec.tracks_file).display(),
        rec.lanelets.len(),
        rec.right_of_way_elements,
        a.out.join(&rec.map_file).display(),
        rec.zone,
        rec.zone_kind,
        rec.zone_lanelet_a,
        rec.zone_lanelet_b,
        rec.zone
    );
    Ok(())
}
