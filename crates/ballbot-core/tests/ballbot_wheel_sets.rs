//! The ballbot with other wheel sets than the thesis's four: the SymPy
//! fixture of three-, four- and five-wheel sets, the balanced path against
//! the general one, validation of a wheel set and the trim of an irregular
//! one (the physical laws for every wheel set are in `wheel_set_physics.rs`).

mod common;

use ballbot_core::control::{linearize_at_equilibrium, Linearize};
use ballbot_core::generated::ballbot as gen;
use ballbot_core::models::ballbot::{q, rate, split_state, DOF, STATES};
use ballbot_core::{Ballbot, BallbotParams, Dynamics};
use common::robots::{shipped, IRREGULAR_FIVE_DEG, IRREGULAR_THREE_DEG};
use common::{ballbot_params, ballbot_state, config, rel_err, WheelsCase, WheelsFixture};
use proptest::array::uniform;
use proptest::prelude::*;

const THREE: [f64; 3] = [90.0, 210.0, 330.0];

fn robot<const W: usize>(degrees: [f64; W]) -> Ballbot<f64, W> {
    Ballbot::new(BallbotParams::default().with_wheel_azimuths_deg(degrees)).unwrap()
}

/// q_ddot of a fixture case in f64 and f32, with its wheel count `W`.
fn case_accelerations<const W: usize>(fx: &WheelsFixture, case: &WheelsCase) -> ([f64; DOF], [f64; DOF]) {
    let p = fx.params::<W>(case);
    let tau: [f64; W] = core::array::from_fn(|i| case.tau[i]);
    let f64_model = Ballbot::new(p).unwrap();
    let f32_model = Ballbot::new(p.map(|v| v as f32)).unwrap();
    let qdd32 = f32_model.accelerations(
        &case.q.map(|v| v as f32),
        &case.q_dot.map(|v| v as f32),
        &tau.map(|v| v as f32),
    );
    (f64_model.accelerations(&case.q, &case.q_dot, &tau), qdd32.map(f64::from))
}

#[test]
fn accelerations_match_sympy_fixture_of_other_wheel_sets() {
    let fx = WheelsFixture::load();
    let counts: Vec<usize> = fx.wheel_sets.iter().map(|w| w.azimuths.len()).collect();
    assert!(counts.contains(&3) && counts.contains(&4) && counts.contains(&5), "{counts:?}");
    let (mut worst64, mut worst32): (f64, f64) = (0.0, 0.0);
    for case in &fx.cases {
        let (qdd, qdd32) = match case.tau.len() {
            3 => case_accelerations::<3>(&fx, case),
            4 => case_accelerations::<4>(&fx, case),
            5 => case_accelerations::<5>(&fx, case),
            n => panic!("no test for {n} wheels"),
        };
        let name = &fx.wheel_sets[case.wheels].name;
        let err = rel_err(&qdd, &case.q_ddot, 1e-300);
        assert!(
            err < 1e-10,
            "{name}, set {} q {:?}: {qdd:?} vs {:?} ({err:e})",
            case.set,
            case.q,
            case.q_ddot
        );
        worst64 = worst64.max(err);
        worst32 = worst32.max(rel_err(&qdd32, &case.q_ddot, 1e-300));
    }
    eprintln!("worst relative error against SymPy: f64 {worst64:e}, f32 {worst32:e}");
    // As for the four-wheel fixture: f32 loses about three digits at
    // strongly tilted, fast states.
    assert!(worst32 < 1e-4, "{worst32:e}");
}

/// The moments the core puts in the cache, written out again.
fn moments<const W: usize>(p: &BallbotParams<f64, W>) -> [f64; gen::MOMENT_LEN] {
    let b = p.wheel_azimuths;
    [
        W as f64,
        b.iter().map(|b| b.cos()).sum(),
        b.iter().map(|b| b.sin()).sum(),
        b.iter().map(|b| b.cos() * b.cos()).sum(),
        b.iter().map(|b| b.sin() * b.cos()).sum(),
    ]
}

/// The cache of `p` with `W` equally spaced wheels, the first at `turn` (rad).
fn equally_spaced<const W: usize>(p: &BallbotParams<f64>, turn: f64) -> [f64; gen::CACHE_LEN] {
    let step = std::f64::consts::TAU / W as f64;
    let wheels = p.with_wheel_azimuths::<W>(core::array::from_fn(|i| turn + i as f64 * step));
    gen::cache(&p.to_array(), &moments(&wheels))
}

