//! Helpers for the benchmark tests: a tiny three-domain suite (small simulated
//! datasets, few epochs), running the real binary, and reading its outputs.
#![allow(dead_code)]
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_ctsdg-sim"))
}

fn domain(name: &str, angle: f64, length: f64, rule: &str) -> String {
    format!(
        r#"
[[domain]]
name = "{name}"
speed_limit = "25 mph"
rule = "{rule}"
duration_s = 600
paths = {{ intersect_angle_deg = {angle}, length_m = {length} }}
topology = {{ kind = "roundabout", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }}
demand = {{ veh_per_hour = 400 }}
[domain.drivers]
types = 4
sigma = {{ uniform = [0.3, 0.6] }}
tau = {{ uniform = [1.0, 1.6] }}
jmTimegapMinor = {{ uniform = [0.4, 1.6] }}
"#
    )
}

/// A tiny suite: three roundabout entries, 12 windows per class each (simulated in a
/// few seconds), with `benchmark` appended as its `[benchmark]` section.
pub fn tiny_suite(dir: &Path, benchmark: &str) -> PathBuf {
    let mut s = String::from("[suite]\nname = \"tiny\"\nseed = 5\n");
    s += &domain("A", 45.0, 80.0, "yield");
    s += &domain("B", 90.0, 80.0, "stop");
    s += &domain("C", 120.0, 40.0, "stop");
    s += "\n[extraction.tiny]\nsamples_per_class = 12\ntime_limit_s = 3000\n\n";
    s += benchmark;
    let p = dir.join("tiny.toml");
    std::fs::write(&p, s).unwrap();
    p
}

