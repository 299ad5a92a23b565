//! The default ballbot, uncontrolled, falling from a small tilt.
//!
//! `cargo run --release -p ballbot-core --example fall [TILT_DEG]`
//!
//! Starts at rest with the body tilted by TILT_DEG (default 2) degrees about
//! the world x axis (`psi_x`), zero wheel torques, and integrates with
//! Dopri5 until the body has tilted 60 degrees or 3 s have passed, printing
//! the state every 50 ms. With no controller the tilt grows about as
//! `exp(6.84 t)` at first (the unstable eigenvalue of the default robot)
//! while the ball rolls the other way; total energy stays constant.

use ballbot_core::integrate::{Dopri5, Dopri5Options};
use ballbot_core::{Ballbot, BallbotParams};
use std::process::ExitCode;

fn main() -> ExitCode {
    let tilt_deg: f64 = match std::env::args().nth(1).map(|a| a.parse()) {
        None => 2.0,
        Some(Ok(v)) if f64::is_finite(v) && v.abs() < 90.0 => v,
        Some(_) => {
            eprintln!("error: TILT_DEG must be a number of degrees in (-90, 90)");
            return ExitCode::from(2);
        }
    };
    let model = Ballbot::new(BallbotParams::default()).expect("default parameters are valid");
    let mut x0 = [0.0; 10];
    x0[2] = tilt_deg.to_radians();
    let (t0, v0) = model.energy(&x0);
    let opts = Dopri5Options { rtol: 1e-10, atol: 1e-12, ..Dopri5Options::default() };
    let mut stepper = Dopri5::new(opts, 0.0, &x0).expect("valid options");
    let times: Vec<f64> = (0..=60).map(|i| i as f64 * 0.05).collect();

    println!("Default ballbot falling from psi_x = {tilt_deg} deg, no torque (Dopri5, rtol 1e-10)");
    println!(
        "{:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>11} {:>10}",
        "t s", "x m", "y m", "psi_x", "psi_y", "psi_z", "max wheel", "E drift"
    );
    let mut fallen_at = None;
    for &t_out in &times {
        let mut x = x0;
        if let Err(e) = stepper.advance(&model, &[0.0; 4], &[t_out], |_, xt| x = *xt) {
            eprintln!("error: integration failed: {e}");
            return ExitCode::FAILURE;
        }
        let (t_kin, v_pot) = model.energy(&x);
        let drift = (t_kin + v_pot - t0 - v0) / (t0 + v0);
        let wheel = model.wheel_speeds(&x).iter().fold(0.0f64, |m, w| m.max(w.abs()));
        println!(
            "{t_out:5.2} {:9.4} {:9.4} {:8.3}° {:8.3}° {:8.3}° {wheel:11.3} {drift:10.1e}",
            x[0],
            x[1],
            x[2].to_degrees(),
            x[3].to_degrees(),
            x[4].to_degrees(),
        );
        if x[2].abs().max(x[3].abs()) > 60f64.to_radians() {
            fallen_at = Some(t_out);
            break;
        }
    }
    let stats = stepper.stats();
    match fallen_at {
        Some(t) => println!("fell past 60 deg at t = {t:.2} s"),
        None => println!("still within 60 deg after {:.2} s", stepper.t()),
    }
    println!(
        "{} steps accepted, {} rejected, {} derivative evaluations",
        stats.accepted, stats.rejected, stats.evaluations
    );
    ExitCode::SUCCESS
}
