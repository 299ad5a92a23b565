//! Batch stepping against stepping alone, bit for bit: the lane scalar
//! (`Lanes`) that batch stepping evaluates the ballbot in gives each lane
//! exactly the bits of the plain `f64` derivative, for any robots' states
//! and torques in every width (NaN only in a lane with an angle beyond the
//! lanes' sine kernel), and `rk4_in_place` gives every row the bits of its
//! own `rk4_step` loop whatever the number of rows, in every instruction set
//! this CPU has; on the default four wheels and on three at random
//! azimuths.
//!
//! Bits are compared exactly, except that any NaN equals any NaN: the
//! compiler may swap the operands of a commutative operation differently
//! in vector and in scalar code, which changes only which NaN payload
//! propagates.

use ballbot_batch::{rk4_in_place, Isa, Lanes, Never, Stepped, Vectorised};
use ballbot_core::integrate::rk4_step;
use ballbot_core::models::ballbot::{q, INPUTS, STATES};
use ballbot_core::{trig, Ballbot, BallbotParams, Dynamics, Real};
use ballbot_testkit::config;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// A physical ballbot: a solid cylinder body and solid-disc wheels of
/// random sizes and masses around the default robot's, a ball between a
/// solid sphere and a thin shell, contact zenith 20 to 70 degrees.
fn robot() -> impl Strategy<Value = Ballbot<f64>> {
    let ball = (0.1..0.4, 0.5..5.0, 0.4..2.0 / 3.0);
    let body = (3.0..30.0, 0.3..1.5, 0.05..0.3, 0.2..1.0);
    let wheels = (0.02..0.08, 0.02..0.5, 0.01..0.05);
    // The reflected rotor inertia gear^2 I_rot (kg m^2).
    let rest = (0.0..1e-3, 20.0..70.0, 0.0..20.0);
    (ball, body, wheels, rest).prop_map(|((r_b, m_b, k_b), (m_r, l, r_r, len), wheel, (rotor, zenith, g))| {
        let p = BallbotParams::with_cylinder_body(r_b, m_b, k_b, m_r, l, (r_r, len), wheel, rotor, zenith, g);
        Ballbot::new(p).unwrap()
    })
}

/// A state or torque entry: mostly a moderate number, sometimes any `f64`
/// (NaN, infinities, subnormals, huge values).
fn entry() -> impl Strategy<Value = f64> {
    prop_oneof![4 => -3.0..3.0, 1 => proptest::num::f64::ANY]
}

/// A robot of [`robot`]'s numbers on three wheels at random azimuths:
/// nearly always an irregular set, which takes the general generated path.
fn three_wheeler() -> impl Strategy<Value = Ballbot<f64, 3>> {
    (robot(), proptest::array::uniform3(0.0..360.0f64))
        .prop_filter_map("a wheel set that spans the plane", |(model, degrees)| {
            Ballbot::new(model.params().with_wheel_azimuths_deg(degrees)).ok()
        })
}

/// The widest lanes: 8 robots per evaluation.
const LANES: usize = 8;

/// [`LANES`] robots' states and torques for `W` wheels (drawn as one
/// vector: nested array strategies of this size overflow a test thread's
/// stack in a debug build).
fn lanes_input<const W: usize>() -> impl Strategy<Value = ([[f64; STATES]; LANES], [[f64; W]; LANES])> {
    proptest::collection::vec(entry(), LANES * (STATES + W)).prop_map(|v| {
        let (x, tau) = v.split_at(LANES * STATES);
        (
            core::array::from_fn(|k| core::array::from_fn(|j| x[k * STATES + j])),
            core::array::from_fn(|k| core::array::from_fn(|j| tau[k * W + j])),
        )
    })
}

