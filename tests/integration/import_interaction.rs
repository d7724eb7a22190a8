//! Import of recorded traffic: INTERACTION tracks and lanelet2 maps on the
//! official small test scenario (`../shared/fixtures/interaction`), the projection
//! against a second formulation and the fixture's own metric coordinates, map matching
//! under noise and brief departures, conflict zones and rules on a hand-made
//! crossing/merge map, and the errors bad input gets.
use ctsdg_sim::math::Vec2;
use ctsdg_sim::recorded::lanelet::{parse_map, read_map};
use ctsdg_sim::recorded::matching::{MatchConfig, Matcher};
use ctsdg_sim::recorded::projection::{krueger, snyder, UtmProjector};
use ctsdg_sim::recorded::tracks::{parse_tracks, read_tracks, Frame, Track};
use ctsdg_sim::recorded::zones::{find_zones, ZoneKind};
use ctsdg_sim::recorded::{Import, ImportError};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::Command;

pub(crate) fn fixtures() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/fixtures/interaction");
    if p.exists() { p } else { PathBuf::from("/work/shared/fixtures/interaction") }
}

pub(crate) fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_ctsdg-sim"))
}

#[test]
fn krueger_and_snyder_agree_within_a_millimetre_near_the_central_meridian() {
    // Zone 31 (central meridian 3 E) from lon 0 (INTERACTION's origin, 3 deg west of it)
    // to 6 E, lat -60..60: the two independent series agree to < 1 mm.
    let mut worst: f64 = 0.0;
    for i in 0..=24 {
        for j in 0..=12 {
            let (lat, lon) = (-60.0 + 5.0 * i as f64, 0.5 * j as f64);
            let (xk, yk) = krueger(lat, lon, 3.0);
            let (xs, ys) = snyder(lat, lon, 3.0);
            worst = worst.max((xk - xs).abs()).max((yk - ys).abs());
        }
    }
    eprintln!("largest Krueger - Snyder difference: {:.3e} m", worst);
    assert!(worst < 1e-3, "{worst}");
    // Where INTERACTION's maps lie (within 5 km of lat/lon 0, 0; measured 1.2e-5 m), in the local frame
    // (the origin's projection subtracted): what the importer's x/y depend on.
    let (ok, os) = (krueger(0.0, 0.0, 3.0), snyder(0.0, 0.0, 3.0));
    let mut near: f64 = 0.0;
    for i in -10..=10 {
        for j in -10..=10 {
            let (lat, lon) = (0.005 * i as f64, 0.005 * j as f64);
            let (xk, yk) = krueger(lat, lon, 3.0);
            let (xs, ys) = snyder(lat, lon, 3.0);
            near = near.max(((xk - ok.0) - (xs - os.0)).abs()).max(((yk - ok.1) - (ys - os.1)).abs());
        }
    }
    eprintln!("largest local-frame difference within 0.05 deg of the origin: {:.3e} m", near);
    assert!(near < 5e-5, "{near}");
    // Far from the central meridian Snyder's truncated series drifts, Krueger's does not:
    // the comparison can fail, so the bound above says something.
    let (xk, _) = krueger(60.0, 33.0, 3.0);
    let (xs, _) = snyder(60.0, 33.0, 3.0);
    assert!((xk - xs).abs() > 1e-3, "series agree even 30 deg off: {}", (xk - xs).abs());
}

#[test]
fn utm_zone_31_false_easting_reference() {
    // The origin lies 3 deg west of zone 31's central meridian; its UTM easting
    // (500 000 m false easting added) is 166 021.443 m, a published reference value
    // for (0 N, 0 E) in zone 31 on WGS84.
    let (x, y) = krueger(0.0, 0.0, 3.0);
    assert!((x + 500_000.0 - 166_021.443).abs() < 2e-3, "{}", x + 500_000.0);
    assert!(y.abs() < 1e-9);
    let p = UtmProjector::interaction();
    assert_eq!(p.lon0_deg, 3.0);
    assert_eq!(p.forward(0.0, 0.0), (0.0, 0.0));
}

#[test]
fn fixture_map_nodes_land_on_the_tracks_metric_grid() {
    // The fixture map was drawn in metric coordinates (lanes 1..4 and 4..7 m, 1..101 m
    // long) and written as lat/lon by lanelet2: projecting back must give those values.
    let map = read_map(&fixtures().join("TestScenarioForScripts.osm")).unwrap();
    assert_eq!(map.lanelets.len(), 2);
    let (lo, hi) = map.bbox;
    let mut worst: f64 = 0.0;
    for (got, want) in [(lo.x, 1.0), (lo.y, 1.0), (hi.x, 101.0), (hi.y, 7.0)] {
        worst = worst.max((got - want).abs());
    }
    eprintln!("fixture nodes: largest distance from the metric grid {worst:.2e} m");
    // lanelet2 wrote the fixture from these metric values; a wrong zone (central
    // meridian 0 instead of 3) would be off by 0.1 m at x = 101.
    assert!(worst < 1e-5, "{worst}");
    let l20 = &map.lanelets[&20];
    assert!((l20.width_m - 3.0).abs() < 0.01, "width {}", l20.width_m);
    // Centerline: mean of the bounds, resampled at 1 m, eastbound at y = 2.5.
    assert!(l20.centerline.iter().all(|p| (p.y - 2.5).abs() < 0.01));
    assert!(l20.centerline.first().unwrap().x < l20.centerline.last().unwrap().x);
    assert_eq!(l20.centerline.len(), 101);
    // Lanelet 21's left bound (y = 4) lies right of its ways' direction (east): it is
    // driven westward, as the fixture's track 2 is.
    let l21 = &map.lanelets[&21];
    assert!(l21.centerline.iter().all(|p| (p.y - 5.5).abs() < 0.01));
    assert!(l21.centerline.first().unwrap().x > l21.centerline.last().unwrap().x);
    // Parallel lanelets: neither follows the other.
    assert!(map.successors.values().all(|s| s.is_empty()));
}

