//! Pieces the baselines share, so each baseline file holds only what is its own: the
//! recurrent front end with the classifier, an optimised parameter set, gradient
//! reversal, discriminator heads, the domain adversary of DANN, C-DANN and VRADA, and
//! the `Algorithm` methods every baseline implements the same way.
//!
//! # Gradient reversal
//! candle 0.11 has no gradient-reversal layer, and its `backward` cannot build
//! second-order graphs, but an identity with `detach` gives one exactly:
//! `y = d + (x - d) * (-lambda)` with `d = x.detach()`. Forward, `x - d` is exactly 0,
//! so `y` equals `x` bit for bit; backward, `d` has no gradient and the second term
//! passes `-lambda` times the upstream gradient to `x`. A discriminator fed `y` thus
//! learns to tell the domains apart while the encoder below it receives the
//! negated, `lambda`-scaled gradient (Ganin & Lempitsky 2015), all in one backward
//! pass and one optimiser step.
use super::{rng_for, typed_hparams, AlgorithmError, Hparams, InputSpec};
use crate::nn::frontend::{Classifier, RecurrentEncoder};
use crate::nn::losses::cross_entropy;
use crate::nn::optim::{Adam, AdamConfig};
use crate::nn::params::{Linear, Params};
use crate::nn::DEVICE;
use candle_core::{DType, Tensor};
use rand::rngs::StdRng;
use std::collections::HashMap;

type CResult<T> = candle_core::Result<T>;

/// `Err(Unsupported)` unless `spec` is the input every algorithm is built for.
pub fn require_default_spec(algorithm: &'static str, spec: &InputSpec) -> Result<(), AlgorithmError> {
    if *spec != InputSpec::default() {
        return Err(AlgorithmError::Unsupported { algorithm, msg: format!("built for {:?} inputs, got {spec:?}", InputSpec::default()) });
    }
    Ok(())
}

/// `Err(Unsupported)` unless `spec` is the default but for its inputs per step, which
/// must be the width of an input representation (`nn::features::Features`: the
/// registry builds a learned method at the width of its `features`).
pub fn require_known_width(algorithm: &'static str, spec: &InputSpec) -> Result<(), AlgorithmError> {
    let d = InputSpec::default();
    if spec.steps != d.steps || spec.classes != d.classes || crate::nn::features::Features::of_width(spec.features).is_none() {
        return Err(AlgorithmError::Unsupported { algorithm, msg: format!("built for {} steps, {} classes and 4, 7 or 11 inputs per step, got {spec:?}", d.steps, d.classes) });
    }
    Ok(())
}

/// The start of every baseline's constructor: checks the input spec, reads and
/// validates the typed hyperparameters, and returns them with the generator for the
/// initial weights (derived from `seed`) and an empty parameter set.
pub fn start<H: Hparams>(algorithm: &'static str, spec: &InputSpec, hp: &serde_json::Value, seed: u64) -> Result<(H, StdRng, Params), AlgorithmError> {
    require_known_width(algorithm, spec)?;
    Ok((typed_hparams(algorithm, hp)?, rng_for(seed, "init"), Params::new()))
}

/// `Err(TooFewDomains)` for domain-adversarial methods trained on fewer than two domains.
pub fn require_domains(algorithm: &'static str, n_domains: usize) -> Result<(), AlgorithmError> {
    if n_domains < 2 {
        return Err(AlgorithmError::TooFewDomains { algorithm, needed: 2, got: n_domains, why: "to tell apart" });
    }
    Ok(())
}

/// The value of a scalar tensor.
pub fn scalar(t: &Tensor) -> CResult<f64> {
    Ok(t.to_scalar::<f32>()? as f64)
}

/// A scalar zero (the neutral start of a sum of loss terms).
pub fn zero() -> CResult<Tensor> {
    Tensor::zeros((), DType::F32, &DEVICE)
}

/// Gradient reversal: identity forward, `-lambda` times the gradient backward (see
/// the module doc for the technique).
pub fn grad_reverse(x: &Tensor, lambda: f64) -> CResult<Tensor> {
    let d = x.detach();
    &d + (x - &d)?.affine(-lambda, 0.0)?
}

/// Ganin & Lempitsky's schedule for the reversal weight: `max (2 / (1 + e^{-10 p}) - 1)`
/// with training progress `p = step / warmup_steps` capped at 1 (`warmup_steps = 0`:
/// `max` from the start).
pub fn ganin_lambda(max: f64, step: usize, warmup_steps: usize) -> f64 {
    if warmup_steps == 0 {
        return max;
    }
    let p = (step as f64 / warmup_steps as f64).min(1.0);
    max * (2.0 / (1.0 + (-10.0 * p).exp()) - 1.0)
}

