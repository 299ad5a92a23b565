//! The balance loop on a Cortex-M4F (QEMU's mps2-an386 board): solves the
//! LQR gain on the device, runs the closed loop, prints the result and its
//! costs over semihosting and exits with status 0 if the robot balanced.
#![no_std]
#![no_main]

use core::fmt::Write;
use core::panic::PanicInfo;

use ballbot_firmware_m4f::{balanced, write_report, BalanceLoop, SetupError, StepMeter, F32};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{entry, STACK_PAINT_VALUE};
use cortex_m_semihosting::debug::{self, EXIT_FAILURE, EXIT_SUCCESS};
use cortex_m_semihosting::hio::{self, HostStream};

/// SysTick counts down from this (its full 24 bits) and wraps.
const SYSTICK_RELOAD: u32 = 0x00ff_ffff;
/// Nanoseconds per SysTick count: the mps2 boards clock the core at 25 MHz.
/// Under QEMU's `-icount shift=0` one instruction takes 1 ns, so one count
/// is 40 instructions.
const NS_PER_TICK: u32 = 40;

/// SysTick counts elapsed per control step: count, sum, smallest, largest.
struct SysTickMeter {
    start: u32,
    steps: u32,
    sum: u64,
    min: u32,
    max: u32,
}

/// Counts between two SysTick readings (it counts down and wraps at 24 bits).
fn ticks_between(earlier: u32, later: u32) -> u32 {
    earlier.wrapping_sub(later) & SYSTICK_RELOAD
}

/// The start of a timed control step; its own symbol so that a QEMU trace
/// (`scripts/firmware-check`) can count the instructions up to [`step_end`].
#[no_mangle]
#[inline(never)]
fn step_begin(meter: &mut SysTickMeter) {
    meter.start = SYST::get_current();
}

/// The end of a timed control step (see [`step_begin`]).
#[no_mangle]
#[inline(never)]
fn step_end(meter: &mut SysTickMeter) {
    let ticks = ticks_between(meter.start, SYST::get_current());
    meter.steps += 1;
    meter.sum += u64::from(ticks);
    meter.min = meter.min.min(ticks);
    meter.max = meter.max.max(ticks);
}

impl StepMeter for SysTickMeter {
    fn begin(&mut self) {
        step_begin(self);
    }
    fn end(&mut self) {
        step_end(self);
    }
}

extern "C" {
    /// Lowest address of the stack region (cortex-m-rt's linker script).
    static _stack_end: u32;
    /// One past the highest address of the stack region; the initial SP.
    static _stack_start: u32;
}

/// The stack region `[bottom, top)`.
fn stack_region() -> (usize, usize) {
    (core::ptr::addr_of!(_stack_end) as usize, core::ptr::addr_of!(_stack_start) as usize)
}

/// Bytes of stack used since the region was last painted with
/// `STACK_PAINT_VALUE` (by cortex-m-rt before `main`, or by
/// [`repaint_free_stack`]): the distance from the top to the lowest word
/// that is no longer paint.
fn stack_high_water() -> usize {
    let (bottom, top) = stack_region();
    let mut addr = bottom;
    // SAFETY: every word in [bottom, top) is RAM of the stack region, aligned
    // to 4 bytes by the linker script; reading it is always valid.
    while addr < top && unsafe { core::ptr::read_volatile(addr as *const u32) } == STACK_PAINT_VALUE {
        addr += 4;
    }
    top - addr
}

/// Paints the free stack below the current stack pointer again, so that a
/// later [`stack_high_water`] measures what runs after this call.
#[inline(never)]
fn repaint_free_stack() {
    let (bottom, _) = stack_region();
    // Leave 64 bytes below SP for this leaf function's own use.
    let limit = cortex_m::register::msp::read() as usize - 64;
    let mut addr = bottom;
    while addr < limit {
        // SAFETY: [bottom, SP - 64) is free stack: no frame lives below the
        // stack pointer and no interrupt is enabled that could push one.
        unsafe { core::ptr::write_volatile(addr as *mut u32, STACK_PAINT_VALUE) };
        addr += 4;
    }
}

fn finish(ok: bool) -> ! {
    debug::exit(if ok { EXIT_SUCCESS } else { EXIT_FAILURE });
    // Only reached if the debugger lets the program continue.
    loop {
        cortex_m::asm::wfi();
    }
}

/// Builds the loop (model, on-device LQR design) in a frame of its own, so
/// that the Riccati solver's stack is freed before the control loop runs.
#[inline(never)]
fn setup() -> Result<BalanceLoop<F32>, SetupError> {
    BalanceLoop::new()
}

fn run(out: &mut HostStream, syst: &mut SYST) -> Result<bool, core::fmt::Error> {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(SYSTICK_RELOAD);
    syst.clear_current();
    syst.enable_counter();

    let t0 = SYST::get_current();
    let setup = setup();
    let setup_ticks = ticks_between(t0, SYST::get_current());
    // COUNTFLAG: SysTick reached zero (wrapped) since it was cleared.
    let setup_wrapped = syst.has_wrapped();
    let mut run = match setup {
        Ok(run) => run,
        Err(e) => {
            writeln!(out, "setup failed: {e}")?;
            return Ok(false);
        }
    };
    let setup_stack = stack_high_water();
    repaint_free_stack();
    let mut meter = SysTickMeter { start: 0, steps: 0, sum: 0, min: u32::MAX, max: 0 };
    let outcome = run.run(&mut meter);
    let loop_stack = stack_high_water();
    write_report(out, &run, &outcome)?;

    if setup_wrapped {
        writeln!(out, "cost setup_ticks more than {SYSTICK_RELOAD} (SysTick wrapped)")?;
    } else {
        writeln!(out, "cost setup_ticks {setup_ticks}")?;
    }
    let mean = meter.sum.checked_div(u64::from(meter.steps)).unwrap_or(0);
    writeln!(out, "cost step_ticks steps {} mean {mean} min {} max {}", meter.steps, meter.min, meter.max)?;
    writeln!(out, "cost ticks are SysTick counts at {NS_PER_TICK} ns: x{NS_PER_TICK} = instructions under -icount shift=0")?;
    writeln!(out, "cost stack_bytes setup {setup_stack} control_loop {loop_stack}")?;
    Ok(balanced(&outcome, run.tilt()))
}

#[entry]
fn main() -> ! {
    let Ok(mut out) = hio::hstdout() else { finish(false) };
    let Some(mut peripherals) = cortex_m::Peripherals::take() else {
        let _ = writeln!(out, "core peripherals already taken");
        finish(false)
    };
    let ok = run(&mut out, &mut peripherals.SYST).unwrap_or(false);
    finish(ok)
}

/// Prints the panic over semihosting and exits QEMU with a failure status.
#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    if let Ok(mut err) = hio::hstderr() {
        let _ = writeln!(err, "panic: {info}");
    }
    finish(false)
}