proptest! {
    #![proptest_config(config(200))]

    /// An equally spaced set, turned by any angle, takes the balanced path,
    /// which agrees with the general one (the terms it leaves out vanish).
    #[test]
    fn balanced_path_agrees_with_the_general_one(
        p in ballbot_params(),
        turn in 0.0..std::f64::consts::TAU,
        x in ballbot_state(),
        w in uniform::<_, 3>(-1.0..1.0),
    ) {
        let caches = [equally_spaced::<3>(&p, turn), equally_spaced::<4>(&p, turn), equally_spaced::<5>(&p, turn), equally_spaced::<6>(&p, turn)];
        for (n, k) in caches.iter().enumerate() {
            let (qv, qd) = split_state(&x);
            let (m, f) = gen::mass_matrix_and_forcing(k, qv, qd, &w);
            let (mb, fb) = gen::mass_matrix_and_forcing_balanced(k, qv, qd, &w);
            let flat = |m: [[f64; DOF]; DOF]| m.concat();
            prop_assert!(rel_err(&flat(mb), &flat(m), 1e-300) < 1e-12, "{} wheels: M {:?} vs {:?}", n + 3, mb, m);
            prop_assert!(rel_err(&fb, &f, 1e-12) < 1e-12, "{} wheels: F {:?} vs {:?}", n + 3, fb, f);
        }
    }
}

#[test]
fn equally_spaced_sets_are_balanced_and_irregular_ones_are_not() {
    assert!(robot(THREE).is_balanced());
    assert!(robot([90.0, 0.0, 270.0, 180.0]).is_balanced());
    assert!(robot([7.0, 79.0, 151.0, 223.0, 295.0]).is_balanced());
    // In f32 too: the azimuths' rounding is within the tolerance.
    let p32 = BallbotParams::<f32>::default().with_wheel_azimuths_deg(THREE);
    assert!(Ballbot::new(p32).unwrap().is_balanced());
    assert!(!robot(IRREGULAR_THREE_DEG).is_balanced());
    assert!(!robot(IRREGULAR_FIVE_DEG).is_balanced());
    // Centred but anisotropic: still the general path.
    assert!(!robot([0.0, 60.0, 180.0, 240.0]).is_balanced());
}

/// Unstable tilt eigenvalues (the positive real parts, sorted) at `x0`.
fn unstable_eigenvalues<const W: usize>(model: &Ballbot<f64, W>, x0: &[f64; STATES]) -> Vec<f64> {
    let (a, _) = model.jacobians(x0, &[0.0; W]);
    let m = nalgebra::SMatrix::<f64, STATES, STATES>::from_fn(|i, j| a[i][j]);
    let mut re: Vec<f64> = m.complex_eigenvalues().iter().map(|e| e.re).filter(|r| *r > 1e-6).collect();
    re.sort_by(f64::total_cmp);
    re
}

#[test]
fn spec_reference_eigenvalues_and_a_turned_wheel_set() {
    let three = unstable_eigenvalues(&robot(THREE), &[0.0; STATES]);
    let four = unstable_eigenvalues(&robot([90.0, 0.0, 270.0, 180.0]), &[0.0; STATES]);
    assert_eq!((three.len(), four.len()), (2, 2), "{three:?} {four:?}");
    assert!((three[1] - 6.9368).abs() < 5e-5, "spec: 3 wheels +-6.9368, got {three:?}");
    assert!((four[1] - 6.8375).abs() < 5e-5, "spec: 4 wheels +-6.8375, got {four:?}");
    // Turning the whole set leaves the tilt eigenvalues unchanged.
    let turned3 = unstable_eigenvalues(&robot(THREE.map(|d| d + 41.7)), &[0.0; STATES]);
    let turned4 = unstable_eigenvalues(&robot([90.0, 0.0, 270.0, 180.0].map(|d| d - 12.3)), &[0.0; STATES]);
    for (a, b) in three.iter().zip(&turned3).chain(four.iter().zip(&turned4)) {
        assert!((a - b).abs() < 1e-9 * a, "{a} vs {b}");
    }
}

