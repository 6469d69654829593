"""Any motion generator's setpoints in closed loop (``hafc.follow``): a
move streamed sample by sample through the drive's look-ahead buffer on
the testbed's plant, the compensation cutting the tracking error; and a
jerk-limited move from ruckig, as a user would plan one."""

import numpy as np
import pytest

import hafc


def quintic(distance: float, duration: float, hold: float, dt: float = 1e-3) -> np.ndarray:
    t = np.arange(0.0, duration + hold, dt)
    s = np.clip(t / duration, 0.0, 1.0)
    return distance * (10 * s**3 - 15 * s**4 + 6 * s**5)


def test_the_drive_follows_streamed_setpoints_and_compensation_cuts_the_error() -> None:
    x = np.tile(np.concatenate([quintic(0.5, 0.8, 0.3), quintic(-0.5, 0.8, 0.3) + 0.5]), 3)
    runs = {s: hafc.follow(x, scheme=s) for s in ["No-Comp", "FF-S", "Hybrid"]}
    for s, r in runs.items():
        assert isinstance(r, hafc.Following)
        assert len(r.theta_l) == len(x) and np.all(np.isfinite(r.u))
        # the executed reference is the streamed one, `depth` samples late at most
        assert np.max(np.abs(r.reference - x)) < 0.05, s
        print(s, f"error rms {r.error_rms:.3e} max {r.error_max:.3e} rad")
    # the physics: friction compensation reduces the tracking error (a
    # motion of no task: Hybrid has no repeated task to learn on, so it runs
    # as FF-A here)
    for s in ["FF-S", "Hybrid"]:
        assert runs[s].error_rms < runs["No-Comp"].error_rms, s
        assert runs[s].error_max < runs["No-Comp"].error_max, s


def test_follow_refuses_bad_setpoints_naming_them() -> None:
    with pytest.raises(hafc.HafcError, match="velocities: 2 values for 3 positions"):
        hafc.follow([0.0, 0.1, 0.2], velocities=[0.0, 1.0])
    with pytest.raises(hafc.HafcError, match=r"positions\[1\]: must be finite"):
        hafc.follow([0.0, np.nan, 0.2])
    with pytest.raises(hafc.HafcError, match="positions: no setpoint"):
        hafc.follow([])


def test_a_ruckig_move_in_closed_loop() -> None:
    ruckig = pytest.importorskip("ruckig")
    dt = 1e-3
    otg = ruckig.Ruckig(1, dt)
    inp, out = ruckig.InputParameter(1), ruckig.OutputParameter(1)
    inp.current_position, inp.target_position = [0.0], [0.4]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [0.8], [8.0], [150.0]
    pos, vel = [], []
    while otg.update(inp, out) == ruckig.Result.Working:
        pos.append(out.new_position[0])
        vel.append(out.new_velocity[0])
        out.pass_to_input(inp)
    pos += [0.4] * 300
    vel += [0.0] * 300
    r = hafc.follow(pos, velocities=vel)
    assert abs(r.theta_l[-1] - 0.4) < 2e-3, r.theta_l[-1]
    assert r.error_max < 0.02


def test_the_step_level_axis_on_the_plant_is_follow() -> None:
    """hafc.Axis (the firmware's Axis, one step per sample on the raw
    readings) driving hafc.Plant with the same setpoints reproduces
    hafc.follow to the bit: one mechanism, two ways in."""
    tb = hafc.Testbed()
    x = quintic(0.3, 0.6, 0.2)
    plant = hafc.Plant(tb, seed=3)
    axis = hafc.Axis(tb, streamed=True, theta_m=plant.state.theta_m, position=float(x[0]))
    depth = axis.depth
    for i in range(min(depth, len(x))):
        axis.push(float(x[i]))
    theta_l = []
    for i in range(len(x)):
        axis.push(float(x[min(i + depth, len(x) - 1)]))
        r = plant.read()
        out = axis.step(r["encoder_m"], r["gyro"], r["accel_plus"], r["accel_minus"])
        theta_l.append(plant.state.theta_l)  # as it stood when read
        plant.advance(out["u"])
    ref = hafc.follow(x, testbed=tb, seed=3)
    np.testing.assert_array_equal(np.array(theta_l), ref.theta_l)
    # the testbed's task instead of setpoints: its executions end with a
    # supervisor transition
    plant, axis = hafc.Plant(tb), hafc.Axis(tb)
    ends = []
    period = int(round((2 * (tb.get("task.dwell")) + 2.0) / tb.get("timing.dt")))
    for _ in range(period * 2):
        r = plant.read()
        out = axis.step(r["encoder_m"], r["gyro"], r["accel_plus"], r["accel_minus"])
        plant.advance(out["u"])
        if out["end"] is not None:
            ends.append(out["end"])
    assert ends and all(isinstance(t, hafc.Transition) for t in ends)


def ruckig_there_and_back() -> dict:
    """The ruckig move there and back of scripts/streaming_report.py (the
    results it reports are this motion's)."""
    pytest.importorskip("ruckig")
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "scripts" / "streaming_report.py"
    spec = importlib.util.spec_from_file_location("streaming_report", path)
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    return report.ruckig_there_and_back()


def test_another_generators_motion_as_the_repeated_task() -> None:
    """ruckig's move as the task of ``simulate(setpoints=...)`` (the
    testbed's recorded task): Hybrid learns it as it learns its own task,
    and ``follow`` with the same setpoints marked as one task's executions
    reaches q1 too."""
    sp = ruckig_there_and_back()
    runs = {s: hafc.simulate(scheme=s, executions=30, signals=None, setpoints=sp)
            for s in ["No-Comp", "FF-A", "Hybrid"]}
    last = {s: r.executions["load_2norm"][-1] for s, r in runs.items()}
    print({s: f"{v:.3e}" for s, v in last.items()})
    assert last["Hybrid"] < last["FF-A"] < last["No-Comp"]
    assert runs["Hybrid"].supervisor_states[-1] == "q1"
    n = len(sp["position"])
    x = np.tile(sp["position"], 12)
    starts = np.zeros(len(x), bool)
    starts[::n] = True
    f = hafc.follow(x, velocities=np.tile(sp["velocity"], 12), tasks=np.zeros(len(x)), starts=starts)
    assert len(f.executions["load_2norm"]) == 12
    assert f.executions["mode"][-1] == 1
    assert f.executions["load_2norm"][-1] < 0.8 * f.executions["load_2norm"][0]


def test_setpoints_are_refused_naming_the_column() -> None:
    with pytest.raises(hafc.HafcError, match='no "position" column'):
        hafc.simulate(setpoints={"velocity": [0.0, 1.0]})
    with pytest.raises(hafc.HafcError, match="setpoints.velocity: 1 samples for 2 positions"):
        hafc.simulate(setpoints={"position": [0.0, 1e-4], "velocity": [0.0]})
    with pytest.raises(hafc.HafcError, match=r'setpoints\["position"\]\[1\]: must be finite'):
        hafc.simulate(setpoints={"position": [0.0, np.inf]})
    with pytest.raises(hafc.HafcError, match="tasks: sample 1 is 0.5"):
        hafc.follow([0.0, 0.0], tasks=[0, 0.5])