#[test]
fn fixture_tracks_parse_and_match_their_lanes() {
    let tracks = read_tracks(&fixtures().join("vehicle_tracks_000.csv")).unwrap();
    assert_eq!(tracks.len(), 2);
    assert_eq!(tracks[0].id, "vehicle_tracks_000:1");
    assert_eq!(tracks.iter().map(|t| t.frames.len()).sum::<usize>(), 170);
    let f = tracks[0].frames[0];
    assert_eq!((f.frame_id, f.t_s, f.pos, f.vel), (1, 0.1, Vec2::new(1.0, 2.5), Vec2::new(10.0, 0.0)));
    assert_eq!((tracks[0].length_m, tracks[0].width_m), (4.0, 1.8));
    let imp = Import::load(&[fixtures()], &fixtures().join("TestScenarioForScripts.osm")).unwrap();
    assert_eq!(imp.matched[0].sequence, vec![20]);
    assert_eq!(imp.matched[1].sequence, vec![21]);
    assert_eq!(imp.matched.iter().map(|m| m.off_frames).sum::<usize>(), 0);
    // Two parallel one-way lanes: no crossing, no merge.
    assert!(imp.zones().is_empty());
}

pub(crate) fn frames_along(pts: &[(f64, f64)], v: f64) -> Vec<Frame> {
    let mut out = Vec::new();
    let mut t = 0.0;
    for w in pts.windows(2) {
        let (a, b) = (Vec2::new(w[0].0, w[0].1), Vec2::new(w[1].0, w[1].1));
        let dir = (b - a) / (b - a).norm();
        let n = ((b - a).norm() / (v * 0.1)).round() as usize;
        for k in 0..n {
            out.push(Frame { frame_id: out.len() as u64 + 1, t_s: t, pos: a + (b - a) * (k as f64 / n as f64), vel: dir * v, psi_rad: dir.y.atan2(dir.x) });
            t += 0.1;
        }
    }
    out
}

#[test]
fn matching_rides_out_noise_and_a_brief_departure() {
    // Two eastbound lanes: 1 (y -1.5..1.5) and 2 (y 1.5..4.5), x 0..100.
    let lanes = [(1, [(0.0, 1.5), (100.0, 1.5)], [(0.0, -1.5), (100.0, -1.5)]), (2, [(0.0, 4.5), (100.0, 4.5)], [(0.0, 1.5), (100.0, 1.5)])];
    let map = parse_map(Path::new("two_lanes.osm"), &osm_of(&lanes, &[], ""), &UtmProjector::interaction()).unwrap();
    let m = Matcher::new(&map, MatchConfig::default());
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    // In lane 1 at y = 0 with 0.6 m (std) position noise and 5 deg yaw noise, and 1 s in
    // the middle drifting to y = 2.0, 0.5 m into lane 2.
    let mut frames = frames_along(&[(2.0, 0.0), (98.0, 0.0)], 10.0);
    for (k, f) in frames.iter_mut().enumerate() {
        f.pos.y += rng.random_range(-1.0..1.0) * 0.6 * 3f64.sqrt();
        f.psi_rad += rng.random_range(-1.0..1.0) * 5f64.to_radians() * 3f64.sqrt();
        if (45..55).contains(&k) {
            f.pos.y = 2.0;
        }
    }
    let tr = Track { id: "t".into(), agent_type: "car".into(), length_m: 4.5, width_m: 1.8, frames: frames.clone() };
    let got = m.match_track(&tr);
    assert_eq!(got.sequence, vec![1], "per frame: {:?}", got.per_frame);
    assert_eq!(got.off_frames, 0);
    // Frame by frame, the nearest lanelet flickers: the HMM is what holds the lane.
    let nearest = frames.iter().filter(|f| f.pos.y > 1.5).count();
    assert!(nearest >= 10, "{nearest}");
    // A real lane change (into lane 2 for the second half) is followed.
    let mut change = frames.clone();
    for f in change.iter_mut().skip(48) {
        f.pos.y += 3.0;
    }
    assert_eq!(m.match_track(&Track { frames: change, ..tr.clone() }).sequence, vec![1, 2]);

    // On the fixture map, lane 21 is one-way westbound: an eastbound car that strays 4 m
    // into it for 3 s is off the lanelets there (never in lane 21), then back in 20.
    let fixture = read_map(&fixtures().join("TestScenarioForScripts.osm")).unwrap();
    let m = Matcher::new(&fixture, MatchConfig::default());
    let mut long = frames_along(&[(2.0, 2.5), (100.0, 2.5)], 10.0);
    for f in long.iter_mut().skip(30).take(30) {
        f.pos.y = 6.5;
    }
    let got = m.match_track(&Track { frames: long, ..tr });
    assert!(got.per_frame.iter().all(|l| *l != Some(21)));
    assert_eq!(got.off_frames, 30);
    assert_eq!(got.sequence, vec![20]);
}

