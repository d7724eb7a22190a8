//! The fitted parameters: which driver parameters a calibration may fit, the range each
//! is searched in, its start value (read from the start domain), and a point of the
//! search box turned into a domain.
//!
//! A parameter's value is the centre of its distribution in the driver population: a
//! fixed value is replaced, a `uniform = [lo, hi]` is moved (its width kept, its ends
//! clamped to SUMO's valid range), a `normal = [mean, std]` gets the new mean. The
//! spread of the population is not fitted.
use super::CalibrateError;
use crate::scenario::{Dist, Domain, DRIVER_PARAMS};

/// A driver parameter a calibration may fit: its default search range and SUMO's
/// default (the start value when the start domain does not set it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fittable {
    pub name: &'static str,
    pub lo: f64,
    pub hi: f64,
    pub sumo_default: f64,
}

const fn f(name: &'static str, lo: f64, hi: f64, sumo_default: f64) -> Fittable {
    Fittable { name, lo, hi, sumo_default }
}

/// Every parameter `calibrate` can fit, with its default range (inside SUMO's valid
/// range, [`DRIVER_PARAMS`]). docs/calibrate.md has the same table.
pub const FITTABLE: &[Fittable] = &[
    f("speedFactor", 0.4, 1.4, 1.0),
    f("accel", 0.8, 5.0, 2.6),
    f("decel", 1.5, 8.0, 4.5),
    f("tau", 0.3, 3.0, 1.0),
    f("sigma", 0.0, 1.0, 0.5),
    f("impatience", 0.0, 1.0, 0.0),
    f("jmTimegapMinor", 0.0, 5.0, 1.0),
    f("jmStopSignWait", 0.0, 5.0, 1.0),
    f("lcSigma", 0.0, 1.0, 0.0),
    f("latAlignment", -1.0, 1.0, 0.0),
    f("maxSpeedLat", 0.2, 3.0, 1.0),
    f("minGapLat", 0.1, 2.0, 0.6),
];

/// One fitted parameter: its search range and the start domain's value (rounded to 4
/// decimals, as every evaluated value).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Param {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    pub start: f64,
}

/// The search box: the fitted parameters in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Space {
    pub params: Vec<Param>,
}

/// The centre of a distribution, `None` for a keyword.
pub fn centre(d: &Dist) -> Option<f64> {
    match d {
        Dist::Fixed(v) => Some(*v),
        Dist::Keyword(_) => None,
        Dist::Uniform { uniform: [lo, hi] } => Some((lo + hi) / 2.0),
        Dist::Normal { normal: [m, _] } => Some(*m),
    }
}

/// `d` moved so that its centre is `v`, within SUMO's range `[min, max]`.
fn recentred(d: Option<&Dist>, v: f64, min: f64, max: f64) -> Dist {
    match d {
        Some(Dist::Uniform { uniform: [lo, hi] }) => {
            let h = (hi - lo) / 2.0;
            Dist::Uniform { uniform: [round4((v - h).clamp(min, max)), round4((v + h).clamp(min, max))] }
        }
        Some(Dist::Normal { normal: [_, s] }) => Dist::Normal { normal: [v, *s] },
        _ => Dist::Fixed(v),
    }
}

/// A range as given on the command line: `NAME=LO:HI`.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeArg {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
}

impl std::str::FromStr for RangeArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("'{s}': write NAME=LO:HI, e.g. speedFactor=0.5:1.2");
        let (name, r) = s.split_once('=').ok_or_else(bad)?;
        let (lo, hi) = r.split_once(':').ok_or_else(bad)?;
        let num = |x: &str| x.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(bad);
        Ok(RangeArg { name: name.trim().to_string(), lo: num(lo)?, hi: num(hi)? })
    }
}

/// The parameters fitted by default: every [`FITTABLE`] one the start domain sets to a
/// number (or a distribution), and `speedFactor` in any case.
pub fn default_fit(start: &Domain) -> Vec<String> {
    FITTABLE
        .iter()
        .filter(|p| p.name == "speedFactor" || start.drivers.params.get(p.name).is_some_and(|d| centre(d).is_some()))
        .map(|p| p.name.to_string())
        .collect()
}

