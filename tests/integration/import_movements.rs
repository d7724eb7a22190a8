//! The importer's zones as movement pairs, on hand-made maps and tracks written here: a
//! zone lanelet reached from two upstream branches (the chosen movement decides which
//! vehicles are B, and `domain.json` names its route), pair counts within each
//! recording (two copies of one file give twice the count, and `auto:N` ranks on it),
//! every regulatory form the map reader understands, `--zone-at`, and duplicate and
//! near-parallel zones merged.
use ctsdg_sim::math::Vec2;
use ctsdg_sim::recorded::lanelet::{parse_map, sign_kind, SignKind};
use ctsdg_sim::recorded::projection::UtmProjector;
use ctsdg_sim::recorded::tracks::Frame;
use ctsdg_sim::recorded::zones::{find_zones, merged_count, select_all, Zone, ZoneSelectError};
use ctsdg_sim::recorded::Import;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_ctsdg-sim"))
}

/// A lanelet: id, centerline (metres), and extra tags.
type Lane<'a> = (i64, &'a [(f64, f64)], &'a str);

/// An OSM document of lanelets 3 m wide around the given centerlines (bounds offset
/// along the mean normal at each vertex), with (lanelet, regulatory element)
/// references `regs` and extra XML (`extra`: ways and relations of the elements).
fn osm(lanes: &[Lane], regs: &[(i64, i64)], extra: &str) -> String {
    let proj = UtmProjector::interaction();
    let (mut nodes, mut ways, mut rels) = (String::new(), String::new(), String::new());
    let mut nid = 1;
    for (id, c, tags) in lanes {
        let pts: Vec<Vec2> = c.iter().map(|p| Vec2::new(p.0, p.1)).collect();
        let n = pts.len();
        let normal = |i: usize| {
            let d = pts[(i + 1).min(n - 1)] - pts[i.saturating_sub(1)];
            let d = d / d.norm();
            Vec2::new(-d.y, d.x)
        };
        for (k, side) in [(1, 1.5), (2, -1.5)] {
            ways.push_str(&format!("<way id=\"{}\">", id * 10 + k));
            for i in 0..n {
                let p = pts[i] + normal(i) * side;
                let (lat, lon) = proj.inverse(p.x, p.y);
                nodes.push_str(&format!("<node id=\"{nid}\" lat=\"{lat:.12}\" lon=\"{lon:.12}\"/>\n"));
                ways.push_str(&format!("<nd ref=\"{nid}\"/>"));
                nid += 1;
            }
            ways.push_str("<tag k=\"type\" v=\"line_thin\"/></way>\n");
        }
        let reg: String = regs.iter().filter(|r| r.0 == *id).map(|r| format!("<member type=\"relation\" ref=\"{}\" role=\"regulatory_element\"/>", r.1)).collect();
        rels.push_str(&format!(
            "<relation id=\"{id}\"><member type=\"way\" ref=\"{}\" role=\"left\"/><member type=\"way\" ref=\"{}\" role=\"right\"/>{reg}<tag k=\"type\" v=\"lanelet\"/><tag k=\"subtype\" v=\"road\"/><tag k=\"one_way\" v=\"yes\"/>{tags}</relation>\n",
            id * 10 + 1,
            id * 10 + 2
        ));
    }
    format!("<?xml version=\"1.0\"?>\n<osm version=\"0.6\" generator=\"test\">\n{nodes}{ways}{rels}{extra}</osm>\n")
}

/// A sign way (`type=traffic_sign`, `subtype=<sign>`) with id `id`, two nodes of its own.
fn sign_way(id: i64, sign: &str) -> String {
    let proj = UtmProjector::interaction();
    let (a, b) = (proj.inverse(-5.0, -5.0), proj.inverse(-5.0, -6.0));
    format!(
        "<node id=\"{}\" lat=\"{:.12}\" lon=\"{:.12}\"/><node id=\"{}\" lat=\"{:.12}\" lon=\"{:.12}\"/><way id=\"{id}\"><nd ref=\"{}\"/><nd ref=\"{}\"/><tag k=\"type\" v=\"traffic_sign\"/><tag k=\"subtype\" v=\"{sign}\"/></way>\n",
        id * 10 + 1, a.0, a.1, id * 10 + 2, b.0, b.1, id * 10 + 1, id * 10 + 2
    )
}

