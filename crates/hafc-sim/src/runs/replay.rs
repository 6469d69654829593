//! The observers on a recorded log: FF-A (27), FB-A (16)-(18) and FF-S
//! (31) run offline on a motor log (position, torque command), each
//! predicting the friction torque sample by sample. This is how the method
//! is evaluated on a joint without flashing firmware.
//!
//! # What each observer sees
//! The log's friction torque `F` at each sample is the torque less the
//! modelled gravity and inertia torques ([`crate::runs::identify::log::Motion`]).
//! Offline there is no closed loop to produce the sliding variable `p` that
//! drives (16)-(18), so it comes from the closed loop of Theorem 1 with the
//! load term left out, (23): `Jm p' = -h p + (Fhat - F)`, `h = k_v - Jm k_s`
//! from (21), with the testbed's (the joint's) `Jm`, `k_v` and `k_s`, and
//! stepped exactly over each sample (`Fhat - F` held). It is the `p` the
//! observer would see if the rest of the loop were ideal: positive while
//! `Fhat` exceeds the friction, so that (16) lowers `Khat` along `Phihat`.
//!
//! - FF-A takes the desired motor speed; offline, the smoothed speed of the
//!   log (its local quadratic fit) stands for it.
//! - FB-A takes the measured speed as firmware has it: the backward
//!   difference of the position.
//! - FF-S is the identified map (31) at the smoothed speed; it does not
//!   adapt.
//!
//! Both adaptive observers start, as in the paper, at half of the
//! identified values ([`crate::control::setup::compensator`]). From an output-error
//! fit (`--dynamic`, [`crate::runs::identify::dynamic`]) they start from its map
//! and half its `sigma1`, with the joint's nominal `beta` (its gains are
//! tuned for that `beta`); the fitted model itself, its `sigma0` and all,
//! is replayed beside them as `LuGre`, fixed.
//!
//! Each sample's step of the virtual loop is the log's own (irregular
//! stamps are taken as they are); the observers' discretisation takes the
//! median step.
//!
//! # Other models' predictions
//! Prediction columns the log carries (`--compare`, [`crate::runs::identify::log::Columns::compare`])
//! are scored exactly as the observers are, on the same samples (after the
//! repeated stamps are dropped), over the log, its second half and per
//! speed band: a leaderboard on equal terms. A model fitted to the same log
//! (the observers' starting map, `LuGre`) has seen those samples; a
//! published model may not have: say which when comparing.
//! After an interruption in the log (a gap) their internal states and `p`
//! restart at rest; `Khat`, what they learned, is kept.
//!
//! # What is reported
//! For each: the RMS prediction error `Fhat - F` over the whole log and over
//! its second half (after most of the adaptation), per speed band, and for
//! the adaptive ones `Khat` at the start and the end, and the time after
//! which each of its elements stays within 5 % of its final value. The RMS of `F` itself (no
//! compensation) is the reference.

use crate::control::map::FrictionMap;
use crate::error::SimError;
use crate::runs::identify::log::{points_from_log, Log, LogSpec, Motion};
use crate::runs::identify::{DynamicFit, Model, Side, StaticFit};
use crate::world::testbed::Testbed;
use hafc_core::feedforward::StaticMap;
use hafc_core::Scheme;
use serde::Serialize;

/// The RMS prediction error in one band of speeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpeedBand {
    /// Band `[lo, hi)` of `|v|`, rad/s.
    pub speed: [f64; 2],
    /// Samples in the band.
    pub samples: usize,
    /// RMS of `Fhat - F`, N m.
    pub rms: f64,
}

