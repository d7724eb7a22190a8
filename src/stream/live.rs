//! Incremental prediction of the live pairs, step after step. A pair stays live for
//! many steps, and its window slides by one step each time: the other nine steps are
//! the ones it held before. Two exact reuses follow, kept per pair in a [`LiveCache`]
//! (one per predictor and run):
//!
//! - a window equal, bit for bit, to the one the pair had at the last step (both
//!   vehicles standing in the jam) gets the last prediction again, for every model;
//! - for CTSDG's plain-Rust network ([`FastCtsdg`]), what a step contributes before
//!   the recurrence ([`StepProjection`], a function of that step's input alone) is
//!   kept for the window's steps, so only the new step is projected. The recurrence
//!   itself starts from `h_0 = 0` at each window's first step, so it cannot be
//!   carried over: it runs again, for all changed windows of the step in one blocked
//!   call ([`FastCtsdg::predict_projected`]).
//!
//! Both give what predicting every window afresh gives, bit for bit for CTSDG (tested
//! below); models without the plain-Rust network predict the changed windows through
//! [`TrainedModel::predict_proba`] in one batch. The buffers are kept between steps:
//! a step allocates only for pairs it has not seen before.
//!
//! Not the streaming loop's default ([`super::ModelPredictor`] predicts every window
//! afresh, batched): on the jammed merge of `bench-sim.toml` no window was ever equal to
//! the pair's last one (drivers drift laterally every step), and the bookkeeping cost
//! more than the kept projections saved. `bench-stream` times both paths side by side
//! and checks that they predict the same.
use super::Window;
use crate::dataset::WINDOW_STEPS;
use crate::extract::LivePair;
use crate::model::{ModelError, TrainedModel};
use crate::nn::fast::{FastCtsdg, StepProjection, STEP_PROJECTION_DIM};
use crate::nn::normalizer::Normalizer;
use std::collections::HashMap;

/// What a pair had at the last step it was predicted.
struct Slot {
    /// The raw window.
    raw: Window,
    /// Its steps' projections (CTSDG only).
    proj: [StepProjection; WINDOW_STEPS],
    p_pass: f32,
    /// The last step (of [`LiveCache::step`]) the pair was live.
    seen: u64,
}

/// Counts of the work the cache saved, summed over the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LiveStats {
    /// Windows asked for.
    pub windows: u64,
    /// Windows equal to the pair's window at the last step (prediction reused).
    pub reused: u64,
    /// Window steps projected afresh (CTSDG; the rest were kept).
    pub steps_projected: u64,
}

/// Per-pair state of one predictor over one run (start each run with a fresh one).
#[derive(Default)]
pub struct LiveCache {
    /// Vehicle A -> vehicle B -> index into `slots`.
    index: HashMap<String, HashMap<String, usize>>,
    slots: Vec<Slot>,
    free: Vec<usize>,
    step: u64,
    /// This step's changed windows: their slots and their positions in the output.
    todo: Vec<(usize, usize)>,
    probs: Vec<[f32; 2]>,
    changed: Vec<Window>,
    pub stats: LiveStats,
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

impl LiveCache {
    /// `p_pass` of every live pair (`windows[k]` is `pairs[k]`'s raw window) into
    /// `out`, with `model`.
    pub fn predict(&mut self, model: &TrainedModel, pairs: &[LivePair], windows: &[Window], out: &mut Vec<f32>) -> Result<(), ModelError> {
        let net = model.algorithm.fast_network()?;
        self.predict_with(net, &model.normalizer, |w| model.predict_proba(w), pairs, windows, out)
    }