/// An OSM document of lanelets (id, left bound, right bound; two points each) written
/// from metric coordinates, with (lanelet, regulatory element) references `regs`, plus
/// extra XML (`extra`, e.g. the regulatory elements).
fn osm_of(lanes: &[(i64, [(f64, f64); 2], [(f64, f64); 2])], regs: &[(i64, i64)], extra: &str) -> String {
    let proj = UtmProjector::interaction();
    let (mut nodes, mut ways, mut rels) = (String::new(), String::new(), String::new());
    let mut nid = 1;
    for (id, l, r) in lanes {
        for (k, pts) in [(1, l), (2, r)] {
            ways.push_str(&format!("<way id=\"{}\">", id * 10 + k));
            for &(x, y) in pts.iter() {
                let (lat, lon) = proj.inverse(x, y);
                nodes.push_str(&format!("<node id=\"{nid}\" lat=\"{lat:.12}\" lon=\"{lon:.12}\"/>\n"));
                ways.push_str(&format!("<nd ref=\"{nid}\"/>"));
                nid += 1;
            }
            ways.push_str("<tag k=\"type\" v=\"line_thin\"/></way>\n");
        }
        let reg: String = regs.iter().filter(|r| r.0 == *id).map(|r| format!("<member type=\"relation\" ref=\"{}\" role=\"regulatory_element\"/>", r.1)).collect();
        rels.push_str(&format!(
            "<relation id=\"{id}\"><member type=\"way\" ref=\"{}\" role=\"left\"/><member type=\"way\" ref=\"{}\" role=\"right\"/>{reg}<tag k=\"type\" v=\"lanelet\"/><tag k=\"subtype\" v=\"road\"/><tag k=\"one_way\" v=\"yes\"/></relation>\n",
            id * 10 + 1,
            id * 10 + 2
        ));
    }
    format!("<?xml version=\"1.0\"?>\n<osm version=\"0.6\" generator=\"test\">\n{nodes}{ways}{rels}{extra}</osm>\n")
}

/// A hand-made map in metric coordinates: lanelet 100 eastbound (y -1.5..1.5, x -50..-2)
/// then 101 (x -2..50) then 400 (x 50..100); lanelet 200 northbound (x -1.5..1.5, y
/// -50..50) crosses 101 at (0, 0); a ramp 300 from the south-east merges into 400. A
/// right-of-way element with a stop sign makes 200 yield to 101; another makes the
/// ramp yield to 101 at the merge.
pub(crate) fn crossing_map() -> String {
    let lanes = [
        (100, [(-50.0, 1.5), (-2.0, 1.5)], [(-50.0, -1.5), (-2.0, -1.5)]),
        (101, [(-2.0, 1.5), (50.0, 1.5)], [(-2.0, -1.5), (50.0, -1.5)]),
        (200, [(-1.5, -50.0), (-1.5, 50.0)], [(1.5, -50.0), (1.5, 50.0)]),
        (300, [(20.0, -20.0), (50.0, 1.5)], [(22.0, -22.5), (50.0, -1.5)]),
        (400, [(50.0, 1.5), (100.0, 1.5)], [(50.0, -1.5), (100.0, -1.5)]),
    ];
    let extra = concat!(
        "<node id=\"8001\" lat=\"-0.00002\" lon=\"-0.00002\"/><node id=\"8002\" lat=\"-0.00002\" lon=\"-0.00003\"/>",
        "<way id=\"7001\"><nd ref=\"8001\"/><nd ref=\"8002\"/><tag k=\"type\" v=\"traffic_sign\"/><tag k=\"subtype\" v=\"de206\"/></way>\n",
        "<relation id=\"9001\"><member type=\"relation\" ref=\"101\" role=\"right_of_way\"/><member type=\"relation\" ref=\"200\" role=\"yield\"/><member type=\"way\" ref=\"7001\" role=\"refers\"/><tag k=\"type\" v=\"regulatory_element\"/><tag k=\"subtype\" v=\"right_of_way\"/></relation>\n",
        "<relation id=\"9002\"><member type=\"relation\" ref=\"101\" role=\"right_of_way\"/><member type=\"relation\" ref=\"300\" role=\"yield\"/><tag k=\"type\" v=\"regulatory_element\"/><tag k=\"subtype\" v=\"right_of_way\"/></relation>\n",
    );
    osm_of(&lanes, &[(200, 9001), (300, 9002)], extra)
}

fn track_of(id: &str, frames: Vec<Frame>, t0: f64) -> Track {
    let frames = frames.into_iter().map(|mut f| { f.t_s += t0; f }).collect();
    Track { id: id.into(), agent_type: "car".into(), length_m: 4.5, width_m: 1.8, frames }
}

#[test]
fn zones_of_a_crossing_and_a_merge_with_their_rules_and_counts() {
    let map = parse_map(Path::new("crossing.osm"), &crossing_map(), &UtmProjector::interaction()).unwrap();
    assert_eq!(map.successors[&100], vec![101]);
    assert_eq!(map.successors[&101], vec![400]);
    assert_eq!(map.successors[&300], vec![400]);
    assert!(map.successors[&200].is_empty());
    // Traffic: east-west cars at t = 0 and 20 s, a north-south car at t = 1 s, a ramp car at 30 s.
    let ew = frames_along(&[(-48.0, 0.0), (98.0, 0.0)], 10.0);
    let ns = frames_along(&[(0.0, -48.0), (0.0, 48.0)], 10.0);
    let ramp = frames_along(&[(21.0, -21.2), (50.0, 0.0), (98.0, 0.0)], 10.0);
    let tracks = vec![track_of("e1", ew.clone(), 0.0), track_of("e2", ew, 20.0), track_of("n1", ns, 1.0), track_of("r1", ramp, 30.0)];
    let m = Matcher::new(&map, MatchConfig::default());
    let matched: Vec<_> = tracks.iter().map(|t| m.match_track(t)).collect();
    assert_eq!(matched[0].sequence, vec![100, 101, 400]);
    assert_eq!(matched[2].sequence, vec![200]);
    assert_eq!(matched[3].sequence, vec![300, 400]);
    let zones = find_zones(&map, &tracks, &matched);
    assert_eq!(zones.len(), 2, "{zones:#?}");
    let c = &zones[0];
    assert_eq!((c.id.as_str(), c.kind, c.lanelet_a, c.lanelet_b, c.rule.as_str()), ("Z01", ZoneKind::Crossing, 200, 101, "stop"));
    assert!(c.point[0].abs() < 0.05 && c.point[1].abs() < 0.05, "{:?}", c.point);
    assert!((c.angle_deg - 90.0).abs() < 0.5, "{}", c.angle_deg);
    // e1 and n1 reach the crossing 1 s apart, e2 20 s later: one pair.
    assert_eq!((c.tracks_a, c.tracks_b, c.pairs_5s), (1, 2, 1));
    let g = &zones[1];
    assert_eq!((g.kind, g.lanelet_a, g.lanelet_b, g.rule.as_str()), (ZoneKind::Merge, 300, 101, "yield"));
    assert!((g.point[0] - 50.0).abs() < 0.05 && g.point[1].abs() < 0.05);
    assert!(g.angle_deg > 20.0 && g.angle_deg < 60.0, "{}", g.angle_deg);
}

