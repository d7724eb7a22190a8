//! Network synthesis: a validated [`Domain`] becomes a SUMO scenario directory
//! `sumo_nets/<suite>/<domain>/` with plain XML (`net.nod.xml`, `net.edg.xml`,
//! `net.con.xml`), the `net.net.xml` built by netconvert, `routes.rou.xml` (a
//! vTypeDistribution drawn from the driver population, Poisson flows), `sim.sumocfg`
//! (0.1 s steps, sublane model on), `domain.json` (parameters, conflict point, reference paths) and a
//! picture (`map.svg`, `map.png`). The same domain and seed give byte-identical files.
//! The directory is built beside its final place and renamed, so a failed build leaves
//! nothing half-written.
pub mod highway_env;
pub mod hwy_road;
pub mod map;
pub use crate::netxml;

use crate::pyenv::{EnvError, SumoEnv};
use crate::scenario::Domain;
use crate::topology::PlainNet;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const NET_FILE: &str = "net.net.xml";
pub const ROUTES_FILE: &str = "routes.rou.xml";
pub const CFG_FILE: &str = "sim.sumocfg";
pub const DOMAIN_JSON: &str = "domain.json";
/// Simulation step, seconds.
pub const STEP_S: f64 = 0.1;
/// Width of a sublane, metres: SUMO's sublane model (`--lateral-resolution`) is on in
/// every generated sumocfg, so vehicles have a continuous lateral position in their
/// lane (driven by the lateral driver parameters, e.g. `lcSigma`, `latAlignment`).
/// Chosen by measurement (README, "Lateral motion"): finer resolutions gave the same
/// spread of d and cost more simulate time.
pub const LATERAL_RESOLUTION_M: f64 = 0.8;

#[derive(Debug, thiserror::Error)]
pub enum NetgenError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("domain {domain}: {path}: {cause}")]
    Io { domain: String, path: PathBuf, cause: std::io::Error },
    #[error("domain {domain}: netconvert failed: {msg}")]
    Netconvert { domain: String, msg: String },
    #[error("domain {domain}: {cause}")]
    Net { domain: String, cause: netxml::NetError },
    #[error("domain {domain}: drawing the map: {msg}")]
    Map { domain: String, msg: String },
    #[error("{path}: {msg}")]
    BadDir { path: PathBuf, msg: String },
}

/// What `domain.json` records beside a built net.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DomainRecord {
    pub suite: String,
    pub domain: Domain,
    pub sumo_version: String,
    pub generator: String,
    pub files: Files,
    pub geometry: netxml::Geometry,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Files {
    pub net: String,
    pub routes: String,
    pub sumocfg: String,
    pub map_svg: String,
    pub map_png: String,
}

impl DomainRecord {
    pub fn load(dir: &Path) -> Result<DomainRecord, NetgenError> {
        let p = dir.join(DOMAIN_JSON);
        let text = std::fs::read_to_string(&p).map_err(|e| NetgenError::BadDir {
            path: dir.to_path_buf(),
            msg: format!("not a built domain directory ({DOMAIN_JSON}: {e}); build it with `ctsdg-sim nets build <scenario.toml>`"),
        })?;
        serde_json::from_str(&text).map_err(|e| NetgenError::BadDir { path: p, msg: format!("unreadable: {e}") })
    }
}

/// Directory of a domain's net.
pub fn domain_dir(root: &Path, suite: &str, domain: &str) -> PathBuf {
    root.join(suite).join(domain)
}

fn xml_nodes(p: &PlainNet) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<nodes>\n");
    for n in &p.nodes {
        let _ = writeln!(s, "    <node id=\"{}\" x=\"{:.2}\" y=\"{:.2}\" type=\"{}\"/>", n.id, n.x, n.y, n.kind);
    }
    s.push_str("</nodes>\n");
    s
}

fn xml_edges(p: &PlainNet) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<edges>\n");
    for e in &p.edges {
        let _ = write!(
            s,
            "    <edge id=\"{}\" from=\"{}\" to=\"{}\" numLanes=\"{}\" speed=\"{:.3}\" priority=\"{}\"",
            e.id, e.from, e.to, e.lanes, e.speed_mps, e.priority
        );
        if let Some(shape) = &e.shape {
            let pts: Vec<String> = shape.iter().map(|p| format!("{:.2},{:.2}", p.x, p.y)).collect();
            let _ = write!(s, " shape=\"{}\"", pts.join(" "));
        }
        s.push_str("/>\n");
    }
    for (nodes, edges) in &p.roundabouts {
        let _ = writeln!(s, "    <roundabout nodes=\"{}\" edges=\"{}\"/>", nodes.join(" "), edges.join(" "));
    }
    s.push_str("</edges>\n");
    s
}

