//! GNN intention classifier after NRI's encoder (Kipf et al. 2018): the window is a
//! graph of two nodes, vehicle A (`s_A`, `d_A`) and vehicle B (`s_B`, `d_B`), with the
//! directed edges A->B and B->A, and the intention is read from the edges.
//!
//! Adaptation: NRI embeds each node's whole trajectory with an MLP; here, as for every
//! baseline, a recurrent front end (`phi_x` over the node's 2 features, then a GRU,
//! weights shared by both nodes) embeds each vehicle's trajectory, `h_A`, `h_B`. Then
//! NRI's node->edge->node->edge passes: `e_ij = f_e([h_i, h_j])`; each node
//! aggregates its one incoming edge, `v_j = f_v(e_ij)`; `e2_ij = f_e2([v_i, v_j, e_ij])`
//! (NRI's skip connection). Instead of NRI's edge-type logits, the classifier `phi`
//! reads `[e2_AB, e2_BA]` (ordered, since "A passes" is not symmetric in A and B).
//! `f_e`, `f_v`, `f_e2` are two-layer ReLU perceptrons `msg_width` wide (NRI: 256 ELU
//! with batch norm, which would dwarf the parameter budget).
//!
//! With `features` other than `raw` (`nn::features`), a node reads its vehicle's own
//! inputs (`tta`: its time to arrival, acceleration and lateral offset; `raw+tta`: its
//! `s`, `d` and those) and the inputs of both (the TTA difference `tta_b - tta_a`, the
//! same value at both nodes).
//!
//! # Hyperparameters
//! | Name | Default | Purpose | Range |
//! | --- | --- | --- | --- |
//! | `lr` | 1e-3 | Adam learning rate (as CTSDG) | (0, 1] |
//! | `hidden` | 20 | node GRU hidden size (5,690 parameters) | [1, 1024] |
//! | `msg_width` | 16 | width of the edge and node message networks | [1, 1024] |
use super::common::{common_methods, start, Trainer};
use super::{check, Algorithm, AlgorithmError, Batch, Hparams, InputSpec, Losses};
use crate::sample::WINDOW_STEPS;
use crate::nn::features::Features;
use crate::nn::frontend::{Classifier, RecurrentEncoder};
use crate::nn::losses::cross_entropy;
use crate::nn::params::{Mlp2, Params};
use candle_core::Tensor;
use serde::{Deserialize, Serialize};

/// Features per node (a vehicle's `s`, `d`).
const NODE_FEATURES: usize = 2;

/// GNN hyperparameters (see the module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GnnHparams {
    pub lr: f64,
    pub hidden: usize,
    pub msg_width: usize,
}

impl Default for GnnHparams {
    fn default() -> Self {
        GnnHparams { lr: 1e-3, hidden: 20, msg_width: 16 }
    }
}

impl Hparams for GnnHparams {
    fn validate(&self) -> Result<(), AlgorithmError> {
        check("gnn", "lr", self.lr > 0.0 && self.lr <= 1.0, "in (0, 1]", self.lr)?;
        check("gnn", "hidden", (1..=1024).contains(&self.hidden), "in [1, 1024]", self.hidden)?;
        check("gnn", "msg_width", (1..=1024).contains(&self.msg_width), "in [1, 1024]", self.msg_width)
    }
}

/// The interaction graph network.
#[derive(Clone)]
pub struct InteractionGraph {
    pub node: RecurrentEncoder,
    pub edge: Mlp2,
    pub node2: Mlp2,
    pub edge2: Mlp2,
    pub phi: Classifier,
    /// The inputs of a step (which columns belong to which node).
    pub features: Features,
}

impl InteractionGraph {
    pub fn new(p: &mut Params, hp: &GnnHparams, features: Features, classes: usize, rng: &mut rand::rngs::StdRng) -> Result<Self, AlgorithmError> {
        let w = hp.msg_width;
        let (a, _, shared) = features.vehicle_columns();
        debug_assert!(!features.is_raw() || a.len() == NODE_FEATURES);
        Ok(InteractionGraph {
            features,
            node: RecurrentEncoder::with_input(p, "node", a.len() + shared.len(), hp.hidden, rng)?,
            edge: Mlp2::new(p, "edge", 2 * hp.hidden, w, w, rng)?,
            node2: Mlp2::new(p, "node2", w, w, w, rng)?,
            edge2: Mlp2::new(p, "edge2", 3 * w, w, w, rng)?,
            phi: Classifier::new(p, "phi", 2 * w, classes, rng)?,
        })
    }