/// Frames at `v` m/s along a polyline, 10 Hz, from t = 0; `stop` = (point index, s):
/// stands still that long at that vertex.
fn drive(pts: &[(f64, f64)], v: f64, stop: Option<(usize, f64)>) -> Vec<Frame> {
    let mut out: Vec<Frame> = Vec::new();
    let mut push = |pos: Vec2, vel: Vec2, psi: f64| {
        let t = out.len() as f64 * 0.1;
        out.push(Frame { frame_id: out.len() as u64 + 1, t_s: t, pos, vel, psi_rad: psi });
    };
    for (i, w) in pts.windows(2).enumerate() {
        let (a, b) = (Vec2::new(w[0].0, w[0].1), Vec2::new(w[1].0, w[1].1));
        let dir = (b - a) / (b - a).norm();
        let psi = dir.y.atan2(dir.x);
        if let Some((k, s)) = stop {
            if k == i {
                for _ in 0..(s * 10.0).round() as usize {
                    push(a, Vec2::zeros(), psi);
                }
            }
        }
        let n = ((b - a).norm() / (v * 0.1)).round() as usize;
        for k in 0..n {
            push(a + (b - a) * (k as f64 / n as f64), dir * v, psi);
        }
    }
    out
}

fn tracks_csv(tracks: &[(u64, f64, Vec<Frame>)]) -> String {
    let mut s = String::from("track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n");
    let mut rows: Vec<(u64, u64, String)> = Vec::new();
    for (id, t0, frames) in tracks {
        // Frames on the 10 Hz grid: the start rounded to it, then one step each.
        let k0 = (t0 * 10.0).round() as u64;
        for (i, f) in frames.iter().enumerate() {
            let k = k0 + i as u64;
            rows.push((*id, k, format!("{id},{k},{},car,{:.3},{:.3},{:.3},{:.3},{:.4},4.5,1.8\n", k * 100, f.pos.x, f.pos.y, f.vel.x, f.vel.y, f.psi_rad)));
        }
    }
    rows.sort_by(|a, b| (a.1, a.0).cmp(&(b.1, b.0)));
    for r in rows {
        s += &r.2;
    }
    s
}

/// Lanelet 12 eastbound (x -50..50, y 0), reached from two branches: 11 from the west
/// (x -100..-50) and 21 from the south-west (45 deg); lanelet 30 northbound at x = 0
/// crosses it and yields (a right-of-way element with a US stop sign, usR1-1); lanelet
/// 40 southbound at x = 25 crosses it too, and no vehicle drives it. Zones: Z01 = 30 x
/// 12, Z02 = 12 x 40, Z03 = the merge of 11 and 21 into 12 (at (-50, 0)).
fn branches_map() -> String {
    let lanes: [Lane; 5] = [
        (11, &[(-100.0, 0.0), (-50.0, 0.0)], ""),
        (21, &[(-85.0, -35.0), (-50.0, 0.0)], ""),
        (12, &[(-50.0, 0.0), (0.0, 0.0), (50.0, 0.0)], ""),
        (30, &[(0.0, -50.0), (0.0, 50.0)], ""),
        (40, &[(25.0, 50.0), (25.0, -50.0)], ""),
    ];
    let extra = sign_way(7001, "usR1-1")
        + "<relation id=\"9001\"><member type=\"relation\" ref=\"12\" role=\"right_of_way\"/><member type=\"relation\" ref=\"30\" role=\"yield\"/><member type=\"way\" ref=\"7001\" role=\"refers\"/><tag k=\"type\" v=\"regulatory_element\"/><tag k=\"subtype\" v=\"right_of_way\"/></relation>\n";
    osm(&lanes, &[(30, 9001), (12, 9001)], &extra)
}

