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
