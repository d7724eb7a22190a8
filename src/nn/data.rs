//! In-memory training data: samples of the source domains, split at random into
//! train and validation (the target domains never enter here), normalised, and
//! gathered into time-major batch tensors.
use super::features::Features;
use super::normalizer::{Normalizer, Window};
use super::{NnError, DEVICE};
use crate::sample::{Sample, N_FEATURES, WINDOW_STEPS};
use candle_core::Tensor;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

/// A model input: `WINDOW_STEPS` steps of the model's inputs, step after step
/// (`Normalizer::apply`).
pub type Input = Vec<f32>;

/// A raw window as an [`Input`] of the raw representation (no standardisation).
pub fn flat(w: &Window) -> Input {
    w.iter().flatten().copied().collect()
}

/// Normalised windows with class and domain indices.
#[derive(Debug, Clone, Default)]
pub struct Split {
    /// Normalised inputs (all of one width).
    pub x: Vec<Input>,
    /// Class per window (0 = yield, 1 = pass).
    pub y: Vec<u32>,
    /// Index of the window's domain in the list of source domains.
    pub domain: Vec<u32>,
}

impl Split {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The windows `idx` as one time-major tensor.
    ///
    /// # Shapes
    /// `[WINDOW_STEPS * B, width]`, row `t * B + b` = step `t` of window `idx[b]`.
    pub fn batch_x(&self, idx: &[usize]) -> Result<Tensor, NnError> {
        Ok(windows_tensor(idx.iter().map(|&i| &self.x[i]), idx.len())?)
    }

    /// Classes of `idx` as a `[B]` u32 tensor.
    pub fn batch_y(&self, idx: &[usize]) -> Result<Tensor, NnError> {
        let y: Vec<u32> = idx.iter().map(|&i| self.y[i]).collect();
        Ok(Tensor::from_vec(y, idx.len(), &DEVICE)?)
    }
}

/// Inputs per step of `x` (one window's inputs).
fn width_of(x: &[f32]) -> usize {
    x.len() / WINDOW_STEPS
}

/// Time-major tensor `[WINDOW_STEPS * n, width]` of `n` inputs of one width (the raw
/// width for `n = 0`).
pub fn windows_tensor<'a>(windows: impl Iterator<Item = &'a Input> + Clone, n: usize) -> candle_core::Result<Tensor> {
    let width = windows.clone().next().map_or(N_FEATURES, |x| width_of(x));
    Tensor::from_vec(windows_vec(windows, n), (WINDOW_STEPS * n, width), &DEVICE)
}

/// The values of [`windows_tensor`] as a plain row-major vector.
///
/// # Panics
/// If the inputs are not all of one width.
pub fn windows_vec<'a>(windows: impl Iterator<Item = &'a Input>, n: usize) -> Vec<f32> {
    let mut windows = windows.peekable();
    let width = windows.peek().map_or(N_FEATURES, |x| width_of(x));
    let mut data = vec![0f32; WINDOW_STEPS * n * width];
    for (b, w) in windows.enumerate() {
        assert_eq!(w.len(), WINDOW_STEPS * width, "inputs of one width");
        for (t, step) in w.chunks_exact(width).enumerate() {
            let o = (t * n + b) * width;
            data[o..o + width].copy_from_slice(step);
        }
    }
    data
}

/// Source-domain data ready for training.
#[derive(Debug, Clone)]
pub struct TrainData {
    pub train: Split,
    pub val: Split,
    /// Fitted on `train` only; its `features` are the inputs of `x`.
    pub normalizer: Normalizer,
    /// Source domain names; `Split::domain` indexes this list.
    pub domains: Vec<String>,
}

impl TrainData {
    /// Splits `samples` (all from `domains`) at random into train and a validation
    /// share `val_fraction` (at least one window each), fits the normaliser on the
    /// training part and normalises both (raw inputs).
    pub fn from_samples(samples: &[Sample], domains: &[String], val_fraction: f64, rng: &mut StdRng) -> Result<TrainData, NnError> {
        Self::from_samples_with(samples, domains, val_fraction, Features::Raw, rng)
    }

    /// [`Self::from_samples`] with the inputs `features` (computed from each window
    /// alone, standardised by a normaliser fitted on the training part).
    pub fn from_samples_with(samples: &[Sample], domains: &[String], val_fraction: f64, features: Features, rng: &mut StdRng) -> Result<TrainData, NnError> {
        if !(0.0..1.0).contains(&val_fraction) {
            return Err(NnError::Config(format!("val_fraction must be in [0, 1), got {val_fraction}")));
        }
        if samples.len() < 2 {
            return Err(NnError::Data(format!("need at least 2 source samples, got {}", samples.len())));
        }
        let mut order: Vec<usize> = (0..samples.len()).collect();
        order.shuffle(rng);
        let n_val = ((samples.len() as f64 * val_fraction).round() as usize).clamp(usize::from(val_fraction > 0.0), samples.len() - 1);
        let (val_idx, train_idx) = order.split_at(n_val);
        let domain_of = |s: &Sample| -> Result<u32, NnError> {
            domains
                .iter()
                .position(|d| *d == s.domain)
                .map(|p| p as u32)
                .ok_or_else(|| NnError::Data(format!("sample {} is from domain '{}', not a source domain", s.sample_id, s.domain)))
        };
        let raw_train: Vec<Window> = train_idx.iter().map(|&i| samples[i].features()).collect();
        let normalizer = Normalizer::fit_features(features, &raw_train);
        let make = |idx: &[usize]| -> Result<Split, NnError> {
            let mut s = Split::default();
            for &i in idx {
                s.x.push(normalizer.apply(&samples[i].features()));
                s.y.push(samples[i].label.class() as u32);
                s.domain.push(domain_of(&samples[i])?);
            }
            Ok(s)
        };
        Ok(TrainData { train: make(train_idx)?, val: make(val_idx)?, normalizer: normalizer.clone(), domains: domains.to_vec() })
    }
}

/// A held-out split of one domain's samples (the in-domain ceiling): indices into the
/// samples, each in exactly one part, both in ascending order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holdout {
    pub train: Vec<usize>,
    pub test: Vec<usize>,
}

/// Splits `samples` at random into a training part holding `train_fraction` of each
/// class (rounded, at least one sample of a class in each part when the class has two
/// or more) and a test part holding the rest, so both parts keep the domain's class
/// balance. The same `rng` state gives the same split.
pub fn holdout_split(samples: &[Sample], train_fraction: f64, rng: &mut StdRng) -> Result<Holdout, NnError> {
    if !(train_fraction > 0.0 && train_fraction < 1.0) {
        return Err(NnError::Config(format!("train_fraction must be in (0, 1), got {train_fraction}")));
    }
    if samples.len() < 2 {
        return Err(NnError::Data(format!("need at least 2 samples to hold some out, got {}", samples.len())));
    }
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for class in [0usize, 1] {
        let mut idx: Vec<usize> = (0..samples.len()).filter(|&i| samples[i].label.class() == class).collect();
        idx.shuffle(rng);
        let n_train = if idx.len() < 2 { idx.len() } else { ((idx.len() as f64 * train_fraction).round() as usize).clamp(1, idx.len() - 1) };
        train.extend_from_slice(&idx[..n_train]);
        test.extend_from_slice(&idx[n_train..]);
    }
    if test.is_empty() {
        return Err(NnError::Data("the held-out part is empty (too few samples per class)".into()));
    }
    train.sort_unstable();
    test.sort_unstable();
    Ok(Holdout { train, test })
}
