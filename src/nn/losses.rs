//! Loss terms of the paper, written on candle tensors: the VRNN's Gaussian KL and
//! negative log-likelihood (eq. 4), cross-entropy (eq. 1), the representation
//! distance `L_beta` of eq. 2 and the contrastive loss of eq. 3. Also `softplus`, used
//! to make standard deviations positive.
use candle_core::{CpuStorage, CustomOp1, DType, Layout, Shape, Tensor};
use serde::{Deserialize, Serialize};

type CResult<T> = candle_core::Result<T>;

/// ln(2 pi) / 2.
pub const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

struct Softplus;

impl CustomOp1 for Softplus {
    fn name(&self) -> &'static str {
        "softplus"
    }
    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> CResult<(CpuStorage, Shape)> {
        match storage {
            CpuStorage::F32(v) => {
                let out = candle_core::cpu_backend::unary_map(v, layout, |x: f32| if x > 20.0 { x } else { x.exp().ln_1p() });
                Ok((CpuStorage::F32(out), layout.shape().clone()))
            }
            s => Err(candle_core::Error::UnsupportedDTypeForOp(candle_core::backend::BackendStorage::dtype(s), "softplus")),
        }
    }
    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad: &Tensor) -> CResult<Option<Tensor>> {
        // d softplus(x)/dx = sigmoid(x) = 1 - exp(-softplus(x)).
        let s = res.neg()?.exp()?.affine(-1.0, 1.0)?;
        Ok(Some(grad.mul(&s)?))
    }
}

/// `ln(1 + e^x)`, elementwise (f32), with its gradient `sigmoid(x)`.
pub fn softplus(x: &Tensor) -> CResult<Tensor> {
    x.apply_op1(Softplus)
}

/// Elementwise KL(N(mu_q, sd_q^2) || N(mu_p, sd_p^2)) of diagonal Gaussians:
/// `ln(sd_p / sd_q) + (sd_q^2 + (mu_q - mu_p)^2) / (2 sd_p^2) - 1/2`.
/// All four tensors have the same shape; the result has it too (sum it yourself).
pub fn kl_diag_gauss(mu_q: &Tensor, sd_q: &Tensor, mu_p: &Tensor, sd_p: &Tensor) -> CResult<Tensor> {
    let var_p = sd_p.sqr()?;
    let num = (sd_q.sqr()? + (mu_q - mu_p)?.sqr()?)?;
    let log_ratio = (sd_p.log()? - sd_q.log()?)?;
    (log_ratio + (num / var_p.affine(2.0, 0.0)?)?)?.affine(1.0, -0.5)
}

/// Elementwise Gaussian negative log-likelihood of `x` under N(mu, sd^2):
/// `ln(2 pi)/2 + ln sd + (x - mu)^2 / (2 sd^2)`.
pub fn gauss_nll(x: &Tensor, mu: &Tensor, sd: &Tensor) -> CResult<Tensor> {
    let sq = (x - mu)?.sqr()?;
    (sd.log()? + (sq / sd.sqr()?.affine(2.0, 0.0)?)?)?.affine(1.0, HALF_LN_2PI)
}

/// Mean cross-entropy of `logits: [N, C]` against class indices `y: [N]` (u32).
pub fn cross_entropy(logits: &Tensor, y: &Tensor) -> CResult<Tensor> {
    candle_nn::loss::cross_entropy(logits, y)
}

/// The metric `L_beta` between two representations (paper eq. 2 and the ablation of
/// the supplement): cosine (the paper's choice), l1 or l2. The contrastive loss uses
/// the matching similarity: `s = cos` for cosine and `s = -distance` otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Metric {
    /// `d = 1 - cos(a, b)`, `s = cos(a, b)`.
    #[default]
    Cosine,
    /// `d = sum |a - b|`, `s = -d`.
    L1,
    /// `d = sqrt(sum (a - b)^2 + 1e-12)`, `s = -d`.
    L2,
}

/// Small constant inside norms and square roots (keeps gradients finite at 0).
const NORM_EPS: f64 = 1e-12;

