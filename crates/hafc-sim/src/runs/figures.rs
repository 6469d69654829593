//! SVG figures in the spirit of the paper's Figures 7-11.

use crate::error::SimError;
use crate::runs::experiment::SchemeRun;
use hafc_core::Scheme;
use plotters::prelude::*;
use std::path::Path;

const COLORS: [RGBColor; 8] = [
    RGBColor(120, 120, 120),
    RGBColor(230, 120, 0),
    RGBColor(0, 110, 200),
    RGBColor(0, 150, 60),
    RGBColor(200, 30, 40),
    RGBColor(120, 60, 170),
    RGBColor(150, 100, 40),
    RGBColor(0, 170, 170),
];

/// One named line.
pub struct Series {
    /// Legend.
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Draw markers instead of a line.
    pub markers: bool,
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-12 * (1.0 + hi.abs()));
    (lo - pad, hi + pad)
}

/// A line chart written to `path`.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), SimError> {
    let err = |e: String| SimError::Log {
        path: path.to_path_buf(),
        message: e,
    };
    let root = SVGBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (x0, x1) = range(series.iter().flat_map(|s| s.x.iter().copied()));
    let (y0, y1) = range(series.iter().flat_map(|s| s.y.iter().copied()));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .y_label_formatter(&|v| format!("{v:.2e}"))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for (i, s) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let points = s.x.iter().copied().zip(s.y.iter().copied());
        let drawn = if s.markers {
            chart.draw_series(points.map(|p| Circle::new(p, 4, color.filled())))
        } else {
            chart.draw_series(LineSeries::new(points, color.stroke_width(2)))
        };
        drawn
            .map_err(|e| err(e.to_string()))?
            .label(s.name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Writes every figure of a reproduction into `dir`; returns the file names.
pub fn write_all(dir: &Path, runs: &[SchemeRun]) -> Result<Vec<String>, SimError> {
    let mut files = Vec::new();
    let mut emit = |name: &str, title: &str, xl: &str, yl: &str, s: &[Series]| {
        line_chart(&dir.join(name), title, xl, yl, s)?;
        files.push(name.to_string());
        Ok::<(), SimError>(())
    };
    let last = |f: fn(&crate::runs::experiment::Traces) -> &Vec<f64>| -> Vec<Series> {
        runs.iter()
            .map(|r| Series {
                name: r.scheme.name().into(),
                x: r.last.t.clone(),
                y: f(&r.last).clone(),
                markers: false,
            })
            .collect()
    };
    emit(
        "load_error.svg",
        "Load error th_l - th_ld, last execution",
        "time in execution (s)",
        "rad",
        &last(|t| &t.e_l),
    )?;
    emit(
        "motor_error.svg",
        "Motor error th_m - th_md, last execution",
        "time in execution (s)",
        "rad",
        &last(|t| &t.e_m),
    )?;
    let adaptive: Vec<&SchemeRun> = runs
        .iter()
        .filter(|r| matches!(r.scheme, Scheme::FbA | Scheme::FfA | Scheme::Hybrid))
        .collect();
    adaptive_figures(&adaptive, &mut emit)?;
    if let Some(h) = runs.iter().find(|r| r.scheme == Scheme::Hybrid) {
        hybrid_figures(h, &mut emit)?;
    }
    Ok(files)
}

/// A figure's writer: file name, title, axis labels, series.
type Emit<'a> = dyn FnMut(&str, &str, &str, &str, &[Series]) -> Result<(), SimError> + 'a;

/// The adaptive schemes' friction estimates in the last execution and their
/// `Khat` per execution.
fn adaptive_figures(adaptive: &[&SchemeRun], emit: &mut Emit<'_>) -> Result<(), SimError> {
    let Some(first) = adaptive.first() else {
        return Ok(());
    };
    let mut s = vec![Series {
        name: "true F (motor side)".into(),
        x: first.last.t.clone(),
        y: first.last.f_true.clone(),
        markers: false,
    }];
    for r in adaptive {
        s.push(Series {
            name: format!("Fhat {}", r.scheme.name()),
            x: r.last.t.clone(),
            y: r.last.f_hat.clone(),
            markers: false,
        });
    }
    emit(
        "friction.svg",
        "Friction and its estimates, last execution",
        "time in execution (s)",
        "N m",
        &s,
    )?;
    let execs: Vec<Vec<f64>> = adaptive
        .iter()
        .map(|r| (1..=r.executions.len()).map(|k| k as f64).collect())
        .collect();
    for (idx, name, what) in [
        (0usize, "k0_hat.svg", "k0hat = sigma1 + sigma2"),
        (1, "k1_hat.svg", "k1hat = sigma0"),
    ] {
        let s: Vec<Series> = adaptive
            .iter()
            .zip(&execs)
            .map(|(r, x)| Series {
                name: r.scheme.name().into(),
                x: x.clone(),
                y: r.executions.iter().map(|e| e.k_hat[idx]).collect(),
                markers: false,
            })
            .collect();
        emit(
            name,
            &format!("{what} at the end of each execution"),
            "execution",
            "",
            &s,
        )?;
    }
    Ok(())
}

/// Hybrid's load-side terms and its supervisor.
fn hybrid_figures(h: &SchemeRun, emit: &mut Emit<'_>) -> Result<(), SimError> {
    let x: Vec<f64> = (1..=h.executions.len()).map(|k| k as f64).collect();
    emit(
        "r_hat_l.svg",
        "Hybrid: rhat_l at the end of each execution",
        "execution",
        "",
        &[Series {
            name: "rhat_l".into(),
            x: x.clone(),
            y: h.executions.iter().map(|e| e.r_hat_l).collect(),
            markers: false,
        }],
    )?;
    emit(
        "f_hat_l.svg",
        "Hybrid: load friction estimate fhat_l, last execution",
        "time in execution (s)",
        "N m",
        &[Series {
            name: "fhat_l".into(),
            x: h.last.t.clone(),
            y: h.last.f_hat_l.clone(),
            markers: false,
        }],
    )?;
    let theta: Vec<f64> = h.executions.iter().map(|e| e.theta_m).collect();
    let (q1_x, q1_y): (Vec<f64>, Vec<f64>) = h
        .executions
        .iter()
        .enumerate()
        .filter(|(_, e)| e.mode == "q1")
        .map(|(k, e)| ((k + 1) as f64, e.theta_m))
        .unzip();
    emit(
        "supervisor.svg",
        "Hybrid: Theta_m,k (30) per execution and the executions run in q1",
        "execution",
        "rad",
        &[
            Series {
                name: "Theta_m,k".into(),
                x,
                y: theta,
                markers: false,
            },
            Series {
                name: "executions in q1".into(),
                x: q1_x,
                y: q1_y,
                markers: true,
            },
        ],
    )?;
    Ok(())
}

/// What an identification figure shows.
pub struct IdentificationPlot<'a> {
    /// The points fitted: velocity, rad/s, and torque, N m.
    pub points: (&'a [f64], &'a [f64]),
    /// The fitted map.
    pub fit: &'a crate::runs::identify::StaticFit,
    /// A reference map (for a testbed, its true lumped map).
    pub truth: Option<&'a crate::control::map::FrictionMap>,
    /// The speed axis' label, with the side of the reducer.
    pub speed_axis: &'a str,
    /// Each point's load magnitude (data's side), where the fit is (31a):
    /// the map is drawn at each load level.
    pub loads: Option<&'a [f64]>,
}

