//! Named trainable parameters with seeded initialisation, and the dense layer.
//!
//! candle's CPU random generator cannot be seeded, so every initial value is drawn
//! here from the caller's [`StdRng`] and handed to candle as plain data. Parameters
//! keep their creation order, which fixes the order of optimiser state and of the
//! names written to `weights.safetensors`.
use super::{NnError, DEVICE};
use candle_core::{DType, Tensor, Var};
use rand::rngs::StdRng;
use rand::Rng;
use std::collections::HashMap;

/// An ordered set of named trainable variables.
#[derive(Default)]
pub struct Params {
    vars: Vec<(String, Var)>,
}

impl Params {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a variable of `shape` drawn from U(-bound, bound) and returns its tensor
    /// (which shares storage with the variable, so it sees optimiser updates).
    pub fn uniform(&mut self, name: &str, shape: &[usize], bound: f64, rng: &mut StdRng) -> Result<Tensor, NnError> {
        let n: usize = shape.iter().product();
        let data: Vec<f32> = (0..n).map(|_| rng.random_range(-bound..bound) as f32).collect();
        self.add(name, Tensor::from_vec(data, shape, &DEVICE)?)
    }

    /// Adds a variable holding `value`.
    pub fn add(&mut self, name: &str, value: Tensor) -> Result<Tensor, NnError> {
        assert!(!self.vars.iter().any(|(n, _)| n == name), "duplicate parameter name {name}");
        let var = Var::from_tensor(&value.to_dtype(DType::F32)?)?;
        let t = var.as_tensor().clone();
        self.vars.push((name.to_string(), var));
        Ok(t)
    }

    /// A dense layer `in_dim -> out_dim` with PyTorch's default initialisation:
    /// weight and bias from U(-1/sqrt(in_dim), 1/sqrt(in_dim)).
    pub fn linear(&mut self, name: &str, in_dim: usize, out_dim: usize, rng: &mut StdRng) -> Result<Linear, NnError> {
        let bound = 1.0 / (in_dim as f64).sqrt();
        let w = self.uniform(&format!("{name}.w"), &[in_dim, out_dim], bound, rng)?;
        let b = self.uniform(&format!("{name}.b"), &[out_dim], bound, rng)?;
        Ok(Linear { w, b })
    }

    pub fn vars(&self) -> impl Iterator<Item = &(String, Var)> {
        self.vars.iter()
    }

    /// Total number of scalar parameters.
    pub fn count(&self) -> usize {
        self.vars.iter().map(|(_, v)| v.elem_count()).sum()
    }

    /// Deep copies of all values, by name (for checkpoints and saving).
    pub fn snapshot(&self) -> Result<Vec<(String, Tensor)>, NnError> {
        self.vars.iter().map(|(n, v)| Ok((n.clone(), v.as_tensor().copy()?.detach()))).collect()
    }

    /// Overwrites every variable from `values`; every name must be present with the
    /// same shape, and no unknown name may appear.
    pub fn restore(&self, values: &HashMap<String, Tensor>) -> Result<(), String> {
        for (name, var) in &self.vars {
            let Some(t) = values.get(name) else {
                return Err(format!("missing tensor '{name}'"));
            };
            if t.dims() != var.dims() {
                return Err(format!("tensor '{name}' has shape {:?}, expected {:?}", t.dims(), var.dims()));
            }
            let t = t.to_dtype(DType::F32).map_err(|e| format!("tensor '{name}': {e}"))?;
            var.set(&t).map_err(|e| format!("tensor '{name}': {e}"))?;
        }
        if let Some(extra) = values.keys().find(|k| !self.vars.iter().any(|(n, _)| n == *k)) {
            return Err(format!("unexpected tensor '{extra}'"));
        }
        Ok(())
    }
}

/// `y = x W + b` with `W: [in, out]`, `b: [out]`.
#[derive(Clone)]
pub struct Linear {
    pub w: Tensor,
    pub b: Tensor,
}

impl Linear {
    /// # Shapes
    /// `x: [N, in]` -> `[N, out]`.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        add_bias(&x.matmul(&self.w)?, &self.b)
    }

    /// The same layer detached from the autograd graph (for inference).
    pub fn detached(&self) -> Linear {
        Linear { w: self.w.detach(), b: self.b.detach() }
    }
}

/// `y + b` on every row of `y: [N, out]` with `b: [out]`: `broadcast_add`'s values,
/// with a backward pass that sums the rows' gradients in one pass (candle 0.11 reduces
/// over the first dimension with an integer division per element, which made the
/// bias gradients a sixth of a baseline's training step).
pub fn add_bias(y: &Tensor, b: &Tensor) -> candle_core::Result<Tensor> {
    match (y.dims(), b.dims()) {
        ([_, o], [ob]) if o == ob && y.dtype() == DType::F32 && b.dtype() == DType::F32 => y.contiguous()?.apply_op2(&b.contiguous()?, AddBias),
        _ => y.broadcast_add(b),
    }
}

