//! Learned references on the physics features: a logistic regression (`logistic-tta`)
//! and a random forest (`forest-tta`) on a window's time-to-arrival features
//! ([`crate::nn::features::tta_features`]: both times to arrival, their difference,
//! both accelerations and lateral offsets at the window's last step). They sit beside
//! the rules `cv-tta` and `gap-tta`: where a rule on the arrival times is nearly
//! perfect, they show whether learning on the same quantities adds anything, and
//! where a learned network on raw inputs loses to the rule, whether the input
//! representation is the reason.
//!
//! Both are fitted in one pass on the source domains' training split
//! ([`Algorithm::fit_direct`]; the epoch loop runs no epoch), by the `linfa` crates,
//! and are seeded. Like the rules, they read physical units by undoing the model's
//! input normaliser.
//!
//! - **`logistic-tta`**: `linfa-logistic`'s L2-regularised logistic regression
//!   (L-BFGS) on the features standardised with the training split's mean and
//!   standard deviation (saved with the model). `p_pass` is its probability.
//! - **`forest-tta`**: a random forest of `linfa-trees` decision trees (Gini), each on
//!   a bootstrap sample of the training split and a random subset of the features,
//!   both drawn from the run's seed (the bagging is done here rather than by
//!   `linfa-ensemble`, whose fit drops sample weights and whose vote breaks ties in
//!   hash order; see [`TtaReference::fit_forest`]). `p_pass` is the share of trees
//!   that vote pass. The trees are saved as JSON bytes in one tensor.
//!
//! Outputs are clipped to [`P_FLOOR`], `1 - P_FLOOR` and kept [`P_MARGIN`] from 0.5
//! on their side, as the rules' are; exactly 0.5 (a tied vote) is `yield`.
//!
//! # Hyperparameters
//! | Method | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- | --- |
//! | `logistic-tta` | `alpha` | 0.01 | L2 penalty on the coefficients | [0, 1e6] |
//! | `logistic-tta` | `max_iterations` | 200 | L-BFGS iterations at most | [1, 100000] |
//! | `forest-tta` | `n_trees` | 64 | trees | [1, 10000] |
//! | `forest-tta` | `max_depth` | 8 | depth of each tree | [1, 64] |
//! | `forest-tta` | `bootstrap_proportion` | 0.7 | share of the training split each tree sees | (0, 1] |
//! | `forest-tta` | `feature_proportion` | 0.6 | share of the features each tree sees | (0, 1] |
use super::physics::{P_FLOOR, P_MARGIN};
use super::{check, rng_for, typed_hparams, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::algorithms::common::require_default_spec;
use crate::nn::data::{Split, TrainData};
use crate::nn::features::{tta_features, N_TTA};
use crate::nn::normalizer::{unnormalize, Window};
use crate::nn::{Normalizer, DEVICE};
use candle_core::Tensor;
use linfa::prelude::{Fit, Predict};
use linfa::Dataset;
use ndarray::{Array1, Array2, Axis};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Hyperparameters of `logistic-tta` (module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogisticHparams {
    pub alpha: f64,
    pub max_iterations: u64,
}

impl Default for LogisticHparams {
    fn default() -> Self {
        LogisticHparams { alpha: 0.01, max_iterations: 200 }
    }
}

impl Hparams for LogisticHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("logistic-tta", "alpha", (0.0..=1e6).contains(&self.alpha), "in [0, 1e6]", self.alpha)?;
        check("logistic-tta", "max_iterations", (1..=100_000).contains(&self.max_iterations), "in [1, 100000]", self.max_iterations)
    }
}

/// Hyperparameters of `forest-tta` (module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForestHparams {
    pub n_trees: usize,
    pub max_depth: usize,
    pub bootstrap_proportion: f64,
    pub feature_proportion: f64,
}

impl Default for ForestHparams {
    fn default() -> Self {
        ForestHparams { n_trees: 64, max_depth: 8, bootstrap_proportion: 0.7, feature_proportion: 0.6 }
    }
}

impl Hparams for ForestHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("forest-tta", "n_trees", (1..=10_000).contains(&self.n_trees), "in [1, 10000]", self.n_trees)?;
        check("forest-tta", "max_depth", (1..=64).contains(&self.max_depth), "in [1, 64]", self.max_depth)?;
        let share = |p: f64| p > 0.0 && p <= 1.0;
        check("forest-tta", "bootstrap_proportion", share(self.bootstrap_proportion), "in (0, 1]", self.bootstrap_proportion)?;
        check("forest-tta", "feature_proportion", share(self.feature_proportion), "in (0, 1]", self.feature_proportion)
    }
}

