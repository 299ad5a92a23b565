//! A bare-metal library exposing one f32 RK4 step of the default ballbot.
//! It exists to be linked: see Cargo.toml.
#![no_std]

use ballbot_core::integrate::rk4_step;
use ballbot_core::{Ballbot, BallbotParams};

/// Advances `x` (10 states) by one RK4 step of `dt` seconds with wheel
/// torques `tau`; returns 0, or 1 if the parameters were rejected.
#[no_mangle]
pub extern "C" fn ballbot_rk4_step(x: &mut [f32; 10], tau: &[f32; 4], dt: f32) -> i32 {
    match Ballbot::new(BallbotParams::default()) {
        Ok(model) => {
            *x = rk4_step(&model, 0.0, x, tau, dt);
            0
        }
        Err(_) => 1,
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
