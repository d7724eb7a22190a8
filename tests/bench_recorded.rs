//! Recorded domains in benchmark suites (issue 14.2): a tiny suite whose splits mix two
//! recorded domains (imported with the real `import interaction` from hand-made
//! INTERACTION tracks on a hand-made lanelet2 map) with simulated ones (real SUMO):
//! train on simulated and test on recorded, train on recorded and test on recorded,
//! train on both; real training, the table's recorded rows, closed loop skipped on
//! recorded targets; job keys that follow the recorded files; bad entries.
//!
//! The recorded domains come from [`recorded_domain`]: switch its body to the
//! `export interaction` round trip of a simulated domain when that lands.
mod bench_support;
use bench_support::*;
use ctsdg_sim::math::Vec2;
use ctsdg_sim::recorded::projection::UtmProjector;
use ctsdg_sim::recorded::tracks::Frame;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Inverse of the importer's projection by Newton's method, so that the test map can
/// be written in metric coordinates.
fn inverse(proj: &UtmProjector, x: f64, y: f64) -> (f64, f64) {
    let (mut lat, mut lon) = (y / 110_574.0, x / 111_320.0);
    for _ in 0..20 {
        let (fx, fy) = proj.forward(lat, lon);
        let h = 1e-7;
        let (ax, ay) = proj.forward(lat + h, lon);
        let (bx, by) = proj.forward(lat, lon + h);
        let (j11, j12, j21, j22) = ((ax - fx) / h, (bx - fx) / h, (ay - fy) / h, (by - fy) / h);
        let det = j11 * j22 - j12 * j21;
        let (rx, ry) = (x - fx, y - fy);
        lat += (j22 * rx - j12 * ry) / det;
        lon += (-j21 * rx + j11 * ry) / det;
    }
    (lat, lon)
}

/// A lanelet2 map of a crossing: lanelets 100 -> 101 eastbound along y = 0, lanelet 200
/// northbound along x = 0, crossing 101 at the origin; 200 yields (stop sign).
fn crossing_map() -> String {
    let proj = UtmProjector::interaction();
    let lanes: [(i64, [(f64, f64); 2], [(f64, f64); 2]); 3] = [
        (100, [(-60.0, 1.5), (-2.0, 1.5)], [(-60.0, -1.5), (-2.0, -1.5)]),
        (101, [(-2.0, 1.5), (60.0, 1.5)], [(-2.0, -1.5), (60.0, -1.5)]),
        (200, [(-1.5, -60.0), (-1.5, 60.0)], [(1.5, -60.0), (1.5, 60.0)]),
    ];
    let (mut nodes, mut ways, mut rels) = (String::new(), String::new(), String::new());
    let mut nid = 1;
    for (id, l, r) in &lanes {
        for (k, pts) in [(1, l), (2, r)] {
            ways.push_str(&format!("<way id=\"{}\">", id * 10 + k));
            for &(x, y) in pts.iter() {
                let (lat, lon) = inverse(&proj, x, y);
                nodes.push_str(&format!("<node id=\"{nid}\" lat=\"{lat:.12}\" lon=\"{lon:.12}\"/>\n"));
                ways.push_str(&format!("<nd ref=\"{nid}\"/>"));
                nid += 1;
            }
            ways.push_str("<tag k=\"type\" v=\"line_thin\"/></way>\n");
        }
        let reg = if *id == 200 { "<member type=\"relation\" ref=\"9001\" role=\"regulatory_element\"/>" } else { "" };
        rels.push_str(&format!(
            "<relation id=\"{id}\"><member type=\"way\" ref=\"{}\" role=\"left\"/><member type=\"way\" ref=\"{}\" role=\"right\"/>{reg}<tag k=\"type\" v=\"lanelet\"/><tag k=\"subtype\" v=\"road\"/><tag k=\"one_way\" v=\"yes\"/></relation>\n",
            id * 10 + 1,
            id * 10 + 2
        ));
    }
    let extra = concat!(
        "<node id=\"8001\" lat=\"-0.00002\" lon=\"-0.00002\"/><node id=\"8002\" lat=\"-0.00002\" lon=\"-0.00003\"/>",
        "<way id=\"7001\"><nd ref=\"8001\"/><nd ref=\"8002\"/><tag k=\"type\" v=\"traffic_sign\"/><tag k=\"subtype\" v=\"de206\"/></way>\n",
        "<relation id=\"9001\"><member type=\"relation\" ref=\"101\" role=\"right_of_way\"/><member type=\"relation\" ref=\"200\" role=\"yield\"/><member type=\"way\" ref=\"7001\" role=\"refers\"/><tag k=\"type\" v=\"regulatory_element\"/><tag k=\"subtype\" v=\"right_of_way\"/></relation>\n",
    );
    format!("<?xml version=\"1.0\"?>\n<osm version=\"0.6\" generator=\"test\">\n{nodes}{ways}{rels}{extra}</osm>\n")
}