/// One observer's replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObserverReplay {
    /// `"FF-A"`, `"FB-A"`, `"FF-S"` or `"none"` (no compensation: `Fhat = 0`).
    pub scheme: String,
    /// RMS of `Fhat - F` over the log, N m.
    pub rms: f64,
    /// The same over the log's second half, N m.
    pub rms_second_half: f64,
    /// Per speed band.
    pub bands: Vec<SpeedBand>,
    /// `Khat` at the start, for the adaptive observers.
    pub k_hat_initial: Option<[f64; 3]>,
    /// `Khat` at the end.
    pub k_hat_final: Option<[f64; 3]>,
    /// Time after which every element of `Khat` stays within 5 % of its
    /// final value (of its start where it ends at 0), s (from the start of
    /// the log).
    pub k_hat_settled: Option<f64>,
    /// Where the prediction first left the finite numbers (the observer's
    /// adaptation unstable at the log's step with these gains), s from the
    /// start of the log; its RMS figures are then infinite.
    pub diverged_at: Option<f64>,
    /// `Fhat` at every sample, N m.
    #[serde(skip)]
    pub f_hat: Vec<f64>,
    /// `Khat` at every sample (adaptive observers).
    #[serde(skip)]
    pub k_hat: Vec<[f64; 3]>,
}

/// The replay of a log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Replay {
    /// Samples.
    pub samples: usize,
    /// The observers' sample time (the log's median step), s.
    pub dt: f64,
    /// The map the observers started from (motor side).
    pub map: FrictionMap,
    /// `h` of (21) in the virtual loop, N m s/rad.
    pub h: f64,
    /// No compensation, then FF-A, FB-A and FF-S, and `LuGre` (the
    /// output-error fit's model, fixed) where the replay started from it.
    pub observers: Vec<ObserverReplay>,
    /// The output-error fit the observers started from, if they did.
    pub dynamic: Option<DynamicFit>,
    /// The log's own prediction columns (`--compare`), scored on the same
    /// samples as the observers.
    pub compared: Vec<ObserverReplay>,
    /// The factor from the torques here (motor side) to the log's side:
    /// `N` for a joint-side log, 1 for a motor-side one. The table prints
    /// its figures on the log's side.
    pub to_log_side: f64,
}

/// Runs FF-A, FB-A and FF-S over the motion `m` of a motor-side log, with
/// the joint's gains from `tb` and the identified motor-side map `map`
/// (module docs).
pub fn replay(
    tb: &Testbed,
    map: &FrictionMap,
    m: &Motion,
    dynamic: Option<&DynamicFit>,
) -> Result<Replay, SimError> {
    let n = m.time.len();
    if n < 10 {
        return Err(SimError::invalid("log", "fewer than 10 samples"));
    }
    let dt = m.dt;
    // from the output-error fit: its map and half of its sigma1; the
    // nominal beta stays the joint's, for which its gains are tuned (the
    // fitted model itself, sigma0 and all, is scored as `LuGre`)
    let map = dynamic.map_or(map, |d| &d.map);
    let mut cfg = crate::control::setup::compensator(tb, Scheme::FfA, map)?;
    if let Some(d) = dynamic {
        cfg.observer.initial.sigma1 = d.sigma1 / 2.0;
    }
    let lugre = cfg.lugre.try_build()?;
    let obs = cfg.observer.try_build(lugre, dt)?;
    let table = StaticMap::try_new(cfg.static_sigma2)?;
    // the map's direction offset (31b), beside each scheme's Fhat
    let b = cfg.offset.try_build(Scheme::FfA)?.torque();
    let j_m = tb.drive.j_m;
    let h = tb.controller.k_v - j_m * tb.observer.k_s;
    if h.is_nan() || h <= 0.0 {
        return Err(SimError::invalid(
            "controller.k_v",
            format!(
                "must exceed drive.j_m * observer.k_s = {:.3e} for the loop of (21) (h = k_v - Jm k_s is {h:.3e})",
                j_m * tb.observer.k_s
            ),
        ));
    }
    // (23) without the load term, exact over each sample's own step (the
    // stamps may be irregular) with Fhat - F held
    let exact = |step: f64| {
        let decay = (-h * step / j_m).exp();
        (decay, (1.0 - decay) / h)
    };
    let (mut ff, mut fb) = (obs.feedforward_state(), obs.feedback_state());
    let (mut p_ff, mut p_fb) = (0.0, 0.0);
    let mut out: [Vec<f64>; 4] = Default::default();
    let (mut k_ff, mut k_fb) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        let restart = k == 0 || m.segment[k] != m.segment[k - 1];
        if restart {
            (ff.z_d, fb.z0, fb.z1, fb.z2, p_ff, p_fb) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        }
        let v = m.velocity[k];
        let v_fb = if restart {
            0.0
        } else {
            (m.position[k] - m.position[k - 1]) / (m.time[k] - m.time[k - 1])
        };
        let f = m.friction[k];
        // a motor-side log carries no transmitted torque: the load-torque term (7a) is left out
        let mut e_ff = obs.step_feedforward(&mut ff, v, None, p_ff, true).f_hat;
        let mut e_fb = obs.step_feedback(&mut fb, v_fb, None, p_fb, true).f_hat;
        let mut e_table = table.f_hat(&lugre, v);
        if let Some(b) = b {
            e_ff += b;
            e_fb += b;
            e_table += b;
        }
        let step = if k + 1 < n && m.segment[k + 1] == m.segment[k] {
            m.time[k + 1] - m.time[k]
        } else {
            dt
        };
        let (decay, gain) = exact(step);
        p_ff = decay * p_ff + gain * (e_ff - f);
        p_fb = decay * p_fb + gain * (e_fb - f);
        out[0].push(0.0);
        out[1].push(e_ff);
        out[2].push(e_fb);
        out[3].push(e_table);
        k_ff.push(ff.k_hat.into());
        k_fb.push(fb.k_hat.into());
    }
    let k0: [f64; 3] = obs.k_initial().into();
    let mut names = vec!["none", "FF-A", "FB-A", "FF-S"];
    let mut out = out.to_vec();
    let mut ks = vec![None, Some(k_ff), Some(k_fb), None];
    if let Some(d) = dynamic {
        names.push("LuGre");
        out.push(d.predict(m));
        ks.push(None);
    }
    let observers = names
        .iter()
        .zip(out)
        .zip(ks.iter_mut())
        .map(|((name, f_hat), k)| {
            let k = k.take();
            summarise(name, m, f_hat, k, k0)
        })
        .collect();
    // the log's own predictions, scored on the same samples
    let compared = m
        .compare
        .iter()
        .map(|(c, x)| summarise(c, m, x.clone(), None, k0))
        .collect();
    Ok(Replay {
        samples: n,
        dt,
        map: *map,
        h,
        observers,
        dynamic: dynamic.cloned(),
        compared,
        to_log_side: 1.0,
    })
}

