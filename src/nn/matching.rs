//! The match function Omega of the paper (Section 2.2, Algorithm 1): for every training
//! window, one partner of the same class from another source domain. It starts as a
//! random match and is refreshed by nearest neighbour of the learned representation
//! `phi(q(x))` under the metric `L_beta`.
use super::losses::Metric;
use rand::rngs::StdRng;
use rand::Rng;

/// `partner[i]` = index (into the same training split) of window `i`'s match, or
/// `None` when no window of the same class exists in another domain.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Matches {
    pub partner: Vec<Option<usize>>,
}

/// Windows grouped by (class, domain), indices ascending within a group.
struct Buckets {
    n_domains: usize,
    groups: Vec<Vec<usize>>, // index: class * n_domains + domain
}

impl Buckets {
    fn new(labels: &[u32], domains: &[u32]) -> Buckets {
        let n_classes = labels.iter().max().map_or(0, |&m| m as usize + 1);
        let n_domains = domains.iter().max().map_or(0, |&m| m as usize + 1);
        let mut groups = vec![Vec::new(); n_classes * n_domains];
        for (i, (&y, &d)) in labels.iter().zip(domains).enumerate() {
            groups[y as usize * n_domains + d as usize].push(i);
        }
        Buckets { n_domains, groups }
    }
    /// Groups holding candidates for a window of class `y` from domain `d`.
    fn candidates(&self, y: u32, d: u32) -> impl Iterator<Item = &Vec<usize>> {
        let base = y as usize * self.n_domains;
        (0..self.n_domains).filter(move |&k| k != d as usize).map(move |k| &self.groups[base + k])
    }
}

impl Matches {
    /// Omega's initial value: for each window, a uniformly random window of the same
    /// class from any other domain.
    pub fn random(labels: &[u32], domains: &[u32], rng: &mut StdRng) -> Matches {
        let b = Buckets::new(labels, domains);
        let partner = labels
            .iter()
            .zip(domains)
            .map(|(&y, &d)| {
                let total: usize = b.candidates(y, d).map(Vec::len).sum();
                if total == 0 {
                    return None;
                }
                let mut k = rng.random_range(0..total);
                for g in b.candidates(y, d) {
                    if k < g.len() {
                        return Some(g[k]);
                    }
                    k -= g.len();
                }
                unreachable!()
            })
            .collect();
        Matches { partner }
    }

    /// Omega's update: each window's partner becomes its nearest neighbour under
    /// `metric` among the windows of the same class from other domains, by exhaustive
    /// search. `emb` is row-major `[N, dim]` (the representations `phi(q(x))`). Ties go
    /// to the lower index.
    pub fn nearest(emb: &[f32], dim: usize, labels: &[u32], domains: &[u32], metric: Metric) -> Matches {
        assert_eq!(emb.len(), labels.len() * dim);
        let b = Buckets::new(labels, domains);
        let row = |i: usize| &emb[i * dim..(i + 1) * dim];
        let partner = (0..labels.len())
            .map(|i| {
                let mut best: Option<(f32, usize)> = None;
                for g in b.candidates(labels[i], domains[i]) {
                    for &j in g {
                        let dist = metric.distance_slice(row(i), row(j));
                        let better = match best {
                            None => true,
                            Some((bd, bj)) => dist < bd || (dist == bd && j < bj),
                        };
                        if better {
                            best = Some((dist, j));
                        }
                    }
                }
                best.map(|(_, j)| j)
            })
            .collect();
        Matches { partner }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn data(n: usize, seed: u64) -> (Vec<f32>, Vec<u32>, Vec<u32>) {
        let mut rng = StdRng::seed_from_u64(seed);
        let emb = (0..n * 2).map(|_| rng.random_range(-1.0f32..1.0)).collect();
        let y = (0..n).map(|_| rng.random_range(0..2u32)).collect();
        let d = (0..n).map(|_| rng.random_range(0..3u32)).collect();
        (emb, y, d)
    }

    #[test]
    fn nearest_match_equals_brute_force_over_all_pairs() {
        let (emb, y, d) = data(300, 1);
        for metric in [Metric::Cosine, Metric::L1, Metric::L2] {
            let m = Matches::nearest(&emb, 2, &y, &d, metric);
            for i in 0..y.len() {
                // Reference: scan every window, keep valid ones, first minimum wins.
                let mut best: Option<(f32, usize)> = None;
                for j in 0..y.len() {
                    if y[j] != y[i] || d[j] == d[i] {
                        continue;
                    }
                    let dist = metric.distance_slice(&emb[i * 2..i * 2 + 2], &emb[j * 2..j * 2 + 2]);
                    if best.is_none_or(|(b, _)| dist < b) {
                        best = Some((dist, j));
                    }
                }
                assert_eq!(m.partner[i], best.map(|b| b.1), "{metric:?} window {i}");
            }
        }
    }

    #[test]
    fn random_match_is_same_class_other_domain_and_seeded() {
        let (_, y, d) = data(200, 2);
        let m = Matches::random(&y, &d, &mut StdRng::seed_from_u64(5));
        for (i, p) in m.partner.iter().enumerate() {
            let p = p.expect("every class has windows in every domain here");
            assert_eq!(y[p], y[i]);
            assert_ne!(d[p], d[i]);
        }
        assert_eq!(m, Matches::random(&y, &d, &mut StdRng::seed_from_u64(5)));
        assert_ne!(m, Matches::random(&y, &d, &mut StdRng::seed_from_u64(6)));
    }

    #[test]
    fn window_without_candidates_has_no_partner() {
        let y = [0u32, 0, 1];
        let d = [0u32, 1, 0];
        let m = Matches::random(&y, &d, &mut StdRng::seed_from_u64(0));
        assert_eq!(m.partner, vec![Some(1), Some(0), None]);
        let n = Matches::nearest(&[0.0, 1.0, 1.0, 0.0, 1.0, 1.0], 2, &y, &d, Metric::L2);
        assert_eq!(n.partner, vec![Some(1), Some(0), None]);
    }
}
