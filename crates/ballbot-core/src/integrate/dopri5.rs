//! Adaptive Dormand–Prince 5(4) with dense output.
//!
//! Coefficients, error norm, initial step and step-size controller follow
//! Hairer's DOPRI5 as implemented by scipy's `RK45`, so step counts are
//! comparable. The seventh stage of an accepted step is the first stage of the
//! next (FSAL), so a step costs six derivative evaluations.

use super::{all_finite, axpy, lincomb, IntegrationError};
use crate::array::from_fn;
use crate::{Dynamics, Real};

// Butcher tableau, stages numbered 1 to 7 as in Hairer, Norsett & Wanner,
// Table II.5.2. Stage 2 has zero weight in the solution, the error estimate
// and the dense output, so `B`, `E` and `P` skip it.
const C: [f64; 5] = [1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0];
const A2: [f64; 1] = [1.0 / 5.0];
const A3: [f64; 2] = [3.0 / 40.0, 9.0 / 40.0];
const A4: [f64; 3] = [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0];
const A5: [f64; 4] = [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0];
const A6: [f64; 5] = [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0];
/// Fifth-order weights of stages 1, 3, 4, 5, 6 (the step taken).
const B: [f64; 5] = [35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0];
/// Fifth- minus fourth-order weights of stages 1, 3, 4, 5, 6, 7.
const E: [f64; 6] =
    [-71.0 / 57600.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0, -22.0 / 525.0, 1.0 / 40.0];
/// Continuous extension of order 4: stage `j` of 1, 3, 4, 5, 6, 7 weighs
/// `sum_m P[j][m] theta^(m+1)` at `theta = (t - t_old) / h`.
const P: [[f64; 4]; 6] = [
    [1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0, -12715105075.0 / 11282082432.0],
    [0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0, 87487479700.0 / 32700410799.0],
    [0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0, -10690763975.0 / 1880347072.0],
    [0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0, 701980252875.0 / 199316789632.0],
    [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0, -1453857185.0 / 822651844.0],
    [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0],
];

/// Tolerances and step-size control of [`Dopri5`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dopri5Options<T> {
    /// Relative tolerance, at least `100 * T::epsilon()` (scipy's floor:
    /// 2.2e-14 for f64, 1.2e-5 for f32), which the precision can meet.
    pub rtol: T,
    /// Absolute tolerance (state units), > 0.
    pub atol: T,
    /// First step size (s); 0 selects it automatically (Hairer's algorithm).
    pub h0: T,
    /// Largest step size (s); may be infinite.
    pub max_step: T,
    /// Step attempts (accepted and rejected) allowed per [`Dopri5::advance`].
    pub max_steps: usize,
    /// Safety factor on the optimal step size, in (0, 1].
    pub safety: T,
    /// Smallest step-size factor after a rejection, in (0, 1).
    pub min_factor: T,
    /// Largest step-size factor after an acceptance, > 1.
    pub max_factor: T,
}

impl<T: Real> Default for Dopri5Options<T> {
    /// `rtol = 1e-6`, `atol = 1e-9`, automatic first step, unlimited step size,
    /// 100 000 steps, and scipy's controller constants (0.9, 0.2, 10).
    fn default() -> Self {
        Self {
            rtol: T::lit(1e-6),
            atol: T::lit(1e-9),
            h0: T::zero(),
            max_step: T::lit(f64::INFINITY),
            max_steps: 100_000,
            safety: T::lit(0.9),
            min_factor: T::lit(0.2),
            max_factor: T::lit(10.0),
        }
    }
}

impl<T: Real> Dopri5Options<T> {
    /// Integrates from `x0` at `t0` to `t_end` (s) with input `u`; returns the
    /// final state and the work done.
    pub fn integrate<D, const N: usize, const M: usize>(
        &self,
        sys: &D,
        t0: T,
        x0: &[T; N],
        u: &[T; M],
        t_end: T,
    ) -> Result<([T; N], Stats), IntegrationError>
    where
        D: Dynamics<T, N, M> + ?Sized,
    {
        let mut s = Dopri5::new(*self, t0, x0)?;
        s.advance(sys, u, &[t_end], |_, _| {})?;
        Ok((s.x, s.stats))
    }