/// A log on the motor side: a joint-side one converted through the gear
/// ratio `n` (position `N theta_j`, torque `tau_j / N`, inertia `J / N^2`).
fn on_motor_side(log: Log, spec: LogSpec, n: f64) -> (Log, LogSpec) {
    match spec.side {
        Some(Side::Joint) => (
            Log {
                position: log.position.iter().map(|x| x * n).collect(),
                torque: log.torque.iter().map(|x| x / n).collect(),
                compare: log
                    .compare
                    .iter()
                    .map(|(c, x)| (c.clone(), x.iter().map(|x| x / n).collect()))
                    .collect(),
                side: Some(Side::Motor),
                ..log
            },
            LogSpec {
                side: Some(Side::Motor),
                ratio: Some(n),
                inertia: spec.inertia / (n * n),
                ..spec
            },
        ),
        _ => (
            log,
            LogSpec {
                ratio: Some(n),
                ..spec
            },
        ),
    }
}

/// What [`replay_log`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct LogReplay {
    /// The replay.
    pub replay: Replay,
    /// The log's motion, on the motor side.
    pub motion: Motion,
    /// The inertia subtracted, kg m^2 (motor side).
    pub inertia: f64,
    /// The fit of the log's constant-speed windows (or moving samples),
    /// where no map was given.
    pub fit: Option<StaticFit>,
    /// Whether that fit took the moving samples.
    pub from_samples: bool,
}

