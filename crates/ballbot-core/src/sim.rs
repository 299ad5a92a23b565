//! Closed-loop simulation: a plant integrated between the samples of a
//! controller that runs at a fixed rate (zero-order hold).

use core::cmp::Ordering;
use core::fmt;

use crate::control::Controller;
use crate::integrate::{rk4_step, Dopri5, Dopri5Options, IntegrationError};
use crate::real::Real;
use crate::system::Dynamics;

/// A model with a body that can fall over.
pub trait BodyTilt<T: Real, const N: usize> {
    /// The angle between the body's axis and the vertical (rad, >= 0).
    fn tilt(&self, x: &[T; N]) -> T;
}

/// How the plant is integrated over one control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlantIntegrator<T> {
    /// `substeps` classic RK4 steps per control period.
    Rk4 {
        /// Steps per control period, at least 1.
        substeps: usize,
    },
    /// Adaptive Dormand-Prince 5(4), restarted at every sample.
    Dopri5(Dopri5Options<T>),
}

/// Settings of a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedLoop<T, const M: usize> {
    /// Controller sample period (s).
    pub control_period: T,
    /// Plant integration between samples.
    pub integrator: PlantIntegrator<T>,
    /// Largest magnitude of each input (N m for the ballbot's wheels);
    /// commands beyond it are clipped. Infinite for none.
    pub input_limit: [T; M],
    /// Tilt beyond which the robot counts as fallen (rad); infinite to never stop.
    pub max_tilt: T,
    /// Simulated time (s).
    pub duration: T,
}

impl<T: Real, const M: usize> ClosedLoop<T, M> {
    /// 1 kHz control, 1 RK4 substep, no input limit, stop past 60 degrees.
    pub fn new(duration: T) -> Self {
        Self {
            control_period: T::lit(1e-3),
            integrator: PlantIntegrator::Rk4 { substeps: 1 },
            input_limit: [T::lit(f64::INFINITY); M],
            max_tilt: T::lit(60f64.to_radians()),
            duration,
        }
    }

    fn validate(&self) -> Result<(), &'static str> {
        let zero = T::zero();
        let positive = |v: T| matches!(v.partial_cmp(&zero), Some(Ordering::Greater));
        let not_negative = |v: T| matches!(v.partial_cmp(&zero), Some(Ordering::Greater | Ordering::Equal));
        if !positive(self.control_period) || !self.control_period.is_finite() {
            return Err("control_period must be positive and finite");
        }
        if !not_negative(self.duration) || !self.duration.is_finite() {
            return Err("duration must be finite and not negative");
        }
        if !self.input_limit.iter().all(|l| not_negative(*l)) {
            return Err("input limits must not be negative or NaN");
        }
        if !positive(self.max_tilt) {
            return Err("max_tilt must be positive");
        }
        if let PlantIntegrator::Rk4 { substeps: 0 } = self.integrator {
            return Err("RK4 needs at least one substep per control period");
        }
        Ok(())
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome<T> {
    /// The full duration was simulated.
    Completed,
    /// The tilt passed `max_tilt` at time `t` (s).
    Fell {
        /// Time (s).
        t: T,
        /// Tilt at that sample (rad).
        tilt: T,
    },
    /// The state or the command stopped being finite at time `t` (s).
    NonFinite {
        /// Time (s).
        t: T,
    },
    /// The plant integrator failed in the period starting at `t` (s).
    IntegrationFailed {
        /// Time (s).
        t: T,
        /// What the integrator reported.
        error: IntegrationError,
    },
    /// The settings were rejected before the run.
    InvalidSettings(&'static str),
}

impl<T: Real> Outcome<T> {
    /// True for a run that simulated its whole duration.
    pub fn is_completed(&self) -> bool {
        matches!(self, Self::Completed)
    }
}

impl<T: Real> fmt::Display for Outcome<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Completed => write!(f, "completed"),
            Self::Fell { t, tilt } => {
                write!(f, "fell at t = {:.3} s (tilt {:.1} deg)", t.to_f64(), tilt.to_f64().to_degrees())
            }
            Self::NonFinite { t } => write!(f, "state became non-finite at t = {:.3} s", t.to_f64()),
            Self::IntegrationFailed { t, error } => {
                write!(f, "integration failed after t = {:.3} s: {error}", t.to_f64())
            }
            Self::InvalidSettings(why) => write!(f, "invalid simulation settings: {why}"),
        }
    }
}

/// What happened at one control sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<T, const N: usize, const M: usize> {
    /// Sample time (s).
    pub t: T,
    /// Measured state at `t`.
    pub x: [T; N],
    /// The controller's command.
    pub command: [T; M],
    /// The input applied over the next period (the command, clipped).
    pub applied: [T; M],
    /// Which inputs were clipped.
    pub saturated: [bool; M],
}

