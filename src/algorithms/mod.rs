//! The `Algorithm` trait every predictor implements, and the registry of predictors
//! keyed by name (DomainBed's shape: construct from the input spec, the number of
//! source domains and typed hyperparameters; `update` on a batch that carries domain
//! labels and returns named losses; `predict`; weights out and in).
//!
//! Adding an algorithm is one file with a struct, its hyperparameter struct
//! (`Default` from the original paper, `validate`), and one line in [`ALGORITHMS`];
//! the shared training loop (`model::train`), the CLI, the model directory and the
//! registry tests pick it up. Algorithms never implement epochs, batching, early
//! stopping or progress reporting themselves.
//!
//! Every baseline has the paper's recurrent front end (`phi_x`, then a GRU) and is
//! sized to within 10% of CTSDG's 5,794 parameters; the pieces they share (front end
//! and classifier, gradient reversal, discriminators) are in `common.rs`.
//!
//! | name | what | file |
//! | --- | --- | --- |
//! | `ctsdg` | CTSDG (VRNN + contrastive match learning + L_r), stabilised: the contrastive terms on q(x), phase 1 ends when l_con converges, fresh Adam for phase 2 | `ctsdg.rs` |
//! | `ctsdg-paper` | CTSDG read literally: the contrastive terms on phi's 2-d output, fixed phase 1, Adam carried over | `ctsdg.rs` |
//! | `ctsdg-no-lv` | ablation: without `L_v` | `ctsdg.rs` |
//! | `ctsdg-no-con` | ablation: without `l_con` (Omega stays a random match) | `ctsdg.rs` |
//! | `ctsdg-l1` | ablation: `L_beta` = l1 | `ctsdg.rs` |
//! | `ctsdg-l2` | ablation: `L_beta` = l2 | `ctsdg.rs` |
//! | `erm` | empirical risk minimisation, same recurrent front end, cross-entropy only | `erm.rs` |
//! | `irm` | IRMv1 penalty (per-domain gradient w.r.t. a dummy logit scale), annealed | `irm.rs` |
//! | `mixup` | inter-domain mixup of windows and labels, `lam ~ Beta(alpha, alpha)` | `mixup.rs` |
//! | `ccsa` | contrastive semantic alignment: same class across domains pulled, other class pushed past a margin | `ccsa.rs` |
//! | `dann` | domain discriminator over the source domains behind gradient reversal | `dann.rs` |
//! | `cdann` | one domain discriminator per class (class-conditional adversary) | `cdann.rs` (runs on `dann.rs`) |
//! | `vrada` | VRNN + source-domain discriminator behind gradient reversal | `vrada.rs` |
//! | `cvae` | conditional VAE over the window (DESIRE-style), classification head as decoder | `cvae.rs` |
//! | `gan` | generator/discriminator over both trajectories (Social-GAN-style) + classification head | `gan.rs` |
//! | `gnn` | two-node A/B interaction graph, NRI node->edge->node->edge messages, edge readout | `gnn.rs` |
//! | `cv-tta` | reference: A passes iff its constant-velocity time to arrival `-s_A / v_A` (v from the last two steps) is below B's; ties yield | `physics.rs` |
//! | `gap-tta` | reference: A passes iff `TTA_B - TTA_A` exceeds a critical gap grid-searched on the source training split | `physics.rs` |
//! | `logistic-tta` | learned reference: logistic regression on the time-to-arrival features (`nn::features`) | `tta_refs.rs` |
//! | `forest-tta` | learned reference: random forest on the time-to-arrival features | `tta_refs.rs` |
//!
//! Every learned entry (`reference: false`) takes the hyperparameter `features`, its
//! per-step input representation (`nn::features::Features`: `"raw"`, the default,
//! `"tta"` or `"raw+tta"`): the registry builds the method at that input width and the
//! training data's front end (`nn::data`, `nn::normalizer`) computes those inputs. The
//! default is not written into the resolved hyperparameters (so `features = "raw"`
//! leaves a job key as it was), and any other value is.
//!
//! References (`reference: true`) are rules, not learned networks: the training loop
//! runs no epoch for them (`Algorithm::trains_by_epochs`), and they read physical units
//! through the normaliser handed over by `Algorithm::attach_normalizer`.