/// Eight pairs on the branches map, 20 s apart: northbound car i (id 1 + i, on 30)
/// from 10 + 20 i s, and an eastbound car (id 101 + i) reaching the crossing `dt` after
/// it: from branch 11 for even i, from branch 21 for odd i. Then three northbound cars
/// alone: 50 and 51 stop for 3 s 10 m before the crossing, 52 stops 45 m before it (too
/// far to count as a stop before the conflict point).
fn branches_tracks() -> Vec<(u64, f64, Vec<Frame>)> {
    let ns = drive(&[(0.0, -48.0), (0.0, 48.0)], 10.0, None);
    let west = drive(&[(-98.0, 0.0), (98.0, 0.0)], 10.0, None);
    let sw = drive(&[(-84.0, -34.0), (-50.0, 0.0), (98.0, 0.0)], 10.0, None);
    let at = |fr: &[Frame], p: Vec2| fr.iter().min_by(|a, b| (a.pos - p).norm().total_cmp(&(b.pos - p).norm())).unwrap().t_s;
    let (ta, tw, ts) = (at(&ns, Vec2::zeros()), at(&west, Vec2::zeros()), at(&sw, Vec2::zeros()));
    let dts = [1.0, 1.0, -1.0, -1.0, 1.5, 1.5, -1.5, -1.5];
    let mut out = Vec::new();
    for (i, dt) in dts.iter().enumerate() {
        let base = 10.0 + 20.0 * i as f64;
        out.push((1 + i as u64, base, ns.clone()));
        let (b, tb) = if i % 2 == 0 { (&west, tw) } else { (&sw, ts) };
        out.push((101 + i as u64, base + ta + dt - tb, b.clone()));
    }
    out.push((50, 200.0, drive(&[(0.0, -48.0), (0.0, -10.0), (0.0, 48.0)], 10.0, Some((1, 3.0)))));
    out.push((51, 230.0, drive(&[(0.0, -48.0), (0.0, -10.0), (0.0, 48.0)], 10.0, Some((1, 3.0)))));
    out.push((52, 260.0, drive(&[(0.0, -48.0), (0.0, -45.0), (0.0, 48.0)], 10.0, Some((1, 3.0)))));
    out
}

fn write_scene(dir: &Path, tracks: &[(u64, f64, Vec<Frame>)], file: &str) -> (PathBuf, PathBuf) {
    let map = dir.join("branches.osm");
    std::fs::write(&map, branches_map()).unwrap();
    let tf = dir.join(file);
    std::fs::write(&tf, tracks_csv(tracks)).unwrap();
    (map, tf)
}

fn rows<'z>(zones: &'z [Zone], id: &str) -> Vec<&'z Zone> {
    zones.iter().filter(|z| z.id == id).collect()
}

fn import(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(bin()).args(["import", "interaction"]).args(args).output().unwrap()
}

