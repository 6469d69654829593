//! The arm in closed loop (`hafc_sim::runs::arm`): a hafc axis in every
//! joint of the Manutec r3, on the joints' own tasks, with and without the
//! motion controller's joint torque (the method's section 12).

use hafc_core::Scheme;
use hafc_sim::runs::arm::{run, ArmOptions};
use hafc_sim::world::arm::ArmSpec;

fn options(scheme: Scheme, joint_torque: bool) -> ArmOptions {
    ArmOptions {
        scheme,
        executions: 1,
        seed: 1,
        joint_torque,
        substeps: 8,
    }
}

/// Told the rigid-body model's joint torque, the drives deflect their
/// motors by it: the links do not sag under gravity and the tool point
/// follows the desired motion; without it, each drive's own load model
/// (its `Jl` times the desired acceleration) leaves the gravity torque to
/// the integrator of (11) and the joints' compliance.
#[test]
fn the_joint_torque_keeps_the_tool_on_its_path() {
    let spec = ArmSpec::shipped("manutec_r3").unwrap();
    let blind = run(&spec, &options(Scheme::NoComp, false)).unwrap();
    let told = run(&spec, &options(Scheme::NoComp, true)).unwrap();
    let (b, t) = (&blind[0], &told[0]);
    eprintln!(
        "Manutec r3, No-Comp drives, one execution: tool RMS {:.3e} m (max {:.3e}) without the \
         joint torque, {:.3e} m (max {:.3e}) with it",
        b.tool_rms, b.tool_max, t.tool_rms, t.tool_max
    );
    assert!(t.tool_rms < 0.2 * b.tool_rms, "{t:?} against {b:?}");
    for (i, (t, b)) in t.load_infnorm.iter().zip(&b.load_infnorm).enumerate() {
        assert!(t < b || *t < 1e-3, "joint {i}: {t} against {b}");
    }
}

#[test]
fn joints_whose_tasks_differ_in_period_are_refused() {
    let mut spec = ArmSpec::shipped("manutec_r3").unwrap();
    spec.joints[3].task.dwell *= 2.0;
    let e = run(&spec, &options(Scheme::NoComp, true)).unwrap_err();
    assert!(e.to_string().contains("arm.joints[3].task"), "{e}");
}

/// `hafc arm --run`: one line per scheme and execution with the tool
/// point's error in mm; an arm without drives and an unknown scheme are
/// refused by name.
#[test]
fn the_command_line_runs_the_arm_and_refuses_what_it_cannot() {
    let exe = env!("CARGO_BIN_EXE_hafc");
    let run = |args: &[&str]| std::process::Command::new(exe).args(args).output().unwrap();
    let o = run(&[
        "arm",
        "--arm",
        "manutec_r3",
        "--run",
        "No-Comp",
        "--executions",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let row = text
        .lines()
        .find(|l| l.starts_with("No-Comp"))
        .unwrap_or_else(|| panic!("{text}"));
    let fields: Vec<&str> = row.split_whitespace().collect();
    let rms: f64 = fields[2].parse().unwrap();
    // the library's run (above): 5.6 mm
    assert!((rms - 5.595).abs() < 0.01, "{row}");
    assert_eq!(fields.len(), 4 + 6, "{row}");
    for (args, says) in [
        (
            &["arm", "--arm", "iiwa14", "--run", "Hybrid"][..],
            "no shipped arm with drives",
        ),
        (
            &["arm", "--arm", "manutec_r3", "--run", "PID"][..],
            "--run: unknown scheme",
        ),
        (
            &["arm", "--run", "Hybrid"][..],
            "--run needs an arm with drives",
        ),
    ] {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "{args:?}: {err}");
    }
}
