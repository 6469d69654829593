//! The Cortex-M4F run against the host: the `f32` outputs that
//! `crates/hafc-firmware` printed under QEMU, against the same input
//! sequence through the `f64` host build.
//!
//! Needs the QEMU run, so it is ignored by default; `scripts/firmware-report`
//! runs it with `HAFC_REPLAY_DIR` naming the directory that holds
//! `inputs.bin` (the recorded sensors) and `target.log` (the firmware's
//! output):
//!
//! ```text
//! HAFC_REPLAY_DIR=DIR cargo test --release --test firmware -- --ignored --nocapture
//! ```

use hafc_core::estimator::Gain;
use hafc_core::supervisor::Mode;
use hafc_core::{AxisConfig, HybridOnly, Real, Scheme, Sensors};
use hafc_sim::Testbed;
use std::collections::BTreeMap;
use std::path::PathBuf;

use hafc::firmware;

/// The default testbed's Hybrid axis, from its identification.
fn default_axis() -> AxisConfig<f64> {
    static AXIS: std::sync::OnceLock<AxisConfig<f64>> = std::sync::OnceLock::new();
    *AXIS.get_or_init(|| {
        let tb = Testbed::default();
        let map = hafc_sim::runs::identify::identify_map(&tb).unwrap();
        hafc_sim::control::setup::axis(&tb, Scheme::Hybrid, &map).unwrap()
    })
}

/// The committed firmware configuration is the default testbed's Hybrid
/// axis, value for value (regenerate it with
/// `hafc firmware-config --out crates/hafc-firmware/src/config.rs`).
#[test]
fn the_firmware_configuration_is_the_default_testbeds() {
    assert_eq!(firmware::config::<f64>(), default_axis());
}

/// The committed file is what `hafc firmware-config` writes for the default
/// testbed (whitespace aside: the committed one went through rustfmt).
#[test]
fn the_firmware_configuration_is_what_firmware_config_writes() {
    let text =
        hafc_sim::control::firmware_config::rust_config(&default_axis(), "the default testbed");
    let committed = include_str!("../crates/hafc-firmware/src/config.rs");
    let squeeze = |s: &str| {
        let s = s.split_whitespace().collect::<String>();
        s.replace(",}", "}").replace(",]", "]")
    };
    assert_eq!(squeeze(&text), squeeze(committed));
}

/// The four runs of the firmware: estimator gain and held supervisor mode.
fn configured<T: firmware::Configured>(run: &str) -> (AxisConfig<T>, Mode) {
    let (gain, mode) = run.split_once('-').expect("run names are gain-mode");
    let mut config = firmware::config::<T>();
    config.estimator.gain = match gain {
        "full" => Gain::Full,
        "steady" => Gain::SteadyState,
        _ => panic!("unknown estimator gain in run {run}"),
    };
    let mode = match mode {
        "q0" => Mode::Q0,
        "q1" => Mode::Q1,
        _ => panic!("unknown mode in run {run}"),
    };
    (config, mode)
}

/// `(u, thhat_l, f_hat, snap of th_ld)` of every sample, the supervisor held
/// in `mode`.
fn replay<T: Real>(config: &AxisConfig<T>, mode: Mode, sensors: &[Sensors<f64>]) -> Vec<[f64; 4]> {
    let axis = config
        .try_build()
        .expect("the firmware configuration builds");
    let of = |x: Option<f64>| x.map(T::of);
    let mut st = axis.state(T::of(sensors[0].theta_m));
    sensors
        .iter()
        .map(|s| {
            st.compensator.supervisor.mode = if mode == Mode::Q1 {
                Mode::Q1
            } else {
                st.compensator.supervisor.mode
            };
            let o = axis.step(
                &mut st,
                &Sensors {
                    theta_m: T::of(s.theta_m),
                    gyro: T::of(s.gyro),
                    accel_plus: s.accel_plus.map(T::of),
                    accel_minus: s.accel_minus.map(T::of),
                    theta_l: of(s.theta_l),
                },
            );
            [
                o.compensator.u.to_f64(),
                o.theta_l_hat.to_f64(),
                o.compensator.f_hat.to_f64(),
                o.reference.snap.to_f64(),
            ]
        })
        .collect()
}

