//! From a read log to its motion: segments, the local quadratic
//! differentiator, and the friction torque at every sample.

use super::*;

/// The motion and friction torque at every sample of a log.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Motion {
    /// Time, s.
    pub time: Vec<f64>,
    /// Position, rad.
    pub position: Vec<f64>,
    /// Velocity (local quadratic fit), rad/s.
    pub velocity: Vec<f64>,
    /// Acceleration (local quadratic fit), rad/s^2.
    pub acceleration: Vec<f64>,
    /// Torque less gravity and inertia torque, N m.
    pub friction: Vec<f64>,
    /// The gravity and inertia torque removed, N m (the log's side): the
    /// torque the joint transmits besides its friction.
    pub load: Vec<f64>,
    /// Segment of each sample (a new one after each interruption and each
    /// restart of the time).
    pub segment: Vec<u32>,
    /// Median time step, s.
    pub dt: f64,
    /// Smallest position step seen (the encoder's quantum, for a quantised
    /// log), rad.
    pub quantum: f64,
    /// Where the log's time started again (several recordings in one
    /// file): each begins a segment.
    pub restarts: u32,
    /// Interruptions (a time step above three times the median): each
    /// begins a segment.
    pub gaps: u32,
    /// Samples dropped because their time stamp repeated the previous one.
    pub duplicates: u32,
    /// The factor from the log's angle to the joint's (`N` on the motor
    /// side, 1 on the joint side; `None`: a motor-side log without its
    /// gear ratio, or a log of unknown side).
    pub to_joint: Option<f64>,
    /// The log's other friction predictions at the same samples (N m, with
    /// the torque's sign), by column name ([`Columns::compare`]).
    pub compare: Vec<(String, Vec<f64>)>,
}

/// Refuses a log too short, of unequal columns, or with a value that is
/// not finite.
fn check(log: &Log) -> Result<(), SimError> {
    let n = log.time.len();
    if n < 10 || log.position.len() != n || log.torque.len() != n {
        return Err(SimError::invalid(
            "log",
            format!(
                "{n} time stamps, {} positions, {} torques: at least 10 samples of each, as many of each",
                log.position.len(),
                log.torque.len()
            ),
        ));
    }
    if let Some((c, _)) = log.compare.iter().find(|(_, x)| x.len() != n) {
        return Err(SimError::invalid(
            "compare",
            format!("the column {c:?} has not one value per sample ({n})"),
        ));
    }
    if let Some((c, i)) = log
        .compare
        .iter()
        .find_map(|(c, x)| x.iter().position(|v| !v.is_finite()).map(|i| (c, i)))
    {
        return Err(SimError::invalid(
            "compare",
            format!("sample {i}: the prediction {c:?} is not finite"),
        ));
    }
    for (k, name) in [
        (&log.time, "time"),
        (&log.position, "position"),
        (&log.torque, "torque"),
    ] {
        if let Some(i) = k.iter().position(|x| !x.is_finite()) {
            return Err(SimError::invalid(
                "log",
                format!("sample {i}: the {name} is not finite"),
            ));
        }
    }
    Ok(())
}

/// The log without the samples whose time stamp repeats the previous one
/// (and how many were dropped), its torques taken with `torque_sign`.
fn deduplicated(log: &Log, torque_sign: f64) -> (Log, u32) {
    let keep: Vec<usize> = (0..log.time.len())
        .filter(|&i| i == 0 || log.time[i] != log.time[i - 1])
        .collect();
    let pick = |x: &[f64], scale: f64| keep.iter().map(|&i| scale * x[i]).collect();
    let kept = Log {
        time: pick(&log.time, 1.0),
        position: pick(&log.position, 1.0),
        torque: pick(&log.torque, torque_sign),
        side: log.side,
        compare: log
            .compare
            .iter()
            .map(|(c, x)| (c.clone(), pick(x, torque_sign)))
            .collect(),
    };
    (kept, (log.time.len() - keep.len()) as u32)
}

/// The median step, and each sample's segment: a new one after each
/// interruption (a step over three medians) and each restart of the time;
/// with the counts of restarts and gaps.
fn segments(time: &[f64]) -> Result<(f64, Vec<u32>, u32, u32), SimError> {
    let mut steps: Vec<f64> = time
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return Err(SimError::invalid(
            "log",
            "the time never increases from one sample to the next",
        ));
    }
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let mut segment = vec![0u32; time.len()];
    let (mut restarts, mut gaps) = (0u32, 0u32);
    for i in 1..time.len() {
        let step = time[i] - time[i - 1];
        let (restart, gap) = (step < 0.0, step > 3.0 * dt);
        restarts += u32::from(restart);
        gaps += u32::from(gap);
        segment[i] = segment[i - 1] + u32::from(restart || gap);
    }
    Ok((dt, segment, restarts, gaps))
}