/// Positions `0..keys.len()` grouped by key (ascending keys), e.g. a batch by domain.
pub fn groups(keys: &[u32]) -> Vec<(u32, Vec<usize>)> {
    let mut out: Vec<(u32, Vec<usize>)> = Vec::new();
    let mut sorted: Vec<u32> = keys.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    for k in sorted {
        out.push((k, keys.iter().enumerate().filter(|(_, &v)| v == k).map(|(i, _)| i).collect()));
    }
    out
}

/// Rows `rows` of `t` (along dimension 0).
pub fn select_rows(t: &Tensor, rows: &[usize]) -> CResult<Tensor> {
    let ids: Vec<u32> = rows.iter().map(|&r| r as u32).collect();
    t.index_select(&Tensor::from_vec(ids, rows.len(), &DEVICE)?, 0)
}

/// `u32` values as a `[N]` tensor (class or domain indices).
pub fn index_tensor(v: &[u32]) -> CResult<Tensor> {
    Tensor::from_slice(v, v.len(), &DEVICE)
}

/// A time-major `[T * N, F]` batch as one row per window, `[N, T * F]` (row `b` = the
/// steps of window `b` one after the other).
pub fn per_window(x: &Tensor, n: usize) -> CResult<Tensor> {
    let (rows, f) = x.dims2()?;
    x.reshape((rows / n, n, f))?.transpose(0, 1)?.contiguous()?.reshape((n, rows / n * f))
}

/// The recurrent front end the paper puts in front of every baseline (`phi_x`, then a
/// GRU whose last hidden state is the representation) and the classifier `phi`
/// (`H -> 16 ReLU -> classes`), exactly as ERM has them.
#[derive(Clone)]
pub struct FrontEnd {
    pub enc: RecurrentEncoder,
    pub phi: Classifier,
}

impl FrontEnd {
    /// Parameters `enc.*` and `phi.*` over `in_dim` inputs per step (4 raw): `352 + 16
    /// (in_dim - 4) + 3 (18 H + H^2) + 16 H + 16 + 17 classes`.
    pub fn new(p: &mut Params, in_dim: usize, hidden: usize, classes: usize, rng: &mut StdRng) -> Result<Self, AlgorithmError> {
        Ok(FrontEnd { enc: RecurrentEncoder::with_input(p, "enc", in_dim, hidden, rng)?, phi: Classifier::new(p, "phi", hidden, classes, rng)? })
    }
    /// # Shapes
    /// `x: [T * N, 4]` -> `[N, H]`.
    pub fn rep(&self, x: &Tensor, n: usize) -> CResult<Tensor> {
        self.enc.forward(x, n)
    }
    /// # Shapes
    /// `x: [T * N, 4]` -> `[N, classes]`.
    pub fn logits(&self, x: &Tensor, n: usize) -> CResult<Tensor> {
        self.phi.forward(&self.enc.forward(x, n)?)
    }
    /// Class probabilities without building a graph: `[T * N, 4]` -> `[N, classes]`.
    pub fn proba(&self, x: &Tensor, n: usize) -> CResult<Tensor> {
        candle_nn::ops::softmax_last_dim(&self.phi.detached().forward(&self.enc.detached().forward(x, n)?)?)
    }
}

/// One parameter set with its own Adam (a model has one; adversarial ones such as the
/// GAN have a generator set and a discriminator set).
pub struct Trainer {
    params: Params,
    cfg: AdamConfig,
    adam: Adam,
}

impl Trainer {
    pub fn new(params: Params, lr: f64) -> Self {
        let cfg = AdamConfig::with_lr(lr);
        Trainer { adam: Adam::new(&params, cfg), params, cfg }
    }
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Back-propagates `loss` and updates this set's variables only (gradients that
    /// reach variables of other sets are ignored); returns the loss value.
    pub fn step(&mut self, loss: &Tensor) -> Result<f64, AlgorithmError> {
        let v = scalar(loss)?;
        self.adam.step(&loss.backward()?)?;
        Ok(v)
    }
    /// Starts Adam afresh (zero moments), as IRM does when its penalty weight jumps.
    pub fn reset_optimizer(&mut self) {
        self.adam = Adam::new(&self.params, self.cfg);
    }
}

/// Deep copies of the weights of several parameter sets, by name.
pub fn snapshot(parts: &[&Params]) -> Result<Vec<(String, Tensor)>, AlgorithmError> {
    let mut out = Vec::new();
    for p in parts {
        out.extend(p.snapshot()?);
    }
    Ok(out)
}

/// Overwrites several parameter sets from one map; every name must belong to exactly
/// one set and every variable must be present.
pub fn restore(parts: &[&Params], state: &HashMap<String, Tensor>) -> Result<(), String> {
    for p in parts {
        let mine: HashMap<String, Tensor> = p.vars().filter_map(|(n, _)| state.get(n).map(|t| (n.clone(), t.clone()))).collect();
        p.restore(&mine)?;
    }
    if let Some(extra) = state.keys().find(|k| !parts.iter().any(|p| p.vars().any(|(n, _)| n == *k))) {
        return Err(format!("unexpected tensor '{extra}'"));
    }
    Ok(())
}

