//! The extraction settings, rejections and balancing of `import interaction`, on
//! hand-made crossings whose tracks the tests write (and the official fixture for bad
//! settings): the horizon flag cuts recorded windows where the TTA crosses it, as in
//! simulation; `rejections.csv` holds one row per rejected candidate with the counts of
//! `domain.json` (recorded and simulated); `--balance min` and per-zone sample counts;
//! one clear error for a setting out of range.
use crate::common;
use crate::import_interaction::{bin, crossing_map, fixtures, frames_along, tracks_csv};
use ctsdg_sim::dataset::read_domain;
use ctsdg_sim::extract::{ExtractConfig, Filter};
use ctsdg_sim::recorded::tracks::Frame;
use ctsdg_sim::sample::{Label, Sample};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Frames along `pts` at `v` m/s, starting at `t0`.
fn drive(pts: &[(f64, f64)], v: f64, t0: f64) -> Vec<Frame> {
    frames_along(pts, v).into_iter().map(|f| Frame { t_s: f.t_s + t0, ..f }).collect()
}

const NORTH: [(f64, f64); 2] = [(0.0, -48.0), (0.0, 48.0)];
const EAST: [(f64, f64); 2] = [(-48.0, 0.0), (98.0, 0.0)];

/// Pairs 40 s apart at `v` m/s: track 10 i + 1 northbound on lanelet 200 (path A),
/// 10 i + 2 eastbound on 100 -> 101 (path B) starting `offsets[i]` later.
fn pairs(v: f64, offsets: &[f64]) -> Vec<(u64, Vec<Frame>)> {
    let mut out = Vec::new();
    for (i, dt) in offsets.iter().enumerate() {
        let base = 3.0 + 40.0 * i as f64;
        out.push((10 * i as u64 + 1, drive(&NORTH, v, base)));
        out.push((10 * i as u64 + 2, drive(&EAST, v, base + dt)));
    }
    out
}

/// A directory with the crossing map and one track file.
fn scene(tracks: &[(u64, Vec<Frame>)], file: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("crossing.osm");
    std::fs::write(&map, crossing_map()).unwrap();
    let tf = dir.path().join(file);
    std::fs::write(&tf, tracks_csv(tracks)).unwrap();
    (dir, map, tf)
}

fn import(tracks: &[&Path], map: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut c = Command::new(bin());
    c.args(["import", "interaction", "--tracks"]).args(tracks).arg("--map").arg(map).arg("--out").arg(out);
    c.args(extra).output().unwrap()
}

fn ok(o: &Output) -> String {
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    stdout
}

fn record(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("domain.json")).unwrap()).unwrap()
}

/// The TTA of a window step as extraction computes it: the earlier vehicle's -s / max(v, floor).
fn tta(s_a: f64, v_a: f64, s_b: f64, v_b: f64) -> f64 {
    let floor = ExtractConfig::default().tta_speed_floor_mps;
    (-s_a / v_a.max(floor)).min(-s_b / v_b.max(floor))
}