impl Space {
    /// The box of `fit` (names; empty: [`default_fit`]) and of every parameter named in
    /// `ranges`, with the ranges given there or the defaults. Errors: an unknown or
    /// unfittable parameter, an empty or reversed range, a range outside SUMO's valid
    /// one, a range that excludes the start domain's value.
    pub fn new(start: &Domain, start_place: &str, fit: &[String], ranges: &[RangeArg]) -> Result<Space, CalibrateError> {
        let mut names: Vec<String> = if fit.is_empty() { default_fit(start) } else { fit.to_vec() };
        for r in ranges {
            if !names.contains(&r.name) {
                names.push(r.name.clone());
            }
        }
        let known = || FITTABLE.iter().map(|p| p.name).collect::<Vec<_>>().join(", ");
        let mut params = Vec::new();
        for n in &names {
            let opt = |msg: String| CalibrateError::Option { option: if ranges.iter().any(|r| &r.name == n) { "--range" } else { "--fit" }, item: n.clone(), msg };
            if params.iter().any(|p: &Param| &p.name == n) {
                return Err(opt("named twice".into()));
            }
            let Some(fp) = FITTABLE.iter().find(|p| p.name == n) else {
                return Err(opt(format!("not a fittable driver parameter (fittable: {})", known())));
            };
            let sumo = DRIVER_PARAMS.iter().find(|p| p.name == fp.name).expect("every fittable parameter is a driver parameter");
            let (lo, hi) = match ranges.iter().find(|r| &r.name == n) {
                Some(r) => (r.lo, r.hi),
                None => (fp.lo, fp.hi),
            };
            if lo >= hi {
                return Err(opt(format!("the range [{lo}, {hi}] is empty or reversed (write LO:HI with LO < HI)")));
            }
            if lo < sumo.min || hi > sumo.max {
                return Err(opt(format!("the range [{lo}, {hi}] leaves SUMO's valid range [{}, {}]", sumo.min, sumo.max)));
            }
            let start_v = match start.drivers.params.get(fp.name) {
                None => fp.sumo_default,
                Some(d) => round4(centre(d).ok_or_else(|| opt(format!("{start_place} sets drivers.{} to a keyword: there is no number to fit (give it a number there)", fp.name)))?),
            };
            if !(lo..=hi).contains(&start_v) {
                let how = if start.drivers.params.contains_key(fp.name) { format!("the centre of drivers.{} of {start_place}", fp.name) } else { format!("SUMO's default, as {start_place} does not set drivers.{}", fp.name) };
                return Err(opt(format!("the range [{lo}, {hi}] excludes the start value {start_v} ({how}): widen the range or change the start domain")));
            }
            params.push(Param { name: fp.name.to_string(), lo, hi, start: start_v });
        }
        Ok(Space { params })
    }

    pub fn dims(&self) -> usize {
        self.params.len()
    }

    /// The parameter values at `u` (the unit box, clamped to it), each rounded to 4
    /// decimals (the precision routes files write).
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        self.params.iter().zip(u).map(|(p, x)| round4(p.lo + x.clamp(0.0, 1.0) * (p.hi - p.lo))).collect()
    }

    /// The start values.
    pub fn start_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.start).collect()
    }

    /// `start` with every fitted parameter's distribution centred at `values` (name
    /// unchanged).
    pub fn apply(&self, start: &Domain, values: &[f64]) -> Domain {
        let mut d = start.clone();
        for (p, &v) in self.params.iter().zip(values) {
            let sumo = DRIVER_PARAMS.iter().find(|q| q.name == p.name).expect("fittable");
            let nd = recentred(d.drivers.params.get(&p.name), v, sumo.min, sumo.max);
            d.drivers.params.insert(p.name.clone(), nd);
        }
        d
    }
}

pub fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fittable_ranges_lie_in_sumo_ranges_and_hold_the_defaults() {
        for p in FITTABLE {
            let s = DRIVER_PARAMS.iter().find(|q| q.name == p.name).unwrap_or_else(|| panic!("{} is no driver parameter", p.name));
            assert!(s.min <= p.lo && p.lo < p.hi && p.hi <= s.max, "{}", p.name);
            assert!((p.lo..=p.hi).contains(&p.sumo_default), "{}", p.name);
        }
    }

    #[test]
    fn recentring_keeps_the_spread() {
        assert_eq!(recentred(Some(&Dist::Uniform { uniform: [1.0, 1.6] }), 2.0, 0.1, 5.0), Dist::Uniform { uniform: [1.7, 2.3] });
        assert_eq!(recentred(Some(&Dist::Uniform { uniform: [0.3, 0.6] }), 0.1, 0.0, 1.0), Dist::Uniform { uniform: [0.0, 0.25] });
        assert_eq!(recentred(Some(&Dist::Normal { normal: [1.0, 0.08] }), 0.7, 0.3, 2.0), Dist::Normal { normal: [0.7, 0.08] });
        assert_eq!(recentred(None, 0.7, 0.3, 2.0), Dist::Fixed(0.7));
        assert_eq!("speedFactor=0.5:1.2".parse::<RangeArg>().unwrap(), RangeArg { name: "speedFactor".into(), lo: 0.5, hi: 1.2 });
        assert!("speedFactor=0.5".parse::<RangeArg>().is_err());
    }
}
