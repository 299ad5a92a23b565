//! Convergence order, tolerance, dense output, error handling and determinism
//! of the RK4 and Dopri5 integrators.

use ballbot_core::integrate::{rk4_step, Dopri5, Dopri5Options, IntegrationError, Rk4, Stats};
use ballbot_core::{Dynamics, Real};
use serde::Deserialize;

/// `y' = -2 t y^2`, `y(0) = 1`; exact solution `1 / (1 + t^2)`.
struct Riccati;
impl<T: Real> Dynamics<T, 1, 0> for Riccati {
    fn derivative(&self, t: T, x: &[T; 1], _: &[T; 0]) -> [T; 1] {
        [T::lit(-2.0) * t * x[0] * x[0]]
    }
}
fn riccati_exact(t: f64) -> f64 {
    1.0 / (1.0 + t * t)
}

/// `x' = [x2, -x1]` from `[1, 0]`; exact solution `[cos t, -sin t]`.
struct Harmonic;
impl<T: Real> Dynamics<T, 2, 0> for Harmonic {
    fn derivative(&self, _: T, x: &[T; 2], _: &[T; 0]) -> [T; 2] {
        [x[1], -x[0]]
    }
}
fn harmonic_exact(t: f64) -> [f64; 2] {
    [t.cos(), -t.sin()]
}

/// Restricted three-body problem (Hairer, Norsett & Wanner, eq. II.0.1).
struct Arenstorf;
const MU: f64 = 0.012277471;
/// `v2(0) = -2.00158510637908252240537862224`, rounded to `f64`.
const ARENSTORF_X0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_4];
const ARENSTORF_PERIOD: f64 = 17.065_216_560_157_962_558_891_720_624_9;
impl Dynamics<f64, 4, 0> for Arenstorf {
    fn derivative(&self, _: f64, x: &[f64; 4], _: &[f64; 0]) -> [f64; 4] {
        let [y1, y2, v1, v2] = *x;
        let mu_ = 1.0 - MU;
        let d1 = ((y1 + MU).powi(2) + y2 * y2).powf(1.5);
        let d2 = ((y1 - mu_).powi(2) + y2 * y2).powf(1.5);
        [
            v1,
            v2,
            y1 + 2.0 * v2 - mu_ * (y1 + MU) / d1 - MU * (y1 - mu_) / d2,
            y2 - 2.0 * v1 - mu_ * y2 / d1 - MU * y2 / d2,
        ]
    }
}

/// `x' = x^2` from 1: blows up at t = 1.
struct Blowup;
impl Dynamics<f64, 1, 0> for Blowup {
    fn derivative(&self, _: f64, x: &[f64; 1], _: &[f64; 0]) -> [f64; 1] {
        [x[0] * x[0]]
    }
}

/// Returns NaN for `t > t_bad`, 1 before.
struct NanAfter(f64);
impl Dynamics<f64, 1, 0> for NanAfter {
    fn derivative(&self, t: f64, _: &[f64; 1], _: &[f64; 0]) -> [f64; 1] {
        [if t > self.0 { f64::NAN } else { 1.0 }]
    }
}

/// `x' = u`.
struct Integrator;
impl Dynamics<f64, 1, 1> for Integrator {
    fn derivative(&self, _: f64, _: &[f64; 1], u: &[f64; 1]) -> [f64; 1] {
        *u
    }
}

/// Options that never reject and take steps of exactly `h` (s), so the
/// fifth-order solution is seen with a fixed step.
fn fixed_step(h: f64) -> Dopri5Options<f64> {
    Dopri5Options { rtol: 1e10, atol: 1e10, h0: h, max_step: h, ..Default::default() }
}

fn tol(t: f64) -> Dopri5Options<f64> {
    Dopri5Options { rtol: t, atol: t, ..Default::default() }
}

fn max_abs_diff<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Observed order from the errors at step `h` and `h / 2`.
fn order(e_h: f64, e_h2: f64) -> f64 {
    (e_h / e_h2).log2()
}

/// Harmonic-oscillator error at t = 2 s.
fn harmonic_error(x: &[f64; 2]) -> f64 {
    max_abs_diff(x, &harmonic_exact(2.0))
}

