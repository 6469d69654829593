//! Replays the recorded sensor readings through the `f32` Hybrid axis and
//! counts SysTick ticks per block; prints everything over semihosting.
//!
//! Output lines (parsed by `tests/firmware.rs` of the workspace root):
//! - `calibration <instructions> <ticks>`: a straight run of `nop`s;
//! - `probe <ticks> <calls>`: two back-to-back SysTick reads (subtracted);
//! - `bytes <name> <n>`: sizes of the state and parameter structs;
//! - `stack <bytes>`: the deepest stack use seen;
//! - `block <run> <name> <calls> <ticks>`: the ticks of all calls;
//! - `worst <run> <name> <calls> <ticks> <max> <at>`: the same run again,
//!   with the most ticks one call took and the sample where it did;
//! - `out <run> <i> <u> <thhat_l> <f_hat>`, `f32` bit patterns in hex;
//! - `stream <sends> <calls> <ticks> <max>`: the setpoint stream's front end
//!   (a push and the next motion, [`hafc_core::stream`]) on the own task's
//!   references sent as positions only (every derivative derived) or with
//!   all four derivatives, at the recommended depth; `sout <sends> <i> <u>`:
//!   the torque of the streamed axis on the recorded readings (supervisor
//!   free), an `f32` bit pattern in hex;
//! - `loop <samples> <max abs(dtheta_m)> <max abs(du)> <rejected> <tripped>`:
//!   the shared [`ControlLoop`] on the same readings, its encoder fed the
//!   recorded angle as the raw count of a wrapping 16-bit timer, against
//!   [`Axis::step`] on the recorded angle;
//! - `end`.
//!
//! A run is the estimator's gain (`full` or `steady`) and the supervisor's
//! mode, held (`q0` or `q1`): `full-q0`, `full-q1`, `steady-q0`, `steady-q1`,
//! on the recorded readings; and `full-faults`, `steady-faults`: the same
//! readings with the expensive paths forced (every 50th sample a non-finite
//! encoder reading, a rejected sample; 20 samples later a 1 rad encoder jump,
//! saturating the torque for a few samples; the supervisor deciding at the
//! ends of the executions), timed only (no `out` lines). Every run is made
//! twice, for the means and for the worst cases.
#![no_std]
#![no_main]

use core::fmt::Write;
use core::hint::black_box;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use hafc_core::dob::{Dob, DobState};
use hafc_core::estimator::Gain;
use hafc_core::feedforward::StaticMap;
use hafc_core::load_compensation::LoadInput;
use hafc_core::supervisor::Mode;
use hafc_core::{Axis, AxisState, HybridOnly, Input};
use hafc_firmware::control::{ControlLoop, Encoder, Imu, Inertial, TorqueStage};
use hafc_firmware::{
    axis_config, calibration, elapsed, exit, paint_stack, samples, sensors, stack_used,
    start_systick,
};
use panic_semihosting as _;

/// Ticks spent in each timed block.
#[derive(Default, Clone, Copy)]
struct Acc {
    ticks: u64,
    calls: u32,
    /// The most ticks of one call, and the sample it was in.
    max: u64,
    at: usize,
}

impl Acc {
    /// Ticks of `f()`. The two `black_box` calls are compiler barriers for
    /// memory: nothing `f` reads can be loaded before the first, nothing it
    /// computes can be left for after the second, so the optimiser cannot
    /// move the block's work outside the two SysTick reads.
    ///
    /// With `WORST`, also the most ticks of one call and its sample: the
    /// bookkeeping keeps values live across the window, which costs the
    /// small blocks some instructions of register spills, so the means come
    /// from runs without it.
    #[inline(always)]
    fn time<const WORST: bool, R>(&mut self, sample: usize, f: impl FnOnce() -> R) -> R {
        let t0 = SYST::get_current();
        black_box(());
        let r = black_box(f());
        let t1 = SYST::get_current();
        let dt = elapsed(t0, t1);
        self.ticks += dt;
        self.calls += 1;
        if WORST && dt > self.max {
            self.max = dt;
            self.at = sample;
        }
        r
    }
}

const BLOCKS: [&str; 14] = [
    "step",
    "compensator",
    "accelerometers",
    "trajectory",
    "estimator",
    "reference",
    "observer",
    "controller",
    "load_compensation",
    "supervisor",
    "loop",
    "step_torque",
    "static_map",
    "dob",
];