/// One `<connection>` per movement the routes use (lanes chosen by netconvert).
fn xml_connections(p: &PlainNet) -> String {
    let mut pairs: Vec<(String, String)> = Vec::new();
    for r in &p.routes {
        for w in r.edges.windows(2) {
            let pair = (w[0].clone(), w[1].clone());
            if !pairs.contains(&pair) {
                pairs.push(pair);
            }
        }
    }
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<connections>\n");
    for (a, b) in pairs {
        let _ = writeln!(s, "    <connection from=\"{a}\" to=\"{b}\"/>");
    }
    s.push_str("</connections>\n");
    s
}

/// Routes: the driver population as a vTypeDistribution, one Poisson flow per route
/// (rate = approach demand x turn share).
pub fn xml_routes(d: &Domain, p: &PlainNet) -> String {
    let mut rng = rand::rngs::StdRng::seed_from_u64(crate::util::derive_seed(d.seed, "drivers"));
    let types = d.drivers.draw(&mut rng);
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<routes>\n");
    let _ = writeln!(s, "    <vTypeDistribution id=\"drivers\">");
    let prob = 1.0 / types.len() as f64;
    for (i, t) in types.iter().enumerate() {
        let _ = write!(s, "        <vType id=\"drv{i}\" vClass=\"passenger\" probability=\"{prob:.6}\"");
        for (k, v) in t {
            let _ = write!(s, " {k}=\"{v}\"");
        }
        s.push_str("/>\n");
    }
    s.push_str("    </vTypeDistribution>\n");
    for r in &p.routes {
        let _ = writeln!(s, "    <route id=\"{}\" edges=\"{}\"/>", r.id, r.edges.join(" "));
    }
    for r in &p.routes {
        let rate = d.demand.veh_per_hour * r.share / 3600.0;
        let _ = writeln!(
            s,
            "    <flow id=\"f_{}\" type=\"drivers\" route=\"{}\" begin=\"0\" end=\"{:.1}\" period=\"exp({rate:.6})\" departLane=\"best\" departSpeed=\"max\"/>",
            r.id, r.id, d.duration_s
        );
    }
    s.push_str("</routes>\n");
    s
}

/// SUMO's seed for a domain (SUMO takes a 31-bit integer).
pub fn sumo_seed(d: &Domain) -> u32 {
    (crate::util::derive_seed(d.seed, "sumo") % (1 << 31)) as u32
}

/// A sumocfg for `net` and `routes` (paths relative to the config's directory).
pub fn xml_sumocfg(net: &str, routes: &str, end_s: f64, seed: u32) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<configuration>
    <input>
        <net-file value="{net}"/>
        <route-files value="{routes}"/>
    </input>
    <time>
        <begin value="0"/>
        <end value="{end_s:.1}"/>
        <step-length value="{STEP_S}"/>
    </time>
    <random_number>
        <seed value="{seed}"/>
    </random_number>
    <processing>
        <collision.action value="warn"/>
        <collision.check-junctions value="true"/>
        <lateral-resolution value="{LATERAL_RESOLUTION_M}"/>
        <time-to-teleport value="300"/>
    </processing>
    <report>
        <no-step-log value="true"/>
        <duration-log.statistics value="true"/>
    </report>
</configuration>
"#
    )
}