fn l2_normalize(a: &Tensor) -> CResult<Tensor> {
    let n = a.sqr()?.sum_keepdim(1)?.affine(1.0, NORM_EPS)?.sqrt()?;
    a.broadcast_div(&n)
}

impl Metric {
    /// Row-wise distance: `a, b: [N, D]` -> `[N]`.
    pub fn distance(self, a: &Tensor, b: &Tensor) -> CResult<Tensor> {
        match self {
            Metric::Cosine => (l2_normalize(a)? * l2_normalize(b)?)?.sum(1)?.affine(-1.0, 1.0),
            Metric::L1 => (a - b)?.abs()?.sum(1),
            Metric::L2 => (a - b)?.sqr()?.sum(1)?.affine(1.0, NORM_EPS)?.sqrt(),
        }
    }

    /// Row-wise similarity: `a, b: [N, D]` -> `[N]`.
    pub fn similarity(self, a: &Tensor, b: &Tensor) -> CResult<Tensor> {
        match self {
            Metric::Cosine => (l2_normalize(a)? * l2_normalize(b)?)?.sum(1),
            _ => self.distance(a, b)?.neg(),
        }
    }

    /// All-pairs similarity: `a: [N, D]`, `b: [M, D]` -> `[N, M]`.
    pub fn pairwise_similarity(self, a: &Tensor, b: &Tensor) -> CResult<Tensor> {
        match self {
            Metric::Cosine => l2_normalize(a)?.matmul(&l2_normalize(b)?.t()?),
            Metric::L1 | Metric::L2 => {
                let diff = a.unsqueeze(1)?.broadcast_sub(&b.unsqueeze(0)?)?; // [N, M, D]
                let d = if self == Metric::L1 {
                    diff.abs()?.sum(2)?
                } else {
                    diff.sqr()?.sum(2)?.affine(1.0, NORM_EPS)?.sqrt()?
                };
                d.neg()
            }
        }
    }

    /// The same distance on plain vectors (used by the match function).
    pub fn distance_slice(self, a: &[f32], b: &[f32]) -> f32 {
        match self {
            Metric::Cosine => {
                let (mut ab, mut aa, mut bb) = (0f32, 0f32, 0f32);
                for (x, y) in a.iter().zip(b) {
                    ab += x * y;
                    aa += x * x;
                    bb += y * y;
                }
                1.0 - ab / ((aa + NORM_EPS as f32).sqrt() * (bb + NORM_EPS as f32).sqrt())
            }
            Metric::L1 => a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum(),
            Metric::L2 => (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>() + NORM_EPS as f32).sqrt(),
        }
    }
}

/// Contrastive loss of paper eq. 3, averaged over the anchors that have a partner.
///
/// For anchor `j` with matched partner `m` (same class, another domain):
/// `l_j = -ln( e^{s(j,m)/tau} / (e^{s(j,m)/tau} + sum_{i in batch, y_i != y_j} e^{s(j,i)/tau}) )`.
///
/// # Shapes
/// `anchor, partner: [B, D]` (row `j` of `partner` is the partner of anchor `j`);
/// `labels`: the anchors' classes; `has_partner`: anchors without a partner are left
/// out. Returns a scalar (0 if no anchor has a partner).
pub fn contrastive(anchor: &Tensor, partner: &Tensor, labels: &[u32], has_partner: &[bool], metric: Metric, tau: f64) -> CResult<Tensor> {
    let b = labels.len();
    let n_valid = has_partner.iter().filter(|&&v| v).count();
    if n_valid == 0 {
        return Tensor::zeros((), DType::F32, anchor.device());
    }
    let pos = metric.similarity(anchor, partner)?.affine(1.0 / tau, 0.0)?; // [B]
    let sim = metric.pairwise_similarity(anchor, anchor)?.affine(1.0 / tau, 0.0)?; // [B, B]
    // Only other-class anchors are negatives: the rest get a large negative logit.
    let mask: Vec<f32> =
        (0..b).flat_map(|j| (0..b).map(move |i| (j, i))).map(|(j, i)| if labels[i] != labels[j] { 0.0 } else { -1e9 }).collect();
    let mask = Tensor::from_vec(mask, (b, b), anchor.device())?;
    let logits = Tensor::cat(&[pos.unsqueeze(1)?, (sim + mask)?], 1)?; // [B, B + 1]
    let per_anchor = (logits.log_sum_exp(1)? - &pos)?; // [B]
    let w: Vec<f32> = has_partner.iter().map(|&v| if v { 1.0 / n_valid as f32 } else { 0.0 }).collect();
    (per_anchor * Tensor::from_vec(w, b, anchor.device())?)?.sum_all()
}

