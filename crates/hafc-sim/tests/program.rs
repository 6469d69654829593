//! Motion programs streamed to the drive: the streamed own task is the own
//! task, several tasks share what the joint learned, random moves keep
//! Hybrid ahead, and a power cycle with a restored record costs at most an
//! execution.

use hafc_core::Scheme;
use hafc_sim::runs::experiment::{improvement, SchemeRun};
use hafc_sim::Testbed;

mod common;

fn with_program(text: &str) -> Testbed {
    program_on(&Testbed::default(), text)
}

fn program_on(tb: &Testbed, text: &str) -> Testbed {
    tb.overridden(toml::from_str(text).unwrap()).unwrap()
}

#[test]
fn the_streamed_own_task_is_the_own_task() {
    let own = Testbed::default();
    let streamed =
        with_program("[program]\nsequence = [\"main\"]\n[[program.tasks]]\nname = \"main\"\n");
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let x = common::run_logged(&own, Scheme::Hybrid, 40, Some(&mut a));
    let y = common::run_logged(&streamed, Scheme::Hybrid, 40, Some(&mut b));
    assert_eq!(a.len(), b.len());
    for (i, (p, q)) in a.iter().zip(&b).enumerate() {
        assert_eq!(p.reference.th_ld, q.reference.th_ld, "sample {i}");
        assert_eq!(
            p.compensator.u, q.compensator.u,
            "sample {i} ex {} mode {} {}",
            p.execution, p.compensator.mode, q.compensator.mode
        );
    }
    assert_eq!(x.executions.len(), y.executions.len());
}

const MOVES: &str = r#"
[[program.tasks]]
name = "A"
[[program.tasks]]
name = "B"
distance = 0.2
velocity = 0.5
dwell = 0.2
[[program.tasks]]
name = "C"
distance = 0.8
velocity = 1.0
"#;

/// The last load 2-norm of each task in `run`, by task index.
fn last_by_task(run: &SchemeRun) -> [f64; 3] {
    let mut out = [f64::NAN; 3];
    for e in &run.executions {
        out[e.task as usize] = e.norms.load_2norm;
    }
    out
}

#[test]
fn interleaved_moves_learn_as_each_alone() {
    interleaved(&Testbed::default(), "default", 40);
}

/// The three moves interleaved, `each` executions of each, against each
/// alone on plant `tb`.
fn interleaved(tb: &Testbed, plant: &str, each: u32) {
    let mixed = program_on(
        tb,
        &format!("[program]\nsequence = [\"A\", \"B\", \"C\"]\n{MOVES}"),
    );
    let hybrid = common::run(&mixed, Scheme::Hybrid, 3 * each);
    let none = last_by_task(&common::run(&mixed, Scheme::NoComp, 3));
    let mixed_l2 = last_by_task(&hybrid);
    for (k, name) in ["A", "B", "C"].iter().enumerate() {
        let alone = program_on(tb, &format!("[program]\nsequence = [\"{name}\"]\n{MOVES}"));
        let l2 = common::run(&alone, Scheme::Hybrid, each)
            .executions
            .last()
            .unwrap()
            .norms
            .load_2norm;
        let imp = |x: f64| improvement(x, none[k]);
        let (a, b) = (imp(l2), imp(mixed_l2[k]));
        eprintln!("{plant}, {name}: alone {a:.1} %, interleaved {b:.1} %");
        assert!(
            (a - b).abs() <= 5.0,
            "{plant}, {name}: alone {a:.1} %, interleaved {b:.1} %"
        );
        // in q1 from some execution on, and never sent back to q0
        let own: Vec<bool> = hybrid
            .executions
            .iter()
            .filter(|e| e.task as usize == k)
            .map(|e| e.mode == "q1")
            .collect();
        let first = own.iter().position(|&q1| q1).expect("enters q1");
        assert!(
            own[first..].iter().all(|&q1| q1),
            "{plant}, {name} left q1: {own:?}"
        );
        assert!(
            first <= 10,
            "{plant}, {name} entered q1 at its execution {first}"
        );
    }
}

/// Random point-to-point moves after a learning phase on a repeated task:
/// the learned friction carries over.
#[test]
fn random_moves_after_learning_keep_hybrid_ahead() {
    random_moves(&Testbed::default(), "default");
}

/// On the plants of the family nobody tuned for: a heavier payload, another
/// gear ratio, more motor friction, a one-sample delay.
#[test]
fn tasks_and_random_moves_hold_on_the_family() {
    let plants: Vec<(String, Testbed)> = common::family()
        .into_iter()
        .filter(|(n, _)| {
            [
                "payload x2",
                "gear ratio 120",
                "motor friction x2",
                "one-sample delay",
            ]
            .contains(&n.as_str())
        })
        .collect();
    assert_eq!(plants.len(), 4);
    hafc_sim::runs::experiment::par_map(&plants, 2, |(name, tb)| {
        interleaved(tb, name, 30);
        random_moves(tb, name);
    });
}