#[test]
fn bad_input_names_the_file_and_the_item() {
    let p = Path::new("vehicle_tracks_009.csv");
    let head = "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n";
    let e = parse_tracks(p, format!("{head}1,1,100,car,1,2.5,10,0,0,4,1.8\n1,2,200,car,oops,2.5,10,0,0,4,1.8\n").as_bytes()).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, ImportError::Csv { line: 3, .. }), "{msg}");
    assert!(msg.contains("vehicle_tracks_009.csv") && msg.contains("column x") && msg.contains("oops"), "{msg}");
    let e = parse_tracks(p, format!("{head}1,1,100,car,1,2.5\n").as_bytes()).unwrap_err().to_string();
    assert!(e.contains("line 2"), "{e}");
    let e = parse_tracks(p, b"track_id,frame,x\n1,1,1\n").unwrap_err().to_string();
    assert!(e.contains("header must be"), "{e}");
    let e = parse_tracks(p, format!("{head}1,2,200,car,1,2.5,10,0,0,4,1.8\n1,1,100,car,1,2.5,10,0,0,4,1.8\n").as_bytes()).unwrap_err().to_string();
    assert!(e.contains("track 1: frame 1 not after frame 2"), "{e}");

    let m = Path::new("empty.osm");
    let proj = UtmProjector::interaction();
    let e = parse_map(m, "<osm><node id=\"1\" lat=\"0\" lon=\"0\"/></osm>", &proj).unwrap_err().to_string();
    assert!(e.contains("empty.osm") && e.contains("no lanelets"), "{e}");
    let e = parse_map(m, "<osm><way id=\"5\"><nd ref=\"1\"/><nd ref=\"2\"/></way><relation id=\"9\"><member type=\"way\" ref=\"5\" role=\"left\"/><member type=\"way\" ref=\"5\" role=\"right\"/><tag k=\"type\" v=\"lanelet\"/></relation></osm>", &proj).unwrap_err().to_string();
    assert!(e.contains("way 5: node 1 is not in the map"), "{e}");
    let e = parse_map(m, "<osm><relation id=\"9\"><tag k=\"type\" v=\"lanelet\"/></relation></osm>", &proj).unwrap_err().to_string();
    assert!(e.contains("lanelet 9: no left bound"), "{e}");
    let e = parse_map(m, "<osm><node id=\"1\" lat=\"x\" lon=\"0\"/></osm>", &proj).unwrap_err().to_string();
    assert!(e.contains("node 1: lat \"x\" is not a number"), "{e}");
    let e = parse_map(m, "<osm><node id=\"1\" lat=\"0\" lon=\"0\"/><node id=\"2\" lat=\"0\" lon=\"0.0001\"/><way id=\"5\"><nd ref=\"1\"/><nd ref=\"2\"/></way><relation id=\"9\"><member type=\"way\" ref=\"5\" role=\"left\"/><member type=\"way\" ref=\"5\" role=\"right\"/><tag k=\"type\" v=\"lanelet\"/><tag k=\"path_role\" v=\"c\"/></relation></osm>", &proj).unwrap_err().to_string();
    assert!(e.contains("empty.osm") && e.contains("lanelet 9: tag path_role=\"c\" is neither \"a\" nor \"b\""), "{e}");
    assert!(parse_map(m, "<osm", &proj).unwrap_err().to_string().contains("not XML"));
}

#[test]
fn cli_lists_zones_and_rejects_tracks_off_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("crossing.osm");
    std::fs::write(&map, crossing_map()).unwrap();
    let tracks = dir.path().join("vehicle_tracks_001.csv");
    let mut csv = String::from("track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n");
    for k in 0..50 {
        csv += &format!("1,{},{},car,{},0,10,0,0,4.5,1.8\n", k + 1, (k + 1) * 100, -40.0 + k as f64);
        csv += &format!("2,{},{},car,0,{},0,10,1.5708,4.5,1.8\n", k + 1, (k + 1) * 100, -40.0 + k as f64);
    }
    std::fs::write(&tracks, &csv).unwrap();
    // A pedestrian file beside it is ignored (it would not even parse as vehicle rows).
    std::fs::write(dir.path().join("pedestrian_tracks_001.csv"), "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy\nP1,1,100,pedestrian,0,0,1,0\n").unwrap();
    let out = dir.path().join("out");
    let o = Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(dir.path()).arg("--map").arg(&map).arg("--out").arg(&out).arg("--list-zones").output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("2 tracks"), "{stdout}");
    let table = std::fs::read_to_string(out.join("zones.csv")).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 3, "{table}");
    assert!(lines[1].starts_with("Z01,crossing,") && lines[1].contains(",stop,200,101,1,1,1"), "{table}");
    // Tracks 1 km away from the map: one error naming both files.
    let far = dir.path().join("far");
    std::fs::create_dir(&far).unwrap();
    std::fs::write(far.join("vehicle_tracks_002.csv"), "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n1,1,100,car,1000,1000,10,0,0,4.5,1.8\n").unwrap();
    let o = Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(&far).arg("--map").arg(&map).arg("--out").arg(&out).arg("--list-zones").output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("vehicle_tracks_002.csv") && stderr.contains("crossing.osm") && stderr.contains("do not overlap"), "{stderr}");
}

