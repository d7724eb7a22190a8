//! The `[benchmark]` section: the paper suite resolves to the paper's Table 1 splits
//! and every registered method; bad sections fail with the file and the field; job
//! keys change with every parameter that changes a result, and only then.
use ctsdg_sim::algorithms::ALGORITHMS;
use ctsdg_sim::bench::{plan, BenchConfig};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn paper() -> ctsdg_sim::scenario::Suite {
    ctsdg_sim::scenario::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap()
}

#[test]
fn bench_paper_suite_resolves_to_table_1_splits_and_every_registered_method() {
    let suite = paper();
    let cfg = BenchConfig::load(&suite, None).unwrap();
    let names: Vec<&str> = cfg.splits.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["FT-2,FT-3 / FT-1", "FT-1,FT-3 / FT-2", "FT-1,FT-2 / FT-3", "FT-1,FT-2 / ZS", "FT-1,FT-3 / ZS", "FT-2,FT-3 / ZS", "FT-1,FT-2,FT-3 / ZS"]
    );
    let groups: Vec<&str> = cfg.splits.iter().map(|s| s.group.as_str()).collect();
    assert_eq!(groups, ["FT", "FT", "FT", "ZS", "ZS", "ZS", "ZS"]);
    let registry: Vec<String> = ALGORITHMS.iter().map(|e| e.name.to_string()).collect();
    assert_eq!(cfg.methods, registry);
    assert_eq!(cfg.seeds, [0, 1, 2]);
    assert_eq!(cfg.preset, "quick");
    assert_eq!(cfg.ablations.len(), 1);
    let variants: Vec<String> = registry.iter().filter(|m| m.starts_with("ctsdg-")).cloned().collect();
    assert_eq!(cfg.ablations[0].variants, variants);
    assert_eq!(cfg.tsne.split, 2, "FT-1,FT-2 / FT-3");
    // Preset-wide hyperparameters reach exactly the methods that have them.
    for m in &cfg.methods {
        let has = (ctsdg_sim::algorithms::find(m).unwrap().default_hparams)().get("phase1_epochs").is_some();
        assert_eq!(cfg.hparams[m].contains_key("phase1_epochs"), has, "{m}");
    }
    // `--preset full` uses the paper's training loop.
    let full = BenchConfig::load(&suite, Some("full")).unwrap();
    assert_eq!(full.options, ctsdg_sim::model::TrainOptions::default());
}

fn with_section(section: &str) -> Result<BenchConfig, String> {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml")).unwrap();
    let cut = text.find("[benchmark]").map_or(text.len(), |i| text[..i].rfind('\n').unwrap_or(i));
    let p = dir.path().join("bad-bench.toml");
    std::fs::write(&p, format!("{}\n{section}", &text[..cut])).unwrap();
    let suite = ctsdg_sim::scenario::load(&p).unwrap();
    BenchConfig::load(&suite, None).map_err(|e| e.to_string())
}

#[test]
fn bench_bad_benchmark_sections_name_the_file_and_the_field() {
    let cases = [
        ("[benchmark]\nmethods = [\"ctsdg\", \"nope\"]\n", "benchmark.methods", "unknown method 'nope'"),
        ("[benchmark]\nseeds = 0\n", "benchmark.seeds", "must be in [1, 1000]"),
        ("[benchmark]\nseedz = 3\n", "benchmark.seedz", "unknown field `seedz`"),
        ("[benchmark]\n[[benchmark.split]]\nsource = [\"FT-1\"]\ntarget = [\"XX\"]\n", "benchmark.split[0].target", "no domain 'XX'"),
        ("[benchmark]\n[[benchmark.split]]\nsource = [\"FT-1\"]\ntarget = [\"FT-1\"]\n", "benchmark.split[0].target", "also a source"),
        ("[benchmark]\n[[benchmark.split]]\nleave_one_out = [\"FT-1\"]\n", "benchmark.split[0].leave_one_out", "at least 2"),
        ("[benchmark]\n[[benchmark.split]]\nsubsets_of = [\"FT-1\", \"FT-2\"]\n", "benchmark.split[0].target", "missing"),
        ("[benchmark]\n[benchmark.training.quick]\npatience = 0\n", "benchmark.training.quick.patience", "at least 1"),
        ("[benchmark]\n[benchmark.training.quick]\nhparams = { no_such = 1 }\n", "benchmark.training.quick.hparams.no_such", "no registered method"),
        ("[benchmark]\n[benchmark.hparams.erm]\nlr = -1.0\n", "benchmark.hparams.erm", "lr"),
        ("[benchmark]\n[benchmark.training.tiny]\nmax_epochs = 3\n", "benchmark.training.tiny", "no extraction preset 'tiny'"),
        ("[benchmark]\n[benchmark.tsne]\nsplit = \"FT-9 / ZS\"\n", "benchmark.tsne.split", "no split 'FT-9 / ZS'"),
    ];
    for (section, field, msg) in cases {
        let e = with_section(section).expect_err(section);
        assert!(e.contains("bad-bench.toml"), "{e}");
        assert!(e.contains(&format!("{field}: ")), "expected field {field} in: {e}");
        assert!(e.contains(msg), "expected '{msg}' in: {e}");
    }
}