type Tree = linfa_trees::DecisionTree<f64, usize>;

/// Extra weight of a yield window in `forest-tta`'s trees, so that no leaf ties.
const TIE_WEIGHT: f32 = 1e-4;

/// What a fitted reference holds.
enum Fitted {
    /// Standardisation (mean, std) of the features, coefficients, intercept.
    Logistic { mean: [f64; N_TTA], std: [f64; N_TTA], coef: [f64; N_TTA], intercept: f64 },
    /// Each tree with the feature columns it reads.
    Forest { trees: Vec<(Tree, Vec<usize>)> },
}

/// Which learner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Learner {
    Logistic,
    Forest,
}

/// A learned reference on the physics features.
pub struct TtaReference {
    name: &'static str,
    learner: Learner,
    logistic: LogisticHparams,
    forest: ForestHparams,
    seed: u64,
    normalizer: Option<Normalizer>,
    fitted: Option<Fitted>,
}

/// Registry constructor.
pub fn build(name: &'static str, learner: Learner, spec: &InputSpec, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    require_default_spec(name, spec)?;
    let (logistic, forest) = match learner {
        Learner::Logistic => (typed_hparams(name, hp)?, ForestHparams::default()),
        Learner::Forest => (LogisticHparams::default(), typed_hparams(name, hp)?),
    };
    Ok(Box::new(TtaReference { name, learner, logistic, forest, seed, normalizer: None, fitted: None }))
}

/// The feature matrix `[n, N_TTA]` of raw windows.
fn feature_matrix(raw: &[Window]) -> Array2<f64> {
    let mut x = Array2::zeros((raw.len(), N_TTA));
    for (mut row, w) in x.rows_mut().into_iter().zip(raw) {
        for (v, f) in row.iter_mut().zip(tta_features(w)) {
            *v = f;
        }
    }
    x
}

/// `p_pass` kept off 0 and 1, and off 0.5 on its side (0.5 itself: yield).
fn decided(p: f64) -> f64 {
    let p = p.clamp(P_FLOOR, 1.0 - P_FLOOR);
    if p > 0.5 {
        p.max(0.5 + P_MARGIN)
    } else {
        p.min(0.5 - P_MARGIN)
    }
}

fn tensor_f64s(state: &HashMap<String, Tensor>, name: &str, len: usize) -> Result<Vec<f64>, String> {
    let t = state.get(name).ok_or_else(|| format!("missing tensor '{name}'"))?;
    let v = t.flatten_all().and_then(|t| t.to_vec1::<f64>()).map_err(|e| format!("tensor '{name}': {e}"))?;
    if v.len() != len || v.iter().any(|x| !x.is_finite()) {
        return Err(format!("tensor '{name}' must hold {len} finite values, got {v:?}"));
    }
    Ok(v)
}

impl TtaReference {
    fn normalizer(&self) -> Result<&Normalizer, AlgorithmError> {
        self.normalizer.as_ref().ok_or(AlgorithmError::Unsupported { algorithm: self.name, msg: "no input normaliser attached (the features need physical units)".into() })
    }

    fn unsupported(&self, msg: impl Into<String>) -> AlgorithmError {
        AlgorithmError::Unsupported { algorithm: self.name, msg: msg.into() }
    }

    fn raw(&self, split: &Split) -> Result<Vec<Window>, AlgorithmError> {
        let n = self.normalizer()?;
        Ok(split.x.iter().map(|w| unnormalize(n, w)).collect())
    }