/// Bounds on `max |f32 target - f64 host|` over the whole sequence, with
/// their reasons.
///
/// - Torque: `f32` carries the motor angle (up to 40 rad) to 4e-6 rad, and
///   the error derivative `e'`, differenced over 1 ms, to about 4e-3 rad/s;
///   through `k_p`, the velocity gain and the adaptive observer's sliding
///   variable this is a few 1e-4 N m, against a 2 N m limit.
///
/// The reference's snap jumps between `0` and `+-S` at the move's segment
/// boundaries. Where a boundary falls on a sample instant, the two
/// precisions' rounding of the sample time can put it on opposite sides:
/// both are right, and F1 (10) turns the snap difference into a one-sample
/// torque difference of `Jm N Jl S / k_j` (8.4e-3 N m on the default
/// testbed). Such samples are counted and checked against that jump instead.
const U_BOUND: f64 = 2e-3;
/// Load angle estimate: `f32` resolution at 0.5 rad is 3e-8 rad; the
/// filter's accumulated rounding stays within a few of the encoder's 4e-6
/// rad load-side quantum.
const THETA_L_BOUND: f64 = 2e-5;

/// Torque with the derivatives derived from `f32` positions: the derived
/// jerk's error, `3 q / (8 D^3)` with `q` the `f32` spacing at the task's
/// positions (6e-8 rad) and `D` = 8 ms, is 0.04 rad/s^3; through F1 it moves
/// `th_md'` by 7e-4 rad/s, which near a reversal (where the observer's
/// friction turns with the velocity's sign) is a few 1e-3 N m for a sample.
const U_BOUND_DERIVED: f64 = 5e-3;

fn replay_dir() -> PathBuf {
    PathBuf::from(std::env::var_os("HAFC_REPLAY_DIR").expect(
        "HAFC_REPLAY_DIR names the directory scripts/firmware-report wrote (inputs.bin, target.log)",
    ))
}

fn inputs(dir: &std::path::Path) -> Vec<Sensors<f64>> {
    let bytes = std::fs::read(dir.join("inputs.bin")).expect("inputs.bin is readable");
    let n = Sensors::<f32>::RECORD_BYTES;
    assert_eq!(bytes.len() % n, 0, "inputs.bin: whole samples of {n} bytes");
    bytes
        .chunks_exact(n)
        .map(|c| {
            let s = Sensors::from_record(c.try_into().expect("a whole record"));
            let w = f64::from;
            Sensors {
                theta_m: w(s.theta_m),
                gyro: w(s.gyro),
                accel_plus: s.accel_plus.map(w),
                accel_minus: s.accel_minus.map(w),
                theta_l: None,
            }
        })
        .collect()
}

/// `out <run> <i> <u> <thhat_l> <f_hat>` lines of the firmware log, by run.
fn target_outputs(dir: &std::path::Path) -> BTreeMap<String, Vec<[f64; 3]>> {
    let log = std::fs::read_to_string(dir.join("target.log")).expect("target.log is readable");
    assert!(
        log.lines().any(|l| l == "end"),
        "target.log: the firmware did not finish"
    );
    let mut runs: BTreeMap<String, Vec<[f64; 3]>> = BTreeMap::new();
    for line in log.lines().filter(|l| l.starts_with("out ")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(f.len(), 6, "target.log: {line}");
        let v = |k: usize| {
            f64::from(f32::from_bits(
                u32::from_str_radix(f[k], 16).expect("hex f32 bits"),
            ))
        };
        let i: usize = f[2].parse().expect("sample index");
        let run = runs.entry(f[1].to_string()).or_default();
        assert_eq!(run.len(), i, "target.log: samples in order");
        run.push([v(3), v(4), v(5)]);
    }
    runs
}