/// 10 Hz frames from `a` to `b` at `v` m/s.
fn frames(a: (f64, f64), b: (f64, f64), v: f64, t0: f64) -> Vec<Frame> {
    let (a, b) = (Vec2::new(a.0, a.1), Vec2::new(b.0, b.1));
    let dir = (b - a) / (b - a).norm();
    let n = ((b - a).norm() / (v * 0.1)).round() as usize;
    (0..n).map(|k| Frame { frame_id: k as u64 + 1, t_s: t0 + 0.1 * k as f64, pos: a + (b - a) * (k as f64 / n as f64), vel: dir * v, psi_rad: dir.y.atan2(dir.x) }).collect()
}

/// `pairs` encounters 25 s apart of a northbound car (path A, stop sign) and an
/// eastbound one (path B) starting `dt` later, `dt` alternating in sign (so both
/// classes), A at `v_a` and B at `v_b` m/s, as an INTERACTION track file.
fn tracks_csv(pairs: usize, v_a: f64, v_b: f64) -> String {
    let mut s = String::from("track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n");
    for i in 0..pairs {
        let mag = 0.5 + 0.9 * ((i * 7) % 11) as f64 / 10.0;
        let dt = if i % 2 == 0 { mag } else { -mag };
        let base = 5.0 + 25.0 * i as f64;
        // Each reaches the crossing point 5 s after it starts: B crosses `dt` after A.
        let (ta, tb) = (base, base + dt);
        for (id, fr) in [(2 * i + 1, frames((0.0, -5.0 * v_a), (0.0, 55.0), v_a, ta)), (2 * i + 2, frames((-5.0 * v_b, 0.0), (55.0, 0.0), v_b, tb))] {
            for f in fr {
                s += &format!("{id},{},{},car,{:.3},{:.3},{:.3},{:.3},{:.4},4.5,1.8\n", (f.t_s * 10.0).round() as u64, (f.t_s * 1000.0).round() as u64, f.pos.x, f.pos.y, f.vel.x, f.vel.y, f.psi_rad);
            }
        }
    }
    s
}