    fn fit_logistic(&self, x: &Array2<f64>, y: &Array1<usize>) -> Result<Fitted, AlgorithmError> {
        let mut mean = [0.0; N_TTA];
        let mut std = [1.0; N_TTA];
        for (j, col) in x.axis_iter(Axis(1)).enumerate() {
            mean[j] = col.mean().unwrap_or(0.0);
            std[j] = col.std(0.0).max(1e-6);
        }
        let xs = Array2::from_shape_fn(x.dim(), |(i, j)| (x[[i, j]] - mean[j]) / std[j]);
        let fit = linfa_logistic::LogisticRegression::default()
            .alpha(self.logistic.alpha)
            .max_iterations(self.logistic.max_iterations)
            .fit(&Dataset::new(xs, y.clone()))
            .map_err(|e| self.unsupported(format!("logistic regression failed: {e}")))?;
        // The crate's positive class is the larger label, 1 = pass.
        let sign = if fit.labels().pos.class == 1 { 1.0 } else { -1.0 };
        let mut coef = [0.0; N_TTA];
        for (c, p) in coef.iter_mut().zip(fit.params()) {
            *c = sign * p;
        }
        Ok(Fitted::Logistic { mean, std, coef, intercept: sign * fit.intercept() })
    }

    /// Bagging over `linfa-trees` decision trees: each tree on a bootstrap sample of
    /// the rows and a subset of the feature columns, both drawn from the run's seed.
    /// The crate picks a leaf's class by iterating a hash map, so a leaf whose two
    /// classes weigh the same would get a class by chance: yield windows weigh
    /// `1 + TIE_WEIGHT` so that such a leaf is yield, the labels' tie rule.
    fn fit_forest(&self, x: Array2<f64>, y: Array1<usize>) -> Result<Fitted, AlgorithmError> {
        use rand::Rng;
        let h = &self.forest;
        let mut rng = rng_for(self.seed, "forest");
        let n = x.nrows();
        let rows_per_tree = ((n as f64 * h.bootstrap_proportion).ceil() as usize).max(1);
        let cols_per_tree = ((N_TTA as f64 * h.feature_proportion).ceil() as usize).clamp(1, N_TTA);
        let params = linfa_trees::DecisionTree::params().max_depth(Some(h.max_depth));
        let mut trees = Vec::with_capacity(h.n_trees);
        for _ in 0..h.n_trees {
            let rows: Vec<usize> = (0..rows_per_tree).map(|_| rng.random_range(0..n)).collect();
            let mut cols = rand::seq::index::sample(&mut rng, N_TTA, cols_per_tree).into_vec();
            cols.sort_unstable();
            let ys = y.select(Axis(0), &rows);
            let weights = ys.mapv(|c| if c == 0 { 1.0 + TIE_WEIGHT } else { 1.0 });
            let ds = Dataset::new(x.select(Axis(0), &rows).select(Axis(1), &cols), ys).with_weights(weights);
            let tree = params.fit(&ds).map_err(|e| self.unsupported(format!("decision tree failed: {e}")))?;
            trees.push((tree, cols));
        }
        Ok(Fitted::Forest { trees })
    }

    /// `p_pass` of each row of a feature matrix.
    fn p_pass(&self, x: &Array2<f64>) -> Result<Vec<f64>, AlgorithmError> {
        match self.fitted.as_ref().ok_or_else(|| self.unsupported("not fitted"))? {
            Fitted::Logistic { mean, std, coef, intercept } => Ok(x
                .rows()
                .into_iter()
                .map(|r| {
                    let z = intercept + r.iter().enumerate().map(|(j, v)| coef[j] * (v - mean[j]) / std[j]).sum::<f64>();
                    decided(1.0 / (1.0 + (-z).exp()))
                })
                .collect()),
            Fitted::Forest { trees } => {
                let mut votes = vec![0usize; x.nrows()];
                for (tree, cols) in trees {
                    let pred: Array1<usize> = tree.predict(&x.select(Axis(1), cols));
                    for (v, p) in votes.iter_mut().zip(pred) {
                        *v += p;
                    }
                }
                Ok(votes.into_iter().map(|v| decided(v as f64 / trees.len() as f64)).collect())
            }
        }
    }
}