    /// Checks every option; the error names the first out of range.
    pub fn validate(&self) -> Result<(), IntegrationError> {
        let (one, zero) = (T::one(), T::zero());
        let fin_pos = |v: T| v > zero && v.is_finite();
        let checks = [
            (
                self.rtol >= T::lit(100.0) * T::epsilon() && self.rtol.is_finite(),
                "rtol must be finite and at least 100 epsilon of the scalar type (2.2e-14 for f64, \
                 1.2e-5 for f32): a tighter tolerance cannot be met",
            ),
            (fin_pos(self.atol), "atol must be positive and finite"),
            (self.h0 >= zero && self.h0.is_finite(), "h0 must be finite and >= 0 (0 = automatic)"),
            (self.max_step > zero, "max_step must be positive"),
            (self.max_steps > 0, "max_steps must be at least 1"),
            (self.safety > zero && self.safety <= one, "safety must be in (0, 1]"),
            (self.min_factor > zero && self.min_factor < one, "min_factor must be in (0, 1)"),
            (self.max_factor > one && self.max_factor.is_finite(), "max_factor must be finite and > 1"),
        ];
        match checks.iter().find(|(ok, _)| !ok) {
            Some(&(_, what)) => Err(IntegrationError::InvalidOptions(what)),
            None => Ok(()),
        }
    }
}

/// Work counters, cumulative over a stepper's life.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected step attempts.
    pub rejected: usize,
    /// Derivative evaluations.
    pub evaluations: usize,
}

/// The interval (s) covered by an accepted step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo<T> {
    /// Start of the step (s).
    pub t_old: T,
    /// End of the step, the stepper's new time (s).
    pub t: T,
}

/// A Dormand–Prince 5(4) stepper for `N` states and `M` inputs.
///
/// The input may change between steps; the first stage is then re-evaluated
/// instead of reused.
#[derive(Clone, Debug)]
pub struct Dopri5<T, const N: usize, const M: usize> {
    opts: Dopri5Options<T>,
    t: T,
    x: [T; N],
    /// Next step size to try (s) before `growth`; 0 until chosen.
    h: T,
    /// Error norm of the last accepted step and whether a rejection came
    /// before it: the controller's factor on `h`, applied when the next step
    /// starts, so that a stepper never stepped again (the closed loop's, at
    /// the end of every sample) does not pay for its `powf`.
    growth: Option<(T, bool)>,
    t_old: T,
    x_old: [T; N],
    /// Stages 1, 3, 4, 5, 6, 7 of the last accepted step; `k[5] = f(t, x, u)`.
    k: [[T; N]; 6],
    /// The input `k` was evaluated with; `None` before the first step.
    u: Option<[T; M]>,
    stats: Stats,
}

impl<T: Real, const N: usize, const M: usize> Dopri5<T, N, M> {
    /// A stepper at state `x0` and time `t0` (s).
    pub fn new(opts: Dopri5Options<T>, t0: T, x0: &[T; N]) -> Result<Self, IntegrationError> {
        opts.validate()?;
        if !t0.is_finite() {
            return Err(IntegrationError::InvalidOptions("t0 must be finite"));
        }
        if !all_finite(x0) {
            return Err(IntegrationError::NonFinite { t: t0.to_f64() });
        }
        Ok(Self::new_checked(opts, t0, x0))
    }

    /// [`Dopri5::new`] for options, time and state its caller has already
    /// checked as `new` does (the closed loop's restart at every sample).
    pub(crate) fn new_checked(opts: Dopri5Options<T>, t0: T, x0: &[T; N]) -> Self {
        Self {
            opts,
            t: t0,
            x: *x0,
            h: opts.h0,
            growth: None,
            t_old: t0,
            x_old: *x0,
            k: [[T::zero(); N]; 6],
            u: None,
            stats: Stats::default(),
        }
    }

