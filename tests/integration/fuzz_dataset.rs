//! Property tests of the dataset readers: `interactions.csv` + `windows.csv`
//! (`dataset::read_domain`) and a dataset's `domain.json` (`dataset::load_record`).
//! Each input starts from valid files and gets a few edits (a cell replaced by a
//! non-number, NaN, an infinity or an overflow; a line deleted or repeated; a byte
//! changed; the file cut). Every input gives either a dataset that is whole (10 steps
//! per sample, every value finite) or one error naming the file, never a panic.
use crate::fuzz_support;
use ctsdg_sim::dataset::{read_domain, INTERACTIONS_CSV, WINDOWS_CSV};
use ctsdg_sim::sample::WINDOW_STEPS;
use fuzz_support::*;
use proptest::prelude::*;
use std::path::Path;

#[derive(Debug, Clone)]
enum CsvEdit {
    /// Cell (row fraction, column fraction) of one of the two files set to a text.
    Cell { windows: bool, row: f64, col: f64, text: String },
    Text { windows: bool, edit: TextEdit },
}

fn cell_text() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e400".to_string()),
        Just(String::new()),
        Just("pass".to_string()),
        Just("-3".to_string()),
        Just("99".to_string()),
        "[a-z0-9.,\"-]{1,6}",
    ]
}

fn csv_edit() -> impl Strategy<Value = CsvEdit> {
    prop_oneof![
        3 => (any::<bool>(), 0.0..1.0f64, 0.0..1.0f64, cell_text()).prop_map(|(windows, row, col, text)| CsvEdit::Cell { windows, row, col, text }),
        1 => (any::<bool>(), text_edit()).prop_map(|(windows, edit)| CsvEdit::Text { windows, edit }),
    ]
}

fn set_cell(text: &str, row: f64, col: f64, cell: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let r = ((row * lines.len() as f64) as usize).min(lines.len() - 1);
    let mut cells: Vec<String> = lines[r].split(',').map(String::from).collect();
    let c = ((col * cells.len() as f64) as usize).min(cells.len() - 1);
    cells[c] = cell.to_string();
    lines[r] = cells.join(",");
    lines.join("\n") + "\n"
}

fn write_valid(dir: &Path) {
    let samples = ctsdg_sim::nn::synthetic::synthetic_domain("D", 0, 6, 11);
    std::fs::create_dir_all(dir).unwrap();
    ctsdg_sim::dataset::write_domain(dir, &samples).unwrap();
}

proptest! {
    #![proptest_config(config(300, "fuzz_dataset"))]

    #[test]
    fn csv_readers_give_a_whole_dataset_or_one_error_naming_the_file(edits in prop::collection::vec(csv_edit(), 1..4)) {
        let t = tempfile::tempdir().unwrap();
        let dir = t.path().join("D");
        write_valid(&dir);
        for e in &edits {
            let path = match e {
                CsvEdit::Cell { windows, .. } | CsvEdit::Text { windows, .. } => dir.join(if *windows { WINDOWS_CSV } else { INTERACTIONS_CSV }),
            };
            let bytes = std::fs::read(&path).unwrap();
            let new = match e {
                CsvEdit::Cell { row, col, text, .. } => set_cell(&String::from_utf8_lossy(&bytes), *row, *col, text).into_bytes(),
                CsvEdit::Text { edit, .. } => apply_text(&bytes, edit),
            };
            std::fs::write(&path, new).unwrap();
        }
        match read_domain(&dir) {
            Ok(samples) => {
                for s in &samples {
                    prop_assert_eq!(s.window.len(), WINDOW_STEPS);
                    prop_assert!(s.window.iter().all(|w| w.non_finite_field().is_none()), "{}: a non-finite value got through", s.sample_id);
                    prop_assert!([s.conflict_x_m, s.conflict_y_m, s.window_end_s, s.window_end_tta_s, s.t_cross_a_s, s.t_cross_b_s].iter().all(|v| v.is_finite()));
                }
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains(INTERACTIONS_CSV) || msg.contains(WINDOWS_CSV), "the error names no file: {}", msg);
                prop_assert_eq!(msg.lines().count(), 1, "one line: {}", msg);
            }
        }
    }
}

/// A dataset `domain.json` as `simulate` writes it, built from the committed paper net.
fn valid_record() -> serde_json::Value {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let suite = ctsdg_sim::scenario::load(&root.join("scenarios/paper.toml")).unwrap();
    let net = ctsdg_sim::netgen::DomainRecord::load(&root.join("sumo_nets/paper/FT-1")).unwrap();
    let preset = suite.preset("quick").unwrap().clone();
    let rec = ctsdg_sim::dataset::DatasetRecord {
        suite: suite.name.clone(),
        domain: suite.domain("FT-1").unwrap().clone(),
        preset_name: "quick".into(),
        extraction: preset.extract_config(),
        samples_per_class: preset.samples_per_class,
        preset,
        sumo_seed: 7,
        sumo_version: net.sumo_version.clone(),
        simulated_s: 4100.0,
        stopped: "complete".into(),
        counts: Default::default(),
        lateral: ctsdg_sim::sample::LateralSpread { std_d_a_m: 0.31, std_d_b_m: 0.33 },
        geometry: net.geometry,
    };
    serde_json::to_value(&rec).unwrap()
}

proptest! {
    #![proptest_config(config(200, "fuzz_dataset"))]

    #[test]
    fn domain_json_gives_a_record_or_one_error_naming_the_file(edits in prop::collection::vec(json_edit(), 1..4), text in prop::option::of(text_edit())) {
        let mut v = valid_record();
        for e in &edits {
            v = apply_json(&v, e);
        }
        let mut bytes = serde_json::to_vec_pretty(&v).unwrap();
        if let Some(t) = &text {
            bytes = apply_text(&bytes, t);
        }
        let t = tempfile::tempdir().unwrap();
        std::fs::write(t.path().join("domain.json"), &bytes).unwrap();
        match ctsdg_sim::dataset::load_record(t.path()) {
            // What loads is a whole record: it writes and reads back as itself.
            Ok(r) => prop_assert_eq!(serde_json::from_value::<ctsdg_sim::dataset::DatasetRecord>(serde_json::to_value(&r).unwrap()).unwrap(), r),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("domain.json"), "{}", msg);
                prop_assert_eq!(msg.lines().count(), 1, "one line: {}", msg);
            }
        }
    }
}

#[test]
fn the_unedited_files_read_back() {
    let t = tempfile::tempdir().unwrap();
    write_valid(&t.path().join("D"));
    assert_eq!(read_domain(&t.path().join("D")).unwrap().len(), 6);
    let v = valid_record();
    std::fs::write(t.path().join("domain.json"), serde_json::to_vec(&v).unwrap()).unwrap();
    assert_eq!(ctsdg_sim::dataset::load_record(t.path()).unwrap().domain.name, "FT-1");
}
