//! `accuracy.png` started its y-axis at 70%, which made 86% look
//! like a third of 100%. Accuracy axes now start at chance (50%) when every bar is
//! above it, else at 0, and draw a chance line.
use crate::bench_support::{plan_of, synthetic_results, tiny_suite, write_bench_dir, TWO_BY_TWO};
use ctsdg_sim::report;

/// The numeric tick labels of an SVG (the y axis's: the x axis shows split names).
fn numeric_labels(svg: &str) -> Vec<f64> {
    svg.split("</text>").filter_map(|t| t.rsplit('>').next()).filter_map(|x| x.trim().parse::<f64>().ok()).collect()
}

#[test]
fn accuracy_bars_start_at_chance_or_zero_with_a_chance_line() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), TWO_BY_TWO);
    let plan = plan_of(&suite);
    let methods = plan.config.methods.clone();
    for (acc, start) in [(0.86, 50.0), (0.97, 50.0), (0.30, 0.0)] {
        let lines = synthetic_results(&plan, |_| (acc, Some(true), Some(false)));
        let s = report::Summary::new(&plan, lines.clone());
        let stem = tmp.path().join(format!("acc-{acc}"));
        report::plots::accuracy_bars(&plan, &s, &methods, "t", &stem).unwrap();
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        let ticks = numeric_labels(&svg);
        let lo = ticks.iter().copied().fold(f64::MAX, f64::min);
        assert_eq!(lo, start, "accuracy {acc}: lowest tick {lo} of {ticks:?}");
        assert!(ticks.contains(&100.0), "{ticks:?}");
        assert!(svg.contains("chance (50%)"), "no chance line at accuracy {acc}");
        // The same through `bench collect`, which writes accuracy.svg/png.
        if acc == 0.86 {
            let out = tmp.path().join("bench");
            write_bench_dir(&out, &plan, &lines);
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_ctsdg-sim")).args(["bench", "collect", out.to_str().unwrap()]).output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let found: Vec<_> = walk(&out).into_iter().filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("accuracy") && n.to_string_lossy().ends_with(".svg"))).collect();
            assert!(!found.is_empty(), "bench collect drew no accuracy figure");
            for p in found {
                let svg = std::fs::read_to_string(&p).unwrap();
                assert_eq!(numeric_labels(&svg).iter().copied().fold(f64::MAX, f64::min), 50.0, "{}", p.display());
                assert!(svg.contains("chance (50%)"), "{}", p.display());
            }
        }
    }
}

fn walk(d: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}