/// Pairs 20 s apart on the crossing map, both at 10 m/s: track 2i+1 northbound on 200
/// (path A) from 1 + 20 i s, track 2i+2 eastbound on 100 -> 101 (path B) starting
/// `offsets[i]` later.
fn crossing_pairs(offsets: &[f64]) -> Vec<(u64, Vec<Frame>)> {
    let ns = frames_along(&[(0.0, -48.0), (0.0, 48.0)], 10.0);
    let ew = frames_along(&[(-48.0, 0.0), (98.0, 0.0)], 10.0);
    let shift = |fr: &[Frame], t0: f64| fr.iter().map(|f| Frame { t_s: f.t_s + t0, ..*f }).collect::<Vec<_>>();
    let mut tracks = Vec::new();
    for (i, dt) in offsets.iter().enumerate() {
        let base = 1.0 + 20.0 * i as f64;
        tracks.push((2 * i as u64 + 1, shift(&ns, base)));
        tracks.push((2 * i as u64 + 2, shift(&ew, base + dt)));
    }
    tracks
}

pub(crate) fn tracks_csv(tracks: &[(u64, Vec<Frame>)]) -> String {
    let mut s = String::from("track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n");
    for (id, frames) in tracks {
        for f in frames {
            s += &format!("{id},{},{},car,{:.3},{:.3},{:.3},{:.3},{:.4},4.5,1.8\n", (f.t_s * 10.0).round() as u64, (f.t_s * 1000.0).round() as u64, f.pos.x, f.pos.y, f.vel.x, f.vel.y, f.psi_rad);
        }
    }
    s
}