#[test]
fn the_horizon_flag_cuts_recorded_windows_where_the_tta_crosses_it() {
    // 5 m/s, so that a 4 s horizon (20 m) and its 1 s window fit on the 48 m approaches.
    // Fronts start 45.75 m before the crossing and move 0.5 m a step: the TTA steps
    // 4.05 -> 3.95 and 2.05 -> 1.95, never exactly on a horizon.
    let offsets = [1.0, -1.0, 1.5, -1.5];
    let (dir, map, tf) = scene(&pairs(5.0, &offsets), "vehicle_tracks_020.csv");
    let out = dir.path().join("data");
    let mut by_h: BTreeMap<u32, Vec<Sample>> = BTreeMap::new();
    for h in [2.0, 4.0] {
        let name = format!("h{h}");
        let stdout = ok(&import(&[&tf], &map, &out, &["--zone", "Z01", "--name", &name, "--trigger-tta-s", &h.to_string()]));
        assert!(stdout.contains(&format!("at trigger_tta_s {h} s")), "{stdout}");
        let dom = out.join(format!("{name}-Z01"));
        let rec = record(&dom);
        assert_eq!(rec["extraction"]["trigger_tta_s"], h, "{}", rec["extraction"]);
        assert_eq!(rec["extraction"]["trigger_tolerance_s"], 0.5);
        let samples = read_domain(&dom).unwrap();
        assert_eq!(samples.len(), 4, "{stdout}");
        for s in &samples {
            // The window ends at the first step whose TTA is at most the horizon.
            let w = &s.window;
            let (last, prev) = (&w[w.len() - 1], &w[w.len() - 2]);
            let t_last = tta(last.s_a_m, last.v_a_mps, last.s_b_m, last.v_b_mps);
            let t_prev = tta(prev.s_a_m, prev.v_a_mps, prev.s_b_m, prev.v_b_mps);
            assert!(t_last <= h && t_prev > h, "{}: TTA {t_prev} -> {t_last} at horizon {h}", s.sample_id);
            assert!((s.window_end_tta_s - (h - 0.05)).abs() < 0.02, "{}: {}", s.sample_id, s.window_end_tta_s);
            assert!((s.window_end_tta_s - t_last).abs() < 1e-3);
        }
        by_h.insert(h as u32, samples);
    }
    // The same pairs and labels; each window ends 2 s earlier at 4 s than at 2 s.
    let (h2, h4) = (&by_h[&2], &by_h[&4]);
    for (a, b) in h2.iter().zip(h4) {
        assert_eq!((&a.veh_a, &a.veh_b, a.label), (&b.veh_a, &b.veh_b, b.label));
        assert!((a.window_end_s - b.window_end_s - 2.0).abs() < 1e-6, "{} {}", a.window_end_s, b.window_end_s);
        assert_eq!((a.t_cross_a_s, a.t_cross_b_s), (b.t_cross_a_s, b.t_cross_b_s));
    }
    assert_eq!(h2.iter().map(|s| s.label).collect::<Vec<_>>(), vec![Label::Pass, Label::Yield, Label::Pass, Label::Yield]);
}

/// Rows of a `rejections.csv`, header first.
fn rejection_rows(dir: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let mut rd = csv::Reader::from_path(dir.join("rejections.csv")).unwrap();
    let head: Vec<String> = rd.headers().unwrap().iter().map(str::to_string).collect();
    let rows = rd.records().map(|r| head.iter().cloned().zip(r.unwrap().iter().map(str::to_string)).collect()).collect();
    (head, rows)
}

/// Each filter's rows equal `domain.json`'s `counts.rejected_<filter>`; their number.
fn assert_rows_match_counts(rows: &[BTreeMap<String, String>], rec: &serde_json::Value) -> BTreeMap<&'static str, u64> {
    let mut per: BTreeMap<&'static str, u64> = BTreeMap::new();
    for f in Filter::ALL {
        let n = rows.iter().filter(|r| r["filter"] == f.name()).count() as u64;
        assert_eq!(rec["counts"][format!("rejected_{}", f.name())], n, "{}", f.name());
        per.insert(f.name(), n);
    }
    assert_eq!(per.values().sum::<u64>(), rows.len() as u64, "rows of unknown filters");
    per
}