pub mod ccsa;
pub mod cdann;
pub mod common;
pub mod ctsdg;
pub mod cvae;
pub mod dann;
pub mod erm;
pub mod gan;
pub mod gnn;
pub mod irm;
pub mod mixup;
pub mod physics;
pub mod tta_refs;
pub mod vrada;

use crate::sample::{N_FEATURES, WINDOW_STEPS};
use crate::nn::data::{Split, TrainData};
use crate::nn::features::Features;
use crate::nn::{NnError, Normalizer};
use candle_core::Tensor;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::HashMap;

/// Errors of algorithm construction and training.
#[derive(Debug, thiserror::Error)]
pub enum AlgorithmError {
    #[error("unknown method '{name}' (available: {available})")]
    UnknownMethod { name: String, available: String },
    #[error("{algorithm}: hyperparameter {field} must be {range}, got {value}")]
    OutOfRange { algorithm: &'static str, field: &'static str, range: &'static str, value: String },
    #[error("{algorithm}: bad hyperparameters: {msg}")]
    BadHparams { algorithm: &'static str, msg: String },
    #[error("{algorithm}: hyperparameter {field} ({value}) must be less than the training option max_epochs ({max_epochs}): {why}")]
    Budget { algorithm: &'static str, field: &'static str, value: usize, max_epochs: usize, why: &'static str },
    #[error("{algorithm}: {msg}")]
    Unsupported { algorithm: &'static str, msg: String },
    /// The method cannot train on this few source domains (CTSDG matches windows
    /// across domains; the domain-adversarial methods tell domains apart). Typed so
    /// that the benchmark can show "needs >= 2 sources" instead of a failed job.
    #[error("{algorithm}: needs at least {needed} source domains {why}, got {got}")]
    TooFewDomains { algorithm: &'static str, needed: usize, got: usize, why: &'static str },
    #[error("tensor operation failed: {0}")]
    Candle(candle_core::Error),
    #[error("{0}")]
    Nn(NnError),
}

// By hand rather than `#[from]`: the message already shows the cause, and a `#[from]`
// source would make `{:#}` print it a second time.
impl From<candle_core::Error> for AlgorithmError {
    fn from(e: candle_core::Error) -> Self {
        AlgorithmError::Candle(e)
    }
}

impl From<NnError> for AlgorithmError {
    fn from(e: NnError) -> Self {
        AlgorithmError::Nn(e)
    }
}

/// Shape of the inputs and outputs every algorithm is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct InputSpec {
    /// Steps per window (10).
    pub steps: usize,
    /// Inputs per step (4: s_A, d_A, s_B, d_B; a learned method with other `features`
    /// is built at their width, `nn::features`).
    pub features: usize,
    /// Number of classes (2: yield, pass).
    pub classes: usize,
}

impl Default for InputSpec {
    fn default() -> Self {
        InputSpec { steps: WINDOW_STEPS, features: N_FEATURES, classes: 2 }
    }
}

/// A mini-batch: indices into a training split (which also gives algorithms such as
/// CTSDG access to matched partners outside the batch).
pub struct Batch<'a> {
    pub data: &'a Split,
    pub idx: &'a [usize],
}

impl Batch<'_> {
    pub fn len(&self) -> usize {
        self.idx.len()
    }
    pub fn is_empty(&self) -> bool {
        self.idx.is_empty()
    }
    /// `[T * B, 4]`, time-major.
    pub fn x(&self) -> Result<Tensor, NnError> {
        self.data.batch_x(self.idx)
    }
    /// `[B]` u32 classes.
    pub fn y(&self) -> Result<Tensor, NnError> {
        self.data.batch_y(self.idx)
    }
    pub fn labels(&self) -> Vec<u32> {
        self.idx.iter().map(|&i| self.data.y[i]).collect()
    }
    pub fn domains(&self) -> Vec<u32> {
        self.idx.iter().map(|&i| self.data.domain[i]).collect()
    }
}

/// Named losses of one update, the total first (name `"loss"`).
pub type Losses = Vec<(&'static str, f64)>;

/// A trainable predictor.
pub trait Algorithm {
    /// Registry name.
    fn name(&self) -> &'static str;
    /// Number of trainable scalars.
    fn n_params(&self) -> usize;
    /// The resolved hyperparameters (recorded in `config.json`).
    fn hparams(&self) -> serde_json::Value;
    /// Called before each epoch's updates with the whole training split (CTSDG
    /// initialises and refreshes its match function here).
    fn begin_epoch(&mut self, _epoch: usize, _train: &Split) -> Result<(), AlgorithmError> {
        Ok(())
    }
    /// Short name of the training phase at `epoch`, for progress displays.
    fn phase(&self, _epoch: usize) -> &'static str {
        "train"
    }
    /// Whether the validation loss of `epoch` takes part in model selection and early
    /// stopping (CTSDG: only in phase 2, when the classifier is trained).
    fn selects_model(&self, _epoch: usize) -> bool {
        true
    }
    /// Rejects a training budget the method cannot use, naming the hyperparameter
    /// (CTSDG: `phase1_epochs` must leave room for phase 2 below `max_epochs`).
    fn check_budget(&self, _max_epochs: usize) -> Result<(), AlgorithmError> {
        Ok(())
    }
    /// Whether the method is trained by the shared epoch loop (`false`: a reference
    /// whose few parameters [`Algorithm::fit_direct`] sets in one pass; the loop then
    /// runs no epoch).
    fn trains_by_epochs(&self) -> bool {
        true
    }
    /// Sets a non-epoch method's parameters from the training split in one pass (a
    /// closed form or a grid search); never called for epoch-trained methods.
    fn fit_direct(&mut self, _data: &TrainData) -> Result<(), AlgorithmError> {
        Ok(())
    }
    /// Hands over the input normaliser of the model (fitted on the training split), so
    /// that a method which computes in physical units can undo the standardisation of
    /// its inputs. Called by training before the first update and by loading a model
    /// directory; learned methods ignore it.
    fn attach_normalizer(&mut self, _normalizer: &Normalizer) {}
    /// The input representation the method reads (the hyperparameter `features` of a
    /// learned method; references read raw windows). Training builds its data with it.
    fn features(&self) -> Features {
        Features::Raw
    }
    /// One optimisation step on `batch`; returns the named losses.
    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError>;
    /// Class probabilities.
    ///
    /// # Shapes
    /// `x: [T * N, 4]` time-major, normalised -> `[N, classes]`.
    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError>;
    /// The latent representation the classifier reads, for figures such as t-SNE
    /// (`None`: the method has none to show; the default).
    ///
    /// # Shapes
    /// `x: [T * N, 4]` time-major, normalised -> `[N, D]`.
    fn latent(&self, _x: &Tensor, _n: usize) -> Result<Option<Tensor>, AlgorithmError> {
        Ok(None)
    }
    /// Deep copies of all weights, by name.
    fn state(&self) -> Result<Vec<(String, Tensor)>, AlgorithmError>;
    /// Overwrites all weights; the message names the missing or mismatched tensor.
    fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<(), String>;
}

/// A registry entry.
pub struct AlgorithmEntry {
    pub name: &'static str,
    /// One line for help texts and tables.
    pub description: &'static str,
    /// Version of the method's implementation: bump it whenever a change (a default, a
    /// loss, the training schedule) can change its results, so that benchmark job keys
    /// (which include it) never reuse results of an older version.
    pub version: &'static str,
    /// A reference predictor (a physics rule or another non-learned baseline), shown
    /// and labelled as a reference beside the learned methods in every table.
    pub reference: bool,
    /// The defaults as JSON (the typed struct's `Default`, serialised).
    pub default_hparams: fn() -> serde_json::Value,
    /// The input representation the entry defaults to: `raw` for every entry of
    /// [`ALGORITHMS`]; another for a learned method's representation variant
    /// (`erm@tta`, [`find`]), which resolves its hyperparameters with this `features`.
    pub features: Features,
    /// Builds the algorithm from the input spec, the number of source domains, the
    /// complete hyperparameters (JSON of the typed struct) and a seed (initial weights
    /// and training noise come from generators derived from it).
    pub build: fn(&InputSpec, usize, &serde_json::Value, u64) -> Result<Box<dyn Algorithm>, AlgorithmError>,
}

/// A registry entry of one of CTSDG's variants (`ctsdg.rs` reads the variant's
/// defaults from its name). Version "3" enters every variant's job keys.
macro_rules! ctsdg_variant {
    ($name:literal, $description:literal) => {
        AlgorithmEntry {
            name: $name,
            description: $description,
            version: "3",
            reference: false,
            default_hparams: || to_json(&ctsdg::CtsdgHparams::for_variant($name)),
            features: Features::Raw,
            build: |s, n, h, seed| learned($name, s, n, h, seed, |s, n, h, seed| ctsdg::build($name, s, n, h, seed)),
        }
    };
}

/// Every algorithm, by name.
pub const ALGORITHMS: &[AlgorithmEntry] = &[
    ctsdg_variant!("ctsdg", "CTSDG: VRNN, contrastive match learning on q(x) until l_con converges, then L_y + gamma L_v + lambda L_r with a fresh Adam"),
    ctsdg_variant!("ctsdg-paper", "CTSDG read literally: l_con, Omega and L_r on phi's 2-d output, fixed-length phase 1, Adam carried into phase 2"),
    ctsdg_variant!("ctsdg-no-lv", "CTSDG without L_v (ablation)"),
    ctsdg_variant!("ctsdg-no-con", "CTSDG without l_con: L_r on random matches (ablation)"),
    ctsdg_variant!("ctsdg-l1", "CTSDG with L_beta = l1 (ablation)"),
    ctsdg_variant!("ctsdg-l2", "CTSDG with L_beta = l2 (ablation)"),
    AlgorithmEntry {
        name: "erm",
        description: "ERM: phi_x + GRU front end and classifier, cross-entropy only",
        version: "2",
        reference: false,
        default_hparams: || to_json(&erm::ErmHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("erm", s, n, h, seed, erm::build),
    },
    AlgorithmEntry {
        name: "irm",
        description: "IRM: IRMv1 penalty (per-domain dummy-scale gradient), annealed, on the ERM network",
        version: "2",
        reference: false,
        default_hparams: || to_json(&irm::IrmHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("irm", s, n, h, seed, irm::build),
    },
    AlgorithmEntry {
        name: "mixup",
        description: "Mixup: inter-domain mixup of windows and labels, Beta(alpha, alpha), on the ERM network",
        version: "2",
        reference: false,
        default_hparams: || to_json(&mixup::MixupHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("mixup", s, n, h, seed, mixup::build),
    },
    AlgorithmEntry {
        name: "ccsa",
        description: "CCSA: cross-entropy plus contrastive semantic alignment of cross-domain pairs",
        version: "2",
        reference: false,
        default_hparams: || to_json(&ccsa::CcsaHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("ccsa", s, n, h, seed, ccsa::build),
    },
    AlgorithmEntry {
        name: "dann",
        description: "DANN: domain discriminator behind gradient reversal, Ganin's lambda schedule",
        version: "2",
        reference: false,
        default_hparams: || to_json(&dann::DannHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("dann", s, n, h, seed, dann::build),
    },
    AlgorithmEntry {
        name: "cdann",
        description: "C-DANN: one domain discriminator per class behind gradient reversal",
        version: "2",
        reference: false,
        default_hparams: || to_json(&cdann::CdannHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("cdann", s, n, h, seed, cdann::build),
    },
    AlgorithmEntry {
        name: "vrada",
        description: "VRADA: VRNN with a source-domain discriminator behind gradient reversal",
        version: "2",
        reference: false,
        default_hparams: || to_json(&vrada::VradaHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("vrada", s, n, h, seed, vrada::build),
    },
    AlgorithmEntry {
        name: "cvae",
        description: "CVAE (DESIRE-style): conditional VAE over the window, latent-conditioned classification head",
        version: "2",
        reference: false,
        default_hparams: || to_json(&cvae::CvaeHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("cvae", s, n, h, seed, cvae::build),
    },
    AlgorithmEntry {
        name: "gan",
        description: "GAN (Social-GAN-style): generator/discriminator over both trajectories, classification head",
        version: "2",
        reference: false,
        default_hparams: || to_json(&gan::GanHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("gan", s, n, h, seed, gan::build),
    },
    AlgorithmEntry {
        name: "gnn",
        description: "GNN (NRI-style): two-node A/B graph, node->edge->node->edge messages, edge readout",
        version: "2",
        reference: false,
        default_hparams: || to_json(&gnn::GnnHparams::default()),
        features: Features::Raw,
        build: |s, n, h, seed| learned("gnn", s, n, h, seed, gnn::build),
    },
    AlgorithmEntry {
        name: "cv-tta",
        description: "Reference: A passes iff its constant-velocity time to the conflict point is smaller than B's (no training)",
        version: "1",
        reference: true,
        default_hparams: || to_json(&physics::PhysicsHparams::default()),
        features: Features::Raw,
        build: |s, _n, h, _seed| physics::build("cv-tta", physics::Rule::ConstantVelocity, s, h),
    },
    AlgorithmEntry {
        name: "gap-tta",
        description: "Reference: gap acceptance, A passes iff B's constant-velocity arrival is more than a critical gap (fitted on the sources) after A's",
        version: "1",
        reference: true,
        default_hparams: || to_json(&physics::PhysicsHparams::default()),
        features: Features::Raw,
        build: |s, _n, h, _seed| physics::build("gap-tta", physics::Rule::GapAcceptance, s, h),
    },
    AlgorithmEntry {
        name: "logistic-tta",
        description: "Learned reference: logistic regression on the time-to-arrival features (both TTAs, their difference, accelerations, lateral offsets)",
        version: "1",
        reference: true,
        default_hparams: || to_json(&tta_refs::LogisticHparams::default()),
        features: Features::Raw,
        build: |s, _n, h, seed| tta_refs::build("logistic-tta", tta_refs::Learner::Logistic, s, h, seed),
    },
    AlgorithmEntry {
        name: "forest-tta",
        description: "Learned reference: random forest on the time-to-arrival features, seeded",
        version: "1",
        reference: true,
        default_hparams: || to_json(&tta_refs::ForestHparams::default()),
        features: Features::Raw,
        build: |s, _n, h, seed| tta_refs::build("forest-tta", tta_refs::Learner::Forest, s, h, seed),
    },
];

/// The entry called `name`: one of [`ALGORITHMS`], or `M@F`, learned method `M` with
/// the input representation `F` other than `raw` (e.g. `erm@tta`, `ctsdg@raw+tta`: the
/// same method as `M` with `features = F`, named apart so that a benchmark can run
/// both side by side).
pub fn find(name: &str) -> Result<&'static AlgorithmEntry, AlgorithmError> {
    if let Some(e) = ALGORITHMS.iter().find(|e| e.name == name) {
        return Ok(e);
    }
    if let Some(e) = representation_variants().iter().find(|e| e.name == name) {
        return Ok(e);
    }
    let learned: Vec<&str> = ALGORITHMS.iter().filter(|e| !e.reference).map(|e| e.name).collect();
    let reps: Vec<&str> = Features::ALL.iter().filter(|f| !f.is_raw()).map(|f| f.as_str()).collect();
    Err(AlgorithmError::UnknownMethod {
        name: name.to_string(),
        available: format!("{}; and M@{} for a learned method M ({})", ALGORITHMS.iter().map(|e| e.name).collect::<Vec<_>>().join(", "), reps.join(" or M@"), learned.join(", ")),
    })
}

/// The name of learned method `base` with input representation `features` (`base`
/// itself for `raw`).
pub fn variant_name(base: &str, features: Features) -> String {
    if features.is_raw() {
        base.to_string()
    } else {
        format!("{base}@{features}")
    }
}

/// `M@F` for every learned entry `M` and representation `F` other than `raw`, built
/// once.
fn representation_variants() -> &'static [AlgorithmEntry] {
    static VARIANTS: std::sync::OnceLock<Vec<AlgorithmEntry>> = std::sync::OnceLock::new();
    VARIANTS.get_or_init(|| {
        let mut out = Vec::new();
        for e in ALGORITHMS.iter().filter(|e| !e.reference) {
            for f in Features::ALL.into_iter().filter(|f| !f.is_raw()) {
                out.push(AlgorithmEntry {
                    name: Box::leak(variant_name(e.name, f).into_boxed_str()),
                    description: Box::leak(format!("{} (features = \"{f}\")", e.description).into_boxed_str()),
                    version: e.version,
                    reference: false,
                    default_hparams: e.default_hparams,
                    features: f,
                    build: e.build,
                });
            }
        }
        out
    })
}

/// The hyperparameter of every learned entry that chooses its input representation.
pub const FEATURES_KEY: &str = "features";

/// A registry constructor.
pub type BuildFn = fn(&InputSpec, usize, &serde_json::Value, u64) -> Result<Box<dyn Algorithm>, AlgorithmError>;

/// The constructor of a learned entry: reads and removes `features` from the
/// hyperparameters (default `raw`), builds the method with `inner` at that input width
/// and, for other inputs than `raw`, wraps it so that it reports them ([`Learned`]).
/// `spec.features` may be the raw width (the callers' default) or the
/// representation's.
pub fn learned(name: &'static str, spec: &InputSpec, n_domains: usize, hp: &serde_json::Value, seed: u64, inner: BuildFn) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let mut hp = hp.clone();
    let features = match hp.as_object_mut().and_then(|m| m.remove(FEATURES_KEY)) {
        None => Features::Raw,
        Some(v) => serde_json::from_value(v.clone()).map_err(|e| AlgorithmError::BadHparams { algorithm: name, msg: format!("{FEATURES_KEY} = {v}: {e}") })?,
    };
    if spec.features != N_FEATURES && spec.features != features.width() {
        return Err(AlgorithmError::Unsupported { algorithm: name, msg: format!("features '{features}' have {} inputs per step, the input spec {}", features.width(), spec.features) });
    }
    let alg = inner(&InputSpec { features: features.width(), ..*spec }, n_domains, &hp, seed)?;
    Ok(if features.is_raw() { alg } else { Box::new(Learned { inner: alg, features }) })
}

/// A learned method over inputs other than `raw`: the method itself, reporting its
/// `features` (in [`Algorithm::features`] and in its hyperparameters).
struct Learned {
    inner: Box<dyn Algorithm>,
    features: Features,
}

impl Algorithm for Learned {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn n_params(&self) -> usize {
        self.inner.n_params()
    }
    fn hparams(&self) -> serde_json::Value {
        let mut v = self.inner.hparams();
        if let serde_json::Value::Object(m) = &mut v {
            m.insert(FEATURES_KEY.to_string(), serde_json::Value::String(self.features.as_str().to_string()));
        }
        v
    }
    fn begin_epoch(&mut self, epoch: usize, train: &Split) -> Result<(), AlgorithmError> {
        self.inner.begin_epoch(epoch, train)
    }
    fn phase(&self, epoch: usize) -> &'static str {
        self.inner.phase(epoch)
    }
    fn selects_model(&self, epoch: usize) -> bool {
        self.inner.selects_model(epoch)
    }
    fn check_budget(&self, max_epochs: usize) -> Result<(), AlgorithmError> {
        self.inner.check_budget(max_epochs)
    }
    fn trains_by_epochs(&self) -> bool {
        self.inner.trains_by_epochs()
    }
    fn fit_direct(&mut self, data: &TrainData) -> Result<(), AlgorithmError> {
        self.inner.fit_direct(data)
    }
    fn attach_normalizer(&mut self, normalizer: &Normalizer) {
        self.inner.attach_normalizer(normalizer)
    }
    fn features(&self) -> Features {
        self.features
    }
    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        self.inner.update(batch)
    }
    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        self.inner.predict(x, n)
    }
    fn latent(&self, x: &Tensor, n: usize) -> Result<Option<Tensor>, AlgorithmError> {
        self.inner.latent(x, n)
    }
    fn state(&self) -> Result<Vec<(String, Tensor)>, AlgorithmError> {
        self.inner.state()
    }
    fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<(), String> {
        self.inner.load_state(state)
    }
}

impl AlgorithmEntry {
    /// The entry's defaults with `overrides` applied (keys must be fields of the
    /// algorithm's hyperparameters, or `features` for a learned entry; unknown keys are
    /// rejected when building). `features = "raw"`, the default, is left out, as the
    /// defaults leave it out, so that it resolves to what no override does.
    pub fn resolve_hparams(&self, overrides: &serde_json::Map<String, serde_json::Value>) -> serde_json::Value {
        let mut v = (self.default_hparams)();
        if let serde_json::Value::Object(m) = &mut v {
            if !self.features.is_raw() {
                m.insert(FEATURES_KEY.to_string(), serde_json::Value::String(self.features.as_str().to_string()));
            }
            for (k, x) in overrides {
                m.insert(k.clone(), x.clone());
            }
            if !self.reference && m.get(FEATURES_KEY).and_then(|f| f.as_str()) == Some(Features::Raw.as_str()) {
                m.remove(FEATURES_KEY);
            }
        }
        v
    }

    /// Whether `key` is one of the entry's hyperparameters.
    pub fn accepts(&self, key: &str) -> bool {
        (!self.reference && key == FEATURES_KEY) || (self.default_hparams)().get(key).is_some()
    }
}

/// Parses one `key=value` hyperparameter override; the value is read as JSON when it
/// parses (`0.1`, `true`, `"l1"`), else as a plain string (`l1`).
pub fn parse_hparam(s: &str) -> Result<(String, serde_json::Value), String> {
    let (k, v) = s.split_once('=').ok_or_else(|| format!("hyperparameter '{s}' is not key=value"))?;
    let k = k.trim();
    if k.is_empty() {
        return Err(format!("hyperparameter '{s}' has an empty key"));
    }
    let v = v.trim();
    let val = serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.to_string()));
    Ok((k.to_string(), val))
}

/// Hyperparameter structs: checked once, with errors naming the field and range.
pub trait Hparams: Serialize + DeserializeOwned + Default {
    fn validate(&self) -> Result<(), AlgorithmError>;
}

/// Reads and validates typed hyperparameters from JSON.
pub fn typed_hparams<H: Hparams>(algorithm: &'static str, v: &serde_json::Value) -> Result<H, AlgorithmError> {
    let h: H = serde_path_to_error::deserialize(v.clone()).map_err(|e| AlgorithmError::BadHparams { algorithm, msg: e.to_string() })?;
    h.validate()?;
    Ok(h)
}

/// Range check helper: `Err(OutOfRange)` unless `ok`.
pub fn check(algorithm: &'static str, field: &'static str, ok: bool, range: &'static str, value: impl std::fmt::Display) -> Result<(), AlgorithmError> {
    if ok {
        Ok(())
    } else {
        Err(AlgorithmError::OutOfRange { algorithm, field, range, value: value.to_string() })
    }
}

fn to_json<T: Serialize>(t: &T) -> serde_json::Value {
    serde_json::to_value(t).expect("hyperparameters serialise")
}

/// Derives a named generator from an algorithm seed.
pub fn rng_for(seed: u64, name: &str) -> rand::rngs::StdRng {
    use rand::SeedableRng;
    rand::rngs::StdRng::seed_from_u64(crate::util::derive_seed(seed, name))
}
