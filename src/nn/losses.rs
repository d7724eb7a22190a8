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

/// `d s(u, v) / du` and `d s(u, v) / dv` of the similarity `s` of `metric`, added to
/// `du` and `dv` with weight `c`. For cosine, `u` and `v` must be the unit vectors
/// and `du`, `dv` the gradients with respect to them (see [`unit_back`]).
#[inline]
fn similarity_back(metric: Metric, u: &[f32], v: &[f32], c: f32, du: &mut [f32], dv: &mut [f32]) {
    match metric {
        Metric::Cosine => {
            for k in 0..u.len() {
                du[k] += c * v[k];
                dv[k] += c * u[k];
            }
        }
        Metric::L1 => {
            // s = -sum |u - v|; candle's |x|' is +1 at 0.
            for k in 0..u.len() {
                let sign = if u[k] - v[k] >= 0.0 { 1.0 } else { -1.0 };
                du[k] -= c * sign;
                dv[k] += c * sign;
            }
        }
        Metric::L2 => {
            let dist = (u.iter().zip(v).map(|(a, b)| (a - b) * (a - b)).sum::<f32>() + NORM_EPS as f32).sqrt();
            for k in 0..u.len() {
                let g = c * (u[k] - v[k]) / dist;
                du[k] -= g;
                dv[k] += g;
            }
        }
    }
}

/// The similarity of `metric` on plain vectors (`u`, `v` unit vectors for cosine).
#[inline]
fn similarity_slice(metric: Metric, u: &[f32], v: &[f32]) -> f32 {
    match metric {
        Metric::Cosine => u.iter().zip(v).map(|(a, b)| a * b).sum(),
        _ => -metric.distance_slice(u, v),
    }
}

/// Rows of `x` (`[N, dim]`) divided by `sqrt(|row|^2 + 1e-12)`, as `l2_normalize`
/// does, with the norms.
fn unit_rows(x: &[f32], dim: usize) -> (Vec<f32>, Vec<f32>) {
    let mut u = x.to_vec();
    let mut norms = Vec::with_capacity(x.len() / dim.max(1));
    for row in u.chunks_exact_mut(dim) {
        let n = (row.iter().map(|a| a * a).sum::<f32>() + NORM_EPS as f32).sqrt();
        for a in row.iter_mut() {
            *a /= n;
        }
        norms.push(n);
    }
    (u, norms)
}

/// From gradients with respect to the unit rows `u` to gradients with respect to the
/// rows they were normalised from: `(g - u (u . g)) / n`, in place.
fn unit_back(u: &[f32], norms: &[f32], dim: usize, g: &mut [f32]) {
    for ((gr, ur), n) in g.chunks_exact_mut(dim).zip(u.chunks_exact(dim)).zip(norms) {
        let dot: f32 = gr.iter().zip(ur).map(|(a, b)| a * b).sum();
        for (a, b) in gr.iter_mut().zip(ur) {
            *a = (*a - b * dot) / n;
        }
    }
}