#[test]
fn rejections_csv_gives_every_rejected_recorded_pair_its_filter_value_and_threshold() {
    // One situation per filter, 40 s apart, 10 m/s; ids 10 i + 1 (A, northbound), + 2
    // and + 3 (B, eastbound).
    let mut t: Vec<(u64, Vec<Frame>)> = Vec::new();
    let base = |i: usize| 3.0 + 40.0 * i as f64;
    // 0: kept (A first: pass).
    t.push((1, drive(&NORTH, 10.0, base(0))));
    t.push((2, drive(&EAST, 10.0, base(0) + 1.0)));
    // 1: not interactive: B at 2.5 m/s crosses 13.7 s after A.
    t.push((11, drive(&NORTH, 10.0, base(1))));
    t.push((12, drive(&[(-48.0, 0.0), (10.0, 0.0)], 2.5, base(1))));
    // 2: late: B appears 9.75 m before the crossing (TTA 0.975 s < 2 - 0.5).
    t.push((21, drive(&NORTH, 10.0, base(2))));
    t.push((22, drive(&[(-12.0, 0.0), (98.0, 0.0)], 10.0, base(2))));
    // 3: unresolved: A's track ends 3.75 m before the crossing.
    t.push((31, drive(&[(0.0, -48.0), (0.0, -6.0)], 10.0, base(3))));
    t.push((32, drive(&EAST, 10.0, base(3) + 1.0)));
    // 4: crossed between: B 1 s and a second B 0.5 s ahead of A; the second crosses
    // between the first and A. Then (A, second B) is a candidate at TTA 0.5 s: late.
    t.push((41, drive(&NORTH, 10.0, base(4))));
    t.push((42, drive(&EAST, 10.0, base(4) - 1.0)));
    t.push((43, drive(&EAST, 10.0, base(4) - 0.5)));
    // 5: not observed: B 2.5 s ahead; at its trigger A has been recorded for 2 steps.
    t.push((51, drive(&NORTH, 10.0, base(5))));
    t.push((52, drive(&EAST, 10.0, base(5) - 2.5)));
    let (dir, map, tf) = scene(&t, "vehicle_tracks_021.csv");
    let out = dir.path().join("data");
    let stdout = ok(&import(&[&tf], &map, &out, &["--zone", "Z01", "--name", "rej"]));
    let dom = out.join("rej-Z01");
    let rec = record(&dom);
    let (head, rows) = rejection_rows(&dom);
    assert_eq!(head, ["recording", "veh_a", "veh_b", "t_s", "filter", "value", "threshold", "unit", "detail"]);
    let per = assert_rows_match_counts(&rows, &rec);
    assert_eq!(per, BTreeMap::from([("crossed_between", 1), ("late", 2), ("not_interactive", 1), ("not_observed", 1), ("unresolved", 1)]), "{rows:#?}");
    // Every candidate is decided: kept or found, or one row.
    let found: u64 = rec["counts"]["found"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).sum();
    assert_eq!(rec["counts"]["candidates"].as_u64().unwrap(), found + rows.len() as u64, "{stdout}");
    assert_eq!(rec["counts"]["kept"], serde_json::json!([0, 1]));
    let row = |f: &str| rows.iter().filter(|r| r["filter"] == f).collect::<Vec<_>>();
    let num = |r: &BTreeMap<String, String>, k: &str| r[k].parse::<f64>().unwrap();
    for r in &rows {
        assert_eq!(r["recording"], "vehicle_tracks_021.csv");
        assert!(!r["veh_a"].contains(':') && !r["veh_b"].contains(':'), "track ids: {r:?}");
    }
    let ni = &row("not_interactive")[0];
    assert_eq!((ni["veh_a"].as_str(), ni["veh_b"].as_str(), ni["unit"].as_str()), ("11", "12", "s"));
    assert!(num(ni, "value") > 5.0 && num(ni, "threshold") == 5.0, "{ni:?}");
    let late = row("late");
    assert_eq!(late.iter().map(|r| (r["veh_a"].as_str(), r["veh_b"].as_str())).collect::<Vec<_>>(), vec![("21", "22"), ("41", "43")]);
    for (r, want) in late.iter().zip([0.975, 0.5]) {
        assert!((num(r, "value") - want).abs() < 0.06 && num(r, "threshold") == 1.5, "{r:?}");
    }
    let un = &row("unresolved")[0];
    assert_eq!((un["veh_a"].as_str(), un["detail"].as_str(), num(un, "threshold")), ("31", "A left without crossing", 60.0), "{un:?}");
    let cb = &row("crossed_between")[0];
    assert_eq!((cb["veh_a"].as_str(), cb["veh_b"].as_str(), num(cb, "value"), num(cb, "threshold"), cb["detail"].as_str()), ("41", "42", 1.0, 0.0, "43"), "{cb:?}");
    let no = &row("not_observed")[0];
    assert_eq!((no["veh_a"].as_str(), no["unit"].as_str(), num(no, "threshold")), ("51", "steps", 10.0));
    assert!(num(no, "value") < 10.0, "{no:?}");
    // On the recording's clock: the late pair (21, 22) is cut at its first step, when
    // both tracks start (3 + 80 s).
    assert!((num(late[0], "t_s") - base(2)).abs() < 0.11, "{:?}", late[0]);

    // Two recordings (the file twice): the second file's rows are the first's, on its
    // own clock and ids; twice the counts.
    let tf2 = dir.path().join("vehicle_tracks_022.csv");
    std::fs::copy(&tf, &tf2).unwrap();
    ok(&import(&[&tf, &tf2], &map, &out, &["--zone", "Z01", "--name", "two"]));
    let rec2 = record(&out.join("two-Z01"));
    let (_, rows2) = rejection_rows(&out.join("two-Z01"));
    let per2 = assert_rows_match_counts(&rows2, &rec2);
    assert!(per2.iter().all(|(k, n)| *n == 2 * per[k]), "{per2:?}");
    let strip = |rs: &[BTreeMap<String, String>], file: &str| rs.iter().filter(|r| r["recording"] == file).map(|r| r.iter().filter(|(k, _)| *k != "recording").map(|(k, v)| (k.clone(), v.clone())).collect::<Vec<_>>()).collect::<Vec<_>>();
    assert_eq!(strip(&rows2, "vehicle_tracks_022.csv"), strip(&rows, "vehicle_tracks_021.csv"));
    assert_eq!(strip(&rows2, "vehicle_tracks_021.csv"), strip(&rows, "vehicle_tracks_021.csv"));
}

