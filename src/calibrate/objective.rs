//! The objective: a weighted mean of normalised distances between a twin's dataset and
//! the target's, each from `compare` ([`crate::dataset::compare`]) except the class
//! balance before balancing (from the two `domain.json` counts).
//!
//! | term | distance | normalised by | weight |
//! | --- | --- | --- | --- |
//! | `ks_speed_a`, `ks_speed_b` | KS of A's, B's speed at the window's end | 1 (KS is 0..1) | 2 each |
//! | `w1_speed_a`, `w1_speed_b` | W1 of the same, m/s | the target's std of it | 1 each |
//! | `ks_gap`, `w1_gap` | KS, W1 of the arrival gap | 1; the target's std | 1 each |
//! | `ks_tta`, `w1_tta` | KS, W1 of the window-end TTA | 1; the target's std | 0.5 each |
//! | `std_d_a`, `std_d_b` | abs. difference of std(d) of A, B, m | the target's std(d) | 0.5 each |
//! | `cv_tta` | abs. difference of the cv-tta rule's accuracy (share) | 0.1 (10 points) | 1 |
//! | `balance` | abs. difference of the pass share before balancing | 0.1 (10 points) | 1 |
//!
//! Normalisers have floors (0.1 in the measure's unit, 0.1 m for std(d)) so a target
//! with almost no spread does not blow a term up. The objective is
//! `sum(weight * distance / normaliser) / sum(weight)`: 0 for a twin whose dataset
//! equals the target's, about 1 when every term misses by one normaliser.
use crate::dataset::compare::Comparison;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One term of the objective.
pub struct Term {
    pub key: &'static str,
    pub weight: f64,
    pub what: &'static str,
}

/// Every term, in the order of the table above.
pub const TERMS: &[Term] = &[
    Term { key: "ks_speed_a", weight: 2.0, what: "KS of A's speed at the window's end" },
    Term { key: "w1_speed_a", weight: 1.0, what: "W1 of A's speed at the window's end / the target's std" },
    Term { key: "ks_speed_b", weight: 2.0, what: "KS of B's speed at the window's end" },
    Term { key: "w1_speed_b", weight: 1.0, what: "W1 of B's speed at the window's end / the target's std" },
    Term { key: "ks_gap", weight: 1.0, what: "KS of the arrival gap" },
    Term { key: "w1_gap", weight: 1.0, what: "W1 of the arrival gap / the target's std" },
    Term { key: "ks_tta", weight: 0.5, what: "KS of the window-end TTA" },
    Term { key: "w1_tta", weight: 0.5, what: "W1 of the window-end TTA / the target's std" },
    Term { key: "std_d_a", weight: 0.5, what: "|diff| of std(d) of A / the target's" },
    Term { key: "std_d_b", weight: 0.5, what: "|diff| of std(d) of B / the target's" },
    Term { key: "cv_tta", weight: 1.0, what: "|diff| of the cv-tta rule's accuracy / 0.1" },
    Term { key: "balance", weight: 1.0, what: "|diff| of the pass share before balancing / 0.1" },
];

/// The objective of an evaluation that produced no comparable dataset (a failed
/// simulation, no windows, one class only): worse than any real twin is likely to be.
pub const FAILED: f64 = 10.0;

/// A term's distance (in its unit) and its normalised value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TermValue {
    pub distance: f64,
    pub normalised: f64,
}

/// The terms of comparison `c` (side a: the twin, side b: the target) and the two pass
/// shares before balancing; then the objective.
pub fn terms(c: &Comparison, pass_twin: f64, pass_target: f64) -> BTreeMap<String, TermValue> {
    let mut out = BTreeMap::new();
    let mut put = |k: &str, distance: f64, norm: f64| {
        out.insert(k.to_string(), TermValue { distance, normalised: distance / norm });
    };
    for (m, (ks, w1)) in c.distributions.iter().zip([("ks_speed_a", "w1_speed_a"), ("ks_speed_b", "w1_speed_b"), ("ks_gap", "w1_gap"), ("ks_tta", "w1_tta")]) {
        put(ks, m.ks, 1.0);
        put(w1, m.wasserstein1, m.b.std.max(0.1));
    }
    // compare's single values: std(d) of A, of B, the cv-tta accuracy, the pass share.
    let v = |i: usize| &c.values[i];
    put("std_d_a", v(0).abs_diff, v(0).b.max(0.1));
    put("std_d_b", v(1).abs_diff, v(1).b.max(0.1));
    put("cv_tta", v(2).abs_diff, 0.1);
    put("balance", (pass_twin - pass_target).abs(), 0.1);
    out
}

/// The weighted mean of the normalised terms ([`FAILED`] when one is not finite).
pub fn objective(t: &BTreeMap<String, TermValue>) -> f64 {
    let wsum: f64 = TERMS.iter().map(|x| x.weight).sum();
    let mut s = 0.0;
    for x in TERMS {
        match t.get(x.key) {
            Some(v) if v.normalised.is_finite() => s += x.weight * v.normalised,
            _ => return FAILED,
        }
    }
    s / wsum
}