impl Algorithm for TtaReference {
    fn name(&self) -> &'static str {
        self.name
    }
    fn n_params(&self) -> usize {
        match (&self.fitted, self.learner) {
            (Some(Fitted::Forest { trees }), _) => trees.iter().map(|(t, _)| t.iter_nodes().count()).sum(),
            (_, Learner::Logistic) => N_TTA + 1,
            (_, Learner::Forest) => 0,
        }
    }
    fn hparams(&self) -> serde_json::Value {
        match self.learner {
            Learner::Logistic => serde_json::to_value(&self.logistic),
            Learner::Forest => serde_json::to_value(&self.forest),
        }
        .expect("hyperparameters serialise")
    }
    fn trains_by_epochs(&self) -> bool {
        false
    }
    fn attach_normalizer(&mut self, normalizer: &Normalizer) {
        self.normalizer = Some(normalizer.clone());
    }
    fn fit_direct(&mut self, data: &TrainData) -> Result<(), AlgorithmError> {
        self.attach_normalizer(&data.normalizer);
        let x = feature_matrix(&self.raw(&data.train)?);
        let y: Array1<usize> = data.train.y.iter().map(|&c| c as usize).collect();
        if y.iter().all(|&c| c == y[0]) {
            return Err(self.unsupported("the training split holds one class only: nothing to fit"));
        }
        self.fitted = Some(match self.learner {
            Learner::Logistic => self.fit_logistic(&x, &y)?,
            Learner::Forest => self.fit_forest(x, y)?,
        });
        Ok(())
    }
    fn update(&mut self, _batch: &Batch) -> Result<Losses, AlgorithmError> {
        Err(self.unsupported("a reference has no training step (it is fitted by fit_direct)"))
    }
    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        let raw = crate::nn::normalizer::raw_windows(self.normalizer()?, x, n)?;
        let p = self.p_pass(&feature_matrix(&raw))?;
        let out: Vec<f32> = p.iter().flat_map(|&p| [(1.0 - p) as f32, p as f32]).collect();
        Ok(Tensor::from_vec(out, (n, 2), &DEVICE)?)
    }
    fn state(&self) -> Result<Vec<(String, Tensor)>, AlgorithmError> {
        let vec = |v: &[f64]| Tensor::from_vec(v.to_vec(), v.len(), &DEVICE);
        Ok(match self.fitted.as_ref().ok_or_else(|| self.unsupported("not fitted"))? {
            Fitted::Logistic { mean, std, coef, intercept } => vec![
                ("feature_mean".to_string(), vec(mean)?),
                ("feature_std".to_string(), vec(std)?),
                ("coef".to_string(), vec(coef)?),
                ("intercept".to_string(), vec(&[*intercept])?),
            ],
            Fitted::Forest { trees } => {
                let json = serde_json::to_vec(trees).map_err(|e| self.unsupported(format!("serialising the trees: {e}")))?;
                let len = json.len();
                vec![("forest_json".to_string(), Tensor::from_vec(json, len, &DEVICE)?)]
            }
        })
    }
    fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<(), String> {
        let names: &[&str] = match self.learner {
            Learner::Logistic => &["feature_mean", "feature_std", "coef", "intercept"],
            Learner::Forest => &["forest_json"],
        };
        if let Some(extra) = state.keys().find(|k| !names.contains(&k.as_str())) {
            return Err(format!("unexpected tensor '{extra}'"));
        }
        self.fitted = Some(match self.learner {
            Learner::Logistic => {
                let arr = |name: &str| -> Result<[f64; N_TTA], String> { Ok(tensor_f64s(state, name, N_TTA)?.try_into().expect("length checked")) };
                Fitted::Logistic { mean: arr("feature_mean")?, std: arr("feature_std")?, coef: arr("coef")?, intercept: tensor_f64s(state, "intercept", 1)?[0] }
            }
            Learner::Forest => {
                let t = state.get("forest_json").ok_or("missing tensor 'forest_json'")?;
                let bytes = t.to_vec1::<u8>().map_err(|e| format!("tensor 'forest_json': {e}"))?;
                let trees: Vec<(Tree, Vec<usize>)> = serde_json::from_slice(&bytes).map_err(|e| format!("tensor 'forest_json': {e}"))?;
                if trees.is_empty() || trees.iter().any(|(_, cols)| cols.iter().any(|&c| c >= N_TTA)) {
                    return Err("tensor 'forest_json': no trees, or a tree reads a feature that does not exist".into());
                }
                Fitted::Forest { trees }
            }
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::features::STEP_S;
    use crate::sample::{N_FEATURES, WINDOW_STEPS};

    /// A normaliser that changes nothing.
    fn identity() -> Normalizer {
        Normalizer::identity(crate::nn::features::Features::Raw)
    }

    /// A raw window of two vehicles at constant speed arriving after `tta_a`, `tta_b`
    /// seconds at the window's end.
    fn window(tta_a: f64, tta_b: f64, v_a: f64, v_b: f64) -> Window {
        let mut w = [[0f32; N_FEATURES]; WINDOW_STEPS];
        for (i, step) in w.iter_mut().enumerate() {
            let back = (WINDOW_STEPS - 1 - i) as f64 * STEP_S;
            *step = [(-(tta_a + back) * v_a) as f32, 0.0, (-(tta_b + back) * v_b) as f32, 0.0];
        }
        w
    }

    /// Windows labelled by the rule "A passes iff B arrives more than 1 s after A",
    /// with arrival times and speeds spread by a seeded generator.
    fn rule_split(n: usize, seed: u64) -> Split {
        let mut g = rng_for(seed, "test");
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for _ in 0..n {
            let ta: f64 = rand::Rng::random_range(&mut g, 0.5..4.0);
            let diff: f64 = rand::Rng::random_range(&mut g, -3.0..5.0);
            let tb = (ta + diff).max(0.2);
            let (va, vb) = (rand::Rng::random_range(&mut g, 3.0..12.0), rand::Rng::random_range(&mut g, 3.0..12.0));
            x.push(crate::nn::data::flat(&window(ta, tb, va, vb)));
            y.push(u32::from(tb - ta > 1.0));
        }
        Split { domain: vec![0; n], x, y }
    }

    /// The TTA difference (s) where `p_pass` crosses 0.5, on a sweep at A's TTA 2 s.
    fn learned_threshold(a: &dyn Algorithm) -> f64 {
        let diffs: Vec<f64> = (0..=400).map(|k| -1.0 + k as f64 * 0.01).collect();
        let wins: Vec<Window> = diffs.iter().map(|&d| window(2.0, 2.0 + d, 8.0, 8.0)).collect();
        let n = wins.len();
        let rows: Vec<f32> = (0..WINDOW_STEPS).flat_map(|t| wins.iter().flat_map(move |w| w[t])).collect();
        let x = Tensor::from_vec(rows, (WINDOW_STEPS * n, N_FEATURES), &DEVICE).unwrap();
        let p = a.predict(&x, n).unwrap().to_vec2::<f32>().unwrap();
        let first_pass = p.iter().position(|r| r[1] > r[0]).expect("some window passes");
        diffs[first_pass]
    }

    fn fitted(name: &'static str, learner: Learner, seed: u64) -> Box<dyn Algorithm> {
        let entry = crate::algorithms::find(name).unwrap();
        let mut a = build(name, learner, &InputSpec::default(), &(entry.default_hparams)(), seed).unwrap();
        let data = TrainData { train: rule_split(600, 1), val: rule_split(50, 2), normalizer: identity(), domains: vec!["synthetic".into()] };
        a.fit_direct(&data).unwrap();
        a
    }

    #[test]
    fn each_reference_recovers_a_known_gap_threshold() {
        for (name, learner) in [("logistic-tta", Learner::Logistic), ("forest-tta", Learner::Forest)] {
            let a = fitted(name, learner, 7);
            let g = learned_threshold(a.as_ref());
            assert!((g - 1.0).abs() < 0.25, "{name}: learned threshold {g:.2} s, the rule's is 1.00 s");
        }
    }

    #[test]
    fn saved_state_predicts_the_same_and_a_seed_decides_the_forest() {
        for (name, learner) in [("logistic-tta", Learner::Logistic), ("forest-tta", Learner::Forest)] {
            let a = fitted(name, learner, 7);
            let state: HashMap<String, Tensor> = a.state().unwrap().into_iter().collect();
            let entry = crate::algorithms::find(name).unwrap();
            let mut b = build(name, learner, &InputSpec::default(), &(entry.default_hparams)(), 99).unwrap();
            b.attach_normalizer(&identity());
            b.load_state(&state).unwrap();
            assert_eq!(learned_threshold(a.as_ref()), learned_threshold(b.as_ref()), "{name}");
            let again: HashMap<String, Tensor> = fitted(name, learner, 7).state().unwrap().into_iter().collect();
            let values = |t: &Tensor| t.flatten_all().unwrap().to_dtype(candle_core::DType::F64).unwrap().to_vec1::<f64>().unwrap();
            for (k, t) in &state {
                assert!(values(t) == values(&again[k]), "{name}: tensor {k} differs between two fits with one seed");
            }
        }
    }
}
