//! Adam (Kingma & Ba; PyTorch's formulation, no weight decay), updated in plain Rust.
//!
//! candle's `AdamW` spends about fifteen tensor operations per variable and step; for
//! a 5.8k-parameter model that overhead dominates, so the update runs on `Vec<f32>`
//! and writes each variable back once.
use super::params::Params;
use super::{NnError, DEVICE};
use candle_core::backprop::GradStore;
use candle_core::{Tensor, TensorId, Var};

/// Adam hyperparameters (PyTorch defaults except the learning rate, which each
/// algorithm sets; the paper uses 1e-3).
#[derive(Debug, Clone, Copy)]
pub struct AdamConfig {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
}

impl AdamConfig {
    pub fn with_lr(lr: f64) -> Self {
        AdamConfig { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// Adam over a fixed set of variables.
pub struct Adam {
    cfg: AdamConfig,
    step: i32,
    vars: Vec<Var>,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
}

impl Adam {
    /// Optimises every variable of `params`.
    pub fn new(params: &Params, cfg: AdamConfig) -> Self {
        let vars: Vec<Var> = params.vars().map(|(_, v)| v.clone()).collect();
        let m = vars.iter().map(|v| vec![0f32; v.elem_count()]).collect();
        let v = vars.iter().map(|v| vec![0f32; v.elem_count()]).collect();
        Adam { cfg, step: 0, vars, m, v }
    }

    /// One update from the gradients of a backward pass. Variables without a gradient
    /// are left alone (as PyTorch does for `grad is None`).
    pub fn step(&mut self, grads: &GradStore) -> Result<(), NnError> {
        let mut flat = Vec::new();
        for var in &self.vars {
            if let Some(g) = grads.get(var.as_tensor()) {
                flat.push((var.as_tensor().id(), g.flatten_all()?.to_vec1::<f32>()?));
            }
        }
        self.step_flat(&flat)
    }

    /// One update from gradients given as flat vectors (row-major, one per variable,
    /// keyed by the variable's tensor id), e.g. from a hand-written backward pass.
    /// Variables without an entry are left alone, as in [`Self::step`].
    pub fn step_flat(&mut self, grads: &[(TensorId, Vec<f32>)]) -> Result<(), NnError> {
        self.step += 1;
        let c = self.cfg;
        let bc1 = 1.0 - c.beta1.powi(self.step);
        let bc2 = 1.0 - c.beta2.powi(self.step);
        let step_size = (c.lr / bc1) as f32;
        let inv_sqrt_bc2 = (1.0 / bc2.sqrt()) as f32;
        let (b1, b2, eps) = (c.beta1 as f32, c.beta2 as f32, c.eps as f32);
        for ((var, m), v) in self.vars.iter().zip(&mut self.m).zip(&mut self.v) {
            let id = var.as_tensor().id();
            let Some((_, g)) = grads.iter().find(|(k, _)| *k == id) else { continue };
            if g.len() != m.len() {
                return Err(NnError::Data(format!("Adam: gradient of {} values for a variable of {}", g.len(), m.len())));
            }
            let mut w: Vec<f32> = var.as_tensor().flatten_all()?.to_vec1()?;
            for i in 0..w.len() {
                m[i] = b1 * m[i] + (1.0 - b1) * g[i];
                v[i] = b2 * v[i] + (1.0 - b2) * g[i] * g[i];
                w[i] -= step_size * m[i] / (v[i].sqrt() * inv_sqrt_bc2 + eps);
            }
            var.set(&Tensor::from_vec(w, var.shape(), &DEVICE)?)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn adam_steps_match_the_closed_form() {
        let mut p = Params::new();
        let w = p.uniform("w", &[2], 1.0, &mut rand::rngs::StdRng::seed_from_u64(0)).unwrap();
        let w0: Vec<f32> = w.to_vec1().unwrap();
        let mut adam = Adam::new(&p, AdamConfig::with_lr(0.1));
        // loss = sum(3 w^2 ... ) -> grad = 6 w; two steps by hand in f64.
        let (mut m, mut v, mut x) = ([0f64; 2], [0f64; 2], w0.iter().map(|&a| a as f64).collect::<Vec<_>>());
        for step in 1..=2 {
            let loss = (w.sqr().unwrap() * 3.0).unwrap().sum_all().unwrap();
            adam.step(&loss.backward().unwrap()).unwrap();
            for i in 0..2 {
                let g = 6.0 * x[i];
                m[i] = 0.9 * m[i] + 0.1 * g;
                v[i] = 0.999 * v[i] + 0.001 * g * g;
                let mh = m[i] / (1.0 - 0.9f64.powi(step));
                let vh = v[i] / (1.0 - 0.999f64.powi(step));
                x[i] -= 0.1 * mh / (vh.sqrt() + 1e-8);
            }
        }
        let got: Vec<f32> = w.to_vec1().unwrap();
        for i in 0..2 {
            assert!((got[i] as f64 - x[i]).abs() < 1e-5, "{} vs {}", got[i], x[i]);
        }
    }
}