/// Two methods, two seeds, leave-one-domain-out, a handful of epochs.
pub const TWO_BY_TWO: &str = r#"
[benchmark]
seeds = 2
methods = ["ctsdg", "erm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
[benchmark.training.tiny]
max_epochs = 4
patience = 2
batch_size = 16
hparams = { phase1_epochs = 2 }
[benchmark.tsne]
methods = ["ctsdg", "erm"]
points_per_domain = 12
"#;

/// `ctsdg-sim bench <suite> --out <out> --data <data> --nets <nets> --jobs 2`.
pub fn bench_cmd(suite: &Path, out: &Path, data: &Path, nets: &Path) -> Command {
    let mut c = Command::new(bin());
    c.arg("bench").arg(suite).arg("--out").arg(out).arg("--data").arg(data).arg("--nets").arg(nets).args(["--jobs", "2"]);
    c
}

pub fn run_ok(mut c: Command) -> Output {
    let o = c.output().unwrap();
    assert!(o.status.success(), "bench failed: {}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    o
}

/// The result lines of a benchmark directory as JSON values.
pub fn result_lines(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The first Markdown table under the heading that starts with `heading` in a README:
/// header cells and rows of cells (trimmed, bold markers removed).
pub fn markdown_table(readme: &str, heading: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let start = readme.find(&format!("## {heading}")).unwrap_or_else(|| panic!("no heading '{heading}' in\n{readme}"));
    let lines: Vec<&str> = readme[start..].lines().skip_while(|l| !l.starts_with('|')).take_while(|l| l.starts_with('|')).collect();
    let cells = |l: &str| -> Vec<String> { l.trim().trim_matches('|').split(" | ").map(|c| c.trim().replace("**", "")).collect() };
    let header = cells(lines[0]);
    (header, lines[2..].iter().map(|l| cells(l)).collect())
}

/// Mean and sample std in percent and the count, formatted as the tables do:
/// `mean (std) n=k`.
pub fn mean_std_text(xs: &[f64]) -> String {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n * 100.0;
    let sd = if xs.len() > 1 { (xs.iter().map(|x| (x * 100.0 - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    format!("{m:.2} ({sd:.2}) n={}", xs.len())
}

/// A cell's text without its marks (partial, not converged, degenerate).
pub fn unmarked(cell: &str) -> &str {
    cell.trim_end_matches(['†', '°', '‡'])
}

/// The plan of `suite` (a scenario file with a `[benchmark]` section) as `bench` would
/// write it, with made-up dataset fingerprints (nothing is simulated).
pub fn plan_of(suite: &Path) -> ctsdg_sim::bench::Plan {
    use ctsdg_sim::bench::{config, plan, BenchConfig, Plan};
    let s = ctsdg_sim::scenario::load(suite).unwrap();
    let cfg = BenchConfig::load(&s, None).unwrap();
    let fp = s.domains.iter().map(|d| (d.name.clone(), format!("hash-{}", d.name))).collect();
    let jobs = plan::jobs(&s.name, s.seed, &cfg, &fp);
    Plan {
        crate_version: "test".into(),
        suite: s.name.clone(),
        scenario: suite.to_path_buf(),
        preset: cfg.preset.clone(),
        config: cfg,
        sweep: config::sweep_info(&s).unwrap(),
        data_dir: PathBuf::from("/nonexistent"),
        recorded: Default::default(),
        jobs,
    }
}

/// One ok result line per planned offline or in-domain job: `f(spec)` gives the
/// target accuracy and the converged and degenerate flags.
pub fn synthetic_results(plan: &ctsdg_sim::bench::Plan, f: impl Fn(&ctsdg_sim::bench::JobSpec) -> (f64, Option<bool>, Option<bool>)) -> Vec<ctsdg_sim::bench::JobResult> {
    use ctsdg_sim::bench::job::{JobResult, OfflineMetrics, Status};
    plan.jobs
        .iter()
        .filter(|j| j.spec.kind != ctsdg_sim::bench::JobKind::ClosedLoop)
        .map(|j| {
            let (a, converged, degenerate) = f(&j.spec);
            let per_domain = j.spec.target.iter().map(|t| (t.clone(), ctsdg_sim::model::store::DomainScore { n: 10, accuracy: a })).collect();
            JobResult {
                key: j.key.clone(),
                kind: j.spec.kind,
                split: j.spec.split.clone(),
                method: j.spec.method.clone(),
                seed_index: j.spec.seed_index,
                status: Status::Ok,
                error: None,
                attempts: 1,
                wall_s: 1.0,
                offline: Some(OfflineMetrics {
                    accuracy: a,
                    nll: 0.5,
                    n: 10,
                    per_domain,
                    val_acc: Some(0.9),
                    epochs_run: 10,
                    best_epoch: Some(5),
                    stopped_early: converged.unwrap_or(false),
                    train_s: 1.0,
                    model_from: None,
                    converged,
                    plateau: None,
                    restarted: None,
                    degenerate,
                    strata: None,
                }),
                closed_loop: None,
            }
        })
        .collect()
}

/// Writes `bench.json` and `results.jsonl` of `plan` and `lines` into `out`.
pub fn write_bench_dir(out: &Path, plan: &ctsdg_sim::bench::Plan, lines: &[ctsdg_sim::bench::JobResult]) {
    std::fs::create_dir_all(out).unwrap();
    std::fs::write(out.join("bench.json"), serde_json::to_vec_pretty(plan).unwrap()).unwrap();
    let text: String = lines.iter().map(|l| serde_json::to_string(l).unwrap() + "\n").collect();
    std::fs::write(out.join("results.jsonl"), text).unwrap();
}

/// A CSV table of a benchmark directory as header + records.
pub fn csv_table(out: &Path, id: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(out.join("tables").join(format!("{id}.csv"))).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    (header, r.records().map(|x| x.unwrap().iter().map(str::to_string).collect()).collect())
}

/// A `[benchmark]` section for [`tiny_suite`]: ERM, leave-one-out over A, B and C,
/// 2 seeds, 4 epochs at most.
pub const ERM_TINY_GRID: &str = r#"
[benchmark]
seeds = 2
methods = ["erm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
[benchmark.training.tiny]
max_epochs = 4
patience = 2
"#;