#[test]
fn the_chosen_movement_decides_which_vehicles_are_observed() {
    use ctsdg_sim::dataset::read_domain;
    let dir = tempfile::tempdir().unwrap();
    let (map, tf) = write_scene(dir.path(), &branches_tracks(), "vehicle_tracks_001.csv");
    let imp = Import::load(std::slice::from_ref(&tf), &map).unwrap();
    let zones = imp.zones();
    let z1 = rows(&zones, "Z01");
    // Zone 30 x 12: one movement on A, one per branch on B (4 cars each; tie: by
    // route), and the set of both (B*: all 8, on the first one's route).
    assert_eq!(
        z1.iter().map(|z| (z.movement.as_str(), z.route_a.clone(), z.route_b.clone())).collect::<Vec<_>>(),
        vec![("A1B1", vec![30], vec![11, 12]), ("A1B2", vec![30], vec![21, 12]), ("A1B*", vec![30], vec![11, 12])],
        "{z1:#?}"
    );
    for z in &z1 {
        assert_eq!((z.lanelet_a, z.lanelet_b, z.rule.as_str()), (30, 12, "stop"));
        let (tracks_b, pairs) = if z.movement == "A1B*" { (8, 8) } else { (4, 4) };
        assert_eq!((z.tracks_a, z.tracks_b, z.lanelet_tracks_b, z.pairs_5s), (11, tracks_b, 8, pairs), "{z:#?}");
        // 50 and 51 stop 10 m before the point; 52 stops 45 m before it (> 30 m).
        assert_eq!(z.stopped_a, 2);
        assert!((z.stop_share_a.unwrap() - 2.0 / 11.0).abs() < 1e-12);
    }
    // Lanelet 40: nobody drives it; the zone is listed with no movement on B.
    assert_eq!(rows(&zones, "Z02").iter().map(|z| z.movement.as_str()).collect::<Vec<_>>(), vec!["A1B-", "A2B-", "A*B-"]);
    // A set is never ranked: auto:N takes single movements only.
    let ranks = ctsdg_sim::recorded::zones::busy_ranks(&zones);
    assert!(zones.iter().zip(&ranks).all(|(z, r)| r.is_none() == z.movement.contains('*')), "{ranks:?}");
    let out = dir.path().join("data");
    let run = |zone: &str, name: &str| import(&["--tracks".as_ref(), tf.as_os_str(), "--map".as_ref(), map.as_os_str(), "--out".as_ref(), out.as_os_str(), "--zone".as_ref(), zone.as_ref(), "--name".as_ref(), name.as_ref()]);
    let west: Vec<String> = [101, 103, 105, 107].iter().map(|i| format!("vehicle_tracks_001:{i}")).collect();
    let south_west: Vec<String> = [102, 104, 106, 108].iter().map(|i| format!("vehicle_tracks_001:{i}")).collect();
    let mut got = Vec::new();
    for (zone, dir_name, route, first, want) in [("Z01:A1B1", "rec-Z01-A1B1", vec![11, 12], 11, &west), ("Z01:A1B2", "rec-Z01-A1B2", vec![21, 12], 21, &south_west)] {
        let o = run(zone, "rec");
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
        let samples = read_domain(&out.join(dir_name)).unwrap();
        // Each branch's four pairs, and only its cars as B.
        assert_eq!(samples.len(), 4, "{stdout}");
        assert!(samples.iter().all(|s| want.contains(&s.veh_b)), "{zone}: {:?}", samples.iter().map(|s| &s.veh_b).collect::<Vec<_>>());
        let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join(dir_name).join("domain.json")).unwrap()).unwrap();
        assert_eq!(rec["path_b"]["route"], serde_json::json!(route));
        assert_eq!(rec["path_b"]["route_vehicles"], 4);
        assert_eq!(rec["path_b"]["lanelets"][0], first);
        assert_eq!(rec["path_a"]["route"], serde_json::json!([30]));
        assert_eq!(rec["path_a"]["route_vehicles"], 11);
        assert_eq!(rec["zone"]["rule"], "stop");
        assert_eq!(rec["zone"]["stopped_a"], 2);
        got.push(samples.iter().map(|s| (s.veh_a.clone(), s.veh_b.clone(), s.label)).collect::<Vec<_>>());
    }
    // The movement set: every car on lanelet 12 is B, whichever branch it came from
    // (the path follows branch 11, the first by route; branch 21's cars are on it from
    // lanelet 12 on, 50 m before the point: early enough at 2 s). The same 8 pairs as
    // the two movements' domains together.
    let o = run("Z01:A1B*", "rec");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let samples = read_domain(&out.join("rec-Z01-A1Ball")).unwrap();
    let mut both: Vec<_> = got.concat().into_iter().map(|(a, b, l)| (a, b, l.class())).collect();
    both.sort();
    let mut all: Vec<_> = samples.iter().map(|s| (s.veh_a.clone(), s.veh_b.clone(), s.label.class())).collect();
    all.sort();
    assert_eq!(all, both);
    let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("rec-Z01-A1Ball").join("domain.json")).unwrap()).unwrap();
    assert_eq!((rec["zone"]["movement"].as_str(), rec["path_b"]["route_vehicles"].as_u64()), (Some("A1B*"), Some(8)));
    assert_eq!(rec["path_b"]["route"], serde_json::json!([11, 12]));
    // `*` on a side with one movement is that movement.
    let o = run("Z01:A*B2", "star");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = read_domain(&out.join("star-Z01-A1B2")).unwrap();
    assert_eq!(s.iter().map(|s| (s.veh_a.clone(), s.veh_b.clone(), s.label)).collect::<Vec<_>>(), got[1]);
    // By the lanelet pair (either order) and movement: the same domain.
    let o = run("12/30:A1B2", "pair");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = read_domain(&out.join("pair-Z01-A1B2")).unwrap();
    assert_eq!(s.iter().map(|s| (s.veh_a.clone(), s.veh_b.clone(), s.label)).collect::<Vec<_>>(), got[1]);
    // The zone alone: its busiest movement pair (tie: the first), named by the zone.
    let o = run("Z01", "bare");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("bare-Z01/domain.json")).unwrap()).unwrap();
    assert_eq!(rec["zone"]["movement"], "A1B1");
    // An unknown movement pair, and a movement no vehicle drives: one error, nothing written.
    for (zone, want) in [("Z01:A1B3", "zone Z01 has no movement pair A1B3 (its movement pairs: A1B1, A1B2, A1B*)"), ("Z02", "zone Z02 A1B-: no vehicle drives lanelet 40 (path B)"), ("12/99", "no zone of lanelets 12 and 99")] {
        let out2 = dir.path().join("bad");
        let o = import(&["--tracks".as_ref(), tf.as_os_str(), "--map".as_ref(), map.as_os_str(), "--out".as_ref(), out2.as_os_str(), "--zone".as_ref(), zone.as_ref()]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && stderr.contains(want) && stderr.contains("branches.osm"), "{zone}: {stderr}");
        assert!(!out2.exists());
    }
}