/// Makes a recorded dataset domain `dataset/<name>-Z01` and returns its directory:
/// hand-made tracks (`pairs` encounters, speeds `v_a`, `v_b`) on the crossing map,
/// imported with the real `ctsdg-sim import interaction`. Swap the body for the
/// `export interaction` round trip of a simulated domain to test on exported data.
fn recorded_domain(work: &Path, name: &str, pairs: usize, v_a: f64, v_b: f64) -> PathBuf {
    let src = work.join(format!("{name}-src"));
    std::fs::create_dir_all(&src).unwrap();
    let map = src.join("crossing.osm");
    std::fs::write(&map, crossing_map()).unwrap();
    let tracks = src.join("vehicle_tracks_000.csv");
    std::fs::write(&tracks, tracks_csv(pairs, v_a, v_b)).unwrap();
    let dataset = work.join("recorded");
    let o = Command::new(bin()).args(["import", "interaction", "--tracks"]).arg(&tracks).arg("--map").arg(&map).arg("--out").arg(&dataset).args(["--zone", "Z01", "--name", name]).output().unwrap();
    assert!(o.status.success(), "import: {}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let dir = dataset.join(format!("{name}-Z01"));
    let s = ctsdg_sim::dataset::read_domain(&dir).unwrap();
    let pass = s.iter().filter(|x| x.label == ctsdg_sim::dataset::Label::Pass).count();
    assert!(pass > 0 && pass < s.len(), "{name}: both classes wanted, {pass} pass of {}", s.len());
    dir
}

/// The tiny suite's domains A and B plus `[[recorded]]` entries (name, directory
/// relative to the suite file), with `benchmark` as its section.
fn mixed_suite(dir: &Path, recorded: &[(&str, &str)], benchmark: &str) -> PathBuf {
    let tiny = tiny_suite(dir, "");
    let text = std::fs::read_to_string(&tiny).unwrap();
    // Keep A and B only (C is not needed).
    let cut = text.find("[[domain]]\nname = \"C\"").unwrap();
    let ext = text.find("\n[extraction.tiny]").unwrap();
    let mut s = format!("{}{}", &text[..cut], &text[ext..]);
    for (name, path) in recorded {
        s += &format!("\n[[recorded]]\nname = \"{name}\"\ndataset = \"{path}\"\n");
    }
    s += benchmark;
    let p = dir.join("mixed.toml");
    std::fs::write(&p, s).unwrap();
    p
}

const MIXED: &str = r#"
[benchmark]
seeds = 2
methods = ["erm", "cv-tta"]
preset = "tiny"
[[benchmark.split]]
source = ["A"]
target = ["rec1"]
[[benchmark.split]]
source = ["rec1"]
target = ["rec2"]
[[benchmark.split]]
source = ["A", "rec1"]
target = ["rec2"]
[[benchmark.split]]
source = ["A", "rec1"]
target = ["B"]
[benchmark.training.tiny]
max_epochs = 4
patience = 2
batch_size = 16
[benchmark.in_domain]
methods = ["erm"]
targets = ["rec2"]
[benchmark.tsne]
methods = ["erm"]
split = 2
points_per_domain = 10
"#;

#[test]
fn a_split_grid_mixing_recorded_and_simulated_domains_runs_end_to_end() {
    let tmp = tempfile::tempdir().unwrap();
    let rec1 = recorded_domain(tmp.path(), "rec1", 16, 10.0, 10.0);
    let rec2 = recorded_domain(tmp.path(), "rec2", 16, 8.0, 11.0);
    let suite = mixed_suite(tmp.path(), &[("rec1", "recorded/rec1-Z01"), ("rec2", "recorded/rec2-Z01")], MIXED);
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    let rec_before = [std::fs::read(rec1.join("windows.csv")).unwrap(), std::fs::read(rec2.join("interactions.csv")).unwrap()];
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    let stdout = String::from_utf8_lossy(&o.stdout);
    // 4 splits x 2 methods x 2 seeds + 2 in-domain seeds.
    assert!(stdout.contains("18 jobs: 18 run now, 0 already done, 0 failed"), "{stdout}");
    // Only the simulated domains were simulated; the recorded files are untouched.
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("simulating 2 domain(s) (A, B)"), "{stderr}");
    assert!(!data.join("rec1").exists() && !data.join("rec2").exists());
    assert_eq!(rec_before, [std::fs::read(rec1.join("windows.csv")).unwrap(), std::fs::read(rec2.join("interactions.csv")).unwrap()]);

    // Every job ok, scored on every window of its target, recorded ones included.
    let windows = |d: &Path| ctsdg_sim::dataset::read_domain(d).unwrap().len() as u64;
    let lines = result_lines(&out);
    assert_eq!(lines.len(), 18);
    for l in &lines {
        assert_eq!(l["status"], "ok", "{l}");
        let split = l["split"].as_str().unwrap();
        let n = l["offline"]["n"].as_u64().unwrap();
        match split.rsplit(" / ").next().unwrap() {
            "rec1" => assert_eq!(n, windows(&rec1)),
            "rec2" => assert_eq!(n, windows(&rec2)),
            _ if split.starts_with("in-domain") => assert!(n > 0 && n < windows(&rec2)),
            _ => assert_eq!(n, windows(&data.join("B"))),
        }
        // Per-domain scores carry the suite's name of the recorded domain.
        for d in l["offline"]["per_domain"].as_object().unwrap().keys() {
            assert!(["rec1", "rec2", "B"].contains(&d.as_str()), "{d}");
        }
    }
    // cv-tta is a rule: on the recorded domains (constant speeds) it is exact.
    for l in lines.iter().filter(|l| l["method"] == "cv-tta" && l["split"].as_str().unwrap().ends_with("rec2")) {
        assert_eq!(l["offline"]["accuracy"].as_f64().unwrap(), 1.0, "{l}");
    }

    // bench.json: the recorded directories relative to the output directory.
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    assert_eq!(plan["recorded"]["rec1"], "../recorded/rec1-Z01");
    assert_eq!(plan["config"]["recorded"], serde_json::json!(["rec1", "rec2"]));

    // The table: recorded domains marked, one row per split plus the in-domain rows.
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let (header, rows) = markdown_table(&readme, "Target accuracy");
    assert_eq!(header, ["Source / Target", "erm", "cv-tta (reference)"], "{readme}");
    let labels: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        labels,
        [
            "A / rec1 (recorded)",
            "rec1 (recorded) / rec2 (recorded)",
            "A,rec1 (recorded) / rec2 (recorded)",
            "A,rec1 (recorded) / B",
            "Average",
            "in-domain rec2 (recorded)",
            "gap rec2 (recorded) (in-domain - LODO)"
        ],
        "{readme}"
    );
    for r in &rows[..4] {
        assert!(r[1..].iter().all(|c| unmarked(c).ends_with("n=2")), "{r:?}");
    }
    assert!(readme.contains("Domains: recorded") && readme.contains("rec1 (`../recorded/rec1-Z01`)") && readme.contains("simulated: A, B"), "{readme}");
    let csv = std::fs::read_to_string(out.join("tables/accuracy.csv")).unwrap();
    assert!(csv.contains("A / rec1 (recorded)"), "{csv}");
    // The t-SNE figure read the recorded domains' windows from their directories.
    assert!(out.join("plots/tsne-erm.svg").is_file(), "{readme}");

    // A rerun runs nothing.
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    assert!(String::from_utf8_lossy(&o.stdout).contains("18 jobs: 0 run now, 18 already done"), "{}", String::from_utf8_lossy(&o.stdout));
}