    /// As [`Self::predict`], with the model's parts given: its plain-Rust network (if
    /// any), its normaliser, and its batch prediction of raw windows (used when there
    /// is no network).
    pub fn predict_with(
        &mut self,
        net: Option<&FastCtsdg>,
        norm: &Normalizer,
        batch: impl FnOnce(&[Window]) -> Result<Vec<[f32; 2]>, ModelError>,
        pairs: &[LivePair],
        windows: &[Window],
        out: &mut Vec<f32>,
    ) -> Result<(), ModelError> {
        assert_eq!(pairs.len(), windows.len(), "one window per live pair");
        self.step += 1;
        self.stats.windows += windows.len() as u64;
        out.clear();
        out.resize(windows.len(), 0.0);
        self.todo.clear();
        self.changed.clear();
        for (k, (p, w)) in pairs.iter().zip(windows).enumerate() {
            let (slot, new) = self.slot(&p.a, &p.b);
            let s = &mut self.slots[slot];
            s.seen = self.step;
            if !new && same_bits(s.raw.as_flattened(), w.as_flattened()) {
                out[k] = s.p_pass;
                self.stats.reused += 1;
                continue;
            }
            if let Some(net) = net {
                // Keep the projections of the steps the pair had (shifted by one step,
                // or in place), project the others.
                let x = norm.apply(w);
                let mut proj = [[0f32; STEP_PROJECTION_DIM]; WINDOW_STEPS];
                for t in 0..WINDOW_STEPS {
                    if !new && t + 1 < WINDOW_STEPS && same_bits(&w[t], &s.raw[t + 1]) {
                        proj[t] = s.proj[t + 1];
                    } else if !new && same_bits(&w[t], &s.raw[t]) {
                        proj[t] = s.proj[t];
                    } else {
                        net.project_steps(&x[t..t + 1], &mut proj[t..t + 1]);
                        self.stats.steps_projected += 1;
                    }
                }
                s.proj = proj;
            } else {
                self.changed.push(*w);
            }
            s.raw = *w;
            self.todo.push((slot, k));
        }
        if !self.todo.is_empty() {
            match net {
                Some(net) => {
                    self.probs.clear();
                    self.probs.resize(self.todo.len(), [0.0; 2]);
                    let (slots, todo) = (&self.slots, &self.todo);
                    net.predict_projected(|i| &slots[todo[i].0].proj, todo.len(), &mut self.probs);
                }
                None => self.probs = batch(&self.changed)?,
            }
            for (&(slot, k), p) in self.todo.iter().zip(&self.probs) {
                self.slots[slot].p_pass = p[1];
                out[k] = p[1];
            }
        }
        self.evict();
        Ok(())
    }

    /// The slot of pair (a, b), and whether it was just made.
    fn slot(&mut self, a: &str, b: &str) -> (usize, bool) {
        if let Some(&i) = self.index.get(a).and_then(|m| m.get(b)) {
            return (i, false);
        }
        let s = Slot { raw: [[0.0; 4]; WINDOW_STEPS], proj: [[0.0; STEP_PROJECTION_DIM]; WINDOW_STEPS], p_pass: 0.0, seen: self.step };
        let i = match self.free.pop() {
            Some(i) => {
                self.slots[i] = s;
                i
            }
            None => {
                self.slots.push(s);
                self.slots.len() - 1
            }
        };
        self.index.entry(a.to_string()).or_default().insert(b.to_string(), i);
        (i, true)
    }

    /// Forgets the pairs that were not live at this step (a pair that is live again
    /// later starts afresh).
    fn evict(&mut self) {
        let (slots, free, step) = (&self.slots, &mut self.free, self.step);
        self.index.retain(|_, m| {
            m.retain(|_, &mut i| {
                let keep = slots[i].seen == step;
                if !keep {
                    free.push(i);
                }
                keep
            });
            !m.is_empty()
        });
    }

    /// Pairs held.
    pub fn len(&self) -> usize {
        self.slots.len() - self.free.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::{self, InputSpec};
    use rand::{Rng, SeedableRng};

    fn pair(a: usize, b: usize) -> LivePair {
        LivePair { a: format!("a{a}"), b: format!("b{b}"), window: Vec::new() }
    }

    /// Positions of vehicle `v` over time: some stand still for a while (the jam),
    /// others move.
    fn track(v: usize, steps: usize, rng: &mut rand::rngs::StdRng) -> Vec<[f32; 2]> {
        let mut s = -60.0 - 7.0 * v as f32;
        let mut out = Vec::with_capacity(steps);
        for k in 0..steps {
            let standing = (k / 15 + v) % 3 == 0;
            if !standing {
                s += rng.random_range(0.2..1.2f32);
            }
            out.push([s, if standing { 0.1 } else { rng.random_range(-0.3..0.3f32) }]);
        }
        out
    }

    /// The run of the live loop: at each step the pairs of the vehicles now present
    /// (vehicles come and go), each with its sliding window.
    fn steps(seed: u64) -> Vec<(Vec<LivePair>, Vec<Window>)> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let n_steps = 80;
        let tracks: Vec<Vec<[f32; 2]>> = (0..8).map(|v| track(v, n_steps, &mut rng)).collect();
        let mut out = Vec::new();
        for k in WINDOW_STEPS..n_steps {
            let (mut pairs, mut windows) = (Vec::new(), Vec::new());
            for a in 0..4 {
                for b in 4..8 {
                    // Vehicle pairs are live during parts of the run only.
                    if (k / 20 + a + b) % 4 == 3 {
                        continue;
                    }
                    pairs.push(pair(a, b));
                    windows.push(std::array::from_fn(|t| {
                        let (x, y) = (tracks[a][k - WINDOW_STEPS + 1 + t], tracks[b][k - WINDOW_STEPS + 1 + t]);
                        [x[0], x[1], y[0], y[1]]
                    }));
                }
            }
            out.push((pairs, windows));
        }
        out
    }