/// Random moves after 20 executions of A on plant `tb`.
fn random_moves(plant_tb: &Testbed, plant: &str) {
    let tb = program_on(plant_tb, &format!(
        "[program]\nsequence = [\"A\"]\n{MOVES}\n[[program.tasks]]\nname = \"R\"\nkind = \"random\"\ndistance = 0.5\nseed = 11\n\n[[events]]\nexecution = 20\nsequence = [\"R\"]\n"
    ));
    let runs: Vec<SchemeRun> = [Scheme::NoComp, Scheme::FfA, Scheme::Hybrid]
        .iter()
        .map(|s| common::run(&tb, *s, 40))
        .collect();
    let mean_imp = |r: &SchemeRun| {
        let imps: Vec<f64> = (20..40)
            .map(|k| {
                improvement(
                    r.executions[k].norms.load_2norm,
                    runs[0].executions[k].norms.load_2norm,
                )
            })
            .collect();
        imps.iter().sum::<f64>() / imps.len() as f64
    };
    let (ffa, hybrid) = (mean_imp(&runs[1]), mean_imp(&runs[2]));
    eprintln!(
        "{plant}, random moves: FF-A {ffa:.1} %, Hybrid {hybrid:.1} % (mean improvement over No-Comp)"
    );
    // untracked: no decision is taken on them, so Hybrid stays in q1
    assert!(runs[2].executions[20..]
        .iter()
        .all(|e| e.mode == "q1" && e.next_mode == "q1"));
    assert!(
        hybrid - ffa >= 20.0,
        "{plant}: FF-A {ffa:.1} %, Hybrid {hybrid:.1} %"
    );
}

/// A power cycle with the learned state restored from the drive's record
/// costs at most one execution; without the record the drive starts over.
#[test]
fn a_power_cycle_with_a_restored_record_costs_at_most_one_execution() {
    let cycle = |kind: &str| {
        Testbed::default()
            .overridden(
                toml::from_str(&format!(
                    "[[events]]\nexecution = 20\npower_cycle = \"{kind}\"\n"
                ))
                .unwrap(),
            )
            .unwrap()
    };
    let l2 =
        |r: &SchemeRun| -> Vec<f64> { r.executions.iter().map(|e| e.norms.load_2norm).collect() };
    let base = common::run(&Testbed::default(), Scheme::Hybrid, 30);
    let restored = common::run(&cycle("restore"), Scheme::Hybrid, 30);
    let lost = common::run(&cycle("lost"), Scheme::Hybrid, 30);
    let (b, r, l) = (l2(&base), l2(&restored), l2(&lost));
    for k in 18..30 {
        eprintln!(
            "{k}: {:.3e} {:.3e} {:.3e}  {} {} {}",
            b[k],
            r[k],
            l[k],
            base.executions[k].mode,
            restored.executions[k].mode,
            lost.executions[k].mode
        );
    }
    let degraded = (20..30).filter(|&k| r[k] > 1.2 * b[k]).count();
    assert!(
        degraded <= 1,
        "{degraded} executions degraded after the restore"
    );
    assert!(restored.executions[20..].iter().all(|e| e.mode == "q1"));
    // without the record: back to q0 at half the friction, for several
    // executions
    assert!(lost.executions[20].mode == "q0" && l[20] > 2.0 * b[20]);
    assert!((20..30).filter(|&k| l[k] > 1.2 * b[k]).count() >= 5);
}

/// The move task's first execution as a setpoint file (time, position,
/// velocity at the testbed's period), in a directory of its own.
fn recorded_move(tb: &Testbed, dir: &std::path::Path, header: &str, scale: f64) -> String {
    let program = with_program(
        "[program]\nsequence = [\"main\"]\nsends = \"velocity\"\n[[program.tasks]]\nname = \"main\"\n",
    )
    .program
    .unwrap();
    let feed = program
        .feed(&tb.task, tb.timing.dt, 1, &[], 0)
        .expect("the move's setpoints");
    let mut csv = format!("{header}\n");
    for (i, sp) in feed.setpoints[..feed.starts[1] as usize].iter().enumerate() {
        csv += &format!(
            "{:?},{:?},{:?}\n",
            i as f64 * tb.timing.dt * scale,
            sp.position,
            sp.velocity.unwrap()
        );
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("move.csv"), csv).unwrap();
    "[program]\nsequence = [\"rec\"]\nsends = \"velocity\"\n[[program.tasks]]\nname = \"rec\"\nkind = \"recorded\"\nfile = \"move.csv\"\n".into()
}

