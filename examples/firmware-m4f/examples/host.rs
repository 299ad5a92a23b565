//! The host half of the comparison: the same f32 balance loop as the
//! firmware, printing the same `result` lines, then how far the f32 LQR
//! gain solved on the device is from the f64 one.
//!
//!     cargo run --release --example host --target "$(rustc -vV | sed -n 's/^host: //p')"

use std::process::ExitCode;

use ballbot_core::Ballbot;
use ballbot_firmware_m4f::{balanced, design_gain, params, write_report, BalanceLoop, F32};

fn main() -> ExitCode {
    let mut run = match BalanceLoop::<F32>::new() {
        Ok(run) => run,
        Err(e) => {
            eprintln!("setup failed: {e}");
            return ExitCode::FAILURE;
        }
    };
    let outcome = run.run(&mut ());
    let mut report = String::new();
    write_report(&mut report, &run, &outcome).expect("writing to a String cannot fail");
    print!("{report}");

    let reference = Ballbot::new(params::<f64>()).map(|m| design_gain(&m));
    match reference {
        Ok(Ok((k64, iterations))) => {
            let scale = k64.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = run
                .gain()
                .iter()
                .flatten()
                .zip(k64.iter().flatten())
                .fold(0.0f64, |m, (k32, k64)| m.max((f64::from(k32.0) - k64).abs()));
            println!(
                "host f32 gain vs f64 gain ({iterations} doublings): max |difference| {worst:.3e} = {:.3e} of max |K|",
                worst / scale
            );
        }
        Ok(Err(e)) => eprintln!("f64 LQR design failed: {e}"),
        Err(e) => eprintln!("f64 model: {e}"),
    }

    if balanced(&outcome, run.tilt()) {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