    fn norm() -> Normalizer {
        Normalizer { mean: [-40.0, 0.0, -45.0, 0.05], std: [20.0, 0.2, 18.0, 0.1] }
    }

    /// CTSDG through the cache gives, at every step, exactly what the plain-Rust
    /// network gives on every window afresh (what `TrainedModel::predict_proba` runs),
    /// and the cache did reuse windows and steps.
    #[test]
    fn cached_ctsdg_predictions_equal_fresh_ones_bit_for_bit() {
        let entry = algorithms::find("ctsdg").unwrap();
        let alg = (entry.build)(&InputSpec::default(), 2, &entry.resolve_hparams(&Default::default()), 4).unwrap();
        let net = alg.fast_network().unwrap().expect("CTSDG has the plain-Rust network");
        let norm = norm();
        let mut cache = LiveCache::default();
        let mut out = Vec::new();
        let mut spread = (f32::INFINITY, f32::NEG_INFINITY);
        for (pairs, windows) in steps(1) {
            cache.predict_with(Some(net), &norm, |_| unreachable!("the network runs"), &pairs, &windows, &mut out).unwrap();
            let xs: Vec<Window> = windows.iter().map(|w| norm.apply(w)).collect();
            let fresh = net.predict(&crate::nn::data::windows_vec(xs.iter(), xs.len()), xs.len());
            for (k, q) in out.iter().enumerate() {
                assert_eq!(q.to_bits(), fresh[2 * k + 1].to_bits(), "pair {k}: cached {q}, fresh {}", fresh[2 * k + 1]);
                spread = (spread.0.min(*q), spread.1.max(*q));
            }
            assert_eq!(cache.len(), pairs.len(), "pairs that are not live are forgotten");
        }
        assert!(spread.1 - spread.0 > 1e-3, "outputs do not vary: {spread:?}");
        let s = cache.stats;
        assert!(s.reused > 0 && s.reused < s.windows / 2, "{s:?}");
        let steps_asked = (s.windows - s.reused) * WINDOW_STEPS as u64;
        assert!(s.steps_projected * 4 < steps_asked, "{s:?}: most steps are kept");
    }

    /// A model without the plain-Rust network (ERM) predicts only the changed windows,
    /// in one batch, and gives what it gives on all of them.
    #[test]
    fn cached_predictions_of_other_models_equal_fresh_ones() {
        let entry = algorithms::find("erm").unwrap();
        let alg = (entry.build)(&InputSpec::default(), 2, &entry.resolve_hparams(&Default::default()), 4).unwrap();
        assert!(alg.fast_network().unwrap().is_none());
        let norm = norm();
        let predict = |w: &[Window]| -> Vec<[f32; 2]> {
            let xs: Vec<Window> = w.iter().map(|w| norm.apply(w)).collect();
            let x = crate::nn::data::windows_tensor(xs.iter(), xs.len()).unwrap();
            alg.predict(&x, xs.len()).unwrap().to_vec2::<f32>().unwrap().into_iter().map(|r| [r[0], r[1]]).collect()
        };
        let mut cache = LiveCache::default();
        let mut out = Vec::new();
        let mut asked = 0;
        for (pairs, windows) in steps(2) {
            cache.predict_with(None, &norm, |w| {
                asked += w.len();
                Ok(predict(w))
            }, &pairs, &windows, &mut out).unwrap();
            let fresh = predict(&windows);
            for (k, q) in out.iter().enumerate() {
                assert!((q - fresh[k][1]).abs() < 1e-5, "pair {k}: cached {q}, fresh {}", fresh[k][1]);
            }
        }
        assert!(cache.stats.reused > 0 && asked as u64 == cache.stats.windows - cache.stats.reused, "{:?}, {asked} asked", cache.stats);
    }
}