/// Writes `identification.json`, `identification.svg` (the points, the
/// fitted map and a reference map, if any) and the `extra` files (name,
/// text) into `dir`, atomically per file; returns their names.
pub fn write_identification(
    dir: &std::path::Path,
    report: &serde_json::Value,
    plot: &IdentificationPlot,
    extra: &[(&str, String)],
) -> Result<Vec<String>, SimError> {
    let staging = crate::output::Staging::new(dir)?;
    staging.write(
        "identification.json",
        &(serde_json::to_string_pretty(report).expect("serialisable") + "\n"),
    )?;
    let mut files = vec!["identification.json".to_string()];
    for (name, text) in extra {
        staging.write(name, text)?;
        files.push(name.to_string());
    }
    let (velocity, torque) = plot.points;
    let fit = plot.fit;
    let hi = velocity.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let xs: Vec<f64> = (0..=400)
        .map(|i| -hi + 2.0 * hi * f64::from(i) / 400.0)
        .collect();
    let name = match fit.model {
        crate::runs::identify::Model::Stribeck => "fit (31)",
        crate::runs::identify::Model::CoulombViscous => "fit (31), Coulomb + viscous",
    };
    let mut series = vec![Series {
        name: "points".into(),
        x: velocity.to_vec(),
        y: torque.to_vec(),
        markers: true,
    }];
    // (31a) at each load level the points were measured at (at most 6)
    let mu = fit.load.as_ref().map_or(0.0, |l| l.mu);
    let mut levels: Vec<f64> = match plot.loads {
        Some(w) if mu > 0.0 => w.iter().map(|x| x.abs()).collect(),
        _ => vec![0.0],
    };
    levels.sort_by(f64::total_cmp);
    let top = levels.last().copied().unwrap_or(0.0);
    levels.dedup_by(|a, b| (*a - *b).abs() <= 0.02 * top);
    let step = levels.len().div_ceil(6).max(1);
    for &w in levels.iter().step_by(step) {
        series.push(Series {
            name: if mu > 0.0 {
                format!("fit (31a) at |tau_l| = {w:.3} N m")
            } else {
                name.into()
            },
            x: xs.clone(),
            y: xs
                .iter()
                .map(|&v| fit.torque(v) + mu * w * v.signum())
                .collect(),
            markers: false,
        });
    }
    if let Some(t) = plot.truth {
        series.push(Series {
            name: "true lumped map".into(),
            x: xs.clone(),
            y: xs.iter().map(|&v| t.torque(v)).collect(),
            markers: false,
        });
    }
    let svg = staging.path().join("identification.svg");
    line_chart(
        &svg,
        "Static friction map (31): steady torque over speed",
        plot.speed_axis,
        "N m",
        &series,
    )?;
    files.push("identification.svg".to_string());
    staging.commit(&files)?;
    Ok(files)
}

