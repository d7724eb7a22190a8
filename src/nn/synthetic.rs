//! Small synthetic multi-domain datasets for tests and the training benchmark (not a
//! traffic model). Two vehicles approach a conflict point at constant speed; `s` is the
//! signed distance along each path to the conflict point (negative before it), `d` a
//! lateral offset. The label is invariant across domains: A passes when its
//! time-to-arrival at the window's end is shorter than B's (plus noise). Domains
//! differ by a speed scale, a lateral offset, and a spurious lateral cue whose sign
//! flips from one domain to the next.
use crate::sample::{Label, Sample, WindowStep, WINDOW_STEPS};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// `per_domain` samples of domain number `k`, named `name`, from `seed`.
pub fn synthetic_domain(name: &str, k: usize, per_domain: usize, seed: u64) -> Vec<Sample> {
    let mut rng = StdRng::seed_from_u64(crate::util::derive_seed(seed, name));
    let noise = Normal::new(0.0, 1.0).expect("valid normal");
    let scale = 1.0 + 0.3 * k as f64;
    let shift = 0.3 * k as f64;
    let flip = if k % 2 == 0 { 1.0 } else { -1.0 };
    (0..per_domain)
        .map(|i| {
            let v_a = rng.random_range(4.0..10.0) * scale;
            let v_b = rng.random_range(4.0..10.0) * scale;
            let tta_a: f64 = rng.random_range(0.5..4.0);
            let tta_b: f64 = rng.random_range(0.5..4.0);
            let pass = tta_a + 0.15 * noise.sample(&mut rng) < tta_b;
            let cue = flip * if pass { 0.2 } else { -0.2 };
            let t_end = 10.0 + i as f64;
            let window = (0..WINDOW_STEPS)
                .map(|j| {
                    let dt = (j as f64 - (WINDOW_STEPS - 1) as f64) * 0.1; // s, <= 0
                    WindowStep {
                        t_s: t_end + dt,
                        s_a_m: -v_a * tta_a + v_a * dt,
                        d_a_m: shift + cue + 0.3 * noise.sample(&mut rng),
                        s_b_m: -v_b * tta_b + v_b * dt,
                        d_b_m: -shift + 0.1 * noise.sample(&mut rng),
                        v_a_mps: v_a,
                        v_b_mps: v_b,
                    }
                })
                .collect();
            Sample {
                sample_id: format!("{name}-{i}"),
                domain: name.to_string(),
                veh_a: format!("a{i}"),
                veh_b: format!("b{i}"),
                conflict_x_m: 0.0,
                conflict_y_m: 0.0,
                window_end_s: t_end,
                window_end_tta_s: tta_a.min(tta_b),
                t_cross_a_s: t_end + tta_a,
                t_cross_b_s: t_end + tta_b,
                label: if pass { Label::Pass } else { Label::Yield },
                window,
            }
        })
        .collect()
}

/// Domains `names[k]` (`k` = position), `per_domain` samples each.
pub fn synthetic_domains(names: &[&str], per_domain: usize, seed: u64) -> Vec<Sample> {
    names.iter().enumerate().flat_map(|(k, n)| synthetic_domain(n, k, per_domain, seed)).collect()
}