/// [`replay`] on a recorded log of the joint `tb` describes: the log's side
/// (from `spec` or its header) must be known, a joint-side log is referred
/// to the motor side through `drive.n`; `inertia` (on the log's side)
/// defaults to the testbed's rigid-body `Jm + Jl/N^2`; without `map`, the
/// map is fitted to the log's own constant-speed windows (or its moving
/// samples, where the windows do not suffice). With `dynamic`, the LuGre
/// model is fitted to the log by output error from that map
/// ([`crate::runs::identify::dynamic`]) and the observers start from it.
pub fn replay_log(
    tb: &Testbed,
    log: Log,
    spec: LogSpec,
    inertia: Option<f64>,
    map: Option<FrictionMap>,
    dynamic: bool,
) -> Result<LogReplay, SimError> {
    tb.validate()?;
    let n = tb.drive.n;
    if let Some(r) = spec.ratio {
        if (r - n).abs() > 1e-9 * n {
            return Err(SimError::invalid(
                "ratio",
                format!("{r}, but the testbed (the joint) has drive.n = {n}"),
            ));
        }
    }
    let side = match (spec.side, log.side) {
        (Some(a), Some(b)) if a != b => {
            return Err(SimError::invalid(
                "side",
                format!("{a}, but the log's header says {b}"),
            ))
        }
        (a, b) => a.or(b).ok_or_else(|| {
            SimError::invalid(
                "side",
                "the log's side is needed (the observers are motor-side): motor or joint, or a motor_/joint_ position column",
            )
        })?,
    };
    let rigid = tb.drive.j_m + tb.drive.j_l / (n * n);
    let spec = LogSpec {
        side: Some(side),
        inertia: match (inertia, side) {
            (Some(j), _) => j,
            (None, Side::Motor) => rigid,
            (None, Side::Joint) => rigid * n * n,
        },
        ..spec
    };
    let (log, spec) = on_motor_side(log, spec, n);
    let (windows, motion) = points_from_log(&log, &spec)?;
    let mut from_samples = false;
    let (map, fit) = match map {
        Some(m) => (m, None),
        None => {
            // the constant-speed windows, or where they are too few or in
            // one direction the moving samples binned by speed (as
            // `identify --fit auto`)
            let points = if !crate::runs::identify::log::windows_suffice(&windows, &motion) {
                from_samples = true;
                crate::runs::identify::log::sample_points(&motion, &spec).0
            } else {
                windows
            };
            let (v, u): (Vec<f64>, Vec<f64>) =
                points.iter().map(|w| (w.velocity, w.torque)).unzip();
            let f = crate::runs::identify::fit_static_map(&v, &u)?;
            (f.static_map(), Some(f))
        }
    };
    let dynamic = if dynamic {
        let model = fit.as_ref().map_or(
            if map.fs > map.fc {
                Model::Stribeck
            } else {
                Model::CoulombViscous
            },
            |f| f.model,
        );
        Some(crate::runs::identify::fit_dynamic_from(
            &motion, &map, model,
        )?)
    } else {
        None
    };
    let mut r = replay(tb, &map, &motion, dynamic.as_ref())?;
    if side == Side::Joint {
        r.to_log_side = n;
    }
    Ok(LogReplay {
        replay: r,
        motion,
        inertia: spec.inertia,
        fit,
        from_samples,
    })
}

fn rms(x: impl Iterator<Item = f64>) -> f64 {
    let (s, c) = x.fold((0.0, 0usize), |(s, c), e| (s + e * e, c + 1));
    if c == 0 {
        0.0
    } else {
        (s / c as f64).sqrt()
    }
}

