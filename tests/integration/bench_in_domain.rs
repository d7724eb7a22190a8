//! The in-domain ceiling: the held-out split never shares a sample
//! with its test part, keeps each class's share and follows its seed; the
//! `[benchmark.in_domain]` section finds the methods that cannot train on one domain
//! from the registry's typed error (not its message), plans one job per target,
//! method and seed, and names the field of a bad value.
use crate::bench_support;
use bench_support::*;
use ctsdg_sim::bench::{plan, BenchConfig};
use ctsdg_sim::sample::{Label, Sample};
use ctsdg_sim::nn::data::holdout_split;
use rand::SeedableRng;

fn samples(n_yield: usize, n_pass: usize) -> Vec<Sample> {
    (0..n_yield + n_pass)
        .map(|i| Sample {
            sample_id: format!("s{i}"),
            domain: "A".into(),
            veh_a: format!("a{i}"),
            veh_b: format!("b{i}"),
            conflict_x_m: 0.0,
            conflict_y_m: 0.0,
            window_end_s: i as f64,
            window_end_tta_s: 2.0,
            t_cross_a_s: 0.0,
            t_cross_b_s: 0.0,
            label: if i < n_yield { Label::Yield } else { Label::Pass },
            window: Vec::new(),
        })
        .collect()
}

#[test]
fn bench_in_domain_split_never_shares_a_sample_with_its_test_part() {
    let all = samples(40, 23);
    let rng = |seed| rand::rngs::StdRng::seed_from_u64(seed);
    let h = holdout_split(&all, 0.7, &mut rng(1)).unwrap();
    let train: std::collections::BTreeSet<usize> = h.train.iter().copied().collect();
    let test: std::collections::BTreeSet<usize> = h.test.iter().copied().collect();
    assert!(train.is_disjoint(&test), "a sample in both parts");
    assert_eq!(train.len() + test.len(), all.len(), "every sample in exactly one part");
    assert_eq!((train.len(), test.len()), (h.train.len(), h.test.len()), "no index twice");
    // Class shares: round(0.7 * 40) = 28 yield and round(0.7 * 23) = 16 pass trained on.
    let pass = |idx: &[usize]| idx.iter().filter(|&&i| all[i].label == Label::Pass).count();
    assert_eq!((h.train.len() - pass(&h.train), pass(&h.train)), (28, 16));
    // Same seed, same split; another seed, another split.
    assert_eq!(holdout_split(&all, 0.7, &mut rng(1)).unwrap(), h);
    assert_ne!(holdout_split(&all, 0.7, &mut rng(2)).unwrap().test, h.test);
    // Bad fractions are refused.
    for f in [0.0, 1.0, 1.5] {
        assert!(holdout_split(&all, f, &mut rng(1)).unwrap_err().to_string().contains("train_fraction"), "{f}");
    }
}

#[test]
fn bench_in_domain_section_plans_trainable_methods_and_names_bad_fields() {
    let tmp = tempfile::tempdir().unwrap();
    let grid = |in_domain: &str| {
        format!("[benchmark]\nseeds = 2\nmethods = [\"ctsdg\", \"dann\", \"erm\", \"irm\"]\npreset = \"tiny\"\n[[benchmark.split]]\nleave_one_out = [\"A\", \"B\", \"C\"]\n[benchmark.in_domain]\n{in_domain}")
    };
    let suite = tiny_suite(tmp.path(), &grid("methods = \"all\"\ntargets = [\"C\", \"A\"]\n"));
    let plan = plan_of(&suite);
    let d = plan.config.in_domain.as_ref().unwrap();
    assert_eq!(d.methods, ["erm", "irm"]);
    assert_eq!(d.needs_sources.keys().collect::<Vec<_>>(), ["ctsdg", "dann"]);
    assert_eq!(d.targets, ["A", "C"], "suite order");
    assert_eq!(d.train_fraction, 0.7);
    let jobs: Vec<&plan::JobSpec> = plan.jobs.iter().map(|j| &j.spec).filter(|s| s.kind == plan::JobKind::InDomain).collect();
    assert_eq!(jobs.len(), 2 * 2 * 2, "targets x trainable methods x seeds");
    for s in &jobs {
        assert_eq!(s.source, s.target);
        assert_eq!(s.split, format!("in-domain {}", s.target[0]));
        assert_eq!(s.in_domain.as_ref().unwrap().train_fraction, 0.7);
    }

    let bad = [
        ("methods = [\"gnn\"]\n", "benchmark.in_domain.methods", "not among the benchmark's methods"),
        ("train_fraction = 1.0\n", "benchmark.in_domain.train_fraction", "must be in (0, 1)"),
        ("targets = [\"Z\"]\n", "benchmark.in_domain.targets", "no domain 'Z'"),
        ("fraction = 0.5\n", "benchmark.in_domain.fraction", "unknown field"),
    ];
    for (section, field, msg) in bad {
        let dir = tempfile::tempdir().unwrap();
        let s = ctsdg_sim::scenario::load(&tiny_suite(dir.path(), &grid(section))).unwrap();
        let e = BenchConfig::load(&s, None).unwrap_err().to_string();
        assert!(e.contains("tiny.toml") && e.contains(&format!("{field}: ")) && e.contains(msg), "{section}: {e}");
    }
}