/// The baselines' friction estimates, timed on the same samples (FF-S on
/// `th_md'`, DOB on the differenced motor velocity and the torque).
struct Baselines {
    ffs: StaticMap<f32>,
    dob: Dob<f32>,
}

/// How a run treats the recorded readings.
#[derive(Clone, Copy, PartialEq)]
enum Readings {
    /// As recorded, supervisor held in a mode.
    Held(Mode),
    /// With faults forced on (see the module documentation), supervisor free.
    Faults,
}

/// One run: with `WORST`, the worst case of every block (`worst` lines),
/// else the means (`block` and `out` lines).
fn run<const WORST: bool>(
    axis: &Axis<f32, HybridOnly>,
    base: &Baselines,
    gain: &str,
    readings: Readings,
    out: &mut hio::HostStream,
) {
    let mode = match readings {
        Readings::Held(m) => m,
        Readings::Faults => Mode::Q0,
    };
    let faults = readings == Readings::Faults;
    let comp = axis.compensator();
    let mut dob_state = DobState::default();
    let mut st: AxisState<f32> = axis.state(sensors(0).theta_m);
    // the blocks again, each on its own copy of its state
    let mut shadow = st;
    let mut whole = st.compensator;
    let mut acc = [Acc::default(); BLOCKS.len()];
    let q1 = mode == Mode::Q1;
    let tag = match (faults, q1) {
        (true, _) => "faults",
        (false, true) => "q1",
        (false, false) => "q0",
    };
    let tag = (gain, tag);
    let mut omega_prev = 0.0f32;
    for i in 0..samples() {
        let mut s = sensors(i);
        if faults {
            match i % 50 {
                10 => s.theta_m = f32::NAN,
                30 => s.theta_m += 1.0,
                _ => {}
            }
        }
        if q1 {
            st.compensator.supervisor.mode = Mode::Q1;
            whole.supervisor.mode = Mode::Q1;
        }
        let sample = st.sample;
        // the whole step as a drive's interrupt runs it: the torque goes out
        let before = st;
        acc[11].time::<WORST, _>(i, || axis.step(&mut st, &s).compensator.u);
        st = before;
        // again, keeping every output (for logging)
        let o = acc[0].time::<WORST, _>(i, || axis.step(&mut st, &s));
        let c = &o.compensator;
        let m = c.motor_reference;

        acc[1].time::<WORST, _>(i, || {
            comp.step(
                &mut whole,
                &Input {
                    theta_m: s.theta_m,
                    omega_m: None,
                    reference: o.reference,
                    load_acceleration: Some(o.accel.angular_acceleration),
                    theta_l_hat: Some(o.theta_l_hat),
                    load_velocity_ahead: o.load_velocity_ahead,
                    torque_feedforward: Default::default(),
                    joint_torque: None,
                },
            )
        });
        let (_, input) = acc[2].time::<WORST, _>(i, || axis.estimator_input(omega_prev, &s));
        acc[3].time::<WORST, _>(i, || axis.reference(sample));
        acc[4].time::<WORST, _>(i, || axis.estimator().step(&mut shadow.estimator, &input));
        omega_prev = o.estimate.omega_l;
        let r = comp.reference();
        let sh = &mut shadow.compensator;
        acc[5].time::<WORST, _>(i, || {
            let mm = r.step(&mut sh.reference, &o.reference);
            r.hold_load_friction(&mut sh.reference, c.f_hat_l, 1.0);
            let ff = r.torque_feedforward(mm.acceleration, o.accel.angular_acceleration, c.f_hat);
            (mm, ff)
        });
        acc[6].time::<WORST, _>(i, || {
            comp.observer()
                .step_feedforward(&mut sh.feedforward, m.velocity, None, c.p, !q1)
        });
        acc[7].time::<WORST, _>(i, || {
            comp.controller()
                .step(&mut sh.controller, c.e, c.e_dot, c.u_ff, sh.u_limit)
        });
        // (28)-(29) with the anticipating form's friction ahead
        acc[8].time::<WORST, _>(i, || {
            let f_ahead = comp.friction_ahead(
                (&sh.feedforward.k_hat, sh.feedforward.mu_hat),
                &mut sh.load.z_ahead,
                o.load_velocity_ahead,
                o.reference.velocity,
                None,
            );
            let input = LoadInput {
                f_hat: c.f_hat,
                f_ahead,
                f_smoothed: sh.reference.f,
                theta_l_hat: Some(o.theta_l_hat),
                theta_ld: o.reference.theta,
                active: q1,
            };
            comp.load_compensation().step(&mut sh.load, &input)
        });
        acc[9].time::<WORST, _>(i, || comp.supervisor().accumulate(&mut sh.supervisor, c.e));
        // their inputs through black_box, so that no part of the work can be
        // computed ahead of the timed window
        acc[12].time::<WORST, _>(i, || {
            base.ffs
                .f_hat(comp.observer().lugre(), black_box(m.velocity))
        });
        acc[13].time::<WORST, _>(i, || {
            base.dob
                .estimate(black_box(&mut dob_state), black_box(c.omega_m))
        });
        dob_state.u_last = c.u;

        acc[10].time::<WORST, _>(i, || ());
        if faults || WORST {
            continue;
        }
        let _ = writeln!(
            out,
            "out {}-{} {i} {:08x} {:08x} {:08x}",
            tag.0,
            tag.1,
            c.u.to_bits(),
            o.theta_l_hat.to_bits(),
            c.f_hat.to_bits()
        );
    }
    for (name, a) in BLOCKS.iter().zip(acc) {
        if WORST {
            let _ = writeln!(
                out,
                "worst {}-{} {name} {} {} {} {}",
                tag.0, tag.1, a.calls, a.ticks, a.max, a.at
            );
        } else {
            let _ = writeln!(
                out,
                "block {}-{} {name} {} {}",
                tag.0, tag.1, a.calls, a.ticks
            );
        }
    }
}