fn summarise(
    name: &str,
    m: &Motion,
    f_hat: Vec<f64>,
    k_hat: Option<Vec<[f64; 3]>>,
    k0: [f64; 3],
) -> ObserverReplay {
    let n = f_hat.len();
    let err = |k: usize| f_hat[k] - m.friction[k];
    // eight bands of |v|, log-spaced between the slowest and the fastest
    // moving sample (below 1 % of the fastest: the band of rest)
    let fastest = m.velocity.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let slow = 0.01 * fastest;
    let mut edges = vec![0.0, slow];
    edges.extend((1..=8).map(|i| slow * (fastest / slow).powf(f64::from(i) / 8.0)));
    let last = edges.len() - 2;
    let bands = edges
        .windows(2)
        .enumerate()
        .map(|(b, w)| {
            let inside: Vec<usize> = (0..n)
                .filter(|&k| {
                    let s = m.velocity[k].abs();
                    s >= w[0] && (s < w[1] || (b == last && s <= w[1]))
                })
                .collect();
            SpeedBand {
                speed: [w[0], w[1]],
                samples: inside.len(),
                rms: rms(inside.iter().map(|&k| err(k))),
            }
        })
        .collect();
    let (k_hat_final, k_hat_settled) = match &k_hat {
        Some(k) if !k.is_empty() => {
            let fin = k[n - 1];
            // each element within 5 % of its own final value (of its start
            // where it ends at 0): the elements differ by orders of
            // magnitude, and a norm would see only the largest
            let tol: [f64; 3] = std::array::from_fn(|i| {
                0.05 * if fin[i] != 0.0 {
                    fin[i].abs()
                } else {
                    k0[i].abs()
                }
            });
            let far = |a: &[f64; 3]| (0..3).any(|i| (a[i] - fin[i]).abs() > tol[i]);
            let settled = match (0..n).rev().find(|&i| far(&k[i])) {
                Some(i) if i + 1 < n => m.time[i + 1] - m.time[0],
                Some(_) => m.time[n - 1] - m.time[0],
                None => 0.0,
            };
            (Some(fin), Some(settled))
        }
        _ => (None, None),
    };
    let diverged_at = f_hat
        .iter()
        .position(|x| !x.is_finite())
        .map(|k| m.time[k] - m.time[0]);
    ObserverReplay {
        diverged_at,
        scheme: name.into(),
        rms: rms((0..n).map(err)),
        rms_second_half: rms((n / 2..n).map(err)),
        bands,
        k_hat_initial: k_hat.as_ref().map(|_| k0),
        k_hat_final,
        k_hat_settled,
        f_hat,
        k_hat: k_hat.unwrap_or_default(),
    }
}

impl Replay {
    /// The table the command line prints: each observer's and each compared
    /// column's RMS error, N m on the log's side, over the log and its
    /// second half, then the RMS per speed band.
    pub fn table(&self) -> String {
        let none = self.observers[0].rms;
        let f = self.to_log_side;
        let side = if f == 1.0 { "" } else { " (joint side)" };
        let mut s = format!(
            "{:<18} {:>14} {:>12} {:>18}   {}\n",
            format!("N m{side}"),
            "RMS error",
            "explained",
            "2nd half RMS",
            "Khat: start -> end (settled after)"
        );
        for o in self.observers.iter().chain(&self.compared) {
            let k = match (o.k_hat_initial, o.k_hat_final, o.k_hat_settled) {
                (Some(a), Some(b), Some(t)) => format!(
                    "[{:.3e}, {:.3e}, {:.3e}] -> [{:.3e}, {:.3e}, {:.3e}] ({t:.1} s)",
                    a[0], a[1], a[2], b[0], b[1], b[2]
                ),
                _ => String::new(),
            };
            let explained = if none > 0.0 {
                format!(
                    "{:+.1} %",
                    crate::runs::experiment::improvement(o.rms, none)
                )
            } else {
                "-".into()
            };
            if let Some(t) = o.diverged_at {
                s.push_str(&format!(
                    "{:<18} {:>14} {:>12} {:>18}   diverged at {t:.2} s: its adaptation is not stable at the log's step with these gains\n",
                    o.scheme, "-", "-", "-"
                ));
                continue;
            }
            s.push_str(&format!(
                "{:<18} {:>14.4e} {:>12} {:>18.4e}   {k}\n",
                o.scheme,
                o.rms * f,
                explained,
                o.rms_second_half * f
            ));
        }
        // per speed band: the bands are the same for every row
        let bands = &self.observers[0].bands;
        s.push_str(&format!("\n{:<18}", "RMS by |v| rad/s"));
        for b in bands {
            s.push_str(&format!(" {:>10}", format!("<{:.2e}", b.speed[1])));
        }
        s.push_str(&format!("\n{:<18}", "samples"));
        for b in bands {
            s.push_str(&format!(" {:>10}", b.samples));
        }
        s.push('\n');
        for o in self.observers.iter().chain(&self.compared) {
            s.push_str(&format!("{:<18}", o.scheme));
            for b in &o.bands {
                if b.samples == 0 {
                    s.push_str(&format!(" {:>10}", "-"));
                } else {
                    s.push_str(&format!(" {:>10.3e}", b.rms * f));
                }
            }
            s.push('\n');
        }
        s
    }
}