#[test]
fn a_recorded_zone_becomes_a_dataset_domain_with_the_simulated_labels_and_provenance() {
    use ctsdg_sim::dataset::read_domain;
    use ctsdg_sim::sample::Label;
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("crossing.osm");
    std::fs::write(&map, crossing_map()).unwrap();
    // Four pairs, 20 s apart: a northbound car on 200 (path A, stop sign) and an
    // eastbound car on 100 -> 101 (path B) whose start is offset by `dt` from it: A
    // crosses first (pass) when the eastbound car starts later. In the fifth the
    // eastbound car is 2.5 s ahead: at its trigger (TTA 2 s) the northbound car has been
    // recorded for 0.1 s only, so the pair is rejected as not observed over the window.
    let offsets = [1.0, -1.0, 1.5, -1.5, -2.5];
    let tracks = crossing_pairs(&offsets);
    let tf = dir.path().join("vehicle_tracks_003.csv");
    std::fs::write(&tf, tracks_csv(&tracks)).unwrap();
    let out = dir.path().join("data");
    let o = Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(&tf).arg("--map").arg(&map).arg("--out").arg(&out).args(["--zone", "Z01", "--name", "rec"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let samples = read_domain(&out.join("rec-Z01")).unwrap();
    assert_eq!(samples.len(), 4, "{stdout}");
    assert!(stdout.contains("5 candidate pairs") && stdout.contains("1 not observed"), "{stdout}");
    let labels: Vec<Label> = samples.iter().map(|s| s.label).collect();
    assert_eq!(labels, vec![Label::Pass, Label::Yield, Label::Pass, Label::Yield]);
    for (s, dt) in samples.iter().zip(offsets) {
        assert!(s.veh_a.ends_with(":1") || s.veh_a.ends_with(":3") || s.veh_a.ends_with(":5") || s.veh_a.ends_with(":7"), "{}", s.veh_a);
        // Both drive 10 m/s: the crossing times differ by the start offset.
        assert!(((s.t_cross_b_s - s.t_cross_a_s) - dt).abs() < 0.05, "{} {} {dt}", s.t_cross_a_s, s.t_cross_b_s);
        assert!(s.window.iter().all(|w| w.d_a_m.abs() < 0.01 && w.d_b_m.abs() < 0.01 && (w.v_a_mps - 10.0).abs() < 0.01));
        assert!(s.window_end_tta_s <= 2.0 + 1e-9);
    }
    let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("rec-Z01/domain.json")).unwrap()).unwrap();
    assert_eq!(rec["tracks"][0]["sha256"], ctsdg_sim::util::sha256_hex(&std::fs::read(&tf).unwrap()));
    assert_eq!(rec["map"]["sha256"], ctsdg_sim::util::sha256_hex(&std::fs::read(&map).unwrap()));
    assert_eq!(rec["zone"]["id"], "Z01");
    assert_eq!(rec["counts"]["kept"], serde_json::json!([2, 2]));
    assert_eq!(rec["counts"]["rejected_not_observed"], 1);
    assert_eq!(rec["vehicles"], 10);
    assert_eq!(rec["path_b"]["lanelets"], serde_json::json!([100, 101, 400]));
    // Nothing else is left in the output directory (no temporary directories).
    let names: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    assert_eq!(names, vec!["rec-Z01".to_string()]);
    // A zone that does not exist: one error, nothing written.
    let out2 = dir.path().join("data2");
    let o = Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(&tf).arg("--map").arg(&map).arg("--out").arg(&out2).args(["--zone", "Z09"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("no zone Z09") && stderr.contains("crossing.osm"), "{stderr}");
    assert!(!out2.exists());
    // Two recordings (the same file twice): replayed one after the other, each pair
    // within one recording, twice the samples.
    let tf2 = dir.path().join("vehicle_tracks_004.csv");
    std::fs::copy(&tf, &tf2).unwrap();
    let o = Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(&tf).arg(&tf2).arg("--map").arg(&map).arg("--out").arg(&out).args(["--zone", "Z01", "--name", "two"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let samples = read_domain(&out.join("two-Z01")).unwrap();
    assert_eq!(samples.len(), 8);
    assert!(samples.iter().all(|s| s.veh_a.split(':').next() == s.veh_b.split(':').next()), "a pair mixes recordings");
    assert_eq!(samples.iter().filter(|s| s.veh_a.starts_with("vehicle_tracks_004:")).count(), 4);
}

#[test]
fn zone_auto_n_takes_the_busiest_zones_and_rejects_bad_values() {
    use ctsdg_sim::recorded::zones::{by_busyness, select, ZoneSelectError};
    let map = parse_map(Path::new("crossing.osm"), &crossing_map(), &UtmProjector::interaction()).unwrap();
    // Crossing Z01: one pair (e1, n1); merge Z02: none (the ramp car drives alone).
    let ew = frames_along(&[(-48.0, 0.0), (98.0, 0.0)], 10.0);
    let ns = frames_along(&[(0.0, -48.0), (0.0, 48.0)], 10.0);
    let ramp = frames_along(&[(21.0, -21.2), (50.0, 0.0), (98.0, 0.0)], 10.0);
    let tracks = vec![track_of("e1", ew, 0.0), track_of("n1", ns, 1.0), track_of("r1", ramp, 30.0)];
    let m = Matcher::new(&map, MatchConfig::default());
    let matched: Vec<_> = tracks.iter().map(|t| m.match_track(t)).collect();
    let zones = find_zones(&map, &tracks, &matched);
    assert_eq!(zones.iter().map(|z| z.pairs_5s).collect::<Vec<_>>(), vec![1, 0]);
    let ids = |v: Vec<&ctsdg_sim::recorded::zones::Zone>| v.iter().map(|z| z.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(select(&zones, &["auto:1".into()], "m.osm").unwrap()), vec!["Z01"]);
    // More than there are: all of them, busiest first; ids and auto mix, no duplicates.
    assert_eq!(ids(select(&zones, &["auto:5".into()], "m.osm").unwrap()), vec!["Z01", "Z02"]);
    assert_eq!(ids(select(&zones, &["Z02".into(), "auto:2".into()], "m.osm").unwrap()), vec!["Z02", "Z01"]);
    // Ties: more tracks first, then the lower id.
    let mut z = zones.clone();
    for (i, q) in z.iter_mut().enumerate() {
        (q.pairs_5s, q.tracks_a, q.tracks_b) = (3, 1, 1);
        q.id = format!("Z0{}", 9 - i);
    }
    assert_eq!(by_busyness(&z).iter().map(|q| q.id.as_str()).collect::<Vec<_>>(), vec!["Z08", "Z09"]);
    z[0].tracks_b = 2;
    assert_eq!(by_busyness(&z).iter().map(|q| q.id.as_str()).collect::<Vec<_>>(), vec!["Z09", "Z08"]);
    // Bad values name the flag and the value.
    for (v, want) in [("auto:0", "at least 1"), ("auto:x", "positive integer"), ("auto:-2", "positive integer"), ("auto", "zone id (Z01, ...) or auto:N"), ("", "zone id")] {
        let e = select(&zones, &[v.into()], "m.osm").unwrap_err();
        assert!(matches!(e, ZoneSelectError::Malformed { .. }), "{v}: {e}");
        let msg = e.to_string();
        assert!(msg.starts_with(&format!("--zone {v:?}")) && msg.contains(want), "{msg}");
    }
    let e = select(&zones, &["Z07".into()], "m.osm").unwrap_err().to_string();
    assert!(e.contains("m.osm: no zone Z07 (zones: Z01, Z02)"), "{e}");
    let e = select(&[], &["auto:1".into()], "m.osm").unwrap_err().to_string();
    assert!(e.contains("m.osm") && e.contains("no crossing or merge"), "{e}");
}

#[test]
fn cli_zone_auto_writes_the_busiest_and_prints_the_busy_rule() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("crossing.osm");
    std::fs::write(&map, crossing_map()).unwrap();
    let tracks = crossing_pairs(&[1.0; 3]);
    let tf = dir.path().join("vehicle_tracks_005.csv");
    std::fs::write(&tf, tracks_csv(&tracks)).unwrap();
    let out = dir.path().join("data");
    let run = |zone: &str, out: &Path| Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(&tf).arg("--map").arg(&map).arg("--out").arg(out).args(["--list-zones", "--zone", zone, "--name", "rec"]).output().unwrap();
    let o = run("auto:1", &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("busy = pairs_5s"), "{stdout}");
    let names: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
    assert!(names.contains(&"rec-Z01".to_string()) && !names.contains(&"rec-Z02".to_string()), "{names:?}");
    let table = std::fs::read_to_string(out.join("zones.csv")).unwrap();
    assert!(table.lines().next().unwrap().ends_with(",pairs_5s,busy_rank"), "{table}");
    assert!(table.lines().nth(1).unwrap().ends_with(",3,1"), "{table}");
    for bad in ["auto:0", "auto:two"] {
        let out2 = dir.path().join(format!("bad-{bad}"));
        let o = run(bad, &out2);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && stderr.contains(&format!("--zone \"{bad}\"")), "{stderr}");
        assert!(!out2.exists(), "{bad}: something was written");
    }
}

#[test]
fn mean_path_recovers_a_known_offset_and_centres_the_windows() {
    use ctsdg_sim::dataset::read_domain;
    use ctsdg_sim::recorded::refpath::{mean_offsets, RefPathConfig};
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("crossing.osm");
    std::fs::write(&map, crossing_map()).unwrap();
    // Eight pairs, 20 s apart. The northbound drivers (path A, lanelet 200, centerline
    // x = 0) keep 1.2 m to the left of it (x = -1.2; d > 0 is left): each driver its
    // own offset in 1.2 +- 0.2 m, GPS-like noise +-0.3 m per frame, yaw noise +-2 deg.
    // The eastbound drivers (path B) keep to the centerline.
    const OFFSET: f64 = 1.2;
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let ew = frames_along(&[(-48.0, 0.0), (98.0, 0.0)], 10.0);
    let mut tracks = Vec::new();
    for i in 0..8u64 {
        let base = 1.0 + 20.0 * i as f64;
        let own = OFFSET + rng.random_range(-0.2..0.2);
        let ns: Vec<Frame> = frames_along(&[(0.0, -48.0), (0.0, 48.0)], 10.0)
            .into_iter()
            .map(|f| Frame { t_s: f.t_s + base, pos: Vec2::new(-own + rng.random_range(-0.3..0.3), f.pos.y), psi_rad: f.psi_rad + rng.random_range(-2f64..2.0).to_radians(), ..f })
            .collect();
        let dt = if i % 2 == 0 { 1.0 } else { -1.0 };
        tracks.push((2 * i + 1, ns));
        tracks.push((2 * i + 2, ew.iter().map(|f| Frame { t_s: f.t_s + base + dt, ..*f }).collect()));
    }
    let tf = dir.path().join("vehicle_tracks_006.csv");
    std::fs::write(&tf, tracks_csv(&tracks)).unwrap();
    let out = dir.path().join("data");
    let run = |mode: &str, name: &str| Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(&tf).arg("--map").arg(&map).arg("--out").arg(&out).args(["--zone", "Z01", "--name", name, "--reference-path", mode]).output().unwrap();
    let o = run("auto", "mean");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("mean-Z01/domain.json")).unwrap()).unwrap();
    let (ra, rb) = (&rec["path_a"]["reference"], &rec["path_b"]["reference"]);
    assert_eq!(ra["source"], "vehicles", "{ra}");
    assert_eq!(ra["vehicles"], 8);
    // Path B's drivers keep to its centerline: it stays.
    assert_eq!(rb["source"], "centerline", "{rb}");
    assert_eq!(rb["max_shift_m"], 0.0);
    assert!(rb["mean_path_max_shift_m"].as_f64().unwrap() < 0.3, "{rb}");
    // The reported shift is the offset (max within 0.15 m; the mean is lower because the
    // path tapers back to the centerline beyond the observed part, 2..98 m of 100 m).
    let (mx, mean) = (ra["max_shift_m"].as_f64().unwrap(), ra["mean_shift_m"].as_f64().unwrap());
    assert!((mx - OFFSET).abs() < 0.15, "max shift {mx}");
    assert!(mean > 1.0 && mean <= mx, "mean shift {mean}");
    assert!(stdout.contains("path A (lanelets [200]): vehicles, moved max") && stdout.contains("path B (lanelets [100, 101, 400]): centerline"), "{stdout}");
    // Tolerance 0.15 m: the polyline lies at x = -1.2 +- 0.15 along the observed part.
    let poly: Vec<(f64, f64)> = rec["path_a"]["polyline"].as_array().unwrap().iter().map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap())).collect();
    let inner: Vec<&(f64, f64)> = poly.iter().filter(|p| p.1 > -35.0 && p.1 < 35.0).collect();
    assert!(inner.len() > 60);
    for p in &inner {
        assert!((p.0 + OFFSET).abs() < 0.15, "{p:?}");
    }
    // The windows' d values on path A are centred (they were 1.2 m off on the centerline).
    let samples = read_domain(&out.join("mean-Z01")).unwrap();
    assert_eq!(samples.len(), 8);
    let da: Vec<f64> = samples.iter().flat_map(|s| s.window.iter().map(|w| w.d_a_m)).collect();
    let mean_d = da.iter().sum::<f64>() / da.len() as f64;
    assert!(mean_d.abs() < 0.1, "mean d_a on the mean path {mean_d}");
    assert!(samples.iter().all(|s| s.window.iter().all(|w| w.d_b_m.abs() < 0.01)));
    let o = run("centerline", "center");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let samples_c = read_domain(&out.join("center-Z01")).unwrap();
    let dc: Vec<f64> = samples_c.iter().flat_map(|s| s.window.iter().map(|w| w.d_a_m)).collect();
    let mean_c = dc.iter().sum::<f64>() / dc.len() as f64;
    assert!((mean_c - OFFSET).abs() < 0.15, "mean d_a on the centerline {mean_c}");
    // Same pairs and labels either way: only the lateral reference moved.
    assert_eq!(samples.iter().map(|s| (s.veh_a.clone(), s.label)).collect::<Vec<_>>(), samples_c.iter().map(|s| (s.veh_a.clone(), s.label)).collect::<Vec<_>>());

    // The robust station mean ignores one driver 4 m off (a mismatch or a swerve), and
    // a single driver is not enough (min 5 per station).
    let line: Vec<Vec2> = (0..=50).map(|i| Vec2::new(i as f64 * 2.0, 0.0)).collect();
    let ranges = [(1, 0.0, 100.0)];
    let drive = |y: f64| (1..100).map(|x| (Vec2::new(x as f64, y), Some(1))).collect::<Vec<_>>();
    let cfg = RefPathConfig::default();
    let mp = mean_offsets(&line, &ranges, &[drive(1.0), drive(1.0), drive(1.0), drive(1.0), drive(1.0), drive(-3.0)], &cfg);
    assert_eq!(mp.vehicles, 6);
    assert!((mp.offset_m[50] - 1.0).abs() < 1e-9, "{}", mp.offset_m[50]);
    let mp = mean_offsets(&line, &ranges, &[drive(1.0)], &cfg);
    assert!(mp.offset_m.iter().all(|o| *o == 0.0));
}