/// The recorded load-side readings, one sample at a time.
struct Recorded(usize);

impl Imu for Recorded {
    fn read(&mut self) -> Inertial {
        let s = sensors(self.0);
        Inertial {
            gyro: s.gyro,
            accel_plus: s.accel_plus,
            accel_minus: s.accel_minus,
        }
    }
}

/// Keeps the torque commanded.
#[derive(Default)]
struct Stage {
    u: f32,
    disabled: bool,
}

impl TorqueStage for Stage {
    fn command(&mut self, u: f32) {
        self.u = u;
    }
    fn disable(&mut self) {
        self.u = 0.0;
        self.disabled = true;
    }
}

/// The shared control loop against the axis on the recorded readings: the
/// counts behind each recorded angle go through a 16-bit counter, which
/// wraps every 3.3 motor revolutions at 20,000 counts per revolution.
fn control_loop(out: &mut impl Write) {
    let config = axis_config();
    let per_count = config.estimator.encoder_resolution;
    let counts = |theta: f32| libm_round(theta / per_count) as i32 as u32;
    let counts_per_rev = libm_round(core::f32::consts::TAU / per_count) as u32;
    let first = counts(sensors(0).theta_m);
    // the loop's encoder wraps at 16 bits; the reference one never does
    let (Ok(enc), Ok(mut check), Ok(axis)) = (
        Encoder::try_new(counts_per_rev, 16, first),
        Encoder::try_new(counts_per_rev, 32, first),
        config.try_build_for::<HybridOnly>(),
    ) else {
        exit(debug::EXIT_FAILURE)
    };
    let Ok(mut lp) = ControlLoop::<HybridOnly>::try_new(&config, enc, 5) else {
        exit(debug::EXIT_FAILURE)
    };
    let mut st = axis.state(0.0);
    let mut stage = Stage::default();
    let theta0 = sensors(0).theta_m;
    let (mut dtheta, mut du) = (0.0f32, 0.0f32);
    for i in 0..samples() {
        let s = sensors(i);
        let raw = counts(s.theta_m) & 0xFFFF;
        let u = lp.sample(raw, &mut Recorded(i), &mut stage);
        let theta = check.angle(counts(s.theta_m));
        dtheta = dtheta.max((theta - (s.theta_m - theta0)).abs());
        let want = axis.step(
            &mut st,
            &hafc_core::Sensors {
                theta_m: theta,
                ..s
            },
        );
        du = du.max((u - want.compensator.u).abs());
    }
    let f = lp.faults();
    let _ = writeln!(
        out,
        "loop {} {dtheta:e} {du:e} {} {}",
        samples(),
        f.rejected,
        u8::from(f.tripped || stage.disabled)
    );
}

