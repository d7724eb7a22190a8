//! `import interaction`: reads INTERACTION vehicle tracks and their lanelet2 map,
//! matches the tracks to lanelets and lists the candidate conflict zones (printed, and
//! written to `OUT/zones.csv`).
use anyhow::Context;
use ctsdg_sim::recorded::{zones, Import};
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum ImportCmd {
    /// Recorded INTERACTION tracks (vehicle_tracks_NNN.csv) on a lanelet2 OSM map.
    Interaction(Args),
}

#[derive(clap::Args)]
pub struct Args {
    /// Track files, or directories holding vehicle_tracks_*.csv (pedestrian files are ignored).
    #[arg(long, num_args = 1.., required = true)]
    pub tracks: Vec<PathBuf>,
    /// The lanelet2 map (OSM XML; lat/lon projected as INTERACTION does: UTM about origin 0, 0).
    #[arg(long)]
    pub map: PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Print and write the zone table (OUT/zones.csv).
    #[arg(long)]
    pub list_zones: bool,
}

pub fn run(c: ImportCmd) -> anyhow::Result<()> {
    let ImportCmd::Interaction(a) = c;
    let imp = Import::load(&a.tracks, &a.map)?;
    let off: usize = imp.matched.iter().map(|m| m.off_frames).sum();
    let frames: usize = imp.tracks.iter().map(|t| t.frames.len()).sum();
    println!("{} tracks ({} frames, {} off the lanelets) from {} file(s); {} lanelets", imp.tracks.len(), frames, off, imp.track_files.len(), imp.map.lanelets.len());
    let zs = imp.zones();
    if !a.list_zones {
        anyhow::bail!("only --list-zones is implemented so far (dataset domains from recorded zones are issue 14's next step)");
    }
    print!("{}", zones::format_table(&zs));
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let p = a.out.join("zones.csv");
    ctsdg_sim::util::write_atomic(&p, &zones::csv_bytes(&zs)).with_context(|| format!("writing {}", p.display()))?;
    println!("{} zone(s) -> {}", zs.len(), p.display());
    Ok(())
}