#[test]
#[ignore = "needs the QEMU run of scripts/firmware-report (HAFC_REPLAY_DIR)"]
fn f32_on_the_target_follows_the_f64_host() {
    let dir = replay_dir();
    let sensors = inputs(&dir);
    let target = target_outputs(&dir);
    assert_eq!(
        target.keys().map(String::as_str).collect::<Vec<_>>(),
        ["full-q0", "full-q1", "steady-q0", "steady-q1"]
    );
    let mut report = String::new();
    for (run, got) in &target {
        assert_eq!(got.len(), sensors.len(), "{run}: one output per sample");
        let (c64, mode) = configured::<f64>(run);
        let (c32, _) = configured::<f32>(run);
        let host64 = replay(&c64, mode, &sensors);
        let host32 = replay(&c32, mode, &sensors);
        let identical = host32.iter().zip(got).all(|(h, g)| h[..3] == g[..]);
        let d32 = host32
            .iter()
            .zip(got)
            .map(|(h, g)| (h[0] - g[0]).abs())
            .fold(0.0, f64::max);
        let c = &c64.compensator;
        let snap = c64.task.limits.snap;
        let jump = c.joint.j_m * c.joint.n * c.joint.j_l * snap / c.joint.k_j;
        let (mut du, mut dth, mut df, mut u_peak, mut ss) =
            (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let (mut ties, mut du_tie) = (0, 0.0f64);
        for ((h, g), h32) in host64.iter().zip(got).zip(&host32) {
            let d = (h[0] - g[0]).abs();
            if (h[3] - h32[3]).abs() > 1e-3 * snap {
                ties += 1;
                du_tie = du_tie.max(d);
                continue;
            }
            ss += d * d;
            du = du.max(d);
            dth = dth.max((h[1] - g[1]).abs());
            df = df.max((h[2] - g[2]).abs());
            u_peak = u_peak.max(h[0].abs());
        }
        let rms = (ss / sensors.len() as f64).sqrt();
        report.push_str(&format!(
            "deviation {run} u {du:.3e} rms {rms:.2e} theta_l_hat {dth:.3e} f_hat {df:.3e} \
             u_peak {u_peak:.3} boundary_ties {ties} u_tie {du_tie:.3e} jump {jump:.3e} \
             host_f32_u {d32:.3e} host_f32_identical {identical}\n"
        ));
        assert!(du <= U_BOUND, "{run}: max |du| = {du:.3e} N m");
        // the host's f32 build runs hafc's own exponentials and atan2, as
        // the target does: the same torque, load angle and friction bits
        assert!(
            identical,
            "{run}: the f32 host build differs from the target (max |du| {d32:.3e} N m)"
        );
        assert!(
            dth <= THETA_L_BOUND,
            "{run}: max |dthhat_l| = {dth:.3e} rad"
        );
        assert!(
            du_tie <= jump + U_BOUND,
            "{run}: max |du| at a segment boundary = {du_tie:.3e} N m"
        );
    }
    print!("{report}");
    std::fs::write(dir.join("deviation.txt"), report).expect("deviation.txt is writable");
}

/// The torque of the streamed axis (the own task's references as setpoints,
/// positions only or with every derivative, at the recommended depth;
/// supervisor free) on the recorded readings: `(u, snap)` per sample.
fn replay_streamed<T: Real>(
    config: &AxisConfig<T>,
    sends: &str,
    sensors: &[Sensors<f64>],
) -> Vec<[f64; 2]> {
    let own = config
        .try_build()
        .expect("the firmware configuration builds");
    let sc = hafc_core::StreamConfig::recommended(
        own.compensator().lead_samples(),
        config.compensator.dt,
    );
    let (axis, stream) = config
        .try_build_streamed::<hafc_core::AnyScheme, 160>(&sc)
        .expect("the recommended stream fits");
    let per = own.samples_per_execution();
    let setpoint = |i: usize| {
        let k = i as u32 % per;
        let r = own.reference(k);
        let sp = match sends {
            "position" => hafc_core::Setpoint::position(r.theta),
            _ => hafc_core::Setpoint::from_reference(&r),
        };
        sp.of_task(Some(0), k == 0)
    };
    let mut st = stream.state(T::zero());
    for i in 0..sc.depth as usize {
        stream.push(&mut st, &setpoint(i)).unwrap();
    }
    let mut ast = axis.state(T::of(sensors[0].theta_m));
    sensors
        .iter()
        .enumerate()
        .map(|(i, s)| {
            stream
                .push(&mut st, &setpoint(i + sc.depth as usize))
                .unwrap();
            let (m, _) = stream.next(&mut st);
            let s = Sensors {
                theta_m: T::of(s.theta_m),
                gyro: T::of(s.gyro),
                accel_plus: s.accel_plus.map(T::of),
                accel_minus: s.accel_minus.map(T::of),
                theta_l: None,
            };
            let o = axis.step_motion(&mut ast, &s, &m);
            [o.compensator.u.to_f64(), m.reference.snap.to_f64()]
        })
        .collect()
}

/// The streamed front end on the target follows the host, sample for
/// sample, within the bounds of the own task's comparison (a snap switching
/// at a sample instant counted apart, as there).
#[test]
#[ignore = "needs the QEMU run of scripts/firmware-report (HAFC_REPLAY_DIR)"]
fn the_streamed_axis_on_the_target_follows_the_f64_host() {
    let dir = replay_dir();
    let sensors = inputs(&dir);
    let log = std::fs::read_to_string(dir.join("target.log")).expect("target.log is readable");
    let c64 = firmware::config::<f64>();
    let c32 = firmware::config::<f32>();
    let c = &c64.compensator;
    let snap = c64.task.limits.snap;
    let jump = c.joint.j_m * c.joint.n * c.joint.j_l * snap / c.joint.k_j;
    for sends in ["position", "all"] {
        let got: Vec<f64> = log
            .lines()
            .filter_map(|l| {
                l.strip_prefix("sout ")?
                    .strip_prefix(sends)?
                    .strip_prefix(' ')
            })
            .map(|l| {
                let (_, bits) = l.split_once(' ').expect("sout <sends> <i> <u>");
                let bits = u32::from_str_radix(bits, 16).expect("hex f32 bits");
                f64::from(f32::from_bits(bits))
            })
            .collect();
        assert_eq!(got.len(), sensors.len(), "{sends}: one output per sample");
        let host64 = replay_streamed(&c64, sends, &sensors);
        let host32 = replay_streamed(&c32, sends, &sensors);
        let (mut du, mut du_tie, mut ties) = (0.0f64, 0.0f64, 0);
        for ((h, h32), g) in host64.iter().zip(&host32).zip(&got) {
            let d = (h[0] - g).abs();
            // (a derived snap is smooth: no switch to land on either side of)
            if sends == "all" && (h[1] - h32[1]).abs() > 1e-3 * snap {
                ties += 1;
                du_tie = du_tie.max(d);
            } else {
                du = du.max(d);
            }
        }
        let d32 = host32
            .iter()
            .zip(&got)
            .map(|(h, g)| (h[0] - g).abs())
            .fold(0.0, f64::max);
        let over = host64
            .iter()
            .zip(&got)
            .filter(|(h, g)| (h[0] - *g).abs() > U_BOUND)
            .count();
        println!(
            "streamed ({sends}): max |du| {du:.3e} N m ({over} samples above {U_BOUND:e}); \
             {ties} snap ties, max |du| there {du_tie:.3e}; f32 host vs target {d32:.3e}"
        );
        // the target runs the host's f32 arithmetic
        assert!(d32 <= 1e-6, "{sends}: f32 host vs target {d32:.3e} N m");
        let bound = if sends == "all" {
            U_BOUND
        } else {
            U_BOUND_DERIVED
        };
        assert!(du <= bound, "{sends}: max |du| = {du:.3e} N m");
        assert!(
            du_tie <= jump + U_BOUND,
            "{sends}: at ties {du_tie:.3e} N m"
        );
    }
}

/// The shared control loop of `hafc_firmware::control`, the part every
/// board's firmware runs, on the target: its encoder unwrapping a 16-bit
/// counter that wraps every 3.3 motor revolutions gives the same angle as a
/// 32-bit one, and so the same torque as `Axis::step`, sample for sample;
/// the recorded readings trip nothing.
#[test]
#[ignore = "needs the QEMU run of scripts/firmware-report (HAFC_REPLAY_DIR)"]
fn the_shared_control_loop_on_the_target_is_the_axis() {
    let dir = replay_dir();
    let log = std::fs::read_to_string(dir.join("target.log")).expect("target.log is readable");
    let line = log
        .lines()
        .find(|l| l.starts_with("loop "))
        .expect("target.log: a `loop` line");
    let f: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(f.len(), 6, "target.log: {line}");
    let samples: usize = f[1].parse().expect("samples");
    let dtheta: f64 = f[2].parse().expect("max |dtheta_m|");
    let du: f64 = f[3].parse().expect("max |du|");
    assert_eq!(samples, inputs(&dir).len());
    // one count is 3.1e-4 rad: the angles agree to the f32 rounding of the
    // conversion (an ulp at 40 rad), not a count off
    assert!(dtheta < 1e-5, "encoder angle off by {dtheta:e} rad");
    assert_eq!(du, 0.0, "the loop's torque differs from the axis's");
    assert_eq!((f[4], f[5]), ("0", "0"), "rejections or a trip: {line}");
}

#[path = "../crates/hafc-firmware/src/control.rs"]
#[allow(dead_code)]
mod control;
// what the control loop hands the fieldbus (`ControlLoop::actual`)
#[path = "../crates/hafc-firmware/src/bus.rs"]
#[allow(dead_code)]
mod bus;
#[path = "../crates/hafc-firmware/src/canopen.rs"]
#[allow(dead_code)]
mod canopen;
#[path = "../crates/hafc-firmware/src/cia402.rs"]
#[allow(dead_code)]
mod cia402;
#[path = "../crates/hafc-firmware/src/od.rs"]
#[allow(dead_code)]
mod od;

/// The encoder of the shared control loop unwraps 16- and 32-bit counters
/// through many wraps, both ways, and refuses what it cannot count.
#[test]
fn the_shared_encoder_unwraps_wrapping_counters() {
    use control::Encoder;
    for bits in [16u32, 32] {
        let range = 1u64 << bits;
        let start: i64 = (range / 2 + 7) as i64;
        let mut enc = Encoder::try_new(20_000, bits, start as u32).unwrap();
        let mut count: i64 = 0;
        // +-9,000 counts per sample (under half of 2^16), forth and back
        // over several counter ranges
        for k in 0..4000i64 {
            count += if (k / 500) % 2 == 0 {
                9000
            } else {
                -9000 + (k % 7)
            };
            let raw = (start + count).rem_euclid(range as i64) as u32;
            let angle = enc.angle(raw);
            let want = count as f32 * (std::f32::consts::TAU / 20_000.0);
            assert!(
                (angle - want).abs() <= 1e-6 * want.abs().max(1.0),
                "{bits} bits, sample {k}: {angle} rad, want {want}"
            );
        }
    }
    assert!(Encoder::try_new(0, 16, 0).is_err());
    assert!(Encoder::try_new(1000, 0, 0).is_err());
    assert!(Encoder::try_new(1000, 33, 0).is_err());
}

/// The shared control loop on the host: the axis's torque, sample for
/// sample, with a missing IMU reading counted as an ignored input and the
/// torque still commanded.
#[test]
fn the_shared_control_loop_is_the_axis_and_counts_faults() {
    use control::{ControlLoop, Encoder, Imu, Inertial, TorqueStage};
    struct Level(u32);
    impl Imu for Level {
        fn read(&mut self) -> Inertial {
            self.0 += 1;
            if self.0.is_multiple_of(10) {
                Inertial::MISSING
            } else {
                Inertial {
                    gyro: 0.0,
                    accel_plus: [0.0, 9.81],
                    accel_minus: [0.0, 9.81],
                }
            }
        }
    }
    struct Stage(f32, bool);
    impl TorqueStage for Stage {
        fn command(&mut self, u: f32) {
            self.0 = u;
        }
        fn disable(&mut self) {
            self.1 = true;
        }
    }
    let config = firmware::config::<f32>();
    let encoder = Encoder::try_new(20_000, 16, 0).unwrap();
    assert!(ControlLoop::<HybridOnly>::try_new(&config, encoder, 0).is_err());
    // the loop compiles the Hybrid scheme only; the axis it is checked
    // against chooses the scheme at run time: the same arithmetic
    let mut lp = ControlLoop::<HybridOnly>::try_new(&config, encoder, 5).unwrap();
    let axis = config.try_build().unwrap();
    let mut st = axis.state(0.0);
    let (mut imu, mut mirror) = (Level(0), Level(0));
    let mut stage = Stage(0.0, false);
    let mut ends = 0;
    for k in 0..3000u32 {
        // the motor follows a slow wave; the counter wraps below zero
        let count = (2000.0 * (k as f32 * 0.004).sin()) as i32;
        let u = lp.sample(count as u32 & 0xFFFF, &mut imu, &mut stage);
        let i = mirror.read();
        let want = axis.step(
            &mut st,
            &Sensors {
                theta_m: count as f32 * (std::f32::consts::TAU / 20_000.0),
                gyro: i.gyro,
                accel_plus: i.accel_plus,
                accel_minus: i.accel_minus,
                theta_l: None,
            },
        );
        assert_eq!(u.to_bits(), want.compensator.u.to_bits(), "sample {k}");
        assert_eq!(stage.0, u);
        ends += usize::from(lp.take_end().is_some());
    }
    let f = lp.faults();
    assert_eq!((f.rejected, f.tripped, stage.1), (0, false, false));
    assert_eq!(f.ignored_input, 300, "{f:?}");
    assert_eq!(ends, 3000 / axis.samples_per_execution() as usize);
    assert_eq!(lp.mode(), st.compensator.supervisor.mode);
    assert_eq!(lp.set_torque_limit(0.5), 0.5);
    lp.clear_trip();
    assert_eq!(lp.faults().rejected_in_a_row, 0);
}

/// The shared control loop on streamed setpoints is the streamed axis, and
/// a loop started from the record of another resumes where it was.
#[test]
fn the_streamed_control_loop_is_the_streamed_axis_and_resumes_from_its_record() {
    use control::{ControlLoop, Encoder, Imu, Inertial, TorqueStage};
    struct Still;
    impl Imu for Still {
        fn read(&mut self) -> Inertial {
            Inertial {
                gyro: 0.0,
                accel_plus: [0.0, 9.81],
                accel_minus: [0.0, 9.81],
            }
        }
    }
    struct Stage;
    impl TorqueStage for Stage {
        fn command(&mut self, _: f32) {}
        fn disable(&mut self) {}
    }
    let config = firmware::config::<f32>();
    let own = config.try_build().unwrap();
    let sc = hafc_core::StreamConfig::recommended(
        own.compensator().lead_samples(),
        config.compensator.dt,
    );
    let encoder = Encoder::try_new(20_000, 32, 0).unwrap();
    let (mut lp, stream) =
        ControlLoop::<HybridOnly>::try_new_streamed::<160>(&config, &sc, encoder, 5).unwrap();
    let (axis, _) = config.try_build_streamed::<HybridOnly, 160>(&sc).unwrap();
    assert_eq!(lp.axis(), &axis);
    let mut st = axis.state(0.0);
    let mut buffer = stream.state(0.0);
    let per = own.samples_per_execution();
    let setpoint = |i: u32| {
        let r = own.reference(i % per);
        hafc_core::Setpoint::position(r.theta).of_task(Some(0), i.is_multiple_of(per))
    };
    for i in 0..sc.depth {
        stream.push(&mut buffer, &setpoint(i)).unwrap();
    }
    let n = 3 * per;
    for k in 0..n {
        stream.push(&mut buffer, &setpoint(k + sc.depth)).unwrap();
        let (m, _) = stream.next(&mut buffer);
        // the motor 1e-4 rad behind the reference, in counts
        let theta = 80.0 * m.reference.theta - 1e-4;
        let count = (theta / (std::f32::consts::TAU / 20_000.0)).round() as i32;
        let u = lp.sample_motion(count as u32, &m, &mut Still, &mut Stage);
        let want = axis.step_motion(
            &mut st,
            &Sensors {
                theta_m: count as f32 * (std::f32::consts::TAU / 20_000.0),
                gyro: 0.0,
                accel_plus: [0.0, 9.81],
                accel_minus: [0.0, 9.81],
                theta_l: None,
            },
            &m,
        );
        assert_eq!(u.to_bits(), want.compensator.u.to_bits(), "sample {k}");
    }
    let key = config.compensator.snapshot_key(7);
    let record = lp.snapshot(&key);
    let encoder = Encoder::try_new(20_000, 32, 0).unwrap();
    let (mut again, _) =
        ControlLoop::<HybridOnly>::try_new_streamed::<160>(&config, &sc, encoder, 5).unwrap();
    assert!(again
        .restore(&record, &config.compensator.snapshot_key(8))
        .is_err());
    again.restore(&record, &key).unwrap();
    assert_eq!(again.snapshot(&key), record);
    assert_eq!(again.mode(), lp.mode());
}