/// The plan's job keys with the recorded domains fingerprinted as `bench` does and
/// made-up fingerprints for the simulated ones.
fn keys_of(suite: &Path) -> Vec<(String, ctsdg_sim::bench::JobSpec)> {
    use ctsdg_sim::bench::{data, plan, BenchConfig};
    let s = ctsdg_sim::scenario::load(suite).unwrap();
    let cfg = BenchConfig::load(&s, None).unwrap();
    let rec = data::check_recorded(&s, &cfg.recorded_used(&s)).unwrap();
    let mut fp: std::collections::BTreeMap<String, String> = s.domains.iter().map(|d| (d.name.clone(), format!("hash-{}", d.name))).collect();
    fp.extend(rec.into_iter().map(|(d, r)| (d, r.fingerprint)));
    plan::jobs(&s.name, s.seed, &cfg, &fp).into_iter().map(|j| (j.key, j.spec)).collect()
}

#[test]
fn changing_a_recorded_file_changes_the_keys_of_exactly_the_jobs_that_read_it() {
    let tmp = tempfile::tempdir().unwrap();
    let rec1 = recorded_domain(tmp.path(), "rec1", 8, 10.0, 10.0);
    recorded_domain(tmp.path(), "rec2", 8, 8.0, 11.0);
    let closed = format!("{MIXED}[benchmark.closed_loop]\nmethods = [\"erm\"]\nduration_s = 60\n");
    let suite = mixed_suite(tmp.path(), &[("rec1", "recorded/rec1-Z01"), ("rec2", "recorded/rec2-Z01")], &closed);
    let before = keys_of(&suite);
    // Closed loop only where the target is simulated (A,rec1 / B): 2 seeds.
    let cl: Vec<&ctsdg_sim::bench::JobSpec> = before.iter().map(|(_, s)| s).filter(|s| s.kind == ctsdg_sim::bench::JobKind::ClosedLoop).collect();
    assert_eq!(cl.len(), 2);
    assert!(cl.iter().all(|s| s.target == ["B"]));
    let cfg = ctsdg_sim::bench::BenchConfig::load(&ctsdg_sim::scenario::load(&suite).unwrap(), None).unwrap();
    assert_eq!(cfg.closed_loop.unwrap().skipped_splits, ["A / rec1", "rec1 / rec2", "A,rec1 / rec2"]);

    // Drop rec1's last window (from both files, as a re-import with fewer tracks would).
    let last_id = {
        let text = std::fs::read_to_string(rec1.join("interactions.csv")).unwrap();
        let last = text.lines().last().unwrap().to_string();
        std::fs::write(rec1.join("interactions.csv"), &text[..text.len() - last.len() - 1]).unwrap();
        last.split(',').next().unwrap().to_string()
    };
    let w = std::fs::read_to_string(rec1.join("windows.csv")).unwrap();
    let kept: Vec<&str> = w.lines().filter(|l| !l.starts_with(&format!("{last_id},"))).collect();
    std::fs::write(rec1.join("windows.csv"), kept.join("\n") + "\n").unwrap();
    let after = keys_of(&suite);
    assert_eq!(before.len(), after.len());
    let mut changed = 0;
    for ((kb, sb), (ka, sa)) in before.iter().zip(&after) {
        assert_eq!((&sb.split, &sb.method, sb.seed_index, sb.kind), (&sa.split, &sa.method, sa.seed_index, sa.kind));
        let reads_rec1 = sb.source.iter().chain(&sb.target).any(|d| d == "rec1");
        assert_eq!(kb != ka, reads_rec1, "{} {} seed {}", sb.split, sb.method, sb.seed_index);
        changed += usize::from(reads_rec1);
    }
    // A / rec1, rec1 / rec2, A,rec1 / rec2, A,rec1 / B: 4 x 2 x 2, and 2 closed-loop.
    assert_eq!(changed, 18);
}