/// Rows of states and torques for `W` wheels: whole vectors of every width
/// and a rest.
fn batch_rows<const W: usize>() -> impl Strategy<Value = Vec<([f64; STATES], [f64; W])>> {
    proptest::collection::vec(
        (proptest::array::uniform(entry()), proptest::array::uniform(entry())),
        0..=3 * LANES + 1,
    )
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Lane `k` of each entry of `v`.
fn lane<const N: usize>(v: &[Lanes<LANES>; N], k: usize) -> [f64; N] {
    core::array::from_fn(|j| v[j].0[k])
}

/// Entry `j` of every lane's array as one `Lanes` value.
fn pack<const N: usize>(rows: &[[f64; N]; LANES]) -> [Lanes<LANES>; N] {
    core::array::from_fn(|j| Lanes(core::array::from_fn(|k| rows[k][j])))
}

/// Each lane of the model's derivative in [`Lanes`] has the bits of the
/// `f64` derivative, or is NaN where the lane has an angle the lanes' sine
/// kernel does not take (which `rk4_in_place` steps again in `f64`).
fn each_lane_is_f64<const W: usize>(
    model: &Ballbot<f64, W>,
    x: &[[f64; STATES]; LANES],
    tau: &[[f64; W]; LANES],
) -> Result<(), TestCaseError> {
    let lanes = Ballbot::lanes_of([model; LANES]).expect("the ballbot has a lanes form");
    let x_dot = lanes.derivative(Lanes::lit(0.0), &pack(x), &pack(tau));
    for k in 0..LANES {
        let want = model.derivative(0.0, &x[k], &tau[k]);
        let got = lane(&x_dot, k);
        let beyond_kernel = q::ANGLES.iter().any(|&i| x[k][i].is_nan() || x[k][i].abs() > trig::KERNEL_LIMIT);
        let left_nan = beyond_kernel && got.iter().any(|v| v.is_nan());
        prop_assert!(
            left_nan || got.iter().zip(&want).all(|(a, b)| same(*a, *b)),
            "lane {}: {:?} vs {:?}",
            k,
            got,
            want
        );
    }
    Ok(())
}

/// `rk4_in_place`, in every instruction set this CPU has, gives every row
/// the bits of its own `rk4_step` loop and reports the rows that end
/// non-finite.
fn batch_rows_are_single<const W: usize>(
    model: &Ballbot<f64, W>,
    rows: &[([f64; STATES], [f64; W])],
    dt: f64,
    steps: usize,
) -> Result<(), TestCaseError> {
    let torques: Vec<f64> = rows.iter().flat_map(|(_, t)| *t).collect();
    let mut want_bad = Vec::new();
    let alone: Vec<[f64; STATES]> = rows
        .iter()
        .enumerate()
        .map(|(i, (x, tau))| {
            let mut alone = *x;
            for _ in 0..steps {
                alone = rk4_step(model, 0.0, &alone, tau, dt);
            }
            if !alone.iter().all(|v| v.is_finite()) {
                want_bad.push(i);
            }
            alone
        })
        .collect();
    for isa in Isa::detected() {
        let mut states: Vec<f64> = rows.iter().flat_map(|(x, _)| *x).collect();
        let stepped = rk4_in_place::<_, STATES, W>(model, &mut states, &torques, dt, steps, isa, &mut Never);
        for (i, want) in alone.iter().enumerate() {
            let got = &states[i * STATES..(i + 1) * STATES];
            prop_assert!(
                got.iter().zip(want).all(|(a, b)| same(*a, *b)),
                "row {} in {}: {:?} vs {:?}",
                i,
                isa.name(),
                got,
                want
            );
        }
        prop_assert_eq!(stepped, Stepped::All { non_finite: want_bad.clone() }, "{}", isa.name());
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn each_lane_is_the_f64_evaluation(model in robot(), (x, tau) in lanes_input::<INPUTS>()) {
        each_lane_is_f64(&model, &x, &tau)?;
    }

    #[test]
    fn each_lane_is_the_f64_evaluation_on_three_wheels(model in three_wheeler(), (x, tau) in lanes_input::<3>()) {
        each_lane_is_f64(&model, &x, &tau)?;
    }
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn batch_rows_are_single_steps(
        model in robot(),
        rows in batch_rows::<INPUTS>(),
        dt in 1e-4..1e-2,
        steps in 1usize..4,
    ) {
        batch_rows_are_single(&model, &rows, dt, steps)?;
    }

    #[test]
    fn batch_rows_are_single_steps_on_three_wheels(
        model in three_wheeler(),
        rows in batch_rows::<3>(),
        dt in 1e-4..1e-2,
        steps in 1usize..4,
    ) {
        batch_rows_are_single(&model, &rows, dt, steps)?;
    }
}
