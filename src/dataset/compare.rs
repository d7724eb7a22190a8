//! `compare`: two dataset domains side by side (e.g. a synthetic domain against a
//! recorded one, to calibrate the first), each measure with a distance:
//!
//! - distributions (speed of A and of B at the window's end, the arrival gap
//!   `t_cross_B - t_cross_A`, the window-end TTA): mean, std, quartiles of each side;
//!   distances: Wasserstein-1 (the mean absolute difference between the two quantile
//!   functions, in the measure's unit) and the two-sample Kolmogorov-Smirnov
//!   statistic (largest gap between the empirical CDFs, 0..1);
//! - single values (std(d) of each path over every window step, the `cv-tta` reference
//!   rule's accuracy, the pass share): the absolute difference.
//!
//! The `cv-tta` accuracy is the registered reference predictor's (trained and scored
//! through `model`, exactly as the benchmark's reference rows), not a second copy of
//! the rule. A domain compared with itself has every distance 0.
use crate::sample::{LateralSpread, Label, Sample};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("{path}: {msg}")]
    NotADomain { path: PathBuf, msg: String },
    #[error("{path}: {source}")]
    Dataset { path: PathBuf, source: crate::dataset::DatasetError },
    #[error("{path}: the cv-tta reference rule: {msg}")]
    Reference { path: PathBuf, msg: String },
}

/// Summary of one side's sample of a distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dist {
    pub n: usize,
    pub mean: f64,
    pub std: f64,
    pub p25: f64,
    pub median: f64,
    pub p75: f64,
}

/// One distribution measure of both domains and their distances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DistMeasure {
    pub name: String,
    pub unit: String,
    pub a: Dist,
    pub b: Dist,
    /// Wasserstein-1 distance, in `unit`.
    pub wasserstein1: f64,
    /// Two-sample Kolmogorov-Smirnov statistic, 0..1.
    pub ks: f64,
}

/// One single-valued measure of both domains and their absolute difference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValueMeasure {
    pub name: String,
    pub unit: String,
    pub a: f64,
    pub b: f64,
    pub abs_diff: f64,
}

/// One domain's identity in a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Side {
    /// The directory as given.
    pub dir: PathBuf,
    /// The domain name its windows carry (the first window's).
    pub domain: String,
    pub windows: usize,
    /// Windows labelled yield, pass.
    pub yield_n: usize,
    pub pass_n: usize,
}

/// `compare`'s result (also its `--json` output).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub a: Side,
    pub b: Side,
    pub distributions: Vec<DistMeasure>,
    pub values: Vec<ValueMeasure>,
}

/// One distribution measure of a sample: its name, unit and value.
pub struct Measure {
    pub name: &'static str,
    pub unit: &'static str,
    pub of: fn(&Sample) -> f64,
}

impl Measure {
    /// The measure's finite values over `s`, sorted.
    pub fn values(&self, s: &[Sample]) -> Vec<f64> {
        sorted(s.iter().map(self.of))
    }
}

fn v_a_end(s: &Sample) -> f64 {
    s.window.last().map_or(f64::NAN, |w| w.v_a_mps)
}
fn v_b_end(s: &Sample) -> f64 {
    s.window.last().map_or(f64::NAN, |w| w.v_b_mps)
}
fn arrival_gap(s: &Sample) -> f64 {
    s.t_cross_b_s - s.t_cross_a_s
}
fn window_end_tta(s: &Sample) -> f64 {
    s.window_end_tta_s
}

/// The distribution measures, in the order of [`Comparison::distributions`].
pub const MEASURES: [Measure; 4] = [
    Measure { name: "speed of A at the window's end", unit: "m/s", of: v_a_end },
    Measure { name: "speed of B at the window's end", unit: "m/s", of: v_b_end },
    Measure { name: "arrival gap t_cross_B - t_cross_A", unit: "s", of: arrival_gap },
    Measure { name: "window-end TTA", unit: "s", of: window_end_tta },
];

/// Sorted finite values.
fn sorted(xs: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = xs.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Quantile `q` of sorted `v` (linear interpolation between order statistics).
fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

fn dist(v: &[f64]) -> Dist {
    let n = v.len();
    let mean = if n == 0 { f64::NAN } else { v.iter().sum::<f64>() / n as f64 };
    let std = if n == 0 { f64::NAN } else { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt() };
    Dist { n, mean, std, p25: quantile(v, 0.25), median: quantile(v, 0.5), p75: quantile(v, 0.75) }
}

/// Walks the merged sorted samples: at every distinct value, the two empirical CDFs
/// just after it, and the distance to the next value (`f(gap, F_a, F_b)` summed).
fn cdf_walk(a: &[f64], b: &[f64], mut f: impl FnMut(f64, f64, f64)) {
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let x = match (a.get(i), b.get(j)) {
            (Some(&p), Some(&q)) => p.min(q),
            (Some(&p), None) => p,
            (None, Some(&q)) => q,
            (None, None) => unreachable!(),
        };
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        let next = match (a.get(i), b.get(j)) {
            (Some(&p), Some(&q)) => p.min(q),
            (Some(&p), None) => p,
            (None, Some(&q)) => q,
            (None, None) => x,
        };
        f(next - x, i as f64 / a.len() as f64, j as f64 / b.len() as f64);
    }
}

