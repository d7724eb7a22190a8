//! `import interaction`: reads INTERACTION vehicle tracks and their lanelet2 map,
//! matches the tracks to lanelets, lists the candidate conflict zones (printed, and
//! written to `OUT/zones.csv`) and turns chosen zones into dataset domains, with the
//! extraction settings of a suite's preset (`--extraction FILE`, one flag per key) and
//! each zone's classes balanced as asked.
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
    /// Samples kept per class (reservoir sampling, as in simulated extraction): N for
    /// every zone, or per zone, e.g. `500,Z04=120` (zones not named get the bare number,
    /// default 1000).
    #[arg(long, default_value = "1000")]
    pub samples_per_class: String,
    /// Balance each zone's classes: none (each class up to --samples-per-class) or min
    /// (each class cut to the smaller class's count of that zone). domain.json keeps the
    /// counts before and after (`balance`).
    #[arg(long, default_value = "none")]
    pub balance: ctsdg_sim::recorded::replay::Balance,
    #[command(flatten)]
    pub extraction: ExtractionArgs,
}

/// The extraction settings, as a suite's `[extraction.NAME]` table has them (defaults
/// in brackets); the flags override `--extraction FILE`.
#[derive(clap::Args)]
pub struct ExtractionArgs {
    /// A TOML file of extraction settings: the keys of a suite's [extraction.NAME] table
    /// (trigger_tta_s, trigger_tolerance_s, tta_speed_floor_mps, max_arrival_gap_s,
    /// max_resolve_s); the flags below override it.
    #[arg(long, value_name = "FILE.toml")]
    pub extraction: Option<PathBuf>,
    /// Prediction horizon: the window ends when the earlier vehicle's TTA falls to this,
    /// seconds [2.0; 0.1..30].
    #[arg(long, value_name = "S")]
    pub trigger_tta_s: Option<f64>,
    /// A pair that becomes a candidate only when its TTA is already below the horizon
    /// minus this is rejected as late, seconds [0.5].
    #[arg(long, value_name = "S")]
    pub trigger_tolerance_s: Option<f64>,
    /// Speed floor in the TTA, m/s [1.0].
    #[arg(long, value_name = "MPS")]
    pub tta_speed_floor_mps: Option<f64>,
    /// Interactive: the two reach the conflict point at most this far apart, seconds [5.0].
    #[arg(long, value_name = "S")]
    pub max_arrival_gap_s: Option<f64>,
    /// A pair whose second vehicle has not crossed this long after the window's end is
    /// unresolved, seconds [60].
    #[arg(long, value_name = "S")]
    pub max_resolve_s: Option<f64>,
}

impl ExtractionArgs {
    /// The settings: the file's, the flags over them, range-checked.
    pub fn resolve(&self) -> Result<ctsdg_sim::extract::ExtractConfig, ctsdg_sim::extract::settings::SettingsError> {
        let flags = [
            ("trigger_tta_s", self.trigger_tta_s),
            ("trigger_tolerance_s", self.trigger_tolerance_s),
            ("tta_speed_floor_mps", self.tta_speed_floor_mps),
            ("max_arrival_gap_s", self.max_arrival_gap_s),
            ("max_resolve_s", self.max_resolve_s),
        ];
        ctsdg_sim::extract::settings::resolve(self.extraction.as_deref(), &flags)
    }
}