#[test]
fn rk4_converges_at_order_4() {
    let rk4 = |dt: f64| Rk4 { dt };
    let riccati = |dt| {
        let x = rk4(dt).integrate(&Riccati, 0.0, &[1.0], &[], 2.0).unwrap();
        (x[0] - riccati_exact(2.0)).abs()
    };
    let harmonic = |dt| harmonic_error(&rk4(dt).integrate(&Harmonic, 0.0, &[1.0, 0.0], &[], 2.0).unwrap());
    for p in [order(riccati(0.1), riccati(0.05)), order(harmonic(0.1), harmonic(0.05))] {
        assert!((p - 4.0).abs() < 0.3, "RK4 order {p}");
    }
}

#[test]
fn dopri5_converges_at_order_5() {
    let err = |h: f64| {
        let (x, stats) = fixed_step(h).integrate(&Harmonic, 0.0, &[1.0, 0.0], &[], 2.0).unwrap();
        assert_eq!(stats.rejected, 0);
        harmonic_error(&x)
    };
    let p = order(err(0.1), err(0.05));
    assert!((p - 5.0).abs() < 0.3, "Dopri5 order {p}");
}

#[test]
fn rk4_steps_land_on_t_end() {
    let mut times = Vec::new();
    let rk4 = Rk4 { dt: 0.1 };
    rk4.integrate_with(&Harmonic, 0.0, &[1.0, 0.0], &[], 1.05, |t, _| times.push(t)).unwrap();
    assert_eq!(times.len(), 11);
    assert_eq!(times[9], 1.0);
    assert_eq!(*times.last().unwrap(), 1.05);
    // A whole number of steps (up to rounding of 0.1) takes no extra tiny step.
    times.clear();
    rk4.integrate_with(&Harmonic, 0.0, &[1.0, 0.0], &[], 0.7, |t, _| times.push(t)).unwrap();
    assert_eq!(times.len(), 7);
    // The single-step function is the same method.
    let x = rk4_step(&Harmonic, 0.0, &[1.0, 0.0], &[], 0.1);
    assert_eq!(rk4.integrate(&Harmonic, 0.0, &[1.0, 0.0], &[], 0.1).unwrap(), x);
}

#[derive(Deserialize)]
struct ScipyReference {
    mu: f64,
    x0: [f64; 4],
    period: f64,
    cases: Vec<ScipyCase>,
}
#[derive(Deserialize)]
struct ScipyCase {
    rtol: f64,
    atol: f64,
    nfev: usize,
    steps: usize,
    x_end: [f64; 4],
}

#[test]
fn dopri5_arenstorf_matches_tolerance_and_scipy_step_counts() {
    let json = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/arenstorf_scipy.json"));
    let reference: ScipyReference = serde_json::from_str(json).unwrap();
    assert_eq!((reference.mu, reference.x0, reference.period), (MU, ARENSTORF_X0, ARENSTORF_PERIOD));
    assert!(!reference.cases.is_empty());
    for case in &reference.cases {
        let opts = Dopri5Options { rtol: case.rtol, atol: case.atol, ..Default::default() };
        let (x, stats) = opts.integrate(&Arenstorf, 0.0, &ARENSTORF_X0, &[], ARENSTORF_PERIOD).unwrap();
        let err = max_abs_diff(&x, &ARENSTORF_X0);
        let scipy_err = max_abs_diff(&case.x_end, &ARENSTORF_X0);
        println!(
            "tol {:e}: {} steps ({} rejected, {} evaluations), error {err:e}; \
             scipy {} steps, {} evaluations, error {scipy_err:e}",
            case.rtol, stats.accepted, stats.rejected, stats.evaluations, case.steps, case.nfev
        );
        // The orbit amplifies local errors by about 1e4 over one period.
        assert!(err < 1e5 * case.rtol, "error {err:e} at tol {:e}", case.rtol);
        assert!(err < 10.0 * scipy_err, "error {err:e} vs scipy {scipy_err:e}");
        // Same controller and initial step as scipy, so counts should agree;
        // 10 % allows for details that legitimately differ (rounding of the
        // error norm and dense sums changes accept/reject decisions near
        // err = 1, which shifts the step sequence after that point).
        let diff = stats.accepted.abs_diff(case.steps) as f64;
        assert!(diff <= 0.1 * case.steps as f64, "{} steps vs scipy {}", stats.accepted, case.steps);
        assert_eq!(
            stats.evaluations,
            2 + 6 * (stats.accepted + stats.rejected),
            "FSAL: six evaluations per attempt plus f(t0) and the initial-step probe"
        );
    }
}

