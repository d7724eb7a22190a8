//! `import interaction`: reads INTERACTION vehicle tracks and their lanelet2 map,
//! matches the tracks to lanelets, lists the candidate conflict zones (printed, and
//! written to `OUT/zones.csv`) and turns chosen zones into dataset domains.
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
    /// Zones to turn into dataset domains, comma-separated: a zone id from the zone table
    /// (Z01: its busiest movement pair), a zone and movement pair (Z01:A2B1), a lanelet
    /// pair (30027/30031, optionally :A2B1), or auto:N for the N busiest zones (most
    /// pairs_5s within each recording; ties: more tracks, then lower id). Each becomes
    /// OUT/<name>-<zone>/ (OUT/<name>-Z01-A2B1/ when the movement pair is named) with
    /// interactions.csv, windows.csv, domain.json.
    #[arg(long, value_delimiter = ',')]
    pub zone: Vec<String>,
    /// The zone whose conflict point is nearest X,Y (the map's metres; optionally
    /// :A2B1), within 10 m; farther is an error naming the distance.
    #[arg(long, allow_hyphen_values = true)]
    pub zone_at: Option<String>,
    /// Domain name prefix.
    #[arg(long, default_value = "interaction")]
    pub name: String,
    /// Reference paths: auto (the vehicles' mean path where it lies >= 0.5 m off the
    /// centerline over >= 10 m, with >= 5 vehicles), centerline, or vehicles (the mean
    /// path whenever >= 5 vehicles drive the path).
    #[arg(long, default_value = "auto")]
    pub reference_path: ctsdg_sim::recorded::refpath::MeanPathMode,
    /// Samples kept per class (reservoir sampling, as in simulated extraction).
    #[arg(long, default_value_t = 1000, value_parser = super::at_least_one)]
    pub samples_per_class: usize,
}

pub fn run(c: ImportCmd) -> anyhow::Result<()> {
    let ImportCmd::Interaction(a) = c;
    let imp = Import::load(&a.tracks, &a.map)?;
    let off: usize = imp.matched.iter().map(|m| m.off_frames).sum();
    let frames: usize = imp.tracks.iter().map(|t| t.frames.len()).sum();
    outln!("{} tracks ({} frames, {} off the lanelets) from {} file(s); {} lanelets", imp.tracks.len(), frames, off, imp.track_files.len(), imp.map.lanelets.len());
    let zs = imp.zones();
    if !a.list_zones && a.zone.is_empty() && a.zone_at.is_none() {
        anyhow::bail!("nothing to do: give --list-zones and/or --zone ID,... or --zone-at X,Y");
    }
    // Every zone item is checked before anything is written.
    let chosen = zones::select_all(&zs, &a.zone, a.zone_at.as_deref(), &a.map.display().to_string())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    if a.list_zones {
        out!("{}", zones::format_table(&zs));
        let p = a.out.join("zones.csv");
        ctsdg_sim::util::write_atomic(&p, &zones::csv_bytes(&zs)).with_context(|| format!("writing {}", p.display()))?;
        let mut ids: Vec<&str> = zs.iter().map(|z| z.id.as_str()).collect();
        ids.dedup();
        outln!("{} zone(s), {} movement pair(s), {} raw zone(s) merged -> {}", ids.len(), zs.len(), zones::merged_count(&zs), p.display());
    }
    let cfg = ctsdg_sim::extract::ExtractConfig::default();
    let paths = ctsdg_sim::recorded::refpath::RefPathConfig { mode: a.reference_path, ..Default::default() };
    for zones::Chosen { zone: z, label } in chosen {
        let domain = format!("{}-{}", a.name, label);
        outln!(
            "{domain}: zone {} {} ({} {}, rule {}): A {:?} driven by {} of the {} tracks on lanelet {} ({} stop, {}), B {:?} driven by {} of {}; {} candidate pair(s) within recordings",
            z.id, z.movement, z.kind.name(), z.rule_source, z.rule, z.route_a, z.tracks_a, z.lanelet_tracks_a, z.lanelet_a, z.stopped_a,
            z.stop_share_a.map_or("-".to_string(), |s| format!("{:.0}%", 100.0 * s)), z.route_b, z.tracks_b, z.lanelet_tracks_b, z.pairs_5s
        );
        let rec = ctsdg_sim::recorded::replay::write_domain_with(&imp, z, &domain, &a.out, &cfg, a.samples_per_class, &paths)?;
        for (name, p) in [("A", &rec.path_a), ("B", &rec.path_b)] {
            let r = &p.reference;
            outln!(
                "{domain}: path {name} (lanelets {:?}): {}, moved max {:.2} m, mean {:.2} m (vehicles' mean path: {} vehicles, {:.0} m observed, max {:.2} m, mean {:.2} m off the centerline; {})",
                p.lanelets, r.source, r.max_shift_m, r.mean_shift_m, r.vehicles, r.observed_m, r.mean_path_max_shift_m, r.mean_path_mean_shift_m, r.why
            );
        }
        let c = &rec.counts;
        outln!(
            "{domain}: {} vehicles, {} candidate pairs, kept {} yield / {} pass (rejected: {} not interactive, {} not observed, {} late, {} crossed between, {} unresolved) -> {}",
            rec.vehicles, c.candidates, c.kept[0], c.kept[1], c.rejected_not_interactive, c.rejected_not_observed, c.rejected_late, c.rejected_crossed_between, c.rejected_unresolved,
            a.out.join(&domain).display()
        );
    }
    Ok(())
}