/// Writes `replay.json` (the summary), `replay.svg` (the friction torque
/// of the log and each observer's prediction over time) and
/// `replay_bands.svg` (the RMS prediction error per speed band) into `dir`,
/// atomically; returns their names.
pub fn write_replay(
    dir: &std::path::Path,
    r: &crate::runs::replay::Replay,
    m: &crate::runs::identify::log::Motion,
) -> Result<Vec<String>, SimError> {
    let staging = crate::output::Staging::new(dir)?;
    staging.write(
        "replay.json",
        &(serde_json::to_string_pretty(r).expect("serialisable") + "\n"),
    )?;
    // at most about 4000 points per line
    let every = (m.time.len() / 4000).max(1);
    let t: Vec<f64> = m
        .time
        .iter()
        .step_by(every)
        .map(|t| t - m.time[0])
        .collect();
    let mut series = vec![Series {
        name: "log: torque - gravity - J a".into(),
        x: t.clone(),
        y: m.friction.iter().step_by(every).copied().collect(),
        markers: false,
    }];
    for o in r.observers.iter().skip(1) {
        series.push(Series {
            name: o.scheme.clone(),
            x: t.clone(),
            y: o.f_hat.iter().step_by(every).copied().collect(),
            markers: false,
        });
    }
    line_chart(
        &staging.path().join("replay.svg"),
        "Friction torque of the log and the observers' predictions",
        "time (s)",
        "N m",
        &series,
    )?;
    let bands: Vec<Series> = r
        .observers
        .iter()
        .map(|o| {
            let used: Vec<_> = o
                .bands
                .iter()
                .filter(|b| b.samples > 0 && b.speed[0] > 0.0)
                .collect();
            Series {
                name: o.scheme.clone(),
                x: used
                    .iter()
                    .map(|b| (b.speed[0] * b.speed[1]).sqrt())
                    .collect(),
                y: used.iter().map(|b| b.rms).collect(),
                markers: true,
            }
        })
        .collect();
    line_chart(
        &staging.path().join("replay_bands.svg"),
        "RMS prediction error per speed band",
        "motor speed (rad/s, band centre)",
        "N m",
        &bands,
    )?;
    let files = vec![
        "replay.json".to_string(),
        "replay.svg".to_string(),
        "replay_bands.svg".to_string(),
    ];
    staging.commit(&files)?;
    Ok(files)
}