#[test]
fn wheel_set_validation_names_the_wheel_and_the_rule() {
    let p = BallbotParams::<f64>::default();
    let err = p.with_wheel_azimuths_deg([0.0, 120.0]).validate().unwrap_err();
    assert_eq!((err.field, err.wheel), ("wheel_azimuths", None));
    assert!(err.to_string().contains("at least 3 wheels"), "{err}");
    let err = p.with_wheel_azimuths([0.0, f64::NAN, 2.0]).validate().unwrap_err();
    assert_eq!((err.field, err.wheel), ("wheel_azimuths", Some(2)));
    assert!(err.to_string().contains("of wheel 2") && err.to_string().contains("finite"), "{err}");
    let err = p.with_wheel_azimuths_deg([0.0, 120.0, 240.0, 360.0]).validate().unwrap_err();
    assert_eq!(err.wheel, Some(4), "{err}");
    assert!(err.to_string().contains("earlier wheel"), "{err}");
    // Distinct azimuths, but three directions nearly on one line.
    let err = p.with_wheel_azimuths_deg([0.0, 180.0, 180.001]).validate().unwrap_err();
    assert_eq!((err.field, err.wheel), ("wheel_azimuths", None));
    assert!(err.to_string().contains("span the plane"), "{err}");
    assert!(Ballbot::new(p.with_wheel_azimuths_deg([0.0, 180.0, 180.001])).is_err());
    // The limits: a set just wide enough passes, as do the zenith's own rules.
    assert!(p.with_wheel_azimuths_deg([0.0, 180.0, 182.0]).validate().is_ok());
    let steep = BallbotParams { contact_zenith: 1.6, ..p }.with_wheel_azimuths_deg(THREE);
    assert_eq!(steep.validate().unwrap_err().field, "contact_zenith");
}

#[test]
fn the_input_matrix_has_rank_three_on_the_angles_at_the_upright() {
    fn angle_rows_rank<const W: usize>(model: &Ballbot<f64, W>) -> usize {
        let b = model.input_matrix(&[0.0; DOF]);
        let m = nalgebra::DMatrix::<f64>::from_fn(3, W, |i, j| b[q::ANGLES[i]][j]);
        m.rank(1e-9 * m.norm())
    }
    assert_eq!(angle_rows_rank(&robot(THREE)), 3);
    assert_eq!(angle_rows_rank(&robot(IRREGULAR_THREE_DEG)), 3);
    assert_eq!(angle_rows_rank(&robot(IRREGULAR_FIVE_DEG)), 3);
    assert_eq!(angle_rows_rank(&robot([0.0, 180.0, 182.0])), 3);
}

fn check_trim<const W: usize>(p: BallbotParams<f64, W>) {
    let model = Ballbot::new(p).unwrap();
    assert!(!model.is_balanced());
    // The wheels' weight tilts the upright robot at zero torque...
    let upright = [0.0; STATES];
    let x_dot = model.derivative(0.0, &upright, &[0.0; W]);
    assert!(x_dot.iter().fold(0.0, |m: f64, v| m.max(v.abs())) > 1e-3, "{x_dot:?}");
    // ...so linearising there is refused, saying why.
    let err = linearize_at_equilibrium(&model, &upright, &[0.0; W]).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("not an equilibrium") && text.contains("Ballbot::trim"), "{text}");
    // The trim holds, at any heading, and linearises with the unstable pairs.
    for heading in [0.0, 1.1, -2.5] {
        let trim = model.trim(heading).to_array();
        assert_eq!(trim[q::PSI_Z], heading);
        assert!(trim[q::PSI_X] != 0.0 || trim[q::PSI_Y] != 0.0);
        let x_dot = model.derivative(0.0, &trim, &[0.0; W]);
        assert!(x_dot.iter().all(|v| v.abs() < 1e-13), "trim {trim:?}: {x_dot:?}");
        let lin = linearize_at_equilibrium(&model, &trim, &[0.0; W]).unwrap();
        assert_eq!(lin.x0, trim);
        assert_eq!(unstable_eigenvalues(&model, &trim).len(), 2);
    }
    // The tilt is small: the wheels weigh little against the body.
    let t = model.trim(0.0).to_array();
    assert!(t[q::PSI_X].abs() < 0.05 && t[q::PSI_Y].abs() < 0.05, "{t:?}");
    assert_eq!(t[rate(q::PSI_X)], 0.0);
}

#[test]
fn an_irregular_three_wheel_set_is_linearised_at_its_trim() {
    check_trim(BallbotParams::default().with_wheel_azimuths_deg(IRREGULAR_THREE_DEG));
    // Every shipped robot's numbers (heavier wheels and bodies).
    for robot in shipped() {
        check_trim(robot.on_wheels(IRREGULAR_THREE_DEG));
    }
}

#[test]
fn an_irregular_five_wheel_set_is_linearised_at_its_trim() {
    check_trim(BallbotParams::default().with_wheel_azimuths_deg(IRREGULAR_FIVE_DEG));
    for robot in shipped() {
        check_trim(robot.on_wheels(IRREGULAR_FIVE_DEG));
    }
}

#[test]
fn a_balanced_set_trims_at_the_upright() {
    let model = robot(THREE);
    assert_eq!(model.trim(0.0).to_array(), [0.0; STATES]);
    assert!(linearize_at_equilibrium(&model, &[0.0; STATES], &[0.0; THREE.len()]).is_ok());
}
