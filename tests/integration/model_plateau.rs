//! Convergence that means convergence: a run forced onto an early plateau (a learning
//! rate so small that no weight moves, so the validation loss never improves after
//! the first epoch and the accuracy stays that of the initialisation) is restarted
//! once from a seed derived from its own and, still on a plateau, flagged and not
//! counted as converged; a healthy run is neither restarted nor flagged.
use ctsdg_sim::model::train::{self, NoProgress, TrainSpec};
use ctsdg_sim::model::{self, TrainOptions, TrainedModel};
use ctsdg_sim::nn::synthetic::synthetic_domains;

fn train_erm(lr: f64) -> TrainedModel {
    let s = synthetic_domains(&["FT-1", "FT-2"], 80, 4);
    let spec = TrainSpec {
        method: "erm".into(),
        hparams: serde_json::json!({ "lr": lr }).as_object().cloned().unwrap(),
        seed: 3,
        source_domains: vec!["FT-1".into(), "FT-2".into()],
        options: TrainOptions { max_epochs: 40, patience: 12, ..Default::default() },
    };
    model::train(&s, &spec, &mut NoProgress).unwrap()
}

#[test]
fn a_run_forced_onto_an_early_plateau_is_restarted_once_and_flagged() {
    let stuck = train_erm(1e-12);
    let c = &stuck.config;
    eprintln!("stuck: best epoch {:?}, val acc {:?}, epochs {}, restart {:?}", c.best_epoch, c.best_val_acc, c.epochs_run, c.restart);
    assert!(c.best_epoch.unwrap() < train::PLATEAU_EPOCHS, "{c:?}");
    let restart = c.restart.expect("an early plateau is restarted");
    assert_eq!(restart.seed, train::restart_seed(3));
    assert_ne!(restart.seed, 3);
    assert_eq!(c.plateau, Some(true), "still on a plateau after the restart: flagged");
    assert_eq!(c.converged, Some(false), "a plateau is not convergence although early stopping ended it");
    assert!(c.stopped_early);
    // The record survives saving and loading.
    let dir = tempfile::tempdir().unwrap();
    stuck.save(dir.path()).unwrap();
    let loaded = TrainedModel::load(dir.path()).unwrap();
    assert_eq!((loaded.config.restart, loaded.config.plateau, loaded.config.converged), (c.restart, c.plateau, c.converged));

    let healthy = train_erm(1e-2);
    let h = &healthy.config;
    eprintln!("healthy: best epoch {:?}, val acc {:?}, epochs {}", h.best_epoch, h.best_val_acc, h.epochs_run);
    assert_eq!((h.restart, h.plateau), (None, Some(false)), "{h:?}");
    assert_eq!(h.converged, Some(h.stopped_early && h.epochs_run >= train::MIN_EPOCHS));
}

#[test]
fn the_plateau_rule_follows_its_definition() {
    let prior = Some(0.5);
    assert_eq!(train::early_plateau(Some(3), Some(0.69), prior), Some(true));
    assert_eq!(train::early_plateau(Some(3), Some(0.71), prior), Some(false), "learned above the prior");
    assert_eq!(train::early_plateau(Some(train::PLATEAU_EPOCHS), Some(0.5), prior), Some(false), "not within the first epochs");
    assert_eq!(train::early_plateau(None, Some(0.5), prior), None);
    assert!(train::is_converged(true, train::MIN_EPOCHS, Some(false)));
    assert!(!train::is_converged(true, train::MIN_EPOCHS - 1, Some(false)), "stopped before the minimum");
    assert!(!train::is_converged(true, 50, Some(true)), "an early plateau");
    assert!(!train::is_converged(false, 50, Some(false)), "hit the cap");
}