/// A closed-loop run in progress: advance it one control period at a time,
/// or run it to the end.
#[derive(Clone, Copy, Debug)]
pub struct Simulation<T, const N: usize, const M: usize> {
    settings: ClosedLoop<T, M>,
    samples: usize,
    total: usize,
    x: [T; N],
}

impl<T: Real, const N: usize, const M: usize> Simulation<T, N, M> {
    /// A run from `x0` at t = 0; errors name the bad setting.
    pub fn new(settings: ClosedLoop<T, M>, x0: [T; N]) -> Result<Self, &'static str> {
        settings.validate()?;
        // The sample count is fixed up front: time is `k * period`, never accumulated.
        let total = libm::ceil(settings.duration.to_f64() / settings.control_period.to_f64() - 1e-9) as usize;
        Ok(Self { settings, samples: 0, total, x: x0 })
    }

    /// Time of the next sample (s).
    pub fn t(&self) -> T {
        T::lit(self.samples as f64) * self.settings.control_period
    }

    /// The current state.
    pub fn state(&self) -> &[T; N] {
        &self.x
    }

    /// The current state, to apply an impulse (a jump in velocity) between
    /// samples.
    pub fn state_mut(&mut self) -> &mut [T; N] {
        &mut self.x
    }

    /// Samples the controller, then integrates the plant over one period.
    /// `Err` is how the run ended (including [`Outcome::Completed`]).
    pub fn step<P, C>(&mut self, plant: &P, controller: &mut C) -> Result<Sample<T, N, M>, Outcome<T>>
    where
        P: Dynamics<T, N, M> + BodyTilt<T, N>,
        C: Controller<T, N, M> + ?Sized,
    {
        let t = self.t();
        if !self.x.iter().all(|v| v.is_finite()) {
            return Err(Outcome::NonFinite { t });
        }
        let tilt = plant.tilt(&self.x);
        if tilt > self.settings.max_tilt {
            return Err(Outcome::Fell { t, tilt });
        }
        if self.samples >= self.total {
            return Err(Outcome::Completed);
        }
        let dt = self.settings.control_period;
        let command = controller.update(t, dt, &self.x);
        if !command.iter().all(|v| v.is_finite()) {
            return Err(Outcome::NonFinite { t });
        }
        let mut applied = command;
        let mut saturated = [false; M];
        for ((u, s), limit) in applied.iter_mut().zip(&mut saturated).zip(&self.settings.input_limit) {
            *s = u.abs() > *limit;
            *u = u.max(-*limit).min(*limit);
        }
        let sample = Sample { t, x: self.x, command, applied, saturated };
        let t_next = T::lit((self.samples + 1) as f64) * dt;
        self.x = match self.settings.integrator {
            PlantIntegrator::Rk4 { substeps } => {
                let h = dt / T::lit(substeps as f64);
                let mut x = self.x;
                for i in 0..substeps {
                    x = rk4_step(plant, t + T::lit(i as f64) * h, &x, &applied, h);
                }
                x
            }
            PlantIntegrator::Dopri5(opts) => {
                let mut stepper =
                    Dopri5::new(opts, t, &self.x).map_err(|error| Outcome::IntegrationFailed { t, error })?;
                stepper
                    .advance(plant, &applied, &[t_next], |_, _| {})
                    .map_err(|error| Outcome::IntegrationFailed { t, error })?;
                *stepper.x()
            }
        };
        self.samples += 1;
        Ok(sample)
    }

    /// Runs to the end, calling `observe` at every sample; returns how the
    /// run ended and the final state.
    pub fn run<P, C, F>(&mut self, plant: &P, controller: &mut C, mut observe: F) -> Outcome<T>
    where
        P: Dynamics<T, N, M> + BodyTilt<T, N>,
        C: Controller<T, N, M> + ?Sized,
        F: FnMut(&Sample<T, N, M>),
    {
        loop {
            match self.step(plant, controller) {
                Ok(sample) => observe(&sample),
                Err(outcome) => return outcome,
            }
        }
    }
}

/// Runs `plant` under `controller` from `x0` with `settings`; returns the
/// outcome and the final state.
pub fn simulate<T, P, C, F, const N: usize, const M: usize>(
    plant: &P,
    controller: &mut C,
    settings: ClosedLoop<T, M>,
    x0: [T; N],
    observe: F,
) -> (Outcome<T>, [T; N])
where
    T: Real,
    P: Dynamics<T, N, M> + BodyTilt<T, N>,
    C: Controller<T, N, M> + ?Sized,
    F: FnMut(&Sample<T, N, M>),
{
    match Simulation::new(settings, x0) {
        Ok(mut sim) => {
            let outcome = sim.run(plant, controller, observe);
            (outcome, *sim.state())
        }
        Err(why) => (Outcome::InvalidSettings(why), x0),
    }
}
