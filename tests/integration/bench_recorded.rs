//! Recorded domains in benchmark suites: a tiny suite whose splits mix two
//! recorded domains (from the round trip: two simulated merge domains written as
//! INTERACTION tracks and lanelet2 maps by `export interaction` and read back by
//! `import interaction`) with simulated ones (real SUMO):
//! train on simulated and test on recorded, train on recorded and test on recorded,
//! train on both; real training, the table's recorded rows, closed loop skipped on
//! recorded targets; job keys that follow the recorded files; bad entries.
use crate::bench_support;
use bench_support::*;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Two small merge domains (real SUMO) to export as recorded traffic: each at 300 s
/// gives both classes (about 10 windows each at seed 7).
const SOURCE: &str = r#"
[suite]
name = "recorded-src"
seed = 7

[[domain]]
name = "m1"
speed_limit = "50 km/h"
rule = "yield"
duration_s = 300
paths = { intersect_angle_deg = 20, length_m = 150 }
topology = { kind = "merge", lanes_before = 1, lanes_after = 1, downstream_length_m = 100 }
demand = { veh_per_hour = 700 }
drivers = { types = 4, sigma = { uniform = [0.3, 0.6] }, tau = { uniform = [1.0, 1.6] } }

[[domain]]
name = "m2"
speed_limit = "50 km/h"
rule = "yield"
duration_s = 300
paths = { intersect_angle_deg = 30, length_m = 150 }
topology = { kind = "merge", lanes_before = 1, lanes_after = 1, downstream_length_m = 100 }
demand = { veh_per_hour = 900 }
drivers = { types = 4, sigma = { uniform = [0.3, 0.6] }, tau = { uniform = [1.0, 1.6] } }

[extraction.all]
samples_per_class = 100000
time_limit_s = 300
"#;

fn run_bin(args: &[&std::ffi::OsStr]) {
    let o = Command::new(bin()).args(args).output().unwrap();
    assert!(o.status.success(), "ctsdg-sim {args:?}: {}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
}

/// The recorded dataset domains rec1 and rec2 under `work/recorded/`, from the round
/// trip: [`SOURCE`]'s domains m1 and m2 simulated, written as INTERACTION tracks and
/// lanelet2 maps by `export interaction`, and read back by `import interaction` at the
/// zone the export names. Returns (rec1, rec2) and their paths relative to `work`.
fn recorded_domains(work: &Path) -> [(PathBuf, String); 2] {
    let scen = work.join("recorded-src.toml");
    std::fs::write(&scen, SOURCE).unwrap();
    let (ds, nets, dataset) = (work.join("sim-src"), work.join("nets-src"), work.join("recorded"));
    let os = |s: &str| std::ffi::OsString::from(s);
    run_bin(&[&os("simulate"), scen.as_os_str(), &os("--preset"), &os("all"), &os("--out"), ds.as_os_str(), &os("--nets"), nets.as_os_str()]);
    [("m1", "rec1"), ("m2", "rec2")].map(|(domain, name)| {
        let ex = work.join(format!("export-{domain}"));
        run_bin(&[&os("export"), &os("interaction"), &os("--dataset"), ds.as_os_str(), &os("--domain"), &os(domain), &os("--out"), ex.as_os_str()]);
        let rec = ctsdg_sim::recorded::export::load_record(&ex).unwrap();
        run_bin(&[&os("import"), &os("interaction"), &os("--tracks"), ex.as_os_str(), &os("--map"), ex.join(&rec.map_file).as_os_str(), &os("--out"), dataset.as_os_str(), &os("--zone"), &os(&rec.zone), &os("--name"), &os(name)]);
        let dir = only_subdir(&dataset, &format!("{name}-"));
        let rel = format!("recorded/{}", dir.file_name().unwrap().to_string_lossy());
        let s = ctsdg_sim::dataset::read_domain(&dir).unwrap();
        let pass = s.iter().filter(|x| x.label == ctsdg_sim::sample::Label::Pass).count();
        assert!(pass > 0 && pass < s.len(), "{name}: both classes wanted, {pass} pass of {}", s.len());
        (dir, rel)
    })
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


/// The one directory in `dir` whose name starts with `prefix` (an imported domain is
/// named by the movement pair its zone resolved to).
fn only_subdir(dir: &Path, prefix: &str) -> PathBuf {
    let found: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir() && p.file_name().unwrap().to_string_lossy().starts_with(prefix)).collect();
    assert_eq!(found.len(), 1, "{}: domains {prefix}*: {found:?}", dir.display());
    found.into_iter().next().unwrap()
}

#[test]
fn a_split_grid_mixing_recorded_and_simulated_domains_runs_end_to_end() {
    let tmp = tempfile::tempdir().unwrap();
    let [(rec1, rel1), (rec2, rel2)] = recorded_domains(tmp.path());
    let suite = mixed_suite(tmp.path(), &[("rec1", &rel1), ("rec2", &rel2)], MIXED);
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
    // cv-tta is a rule (no training): on rec2 every split and seed scores the same.
    let cv: Vec<f64> = lines.iter().filter(|l| l["method"] == "cv-tta" && l["split"].as_str().unwrap().ends_with("rec2")).map(|l| l["offline"]["accuracy"].as_f64().unwrap()).collect();
    assert_eq!(cv.len(), 4);
    assert!(cv.iter().all(|a| *a == cv[0] && (0.0..=1.0).contains(a)), "{cv:?}");

    // bench.json: the recorded directories relative to the output directory.
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    assert_eq!(plan["recorded"]["rec1"], format!("../{rel1}"));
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
            "listed-splits gap rec2 (recorded) (in-domain - listed splits)"
        ],
        "{readme}"
    );
    for r in &rows[..4] {
        assert!(r[1..].iter().all(|c| unmarked(c).ends_with("n=2")), "{r:?}");
    }
    assert!(readme.contains("Domains: recorded") && readme.contains(&format!("rec1 (`../{rel1}`)")) && readme.contains("simulated: A, B"), "{readme}");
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
    let rec = data::check_recorded(&s, &cfg.recorded_used(&s), std::path::Path::new("/nonexistent")).unwrap();
    let mut fp: std::collections::BTreeMap<String, String> = s.domains.iter().map(|d| (d.name.clone(), format!("hash-{}", d.name))).collect();
    fp.extend(rec.into_iter().map(|(d, r)| (d, r.fingerprint)));
    plan::jobs(&s.name, s.seed, &cfg, &fp).into_iter().map(|j| (j.key, j.spec)).collect()
}