    /// Current time (s).
    pub fn t(&self) -> T {
        self.t
    }

    /// Current state.
    pub fn x(&self) -> &[T; N] {
        &self.x
    }

    /// Work done so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Takes one accepted step, ending no later than `t_limit` (s), with input
    /// `u` held constant. On error the state is left at the last accepted step.
    pub fn step<D>(&mut self, sys: &D, u: &[T; M], t_limit: T) -> Result<StepInfo<T>, IntegrationError>
    where
        D: Dynamics<T, N, M> + ?Sized,
    {
        let (t, x, o) = (self.t, self.x, self.opts);
        if !(t_limit > t && t_limit.is_finite()) {
            return Err(IntegrationError::InvalidOptions(
                "t_limit must be finite and after the current time",
            ));
        }
        let k1 = match &self.u {
            Some(v) if v == u => self.k[5],
            _ => self.eval(sys, t, &x, u),
        };
        if !all_finite(&k1) {
            return Err(IntegrationError::NonFinite { t: t.to_f64() });
        }
        if let Some((err, rejected)) = self.growth.take() {
            let grow = o.max_factor.min(o.safety * err.powf(T::lit(-0.2)));
            self.h *= if rejected { grow.min(T::one()) } else { grow };
        }
        if self.h == T::zero() {
            self.h = self.initial_step(sys, u, &k1, t_limit);
        }
        let min_step = T::lit(10.0) * T::epsilon() * t.abs();
        let mut h = self.h.min(o.max_step).max(min_step);
        let (mut rejected, mut non_finite) = (false, false);
        loop {
            if !(h > T::zero() && h >= min_step) {
                return Err(if non_finite {
                    IntegrationError::NonFinite { t: t.to_f64() }
                } else {
                    IntegrationError::StepTooSmall { t: t.to_f64(), h: h.to_f64() }
                });
            }
            let t_new = (t + h).min(t_limit);
            h = t_new - t;
            let c = |stage: usize| t + T::lit(C[stage]) * h;
            let f = |t, x: &[T; N]| sys.derivative(t, x, u);
            let k2 = f(c(0), &lincomb(&x, h, [&k1], lit(&A2)));
            let k3 = f(c(1), &lincomb(&x, h, [&k1, &k2], lit(&A3)));
            let k4 = f(c(2), &lincomb(&x, h, [&k1, &k2, &k3], lit(&A4)));
            let k5 = f(c(3), &lincomb(&x, h, [&k1, &k2, &k3, &k4], lit(&A5)));
            let k6 = f(c(4), &lincomb(&x, h, [&k1, &k2, &k3, &k4, &k5], lit(&A6)));
            let x_new = lincomb(&x, h, [&k1, &k3, &k4, &k5, &k6], lit(&B));
            let k7 = f(t_new, &x_new);
            self.stats.evaluations += 6;

            let k = [k1, k3, k4, k5, k6, k7];
            let e = lincomb(&[T::zero(); N], h, k.each_ref(), lit(&E));
            let err = rms(N, |i| e[i] / (o.atol + o.rtol * x[i].abs().max(x_new[i].abs())));
            non_finite = !(all_finite(&x_new) && err.is_finite());
            if err < T::one() && !non_finite {
                self.h = h;
                self.growth = Some((err, rejected));
                self.t_old = t;
                self.x_old = x;
                self.t = t_new;
                self.x = x_new;
                self.k = k;
                self.u = Some(*u);
                self.stats.accepted += 1;
                return Ok(StepInfo { t_old: t, t: t_new });
            }
            h *= o.min_factor.max(o.safety * err.powf(T::lit(-0.2)));
            rejected = true;
            self.stats.rejected += 1;
        }
    }