#[test]
fn rejections_csv_of_a_simulated_domain_has_the_counts_of_its_domain_json() {
    let tmp = tempfile::tempdir().unwrap();
    let (ds, nets) = (tmp.path().join("ds"), tmp.path().join("nets"));
    let scen = common::scenario_with(tmp.path(), "paper.toml", "[extraction.few]\nsamples_per_class = 8\ntime_limit_s = 3000\n");
    common::run_bin(&["simulate", scen.to_str().unwrap(), "--preset", "few", "--domain", "FT-1", "--out", ds.to_str().unwrap(), "--nets", nets.to_str().unwrap()]);
    let dom = ds.join("FT-1");
    let rec = record(&dom);
    let (head, rows) = rejection_rows(&dom);
    assert_eq!(head, ["veh_a", "veh_b", "t_s", "filter", "value", "threshold", "unit", "detail"]);
    let per = assert_rows_match_counts(&rows, &rec);
    assert!(rows.len() >= 3 && per.values().filter(|n| **n > 0).count() >= 2, "too few rejections to check anything: {per:?}");
    // The rows' ids are vehicles of the run, and the value fails its threshold.
    for r in &rows {
        let (v, th) = (r["value"].parse::<f64>().unwrap(), r["threshold"].parse::<f64>().unwrap());
        let fails = match r["filter"].as_str() {
            // (values are rounded to 1e-3: one on the threshold failed it by less)
            "late" | "not_observed" => v <= th,
            _ => v >= th,
        };
        assert!(fails || r["filter"] == "unresolved", "{r:?}");
        assert!(!r["veh_a"].is_empty() && r["veh_a"] != r["veh_b"], "{r:?}");
    }
}

#[test]
fn balance_min_equalises_each_zones_classes_and_keeps_the_counts_before() {
    // Three pass pairs (B later) and one yield pair.
    let (dir, map, tf) = scene(&pairs(10.0, &[1.0, 1.5, -1.0, 1.2]), "vehicle_tracks_023.csv");
    let out = dir.path().join("data");
    let stdout = ok(&import(&[&tf], &map, &out, &["--zone", "Z01", "--name", "bal", "--balance", "min"]));
    assert!(stdout.contains("kept 1 yield / 1 pass (balanced from 1 yield / 3 pass)"), "{stdout}");
    let dom = out.join("bal-Z01");
    let rec = record(&dom);
    assert_eq!(rec["balance"], serde_json::json!({ "mode": "min", "before": [1, 3], "after": [1, 1] }));
    assert_eq!(rec["counts"]["kept"], serde_json::json!([1, 1]));
    assert_eq!(rec["counts"]["found"], serde_json::json!([1, 3]));
    let samples = read_domain(&dom).unwrap();
    assert_eq!(samples.iter().filter(|s| s.label == Label::Pass).count(), 1);
    assert_eq!(samples.iter().filter(|s| s.label == Label::Yield).count(), 1);
    // Same input, same subset.
    let again = dir.path().join("again");
    ok(&import(&[&tf], &map, &again, &["--zone", "Z01", "--name", "bal", "--balance", "min"]));
    assert_eq!(common::tree(&dom), common::tree(&again.join("bal-Z01")));
    // Without balancing every pair is kept; a per-zone count caps that zone's classes.
    ok(&import(&[&tf], &map, &out, &["--zone", "Z01", "--name", "all"]));
    let rec = record(&out.join("all-Z01"));
    assert_eq!(rec["balance"], serde_json::json!({ "mode": "none", "before": [1, 3], "after": [1, 3] }));
    ok(&import(&[&tf], &map, &out, &["--zone", "Z01", "--name", "cap", "--samples-per-class", "5,Z01=2"]));
    let rec = record(&out.join("cap-Z01"));
    assert_eq!((rec["samples_per_class"].as_u64(), &rec["counts"]["kept"]), (Some(2), &serde_json::json!([1, 2])));
    // A zone that is not chosen, or a bad number: one error naming the flag and the item.
    for (spec, want) in [("Z02=3", "Z02 is not a chosen zone"), ("3,4", "a second number"), ("Z01=0", "at least 1"), ("x", "not a whole number")] {
        let o = import(&[&tf], &map, &dir.path().join("bad"), &["--zone", "Z01", "--samples-per-class", spec]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && stderr.contains("--samples-per-class") && stderr.contains(want), "{spec}: {stderr}");
        assert!(!dir.path().join("bad").exists());
    }
}