#[test]
fn bad_recorded_entries_get_one_error_naming_the_file_the_entry_and_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    let bench = "[benchmark]\nmethods = [\"cv-tta\"]\nseeds = 1\npreset = \"tiny\"\n[[benchmark.split]]\nsource = [\"A\"]\ntarget = [\"rec\"]\n";
    let fails = |suite: &Path| -> String {
        let o = bench_cmd(suite, &out, &data, &nets).output().unwrap();
        assert!(!o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    // A directory that does not exist: refused before anything is simulated.
    let suite = mixed_suite(tmp.path(), &[("rec", "nowhere/rec")], bench);
    let e = fails(&suite);
    assert!(e.contains("mixed.toml") && e.contains("[[recorded]] rec: dataset:") && e.contains("'nowhere/rec'") && e.contains("is not a directory"), "{e}");
    assert!(!data.exists(), "nothing simulated");
    // The Slurm executor checks the entry at submission, before it queues a prepare
    // job (and before it looks for sbatch: the suite is wrong wherever it runs).
    let o = bench_cmd(&suite, &out, &data, &nets).args(["--executor", "slurm"]).output().unwrap();
    assert!(!o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("[[recorded]] rec: dataset:") && e.contains("is not a directory"), "{e}");
    assert!(!data.exists() && !out.join("slurm").join("submitted.json").exists(), "nothing submitted");
    // A directory that is not a dataset domain (a dataset of domains, say).
    std::fs::create_dir_all(tmp.path().join("empty")).unwrap();
    let suite = mixed_suite(tmp.path(), &[("rec", "empty")], bench);
    let e = fails(&suite);
    assert!(e.contains("[[recorded]] rec: dataset:") && e.contains("no interactions.csv") && e.contains("import interaction"), "{e}");
    // A malformed file: the CSV error is named.
    let bad = tmp.path().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("interactions.csv"), "sample_id,domain\nx,y\n").unwrap();
    std::fs::write(bad.join("windows.csv"), "").unwrap();
    let suite = mixed_suite(tmp.path(), &[("rec", "bad")], bench);
    let e = fails(&suite);
    assert!(e.contains("[[recorded]] rec: dataset:") && e.contains("not a readable dataset domain") && e.contains("interactions.csv"), "{e}");
    // A name that clashes with a [[domain]], and a missing field: at load time.
    let suite = mixed_suite(tmp.path(), &[("A", "bad")], bench);
    let e = fails(&suite);
    assert!(e.contains("mixed.toml") && e.contains("[[recorded]] A: name:") && e.contains("also the name of a [[domain]]"), "{e}");
    let text = std::fs::read_to_string(&suite).unwrap().replace("dataset = \"bad\"", "datset = \"bad\"");
    std::fs::write(&suite, text).unwrap();
    let e = fails(&suite);
    assert!(e.contains("[[recorded]] A:") && e.contains("datset"), "{e}");
    // A split naming a recorded domain that the suite does not have.
    let suite = mixed_suite(tmp.path(), &[], bench);
    let e = fails(&suite);
    assert!(e.contains("benchmark.split[0].target") && e.contains("no domain 'rec'"), "{e}");
}
