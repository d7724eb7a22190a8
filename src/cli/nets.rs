//! `nets build` and `nets show`.
use anyhow::Context;
use ctsdg_sim::netgen::{self, netxml::Net, DomainRecord};
use ctsdg_sim::{pyenv::SumoEnv, scenario};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum NetsCmd {
    /// Build the SUMO network of every domain of a scenario file.
    Build(BuildArgs),
    /// Print a built domain's parameters and the geometry measured from its net.
    Show(ShowArgs),
}

#[derive(clap::Args)]
pub struct BuildArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Root directory of the nets; each domain goes to <out>/<suite>/<domain>/.
    #[arg(long, default_value = "sumo_nets")]
    pub out: PathBuf,
    /// Build only these domains (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub domain: Vec<String>,
}

#[derive(clap::Args)]
pub struct ShowArgs {
    /// A built domain directory, e.g. sumo_nets/paper/FT-1.
    pub dir: PathBuf,
}

pub fn run(cmd: NetsCmd) -> anyhow::Result<()> {
    match cmd {
        NetsCmd::Build(a) => build(a),
        NetsCmd::Show(a) => show(a),
    }
}

fn build(a: BuildArgs) -> anyhow::Result<()> {
    let suite = scenario::load(&a.scenario)?;
    let env = SumoEnv::discover()?;
    for d in &a.domain {
        if suite.domain(d).is_none() {
            return Err(super::no_domain(&a.scenario, &suite, d));
        }
    }
    let domains: Vec<_> = suite.domains.iter().filter(|d| a.domain.is_empty() || a.domain.contains(&d.name)).collect();
    if domains.is_empty() {
        anyhow::bail!("{}: no simulated domain ([[domain]]): no net to build (recorded domains have none)", a.scenario.display());
    }
    let pb = ProgressBar::new(domains.len() as u64);
    pb.set_style(ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}").unwrap().progress_chars("=> "));
    pb.set_prefix(format!("nets {}", suite.name));
    for d in domains {
        pb.set_message(d.name.clone());
        let dir = netgen::build_domain(&env, &a.out, &suite.name, d)?;
        pb.suspend(|| eprintln!("  built {}", dir.display()));
        pb.inc(1);
    }
    pb.finish_with_message("done");
    Ok(())
}

fn show(a: ShowArgs) -> anyhow::Result<()> {
    if a.dir.join(ctsdg_sim::dataset::INTERACTIONS_CSV).is_file() {
        anyhow::bail!("{}: a dataset domain directory (simulate's output), not a built net: give one under the nets root, e.g. sumo_nets/<suite>/<domain>", a.dir.display());
    }
    let rec = DomainRecord::load(&a.dir)?;
    let d = &rec.domain;
    let hwy = d.backend == ctsdg_sim::sim::BackendKind::HighwayEnv;
    let g = if hwy {
        netgen::highway_env::measure(&a.dir, &rec).with_context(|| format!("measuring {}", a.dir.display()))?
    } else {
        let net = Net::load(&a.dir.join(&rec.files.net))?;
        net.geometry(&rec.geometry.conflict_node, &rec.geometry.path_a.edges, &rec.geometry.path_b.edges)
            .with_context(|| format!("measuring {}", a.dir.display()))?
    };
    outln!("domain        {} (suite {})", d.name, rec.suite);
    if let Some(desc) = &d.description {
        outln!("description   {desc}");
    }
    outln!("topology      {} {}", d.topology.kind(), serde_json::to_string(&d.topology)?);
    if hwy {
        outln!("backend       highway-env (yield points in {})", netgen::highway_env::ROAD_FILE);
        outln!("rule          {:?}", d.rule);
    } else {
        outln!("rule          {:?} (node type {})", d.rule, d.rule.sumo_node_type());
    }
    outln!("speed limit   {} = {:.2} m/s", String::from(d.speed_limit), d.speed_limit_mps);
    outln!("demand        {} veh/h per approach, turn shares {:?}", d.demand.veh_per_hour, d.demand.turn_shares);
    outln!("drivers       {} types: {}", d.drivers.types, serde_json::to_string(&d.drivers.params)?);
    if hwy {
        outln!("duration      {} s, seed {}, {}", d.duration_s, d.seed, rec.sumo_version);
    } else {
        outln!("duration      {} s, seed {}, SUMO {}", d.duration_s, d.seed, rec.sumo_version);
    }
    outln!("measured from {}:", rec.files.net);
    outln!("  conflict point   ({:.2}, {:.2}) at junction {} ({})", g.conflict_x_m, g.conflict_y_m, g.conflict_node, if g.merging { "merge" } else { "crossing" });
    outln!("  intersect angle  {:.1} deg (scenario {:.1})", g.intersect_angle_deg, d.intersect_angle_deg);
    for (n, p) in [("A", &g.path_a), ("B", &g.path_b)] {
        outln!(
            "  path {n}  edges {:<32} {:.1} m to the conflict point, link '{}', speed {:.2} m/s",
            p.edges.join(","),
            p.conflict_s_m,
            p.link_state,
            p.approach_speed_mps
        );
    }
    Ok(())
}
