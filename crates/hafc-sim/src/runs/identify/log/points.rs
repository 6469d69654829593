//! From a log's motion to the points a fit takes: its constant-speed
//! windows, or its moving samples binned by speed.

use super::*;

/// One constant-speed window of a log.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Start and end, s.
    pub t: [f64; 2],
    /// Samples averaged.
    pub samples: usize,
    /// Velocity: slope of position over the window, rad/s.
    pub velocity: f64,
    /// Mean friction torque, N m.
    pub torque: f64,
    /// Standard deviation of the friction torque over the window, N m.
    pub torque_std: f64,
    /// Mean magnitude of the gravity and inertia torque over the window,
    /// N m: the load the joint carried, the regressor of (31a).
    #[serde(default)]
    pub load: f64,
    /// The means of `sin` and `cos` of the joint angle over the window,
    /// referred to the log's side (divided by `N` on the motor side): the
    /// regressors of a gravity torque `G_s sin + G_c cos` in the fit
    /// (`None` where the joint angle is not known: a log of unknown side,
    /// or a motor-side log without its ratio).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<[f64; 2]>,
}

/// The constant-velocity windows of a differentiated log (module docs,
/// steps 4 and 5).
pub fn windows(m: &Motion, spec: &LogSpec) -> Vec<Window> {
    let n = m.time.len();
    // the speed noise of the differentiator on a quantised position: the
    // quantisation error (std q/sqrt(12)) through a slope fitted over w =
    // window/dt samples spanning the window, q / (window sqrt(w))
    let w = (spec.window / m.dt).max(1.0);
    let noise = m.quantum / (spec.window * w.sqrt());
    let v_min = (5.0 * noise).max(1e-9);
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let v0 = m.velocity[i];
        if v0.abs() < v_min {
            i += 1;
            continue;
        }
        let (mut j, mut sum) = (i, v0);
        while j + 1 < n
            && m.segment[j + 1] == m.segment[i]
            && m.velocity[j + 1] * v0 > 0.0
            && m.velocity[j + 1].abs() >= v_min
        {
            let mean = sum / (j - i + 1) as f64;
            if (m.velocity[j + 1] - mean).abs() > spec.tolerance * mean.abs() + 3.0 * noise {
                break;
            }
            j += 1;
            sum += m.velocity[j];
        }
        if m.time[j] - m.time[i] >= spec.min_duration {
            let trim = (j - i) / 10;
            let (a, b) = (i + trim, j - trim);
            // at most max_angle of the joint angle per window, in pieces of
            // equal length
            let span = m
                .to_joint
                .map_or(0.0, |n| (m.position[b] - m.position[a]).abs() / n);
            let pieces = ((span / spec.max_angle).ceil() as usize).clamp(1, (b + 1 - a) / 10 + 1);
            for p in 0..pieces {
                let lo = a + (b + 1 - a) * p / pieces;
                let hi = a + (b + 1 - a) * (p + 1) / pieces - 1;
                if let Some(w) = window(m, lo, hi) {
                    out.push(w);
                }
            }
        }
        i = j + 1;
    }
    out
}

fn window(m: &Motion, a: usize, b: usize) -> Option<Window> {
    let k = (b + 1 - a) as f64;
    if k < 3.0 {
        return None;
    }
    let t = &m.time[a..=b];
    let x = &m.position[a..=b];
    let tm = t.iter().sum::<f64>() / k;
    let xm = x.iter().sum::<f64>() / k;
    let stt: f64 = t.iter().map(|ti| (ti - tm) * (ti - tm)).sum();
    let stx: f64 = t.iter().zip(x).map(|(ti, xi)| (ti - tm) * (xi - xm)).sum();
    let f = &m.friction[a..=b];
    let mean = f.iter().sum::<f64>() / k;
    let var = f.iter().map(|y| (y - mean) * (y - mean)).sum::<f64>() / (k - 1.0);
    (stt > 0.0).then(|| Window {
        t: [m.time[a], m.time[b]],
        samples: b + 1 - a,
        velocity: stx / stt,
        torque: mean,
        torque_std: var.sqrt(),
        load: m.load[a..=b].iter().map(|l| l.abs()).sum::<f64>() / k,
        gravity: m.to_joint.map(|n| {
            let (sn, cs) = x.iter().fold((0.0, 0.0), |(a, b), xi| {
                let (s, c) = (xi / n).sin_cos();
                (a + s, b + c)
            });
            [sn / (k * n), cs / (k * n)]
        }),
    })
}

/// Whether a log's constant-speed windows suffice for the fit: at least 8,
/// in both directions, and reaching half the median speed of the log's
/// moving samples (a log that moves fast and holds a constant speed only
/// when slow is described by its samples); else `--fit auto` and `replay`
/// take the moving samples, [`sample_points`].
pub fn windows_suffice(w: &[Window], m: &Motion) -> bool {
    let mut moving: Vec<f64> = m
        .velocity
        .iter()
        .map(|v| v.abs())
        .filter(|v| *v > 0.0)
        .collect();
    moving.sort_by(f64::total_cmp);
    let median = moving.get(moving.len() / 2).copied().unwrap_or(0.0);
    let fastest = w.iter().fold(0.0f64, |a, x| a.max(x.velocity.abs()));
    w.len() >= 8
        && w.iter().any(|x| x.velocity > 0.0)
        && w.iter().any(|x| x.velocity < 0.0)
        && fastest >= 0.5 * median
}