#[test]
fn an_extraction_setting_out_of_range_is_one_error_naming_the_flag_or_file_and_field() {
    let fx = fixtures();
    let fmap = fx.join("TestScenarioForScripts.osm");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let err = |extra: &[&str]| {
        let o = import(&[&fx], &fmap, &out, &[&["--list-zones"], extra].concat());
        assert!(!o.status.success(), "{extra:?} accepted");
        assert!(!out.exists(), "{extra:?}: something was written");
        let e = String::from_utf8_lossy(&o.stderr).trim().to_string();
        assert_eq!(e.lines().count(), 1, "not one line: {e}");
        e
    };
    let e = err(&["--trigger-tta-s", "50"]);
    assert!(e.contains("--trigger-tta-s: trigger_tta_s: must be in [0.1, 30], got 50"), "{e}");
    let e = err(&["--trigger-tta-s", "0.3"]);
    assert!(e.contains("default: trigger_tolerance_s: must be in [0, 0.3], got 0.5") && e.contains("--trigger-tolerance-s"), "{e}");
    let e = err(&["--max-resolve-s", "0"]);
    assert!(e.contains("--max-resolve-s: max_resolve_s"), "{e}");
    let f = tmp.path().join("horizon.toml");
    std::fs::write(&f, "trigger_tta_s = 0.05\n").unwrap();
    let e = err(&["--extraction", f.to_str().unwrap()]);
    assert!(e.contains(&format!("{}: trigger_tta_s: must be in [0.1, 30], got 0.05", f.display())), "{e}");
    std::fs::write(&f, "trigger_tta_s = \"4 s\"\n").unwrap();
    let e = err(&["--extraction", f.to_str().unwrap()]);
    assert!(e.contains(&format!("{}: trigger_tta_s: invalid type", f.display())), "{e}");
    std::fs::write(&f, "horizon_s = 4\n").unwrap();
    let e = err(&["--extraction", f.to_str().unwrap()]);
    assert!(e.contains(&format!("{}: horizon_s: unknown key", f.display())) && e.contains("trigger_tta_s"), "{e}");
    let e = err(&["--extraction", tmp.path().join("none.toml").to_str().unwrap()]);
    assert!(e.contains("none.toml: file:"), "{e}");

    // A good file, a flag over it: both recorded in domain.json.
    let (dir, map, tf) = scene(&pairs(10.0, &[1.0, -1.0]), "vehicle_tracks_024.csv");
    let f = dir.path().join("ext.toml");
    std::fs::write(&f, "trigger_tta_s = 50\nmax_arrival_gap_s = 4\n").unwrap();
    let data = dir.path().join("data");
    ok(&import(&[&tf], &map, &data, &["--zone", "Z01", "--name", "f", "--extraction", f.to_str().unwrap(), "--trigger-tta-s", "3"]));
    let rec = record(&data.join("f-Z01"));
    assert_eq!((rec["extraction"]["trigger_tta_s"].as_f64(), rec["extraction"]["max_arrival_gap_s"].as_f64()), (Some(3.0), Some(4.0)));

    // A flag for every key a suite's preset accepts.
    let o = Command::new(bin()).args(["import", "interaction", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    for k in ExtractConfig::keys() {
        assert!(help.contains(&ctsdg_sim::extract::settings::flag_of(&k)), "no flag for {k}: {help}");
    }
}