/// [`contrastive`] on plain row-major `[B, dim]` slices, with its gradients:
/// `(loss, d anchor, d partner)`. Equal to candle's autograd of [`contrastive`] to
/// 1e-5 (tested).
pub fn contrastive_grad(anchor: &[f32], partner: &[f32], dim: usize, labels: &[u32], has_partner: &[bool], metric: Metric, tau: f64) -> (f32, Vec<f32>, Vec<f32>) {
    let b = labels.len();
    assert!(anchor.len() == b * dim && partner.len() == b * dim, "contrastive: rows do not fit {b} x {dim}");
    let mut da = vec![0f32; b * dim];
    let mut dp = vec![0f32; b * dim];
    let n_valid = has_partner.iter().filter(|&&v| v).count();
    if n_valid == 0 {
        return (0.0, da, dp);
    }
    let (a, na, p, np) = if metric == Metric::Cosine {
        let (a, na) = unit_rows(anchor, dim);
        let (p, np) = unit_rows(partner, dim);
        (a, na, p, np)
    } else {
        (anchor.to_vec(), Vec::new(), partner.to_vec(), Vec::new())
    };
    let inv_tau = (1.0 / tau) as f32;
    let w = 1.0 / n_valid as f32;
    let row = |x: &[f32], i: usize| x[i * dim..(i + 1) * dim].to_vec();
    let mut loss = 0f32;
    let mut logits = Vec::with_capacity(b + 1);
    for j in 0..b {
        let aj = row(&a, j);
        // Logit 0 is the positive pair; then the other-class anchors (same-class ones
        // are masked to -1e9 in `contrastive`, whose exponentials are exactly 0).
        logits.clear();
        logits.push((0usize, similarity_slice(metric, &aj, &row(&p, j)) * inv_tau));
        for i in (0..b).filter(|&i| labels[i] != labels[j]) {
            logits.push((i + 1, similarity_slice(metric, &aj, &row(&a, i)) * inv_tau));
        }
        let m = logits.iter().fold(f32::NEG_INFINITY, |m, (_, l)| m.max(*l));
        let lse = m + logits.iter().map(|(_, l)| (l - m).exp()).sum::<f32>().ln();
        if !has_partner[j] {
            continue;
        }
        loss += (lse - logits[0].1) * w;
        for &(k, l) in &logits {
            let q = (l - lse).exp();
            let c = w * if k == 0 { q - 1.0 } else { q } * inv_tau;
            let (lo, hi) = (j * dim, (j + 1) * dim);
            if k == 0 {
                similarity_back(metric, &aj, &row(&p, j), c, &mut da[lo..hi], &mut dp[lo..hi]);
            } else {
                let i = k - 1;
                // `i != j` (other class), so the two rows do not overlap.
                let (rj, ri) = two_rows(&mut da, j, i, dim);
                similarity_back(metric, &aj, &row(&a, i), c, rj, ri);
            }
        }
    }
    if metric == Metric::Cosine {
        unit_back(&a, &na, dim, &mut da);
        unit_back(&p, &np, dim, &mut dp);
    }
    (loss, da, dp)
}

/// Rows `j` and `i != j` of a row-major `[_, dim]` slice, both mutable.
fn two_rows(x: &mut [f32], j: usize, i: usize, dim: usize) -> (&mut [f32], &mut [f32]) {
    assert_ne!(i, j);
    if j < i {
        let (lo, hi) = x.split_at_mut(i * dim);
        (&mut lo[j * dim..(j + 1) * dim], &mut hi[..dim])
    } else {
        let (lo, hi) = x.split_at_mut(j * dim);
        (&mut hi[..dim], &mut lo[i * dim..(i + 1) * dim])
    }
}

/// [`match_distance`] on plain row-major `[B, dim]` slices, with its gradients:
/// `(loss, d anchor, d partner)`. Equal to candle's autograd to 1e-5 (tested).
pub fn match_distance_grad(anchor: &[f32], partner: &[f32], dim: usize, has_partner: &[bool], metric: Metric) -> (f32, Vec<f32>, Vec<f32>) {
    let b = has_partner.len();
    assert!(anchor.len() == b * dim && partner.len() == b * dim, "match distance: rows do not fit {b} x {dim}");
    let mut da = vec![0f32; b * dim];
    let mut dp = vec![0f32; b * dim];
    let n_valid = has_partner.iter().filter(|&&v| v).count();
    if n_valid == 0 {
        return (0.0, da, dp);
    }
    let w = 1.0 / n_valid as f32;
    let (a, na, p, np) = if metric == Metric::Cosine {
        let (a, na) = unit_rows(anchor, dim);
        let (p, np) = unit_rows(partner, dim);
        (a, na, p, np)
    } else {
        (anchor.to_vec(), Vec::new(), partner.to_vec(), Vec::new())
    };
    let mut loss = 0f32;
    for j in (0..b).filter(|&j| has_partner[j]) {
        let (lo, hi) = (j * dim, (j + 1) * dim);
        // d = 1 - s for cosine and -s otherwise: both have gradient -s'.
        let s = similarity_slice(metric, &a[lo..hi], &p[lo..hi]);
        loss += w * if metric == Metric::Cosine { 1.0 - s } else { -s };
        similarity_back(metric, &a[lo..hi], &p[lo..hi], -w, &mut da[lo..hi], &mut dp[lo..hi]);
    }
    if metric == Metric::Cosine {
        unit_back(&a, &na, dim, &mut da);
        unit_back(&p, &np, dim, &mut dp);
    }
    (loss, da, dp)
}