/// `--samples-per-class`: a bare number (every zone not named) and `ZONE=N` items.
fn samples_per_zone(spec: &str, chosen: &[&str]) -> anyhow::Result<(usize, std::collections::BTreeMap<String, usize>)> {
    let (mut default, mut by_zone) = (None, std::collections::BTreeMap::new());
    for item in spec.split(',').map(str::trim) {
        let bad = |why: String| anyhow::anyhow!("--samples-per-class {spec:?}: {item:?}: {why}");
        match item.split_once('=') {
            None => {
                let n = super::at_least_one(item).map_err(bad)?;
                if default.replace(n).is_some() {
                    return Err(bad("a second number for every zone (name the zone: ZONE=N)".into()));
                }
            }
            Some((z, n)) => {
                let z = z.trim();
                if !chosen.contains(&z) {
                    return Err(bad(format!("{z} is not a chosen zone (--zone gives: {})", chosen.join(", "))));
                }
                let n = super::at_least_one(n).map_err(bad)?;
                if by_zone.insert(z.to_string(), n).is_some() {
                    return Err(bad(format!("zone {z} named twice")));
                }
            }
        }
    }
    Ok((default.unwrap_or(1000), by_zone))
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
    // Every zone item and setting is checked before anything is written.
    let chosen = zones::select_all(&zs, &a.zone, a.zone_at.as_deref(), &a.map.display().to_string())?;
    let cfg = a.extraction.resolve()?;
    let (per_class, per_zone) = samples_per_zone(&a.samples_per_class, &chosen.iter().map(|c| c.zone.id.as_str()).collect::<Vec<_>>())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    if a.list_zones {
        out!("{}", zones::format_table(&zs));
        let p = a.out.join("zones.csv");
        ctsdg_sim::util::write_atomic(&p, &zones::csv_bytes(&zs)).with_context(|| format!("writing {}", p.display()))?;
        let mut ids: Vec<&str> = zs.iter().map(|z| z.id.as_str()).collect();
        ids.dedup();
        outln!("{} zone(s), {} movement pair(s), {} raw zone(s) merged -> {}", ids.len(), zs.len(), zones::merged_count(&zs), p.display());
    }
    let paths = ctsdg_sim::recorded::refpath::RefPathConfig { mode: a.reference_path, ..Default::default() };
    for zones::Chosen { zone: z, label } in chosen {
        let domain = format!("{}-{}", a.name, label);
        outln!(
            "{domain}: zone {} {} ({} {}, rule {}): A {:?} driven by {} of the {} tracks on lanelet {} ({} stop, {}), B {:?} driven by {} of {}; {} candidate pair(s) within recordings",
            z.id, z.movement, z.kind.name(), z.rule_source, z.rule, z.route_a, z.tracks_a, z.lanelet_tracks_a, z.lanelet_a, z.stopped_a,
            z.stop_share_a.map_or("-".to_string(), |s| format!("{:.0}%", 100.0 * s)), z.route_b, z.tracks_b, z.lanelet_tracks_b, z.pairs_5s
        );
        let sampling = ctsdg_sim::recorded::replay::Sampling { per_class: per_zone.get(&z.id).copied().unwrap_or(per_class), balance: a.balance };
        let rec = ctsdg_sim::recorded::replay::write_domain_with(&imp, z, &domain, &a.out, &cfg, &sampling, &paths)?;
        for (name, p) in [("A", &rec.path_a), ("B", &rec.path_b)] {
            let r = &p.reference;
            outln!(
                "{domain}: path {name} (lanelets {:?}): {}, moved max {:.2} m, mean {:.2} m (vehicles' mean path: {} vehicles, {:.0} m observed, max {:.2} m, mean {:.2} m off the centerline; {})",
                p.lanelets, r.source, r.max_shift_m, r.mean_shift_m, r.vehicles, r.observed_m, r.mean_path_max_shift_m, r.mean_path_mean_shift_m, r.why
            );
        }
        let c = &rec.counts;
        let balanced = match rec.balance.mode {
            ctsdg_sim::recorded::replay::Balance::None => String::new(),
            ctsdg_sim::recorded::replay::Balance::Min => format!(" (balanced from {} yield / {} pass)", rec.balance.before[0], rec.balance.before[1]),
        };
        outln!(
            "{domain}: {} vehicles, {} candidate pairs at trigger_tta_s {} s, kept {} yield / {} pass{balanced} (rejected: {} not interactive, {} not observed, {} late, {} crossed between, {} unresolved; one row each in rejections.csv) -> {}",
            rec.vehicles, c.candidates, cfg.trigger_tta_s, c.kept[0], c.kept[1], c.rejected_not_interactive, c.rejected_not_observed, c.rejected_late, c.rejected_crossed_between, c.rejected_unresolved,
            a.out.join(&domain).display()
        );
    }
    Ok(())
}