/// A grid of `n` x `n` blocks, 50 m apart, two one-way lanes per street (3 m wide), one
/// lanelet per block side and direction: 4 n (n + 1) lanelets.
fn grid_map(n: usize) -> String {
    let mut lanes = Vec::new();
    let mut id = 1;
    for r in 0..=n {
        for c in 0..n {
            let (x0, x1, y) = (50.0 * c as f64, 50.0 * (c + 1) as f64, 50.0 * r as f64);
            // Eastbound south of the street line, westbound north of it.
            lanes.push((id, [(x0, y), (x1, y)], [(x0, y - 3.0), (x1, y - 3.0)]));
            lanes.push((id + 1, [(x1, y), (x0, y)], [(x1, y + 3.0), (x0, y + 3.0)]));
            // Northbound east of the avenue line, southbound west of it (x and y swapped).
            lanes.push((id + 2, [(y, x0), (y, x1)], [(y + 3.0, x0), (y + 3.0, x1)]));
            lanes.push((id + 3, [(y, x1), (y, x0)], [(y - 3.0, x1), (y - 3.0, x0)]));
            id += 4;
        }
    }
    osm_of(&lanes, &[], "")
}

/// `count` tracks on the grid: along streets and avenues, both directions, with
/// +-0.5 m position noise, +-5 deg yaw noise, every fifth one leaving the road for 2 s
/// halfway (6 m to its left, beyond the opposite lane: off the lanelets).
fn grid_tracks(n: usize, count: usize, seed: u64) -> Vec<Track> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let len = 50.0 * n as f64;
    (0..count)
        .map(|i| {
            let line = 50.0 * rng.random_range(0..=n) as f64;
            let (a, b, side) = match i % 4 {
                0 => ((1.0, line - 1.5), (len - 1.0, line - 1.5), Vec2::new(0.0, 3.0)),
                1 => ((len - 1.0, line + 1.5), (1.0, line + 1.5), Vec2::new(0.0, -3.0)),
                2 => ((line + 1.5, 1.0), (line + 1.5, len - 1.0), Vec2::new(-3.0, 0.0)),
                _ => ((line - 1.5, len - 1.0), (line - 1.5, 1.0), Vec2::new(3.0, 0.0)),
            };
            let mut frames = frames_along(&[a, b], 10.0);
            let k = frames.len();
            for (j, f) in frames.iter_mut().enumerate() {
                f.pos += Vec2::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
                f.psi_rad += rng.random_range(-5f64..5.0).to_radians();
                if i % 5 == 0 && j > k / 2 && j < k / 2 + 20 {
                    f.pos += side * 2.0;
                }
            }
            track_of(&format!("g:{i}"), frames, 0.0)
        })
        .collect()
}

