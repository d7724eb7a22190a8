//! Statistics of the result tables: runs keyed by (split, seed) so that two methods
//! are compared on the same data and training seed, paired differences, and a seeded
//! (hence deterministic) percentile bootstrap of their mean.
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Resamples of the bootstrap.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;
/// Confidence level of the intervals.
pub const CONFIDENCE: f64 = 0.95;
/// Parent seed of every bootstrap; each interval derives its own from a context string
/// ([`seed_for`]), so a table's intervals do not depend on the order they are computed.
pub const BOOTSTRAP_SEED: u64 = 20_240_611;

/// One run's number in a table, with what pairs it with other methods' runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Split label (or `in-domain <target>`).
    pub split: String,
    /// Seed index.
    pub seed: u64,
    /// The value (an accuracy in 0..1, or a count).
    pub value: f64,
    /// Training stopped before the epoch cap (`None`: not recorded).
    pub converged: Option<bool>,
    /// Source-validation accuracy at the class prior (`None`: not recorded).
    pub degenerate: Option<bool>,
}

/// Mean of `xs` (0 for none).
pub fn mean(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        0.0
    } else {
        xs.iter().sum::<f64>() / xs.len() as f64
    }
}

/// Sample standard deviation (n - 1; 0 for fewer than two values).
pub fn sample_std(xs: &[f64]) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    let m = mean(xs);
    (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() as f64 - 1.0)).sqrt()
}

/// `a - b` for every (split, seed) present in both, ordered by (split, seed).
pub fn paired(a: &[Run], b: &[Run]) -> Vec<f64> {
    let mut out: Vec<(&str, u64, f64)> =
        a.iter().filter_map(|x| b.iter().find(|y| y.split == x.split && y.seed == x.seed).map(|y| (x.split.as_str(), x.seed, x.value - y.value))).collect();
    out.sort_by(|p, q| p.0.cmp(q.0).then(p.1.cmp(&q.1)));
    out.into_iter().map(|p| p.2).collect()
}

/// The bootstrap seed of an interval named by `context` (e.g. `paired-erm/<row>/<method>`).
pub fn seed_for(context: &str) -> u64 {
    crate::util::derive_seed(BOOTSTRAP_SEED, context)
}

/// Percentile bootstrap interval ([`CONFIDENCE`]) of the mean of `xs`, from
/// [`BOOTSTRAP_RESAMPLES`] resamples drawn with `seed`; `None` for fewer than two values.
pub fn bootstrap_ci(xs: &[f64], seed: u64) -> Option<(f64, f64)> {
    if xs.len() < 2 {
        return None;
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let n = xs.len();
    let mut means: Vec<f64> = (0..BOOTSTRAP_RESAMPLES).map(|_| (0..n).map(|_| xs[rng.random_range(0..n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let tail = (1.0 - CONFIDENCE) / 2.0;
    let at = |q: f64| means[((q * (BOOTSTRAP_RESAMPLES - 1) as f64).round() as usize).min(BOOTSTRAP_RESAMPLES - 1)];
    Some((at(tail), at(1.0 - tail)))
}

/// The column to mark as best among `means`: the highest, and only when the bootstrap
/// interval of its paired differences against the runner-up (over the (split, seed)
/// pairs in `runs`) lies above 0. `context` seeds the bootstrap.
pub fn significant_best(means: &[Option<f64>], runs: &[Vec<Run>], context: &str) -> Option<usize> {
    let mut order: Vec<(usize, f64)> = means.iter().enumerate().filter_map(|(i, m)| m.map(|m| (i, m))).collect();
    order.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let (&(best, _), &(second, _)) = (order.first()?, order.get(1)?);
    let d = paired(&runs[best], &runs[second]);
    let (lo, _) = bootstrap_ci(&d, seed_for(&format!("{context}/{best}-{second}")))?;
    (lo > 0.0).then_some(best)
}