/// Wasserstein-1 distance of two sorted samples: the integral of `|F_a - F_b|`.
pub fn wasserstein1(a: &[f64], b: &[f64]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::NAN;
    }
    let mut w = 0.0;
    cdf_walk(a, b, |gap, fa, fb| w += gap * (fa - fb).abs());
    w
}

/// Two-sample Kolmogorov-Smirnov statistic of two sorted samples: `sup |F_a - F_b|`.
pub fn ks_statistic(a: &[f64], b: &[f64]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::NAN;
    }
    let mut d: f64 = 0.0;
    cdf_walk(a, b, |_, fa, fb| d = d.max((fa - fb).abs()));
    d
}

/// Reads a dataset domain directory, with one error saying what it is not.
pub fn read(dir: &Path) -> Result<Vec<Sample>, CompareError> {
    let not = |msg: String| CompareError::NotADomain { path: dir.to_path_buf(), msg };
    if !dir.exists() {
        return Err(not("no such directory".into()));
    }
    if !dir.is_dir() {
        return Err(not("not a directory (give a dataset domain directory: DATASET/DOMAIN)".into()));
    }
    for f in [crate::dataset::INTERACTIONS_CSV, crate::dataset::WINDOWS_CSV] {
        if !dir.join(f).is_file() {
            let hint = match crate::dataset::list_domains(dir) {
                Ok(ds) if !ds.is_empty() => format!(" (it looks like a dataset of domains {}: give one of them, e.g. {})", ds.join(", "), dir.join(&ds[0]).display()),
                _ => String::new(),
            };
            return Err(not(format!("not a dataset domain: it has no {f}{hint}")));
        }
    }
    let s = crate::dataset::read_domain(dir).map_err(|source| CompareError::Dataset { path: dir.to_path_buf(), source })?;
    if s.is_empty() {
        return Err(not("holds no windows".into()));
    }
    Ok(s)
}

/// Accuracy of the registered `cv-tta` reference predictor on `samples` (fitted on
/// them with no epochs, as in a benchmark's reference rows; the rule has no weights).
pub fn cv_tta_accuracy(samples: &[Sample]) -> Result<f64, String> {
    let domain = samples[0].domain.clone();
    // The samples relabelled to one source domain (the rule ignores domains).
    let one: Vec<Sample> = samples.iter().map(|s| Sample { domain: domain.clone(), ..s.clone() }).collect();
    let spec = crate::model::train::TrainSpec {
        method: "cv-tta".into(),
        hparams: Default::default(),
        seed: 0,
        source_domains: vec![domain],
        options: crate::model::TrainOptions::default(),
    };
    let model = crate::model::train(&one, &spec, &mut crate::model::train::NoProgress).map_err(|e| e.to_string())?;
    Ok(model.evaluate(&one).map_err(|e| e.to_string())?.accuracy)
}

fn side(dir: &Path, s: &[Sample]) -> Side {
    let pass_n = s.iter().filter(|x| x.label == Label::Pass).count();
    Side { dir: dir.to_path_buf(), domain: s[0].domain.clone(), windows: s.len(), yield_n: s.len() - pass_n, pass_n }
}

/// Compares the dataset domains in `dir_a` and `dir_b`.
pub fn compare(dir_a: &Path, dir_b: &Path) -> Result<Comparison, CompareError> {
    let (a, b) = (read(dir_a)?, read(dir_b)?);
    compare_samples(dir_a, &a, dir_b, &b)
}

