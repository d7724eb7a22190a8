//! Property tests of the model-directory loader: a small model (CTSDG or
//! ERM, trained for two epochs on synthetic windows) is saved, then its `config.json`,
//! `normalizer.json` or `weights.safetensors` gets a few edits (a JSON value replaced
//! by a wrong type or an edge number, or removed; bytes changed; the file cut; a file
//! deleted). Every directory either loads into a model whose predictions are
//! probabilities, or gives one error naming the directory or the file, never a panic.
use crate::fuzz_support;
use ctsdg_sim::model::store::{TrainedModel, CONFIG_FILE, NORMALIZER_FILE, WEIGHTS_FILE};
use ctsdg_sim::model::train::{NoProgress, TrainSpec};
use ctsdg_sim::model::train;
use ctsdg_sim::model::TrainOptions;
use fuzz_support::*;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The saved models, one per method, made once per test process.
fn saved() -> &'static [(tempfile::TempDir, PathBuf)] {
    static DIRS: OnceLock<Vec<(tempfile::TempDir, PathBuf)>> = OnceLock::new();
    DIRS.get_or_init(|| {
        let samples = ctsdg_sim::nn::synthetic::synthetic_domains(&["A", "B"], 24, 4);
        ["ctsdg", "erm"]
            .iter()
            .map(|m| {
                let mut hparams = serde_json::Map::new();
                if *m == "ctsdg" {
                    hparams.insert("phase1_epochs".into(), serde_json::json!(1));
                }
                let spec = TrainSpec {
                    method: m.to_string(),
                    hparams,
                    seed: 3,
                    source_domains: vec!["A".into(), "B".into()],
                    options: TrainOptions { max_epochs: 2, patience: 2, batch_size: 16, ..TrainOptions::default() },
                };
                let model = train(&samples, &spec, &mut NoProgress).unwrap();
                let t = tempfile::tempdir().unwrap();
                let dir = t.path().join("model");
                model.save(&dir).unwrap();
                (t, dir)
            })
            .collect()
    })
}

#[derive(Debug, Clone)]
enum DirEdit {
    Json { normalizer: bool, edit: JsonEdit },
    Text { file: usize, edit: TextEdit },
    Delete { file: usize },
}

const FILES: [&str; 3] = [CONFIG_FILE, NORMALIZER_FILE, WEIGHTS_FILE];

fn dir_edit() -> impl Strategy<Value = DirEdit> {
    prop_oneof![
        4 => (any::<bool>(), json_edit()).prop_map(|(normalizer, edit)| DirEdit::Json { normalizer, edit }),
        2 => (0..3usize, text_edit()).prop_map(|(file, edit)| DirEdit::Text { file, edit }),
        1 => (0..3usize).prop_map(|file| DirEdit::Delete { file }),
    ]
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for f in FILES {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
}

proptest! {
    #![proptest_config(config(150, "fuzz_model_dir"))]

    #[test]
    fn edited_model_dirs_load_or_give_one_error(which in 0..2usize, edits in prop::collection::vec(dir_edit(), 1..4)) {
        let t = tempfile::tempdir().unwrap();
        let dir = t.path().join("m");
        copy_dir(&saved()[which].1, &dir);
        for e in &edits {
            match e {
                DirEdit::Json { normalizer, edit } => {
                    let p = dir.join(if *normalizer { NORMALIZER_FILE } else { CONFIG_FILE });
                    let Ok(bytes) = std::fs::read(&p) else { continue };
                    let Ok(v) = serde_json::from_slice::<serde_json::Value>(&bytes) else { continue };
                    std::fs::write(&p, serde_json::to_vec_pretty(&apply_json(&v, edit)).unwrap()).unwrap();
                }
                DirEdit::Text { file, edit } => {
                    let p = dir.join(FILES[*file]);
                    if let Ok(bytes) = std::fs::read(&p) {
                        std::fs::write(&p, apply_text(&bytes, edit)).unwrap();
                    }
                }
                DirEdit::Delete { file } => {
                    let _ = std::fs::remove_file(dir.join(FILES[*file]));
                }
            }
        }
        match TrainedModel::load(&dir) {
            Ok(m) => {
                let windows = vec![ctsdg_sim::nn::synthetic::synthetic_domain("A", 0, 1, 9)[0].features(); 3];
                let p = m.predict_proba(&windows);
                match p {
                    Ok(p) => prop_assert!(p.iter().all(|r| r.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x))), "{:?}", p),
                    Err(e) => prop_assert!(false, "loaded but cannot predict: {}", e),
                }
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains(&dir.display().to_string()), "the error names neither the directory nor a file: {}", msg);
                prop_assert_eq!(msg.lines().count(), 1, "one line: {}", msg);
            }
        }
    }
}

#[test]
fn the_unedited_model_dirs_load() {
    for (_, dir) in saved() {
        assert!(TrainedModel::load(dir).is_ok());
    }
}