/// Builds one domain's directory under `root/<suite>/<name>`. Returns its path.
pub fn build_domain(env: &SumoEnv, root: &Path, suite: &str, d: &Domain) -> Result<PathBuf, NetgenError> {
    if d.backend == crate::sim::BackendKind::HighwayEnv {
        return highway_env::build_domain(env, root, suite, d);
    }
    let io = |path: &Path, cause| NetgenError::Io { domain: d.name.clone(), path: path.to_path_buf(), cause };
    let final_dir = domain_dir(root, suite, &d.name);
    let parent = final_dir.parent().unwrap().to_path_buf();
    std::fs::create_dir_all(&parent).map_err(|e| io(&parent, e))?;
    let tmp = crate::util::temp_dir_in(&parent, &format!(".{}.", d.name)).map_err(|e| io(&parent, e))?;
    let dir = tmp.path();
    let plain = d.topology.build(&d.topology_params());
    let write = |name: &str, text: &str| std::fs::write(dir.join(name), text).map_err(|e| io(&dir.join(name), e));
    write("net.nod.xml", &xml_nodes(&plain))?;
    write("net.edg.xml", &xml_edges(&plain))?;
    write("net.con.xml", &xml_connections(&plain))?;
    let out = env
        .command("netconvert")
        .current_dir(dir)
        .args([
            "-n", "net.nod.xml", "-e", "net.edg.xml", "-x", "net.con.xml", "-o", NET_FILE,
            "--no-turnarounds", "true",
            "--offset.disable-normalization", "true",
            "--roundabouts.guess", "false",
            "--junctions.corner-detail", "5",
            "--no-warnings", "true",
        ])
        .output()
        .map_err(|e| io(&env.bin("netconvert"), e))?;
    if !out.status.success() {
        let msg = String::from_utf8_lossy(&out.stderr).lines().filter(|l| !l.trim().is_empty()).take(5).collect::<Vec<_>>().join(" | ");
        return Err(NetgenError::Netconvert { domain: d.name.clone(), msg });
    }
    strip_generated_header(&dir.join(NET_FILE)).map_err(|e| io(&dir.join(NET_FILE), e))?;
    write(ROUTES_FILE, &xml_routes(d, &plain))?;
    write(CFG_FILE, &xml_sumocfg(NET_FILE, ROUTES_FILE, d.duration_s, sumo_seed(d)))?;
    let net = netxml::Net::load(&dir.join(NET_FILE)).map_err(|cause| NetgenError::Net { domain: d.name.clone(), cause })?;
    let geometry = net
        .geometry(&plain.conflict_node, &plain.path_a, &plain.path_b)
        .map_err(|cause| NetgenError::Net { domain: d.name.clone(), cause })?;
    map::draw(&net, &geometry, d, &dir.join("map.svg"), &dir.join("map.png"))
        .map_err(|msg| NetgenError::Map { domain: d.name.clone(), msg })?;
    let rec = DomainRecord {
        suite: suite.to_string(),
        domain: d.clone(),
        sumo_version: env.sumo_version(),
        generator: format!("ctsdg-sim {}", env!("CARGO_PKG_VERSION")),
        files: Files {
            net: NET_FILE.into(),
            routes: ROUTES_FILE.into(),
            sumocfg: CFG_FILE.into(),
            map_svg: "map.svg".into(),
            map_png: "map.png".into(),
        },
        geometry,
    };
    write(DOMAIN_JSON, &(serde_json::to_string_pretty(&rec).unwrap() + "\n"))?;
    crate::util::replace_dir(tmp, &final_dir).map_err(|e| io(&final_dir, e))?;
    Ok(final_dir)
}

/// A domain whose network is built and current: its name and its directory.
#[derive(Debug, Clone)]
pub struct DomainNet {
    pub domain: String,
    pub net_dir: PathBuf,
}

/// Makes sure every domain's net is built under `root` and current (rebuilt when its
/// `domain.json` records other parameters or another suite); returns them in order.
pub fn ensure_nets(env: &SumoEnv, root: &Path, suite: &crate::scenario::Suite, domains: &[&Domain]) -> Result<Vec<DomainNet>, NetgenError> {
    let mut nets = Vec::new();
    for d in domains {
        let dir = domain_dir(root, &suite.name, &d.name);
        let current = DomainRecord::load(&dir).map(|r| r.domain == **d && r.suite == suite.name).unwrap_or(false);
        if !current {
            build_domain(env, root, &suite.name, d)?;
        }
        nets.push(DomainNet { domain: d.name.clone(), net_dir: dir });
    }
    Ok(nets)
}

/// Removes netconvert's leading `<!-- generated on <date> ... -->` comment, which
/// would make two builds of the same input differ.
fn strip_generated_header(path: &Path) -> std::io::Result<()> {
    let text = std::fs::read_to_string(path)?;
    let out = match (text.find("<!--"), text.find("-->")) {
        (Some(a), Some(b)) if b > a && text[a..b].contains("generated on") => {
            let rest = text[b + 3..].trim_start_matches(['\r', '\n']);
            format!("{}{}", &text[..a], rest)
        }
        _ => text,
    };
    std::fs::write(path, out)
}