/// The drive on a bus, per cycle (`bus` lines), on the recorded readings:
/// the drive in Operation enabled, its master streaming the
/// configuration's task in cyclic synchronous position. Timed: the cycle's
/// frames through the CANopen node (`frames`: an RPDO1 with the
/// controlword, the target position and the torque offset, then the SYNC
/// with its TPDO1 of statusword, position and torque), the bus's setpoint
/// into the stream and the sample's motion (`motion`,
/// `BusDrive::motion`: the stream's front end with the exchange), and
/// the loop's values back (`report`, `BusDrive::report`).
fn bus_blocks(out: &mut impl Write) {
    use hafc_firmware::bus::BusDrive;
    use hafc_firmware::canopen::Node;
    use hafc_firmware::cia402::{CW_EXECUTION_START, CW_TASK};
    let config = axis_config();
    let per_count = config.estimator.encoder_resolution;
    let counts = |theta: f32| libm_round(theta / per_count) as i32 as u32;
    let counts_per_rev = libm_round(core::f32::consts::TAU / per_count) as u32;
    let Ok(own) = config.try_build_for::<HybridOnly>() else {
        exit(debug::EXIT_FAILURE)
    };
    let sc = hafc_core::StreamConfig::recommended(
        own.compensator().lead_samples(),
        config.compensator.dt,
    );
    let Ok(enc) = Encoder::try_new(counts_per_rev, 16, counts(sensors(0).theta_m)) else {
        exit(debug::EXIT_FAILURE)
    };
    let Ok((mut lp, stream)) =
        ControlLoop::<HybridOnly>::try_new_streamed::<STREAM>(&config, &sc, enc, 5)
    else {
        exit(debug::EXIT_FAILURE)
    };
    let mut drive = BusDrive::<f32, HybridOnly, STREAM>::new(&config, sc, counts_per_rev, 1);
    let mut buffer = stream.state(0.0);
    let mut node = Node::new(1);
    let mut sent = 0u32;
    let mut send = |cob: u16, d: &[u8]| {
        sent = sent.wrapping_add(u32::from(cob) + d.len() as u32);
        black_box(d);
    };
    node.boot(&mut send);
    node.on_frame(&mut drive, 0x000, &[0x01, 1], &mut send);
    let per = own.samples_per_execution();
    let inc = drive.increments_per_rad();
    let mut stage = Stage::default();
    let (mut frames, mut motion_acc, mut report) = (Acc::default(), Acc::default(), Acc::default());
    for i in 0..samples() {
        let k = i as u32 % per;
        let target = libm_round(own.reference(k).theta * inc) as i32;
        // shutdown, switch on, then enable operation with the task's bits
        let cw: u16 = match i {
            0 => 0x06,
            1 => 0x07,
            _ => 0x0F | CW_TASK | if k == 0 { CW_EXECUTION_START } else { 0 },
        };
        let mut rpdo = [0u8; 8];
        rpdo[..2].copy_from_slice(&cw.to_le_bytes());
        rpdo[2..6].copy_from_slice(&target.to_le_bytes());
        let rpdo = black_box(rpdo);
        frames.time::<true, _>(i, || {
            node.on_frame(&mut drive, 0x201, &rpdo, &mut send);
            node.on_frame(&mut drive, 0x080, &[], &mut send);
        });
        let theta_l_hat = lp.theta_l_hat();
        let (m, c) = motion_acc.time::<true, _>(i, || {
            drive.motion(&stream, &mut buffer, black_box(theta_l_hat))
        });
        let raw = counts(sensors(i).theta_m) & 0xFFFF;
        lp.sample_gated(raw, &m, &mut Recorded(i), &mut stage, c.command);
        let boundary = lp.take_end().is_some();
        let actual = lp.actual();
        report.time::<true, _>(i, || {
            drive.report(black_box(actual));
            drive.reconfigured(boundary).is_some()
        });
    }
    for (name, a) in [
        ("frames", frames),
        ("motion", motion_acc),
        ("report", report),
    ] {
        let _ = writeln!(out, "bus {name} {} {} {} {}", a.calls, a.ticks, a.max, a.at);
    }
    let _ = writeln!(
        out,
        "busrun {} {} {sent}",
        drive.profile().state() as u8,
        drive.actual().mode
    );
}

/// The buffer the streamed front end is timed with: the recommended depth
/// (the lead plus 8 ms) and its derivative steps.
const STREAM: usize = 160;