#[test]
fn dense_output_matches_exact_solution() {
    let times: Vec<f64> = (0..=200).map(|i| 0.05 * i as f64).collect();
    for rtol in [1e-6, 1e-9] {
        let mut s = Dopri5::new(tol(rtol), 0.0, &[1.0, 0.0]).unwrap();
        let mut worst: f64 = 0.0;
        s.advance(&Harmonic, &[], &times, |t, x| {
            worst = worst.max(max_abs_diff(x, &harmonic_exact(t)));
        })
        .unwrap();
        // Global error after ~1.6 periods stays within a small multiple of the tolerance.
        assert!(worst < 20.0 * rtol, "dense error {worst:e} at tol {rtol:e}");
        // Interpolation adds little to the error at the step ends, and output
        // times do not shorten steps.
        let mut plain = Dopri5::new(tol(rtol), 0.0, &[1.0, 0.0]).unwrap();
        let mut worst_end: f64 = 0.0;
        while plain.t() < 10.0 {
            plain.step(&Harmonic, &[], 10.0).unwrap();
            worst_end = worst_end.max(max_abs_diff(plain.x(), &harmonic_exact(plain.t())));
        }
        assert!(worst < 1.5 * worst_end, "dense {worst:e} vs step ends {worst_end:e}");
        assert_eq!(s.stats(), plain.stats());
    }
}

#[test]
fn dense_output_at_step_ends_is_exact_and_called_once_per_time() {
    let opts = tol(1e-8);
    let t_end = 10.0;
    let mut s = Dopri5::new(opts, 0.0, &[1.0, 0.0]).unwrap();
    let (mut ends, mut states) = (vec![0.0], vec![[1.0, 0.0]]);
    while s.t() < t_end {
        let info = s.step(&Harmonic, &[], t_end).unwrap();
        assert_eq!(info.t, s.t());
        assert!(info.t_old < info.t && info.t <= t_end);
        // Inside the step, dense output starts exactly at the old state.
        assert_eq!(&s.dense(info.t_old), states.last().unwrap());
        ends.push(s.t());
        states.push(*s.x());
    }
    assert_eq!(*ends.last().unwrap(), t_end);

    // Request every step end plus a midpoint and a duplicate.
    let mut times = ends.clone();
    times.insert(3, 0.5 * (ends[2] + ends[3]));
    times.insert(1, ends[1]);
    let mut seen = Vec::new();
    let mut s = Dopri5::new(opts, 0.0, &[1.0, 0.0]).unwrap();
    s.advance(&Harmonic, &[], &times, |t, x| seen.push((t, *x))).unwrap();
    assert_eq!(seen.iter().map(|p| p.0).collect::<Vec<_>>(), times);
    for (t, x) in &seen {
        if let Some(i) = ends.iter().position(|e| e == t) {
            assert_eq!(*x, states[i], "step end t = {t}");
        }
    }
    assert!(max_abs_diff(&seen[4].1, &harmonic_exact(seen[4].0)) < 1e-6);
}

#[test]
fn changing_input_between_steps_is_honoured() {
    let mut s = Dopri5::new(tol(1e-9), 0.0, &[0.0]).unwrap();
    s.advance(&Integrator, &[1.0], &[1.0], |_, _| {}).unwrap();
    s.advance(&Integrator, &[2.0], &[2.0], |_, _| {}).unwrap();
    assert!((s.x()[0] - 3.0).abs() < 1e-12, "{:?}", s.x());
}

#[test]
fn blowup_returns_an_error() {
    let err = tol(1e-8).integrate(&Blowup, 0.0, &[1.0], &[], 2.0).unwrap_err();
    match err {
        IntegrationError::NonFinite { t }
        | IntegrationError::StepTooSmall { t, .. }
        | IntegrationError::MaxSteps { t, .. } => assert!((t - 1.0).abs() < 1e-3, "{err}"),
        IntegrationError::InvalidOptions(_) => panic!("{err}"),
    }
    let err = Rk4 { dt: 0.01 }.integrate(&Blowup, 0.0, &[1.0], &[], 2.0).unwrap_err();
    assert!(matches!(err, IntegrationError::NonFinite { t } if t <= 1.1), "{err}");
}

