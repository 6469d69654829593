//! The build with the extensions ([`HybridExtended`], as in `extended`) on
//! the recorded readings, steady-state estimator gains, supervisor held in
//! `q0` (the extensions adapting) and in `q1`: SysTick ticks of the whole
//! step (torque out) and of the compensator step alone, as `replay` times
//! the Hybrid-only build (a separate image, so that the Hybrid-only
//! measurement is not changed by a second instantiation of the shared
//! code). Prints `calibration`, `probe` and `block extended-<mode> <name>
//! <calls> <ticks>` lines, then `end`.
#![no_std]
#![no_main]

use core::fmt::Write;
use core::hint::black_box;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use hafc_core::estimator::Gain;
use hafc_core::supervisor::Mode;
use hafc_core::{HybridExtended, Input};
use hafc_firmware::{calibration, elapsed, exit, extended_config, samples, sensors, start_systick};
use panic_semihosting as _;

/// SysTick ticks of `f()`, with compiler barriers as in `replay`.
#[inline(always)]
fn ticks<R>(total: &mut u64, f: impl FnOnce() -> R) -> R {
    let t0 = SYST::get_current();
    black_box(());
    let r = black_box(f());
    let t1 = SYST::get_current();
    *total += elapsed(t0, t1);
    r
}

#[entry]
fn main() -> ! {
    let mut out = match hio::hstdout() {
        Ok(o) => o,
        Err(()) => exit(debug::EXIT_FAILURE),
    };
    if !start_systick() {
        exit(debug::EXIT_FAILURE);
    }
    let _ = writeln!(out, "calibration 40000 {}", calibration());
    let mut probe = 0;
    for _ in 0..1000 {
        ticks(&mut probe, || ());
    }
    let _ = writeln!(out, "probe {probe} 1000");
    let mut config = extended_config();
    config.estimator.gain = Gain::SteadyState;
    let Ok(axis) = config.try_build_for::<HybridExtended>() else {
        exit(debug::EXIT_FAILURE)
    };
    let comp = axis.compensator();
    for (tag, mode) in [("q0", Mode::Q0), ("q1", Mode::Q1)] {
        let mut st = axis.state(sensors(0).theta_m);
        let mut whole = st.compensator;
        let (mut step, mut alone) = (0u64, 0u64);
        for i in 0..samples() {
            let s = sensors(i);
            st.compensator.supervisor.mode = mode;
            whole.supervisor.mode = mode;
            let before = st;
            ticks(&mut step, || axis.step(&mut st, &s).compensator.u);
            st = before;
            let o = axis.step(&mut st, &s);
            let input = Input {
                theta_m: s.theta_m,
                omega_m: None,
                reference: o.reference,
                load_acceleration: Some(o.accel.angular_acceleration),
                theta_l_hat: Some(o.theta_l_hat),
                load_velocity_ahead: o.load_velocity_ahead,
                torque_feedforward: Default::default(),
                joint_torque: None,
            };
            ticks(&mut alone, || comp.step(&mut whole, &input));
        }
        let n = samples();
        let _ = writeln!(out, "block extended-{tag} step_torque {n} {step}");
        let _ = writeln!(out, "block extended-{tag} compensator {n} {alone}");
    }
    let _ = writeln!(out, "end");
    exit(debug::EXIT_SUCCESS)
}