/// The stream's front end per sample (`stream` lines).
fn stream_blocks(out: &mut impl Write) {
    let config = axis_config();
    let Ok(own) = config.try_build_for::<HybridOnly>() else {
        exit(debug::EXIT_FAILURE)
    };
    let sc = hafc_core::StreamConfig::recommended(
        own.compensator().lead_samples(),
        config.compensator.dt,
    );
    let Ok((axis, stream)) = config.try_build_streamed::<HybridOnly, STREAM>(&sc) else {
        exit(debug::EXIT_FAILURE)
    };
    let per = own.samples_per_execution();
    for sends in ["position", "all"] {
        let mut st = stream.state(0.0);
        let setpoint = |i: usize| {
            let k = i as u32 % per;
            let r = own.reference(k);
            let sp = match sends {
                "position" => hafc_core::Setpoint::position(r.theta),
                _ => hafc_core::Setpoint::from_reference(&r),
            };
            sp.of_task(Some(0), k == 0)
        };
        for i in 0..sc.depth as usize {
            let _ = stream.push(&mut st, &setpoint(i));
        }
        let mut acc = Acc::default();
        let mut ast = axis.state(sensors(0).theta_m);
        for i in 0..samples() {
            let sp = setpoint(i + sc.depth as usize);
            let (motion, _) = acc.time::<true, _>(i, || {
                let _ = stream.push(&mut st, black_box(&sp));
                stream.next(&mut st)
            });
            let u = axis
                .step_motion(&mut ast, &sensors(i), &motion)
                .compensator
                .u;
            let _ = writeln!(out, "sout {sends} {i} {:08x}", u.to_bits());
        }
        let _ = writeln!(
            out,
            "stream {sends} {} {} {}",
            acc.calls, acc.ticks, acc.max
        );
    }
    let _ = writeln!(
        out,
        "bytes StreamState {}",
        core::mem::size_of::<hafc_core::StreamState<f32, STREAM>>()
    );
}

/// `x` rounded half away from zero (`f32::round` needs std).
fn libm_round(x: f32) -> f32 {
    let t = (x.abs() + 0.5) as i32 as f32;
    if x < 0.0 {
        -t
    } else {
        t
    }
}

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    let mut out = match hio::hstdout() {
        Ok(o) => o,
        Err(()) => exit(debug::EXIT_FAILURE),
    };
    if !start_systick() {
        exit(debug::EXIT_FAILURE);
    }

    let _ = writeln!(out, "calibration 40000 {}", calibration());
    let mut probe = Acc::default();
    for _ in 0..1000 {
        probe.time::<false, _>(0, || ());
    }
    let _ = writeln!(out, "probe {} {}", probe.ticks, probe.calls);

    let _ = writeln!(out, "samples {}", samples());
    let _ = writeln!(
        out,
        "bytes AxisState {}",
        core::mem::size_of::<AxisState<f32>>()
    );
    let _ = writeln!(
        out,
        "bytes Axis {}",
        core::mem::size_of::<Axis<f32, HybridOnly>>()
    );
    for (name, gain) in [("full", Gain::Full), ("steady", Gain::SteadyState)] {
        let mut config = axis_config();
        config.estimator.gain = gain;
        let c = &config.compensator;
        let built = config.try_build_for::<HybridOnly>().and_then(|axis| {
            let base = Baselines {
                ffs: StaticMap::try_new(c.static_sigma2)?,
                dob: c
                    .dob
                    .try_build(c.dt, c.joint.j_m, axis.compensator().controller())?,
            };
            Ok((axis, base))
        });
        let (axis, base) = match built {
            Ok(a) => a,
            Err(e) => {
                let _ = writeln!(out, "error {e}");
                exit(debug::EXIT_FAILURE);
            }
        };
        for readings in [
            Readings::Held(Mode::Q0),
            Readings::Held(Mode::Q1),
            Readings::Faults,
        ] {
            run::<false>(&axis, &base, name, readings, &mut out);
            run::<true>(&axis, &base, name, readings, &mut out);
        }
    }
    control_loop(&mut out);
    stream_blocks(&mut out);
    bus_blocks(&mut out);
    let _ = writeln!(out, "stack {}", stack_used(bottom));
    let _ = writeln!(out, "end");
    exit(debug::EXIT_SUCCESS)
}
