//! What a newcomer runs into first, pinned: `train` reports progress when piped; a NaN
//! in `windows.csv` is an error naming the file and sample (it used to poison the
//! normaliser and train "fine" at best epoch 0); a malformed CSV record prints its cause
//! once; `--preset full` is not ambiguous between full datasets and full training.
//! Real binary, small synthetic data.
use crate::common;
use crate::bench_support;
use ctsdg_sim::bench::BenchConfig;
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ctsdg-sim"))
}


fn train(data: &Path, out: &Path) -> Command {
    let mut c = bin();
    c.args(["train", "--source", "FT-1,FT-2", "--method", "erm", "--epochs", "3", "--patience", "3"]).arg("--data").arg(data).arg("--out").arg(out);
    c
}

#[test]
fn piped_train_prints_plain_progress_lines() {
    let t = tempfile::tempdir().unwrap();
    common::synthetic_dataset(&t.path().join("data"));
    let o = train(&t.path().join("data"), &t.path().join("model")).env("CTSDG_PROGRESS_S", "0").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("train erm: ")).collect();
    // The start line, one per epoch, and the closing line.
    assert!(lines.len() >= 4, "{err}");
    assert!(lines[0].starts_with("train erm: 0/3 epochs (0%)"), "{err}");
    assert!(lines.iter().any(|l| l.contains("3/3 epochs (100%)") && l.contains("val loss")), "{err}");
    assert!(lines.iter().skip(1).any(|l| l.contains("epochs/") && l.contains("ETA")), "rate and ETA: {err}");
    // --quiet prints none.
    let o = train(&t.path().join("data"), &t.path().join("model2")).env("CTSDG_PROGRESS_S", "0").arg("--quiet").output().unwrap();
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("train erm: "));
}

#[test]
fn a_nan_in_windows_csv_is_refused_naming_file_sample_and_field() {
    let t = tempfile::tempdir().unwrap();
    let data = t.path().join("data");
    common::synthetic_dataset(&data);
    let wp = data.join("FT-2").join("windows.csv");
    let text = std::fs::read_to_string(&wp).unwrap();
    // Row 5 (sample 0, step 4): its d_b_m (column 7) becomes NaN.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[5].split(',').map(String::from).collect();
    let sample = cells[0].clone();
    cells[6] = "NaN".into();
    lines[5] = cells.join(",");
    std::fs::write(&wp, lines.join("\n") + "\n").unwrap();
    let o = train(&data, &t.path().join("model")).arg("--quiet").output().unwrap();
    assert!(!o.status.success(), "a NaN must not train");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}: sample {sample}: step 4: field d_b_m is NaN, not a finite number", wp.display())), "{err}");
    assert!(!t.path().join("model").exists());

    // The same in interactions.csv (an infinite crossing time).
    common::synthetic_dataset(&data);
    let ip = data.join("FT-1").join("interactions.csv");
    let text = std::fs::read_to_string(&ip).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
    let sample = cells[0].clone();
    cells[8] = "inf".into();
    lines[2] = cells.join(",");
    std::fs::write(&ip, lines.join("\n") + "\n").unwrap();
    let o = train(&data, &t.path().join("model")).arg("--quiet").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}: sample {sample}: field t_cross_a_s is inf, not a finite number", ip.display())), "{err}");
}

#[test]
fn a_short_csv_record_prints_its_cause_once() {
    let t = tempfile::tempdir().unwrap();
    let data = t.path().join("data");
    common::synthetic_dataset(&data);
    let wp = data.join("FT-1").join("windows.csv");
    let mut text = std::fs::read_to_string(&wp).unwrap();
    text += "x,1,2\n";
    std::fs::write(&wp, text).unwrap();
    let o = train(&data, &t.path().join("model")).arg("--quiet").output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let line = err.lines().find(|l| l.starts_with("error: ")).unwrap_or_else(|| panic!("{err}"));
    assert!(line.contains(&wp.display().to_string()), "{line}");
    assert_eq!(line.matches("CSV").count(), 1, "the cause once: {line}");
    assert_eq!(line.matches(&wp.display().to_string()).count(), 1, "{line}");
}

#[test]
fn data_and_training_presets_are_chosen_apart() {
    let t = tempfile::tempdir().unwrap();
    let suite = ctsdg_sim::scenario::load(&bench_support::tiny_suite(t.path(), bench_support::TWO_BY_TWO)).unwrap();
    // The section says preset "tiny" (4 epochs): both follow it by default.
    let both = BenchConfig::load_presets(&suite, None, None).unwrap();
    assert_eq!((both.preset.as_str(), both.train_preset.as_str(), both.options.max_epochs), ("tiny", "tiny", 4));
    // Tiny datasets, the paper's full training loop (500 epochs, patience 20).
    let c = BenchConfig::load_presets(&suite, Some("tiny"), Some("full")).unwrap();
    assert_eq!((c.preset.as_str(), c.train_preset.as_str(), c.options.max_epochs, c.options.patience), ("tiny", "full", 500, 20));
    // Full datasets, the section's tiny training loop.
    let c = BenchConfig::load_presets(&suite, Some("full"), None).unwrap();
    assert_eq!((c.preset.as_str(), c.train_preset.as_str(), c.options.max_epochs), ("full", "tiny", 4));
    // The job keys see the training options: the same data, another loop, other jobs.
    let fp = std::collections::BTreeMap::new();
    let k = |c: &BenchConfig| ctsdg_sim::bench::plan::jobs("tiny", 5, c, &fp)[0].key.clone();
    assert_ne!(k(&both), k(&BenchConfig::load_presets(&suite, Some("tiny"), Some("full")).unwrap()));
    let e = BenchConfig::load_presets(&suite, None, Some("huge")).unwrap_err().to_string();
    assert!(e.contains("benchmark.preset: no training preset 'huge' (available: "), "{e}");
}
