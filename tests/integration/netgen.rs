//! Built networks implement their scenario: measured independently from each
//! `.net.xml` (intersect angle, speed limits, link states), they run cleanly in plain
//! `sumo`, and the same suite builds to byte-identical files.
use crate::common;
use ctsdg_sim::netgen::DomainRecord;
use std::path::Path;

/// Heading (deg) of an edge where it reaches its end junction, read straight from the XML.
fn edge_heading(doc: &roxmltree::Document, edge: &str) -> f64 {
    let e = doc.descendants().find(|n| n.has_tag_name("edge") && n.attribute("id") == Some(edge)).unwrap();
    let pts: Vec<(f64, f64)> = match e.attribute("shape") {
        Some(s) => s.split(' ').map(|p| { let (x, y) = p.split_once(',').unwrap(); (x.parse().unwrap(), y.parse().unwrap()) }).collect(),
        None => {
            let j = |id: &str| {
                let n = doc.descendants().find(|n| n.has_tag_name("junction") && n.attribute("id") == Some(id)).unwrap();
                (n.attribute("x").unwrap().parse::<f64>().unwrap(), n.attribute("y").unwrap().parse::<f64>().unwrap())
            };
            vec![j(e.attribute("from").unwrap()), j(e.attribute("to").unwrap())]
        }
    };
    let (a, b) = (pts[pts.len() - 2], pts[pts.len() - 1]);
    (b.1 - a.1).atan2(b.0 - a.0).to_degrees()
}

fn check_domain(dir: &Path) {
    let rec = DomainRecord::load(dir).unwrap();
    let d = &rec.domain;
    let text = std::fs::read_to_string(dir.join("net.net.xml")).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let node = &rec.geometry.conflict_node;
    let incoming = |edges: &[String]| -> (String, String) {
        let i = edges
            .iter()
            .position(|e| doc.descendants().any(|n| n.has_tag_name("edge") && n.attribute("id") == Some(e) && n.attribute("to") == Some(node)))
            .unwrap_or_else(|| panic!("{}: no path edge into {node}", d.name));
        (edges[i].clone(), edges[i + 1].clone())
    };
    let (a_in, a_next) = incoming(&rec.geometry.path_a.edges);
    let (b_in, b_next) = incoming(&rec.geometry.path_b.edges);
    let (ha, hb) = (edge_heading(&doc, &a_in), edge_heading(&doc, &b_in));
    let mut diff = (ha - hb).abs() % 360.0;
    if diff > 180.0 {
        diff = 360.0 - diff;
    }
    assert!((diff - d.intersect_angle_deg).abs() <= 3.0, "{}: measured angle {diff:.1}, scenario {}", d.name, d.intersect_angle_deg);
    // Speed limit on every lane of both paths' edges.
    for e in rec.geometry.path_a.edges.iter().chain(&rec.geometry.path_b.edges) {
        for l in doc.descendants().filter(|n| n.has_tag_name("lane") && n.attribute("id").is_some_and(|id| id.starts_with(&format!("{e}_")))) {
            let v: f64 = l.attribute("speed").unwrap().parse().unwrap();
            assert!((v - d.speed_limit_mps).abs() < 0.01, "{}: lane {:?} speed {v}, want {}", d.name, l.attribute("id"), d.speed_limit_mps);
        }
    }
    // Link states implementing the rule.
    let state = |from: &str, to: &str| -> char {
        doc.descendants()
            .find(|n| n.has_tag_name("connection") && n.attribute("from") == Some(from) && n.attribute("to") == Some(to))
            .and_then(|n| n.attribute("state"))
            .and_then(|s| s.chars().next())
            .unwrap_or_else(|| panic!("{}: no connection {from} -> {to}", d.name))
    };
    let want = d.rule.minor_link_state();
    assert_eq!(state(&a_in, &a_next), want, "{}: link state of path A", d.name);
    let want_b = if d.rule.equal_priority() { want } else { 'M' };
    assert_eq!(state(&b_in, &b_next), want_b, "{}: link state of path B", d.name);
}