#[test]
fn bench_without_a_section_a_suite_runs_leave_one_domain_out_over_all_domains() {
    let cfg = with_section("").unwrap();
    assert_eq!(cfg.splits.len(), 4);
    assert!(cfg.splits.iter().all(|s| s.source.len() == 3 && s.target.len() == 1));
    assert_eq!(cfg.methods.len(), ALGORITHMS.len());
}

#[test]
fn bench_job_keys_change_with_every_result_parameter_and_only_then() {
    let suite = paper();
    let cfg = BenchConfig::load(&suite, None).unwrap();
    let fp: BTreeMap<String, String> = suite.domains.iter().map(|d| (d.name.clone(), format!("hash-{}", d.name))).collect();
    let jobs = plan::jobs(&suite.name, suite.seed, &cfg, &fp);
    // Offline jobs for every method, closed-loop jobs for CTSDG, ERM and cv-tta.
    let cl = cfg.closed_loop.as_ref().expect("the paper suite streams models");
    assert_eq!(cl.methods, ["ctsdg", "erm", "cv-tta"]);
    // In-domain jobs for every method that can train on one domain, on each target.
    let d = cfg.in_domain.as_ref().expect("the paper suite has an in-domain ceiling");
    assert_eq!(d.targets, ["FT-1", "FT-2", "FT-3", "ZS"]);
    assert!(d.methods.contains(&"erm".to_string()) && d.needs_sources.contains_key("ctsdg"));
    assert_eq!(d.methods.len() + d.needs_sources.len(), ALGORITHMS.len());
    assert_eq!(jobs.len(), 7 * ALGORITHMS.len() * 3 + 4 * d.methods.len() * 3 + 7 * cl.methods.len() * 3);
    let offline: Vec<&str> = jobs.iter().filter(|j| j.spec.kind == plan::JobKind::Offline).map(|j| j.key.as_str()).collect();
    for j in jobs.iter().filter(|j| j.spec.kind == plan::JobKind::ClosedLoop) {
        assert!(offline.contains(&j.spec.offline_twin_key().as_str()), "closed-loop job without an offline twin");
    }
    let mut keys: Vec<&str> = jobs.iter().map(|j| j.key.as_str()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), jobs.len(), "distinct jobs have distinct keys");
    // Same inputs, same keys.
    let again = plan::jobs(&suite.name, suite.seed, &cfg, &fp);
    assert!(jobs.iter().zip(&again).all(|(a, b)| a.key == b.key));
    // New ZS data changes exactly the ZS jobs.
    let mut fp2 = fp.clone();
    fp2.insert("ZS".into(), "other".into());
    let changed = plan::jobs(&suite.name, suite.seed, &cfg, &fp2);
    for (a, b) in jobs.iter().zip(&changed) {
        assert_eq!(a.key != b.key, a.spec.target.contains(&"ZS".to_string()), "{}", a.spec.split);
    }
    // Other training options change every key.
    let mut cfg2 = cfg.clone();
    cfg2.options.max_epochs += 1;
    let other = plan::jobs(&suite.name, suite.seed, &cfg2, &fp);
    assert!(jobs.iter().zip(&other).all(|(a, b)| a.key != b.key));
}

#[test]
fn bench_features_run_each_learned_method_at_each_representation() {
    let cfg = with_section("[benchmark]\nmethods = [\"ctsdg\", \"erm\", \"cv-tta\"]\nfeatures = [\"raw\", \"tta\", \"raw+tta\"]\n[benchmark.hparams.erm]\nlr = 0.01\n[benchmark.hparams.\"erm@tta\"]\nhidden = 8\n").unwrap();
    assert_eq!(cfg.methods, ["ctsdg", "ctsdg@tta", "ctsdg@raw+tta", "erm", "erm@tta", "erm@raw+tta", "cv-tta"]);
    assert_eq!(cfg.references, ["cv-tta"]);
    // A variant takes its base's table, then its own.
    assert_eq!(cfg.hparams["erm@tta"]["lr"], 0.01);
    assert_eq!(cfg.hparams["erm@tta"]["hidden"], 8);
    assert!(!cfg.hparams["erm@raw+tta"].contains_key("hidden"));
    assert!(cfg.hparams["ctsdg@tta"].contains_key("phase1_epochs"), "preset-wide keys reach the variants");
    // Without raw, the plain methods are left out; a variant may be listed by name.
    let cfg = with_section("[benchmark]\nmethods = [\"erm\", \"gap-tta\"]\nfeatures = [\"tta\"]\n").unwrap();
    assert_eq!(cfg.methods, ["erm@tta", "gap-tta"]);
    let cfg = with_section("[benchmark]\nmethods = [\"erm@raw+tta\"]\n").unwrap();
    assert_eq!(cfg.methods, ["erm@raw+tta"]);
    for (section, msg) in [
        ("[benchmark]\nfeatures = [\"speed\"]\n", "benchmark.features: 'speed' is not an input representation"),
        ("[benchmark]\nfeatures = []\n", "benchmark.features: is empty"),
        ("[benchmark]\nfeatures = [\"tta\", \"tta\"]\n", "listed twice"),
        ("[benchmark]\nmethods = [\"erm\"]\n[benchmark.hparams.erm]\nfeatures = \"speed\"\n", "benchmark.hparams.erm"),
        ("[benchmark]\nmethods = [\"cv-tta\"]\n[benchmark.hparams.cv-tta]\nfeatures = \"tta\"\n", "has no such hyperparameter"),
    ] {
        let e = with_section(section).unwrap_err();
        assert!(e.contains(msg), "{section}: {e}");
    }
}