/// Which samples a fit to the moving samples used, and why the others were
/// left out ([`sample_points`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleSelection {
    /// Samples in the log (after repeated time stamps were dropped).
    pub samples: usize,
    /// Left out: slower than the differentiator's noise floor (`5 q /
    /// (window sqrt(window / dt))`, as the windows' rule), rad/s.
    pub slow: usize,
    /// Left out: within `window` seconds after a reversal of the velocity
    /// (pre-sliding and the Stribeck transient, which the static map does
    /// not describe).
    pub after_reversal: usize,
    /// Used.
    pub used: usize,
    /// The speed below which samples were left out, rad/s.
    pub slowest: f64,
}

/// Speed bins per direction of [`sample_points`].
pub const SAMPLE_BINS: usize = 24;

/// Points from the moving samples themselves, for logs of excitation
/// trajectories, teleoperation or production cycles, which have few or no
/// constant-speed windows: the samples that move (faster than the
/// differentiator's noise floor, and not within `window` seconds after a
/// reversal: [`SampleSelection`]), in [`SAMPLE_BINS`] bins of equal count
/// per direction by speed; each bin is one point, its mean velocity and
/// friction torque (the torque less the modelled gravity and inertia
/// torques, as for the windows), the spread, the mean load and the gravity
/// regressors, as a [`Window`] (its `t` the bin's first and last sample
/// times, in the log's order). Nothing is invented: a direction with fewer
/// samples than bins gives one point per sample.
pub fn sample_points(m: &Motion, spec: &LogSpec) -> (Vec<Window>, SampleSelection) {
    let n = m.time.len();
    let w = (spec.window / m.dt).max(1.0);
    let noise = m.quantum / (spec.window * w.sqrt());
    let v_min = (5.0 * noise).max(1e-9);
    let mut sel = SampleSelection {
        samples: n,
        slow: 0,
        after_reversal: 0,
        used: 0,
        slowest: v_min,
    };
    let mut last_reversal: Option<f64> = None;
    let mut keep: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    for i in 0..n {
        // a segment's start counts as a reversal: its motion's history is
        // not in the log
        let new_segment = i == 0 || m.segment[i] != m.segment[i - 1];
        if new_segment || m.velocity[i] * m.velocity[i - 1] < 0.0 {
            last_reversal = Some(m.time[i]);
        }
        let v = m.velocity[i];
        if v.abs() < v_min {
            sel.slow += 1;
        } else if last_reversal.is_some_and(|t| m.time[i] - t < spec.window) {
            sel.after_reversal += 1;
        } else {
            keep[usize::from(v < 0.0)].push(i);
        }
    }
    sel.used = keep[0].len() + keep[1].len();
    let mut out = Vec::new();
    for mut idx in keep {
        idx.sort_by(|&a, &b| m.velocity[a].abs().total_cmp(&m.velocity[b].abs()));
        let bins = SAMPLE_BINS.min(idx.len());
        for b in 0..bins {
            let part = &idx[idx.len() * b / bins..idx.len() * (b + 1) / bins];
            let k = part.len() as f64;
            let mean = |f: &dyn Fn(usize) -> f64| part.iter().map(|&i| f(i)).sum::<f64>() / k;
            let torque = mean(&|i| m.friction[i]);
            let var = if part.len() > 1 {
                part.iter()
                    .map(|&i| (m.friction[i] - torque).powi(2))
                    .sum::<f64>()
                    / (k - 1.0)
            } else {
                0.0
            };
            let (first, last) = part
                .iter()
                .fold((usize::MAX, 0), |(a, b), &i| (a.min(i), b.max(i)));
            out.push(Window {
                t: [m.time[first], m.time[last]],
                samples: part.len(),
                velocity: mean(&|i| m.velocity[i]),
                torque,
                torque_std: var.sqrt(),
                load: mean(&|i| m.load[i].abs()),
                gravity: m.to_joint.map(|nj| {
                    [
                        mean(&|i| (m.position[i] / nj).sin()) / nj,
                        mean(&|i| (m.position[i] / nj).cos()) / nj,
                    ]
                }),
            });
        }
    }
    (out, sel)
}

/// The constant-speed points of a log, with the motion they came from.
pub fn points_from_log(log: &Log, spec: &LogSpec) -> Result<(Vec<Window>, Motion), SimError> {
    let m = motion(log, spec)?;
    let w = windows(&m, spec);
    Ok((w, m))
}

/// [`points_from_log`] on arrays (time s, position rad, torque N m), as
/// Python passes them.
pub fn points_from_arrays(
    time: &[f64],
    position: &[f64],
    torque: &[f64],
    spec: &LogSpec,
) -> Result<(Vec<Window>, Motion), SimError> {
    points_from_log(
        &Log {
            time: time.to_vec(),
            position: position.to_vec(),
            torque: torque.to_vec(),
            side: None,
            compare: Vec::new(),
        },
        spec,
    )
}