#[test]
fn paper_and_sweep_geometry_speed_and_rules_match_the_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    for f in ["paper.toml", "sweep-angle.toml", "sweep-rule.toml"] {
        let (_, dirs) = common::build_suite(&common::scenario(f), tmp.path());
        for d in dirs {
            check_domain(&d);
        }
    }
}

/// Runs a built domain in plain `sumo` for its whole duration and returns the output.
fn run_plain_sumo(dir: &Path) -> String {
    let out = common::env()
        .command("sumo")
        .args(["-c", "sim.sumocfg", "--duration-log.statistics", "true"])
        .current_dir(dir)
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{}: sumo failed:\n{text}", dir.display());
    text
}

#[test]
fn paper_and_sweeps_run_in_plain_sumo_without_errors_collisions_or_teleports() {
    let tmp = tempfile::tempdir().unwrap();
    let mut members = 0;
    for f in ["paper.toml", "sweep-angle.toml", "sweep-speed.toml"] {
        let (suite, dirs) = common::build_suite(&common::scenario(f), tmp.path());
        if f != "paper.toml" {
            assert!(dirs.len() >= 6, "{f}: {} members", dirs.len());
            members += dirs.len();
        }
        for (d, dir) in suite.domains.iter().zip(&dirs) {
            let text = run_plain_sumo(dir);
            let lower = text.to_lowercase();
            for bad in ["error", "collision", "teleport"] {
                assert!(!lower.contains(bad), "{}: sumo reported '{bad}':\n{text}", d.name);
            }
            // The run really simulated traffic for the domain's duration.
            let inserted: usize = text
                .lines()
                .find_map(|l| l.trim().strip_prefix("Inserted: "))
                .and_then(|s| s.split_whitespace().next())
                .and_then(|s| s.parse().ok())
                .unwrap_or(0);
            let expected = d.demand.veh_per_hour * d.duration_s / 3600.0;
            assert!(inserted as f64 > 0.5 * expected, "{}: only {inserted} vehicles inserted (expected about {expected:.0} per approach)", d.name);
        }
    }
    assert!(members >= 12);
}

#[test]
fn building_the_same_suite_twice_gives_identical_files() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    common::build_suite(&common::scenario("paper.toml"), a.path());
    common::build_suite(&common::scenario("paper.toml"), b.path());
    let (ta, tb) = (common::tree(a.path()), common::tree(b.path()));
    assert!(ta.len() >= 4 * 9, "{} files", ta.len());
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs between two builds");
    }
}

#[test]
fn domain_json_records_paths_conflict_point_and_map() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, dirs) = common::build_suite(&common::scenario("paper.toml"), tmp.path());
    for dir in dirs {
        let rec = DomainRecord::load(&dir).unwrap();
        let g = &rec.geometry;
        // On path A; on path B too, or (merging paths) where A comes within MEET_M of it.
        let tol_b = if g.merging { ctsdg_sim::netgen::netxml::MEET_M + 0.01 } else { 0.05 };
        for (p, tol) in [(&g.path_a, 0.05), (&g.path_b, tol_b)] {
            assert!(p.polyline.len() >= 2);
            // The conflict point lies on each path at the recorded arc length.
            let pts = p.points();
            let c = ctsdg_sim::math::Vec2::new(g.conflict_x_m, g.conflict_y_m);
            let dmin = pts.windows(2).map(|w| seg_dist(c, w[0], w[1])).fold(f64::MAX, f64::min);
            assert!(dmin < tol, "{}: conflict point {dmin} m off path", rec.domain.name);
            assert!(p.conflict_s_m > 0.5 * rec.domain.path_length_m.min(60.0));
        }
        assert!(rec.sumo_version.starts_with("1."), "{}", rec.sumo_version);
        let png = std::fs::read(dir.join("map.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.join("map.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("polyline"));
    }
}

fn seg_dist(p: ctsdg_sim::math::Vec2, a: ctsdg_sim::math::Vec2, b: ctsdg_sim::math::Vec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (a + t * ab - p).norm()
}
