//! Sensors of the testbed, seeded and reproducible: motor encoder, load
//! encoder (evaluation only), load gyroscope, and two accelerometers at the
//! payload's ends (geometry of `hafc_core::estimator`).
//!
//! Noise densities are one-sided, per sqrt(Hz), sampled at the control rate
//! with bandwidth `fs/2`: a sample's standard deviation is
//! `density * sqrt(fs / 2)`. Encoders count whole increments (`floor`).
//!
//! [`FaultInjector`] corrupts the readings as the testbed's fault events say
//! ([`crate::world::scenario`]).

use crate::world::plant::{PlantForces, PlantState};
use crate::world::scenario::{Fault, FaultSensor};
use crate::world::testbed::Testbed;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

pub use crate::world::plant::GRAVITY;

impl Reading {
    /// The reading as an axis takes it (`hafc_core::Sensors`), with the true
    /// load angle `theta_l` where the estimator is bypassed (the testbed's
    /// `estimator.oracle`), else none: the load encoder is evaluation only.
    pub fn sensors(&self, theta_l: Option<f64>) -> hafc_core::Sensors<f64> {
        hafc_core::Sensors {
            theta_m: self.encoder_m,
            gyro: self.gyro,
            accel_plus: self.accel_plus,
            accel_minus: self.accel_minus,
            theta_l,
        }
    }
}

crate::flat::signals! {
    /// What the sensors read at one sample (logged as `sensors.*`).
    pub struct Reading {
        /// Motor encoder, rad.
        pub encoder_m: f64,
        /// Load encoder, rad (evaluation only).
        pub encoder_l: f64,
        /// Gyro rate, rad/s.
        pub gyro: f64,
        /// Specific force `[x, y]` of the accelerometer at `+r`, m/s^2.
        pub accel_plus: [f64; 2],
        /// Specific force `[x, y]` of the accelerometer at `-r`, m/s^2.
        pub accel_minus: [f64; 2],
    }
}

/// The sensor models and their random state (not `Clone`: a copy would
/// repeat the noise of the original).
#[derive(Debug)]
pub struct SensorModel {
    res_m: f64,
    res_l: f64,
    gyro: Normal<f64>,
    walk: Normal<f64>,
    accel: Normal<f64>,
    radius: f64,
    gravity: bool,
    ideal: bool,
    bias: f64,
    rng: StdRng,
}

impl SensorModel {
    /// The testbed's sensors with random seed `seed`.
    pub fn new(tb: &Testbed, seed: u64) -> Self {
        let s = &tb.sensors;
        let fs2 = (0.5 / tb.timing.dt).sqrt();
        let tau = 2.0 * std::f64::consts::PI;
        SensorModel {
            res_m: tau / f64::from(s.encoder_counts),
            res_l: tau / f64::from(s.load_encoder_counts),
            gyro: Normal::new(0.0, s.gyro_noise * fs2).expect("validated"),
            walk: Normal::new(0.0, s.gyro_bias_walk * tb.timing.dt.sqrt()).expect("validated"),
            accel: Normal::new(0.0, s.accel_noise * fs2).expect("validated"),
            radius: s.accel_radius,
            gravity: s.gravity_in_plane,
            ideal: s.ideal,
            bias: if s.ideal { 0.0 } else { s.gyro_bias },
            rng: StdRng::seed_from_u64(seed),
        }
    }

    /// Motor encoder resolution, rad.
    pub fn motor_resolution(&self) -> f64 {
        self.res_m
    }

    /// Reads every sensor at the plant state `x` with accelerations `f`.
    pub fn read(&mut self, x: &PlantState, f: &PlantForces) -> Reading {
        if self.ideal {
            return self.read_ideal(x, f);
        }
        self.bias += self.walk.sample(&mut self.rng);
        let (w, a, th) = (x.omega_l, f.alpha_l, x.theta_l);
        let (gx, gy) = if self.gravity {
            (GRAVITY * th.sin(), GRAVITY * th.cos())
        } else {
            (0.0, 0.0)
        };
        let mut accel = |r: f64| {
            [
                -r * w * w + gx + self.accel.sample(&mut self.rng),
                r * a + gy + self.accel.sample(&mut self.rng),
            ]
        };
        let accel_plus = accel(self.radius);
        let accel_minus = accel(-self.radius);
        Reading {
            encoder_m: (x.theta_m / self.res_m).floor() * self.res_m,
            encoder_l: (x.theta_l / self.res_l).floor() * self.res_l,
            gyro: w + self.bias + self.gyro.sample(&mut self.rng),
            accel_plus,
            accel_minus,
        }
    }

    fn read_ideal(&self, x: &PlantState, f: &PlantForces) -> Reading {
        let (w, a, th) = (x.omega_l, f.alpha_l, x.theta_l);
        let (gx, gy) = if self.gravity {
            (GRAVITY * th.sin(), GRAVITY * th.cos())
        } else {
            (0.0, 0.0)
        };
        let r = self.radius;
        Reading {
            encoder_m: x.theta_m,
            encoder_l: x.theta_l,
            gyro: w,
            accel_plus: [-r * w * w + gx, r * a + gy],
            accel_minus: [r * w * w + gx, -r * a + gy],
        }
    }
}