#[test]
fn the_spatial_index_gives_the_same_matches_as_checking_every_lanelet() {
    // The fixture.
    let fixture = read_map(&fixtures().join("TestScenarioForScripts.osm")).unwrap();
    let tracks = read_tracks(&fixtures().join("vehicle_tracks_000.csv")).unwrap();
    let (fast, slow) = (Matcher::new(&fixture, MatchConfig::default()), Matcher::without_index(&fixture, MatchConfig::default()));
    for t in &tracks {
        assert_eq!(fast.match_track(t), slow.match_track(t));
    }
    // A larger map (4 x 4 blocks, 80 lanelets) and 40 noisy tracks, some leaving their lanes.
    let map = parse_map(Path::new("grid.osm"), &grid_map(4), &UtmProjector::interaction()).unwrap();
    assert_eq!(map.lanelets.len(), 80);
    let tracks = grid_tracks(4, 40, 3);
    let (fast, slow) = (Matcher::new(&map, MatchConfig::default()), Matcher::without_index(&map, MatchConfig::default()));
    let (mut frames, mut off, mut multi) = (0, 0, 0);
    for t in &tracks {
        let (a, b) = (fast.match_track(t), slow.match_track(t));
        assert_eq!(a, b, "{}", t.id);
        frames += t.frames.len();
        off += a.off_frames;
        multi += (a.sequence.len() > 1) as usize;
    }
    // The comparison is not vacuous: tracks cross many lanelets and some leave them.
    assert!(frames > 5000 && off > 0 && multi == tracks.len(), "{frames} {off} {multi}");
}

/// Tracks matched per second with and without the spatial index on a 10 x 10 block
/// grid (440 lanelets) with 60 tracks of 500 frames, printed side by side (no timing is
/// asserted). `cargo nextest run --release --run-ignored only --no-capture
/// import_interaction::bench_matching`
#[test]
#[ignore]
fn bench_matching_with_and_without_the_spatial_index() {
    let n = 10;
    let map = parse_map(Path::new("grid.osm"), &grid_map(n), &UtmProjector::interaction()).unwrap();
    let tracks = grid_tracks(n, 60, 5);
    let frames: usize = tracks.iter().map(|t| t.frames.len()).sum();
    let rate = |m: &Matcher| {
        let t0 = std::time::Instant::now();
        let got: Vec<_> = tracks.iter().map(|t| m.match_track(t)).collect();
        (tracks.len() as f64 / t0.elapsed().as_secs_f64(), got)
    };
    let (slow, s) = rate(&Matcher::without_index(&map, MatchConfig::default()));
    let (fast, f) = rate(&Matcher::new(&map, MatchConfig::default()));
    assert_eq!(s, f);
    println!("map matching, {} lanelets, {} tracks, {} frames: without index {:.1} tracks/s, with index {:.1} tracks/s, ratio {:.1}x", map.lanelets.len(), tracks.len(), frames, slow, fast, fast / slow);
}

#[test]
fn header_only_track_files_get_one_error_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("vehicle_tracks_007.csv");
    std::fs::write(&f, "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n").unwrap();
    let e = Import::load(&[f], &fixtures().join("TestScenarioForScripts.osm")).err().unwrap();
    assert!(matches!(e, ImportError::NoRows { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("vehicle_tracks_007.csv") && msg.contains("no vehicle rows"), "{msg}");
}