/// Representation-distance loss `L_r` of paper eq. 2 over matched pairs, averaged
/// over the pairs (the paper writes a sum; the mean keeps `lambda` independent of the
/// batch size). `anchor, partner: [B, D]`; rows without a partner are left out.
pub fn match_distance(anchor: &Tensor, partner: &Tensor, has_partner: &[bool], metric: Metric) -> CResult<Tensor> {
    let n_valid = has_partner.iter().filter(|&&v| v).count();
    if n_valid == 0 {
        return Tensor::zeros((), DType::F32, anchor.device());
    }
    let w: Vec<f32> = has_partner.iter().map(|&v| if v { 1.0 / n_valid as f32 } else { 0.0 }).collect();
    (metric.distance(anchor, partner)? * Tensor::from_vec(w, has_partner.len(), anchor.device())?)?.sum_all()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::DEVICE;

    fn t(v: &[f32]) -> Tensor {
        Tensor::from_slice(v, v.len(), &DEVICE).unwrap()
    }
    fn vals(x: &Tensor) -> Vec<f32> {
        x.to_vec1().unwrap()
    }

    #[test]
    fn kl_of_diagonal_gaussians_matches_closed_form() {
        let (mq, sq, mp, sp) = ([0.3f64, -1.0, 2.0], [0.5f64, 1.0, 2.0], [0.0f64, 0.5, 2.0], [1.0f64, 0.25, 2.0]);
        let f = |a: &[f64; 3]| t(&a.map(|x| x as f32));
        let kl = vals(&kl_diag_gauss(&f(&mq), &f(&sq), &f(&mp), &f(&sp)).unwrap());
        for i in 0..3 {
            // KL(N(m1, s1^2) || N(m2, s2^2)) = ln(s2/s1) + (s1^2 + (m1-m2)^2) / (2 s2^2) - 1/2
            let want = (sp[i] / sq[i]).ln() + (sq[i].powi(2) + (mq[i] - mp[i]).powi(2)) / (2.0 * sp[i].powi(2)) - 0.5;
            assert!((kl[i] as f64 - want).abs() < 1e-5, "{i}: {} vs {want}", kl[i]);
        }
        assert!(kl[2].abs() < 1e-6, "KL of identical Gaussians is 0");
    }

    #[test]
    fn gaussian_nll_matches_closed_form() {
        let (x, m, s) = ([1.0f64, -0.5, 3.0], [0.0f64, -0.5, 1.0], [1.0f64, 0.1, 4.0]);
        let f = |a: &[f64; 3]| t(&a.map(|x| x as f32));
        let nll = vals(&gauss_nll(&f(&x), &f(&m), &f(&s)).unwrap());
        for i in 0..3 {
            let density = (-(x[i] - m[i]).powi(2) / (2.0 * s[i] * s[i])).exp() / (s[i] * (2.0 * std::f64::consts::PI).sqrt());
            assert!((nll[i] as f64 + density.ln()).abs() < 1e-5, "{i}: {} vs {}", nll[i], -density.ln());
        }
    }

    #[test]
    fn softplus_values_and_gradient() {
        let x = candle_core::Var::from_tensor(&t(&[-3.0, 0.0, 2.0, 30.0])).unwrap();
        let y = softplus(x.as_tensor()).unwrap();
        let want = [-3f64, 0.0, 2.0, 30.0].map(|v: f64| v.exp().ln_1p());
        for (a, b) in vals(&y).iter().zip(want) {
            assert!((*a as f64 - b).abs() < 1e-5);
        }
        let g = y.sum_all().unwrap().backward().unwrap();
        let g = vals(g.get(x.as_tensor()).unwrap());
        for (a, v) in g.iter().zip([-3f64, 0.0, 2.0, 30.0]) {
            assert!((*a as f64 - 1.0 / (1.0 + (-v).exp())).abs() < 1e-5);
        }
    }

    #[test]
    fn contrastive_loss_matches_hand_computation() {
        // Anchors (2-D), their partners, classes; anchor 2 has no partner.
        let a = [[1.0f32, 0.0], [0.0, 1.0], [1.0, 1.0], [-1.0, 0.5]];
        let p = [[0.8f32, 0.6], [0.0, 2.0], [5.0, 5.0], [-1.0, -1.0]];
        let y = [0u32, 1, 0, 1];
        let has = [true, true, false, true];
        let tau = 0.5;
        let ta = Tensor::from_iter(a.iter().flatten().copied(), &DEVICE).unwrap().reshape((4, 2)).unwrap();
        let tp = Tensor::from_iter(p.iter().flatten().copied(), &DEVICE).unwrap().reshape((4, 2)).unwrap();
        let got = contrastive(&ta, &tp, &y, &has, Metric::Cosine, tau).unwrap().to_scalar::<f32>().unwrap() as f64;
        let cos = |u: [f32; 2], v: [f32; 2]| {
            let d = (u[0] * v[0] + u[1] * v[1]) as f64;
            d / (((u[0] * u[0] + u[1] * u[1]) as f64).sqrt() * ((v[0] * v[0] + v[1] * v[1]) as f64).sqrt())
        };
        let mut want = 0.0;
        for j in [0usize, 1, 3] {
            let pos = (cos(a[j], p[j]) / tau).exp();
            let neg: f64 = (0..4).filter(|&i| y[i] != y[j]).map(|i| (cos(a[j], a[i]) / tau).exp()).sum();
            want += -(pos / (pos + neg)).ln();
        }
        want /= 3.0;
        assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        // l1 similarity = -distance.
        let got1 = contrastive(&ta, &tp, &y, &has, Metric::L1, tau).unwrap().to_scalar::<f32>().unwrap() as f64;
        let l1 = |u: [f32; 2], v: [f32; 2]| -(((u[0] - v[0]).abs() + (u[1] - v[1]).abs()) as f64);
        let mut want1 = 0.0;
        for j in [0usize, 1, 3] {
            let pos = (l1(a[j], p[j]) / tau).exp();
            let neg: f64 = (0..4).filter(|&i| y[i] != y[j]).map(|i| (l1(a[j], a[i]) / tau).exp()).sum();
            want1 += -(pos / (pos + neg)).ln();
        }
        want1 /= 3.0;
        assert!((got1 - want1).abs() < 1e-3, "{got1} vs {want1}");
    }

    #[test]
    fn match_distance_averages_the_metric_over_matched_pairs() {
        let a = Tensor::from_slice(&[1f32, 0.0, 0.0, 1.0, 3.0, 4.0], (3, 2), &DEVICE).unwrap();
        let b = Tensor::from_slice(&[0f32, 1.0, 0.0, 2.0, 0.0, 0.0], (3, 2), &DEVICE).unwrap();
        let has = [true, true, false];
        let cos = match_distance(&a, &b, &has, Metric::Cosine).unwrap().to_scalar::<f32>().unwrap();
        assert!((cos - 0.5).abs() < 1e-6, "(1 - 0 + 1 - 1) / 2, got {cos}");
        let l1 = match_distance(&a, &b, &has, Metric::L1).unwrap().to_scalar::<f32>().unwrap();
        assert!((l1 - 1.5).abs() < 1e-6, "(2 + 1) / 2, got {l1}");
        let l2 = match_distance(&a, &b, &has, Metric::L2).unwrap().to_scalar::<f32>().unwrap();
        assert!((l2 - (2f32.sqrt() + 1.0) / 2.0).abs() < 1e-5, "got {l2}");
    }
}