/// Velocity and acceleration at every sample: the local quadratic over
/// `window` seconds centred on it, within its segment.
fn differentiated(log: &Log, segment: &[u32], window: f64) -> (Vec<f64>, Vec<f64>) {
    let n = log.time.len();
    let half = 0.5 * window;
    let (mut velocity, mut acceleration) = (vec![0.0; n], vec![0.0; n]);
    let (mut a, mut b) = (0, 0);
    for i in 0..n {
        while log.time[i] - log.time[a] > half || segment[a] != segment[i] {
            a += 1;
        }
        while b + 1 < n && log.time[b + 1] - log.time[i] <= half && segment[b + 1] == segment[i] {
            b += 1;
        }
        (velocity[i], acceleration[i]) = local_quadratic(
            &log.time[a..=b],
            &log.position[a..=b],
            log.time[i],
            log.position[i],
        );
    }
    (velocity, acceleration)
}

/// Differentiates a log and removes the modelled gravity and inertia
/// torques (module docs, steps 1-3).
pub fn motion(log: &Log, spec: &LogSpec) -> Result<Motion, SimError> {
    spec.validate()?;
    check(log)?;
    // a repeated time stamp: the sample is dropped; a time below the
    // previous one: a new recording, a new segment
    let (log, duplicates) = deduplicated(log, spec.torque_sign);
    let n = log.time.len();
    let side = spec.side.or(log.side);
    let to_joint = match (side, spec.ratio) {
        (Some(Side::Joint), _) => Some(1.0),
        (Some(Side::Motor), r) => r,
        (None, _) => None,
    };
    let gravity_to_joint = match side {
        _ if spec.gravity == 0.0 => 1.0,
        Some(_) => to_joint.ok_or_else(|| {
            SimError::invalid(
                "ratio",
                "a gravity torque on a motor-side log needs the gear ratio (--ratio)",
            )
        })?,
        None => {
            return Err(SimError::invalid(
                "side",
                "a gravity torque needs the log's side (--side motor|joint, or a motor_/joint_ position column)",
            ))
        }
    };
    let (dt, segment, restarts, gaps) = segments(&log.time)?;
    let quantum = log
        .position
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let (velocity, acceleration) = differentiated(&log, &segment, spec.window);
    let load: Vec<f64> = (0..n)
        .map(|i| {
            let joint = log.position[i] / gravity_to_joint;
            let gravity = spec.gravity * (joint - spec.angle_down).sin() / gravity_to_joint;
            gravity + spec.inertia * acceleration[i]
        })
        .collect();
    let friction = (0..n).map(|i| log.torque[i] - load[i]).collect();
    Ok(Motion {
        time: log.time.clone(),
        position: log.position.clone(),
        velocity,
        acceleration,
        friction,
        load,
        segment,
        dt,
        quantum: if quantum.is_finite() { quantum } else { 0.0 },
        restarts,
        gaps,
        duplicates,
        to_joint,
        compare: log.compare,
    })
}

/// Slope and twice the curvature of the least-squares quadratic through
/// `(t, x)` around `(t0, x0)`; a line where three samples cannot carry a
/// curvature, zero where there is a single sample.
fn local_quadratic(t: &[f64], x: &[f64], t0: f64, x0: f64) -> (f64, f64) {
    let mut s = [0.0; 5];
    let mut r = [0.0; 3];
    for (&ti, &xi) in t.iter().zip(x) {
        let (d, y) = (ti - t0, xi - x0);
        let mut p = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += p;
            if k < 3 {
                r[k] += p * y;
            }
            p *= d;
        }
    }
    if t.len() >= 5 {
        let m = nalgebra::Matrix3::new(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4]);
        if let Some(c) = m.lu().solve(&nalgebra::Vector3::new(r[0], r[1], r[2])) {
            if c.iter().all(|v| v.is_finite()) {
                return (c[1], 2.0 * c[2]);
            }
        }
    }
    let det = s[0] * s[2] - s[1] * s[1];
    if t.len() >= 2 && det > 0.0 {
        ((s[0] * r[1] - s[1] * r[0]) / det, 0.0)
    } else {
        (0.0, 0.0)
    }
}