#[test]
fn pairs_are_counted_within_each_recording() {
    let dir = tempfile::tempdir().unwrap();
    let tracks = branches_tracks();
    let (map, tf) = write_scene(dir.path(), &tracks, "vehicle_tracks_001.csv");
    let pairs = |files: &[PathBuf]| -> Vec<(String, String, usize)> {
        let imp = Import::load(files, &map).unwrap();
        imp.zones().iter().map(|z| (z.id.clone(), z.movement.clone(), z.pairs_5s)).collect()
    };
    let one = pairs(std::slice::from_ref(&tf));
    assert_eq!(one.iter().filter(|z| z.0 == "Z01").map(|z| z.2).collect::<Vec<_>>(), vec![4, 4, 8]);
    // A copy under another name, and copies under the same name in two directories:
    // twice the count (across recordings every car would meet its copy: four times).
    let copy = dir.path().join("vehicle_tracks_002.csv");
    std::fs::copy(&tf, &copy).unwrap();
    let (d1, d2) = (dir.path().join("d1"), dir.path().join("d2"));
    for d in [&d1, &d2] {
        std::fs::create_dir(d).unwrap();
        std::fs::copy(&tf, d.join("vehicle_tracks_001.csv")).unwrap();
    }
    let twice: Vec<(String, String, usize)> = one.iter().map(|z| (z.0.clone(), z.1.clone(), 2 * z.2)).collect();
    assert_eq!(pairs(&[tf.clone(), copy.clone()]), twice);
    assert_eq!(pairs(&[d1.clone(), d2.clone()]), twice);
    // The replay keeps the two same-named recordings apart as well: twice the samples.
    let out = dir.path().join("data");
    let run = |t: &[&Path], name: &str| {
        let mut args: Vec<&std::ffi::OsStr> = vec!["--tracks".as_ref()];
        args.extend(t.iter().map(|p| p.as_os_str()));
        args.extend(["--map".as_ref(), map.as_os_str(), "--out".as_ref(), out.as_os_str(), "--zone".as_ref(), "Z01:A1B1".as_ref(), "--name".as_ref(), name.as_ref()]);
        let o = import(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        ctsdg_sim::dataset::read_domain(&out.join(format!("{name}-Z01-A1B1"))).unwrap().len()
    };
    let n = run(&[&tf], "one");
    assert_eq!(n, 4);
    assert_eq!(run(&[&d1, &d2], "two"), 2 * n);

    // auto:N ranks on the counts within recordings: the northbound cars in one file and
    // the eastbound ones in another meet only across files (no pair), while one pair at
    // the merge (a branch-21 car 1 s after a branch-11 car) is real.
    let (north, east): (Vec<_>, Vec<_>) = tracks.iter().filter(|t| t.0 < 50 || t.0 > 100).cloned().partition(|t| t.0 < 50);
    let (g1, g2) = (dir.path().join("g").join("vehicle_tracks_010.csv"), dir.path().join("g").join("vehicle_tracks_011.csv"));
    std::fs::create_dir(dir.path().join("g")).unwrap();
    let merge_pair = vec![(201, 300.0, drive(&[(-98.0, 0.0), (98.0, 0.0)], 10.0, None)), (202, 301.0, drive(&[(-84.0, -34.0), (-50.0, 0.0), (98.0, 0.0)], 10.0, None))];
    std::fs::write(&g1, tracks_csv(&[north, merge_pair].concat())).unwrap();
    std::fs::write(&g2, tracks_csv(&east)).unwrap();
    let imp = Import::load(&[g1, g2], &map).unwrap();
    let zones = imp.zones();
    assert!(rows(&zones, "Z01").iter().all(|z| z.pairs_5s == 0), "{zones:#?}");
    assert_eq!(rows(&zones, "Z03").iter().map(|z| z.pairs_5s).sum::<usize>(), 1);
    let picked = select_all(&zones, &["auto:1".into()], None, "branches.osm").unwrap();
    assert_eq!(picked.iter().map(|c| (c.zone.id.as_str(), c.label.as_str())).collect::<Vec<_>>(), vec![("Z03", "Z03")]);
}

#[test]
fn zone_at_picks_the_nearest_zone_and_errors_when_far() {
    let dir = tempfile::tempdir().unwrap();
    let (map, tf) = write_scene(dir.path(), &branches_tracks(), "vehicle_tracks_001.csv");
    let imp = Import::load(std::slice::from_ref(&tf), &map).unwrap();
    let zones = imp.zones();
    let at = |p: &str| select_all(&zones, &[], Some(p), "branches.osm");
    let one = |p: &str| at(p).unwrap().into_iter().map(|c| (c.zone.id.clone(), c.zone.movement.clone(), c.label)).collect::<Vec<_>>();
    assert_eq!(one("1,-1"), vec![("Z01".to_string(), "A1B1".to_string(), "Z01".to_string())]);
    assert_eq!(one("1,-1:A1B2"), vec![("Z01".to_string(), "A1B2".to_string(), "Z01-A1B2".to_string())]);
    // (-45, 0) lies 5 m from the merge at (-50, 0) and 45 m from the crossing: the merge.
    assert_eq!(one("-45,0")[0].0, "Z03");
    // Nearest is the crossing with lanelet 40, which no vehicle drives.
    assert!(matches!(at("24,1").unwrap_err(), ZoneSelectError::NotDriven { lanelet: 40, .. }));
    let e = at("200,0").unwrap_err();
    assert!(matches!(e, ZoneSelectError::Far { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("--zone-at \"200,0\"") && msg.contains("Z02") && msg.contains("175.0 m away") && msg.contains("more than 10 m"), "{msg}");
    assert!(matches!(at("1;2").unwrap_err(), ZoneSelectError::Malformed { .. }));
    // On the command line, a negative coordinate; and the far point: nothing written.
    let out = dir.path().join("data");
    let o = import(&["--tracks".as_ref(), tf.as_os_str(), "--map".as_ref(), map.as_os_str(), "--out".as_ref(), out.as_os_str(), "--zone-at".as_ref(), "-45,0.5".as_ref(), "--name".as_ref(), "at".as_ref()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("at-Z03").join("domain.json").exists());
    let out2 = dir.path().join("far");
    let o = import(&["--tracks".as_ref(), tf.as_os_str(), "--map".as_ref(), map.as_os_str(), "--out".as_ref(), out2.as_os_str(), "--zone-at".as_ref(), "-300,0".as_ref()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("m away, more than 10 m"), "{stderr}");
    assert!(!out2.exists());
}

#[test]
fn every_regulatory_form_is_read() {
    // Sign types, as German, US and Chinese maps carry them.
    for (s, k) in [("de206", Some(SignKind::Stop)), ("usR1-1", Some(SignKind::Stop)), ("de205", Some(SignKind::Yield)), ("usR1-2", Some(SignKind::Yield)), ("usR1-3P", Some(SignKind::AllWay)), ("all_way_stop", Some(SignKind::AllWay)), ("停车让行", Some(SignKind::Stop)), ("减速让行", Some(SignKind::Yield)), ("usR4-7", None), ("usR1-10", None), ("25mph", None)] {
        assert_eq!(sign_kind(s), k, "{s}");
    }
    // Lanelet 1 eastbound, 2 northbound crossing it at (0, 0), 3 leading into 2.
    let lanes: [Lane; 3] = [(1, &[(-50.0, 0.0), (50.0, 0.0)], ""), (2, &[(0.0, -50.0), (0.0, 50.0)], ""), (3, &[(0.0, -100.0), (0.0, -50.0)], "")];
    let row = |rw: &[i64], yl: &[i64], signs: &[&str]| {
        let mut x: String = signs.iter().enumerate().map(|(i, s)| sign_way(7000 + i as i64, s)).collect();
        let m: String = rw.iter().map(|l| format!("<member type=\"relation\" ref=\"{l}\" role=\"right_of_way\"/>")).chain(yl.iter().map(|l| format!("<member type=\"relation\" ref=\"{l}\" role=\"yield\"/>"))).chain((0..signs.len()).map(|i| format!("<member type=\"way\" ref=\"{}\" role=\"refers\"/>", 7000 + i))).collect();
        x += &format!("<relation id=\"9001\">{m}<tag k=\"type\" v=\"regulatory_element\"/><tag k=\"subtype\" v=\"right_of_way\"/></relation>\n");
        x
    };
    // Sign rules: (element id, subtype, signs, lanelets referencing it, yield members, own sign_type).
    let signed = |rules: &[(i64, &str, &[&str], &[i64], &[i64], Option<&str>)]| {
        let mut x = String::new();
        let mut regs = Vec::new();
        for (k, (id, sub, signs, on, yl, st)) in rules.iter().enumerate() {
            let base = 7100 + 10 * k as i64;
            x += &signs.iter().enumerate().map(|(i, s)| sign_way(base + i as i64, s)).collect::<String>();
            let m: String = yl.iter().map(|l| format!("<member type=\"relation\" ref=\"{l}\" role=\"yield\"/>")).chain((0..signs.len()).map(|i| format!("<member type=\"way\" ref=\"{}\" role=\"refers\"/>", base + i as i64))).collect();
            let tag = st.map_or(String::new(), |s| format!("<tag k=\"sign_type\" v=\"{s}\"/>"));
            x += &format!("<relation id=\"{id}\">{m}{tag}<tag k=\"type\" v=\"regulatory_element\"/><tag k=\"subtype\" v=\"{sub}\"/></relation>\n");
            regs.extend(on.iter().map(|l| (*l, *id)));
        }
        (x, regs)
    };
    let cases: Vec<(&str, String, Vec<(i64, i64)>, &str, i64)> = vec![
        ("right_of_way, de205", row(&[1], &[2], &["de205"]), vec![(1, 9001), (2, 9001)], "yield", 2),
        ("right_of_way, de206", row(&[1], &[2], &["de206"]), vec![], "stop", 2),
        ("right_of_way, usR1-1 (as on DR_USA_Roundabout_FT)", row(&[1], &[2], &["usR1-1"]), vec![], "stop", 2),
        ("right_of_way, usR1-2", row(&[1], &[2], &["usR1-2"]), vec![], "yield", 2),
        ("right_of_way, no sign", row(&[1], &[2], &[]), vec![], "yield", 2),
        ("right_of_way on the lanelet upstream", row(&[1], &[3], &["usR1-1"]), vec![], "stop", 2),
        ("right_of_way the other way", row(&[2], &[1], &["usR1-2"]), vec![], "yield", 1),
        ("right_of_way, all yield, stop + all-way plaque", row(&[], &[1, 2], &["usR1-1", "usR1-3P"]), vec![], "all_way_stop", 1),
        ("right_of_way, Chinese stop sign", row(&[1], &[2], &["停车让行"]), vec![], "stop", 2),
    ];
    let sign_cases: Vec<(&str, (String, Vec<(i64, i64)>), &str, i64)> = vec![
        ("traffic_sign usR1-1 on 2", signed(&[(9101, "traffic_sign", &["usR1-1"], &[2], &[], None)]), "stop", 2),
        ("traffic_sign de205 on the lanelet before 2", signed(&[(9101, "traffic_sign", &["de205"], &[3], &[], None)]), "yield", 2),
        ("traffic_sign de206 on 1", signed(&[(9101, "traffic_sign", &["de206"], &[1], &[], None)]), "stop", 1),
        ("traffic_sign sign_type tag", signed(&[(9101, "traffic_sign", &[], &[2], &[], Some("stop"))]), "stop", 2),
        ("traffic_sign stop on both", signed(&[(9101, "traffic_sign", &["usR1-1"], &[1], &[], None), (9102, "traffic_sign", &["usR1-1"], &[2], &[], None)]), "all_way_stop", 1),
        ("traffic_sign stop + all-way plaque", signed(&[(9101, "traffic_sign", &["usR1-1", "usR1-3P"], &[2], &[], None)]), "all_way_stop", 1),
        ("all_way_stop element", signed(&[(9101, "all_way_stop", &["usR1-1"], &[], &[1, 2], None)]), "all_way_stop", 1),
        ("traffic_sign Chinese yield", signed(&[(9101, "traffic_sign", &["减速让行"], &[2], &[], None)]), "yield", 2),
        ("traffic_sign keep right (no priority)", signed(&[(9101, "traffic_sign", &["usR4-7"], &[2], &[], None)]), "none", 1),
    ];
    let all = cases.into_iter().map(|(n, x, r, rule, a)| (n, x, r, rule, a)).chain(sign_cases.into_iter().map(|(n, (x, r), rule, a)| (n, x, r, rule, a)));
    for (name, extra, regs, rule, a) in all {
        let map = parse_map(Path::new("signs.osm"), &osm(&lanes, &regs, &extra), &UtmProjector::interaction()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let zones = find_zones(&map, &[], &[]);
        assert_eq!(zones.len(), 1, "{name}: {zones:#?}");
        assert_eq!((zones[0].rule.as_str(), zones[0].lanelet_a), (rule, a), "{name}: {}", zones[0].rule_source);
    }
}

#[test]
fn duplicate_and_near_parallel_zones_are_merged() {
    // Lanelet 2 is lanelet 1 drawn again 0.3 deg off (they cross at (0, 0)); 3 crosses
    // both there. 5 runs east at y = 200 and 4 zigzags across it twice, 13 m apart.
    let lanes: [Lane; 5] = [
        (1, &[(-50.0, 0.0), (50.0, 0.0)], ""),
        (2, &[(-50.0, -0.26), (50.0, 0.26)], ""),
        (3, &[(0.0, -50.0), (0.0, 50.0)], ""),
        (4, &[(-20.0, 180.0), (0.0, 210.0), (20.0, 180.0)], ""),
        (5, &[(-50.0, 200.0), (50.0, 200.0)], ""),
    ];
    let map = parse_map(Path::new("dup.osm"), &osm(&lanes, &[], ""), &UtmProjector::interaction()).unwrap();
    let tracks = [(1, 0.0, drive(&[(-48.0, 0.0), (48.0, 0.0)], 10.0, None)), (2, 0.5, drive(&[(0.0, -48.0), (0.0, 48.0)], 10.0, None))];
    let tf = tempfile::tempdir().unwrap();
    let file = tf.path().join("vehicle_tracks_000.csv");
    std::fs::write(&file, tracks_csv(&tracks)).unwrap();
    let mp = tf.path().join("dup.osm");
    std::fs::write(&mp, osm(&lanes, &[], "")).unwrap();
    let imp = Import::load(&[file], &mp).unwrap();
    assert_eq!(imp.matched[0].sequence, vec![1]);
    for zones in [find_zones(&map, &[], &[]), imp.zones()] {
        let pairs: Vec<(String, i64, i64)> = zones.iter().map(|z| (z.id.clone(), z.lanelet_a.min(z.lanelet_b), z.lanelet_a.max(z.lanelet_b))).collect();
        // No zone of 1 and 2; one of (1 or 2) and 3; one of 4 and 5.
        assert_eq!(pairs.len(), 2, "{zones:#?}");
        assert_eq!(pairs[1], ("Z02".to_string(), 4, 5));
        assert_eq!(zones[1].merged.len(), 1);
        assert!(zones[1].merged[0].contains("crossing 4/5") && zones[1].merged[0].contains("the same lanelet pair"), "{:?}", zones[1].merged);
        assert!(zones[0].merged.len() == 1 && zones[0].merged[0].contains("near-parallel"), "{:?}", zones[0].merged);
        assert_eq!(merged_count(&zones), 2);
    }
    // With traffic the kept one is the lanelet the cars drive (1, not 2), with its pair.
    let zones = imp.zones();
    assert_eq!((zones[0].lanelet_a.min(zones[0].lanelet_b), zones[0].pairs_5s), (1, 1), "{zones:#?}");
    assert!(zones[0].merged[0].contains("crossing 2/3"), "{:?}", zones[0].merged);
}
