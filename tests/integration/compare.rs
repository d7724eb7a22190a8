//! `ctsdg-sim compare A B` on two real small simulated domains (real
//! SUMO): every measure side by side with its distance, the JSON output agreeing with
//! the library and with values recomputed here from the windows; a domain against
//! itself (every distance 0); bad input (a missing directory, a directory that is not
//! a dataset domain); `--plot` draws the overlaid distributions into a PNG.
use crate::bench_support;
use bench_support::*;
use ctsdg_sim::dataset::read_domain;
use ctsdg_sim::sample::Label;
use std::path::Path;
use std::process::Command;

fn compare(a: &Path, b: &Path, json: Option<&Path>) -> std::process::Output {
    let mut c = Command::new(bin());
    c.arg("compare").arg(a).arg(b);
    if let Some(j) = json {
        c.arg("--json").arg(j);
    }
    c.output().unwrap()
}

/// Sample mean of a list.
fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

#[test]
fn compare_two_simulated_domains_and_a_domain_with_itself() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = tiny_suite(tmp.path(), "");
    let (data, nets) = (tmp.path().join("data"), tmp.path().join("nets"));
    let o = Command::new(bin()).arg("simulate").arg(&suite).arg("--out").arg(&data).args(["--preset", "tiny", "--domain", "A,C", "--jobs", "2"]).arg("--nets").arg(&nets).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, c) = (data.join("A"), data.join("C"));

    let json = tmp.path().join("cmp.json");
    let o = compare(&a, &c, Some(&json));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    for m in ["speed of A at the window's end (m/s)", "speed of B at the window's end (m/s)", "arrival gap", "window-end TTA (s)", "std(d) of A", "cv-tta reference rule's accuracy", "class balance: share of pass", "W1 ", "KS "] {
        assert!(stdout.contains(m), "{m} missing in\n{stdout}");
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (sa, sc) = (read_domain(&a).unwrap(), read_domain(&c).unwrap());
    assert_eq!(v["a"]["windows"], sa.len());
    assert_eq!(v["b"]["windows"], sc.len());
    assert_eq!(v["a"]["domain"], "A");
    // Recomputed here: the mean window-end speed of A on each side, and the pass shares.
    let speed = |s: &[ctsdg_sim::sample::Sample]| mean(&s.iter().map(|x| x.window.last().unwrap().v_a_mps).collect::<Vec<_>>());
    let d0 = &v["distributions"][0];
    assert_eq!(d0["name"], "speed of A at the window's end");
    assert!((d0["a"]["mean"].as_f64().unwrap() - speed(&sa)).abs() < 1e-9);
    assert!((d0["b"]["mean"].as_f64().unwrap() - speed(&sc)).abs() < 1e-9);
    // W1 is at least the difference of the means (and the domains differ: > 0).
    let w1 = d0["wasserstein1"].as_f64().unwrap();
    assert!(w1 + 1e-9 >= (speed(&sa) - speed(&sc)).abs() && w1 > 0.0, "{w1}");
    let pass = |s: &[ctsdg_sim::sample::Sample]| s.iter().filter(|x| x.label == Label::Pass).count() as f64 / s.len() as f64;
    let bal = v["values"].as_array().unwrap().iter().find(|m| m["name"] == "class balance: share of pass").unwrap();
    assert!((bal["abs_diff"].as_f64().unwrap() - (pass(&sa) - pass(&sc)).abs()).abs() < 1e-12);
    // The cv-tta accuracy is the registered rule's, as its own evaluation gives.
    let acc = v["values"].as_array().unwrap().iter().find(|m| m["name"] == "cv-tta reference rule's accuracy").unwrap();
    assert!((acc["a"].as_f64().unwrap() - ctsdg_sim::dataset::compare::cv_tta_accuracy(&sa).unwrap()).abs() < 1e-12);
    assert!((0.0..=1.0).contains(&acc["b"].as_f64().unwrap()));
    // The library gives the same result as the JSON, byte for byte (deterministic).
    let lib = ctsdg_sim::dataset::compare::compare(&a, &c).unwrap();
    assert_eq!(serde_json::to_vec_pretty(&lib).unwrap(), std::fs::read(&json).unwrap());

    // --plot: the distributions overlaid, a PNG of 1200 x 820 (2 x 2 panels) that is
    // not blank (an empty white PNG of that size compresses to about 5 kB).
    let png = tmp.path().join("cmp.png");
    let o = Command::new(bin()).arg("compare").arg(&a).arg(&c).arg("--plot").arg(&png).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("wrote {}", png.display())));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let dim = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!((dim(16), dim(20)), (1200, 820));
    assert!(bytes.len() > 30_000, "{} bytes: nothing drawn?", bytes.len());
    // No temporary file is left beside it.
    let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().flatten().map(|e| e.file_name().to_string_lossy().to_string()).filter(|n| n.starts_with(".plot-")).collect();
    assert!(left.is_empty(), "{left:?}");
    // Another extension: one error naming the option, and nothing written.
    let svg = tmp.path().join("cmp.svg");
    let o = Command::new(bin()).arg("compare").arg(&a).arg(&c).arg("--plot").arg(&svg).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("--plot") && e.contains(".png"), "{e}");
    assert!(!svg.exists());

    // A domain against itself: every distance 0.
    let o = compare(&a, &a, Some(&json));
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for d in v["distributions"].as_array().unwrap() {
        assert_eq!(d["wasserstein1"], 0.0, "{d}");
        assert_eq!(d["ks"], 0.0, "{d}");
    }
    for m in v["values"].as_array().unwrap() {
        assert_eq!(m["abs_diff"], 0.0, "{m}");
    }
}

#[test]
fn compare_refuses_a_missing_directory_and_one_that_is_not_a_dataset_domain() {
    let tmp = tempfile::tempdir().unwrap();
    let fails = |a: &Path, b: &Path| -> String {
        let o = compare(a, b, None);
        assert!(!o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let missing = tmp.path().join("nowhere");
    let e = fails(&missing, &missing);
    assert!(e.contains("nowhere") && e.contains("no such directory"), "{e}");
    // A dataset directory (of domains), not a domain: the error names a domain to give.
    let ds = tmp.path().join("ds");
    std::fs::create_dir_all(ds.join("X")).unwrap();
    std::fs::write(ds.join("X/interactions.csv"), "").unwrap();
    let e = fails(&ds, &ds);
    assert!(e.contains("not a dataset domain") && e.contains("no interactions.csv") && e.contains("domains X"), "{e}");
    // A malformed CSV: the file is named.
    std::fs::write(ds.join("X/interactions.csv"), "sample_id,domain\na,b\n").unwrap();
    std::fs::write(ds.join("X/windows.csv"), "").unwrap();
    let e = fails(&ds.join("X"), &ds.join("X"));
    assert!(e.contains("interactions.csv"), "{e}");
    // A file, not a directory.
    let f = tmp.path().join("file.csv");
    std::fs::write(&f, "x").unwrap();
    let e = fails(&f, &f);
    assert!(e.contains("file.csv") && e.contains("not a directory"), "{e}");
}