    /// The state at `t` (s) inside the last accepted step, from the
    /// fourth-order continuous extension; exactly [`Dopri5::x`] at its end.
    /// Outside `[t_old, t]` this extrapolates; before the first step only the
    /// current time is meaningful.
    pub fn dense(&self, t: T) -> [T; N] {
        if t == self.t {
            return self.x;
        }
        let h = self.t - self.t_old;
        let th = (t - self.t_old) / h;
        let w: [T; 6] = from_fn(|j| {
            let p = |m: usize| T::lit(P[j][m]);
            th * (p(0) + th * (p(1) + th * (p(2) + th * p(3))))
        });
        lincomb(&self.x_old, h, self.k.each_ref(), |j| w[j])
    }

    /// Integrates to the last of `times` (s; non-decreasing, none before
    /// [`Dopri5::t`]) with input `u`, calling `out(t_i, &x(t_i))` once per
    /// entry, in order, from dense output. Steps are not shortened to hit
    /// output times. At most `max_steps` step attempts per call.
    pub fn advance<D, F>(&mut self, sys: &D, u: &[T; M], times: &[T], out: F) -> Result<(), IntegrationError>
    where
        D: Dynamics<T, N, M> + ?Sized,
        F: FnMut(T, &[T; N]),
    {
        self.advance_or_stop(sys, u, times, out, || false).map(|_| ())
    }

    /// [`Dopri5::advance`], calling `stop` before every step: `Ok(false)` if
    /// it returned true (the stepper is left at its last accepted step),
    /// `Ok(true)` once at the last time.
    pub fn advance_or_stop<D, F, S>(
        &mut self,
        sys: &D,
        u: &[T; M],
        times: &[T],
        mut out: F,
        mut stop: S,
    ) -> Result<bool, IntegrationError>
    where
        D: Dynamics<T, N, M> + ?Sized,
        F: FnMut(T, &[T; N]),
        S: FnMut() -> bool,
    {
        let (Some(&first), Some(&t_end)) = (times.first(), times.last()) else {
            return Ok(true);
        };
        if !(first >= self.t && t_end.is_finite() && times.windows(2).all(|w| w[0] <= w[1])) {
            return Err(IntegrationError::InvalidOptions(
                "t_end / output times must be finite, non-decreasing and not before t",
            ));
        }
        let attempts = |s: &Stats| s.accepted + s.rejected;
        let start = attempts(&self.stats);
        let mut pending = times.iter().copied().peekable();
        loop {
            while let Some(ti) = pending.next_if(|&ti| ti <= self.t) {
                out(ti, &self.dense(ti));
            }
            if pending.peek().is_none() {
                return Ok(true);
            }
            let steps = attempts(&self.stats) - start;
            if steps >= self.opts.max_steps {
                return Err(IntegrationError::MaxSteps { t: self.t.to_f64(), steps });
            }
            if stop() {
                return Ok(false);
            }
            self.step(sys, u, t_end)?;
        }
    }

    /// `f(t, x, u)`, counted.
    fn eval<D>(&mut self, sys: &D, t: T, x: &[T; N], u: &[T; M]) -> [T; N]
    where
        D: Dynamics<T, N, M> + ?Sized,
    {
        self.stats.evaluations += 1;
        sys.derivative(t, x, u)
    }

    /// Hairer's initial step (scipy's `select_initial_step`, error order 4),
    /// given `f0 = f(t, x, u)`; one extra evaluation.
    fn initial_step<D>(&mut self, sys: &D, u: &[T; M], f0: &[T; N], t_limit: T) -> T
    where
        D: Dynamics<T, N, M> + ?Sized,
    {
        let (o, t0, x0) = (self.opts, self.t, self.x);
        let interval = t_limit - t0;
        let scale: [T; N] = from_fn(|i| o.atol + x0[i].abs() * o.rtol);
        let d0 = rms(N, |i| x0[i] / scale[i]);
        let d1 = rms(N, |i| f0[i] / scale[i]);
        let small = T::lit(1e-5);
        let h0 = if d0 < small || d1 < small { T::lit(1e-6) } else { T::lit(0.01) * d0 / d1 }.min(interval);
        let x1 = axpy(&x0, h0, f0);
        let f1 = self.eval(sys, t0 + h0, &x1, u);
        let d2 = rms(N, |i| (f1[i] - f0[i]) / scale[i]) / h0;
        let tiny = T::lit(1e-15);
        let cap = (T::lit(100.0) * h0).min(interval).min(o.max_step);
        if d1 <= tiny && d2 <= tiny {
            cap.min(T::lit(1e-6).max(h0 * T::lit(1e-3)))
        } else {
            fifth_root_capped(T::lit(0.01) / d1.max(d2), cap)
        }
    }
}

