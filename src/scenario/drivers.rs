//! Driver populations: distributions over SUMO vType parameters, drawn into a
//! `vTypeDistribution` of `types` driver types. Two domains differ in how aggressive
//! their drivers are by differing here (the paper's "location").
//!
//! Lateral parameters (`lcSigma`, `latAlignment`, `maxSpeedLat`, `minGapLat`,
//! `lcSublane`) only act under SUMO's sublane model, which every generated sumocfg
//! turns on (`netgen::LATERAL_RESOLUTION_M`).
use super::{check_range, FieldError};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A parameter's distribution: a number, `{ uniform = [lo, hi] }` or
/// `{ normal = [mean, std] }` (draws are clamped to the parameter's valid range), or,
/// for a parameter with keywords (`latAlignment`), one of its keywords.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Dist {
    Fixed(f64),
    Keyword(String),
    Uniform { uniform: [f64; 2] },
    Normal { normal: [f64; 2] },
}

/// One drawn parameter value as written into a vType.
#[derive(Debug, Clone, PartialEq)]
pub enum Drawn {
    Num(f64),
    Word(String),
}

impl std::fmt::Display for Drawn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Drawn::Num(v) => write!(f, "{v:.4}"),
            Drawn::Word(w) => f.write_str(w),
        }
    }
}

/// A known SUMO driver parameter and its valid range.
pub struct DriverParam {
    /// Attribute name as SUMO spells it (and as the scenario file does).
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    /// Keywords SUMO accepts instead of a number (empty: numbers only).
    pub keywords: &'static [&'static str],
    pub doc: &'static str,
}

/// `latAlignment`'s keywords (SUMO 1.28); a number is an offset from the lane centre, m.
pub const LAT_ALIGNMENT_KEYWORDS: &[&str] = &["left", "right", "center", "compact", "nice", "arbitrary"];

const fn num(name: &'static str, min: f64, max: f64, doc: &'static str) -> DriverParam {
    DriverParam { name, min, max, keywords: &[], doc }
}

/// Every driver parameter a scenario may set.
pub const DRIVER_PARAMS: &[DriverParam] = &[
    num("sigma", 0.0, 1.0, "driver imperfection (Krauss)"),
    num("tau", 0.1, 5.0, "desired time headway, s"),
    num("accel", 0.5, 10.0, "maximum acceleration, m/s^2"),
    num("decel", 0.5, 10.0, "comfortable deceleration, m/s^2"),
    num("speedFactor", 0.3, 2.0, "multiplier on the speed limit"),
    num("speedDev", 0.0, 0.5, "per-vehicle deviation of speedFactor"),
    num("minGap", 0.5, 10.0, "standstill gap, m"),
    num("impatience", 0.0, 1.0, "willingness to force a gap after waiting"),
    num("jmTimegapMinor", 0.0, 10.0, "accepted time gap when yielding, s"),
    num("jmIgnoreFoeProb", 0.0, 1.0, "probability of ignoring a slow foe"),
    num("jmIgnoreFoeSpeed", 0.0, 20.0, "foe speed below which it may be ignored, m/s"),
    num("jmSigmaMinor", 0.0, 1.0, "imperfection while passing a minor link"),
    num("jmStopSignWait", 0.0, 10.0, "time stopped at a stop sign, s"),
    num("jmAllwayStopWait", 0.0, 10.0, "time stopped at an all-way stop, s"),
    num("jmDriveAfterYellowTime", 0.0, 10.0, "time driving after yellow, s"),
    num("lcCooperative", 0.0, 1.0, "cooperation in lane changing"),
    num("lcAssertive", 0.1, 10.0, "accepted gap reduction in lane changing"),
    num("lcSigma", 0.0, 1.0, "lateral imperfection (sublane model): random lateral drift"),
    DriverParam {
        name: "latAlignment",
        min: -1.6,
        max: 1.6,
        keywords: LAT_ALIGNMENT_KEYWORDS,
        doc: "preferred lateral position in the lane: offset from the centre, m (> 0 left), or a keyword",
    },
    num("maxSpeedLat", 0.1, 5.0, "largest lateral speed, m/s"),
    num("minGapLat", 0.0, 3.0, "desired lateral gap to other vehicles, m"),
    num("lcSublane", 0.0, 10.0, "eagerness to move within the lane for speed gain"),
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
                Dist::Keyword(w) => {
                    if !p.keywords.contains(&w.as_str()) {
                        let allowed = if p.keywords.is_empty() {
                            format!("must be a number in [{}, {}], got \"{w}\"", p.min, p.max)
                        } else {
                            format!("must be a number in [{}, {}] or one of {}, got \"{w}\"", p.min, p.max, p.keywords.join(", "))
                        };
                        return Err(FieldError::new(&f, allowed));
                    }
                }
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
    pub fn draw(&self, rng: &mut impl Rng) -> Vec<Vec<(&'static str, Drawn)>> {
        (0..self.types)
            .map(|_| {
                DRIVER_PARAMS
                    .iter()
                    .filter_map(|p| self.params.get(p.name).map(|d| (p, d)))
                    .map(|(p, d)| {
                        let v = match d {
                            Dist::Fixed(v) => *v,
                            Dist::Keyword(w) => return (p.name, Drawn::Word(w.clone())),
                            Dist::Uniform { uniform: [lo, hi] } => {
                                if hi > lo { rng.random_range(*lo..*hi) } else { *lo }
                            }
                            Dist::Normal { normal: [m, s] } => {
                                let n: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
                                m + s * n
                            }
                        };
                        (p.name, Drawn::Num(v.clamp(p.min, p.max)))
                    })
                    .collect()
            })
            .collect()
    }
}