    /// Class logits.
    ///
    /// # Shapes
    /// `x: [T * N, 4]` time-major (A's two features, then B's) -> `[N, classes]`.
    pub fn forward(&self, x: &Tensor, n: usize) -> candle_core::Result<Tensor> {
        let h = if self.features.is_raw() {
            // Both nodes as one batch of 2N node sequences: [T, N, 4] -> [T, 2N, 2].
            let x = x.reshape((WINDOW_STEPS, n, 2 * NODE_FEATURES))?;
            let nodes = Tensor::cat(&[x.narrow(2, 0, NODE_FEATURES)?, x.narrow(2, NODE_FEATURES, NODE_FEATURES)?], 1)?;
            self.node.forward(&nodes.reshape((WINDOW_STEPS * 2 * n, NODE_FEATURES))?, 2 * n)? // [2N, H]
        } else {
            // Each node's columns (its own, then the shared ones): [T, 2N, k].
            let (a, b, shared) = self.features.vehicle_columns();
            let node = |own: Vec<usize>| -> candle_core::Result<Tensor> {
                let cols: Vec<u32> = own.iter().chain(&shared).map(|&c| c as u32).collect();
                let k = cols.len();
                x.index_select(&Tensor::from_vec(cols, k, x.device())?, 1)?.reshape((WINDOW_STEPS, n, k))
            };
            let nodes = Tensor::cat(&[node(a)?, node(b)?], 1)?;
            let k = nodes.dims()[2];
            self.node.forward(&nodes.reshape((WINDOW_STEPS * 2 * n, k))?, 2 * n)?
        };
        let (ha, hb) = (h.narrow(0, 0, n)?, h.narrow(0, n, n)?);
        // Edges A->B (rows 0..N) and B->A (rows N..2N).
        let e = self.edge.forward(&Tensor::cat(&[Tensor::cat(&[&ha, &hb], 1)?, Tensor::cat(&[&hb, &ha], 1)?], 0)?)?; // [2N, W]
        let (e_ab, e_ba) = (e.narrow(0, 0, n)?, e.narrow(0, n, n)?);
        // Each node's one incoming edge: B receives A->B, A receives B->A.
        let v = self.node2.forward(&Tensor::cat(&[&e_ba, &e_ab], 0)?)?; // rows: v_A, v_B
        let (va, vb) = (v.narrow(0, 0, n)?, v.narrow(0, n, n)?);
        let e2 = self.edge2.forward(&Tensor::cat(&[Tensor::cat(&[&va, &vb, &e_ab], 1)?, Tensor::cat(&[&vb, &va, &e_ba], 1)?], 0)?)?;
        self.phi.forward(&Tensor::cat(&[e2.narrow(0, 0, n)?, e2.narrow(0, n, n)?], 1)?)
    }

    pub fn detached(&self) -> Self {
        InteractionGraph { node: self.node.detached(), edge: self.edge.detached(), node2: self.node2.detached(), edge2: self.edge2.detached(), phi: self.phi.detached(), features: self.features }
    }
}

pub struct Gnn {
    hp: GnnHparams,
    net: Trainer,
    graph: InteractionGraph,
}

/// Registry constructor.
pub fn build(spec: &InputSpec, _n_domains: usize, hp: &serde_json::Value, seed: u64) -> Result<Box<dyn Algorithm>, AlgorithmError> {
    let (hp, mut init, mut params): (GnnHparams, _, _) = start("gnn", spec, hp, seed)?;
    let features = Features::of_width(spec.features).ok_or_else(|| AlgorithmError::Unsupported { algorithm: "gnn", msg: format!("no input representation has {} inputs per step", spec.features) })?;
    let graph = InteractionGraph::new(&mut params, &hp, features, spec.classes, &mut init)?;
    Ok(Box::new(Gnn { net: Trainer::new(params, hp.lr), hp, graph }))
}

impl Algorithm for Gnn {
    common_methods!("gnn", net);

    fn update(&mut self, batch: &Batch) -> Result<Losses, AlgorithmError> {
        let ce = cross_entropy(&self.graph.forward(&batch.x()?, batch.len())?, &batch.y()?)?;
        let l = self.net.step(&ce)?;
        Ok(vec![("loss", l), ("ly", l)])
    }

    fn predict(&self, x: &Tensor, n: usize) -> Result<Tensor, AlgorithmError> {
        Ok(candle_nn::ops::softmax_last_dim(&self.graph.detached().forward(x, n)?)?)
    }
}