#[test]
fn changing_a_recorded_file_changes_the_keys_of_exactly_the_jobs_that_read_it() {
    let tmp = tempfile::tempdir().unwrap();
    let [(rec1, rel1), (_, rel2)] = recorded_domains(tmp.path());
    let closed = format!("{MIXED}[benchmark.closed_loop]\nmethods = [\"erm\"]\nduration_s = 60\n");
    let suite = mixed_suite(tmp.path(), &[("rec1", &rel1), ("rec2", &rel2)], &closed);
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

/// The raw inputs of [`SOURCE`]'s domain m1 as recorded traffic: simulated, written as
/// INTERACTION tracks and a lanelet2 map by `export interaction`. Returns (tracks
/// directory, map file, zone id).
fn exported_scene(work: &Path) -> (PathBuf, PathBuf, String) {
    let scen = work.join("recorded-src.toml");
    std::fs::write(&scen, SOURCE).unwrap();
    let (ds, nets, ex) = (work.join("sim-src"), work.join("nets-src"), work.join("export-m1"));
    let os = |s: &str| std::ffi::OsString::from(s);
    run_bin(&[&os("simulate"), scen.as_os_str(), &os("--preset"), &os("all"), &os("--out"), ds.as_os_str(), &os("--nets"), nets.as_os_str()]);
    run_bin(&[&os("export"), &os("interaction"), &os("--dataset"), ds.as_os_str(), &os("--domain"), &os("m1"), &os("--out"), ex.as_os_str()]);
    let rec = ctsdg_sim::recorded::export::load_record(&ex).unwrap();
    (ex.clone(), ex.join(&rec.map_file), rec.zone)
}

/// A `[[sweep]]` over the horizon whose base is a recorded entry with raw inputs.
/// `extraction`: the entry's extraction table's keys (inline, `trigger_tta_s = 2.0, ...`).
fn raw_sweep_suite(dir: &Path, tracks: &Path, map: &Path, zone: &str, extraction: &str, extra: &str) -> PathBuf {
    let bench = format!(
        r#"
[[sweep]]
name = "raw-{{value}}"
vary = "extraction.trigger_tta_s"
values = [2.0, 3.0]
[sweep.base]
tracks = "{}"
map = "{}"
zone = "{zone}"
extraction = {{ {extraction} }}
{extra}
[benchmark]
seeds = 1
methods = ["erm", "cv-tta"]
preset = "tiny"
[[benchmark.split]]
source = ["A"]
each_target = ["raw-2", "raw-3"]
[benchmark.training.tiny]
max_epochs = 2
"#,
        tracks.display(),
        map.display()
    );
    mixed_suite(dir, &[], &bench)
}

fn plan_keys(out: &Path) -> Vec<(String, String)> {
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).unwrap()).unwrap();
    plan["jobs"].as_array().unwrap().iter().map(|j| (j["spec"]["split"].as_str().unwrap().to_string() + " " + j["spec"]["method"].as_str().unwrap(), j["key"].as_str().unwrap().to_string())).collect()
}