#[test]
fn a_recorded_task_is_the_motion_it_recorded() {
    // the move task streamed with its velocity, and the same setpoints read
    // back from a file (relative to the testbed file) as a recorded task:
    // the same run
    let tb = Testbed::default();
    let dir = std::env::temp_dir().join(format!("hafc-recorded-{}", std::process::id()));
    let text = recorded_move(&tb, &dir, "time [s],position [rad],velocity (rad/s)", 1.0);
    std::fs::write(dir.join("testbed.toml"), &text).unwrap();
    let recorded = Testbed::from_file(&dir.join("testbed.toml")).unwrap();
    let rec = &recorded.program.as_ref().unwrap().tasks[0];
    let samples = rec.recording.as_ref().unwrap().position.len();
    assert_eq!(
        samples as f64,
        (tb.task().unwrap().period() / tb.timing.dt).round()
    );
    let streamed = with_program(
        "[program]\nsequence = [\"main\"]\nsends = \"velocity\"\n[[program.tasks]]\nname = \"main\"\n",
    );
    let a = common::run(&streamed, Scheme::Hybrid, 30);
    let b = common::run(&recorded, Scheme::Hybrid, 30);
    assert_eq!(a.executions.len(), b.executions.len());
    for (k, (x, y)) in a.executions.iter().zip(&b.executions).enumerate() {
        let (p, q) = (x.norms.load_2norm, y.norms.load_2norm);
        assert!((p - q).abs() <= 1e-9 * p, "execution {k}: {p} vs {q}");
    }
    // tracked as a task: Hybrid learns it and switches to q1
    assert_eq!(
        b.executions.last().unwrap().mode,
        "q1",
        "Hybrid on the recorded task"
    );
    let none = common::run(&recorded, Scheme::NoComp, 3);
    let cut = improvement(
        b.executions.last().unwrap().norms.load_2norm,
        none.executions.last().unwrap().norms.load_2norm,
    );
    assert!(
        cut > 50.0,
        "Hybrid cuts the recorded motion's error by {cut:.1} %"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn recorded_setpoints_are_refused_naming_the_line_or_the_key() {
    let tb = Testbed::default();
    let dir = std::env::temp_dir().join(format!("hafc-recorded-bad-{}", std::process::id()));
    let refused = |text: &str| -> String {
        std::fs::write(dir.join("testbed.toml"), text).unwrap();
        Testbed::from_file(&dir.join("testbed.toml"))
            .unwrap_err()
            .to_string()
    };
    // recorded at 2 ms on a 1 ms testbed
    let text = recorded_move(&tb, &dir, "time [s],position [rad],velocity [rad/s]", 2.0);
    let e = refused(&text);
    assert!(
        e.contains("program.tasks[0].recording.step") && e.contains("timing.dt"),
        "{e}"
    );
    // a motor-side column
    let text = recorded_move(&tb, &dir, "time [ms],motor_position [rad],velocity", 1.0);
    let e = refused(&text);
    assert!(e.contains("line 1") && e.contains("motor-side"), "{e}");
    // an unknown unit
    let text = recorded_move(&tb, &dir, "time [s],position [furlong],velocity", 1.0);
    assert!(refused(&text).contains("unit \"furlong\""));
    // a missing file, and a move's parameter on a recorded task
    let e = refused("[program]\nsequence = [\"r\"]\n[[program.tasks]]\nname = \"r\"\nkind = \"recorded\"\nfile = \"none.csv\"\n");
    assert!(
        e.contains("program.tasks[0].file") && e.contains("none.csv"),
        "{e}"
    );
    let e = refused("[program]\nsequence = [\"r\"]\n[[program.tasks]]\nname = \"r\"\nkind = \"recorded\"\ndistance = 0.3\nrecording = { position = [0.0, 0.1] }\n");
    assert!(e.contains("program.tasks[0].distance"), "{e}");
    let e = refused(
        "[program]\nsequence = [\"r\"]\n[[program.tasks]]\nname = \"r\"\nkind = \"recorded\"\n",
    );
    assert!(
        e.contains("program.tasks[0].file") && e.contains("required"),
        "{e}"
    );
    let e = refused("[program]\nsequence = [\"r\"]\n[[program.tasks]]\nname = \"r\"\nkind = \"recorded\"\nrecording = { position = [0.0, 0.1], velocity = [0.0] }\n");
    assert!(
        e.contains("program.tasks[0].recording.velocity") && e.contains("1 samples for 2"),
        "{e}"
    );
    // a non-finite sample names its line
    std::fs::write(dir.join("nan.csv"), "position\n0.0\nnan\n").unwrap();
    let e = refused("[program]\nsequence = [\"r\"]\n[[program.tasks]]\nname = \"r\"\nkind = \"recorded\"\nfile = \"nan.csv\"\n");
    assert!(
        e.contains("nan.csv line 3") && e.contains("not finite"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