/// [`cross_entropy`] (mean over rows) on plain row-major logits `[N, classes]`, with
/// its gradient `(softmax - onehot) / N`: `(loss, d logits)`.
pub fn cross_entropy_grad(logits: &[f32], classes: usize, y: &[u32]) -> (f32, Vec<f32>) {
    let n = y.len();
    assert_eq!(logits.len(), n * classes, "cross entropy: logits do not fit {n} x {classes}");
    let mut d = vec![0f32; n * classes];
    let mut loss = 0f32;
    for (i, (row, dr)) in logits.chunks_exact(classes).zip(d.chunks_exact_mut(classes)).enumerate() {
        let m = row.iter().fold(f32::NEG_INFINITY, |m, &x| m.max(x));
        let lse = row.iter().map(|x| (x - m).exp()).sum::<f32>().ln();
        let yi = y[i] as usize;
        loss -= row[yi] - m - lse;
        for (c, (g, x)) in dr.iter_mut().zip(row).enumerate() {
            *g = ((x - m - lse).exp() - f32::from(u8::from(c == yi))) / n as f32;
        }
    }
    (loss / n as f32, d)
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

    /// Values and gradients of a loss and its plain-slice version, compared to 1e-5
    /// (relative to the gradient where it is above 1: with tau = 0.05 the l1 logits
    /// reach several hundred, and f32 rounding of those alone moves a gradient of 2.8
    /// by 1e-5).
    fn check_grad(name: &str, candle_loss: &Tensor, vars: &[&candle_core::Var], ours: (f32, Vec<Vec<f32>>)) {
        let want = candle_loss.to_scalar::<f32>().unwrap();
        assert!((ours.0 - want).abs() < 1e-5 * want.abs().max(1.0), "{name}: loss {} vs {want}", ours.0);
        let g = candle_loss.backward().unwrap();
        let mut scale = 0f32;
        for (v, mine) in vars.iter().zip(&ours.1) {
            let theirs: Vec<f32> = g.get(v.as_tensor()).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            for (a, b) in mine.iter().zip(&theirs) {
                assert!((a - b).abs() < 1e-5 * b.abs().max(1.0), "{name}: gradient {a} vs {b}");
                scale = scale.max(b.abs());
            }
        }
        assert!(scale > 1e-3, "{name}: gradients vanish, the comparison would be empty");
    }

    #[test]
    fn slice_losses_match_candle_autograd() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        for (b, dim) in [(16usize, 16usize), (8, 2), (5, 3)] {
            let a: Vec<f32> = (0..b * dim).map(|_| rng.random_range(-1.0f32..1.0)).collect();
            let p: Vec<f32> = (0..b * dim).map(|_| rng.random_range(-1.0f32..1.0)).collect();
            let y: Vec<u32> = (0..b).map(|i| (i % 2) as u32).collect();
            let mut has = vec![true; b];
            has[b - 1] = false;
            let va = candle_core::Var::from_tensor(&Tensor::from_slice(&a, (b, dim), &DEVICE).unwrap()).unwrap();
            let vp = candle_core::Var::from_tensor(&Tensor::from_slice(&p, (b, dim), &DEVICE).unwrap()).unwrap();
            for metric in [Metric::Cosine, Metric::L1, Metric::L2] {
                for tau in [0.05, 1.0] {
                    let l = contrastive(va.as_tensor(), vp.as_tensor(), &y, &has, metric, tau).unwrap();
                    let (v, da, dp) = contrastive_grad(&a, &p, dim, &y, &has, metric, tau);
                    // Large logits (tau 0.05 on l1 of 16 dims) make the loss big: compare
                    // it relative, the gradients absolute.
                    check_grad(&format!("contrastive {metric:?} tau {tau} {b}x{dim}"), &l, &[&va, &vp], (v, vec![da, dp]));
                }
                let l = match_distance(va.as_tensor(), vp.as_tensor(), &has, metric).unwrap();
                let (v, da, dp) = match_distance_grad(&a, &p, dim, &has, metric);
                check_grad(&format!("match distance {metric:?} {b}x{dim}"), &l, &[&va, &vp], (v, vec![da, dp]));
            }
            let logits: Vec<f32> = (0..b * 2).map(|_| rng.random_range(-3.0f32..3.0)).collect();
            let vl = candle_core::Var::from_tensor(&Tensor::from_slice(&logits, (b, 2), &DEVICE).unwrap()).unwrap();
            let l = cross_entropy(vl.as_tensor(), &Tensor::from_slice(&y, b, &DEVICE).unwrap()).unwrap();
            let (v, d) = cross_entropy_grad(&logits, 2, &y);
            check_grad("cross entropy", &l, &[&vl], (v, vec![d]));
        }
    }
}