struct AddBias;

impl candle_core::CustomOp2 for AddBias {
    fn name(&self) -> &'static str {
        "add-bias"
    }
    fn cpu_fwd(&self, s1: &candle_core::CpuStorage, l1: &candle_core::Layout, s2: &candle_core::CpuStorage, l2: &candle_core::Layout) -> candle_core::Result<(candle_core::CpuStorage, candle_core::Shape)> {
        use candle_core::CpuStorage;
        let (CpuStorage::F32(y), CpuStorage::F32(b), Some((y0, y1)), Some((b0, b1))) = (s1, s2, l1.contiguous_offsets(), l2.contiguous_offsets()) else {
            candle_core::bail!("add-bias: f32 contiguous inputs expected");
        };
        let (y, b) = (&y[y0..y1], &b[b0..b1]);
        let mut out = y.to_vec();
        for row in out.chunks_exact_mut(b.len()) {
            for (v, bj) in row.iter_mut().zip(b) {
                *v += bj;
            }
        }
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
    fn bwd(&self, _y: &Tensor, b: &Tensor, _res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let o = b.elem_count();
        let g = grad.flatten_all()?.to_vec1::<f32>()?;
        let mut db = vec![0f32; o];
        for row in g.chunks_exact(o) {
            for (d, v) in db.iter_mut().zip(row) {
                *d += v;
            }
        }
        Ok((Some(grad.clone()), Some(Tensor::from_vec(db, o, b.device())?)))
    }
}

/// Two-layer perceptron `in -> hidden -> out` with ReLU after both layers (the
/// paper's feature extractors `phi_x`, `phi_z`, and the VRNN's encoder, prior and
/// decoder trunks: "two hidden layers of 16 neurons with ReLU activation").
#[derive(Clone)]
pub struct Mlp2 {
    pub l1: Linear,
    pub l2: Linear,
}

impl Mlp2 {
    pub fn new(p: &mut Params, name: &str, in_dim: usize, hidden: usize, out: usize, rng: &mut StdRng) -> Result<Self, NnError> {
        Ok(Mlp2 { l1: p.linear(&format!("{name}.0"), in_dim, hidden, rng)?, l2: p.linear(&format!("{name}.1"), hidden, out, rng)? })
    }
    /// # Shapes
    /// `x: [N, in]` -> `[N, out]`.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.l2.forward(&self.l1.forward(x)?.relu()?)?.relu()
    }
    pub fn detached(&self) -> Mlp2 {
        Mlp2 { l1: self.l1.detached(), l2: self.l2.detached() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// `add_bias` gives `broadcast_add`'s values and gradients.
    #[test]
    fn add_bias_matches_broadcast_add() {
        let mut rng = StdRng::seed_from_u64(1);
        let mut p = Params::new();
        let y = p.uniform("y", &[37, 5], 2.0, &mut rng).unwrap();
        let b = p.uniform("b", &[5], 2.0, &mut rng).unwrap();
        let w = p.uniform("w", &[37, 5], 2.0, &mut rng).unwrap().detach();
        let ours = add_bias(&y, &b).unwrap();
        let theirs = y.broadcast_add(&b).unwrap();
        assert_eq!(ours.to_vec2::<f32>().unwrap(), theirs.to_vec2::<f32>().unwrap());
        let g1 = (ours * &w).unwrap().sqr().unwrap().sum_all().unwrap().backward().unwrap();
        let g2 = (theirs * &w).unwrap().sqr().unwrap().sum_all().unwrap().backward().unwrap();
        for t in [&y, &b] {
            let (a, c) = (g1.get(t).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap(), g2.get(t).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap());
            assert!(c.iter().any(|v| v.abs() > 1e-2));
            for (x, z) in a.iter().zip(&c) {
                assert!((x - z).abs() <= 1e-5 * z.abs().max(1.0), "{x} vs {z}");
            }
        }
    }
}

/// Standard-normal noise `[rows, cols]` from the caller's seeded generator.
pub fn normal_noise(rows: usize, cols: usize, rng: &mut StdRng) -> candle_core::Result<Tensor> {
    Tensor::from_vec(normal_noise_vec(rows * cols, rng), (rows, cols), &super::DEVICE)
}

/// The values [`normal_noise`] draws, as a plain vector (the same draws in the same
/// order).
pub fn normal_noise_vec(len: usize, rng: &mut StdRng) -> Vec<f32> {
    use rand_distr::{Distribution, StandardNormal};
    (0..len).map(|_| StandardNormal.sample(rng)).collect()
}
