//! Explicit robots for the core's tests: three-wheel sets with the numbers
//! of two published ballbots, and the wheel sets every wheel-count test
//! runs on. (The shipped `robots/*.toml` files are the scenario crate's;
//! the core's tests spell their robots out so that they stay independent
//! of the loader.)

use ballbot_core::BallbotParams;

/// Kugle V1 (Jespersen, Aalborg University 2019): 16.2 kg, three wheels at
/// (0, 120, 240) deg, contact zenith 45 deg, the wheels' mass split out of
/// the lumped body (numbers of `robots/kugle.toml`).
pub fn kugle() -> BallbotParams<f64, 3> {
    BallbotParams {
        ball_radius: 0.129,
        ball_mass: 1.478,
        ball_inertia_factor: 0.6259639845361856,
        body_mass: 15.344,
        body_com_height: 0.43680665396484114,
        body_inertia_x: 1.2258619081655642,
        body_inertia_y: 1.214111908165564,
        body_inertia_z: 0.08724139499999999,
        wheel_radius: 0.05,
        wheel_mass: 0.270,
        wheel_spin_inertia: 0.003194644444444444,
        wheel_transverse_inertia: 0.00045,
        contact_zenith: 45f64.to_radians(),
        gravity: 9.82,
        wheel_azimuths: [0.0, 120.0, 240.0].map(f64::to_radians),
    }
}

/// Peak wheel torque of Kugle (N m): 13/3 gearing of 15 A at 30.5 mN m/A.
pub const KUGLE_TORQUE: f64 = 1.9825;

/// Rezero (Fankhauser and Gwerder, ETH Zurich 2010): 14.5 kg, three wheels
/// at (0, 120, 240) deg, contact zenith 45 deg, a tall body of large tilt
/// inertia (numbers of `robots/rezero.toml`).
pub fn rezero() -> BallbotParams<f64, 3> {
    BallbotParams {
        ball_radius: 0.125,
        ball_mass: 2.29,
        ball_inertia_factor: 2.0 / 3.0,
        body_mass: 9.2,
        body_com_height: 0.339,
        body_inertia_x: 4.76,
        body_inertia_y: 4.76,
        body_inertia_z: 0.092,
        wheel_radius: 0.06,
        wheel_mass: 1.0,
        wheel_spin_inertia: 0.00315,
        wheel_transverse_inertia: 0.00045,
        contact_zenith: 45f64.to_radians(),
        gravity: 9.81,
        wheel_azimuths: [0.0, 120.0, 240.0].map(f64::to_radians),
    }
}

/// Rezero's wheel torque (N m): estimated from its published 3 m/s^2 (a
/// lower bound, see `robots/rezero.toml`).
pub const REZERO_TORQUE: f64 = 2.83;

/// `W` equally spaced wheels, the first at `first` (deg).
pub fn equally_spaced_deg<const W: usize>(first: f64) -> [f64; W] {
    core::array::from_fn(|i| first + i as f64 * 360.0 / W as f64)
}

/// Three wheels whose centroid is off the body axis.
pub const IRREGULAR_THREE_DEG: [f64; 3] = [80.0, 200.0, 325.0];
/// Five wheels whose centroid is off the body axis.
pub const IRREGULAR_FIVE_DEG: [f64; 5] = [10.0, 75.0, 160.0, 220.0, 290.0];

/// A visitor of robots of any wheel count: [`each_robot`] calls it on every
/// robot of the physics tests.
pub trait RobotCheck {
    /// Checks the robot `name` with parameters `p` (panics on failure,
    /// naming it).
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>);
}

/// Runs `c` on: Kugle and Rezero (three wheels), Kugle's wheel set turned
/// by an arbitrary angle, the thesis robot (four wheels), the thesis robot
/// with three and with five equally spaced wheels, and (with the
/// `irregular-wheels` feature) the thesis robot with irregular sets of
/// three and five wheels.
pub fn each_robot(c: &impl RobotCheck) {
    let thesis = BallbotParams::<f64>::default();
    c.check("kugle", &kugle());
    c.check("rezero", &rezero());
    c.check("kugle turned 37.9 deg", &kugle().with_wheel_azimuths_deg(equally_spaced_deg::<3>(37.9)));
    c.check("thesis", &thesis);
    c.check("thesis, 3 equal wheels", &thesis.with_wheel_azimuths_deg(equally_spaced_deg::<3>(90.0)));
    c.check("thesis, 5 equal wheels turned", &thesis.with_wheel_azimuths_deg(equally_spaced_deg::<5>(-7.0)));
    #[cfg(feature = "irregular-wheels")]
    {
        c.check("thesis, 3 irregular wheels", &thesis.with_wheel_azimuths_deg(IRREGULAR_THREE_DEG));
        c.check("kugle, 3 irregular wheels", &kugle().with_wheel_azimuths_deg(IRREGULAR_THREE_DEG));
        c.check("thesis, 5 irregular wheels", &thesis.with_wheel_azimuths_deg(IRREGULAR_FIVE_DEG));
    }
}
