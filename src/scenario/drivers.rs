//! Driver populations: distributions over SUMO vType parameters, drawn into a
//! `vTypeDistribution` of `types` driver types. Two domains differ in how aggressive
//! their drivers are by differing here (the paper's "location").
use super::{check_range, FieldError};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A parameter's distribution: a number, `{ uniform = [lo, hi] }` or
/// `{ normal = [mean, std] }` (draws are clamped to the parameter's valid range).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Dist {
    Fixed(f64),
    Uniform { uniform: [f64; 2] },
    Normal { normal: [f64; 2] },
}

/// A known SUMO driver parameter and its valid range.
pub struct DriverParam {
    /// Attribute name as SUMO spells it (and as the scenario file does).
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    pub doc: &'static str,
}

/// Every driver parameter a scenario may set.
pub const DRIVER_PARAMS: &[DriverParam] = &[
    DriverParam { name: "sigma", min: 0.0, max: 1.0, doc: "driver imperfection (Krauss)" },
    DriverParam { name: "tau", min: 0.1, max: 5.0, doc: "desired time headway, s" },
    DriverParam { name: "accel", min: 0.5, max: 10.0, doc: "maximum acceleration, m/s^2" },
    DriverParam { name: "decel", min: 0.5, max: 10.0, doc: "comfortable deceleration, m/s^2" },
    DriverParam { name: "speedFactor", min: 0.3, max: 2.0, doc: "multiplier on the speed limit" },
    DriverParam { name: "speedDev", min: 0.0, max: 0.5, doc: "per-vehicle deviation of speedFactor" },
    DriverParam { name: "minGap", min: 0.5, max: 10.0, doc: "standstill gap, m" },
    DriverParam { name: "impatience", min: 0.0, max: 1.0, doc: "willingness to force a gap after waiting" },
    DriverParam { name: "jmTimegapMinor", min: 0.0, max: 10.0, doc: "accepted time gap when yielding, s" },
    DriverParam { name: "jmIgnoreFoeProb", min: 0.0, max: 1.0, doc: "probability of ignoring a slow foe" },
    DriverParam { name: "jmIgnoreFoeSpeed", min: 0.0, max: 20.0, doc: "foe speed below which it may be ignored, m/s" },
    DriverParam { name: "jmSigmaMinor", min: 0.0, max: 1.0, doc: "imperfection while passing a minor link" },
    DriverParam { name: "jmStopSignWait", min: 0.0, max: 10.0, doc: "time stopped at a stop sign, s" },
    DriverParam { name: "jmAllwayStopWait", min: 0.0, max: 10.0, doc: "time stopped at an all-way stop, s" },
    DriverParam { name: "jmDriveAfterYellowTime", min: 0.0, max: 10.0, doc: "time driving after yellow, s" },
    DriverParam { name: "lcCooperative", min: 0.0, max: 1.0, doc: "cooperation in lane changing" },
    DriverParam { name: "lcAssertive", min: 0.1, max: 10.0, doc: "accepted gap reduction in lane changing" },
];

/// `[domain.drivers]`: `types` (number of driver types drawn, default 8) and one
/// distribution per SUMO parameter; parameters not given keep SUMO's defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriverPopulation {
    #[serde(default = "default_types")]
    pub types: usize,
    #[serde(flatten)]
    pub params: BTreeMap<String, Dist>,
}

fn default_types() -> usize {
    8
}

impl DriverPopulation {
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.types == 0 || self.types > 1000 {
            return Err(FieldError::new("drivers.types", format!("must be in [1, 1000], got {}", self.types)));
        }
        for (k, d) in &self.params {
            let f = format!("drivers.{k}");
            let p = DRIVER_PARAMS.iter().find(|p| p.name == k).ok_or_else(|| {
                FieldError::new(
                    &f,
                    format!(
                        "unknown driver parameter (expected one of: types, {})",
                        DRIVER_PARAMS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
                    ),
                )
            })?;
            match d {
                Dist::Fixed(v) => check_range(&f, *v, p.min, p.max)?,
                Dist::Uniform { uniform: [lo, hi] } => {
                    check_range(&format!("{f}.uniform[0]"), *lo, p.min, p.max)?;
                    check_range(&format!("{f}.uniform[1]"), *hi, p.min, p.max)?;
                    if lo > hi {
                        return Err(FieldError::new(&f, format!("uniform range is reversed: [{lo}, {hi}]")));
                    }
                }
                Dist::Normal { normal: [m, s] } => {
                    check_range(&format!("{f}.normal[0] (mean)"), *m, p.min, p.max)?;
                    check_range(&format!("{f}.normal[1] (std)"), *s, 0.0, p.max - p.min)?;
                }
            }
        }
        Ok(())
    }

    /// Draws `types` driver types: for each, every parameter's value (SUMO name, value).
    pub fn draw(&self, rng: &mut impl Rng) -> Vec<Vec<(&'static str, f64)>> {
        (0..self.types)
            .map(|_| {
                DRIVER_PARAMS
                    .iter()
                    .filter_map(|p| self.params.get(p.name).map(|d| (p, d)))
                    .map(|(p, d)| {
                        let v = match d {
                            Dist::Fixed(v) => *v,
                            Dist::Uniform { uniform: [lo, hi] } => {
                                if hi > lo { rng.random_range(*lo..*hi) } else { *lo }
                            }
                            Dist::Normal { normal: [m, s] } => {
                                let n: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
                                m + s * n
                            }
                        };
                        (p.name, v.clamp(p.min, p.max))
                    })
                    .collect()
            })
            .collect()
    }
}