#[test]
fn step_budget_is_enforced() {
    let opts = Dopri5Options { max_steps: 5, ..tol(1e-10) };
    let err = opts.integrate(&Arenstorf, 0.0, &ARENSTORF_X0, &[], ARENSTORF_PERIOD).unwrap_err();
    assert!(matches!(err, IntegrationError::MaxSteps { steps: 5, .. }), "{err}");
    assert!(err.to_string().contains("after 5 steps"), "{err}");
}

#[test]
fn non_finite_derivative_returns_non_finite() {
    let err = tol(1e-8).integrate(&NanAfter(-1.0), 0.0, &[0.0], &[], 1.0).unwrap_err();
    assert_eq!(err, IntegrationError::NonFinite { t: 0.0 });
    assert_eq!(err.to_string(), "state or derivative became non-finite at t = 0 s");
    let err = Rk4 { dt: 0.1 }.integrate(&NanAfter(-1.0), 0.0, &[0.0], &[], 1.0).unwrap_err();
    assert_eq!(err, IntegrationError::NonFinite { t: 0.0 });

    // Breaks down at t = 1: the stepper closes in on it, then reports it.
    let err = tol(1e-8).integrate(&NanAfter(1.0), 0.0, &[0.0], &[], 2.0).unwrap_err();
    assert!(matches!(err, IntegrationError::NonFinite { t } if (t - 1.0).abs() < 1e-9), "{err}");
    let err = Dopri5::<f64, 1, 0>::new(tol(1e-8), 0.0, &[f64::NAN]).unwrap_err();
    assert_eq!(err, IntegrationError::NonFinite { t: 0.0 });
}

#[test]
fn invalid_options_are_rejected() {
    let base = tol(1e-8);
    let bad = [
        Dopri5Options { rtol: 0.0, ..base },
        Dopri5Options { rtol: -1e-6, ..base },
        Dopri5Options { rtol: f64::NAN, ..base },
        Dopri5Options { atol: 0.0, ..base },
        Dopri5Options { atol: f64::INFINITY, ..base },
        Dopri5Options { h0: -1.0, ..base },
        Dopri5Options { max_step: 0.0, ..base },
        Dopri5Options { max_steps: 0, ..base },
        Dopri5Options { safety: 1.5, ..base },
        Dopri5Options { min_factor: 0.0, ..base },
        Dopri5Options { max_factor: 1.0, ..base },
    ];
    for opts in bad {
        let err = opts.integrate(&Harmonic, 0.0, &[1.0, 0.0], &[], 1.0).unwrap_err();
        assert!(matches!(err, IntegrationError::InvalidOptions(_)), "{opts:?}: {err}");
    }
    let err = base.integrate(&Harmonic, 0.0, &[1.0, 0.0], &[], f64::NAN).unwrap_err();
    assert!(matches!(err, IntegrationError::InvalidOptions(_)), "{err}");
    let err = base.integrate(&Harmonic, 1.0, &[1.0, 0.0], &[], 0.0).unwrap_err();
    assert!(err.to_string().contains("t_end"), "{err}");
    let mut s = Dopri5::new(base, 0.0, &[1.0, 0.0]).unwrap();
    let err = s.advance(&Harmonic, &[], &[0.5, 0.2], |_, _| {}).unwrap_err();
    assert!(matches!(err, IntegrationError::InvalidOptions(_)), "{err}");
    let err = s.step(&Harmonic, &[], 0.0).unwrap_err();
    assert!(err.to_string().contains("t_limit"), "{err}");
    assert_eq!(s.stats(), Stats::default(), "nothing evaluated");

    for dt in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let err = Rk4 { dt }.integrate(&Harmonic, 0.0, &[1.0, 0.0], &[], 1.0).unwrap_err();
        assert!(err.to_string().contains("dt"), "dt = {dt}: {err}");
    }
    let err = Rk4 { dt: 0.1 }.integrate(&Harmonic, 1.0, &[1.0, 0.0], &[], 0.0).unwrap_err();
    assert!(err.to_string().contains("t_end"), "{err}");
    let err = Rk4 { dt: 1e-300 }.integrate(&Harmonic, 0.0, &[1.0, 0.0], &[], 1.0).unwrap_err();
    assert!(matches!(err, IntegrationError::InvalidOptions(_)), "{err}");
}