#[test]
fn a_recorded_entry_with_raw_inputs_is_imported_by_bench_at_each_swept_horizon() {
    let tmp = tempfile::tempdir().unwrap();
    let (tracks, map, zone) = exported_scene(tmp.path());
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    let suite = raw_sweep_suite(tmp.path(), &tracks, &map, &zone, "trigger_tta_s = 2.0", "");
    run_ok(bench_cmd(&suite, &out, &data, &nets));

    // Each member imported into the data directory at its own horizon, as the
    // importer writes a domain, with what it was made from.
    let mut windows = Vec::new();
    for (name, t) in [("raw-2", 2.0), ("raw-3", 3.0)] {
        let dir = data.join(name);
        let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("domain.json")).unwrap()).unwrap();
        assert_eq!(rec["extraction"]["trigger_tta_s"], t, "{name}");
        assert_eq!(rec["zone"]["id"], zone.split(':').next().unwrap());
        assert_eq!(rec["samples_per_class"], 12, "the preset's samples per class");
        let stamp: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("import.json")).unwrap()).unwrap();
        assert_eq!(stamp["extraction"]["trigger_tta_s"], t);
        let s = ctsdg_sim::dataset::read_domain(&dir).unwrap();
        assert!(!s.is_empty(), "{name}: windows");
        assert!(s.iter().all(|x| (x.window_end_tta_s - t).abs() <= 0.5 + 1e-9), "{name}: cut at its horizon (within the trigger tolerance)");
        windows.push(std::fs::read(dir.join("windows.csv")).unwrap());
    }
    assert_ne!(windows[0], windows[1], "another horizon, other windows");
    let lines = result_lines(&out);
    assert_eq!(lines.len(), 4);
    assert!(lines.iter().all(|l| l["status"] == "ok"), "{lines:?}");
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    let (_, rows) = markdown_table(&readme, "Target accuracy (%) by extraction.trigger_tta_s");
    assert_eq!(rows.iter().map(|r| r[0].as_str()).collect::<Vec<_>>(), ["2", "3", "Average"], "{readme}");

    // A rerun imports nothing and runs nothing.
    let stamp_time = std::fs::metadata(data.join("raw-2").join("import.json")).unwrap().modified().unwrap();
    let keys = plan_keys(&out);
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    assert!(String::from_utf8_lossy(&o.stdout).contains("4 jobs: 0 run now, 4 already done"), "{}", String::from_utf8_lossy(&o.stdout));
    assert_eq!(std::fs::metadata(data.join("raw-2").join("import.json")).unwrap().modified().unwrap(), stamp_time);

    // The job keys follow the settings and the raw files: fewer samples per class, then
    // a changed map file, re-import the entries and give their jobs new keys.
    let suite = raw_sweep_suite(tmp.path(), &tracks, &map, &zone, "trigger_tta_s = 2.0", "samples_per_class = 5");
    run_ok(bench_cmd(&suite, &out, &data, &nets));
    let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(data.join("raw-3").join("domain.json")).unwrap()).unwrap();
    assert_eq!(rec["samples_per_class"], 5);
    let keys5 = plan_keys(&out);
    assert!(keys.iter().zip(&keys5).all(|(a, b)| a.0 == b.0 && a.1 != b.1), "{keys:?} {keys5:?}");
    let mut m = std::fs::read_to_string(&map).unwrap();
    m.push_str("\n<!-- a changed map -->\n");
    std::fs::write(&map, m).unwrap();
    run_ok(bench_cmd(&suite, &out, &data, &nets));
    let keys_map = plan_keys(&out);
    assert!(keys5.iter().zip(&keys_map).all(|(a, b)| a.1 != b.1), "a changed map changes every key");

    // The importer's balancing and any extraction key on the entry: each member is
    // imported balanced, with the overrides in domain.json and the stamp, and bench
    // says what it imports as it goes.
    let suite = raw_sweep_suite(tmp.path(), &tracks, &map, &zone, "trigger_tta_s = 2.0, max_resolve_s = 50.0", "balance = \"min\"");
    let o = run_ok(bench_cmd(&suite, &out, &data, &nets));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("importing [[recorded]] raw-2 (1/2): loading 1 track file(s)") && err.contains("[[recorded]] raw-3: zone ") && err.contains("balanced from"), "{err}");
    assert_eq!(err.matches("loading ").count(), 1, "one scene, loaded once: {err}");
    for name in ["raw-2", "raw-3"] {
        let rec: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(data.join(name).join("domain.json")).unwrap()).unwrap();
        assert_eq!(rec["extraction"]["max_resolve_s"], 50.0, "{name}");
        assert_eq!(rec["balance"]["mode"], "min", "{name}");
        let s = ctsdg_sim::dataset::read_domain(&data.join(name)).unwrap();
        let pass = s.iter().filter(|x| x.label == ctsdg_sim::sample::Label::Pass).count();
        assert_eq!(2 * pass, s.len(), "{name}: balanced");
        let stamp: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(data.join(name).join("import.json")).unwrap()).unwrap();
        assert_eq!(stamp["balance"], "min");
    }
    assert!(plan_keys(&out).iter().zip(&keys_map).all(|(a, b)| a.1 != b.1), "balancing and the overrides change every key");
}