/// [`compare`] on samples already read (`dir_*` name them in errors and output).
pub fn compare_samples(dir_a: &Path, a: &[Sample], dir_b: &Path, b: &[Sample]) -> Result<Comparison, CompareError> {
    let distributions = MEASURES
        .iter()
        .map(|m| {
            let (va, vb) = (m.values(a), m.values(b));
            DistMeasure { name: m.name.to_string(), unit: m.unit.to_string(), a: dist(&va), b: dist(&vb), wasserstein1: wasserstein1(&va, &vb), ks: ks_statistic(&va, &vb) }
        })
        .collect();
    let (la, lb) = (LateralSpread::of(a), LateralSpread::of(b));
    let acc = |dir: &Path, s: &[Sample]| cv_tta_accuracy(s).map_err(|msg| CompareError::Reference { path: dir.to_path_buf(), msg });
    let (ca, cb) = (acc(dir_a, a)?, acc(dir_b, b)?);
    let pass = |s: &[Sample]| s.iter().filter(|x| x.label == Label::Pass).count() as f64 / s.len() as f64;
    let value = |name: &str, unit: &str, x: f64, y: f64| ValueMeasure { name: name.into(), unit: unit.into(), a: x, b: y, abs_diff: (x - y).abs() };
    let values = vec![
        value("std(d) of A over every window step", "m", la.std_d_a_m, lb.std_d_a_m),
        value("std(d) of B over every window step", "m", la.std_d_b_m, lb.std_d_b_m),
        value("cv-tta reference rule's accuracy", "share", ca, cb),
        value("class balance: share of pass", "share", pass(a), pass(b)),
    ];
    Ok(Comparison { a: side(dir_a, a), b: side(dir_b, b), distributions, values })
}

impl Comparison {
    /// The side-by-side text table `compare` prints.
    pub fn render(&self) -> String {
        let mut rows: Vec<[String; 4]> = Vec::new();
        let head = |s: &Side| format!("{} ({})", s.domain, s.dir.display());
        rows.push(["measure".into(), head(&self.a), head(&self.b), "distance".into()]);
        let count = |s: &Side| format!("{} ({} yield, {} pass)", s.windows, s.yield_n, s.pass_n);
        rows.push(["windows".into(), count(&self.a), count(&self.b), String::new()]);
        for m in &self.distributions {
            let d = |x: &Dist| format!("{:.2} +- {:.2} [{:.2}, {:.2}, {:.2}]", x.mean, x.std, x.p25, x.median, x.p75);
            rows.push([format!("{} ({})", m.name, m.unit), d(&m.a), d(&m.b), format!("W1 {:.3} {}, KS {:.3}", m.wasserstein1, m.unit, m.ks)]);
        }
        for v in &self.values {
            let (x, y, diff) = if v.unit == "share" {
                (format!("{:.1}%", v.a * 100.0), format!("{:.1}%", v.b * 100.0), format!("|diff| {:.1} points", v.abs_diff * 100.0))
            } else {
                (format!("{:.3} {}", v.a, v.unit), format!("{:.3} {}", v.b, v.unit), format!("|diff| {:.3} {}", v.abs_diff, v.unit))
            };
            rows.push([v.name.clone(), x, y, diff]);
        }
        let widths: Vec<usize> = (0..4).map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
        let mut out = String::new();
        for (i, r) in rows.iter().enumerate() {
            let line: Vec<String> = r.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
            let _ = writeln!(out, "{}", line.join("  ").trim_end());
            if i == 0 {
                let _ = writeln!(out, "{}", widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>().join("  "));
            }
        }
        let _ = writeln!(out, "\nDistributions: mean +- std [25%, median, 75%]; W1 = Wasserstein-1 distance (in the unit), KS = Kolmogorov-Smirnov statistic (0..1). Single values: absolute difference.");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_of_known_samples() {
        // Shifted by 1: W1 = 1, the CDFs differ by 1/3 at most; disjoint: KS = 1.
        assert!((wasserstein1(&[0.0, 1.0, 2.0], &[1.0, 2.0, 3.0]) - 1.0).abs() < 1e-12);
        assert!((ks_statistic(&[0.0, 1.0, 2.0], &[1.0, 2.0, 3.0]) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(ks_statistic(&[0.0, 1.0], &[5.0, 6.0]), 1.0);
        assert!((wasserstein1(&[0.0, 1.0], &[5.0, 6.0]) - 5.0).abs() < 1e-12);
        // Different sizes: {0} against {0, 2}: W1 = 0.5 * 2 = 1, KS = 0.5.
        assert!((wasserstein1(&[0.0], &[0.0, 2.0]) - 1.0).abs() < 1e-12);
        assert!((ks_statistic(&[0.0], &[0.0, 2.0]) - 0.5).abs() < 1e-12);
        // Ties and identical samples: 0.
        let v = [1.0, 1.0, 2.0, 5.0];
        assert_eq!(wasserstein1(&v, &v), 0.0);
        assert_eq!(ks_statistic(&v, &v), 0.0);
        assert!((quantile(&[1.0, 2.0, 3.0, 4.0], 0.5) - 2.5).abs() < 1e-12);
    }
}