#[test]
fn f32_works() {
    let exact = riccati_exact(2.0);
    let x = Rk4 { dt: 0.01f32 }.integrate(&Riccati, 0.0, &[1.0], &[], 2.0).unwrap();
    assert!((f64::from(x[0]) - exact).abs() < 1e-5, "{x:?}");
    // rtol at least 100 f32 epsilon (1.2e-5), the tightest Dopri5 accepts.
    let opts = Dopri5Options::<f32> { rtol: 2e-5, atol: 1e-6, ..Default::default() };
    let (x, stats) = opts.integrate(&Riccati, 0.0f32, &[1.0], &[], 2.0).unwrap();
    assert!((f64::from(x[0]) - exact).abs() < 1e-4, "{x:?} {stats:?}");
    let mut s = Dopri5::new(opts, 0.0f32, &[1.0, 0.0]).unwrap();
    s.advance(&Harmonic, &[], &[1.0, 2.0], |t, x| {
        let e = harmonic_exact(f64::from(t));
        assert!((f64::from(x[0]) - e[0]).abs() < 1e-4, "{t}: {x:?}");
    })
    .unwrap();
}

#[test]
fn runs_are_bit_identical() {
    let run = || {
        let mut out = Vec::new();
        let mut s = Dopri5::new(tol(1e-9), 0.0, &ARENSTORF_X0).unwrap();
        s.advance(&Arenstorf, &[], &[1.0, 5.0, ARENSTORF_PERIOD], |_, x| out.push(*x)).unwrap();
        let rk4 = Rk4 { dt: 1e-3 }.integrate(&Arenstorf, 0.0, &ARENSTORF_X0, &[], 2.0).unwrap();
        (out, s.stats(), rk4)
    };
    let bits = |r: &(Vec<[f64; 4]>, Stats, [f64; 4])| {
        let v: Vec<u64> = r.0.iter().chain([&r.2]).flatten().map(|v| v.to_bits()).collect();
        (v, r.1)
    };
    assert_eq!(bits(&run()), bits(&run()));
}

/// `rk4_step` is the textbook formula evaluated in this order, bit for bit:
/// stage states `x + (h/2) k`, then `x + h (((k1/6 + k2/3) + k3/3) + k4/6)`
/// with the weights rounded to `f64`, each stage at its own time.
#[test]
fn rk4_step_is_the_classic_formula_in_order_bit_for_bit() {
    let f = |t: f64, x: &[f64; 4]| {
        let (a, b) = Real::sin_cos(Dynamics::<f64, 1, 0>::derivative(&Riccati, t, &[x[0]], &[])[0]);
        let d = Arenstorf.derivative(t, x, &[]);
        [d[0] + a, d[1] * b, d[2] - t * a, d[3]]
    };
    let mut x = ARENSTORF_X0;
    for step in 0..2000 {
        let (t, h) = (0.37 + 1e-3 * f64::from(step), 1e-3 * (1.0 + 0.5 * f64::from(step % 3)));
        let half = 0.5 * h;
        let stage = |k: &[f64; 4], h: f64| core::array::from_fn::<f64, 4, _>(|i| x[i] + h * k[i]);
        let k1 = f(t, &x);
        let k2 = f(t + half, &stage(&k1, half));
        let k3 = f(t + half, &stage(&k2, half));
        let k4 = f(t + h, &stage(&k3, h));
        let want: [f64; 4] = core::array::from_fn(|i| {
            x[i] + h
                * ((((1.0 / 6.0) * k1[i] + (1.0 / 3.0) * k2[i]) + (1.0 / 3.0) * k3[i]) + (1.0 / 6.0) * k4[i])
        });
        let got = rk4_step(&Timed(f), t, &x, &[], h);
        assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "step {step} at t = {t}");
        x = got;
    }
}

/// A system given by a closure of `(t, x)`.
struct Timed<F>(F);
impl<F: Fn(f64, &[f64; 4]) -> [f64; 4]> Dynamics<f64, 4, 0> for Timed<F> {
    fn derivative(&self, t: f64, x: &[f64; 4], _: &[f64; 0]) -> [f64; 4] {
        (self.0)(t, x)
    }
}