#[test]
fn a_recorded_entry_with_both_a_dataset_and_raw_inputs_or_a_zone_the_map_lacks_is_one_error() {
    let tmp = tempfile::tempdir().unwrap();
    let fixtures = crate::common::root().join("../shared/fixtures/interaction");
    let fixtures = if fixtures.exists() { fixtures } else { PathBuf::from("/work/shared/fixtures/interaction") };
    let (out, data, nets) = (tmp.path().join("out"), tmp.path().join("data"), tmp.path().join("nets"));
    let bench = "[benchmark]\nmethods = [\"cv-tta\"]\nseeds = 1\npreset = \"tiny\"\n[[benchmark.split]]\nsource = [\"A\"]\ntarget = [\"fx\"]\n";
    let entry = |extra: &str| {
        let s = mixed_suite(tmp.path(), &[], bench);
        let text = std::fs::read_to_string(&s).unwrap();
        let e = format!(
            "\n[[recorded]]\nname = \"fx\"\ntracks = \"{}\"\nmap = \"{}\"\nzone = \"Z01\"\n{extra}\n",
            fixtures.join("vehicle_tracks_000.csv").display(),
            fixtures.join("TestScenarioForScripts.osm").display()
        );
        let at = text.find("[benchmark]").unwrap();
        std::fs::write(&s, format!("{}{e}{}", &text[..at], &text[at..])).unwrap();
        s
    };
    let fails = |suite: &Path| -> String {
        let o = bench_cmd(suite, &out, &data, &nets).output().unwrap();
        assert!(!o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let e = fails(&entry("dataset = \"somewhere\""));
    assert!(e.contains("mixed.toml") && e.contains("[[recorded]] fx: dataset:") && e.contains("not both") && e.contains("tracks, map, zone"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    // The fixture scene has no crossing or merge: the zone is named in the error,
    // before anything is simulated.
    let e = fails(&entry(""));
    assert!(e.contains("[[recorded]] fx: zone:") && e.contains("Z01") && e.contains("TestScenarioForScripts.osm"), "{e}");
    assert!(!data.join("A").exists(), "nothing simulated");
    // A horizon outside the range, on the entry.
    let e = fails(&entry("extraction = { trigger_tta_s = 99 }"));
    assert!(e.contains("[[recorded]] fx: extraction.trigger_tta_s:"), "{e}");
    // Every other extraction key is checked, by name; so are balance and the counts.
    let e = fails(&entry("extraction = { trigger_tta_s = 2.0, trigger_tolerance_s = 3.0 }"));
    assert!(e.contains("[[recorded]] fx: extraction.trigger_tolerance_s:"), "{e}");
    let e = fails(&entry("extraction = { max_gap = 3.0 }"));
    assert!(e.contains("[[recorded]] fx: extraction.max_gap:") && e.contains("unknown extraction key") && e.contains("max_arrival_gap_s"), "{e}");
    let e = fails(&entry("extraction = { max_resolve_s = \"long\" }"));
    assert!(e.contains("[[recorded]] fx: extraction.max_resolve_s:"), "{e}");
    let e = fails(&entry("balance = \"max\""));
    assert!(e.contains("[[recorded]] fx: balance:") && e.contains("none or min"), "{e}");
    let e = fails(&entry("samples_per_class = 0"));
    assert!(e.contains("[[recorded]] fx: samples_per_class:"), "{e}");
    for e in [&e] {
        assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    }
    assert!(!data.join("fx").exists(), "nothing imported");
}
