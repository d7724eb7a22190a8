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
        let rel = format!("recorded/{name}-{}", rec.zone);
        let dir = work.join(&rel);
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
            "gap rec2 (recorded) (in-domain - LODO)"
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
    let rec = data::check_recorded(&s, &cfg.recorded_used(&s)).unwrap();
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