/// `cap.min(q.powf(0.2))` for a step size `cap > 0` (s), bit for bit, without
/// the `powf` when `q` exceeds `cap^5` twice over: the root then exceeds
/// `cap` by `2^(1/5)`, far beyond the rounding of `powf` and of `cap^5`
/// (three products). Below `cap = epsilon`, where `cap^5` could lose bits to
/// underflow in `f32`, the root is always taken; an overflowing `cap^5` is
/// infinite and takes it too.
#[inline(always)]
fn fifth_root_capped<T: Real>(q: T, cap: T) -> T {
    let square = cap * cap;
    if cap >= T::epsilon() && q > T::lit(2.0) * (square * square * cap) {
        cap
    } else {
        cap.min(q.powf(T::lit(0.2)))
    }
}

/// The coefficients `c` as a function of their index, each rounded to `T`.
#[inline(always)]
fn lit<T: Real, const S: usize>(c: &[f64; S]) -> impl Fn(usize) -> T + '_ {
    move |j| T::lit(c[j])
}

/// Root mean square of `v(0), ..., v(n - 1)`: `|v|_2 / sqrt(n)`.
#[inline(always)]
fn rms<T: Real>(n: usize, v: impl Fn(usize) -> T) -> T {
    (0..n).map(v).fold(T::zero(), |s, vi| s + vi * vi).sqrt() / T::lit(n as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::fifth_root_capped;
    use crate::Real;

    /// The capped root equals the plain one bit for bit, on a grid of caps
    /// and, for each, roots on both sides of the skip threshold `2 cap^5`
    /// (within a few ulp, where a threshold without margin would differ),
    /// near `cap^5` itself, and far away; plus NaN and infinite `q`.
    fn capped_root_matches<T: Real>(next_up: impl Fn(T) -> T) {
        let (mut skipped, mut rooted) = (0, 0);
        for i in 0..4_000 {
            // 1e-8 to 1e8 s: below epsilon, and past where cap^5 overflows f32.
            let cap = T::lit(libm::pow(10.0, f64::from(i) * 4e-3 - 8.0));
            let c5 = cap * cap * cap * cap * cap;
            let mut qs = [T::lit(0.0); 10];
            let (mut below, mut at) = (T::lit(2.0) * c5, c5);
            for k in 0..4 {
                qs[k] = below;
                qs[4 + k] = at;
                below = next_up(below);
                at = next_up(at);
            }
            qs[8] = c5 * T::lit(1e6);
            qs[9] = c5 * T::lit(1e-6);
            for q in qs.into_iter().chain([T::lit(f64::NAN), T::lit(f64::INFINITY)]) {
                let want = cap.min(q.powf(T::lit(0.2)));
                let got = fifth_root_capped(q, cap);
                assert!(
                    got == want,
                    "cap {:e}, q {:e}: {:e} vs {:e}",
                    cap.to_f64(),
                    q.to_f64(),
                    got.to_f64(),
                    want.to_f64()
                );
                if q > T::lit(2.0) * c5 {
                    skipped += 1;
                } else {
                    rooted += 1;
                }
            }
        }
        assert!(skipped > 10_000 && rooted > 10_000, "{skipped} skipped, {rooted} rooted");
    }

    #[test]
    fn capped_fifth_root_is_the_plain_one_in_f64() {
        capped_root_matches(|x: f64| f64::from_bits(x.to_bits() + 1));
    }

    #[test]
    fn capped_fifth_root_is_the_plain_one_in_f32() {
        capped_root_matches(|x: f32| f32::from_bits(x.to_bits() + 1));
    }
}