impl SensorModel {
    /// The sensors of `new` (an event changed them), keeping the random
    /// state: the noise levels, resolutions and geometry are `new`'s, and the
    /// gyro bias moves by the change of `sensors.gyro_bias` from `old`.
    pub fn retune(&mut self, old: &Testbed, new: &Testbed) {
        let bias = self.bias;
        let mut retuned = SensorModel::new(new, 0);
        std::mem::swap(&mut retuned.rng, &mut self.rng);
        *self = retuned;
        self.bias = if new.sensors.ideal {
            0.0
        } else {
            bias + new.sensors.gyro_bias - old.sensors.gyro_bias
        };
    }
}

/// One fault's samples: `[start, end)`, counted from the run's first sample.
#[derive(Debug, Clone, Copy)]
struct Window {
    start: u64,
    end: u64,
    fault: Fault,
    held: Option<f64>,
    /// `accel_stuck`: the readings held.
    held_accel: Option<([f64; 2], [f64; 2])>,
    /// `encoder_count_loss`: the last true reading and the counts lost.
    counted: Option<(f64, f64)>,
}

/// The testbed's faults ([`crate::world::scenario`]), applied to the readings
/// sample by sample.
#[derive(Debug, Clone)]
pub struct FaultInjector {
    windows: Vec<Window>,
    res_m: f64,
}

impl FaultInjector {
    /// The faults of `tb`'s events, for executions whose first samples
    /// (of `tb.timing.dt`, counted from the run's start) `start_of` gives.
    pub fn new(tb: &Testbed, start_of: &dyn Fn(u32) -> u64) -> Self {
        let dt = tb.timing.dt;
        let windows = tb
            .events
            .iter()
            .filter_map(|e| {
                let fault = e.fault?;
                let start = start_of(e.execution) + (e.at / dt).round() as u64;
                let end = match fault.duration() {
                    None => u64::MAX,
                    Some(d) => start + ((d / dt).round() as u64).max(1),
                };
                Some(Window {
                    start,
                    end,
                    fault,
                    held: None,
                    held_accel: None,
                    counted: None,
                })
            })
            .collect();
        FaultInjector {
            windows,
            res_m: 2.0 * std::f64::consts::PI / f64::from(tb.sensors.encoder_counts),
        }
    }

    /// Applies the faults active at `sample` to `r`.
    pub fn apply(&mut self, sample: u64, r: &mut Reading) {
        const BAD: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let bad = BAD[(sample % 3) as usize];
        for w in &mut self.windows {
            // the counts a dirty disc made the counter miss stay missed
            if let (Fault::EncoderCountLoss { .. }, Some((_, lost))) = (w.fault, w.counted) {
                if sample >= w.end {
                    r.encoder_m -= lost.trunc() * self.res_m;
                }
            }
            if sample < w.start || sample >= w.end {
                continue;
            }
            match w.fault {
                Fault::AccelStuck { .. } => {
                    let (p, m) = *w.held_accel.get_or_insert((r.accel_plus, r.accel_minus));
                    r.accel_plus = p;
                    r.accel_minus = m;
                }
                Fault::AccelBiasStep { bias, .. } => r.accel_plus[1] += bias,
                Fault::GyroBiasStep { bias, .. } => r.gyro += bias,
                Fault::EncoderCountLoss { fraction, .. } => {
                    let (last, lost) = w.counted.unwrap_or((r.encoder_m, 0.0));
                    // every 1/fraction-th count of the motion missed (the
                    // whole counts of the running sum)
                    let moved = ((r.encoder_m - last) / self.res_m).round();
                    let lost = lost + moved * fraction;
                    w.counted = Some((r.encoder_m, lost));
                    r.encoder_m -= lost.trunc() * self.res_m;
                }
                Fault::EncoderStuck { .. } => r.encoder_m = *w.held.get_or_insert(r.encoder_m),
                Fault::EncoderSpike { counts } => r.encoder_m += counts as f64 * self.res_m,
                Fault::NonFinite { sensor, .. } => {
                    use FaultSensor::*;
                    if matches!(sensor, Encoder | All) {
                        r.encoder_m = bad;
                    }
                    if matches!(sensor, Gyro | All) {
                        r.gyro = bad;
                    }
                    if matches!(sensor, Accel | All) {
                        r.accel_plus = [bad; 2];
                        r.accel_minus = [bad; 2];
                    }
                }
                Fault::GyroDropout { .. } => r.gyro = 0.0,
                Fault::AccelSaturation { limit, .. } => {
                    for a in r.accel_plus.iter_mut().chain(r.accel_minus.iter_mut()) {
                        *a = a.clamp(-limit, limit);
                    }
                }
                Fault::AccelDropout { .. } => {
                    r.accel_plus = [0.0; 2];
                    r.accel_minus = [0.0; 2];
                }
                Fault::TorqueDerating { .. } => {}
            }
        }
    }

    /// The torque limit's factor at `sample`: the smallest active derating,
    /// 1 without one.
    pub fn torque_factor(&self, sample: u64) -> f64 {
        self.windows
            .iter()
            .filter(|w| sample >= w.start && sample < w.end)
            .filter_map(|w| match w.fault {
                Fault::TorqueDerating { factor, .. } => Some(factor),
                _ => None,
            })
            .fold(1.0, f64::min)
    }
}