/// A perceptron with one hidden layer, `in -> width (ReLU) -> out`, raw outputs (the
/// discriminators and small heads; DomainBed's are 3 x 256 wide, which would be three
/// times the whole model here).
#[derive(Clone)]
pub struct Head {
    pub l1: Linear,
    pub l2: Linear,
}

impl Head {
    /// Parameters: `(in + 1) width + (width + 1) out`.
    pub fn new(p: &mut Params, name: &str, in_dim: usize, width: usize, out: usize, rng: &mut StdRng) -> Result<Self, AlgorithmError> {
        Ok(Head { l1: p.linear(&format!("{name}.0"), in_dim, width, rng)?, l2: p.linear(&format!("{name}.1"), width, out, rng)? })
    }
    /// # Shapes
    /// `[N, in]` -> `[N, out]`.
    pub fn forward(&self, x: &Tensor) -> CResult<Tensor> {
        self.l2.forward(&self.l1.forward(x)?.relu()?)
    }
    pub fn detached(&self) -> Self {
        Head { l1: self.l1.detached(), l2: self.l2.detached() }
    }
}

/// Domain discriminator(s) behind a gradient reversal: one over all windows (DANN,
/// VRADA) or one per class, each seeing only its class's windows (C-DANN).
#[derive(Clone)]
pub struct DomainAdversary {
    heads: Vec<Head>,
}

impl DomainAdversary {
    /// `n_heads` = 1 (marginal) or the number of classes (class-conditional);
    /// parameters `n_heads ((in + 1) width + (width + 1) n_domains)`.
    pub fn new(p: &mut Params, in_dim: usize, width: usize, n_domains: usize, n_heads: usize, rng: &mut StdRng) -> Result<Self, AlgorithmError> {
        let heads = (0..n_heads).map(|k| Head::new(p, &format!("disc{k}"), in_dim, width, n_domains, rng)).collect::<Result<_, _>>()?;
        Ok(DomainAdversary { heads })
    }

    /// Domain cross-entropy of the discriminator(s) on `rep` after gradient reversal
    /// with weight `lambda`. Class-conditional: each class's windows go to that class's
    /// head, and the per-class losses are averaged over the classes present (so every
    /// class weighs the same, DomainBed's class-balanced weighting).
    ///
    /// # Shapes
    /// `rep: [N, in]`; `domains`, `classes`: `N` each. Returns a scalar.
    pub fn loss(&self, rep: &Tensor, domains: &[u32], classes: &[u32], lambda: f64) -> CResult<Tensor> {
        let rev = grad_reverse(rep, lambda)?;
        if self.heads.len() == 1 {
            return cross_entropy(&self.heads[0].forward(&rev)?, &index_tensor(domains)?);
        }
        let by_class = groups(classes);
        let mut total = zero()?;
        for (k, rows) in &by_class {
            let d: Vec<u32> = rows.iter().map(|&r| domains[r]).collect();
            let logits = self.heads[*k as usize].forward(&select_rows(&rev, rows)?)?;
            total = (total + cross_entropy(&logits, &index_tensor(&d)?)?)?;
        }
        total.affine(1.0 / by_class.len().max(1) as f64, 0.0)
    }
}

/// The `Algorithm` methods every baseline implements the same way: its registry name,
/// and parameter count, weights and hyperparameters read from the named fields (each
/// field is a [`Trainer`]; `self.hp` is the typed hyperparameter struct). The name is
/// a literal, or `field f` for a name kept in `self.f` (one struct, several entries).
macro_rules! common_methods {
    (field $name:ident, $($part:ident),+) => {
        fn name(&self) -> &'static str {
            self.$name
        }
        $crate::algorithms::common::common_methods!(@rest $($part),+);
    };
    ($name:literal, $($part:ident),+) => {
        fn name(&self) -> &'static str {
            $name
        }
        $crate::algorithms::common::common_methods!(@rest $($part),+);
    };
    (@rest $($part:ident),+) => {
        fn n_params(&self) -> usize {
            0 $(+ self.$part.params().count())+
        }
        fn hparams(&self) -> serde_json::Value {
            serde_json::to_value(&self.hp).expect("hyperparameters serialise")
        }
        fn state(&self) -> Result<Vec<(String, candle_core::Tensor)>, $crate::algorithms::AlgorithmError> {
            $crate::algorithms::common::snapshot(&[$(self.$part.params()),+])
        }
        fn load_state(&mut self, state: &std::collections::HashMap<String, candle_core::Tensor>) -> Result<(), String> {
            $crate::algorithms::common::restore(&[$(self.$part.params()),+], state)
        }
    };
}
pub(crate) use common_methods;
