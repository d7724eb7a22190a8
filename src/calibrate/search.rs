//! The search: argmin's particle swarm over the unit box of the fitted parameters
//! (each parameter scaled to its range), seeded, each generation of particles
//! evaluated together ([`Evaluator::batch`], so the twins of a generation simulate in
//! parallel). The number of evaluations is fixed before it starts: the start point,
//! then `particles * (iterations + 1)`.
use super::evaluate::{Evaluator, Event};
use super::CalibrateError;
use argmin::core::{CostFunction, Error, Executor, SendAlias, SyncAlias};
use argmin::solver::particleswarm::ParticleSwarm;
use rand::SeedableRng;
use std::cell::RefCell;

/// How a budget is spent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// Particles per generation (0: the budget holds only the start point).
    pub particles: usize,
    /// Generations after the first.
    pub iterations: usize,
}

impl Plan {
    /// Evaluations it makes, the start point included.
    pub fn evaluations(&self) -> usize {
        if self.particles == 0 { 1 } else { 1 + self.particles * (self.iterations + 1) }
    }
}

/// The plan for `budget` evaluations (at least 1) in `dims` dimensions: `particles`
/// (default `4 + dims`) per generation, as many whole generations as the budget holds
/// after the start point; fewer particles when it holds less than one generation.
pub fn plan(budget: usize, dims: usize, particles: Option<usize>) -> Plan {
    let rest = budget.saturating_sub(1);
    let p = particles.unwrap_or(4 + dims).min(rest);
    if p == 0 {
        return Plan { particles: 0, iterations: 0 };
    }
    Plan { particles: p, iterations: rest / p - 1 }
}

struct Swarm<'e, 't, 'f, 'r> {
    ev: RefCell<&'e mut Evaluator<'t>>,
    on: RefCell<&'f mut dyn FnMut(Event)>,
    /// The evaluator's error, kept typed (argmin carries only a message).
    err: &'r RefCell<Option<CalibrateError>>,
}

impl CostFunction for Swarm<'_, '_, '_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Vec<f64>) -> Result<f64, Error> {
        Ok(self.bulk_cost(std::slice::from_ref(p))?[0])
    }

    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, Error>
    where
        P: std::borrow::Borrow<Self::Param> + SyncAlias,
        Self::Output: SendAlias,
        Self: SyncAlias,
    {
        let mut ev = self.ev.borrow_mut();
        let points: Vec<Vec<f64>> = params.iter().map(|p| ev.space.values(p.borrow())).collect();
        let mut on = self.on.borrow_mut();
        match ev.batch(&points, &mut **on) {
            Ok(v) => Ok(v),
            Err(e) => {
                *self.err.borrow_mut() = Some(e);
                Err(Error::msg("an evaluation failed"))
            }
        }
    }
}

/// Runs the swarm of `plan` with `seed` (the start point is evaluated before, by the
/// caller).
pub fn run(ev: &mut Evaluator, plan: Plan, seed: u64, on: &mut dyn FnMut(Event)) -> Result<(), CalibrateError> {
    if plan.particles == 0 {
        return Ok(());
    }
    let d = ev.space.dims();
    let rng = rand::rngs::StdRng::seed_from_u64(crate::util::derive_seed(seed, "calibrate-swarm"));
    let solver = ParticleSwarm::new((vec![0.0; d], vec![1.0; d]), plan.particles).with_rng_generator(rng);
    let err = RefCell::new(None);
    let swarm = Swarm { ev: RefCell::new(ev), on: RefCell::new(on), err: &err };
    let r = Executor::new(swarm, solver).configure(|s| s.max_iters(plan.iterations as u64)).run();
    if let Some(e) = err.borrow_mut().take() {
        return Err(e);
    }
    r.map(|_| ()).map_err(|e| CalibrateError::Simulation(format!("the particle swarm: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_spend_at_most_the_budget() {
        assert_eq!(plan(1, 3, None), Plan { particles: 0, iterations: 0 });
        assert_eq!(plan(1, 3, None).evaluations(), 1);
        assert_eq!(plan(19, 2, None), Plan { particles: 6, iterations: 2 });
        assert_eq!(plan(19, 2, None).evaluations(), 19);
        assert_eq!(plan(4, 2, None), Plan { particles: 3, iterations: 0 });
        for b in 1..80 {
            for dims in 1..12 {
                let p = plan(b, dims, None);
                assert!(p.evaluations() <= b && (b < 2 || p.evaluations() + p.particles > b), "{b} {dims} {p:?}");
            }
        }
    }
}
