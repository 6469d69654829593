"""The Python bindings: equality with the Rust CLI, validation errors, the
MCAP round trip, step-level classes against ``simulate``, the stub, the GIL."""

from __future__ import annotations

import inspect
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Dict, Tuple

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import hafc

ROOT = Path(__file__).resolve().parents[3]


def cli() -> list:
    exe = os.environ.get("HAFC_CLI")
    if exe:
        return [exe]
    return ["cargo", "run", "-q", "--release", "-p", "hafc-sim", "--"]


def test_results_print_as_the_command_lines_tables() -> None:
    t = hafc.reproduce(executions=2, seed=3)["table"]
    lines = str(t).splitlines()
    assert lines[0].split()[0] == "scheme" and len(lines) == 1 + 7 + 1
    assert [row.split()[0] for row in lines[1:8]] == list(t)
    # still the dict of numbers it was
    assert isinstance(t, dict) and t["Hybrid"]["load_2norm"] > 0
    assert "improvement" in repr(t) and "+" not in repr(t).split("{")[0]
    page = t._repr_html_()
    assert page.startswith("<table>") and page.count("<tr>") == 1 + 7
    s = hafc.stress(executions=6, seed=2)
    assert str(s).splitlines()[0].split()[:2] == ["case", "scheme"]
    assert s["executions"] == 6 and "payload_x2" in s["cases"]
    assert s["cases"]["payload_x2"]["Hybrid"]["non_finite_torque"] == 0
    assert s._repr_html_().count("<tr>") == 1 + 7 * len(s["cases"])
    with pytest.raises(hafc.HafcError, match="--executions"):
        hafc.stress(executions=3)


def test_results_convert_to_pandas() -> None:
    pytest.importorskip("pandas", reason="needs pandas: pip install 'hafc[sweep]'")
    t = hafc.reproduce(executions=2, seed=3)["table"]
    df = t.to_pandas()
    assert df.loc["Hybrid", "load_2norm"] == t["Hybrid"]["load_2norm"]
    s = hafc.stress(executions=6, seed=2)
    sd = s.to_pandas()
    assert sd.loc[("payload_x2", "Hybrid"), "non_finite_torque"] == 0


def test_version_is_the_command_lines() -> None:
    r = subprocess.run(cli() + ["--version"], check=True, cwd=ROOT, capture_output=True,
                       text=True)
    assert r.stdout.split() == ["hafc", hafc.__version__]
    assert hafc.__version__.count(".") == 2


def test_results_equal_the_cli(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    subprocess.run(
        cli() + ["reproduce", "--executions", "3", "--seed", "5", "--out", str(out)],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    from_cli = json.loads((out / "summary.json").read_text())
    from_py = hafc.reproduce(executions=3, seed=5)
    from_py.pop("table")
    assert from_py == from_cli


def test_reproduce_table_is_plain_and_complete() -> None:
    r = hafc.reproduce(executions=2, seed=1)
    table = r["table"]
    assert list(table) == ["No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"]
    assert "load_2norm_improvement_percent" not in table["No-Comp"]
    for row in table.values():
        assert all(isinstance(v, float) for v in row.values())
    base = table["No-Comp"]["motor_2norm"]
    ffa = table["FF-A"]
    assert ffa["motor_2norm_improvement_percent"] == pytest.approx(100 * (1 - ffa["motor_2norm"] / base))


def test_baselines_run_from_simulate() -> None:
    for scheme in ["FF-S", "DOB"]:
        r = hafc.simulate(scheme=scheme, executions=2, seed=1)
        e = r["executions"]
        assert np.all(np.isfinite(e["load_2norm"])) and e["motor_2norm"][-1] > 0.0
        assert r["non_finite_torque"] == 0 and r["torque_limit_violations"] == 0
    with pytest.raises(hafc.HafcError, match=r"dob\.bandwidth_hz"):
        tb = hafc.Testbed()
        tb.set("dob.bandwidth_hz", 400.0)


def test_testbed_round_trips_and_validates(tmp_path: Path) -> None:
    tb = hafc.Testbed()
    assert hafc.Testbed.from_toml(tb.to_toml()) == tb
    assert hafc.Testbed.from_dict(tb.to_dict()) == tb
    fa, fr = tb.resonances()
    assert fa == pytest.approx(11.0) and fr == pytest.approx(19.0)
    tb.set("drive.k_j", 5000)
    assert tb.get("drive.k_j") == 5000.0
    with pytest.raises(hafc.HafcError, match=r"drive\.k_j: must be positive"):
        tb.set("drive.k_j", -1.0)
    assert tb.get("drive.k_j") == 5000.0, "an invalid value must leave the testbed unchanged"
    with pytest.raises(TypeError, match="k_j"):
        tb.set("drive.k_j", "stiff")
    with pytest.raises(hafc.HafcError, match=r"unknown key `drive\.stiffness`"):
        tb.set("drive.stiffness", 1.0)
    with pytest.raises(KeyError):
        tb.get("drive.nothing")
    assert issubclass(hafc.HafcError, ValueError)
    f = tmp_path / "t.toml"
    f.write_text("[task]\ndistance = 0.3\n")
    assert hafc.Testbed.from_file(f).get("task.distance") == 0.3
    with pytest.raises(OSError, match="missing.toml"):
        hafc.Testbed.from_file(tmp_path / "missing.toml")


def test_bad_arguments_raise_clear_errors() -> None:
    with pytest.raises(hafc.HafcError, match="scheme"):
        hafc.simulate(scheme="PID")
    with pytest.raises(hafc.HafcError, match="executions"):
        hafc.simulate(executions=0)
    with pytest.raises(hafc.HafcError, match=r"trajectory\.velocity: must be positive"):
        hafc.Trajectory(0.0, 1.0, velocity=0.0, acceleration=1.0, jerk=1.0, snap=1.0)
    with pytest.raises(hafc.HafcError, match=r"lugre: fs < fc"):
        hafc.FrictionModel(beta=1e3, fc=0.2, fs=0.1, vs=1.0)
    with pytest.raises(hafc.HafcError, match="unstable"):
        hafc.Controller(k_p=40.0, k_v=10.0, k_i=0.0, u_max=1.0, dt=1e-3, j_m=1e-4)
    traj = hafc.Trajectory(0.0, 1.0, velocity=1.0, acceleration=10.0, jerk=200.0, snap=1e4)
    with pytest.raises(hafc.HafcError, match="t: expected a 1-D array"):
        traj.sample_many(np.zeros((2, 2)))
    with pytest.raises(TypeError):
        hafc.simulate(executions="many")  # type: ignore[arg-type]


def test_simulate_returns_every_logged_signal() -> None:
    r = hafc.simulate(scheme="FF-A", executions=2, seed=3)
    s = r["signals"]
    n = len(s["t"])
    for name in ["plant.theta_l", "sensors.encoder_m", "compensator.u", "estimator.theta_l"]:
        assert s[name].shape == (n,)
    assert s["compensator.k_hat"].shape == (n, 3)
    assert s["reference.th_ld"].shape == (n, 5)
    assert r["executions"]["k_hat"].shape == (2, 3)
    assert r["supervisor_states"] == ["q0", "q0"]
    assert_array_equal(np.unique(s["execution"]), [0, 1])


def test_events_change_the_plant_and_inject_faults() -> None:
    base = hafc.simulate(scheme="FF-A", executions=3, seed=2)
    ev = hafc.simulate(
        scheme="FF-A",
        executions=3,
        seed=2,
        events=[
            {"execution": 1, "friction.motor.fc": 0.03, "friction.motor.fs": 0.045},
            {"execution": 2, "at": 0.5, "fault": "non_finite", "sensor": "encoder",
             "duration": 0.005},
        ],
    )
    e0, e1 = base["executions"], ev["executions"]
    # execution 0 is untouched, the friction change shows from execution 1 on
    assert e1["motor_2norm"][0] == e0["motor_2norm"][0]
    assert e1["motor_2norm"][1] > 1.2 * e0["motor_2norm"][1]
    # five samples of non-finite encoder readings, each rejected, torque finite
    enc = ev["signals"]["sensors.encoder_m"]
    assert int(np.sum(~np.isfinite(enc))) == 5
    assert_array_equal(e1["rejected"], [0.0, 0.0, 5.0])
    assert ev["non_finite_torque"] == 0 and ev["torque_limit_violations"] == 0
    assert np.all(np.isfinite(ev["signals"]["compensator.u"]))
    # the same events through the testbed
    tb = hafc.Testbed.from_toml(
        "[[events]]\nexecution = 1\nfriction.motor.fc = 0.03\nfriction.motor.fs = 0.045\n"
    )
    assert len(tb.to_dict()["events"]) == 1
    r = hafc.simulate(tb, scheme="FF-A", executions=2, seed=2)
    assert_allclose(r["executions"]["motor_2norm"], e1["motor_2norm"][:2], rtol=0, atol=0)
    # bad events name the event and the key
    with pytest.raises(hafc.HafcError, match=r"events\[0\]: unknown key `friction\.motor\.fcx`"):
        hafc.simulate(events=[{"execution": 1, "friction.motor.fcx": 1.0}])
    with pytest.raises(hafc.HafcError, match=r"events\[0\]\.friction\.motor\.fc: must be positive"):
        hafc.simulate(events=[{"execution": 1, "friction.motor.fc": -1.0}])
    with pytest.raises(hafc.HafcError, match=r"events\[1\]\.counts"):
        hafc.simulate(events=[{"execution": 1, "fault": "gyro_dropout", "duration": 0.1},
                              {"execution": 1, "fault": "encoder_spike"}])


def test_mcap_round_trip(tmp_path: Path) -> None:
    hafc.reproduce(executions=2, seed=4, out=tmp_path)
    log = hafc.read_mcap(tmp_path / "FF-A.mcap")
    sim = hafc.simulate(scheme="FF-A", executions=2, seed=4)["signals"]
    assert set(log) == set(sim)
    for k in sim:
        assert_array_equal(log[k], sim[k], err_msg=k)
    # the log says what produced it, and that reproduces it
    run = log.run
    assert run is not None
    assert (run["scheme"], run["seed"], run["executions"]) == ("FF-A", 4, 2)
    assert run["version"] == hafc.__version__
    assert run["identified_map"] == hafc.Testbed().identified()
    assert hafc.Testbed.from_toml(run["testbed"]) == hafc.Testbed()


def test_step_level_classes_reproduce_simulate() -> None:
    """The experiment's loop written in Python with the step-level classes
    gives the same torques and errors as ``simulate``."""
    tb = hafc.Testbed()
    sim = hafc.simulate(tb, scheme="Hybrid", executions=1, seed=2)["signals"]
    plant = hafc.Plant(tb, seed=2)
    est = hafc.LoadEstimator(tb)
    comp = hafc.Compensator(tb, "Hybrid")
    task = hafc.Trajectory.task(tb)
    dt = tb.get("timing.dt")
    sliding = tb.get("estimator.sliding_speed")
    n = len(sim["t"])
    u, e, th = np.empty(n), np.empty(n), np.empty(n)
    omega_hat = 0.0
    for i in range(n):
        ref = task.sample(i * dt)
        m = plant.read()
        s = np.sign(omega_hat) if abs(omega_hat) > sliding else 0.0
        o = est.step(m["encoder_m"], m["gyro"], m["angular_acceleration"], s, m["gravity"])
        omega_hat = o["omega_l"]
        out = comp.step(
            m["encoder_m"],
            ref,
            load_acceleration=m["angular_acceleration"],
            theta_l_hat=o["theta_l"],
        )
        u[i], e[i], th[i] = out["u"], out["e"], o["theta_l"]
        plant.advance(out["u"])
    assert_allclose(u, sim["compensator.u"], rtol=0, atol=1e-12)
    assert_allclose(e, sim["compensator.e"], rtol=0, atol=1e-12)
    assert_allclose(th, sim["estimator.theta_l"], rtol=0, atol=1e-12)


def test_blocks_compute_the_equations() -> None:
    m = hafc.FrictionModel(beta=1e4, fc=0.1, fs=0.3, vs=2.0)
    assert m.g(0.0) == pytest.approx(0.3)
    assert m.g(2.0) == pytest.approx(0.1 + 0.2 * np.exp(-1.0))
    # Property 1 under the exact step at any speed
    z = 0.0
    for v in [1e-3, 10.0, -1e4, 5.0]:
        z = m.step_z(z, v, 1e-3)
        assert abs(z) <= m.z_bound()
    sup = hafc.Supervisor(rule="literal", delta=0.01)
    for theta in [0.5, 0.2, 0.195]:
        sup.accumulate(theta)
        result = sup.end_execution()
    assert result == (pytest.approx(0.195), "q0", "q1")
    # the default rule: relative enter, and the level of q1 as the reference
    sup = hafc.Supervisor()
    decisions = []
    for theta in [0.5, 0.2, 0.195, 0.28, 0.29, 0.29, 0.5, 0.5]:
        sup.accumulate(theta)
        decisions.append(sup.end_execution()[2])
    assert decisions == ["q0", "q0", "q1", "q1", "q1", "q1", "q1", "q0"]
    with pytest.raises(hafc.HafcError, match="supervisor.leave"):
        hafc.Supervisor(leave=-1.0)
    with pytest.raises(hafc.HafcError, match="rule"):
        hafc.Supervisor(rule="sometimes")
    traj = hafc.Trajectory(0.0, 2.0, velocity=1.0, acceleration=10.0, jerk=200.0, snap=1e4)
    assert traj.duration() == pytest.approx(2.17)
    t = np.linspace(0.0, traj.duration(), 101)
    many = traj.sample_many(t)
    assert many.shape == (101, 5)
    assert_allclose(many[37], traj.sample(float(t[37])))
    assert many[-1, 0] == 2.0
    obs = hafc.AdaptiveObserver(
        form="feedforward", beta=1e4, fc=0.1, fs=0.2, vs=0.5, gamma=(1.0, 0.0, 0.0),
        gamma3=0.0, gamma4=0.0, k_s=10.0, sigma0=0.0, sigma1=0.0, sigma2=0.01, dt=1e-3,
    )
    obs.step(2.0, 0.5)
    assert obs.k_hat[0] == pytest.approx(0.01 - 1e-3)  # (16): -dt * gamma0 * v * p
    for _ in range(20):
        obs.step(2.0, 0.5)
    assert obs.k_hat[0] == 0.0  # projected onto K >= 0, not below


def _main_thread_during(call: Any) -> Tuple[int, float, float]:
    """Runs ``call`` in a thread while this thread loops: the loop's
    iterations while the call was running (between the worker's own time
    stamps around it), the longest pause of the loop in that time, and the
    call's duration, s. A call that holds the GIL leaves one pause nearly
    as long as itself (the loop runs only for the interpreter's switch
    interval before the call takes the GIL)."""
    stamps: Dict[str, float] = {}

    def work() -> None:
        stamps["start"] = time.perf_counter()
        call()
        stamps["end"] = time.perf_counter()

    th = threading.Thread(target=work)
    inside, gap = 0, 0.0
    last = time.perf_counter()
    th.start()
    while th.is_alive():
        now = time.perf_counter()
        if "start" in stamps and "end" not in stamps:
            inside += 1
            gap = max(gap, now - max(last, stamps["start"]))
        last = now
    th.join()
    return inside, gap, stamps["end"] - stamps["start"]


def test_simulate_releases_the_gil() -> None:
    """While ``simulate`` runs in a thread, Python code keeps running: the
    main thread loops all through the call, never pausing for a quarter of
    it. The same measurement of a call known to hold the GIL (a regular
    expression backtracking exponentially) sees the opposite."""
    inside, gap, d = _main_thread_during(lambda: hafc.simulate(executions=40))
    print(f"simulate: {inside} iterations, longest pause {gap:.3f} s of {d:.3f} s")
    assert inside > 1000 and gap < 0.25 * d, (inside, gap, d)
    import re

    held = lambda: re.match(r"(a+)+$", "a" * 24 + "b")  # noqa: E731
    inside, gap, d = _main_thread_during(held)
    print(f"GIL held: {inside} iterations, longest pause {gap:.3f} s of {d:.3f} s")
    assert gap > 0.5 * d, (inside, gap, d)


def test_stub_matches_the_module() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "hafc._hafc", "--ignore-missing-stub"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_plot_helpers_draw() -> None:
    """Each helper draws the result's own numbers: the last execution's
    errors and friction, the per-execution norm, the table's improvements."""
    import matplotlib

    matplotlib.use("Agg")
    import hafc.plot

    r = hafc.simulate(scheme="Hybrid", executions=2)
    s = r["signals"]
    last = s["execution"] == s["execution"].max()
    ax = hafc.plot.errors(r)
    assert_array_equal(ax[0].lines[0].get_ydata(),
                       s["sensors.encoder_l"][last] - s["reference.th_ld"][last, 0])
    assert_array_equal(ax[1].lines[0].get_ydata(), s["compensator.e"][last])
    ax = hafc.plot.friction(r)
    assert_array_equal(ax.lines[0].get_ydata(), s["plant.friction_total"][last])
    assert_array_equal(ax.lines[1].get_ydata(), s["compensator.f_hat"][last])
    ax = hafc.plot.convergence(r)
    assert_array_equal(ax[0].lines[0].get_ydata(), r["executions"]["theta_m"])
    summary = hafc.reproduce(executions=1)
    ax = hafc.plot.improvements(summary)
    heights = [b.get_height() for b in ax.containers[0]]
    schemes = [k for k in summary["table"] if k != "No-Comp"]
    assert heights == [summary["table"][k]["load_2norm_improvement_percent"] for k in schemes]


def test_identify_static_map_from_arrays() -> None:
    v = np.concatenate([np.geomspace(0.2, 80, 16), -np.geomspace(0.2, 80, 16)])
    p = (0.08, 0.12, 3.0, 2e-4)
    u = (p[0] + (p[1] - p[0]) * np.exp(-((v / p[2]) ** 2))) * np.sign(v) + p[3] * v
    f = hafc.identify_static_map(v, u)
    assert_allclose([f["fc"], f["fs"], f["vs"], f["sigma2"]], p, rtol=1e-6)
    both = hafc.identify_static_map(v, u, asymmetric=True)
    assert both["negative"]["fc"] == pytest.approx(0.08, rel=1e-6)
    with pytest.raises(hafc.HafcError, match="one direction only"):
        hafc.identify_static_map(v[v > 0], u[v > 0])
    with pytest.raises(hafc.HafcError, match="velocity: expected a 1-D array"):
        hafc.identify_static_map(np.stack([v, v]), u)


def test_identify_static_map_stays_physical() -> None:
    # a slightly negative Coulomb level: Fc on its bound, the viscous term
    # explains the rest
    v = np.concatenate([np.linspace(0.11, 3.8, 20), -np.linspace(0.11, 3.8, 20)])
    f = hafc.identify_static_map(v, -0.004 * np.sign(v) + 0.035 * v)
    assert f["fc"] >= 0 and f["fs"] >= f["fc"] and f["sigma2"] >= 0 and f["vs"] > 0
    assert f["model"] == "coulomb_viscous" and "Fc >= 0" in f["active_bounds"]
    assert f["std_err"][1] is None and f["reason"]
    # a large one, as badly compensated gravity leaves it: the best physical
    # map explains nothing, refused with what the torque looks like
    with pytest.raises(hafc.HafcError, match="aids the motion in both directions"):
        hafc.identify_static_map(v, -0.08 * np.sign(v) + 0.035 * v)
    # a torque sensor's offset is found: the directions' levels 0.09 and 0.05
    f = hafc.identify_static_map(v, 0.07 * np.sign(v) + 0.02 + 0.01 * v)
    assert f["offset"]["b"] == pytest.approx(0.02, rel=1e-6) and f["offset"]["reason"] is None
    assert f["fc"] == pytest.approx(0.07, rel=1e-6)
    # one direction with too few points: the other is kept, the reason given
    keep = (v > 0) | (v < -3.5)
    u = 0.05 * np.sign(v) + 0.01 * v
    both = hafc.identify_static_map(v[keep], u[keep], asymmetric=True)
    assert both["positive"]["fc"] == pytest.approx(0.05, rel=1e-6)
    assert both["negative"] is None and "negative direction" in both["errors"]["negative"]


def test_identify_static_map_fits_the_load_dependence() -> None:
    # friction whose Coulomb level rises by 0.4 per N m of the load, swept
    # against three loads
    speeds = np.concatenate([np.geomspace(0.2, 80, 10), -np.geomspace(0.2, 80, 10)])
    v = np.tile(speeds, 3)
    w = np.repeat([0.0, 0.1, 0.2], speeds.size)
    p, mu = (0.08, 0.12, 3.0, 2e-4), 0.4
    u = (p[0] + mu * w + (p[1] - p[0]) * np.exp(-((v / p[2]) ** 2))) * np.sign(v) + p[3] * v
    f = hafc.identify_static_map(v, u, load=w)
    assert f["load"]["mu"] == pytest.approx(mu, rel=1e-6) and f["load"]["reason"] is None
    assert f["fc"] == pytest.approx(0.08, rel=1e-6) and f["load"]["levels"] == 3
    # friction that falls with the load: held at its bound, said so
    falling = hafc.identify_static_map(v, u - 2 * mu * w * np.sign(v), load=w)
    assert falling["load"]["mu"] == 0.0 and "bound" in falling["load"]["reason"]
    with pytest.raises(hafc.HafcError, match="same load torque"):
        hafc.identify_static_map(v, u, load=np.full(v.size, 0.1))
    with pytest.raises(hafc.HafcError, match="asymmetric"):
        hafc.identify_static_map(v, u, asymmetric=True, load=w)


def _pendulum_log() -> tuple:
    # joint-side moves at 8 speeds each way, a 4096-count encoder, gravity
    # m g l = 0.5 N m and inertia 2e-3 kg m^2 on the joint
    dt, p = 1e-3, (0.05, 0.08, 0.5, 0.01)
    rng = np.random.default_rng(3)
    t, x, u, vel, pos = [], [], [], 0.0, 0.0
    for s in np.geomspace(0.1, 4.0, 8):
        for target in (s, -s):
            ramp = int(np.ceil(abs(target - vel) / 20 / dt))
            a = (target - vel) / (ramp * dt)
            for i in range(ramp + 1000):
                acc = a if i < ramp else 0.0
                f = (p[0] + (p[1] - p[0]) * np.exp(-((vel / p[2]) ** 2))) * np.sign(vel) + p[3] * vel
                t.append(len(t) * dt)
                x.append(np.floor(pos / (2 * np.pi / 4096)) * 2 * np.pi / 4096)
                u.append(f + 0.5 * np.sin(pos) + 2e-3 * acc + rng.normal(0, 2e-3))
                vel += acc * dt
                pos += vel * dt
    return np.array(t), np.array(x), np.array(u), p


def test_points_from_log_and_replay() -> None:
    t, x, u, p = _pendulum_log()
    pts = hafc.points_from_log(t, x, u, gravity=0.5, inertia=2e-3, side="joint")
    assert len(pts["velocity"]) >= 16 and pts["sample_friction"].shape == t.shape
    f = hafc.identify_static_map(pts["velocity"], pts["torque"])
    assert_allclose([f["fc"], f["fs"], f["vs"], f["sigma2"]], p, rtol=0.1)
    with pytest.raises(hafc.HafcError, match="side"):
        hafc.points_from_log(t, x, u, gravity=0.5)
    r = hafc.replay_log(t, x, u, side="joint", gravity=0.5, inertia=2e-3)
    names = [o["scheme"] for o in r["summary"]["observers"]]
    assert names == ["none", "FF-A", "FB-A", "FF-S"]
    assert r["f_hat"]["FF-A"].shape == t.shape and r["k_hat"]["FF-A"].shape == (t.size, 3)
    rms = {o["scheme"]: o["rms"] for o in r["summary"]["observers"]}
    assert rms["FF-S"] < 0.5 * rms["none"]


def _lugre_excitation(seconds: float = 12.0) -> tuple:
    """A sum of sines through a standard LuGre (sigma0 1000, sigma1 3) at
    irregular stamps, the torque with noise."""
    rng = np.random.default_rng(7)
    fc, fs, vs, s0, s1, s2 = 0.5, 0.8, 0.05, 1000.0, 3.0, 0.1
    g = lambda v: fc + (fs - fc) * np.exp(-((v / vs) ** 2))  # noqa: E731
    a, w = np.array([0.3, 0.12, 0.05]), np.array([1.9, 4.4, 7.3])
    ph = np.arange(3.0)
    path = lambda t: (a @ np.sin(w * t + ph), a @ (w * np.cos(w * t + ph)))  # noqa: E731
    ts, xs, us = [], [], []
    t, z = 0.0, 0.0
    while t < seconds:
        x, v = path(t)
        zd = v - s0 * abs(v) * z / g(v)
        ts.append(t)
        xs.append(x)
        us.append(s0 * z + s1 * zd + s2 * v + rng.normal(0, 0.02))
        step = rng.uniform(5e-4, 1.5e-3)
        for _ in range(10):
            h = step / 10
            _, vm = path(t + h / 2)
            zss = np.sign(vm) * g(vm) / s0
            z = zss + (z - zss) * np.exp(-s0 * abs(vm) / g(vm) * h)
            t += h
    return np.array(ts), np.array(xs), np.array(us)


def test_replay_log_scores_given_predictions_and_the_output_error_fit() -> None:
    t, x, u = _lugre_excitation()
    tb = hafc.Testbed()
    n = tb.get("drive.n")
    r = hafc.replay_log(
        t, x, u, side="joint", inertia=0.0, window=0.02, dynamic=True,
        compare={"measured": u, "biased": u + 0.1},
    )
    s = r["summary"]
    d = s["dynamic"]
    # the bristle stiffness on the motor side: sigma0 / N^2
    assert abs(d["sigma0"] * n * n - 1000.0) < 3 * d["std_err"][0] * n * n + 50.0
    assert d["rms"] < d["rms_static"]
    names = [o["scheme"] for o in s["observers"]]
    assert names == ["none", "FF-A", "FB-A", "FF-S", "LuGre"]
    c = {o["scheme"]: o["rms"] * s["to_log_side"] for o in s["compared"]}
    assert c["measured"] < 1e-12 and abs(c["biased"] - 0.1) < 1e-9
    with pytest.raises(hafc.HafcError, match="compare"):
        hafc.replay_log(t, x, u, side="joint", compare={"short": u[:10]})


def test_the_identification_cache_is_the_testbeds_and_clearable() -> None:
    tb = hafc.Testbed()
    assert tb.identifications() == 0
    m = tb.identified()
    assert tb.identifications() == 1
    # a copy derived from it shares the cache; an event does not enter the key
    derived = tb.updated({"drive": {"k_j": 5000.0}})
    derived.identified()
    assert tb.identifications() == 2 and derived.identifications() == 2
    hafc.simulate(tb, executions=2, signals=None,
                  events=[{"execution": 1, "friction.motor.fc": 0.03, "friction.motor.fs": 0.045}])
    assert tb.identifications() == 2
    # another testbed has a cache of its own
    assert hafc.Testbed().identifications() == 0
    tb.clear_identified()
    assert derived.identifications() == 0
    assert tb.identified() == m and tb.identifications() == 1


def test_recorded_setpoints_stream_through_the_look_ahead() -> None:
    tb = hafc.Testbed()
    stream = hafc.SetpointStream(tb)
    assert stream.depth >= stream.lead > 0
    traj = hafc.Trajectory.task(tb)
    t = np.arange(2217) * 1e-3
    ref = np.array([traj.sample(x) for x in t])
    # positions quantised at the motor encoder's resolution, referred to the load
    q = 2 * np.pi / 20000 / 80
    out = stream.run(np.round(ref[:, 0] / q) * q)
    assert out["theta"].shape == t.shape and out["short"] == stream.lead
    # the derived velocity and acceleration stay close to the planner's
    assert np.max(np.abs(out["velocity"] - ref[:, 1])) < 0.02 * np.max(np.abs(ref[:, 1]))
    assert np.max(np.abs(out["acceleration"] - ref[:, 2])) < 0.1 * np.max(np.abs(ref[:, 2]))
    # the preview is the velocity `lead` samples ahead
    lead = stream.lead
    inner = slice(50, 2217 - lead - 50)
    ahead = out["velocity"][lead:][: 2217 - lead]
    assert_allclose(out["velocity_ahead"][: 2217 - lead][inner], ahead[inner], atol=1e-9)
    # step by step: held until depth setpoints arrived, then executed in order
    s = hafc.SetpointStream(tb, depth=10, derivative_step=2)
    assert s.lead == 0  # shorter than the lead: the paper's form
    for k in range(11):
        s.push(0.001 * k, velocity=1.0, task=3, starts=k == 0)
    m = s.next()
    assert m["reference"][0] == 0.0 and m["reference"][1] == 1.0
    assert m["task"] == 3 and m["starts"] and m["paper_form"] and not m["holding"]
    with pytest.raises(hafc.HafcError, match="setpoint.velocity"):
        s.push(0.02, velocity=float("nan"))


def test_a_compensators_learned_state_survives_as_bytes() -> None:
    """Two seconds of a moving task with the motor lagging its reference
    move Hybrid's ``Khat`` (FF-A's law in q0) away from a fresh
    compensator's; the record restores that (to its f32 rounding) into a
    fresh one."""
    tb = hafc.Testbed()
    c = hafc.Compensator(tb, "Hybrid")
    rest = (0.0,) * 5
    fresh = np.array(hafc.Compensator(tb, "Hybrid").step(0.0, rest)["k_hat"])
    w, a = 2 * np.pi, 0.25
    for k in range(2000):
        ph = w * k * 1e-3
        ref = (a * (1 - np.cos(ph)), a * w * np.sin(ph), a * w**2 * np.cos(ph),
               -a * w**3 * np.sin(ph), -a * w**4 * np.cos(ph))
        c.step(tb.get("drive.n") * 0.98 * ref[0], ref)
    c.end_execution()
    rec = c.snapshot(identity=7)
    assert isinstance(rec, bytes) and len(rec) == 432
    d = hafc.Compensator(tb, "Hybrid")
    d.restore(rec, identity=7)
    learned = np.array(c.step(0.0, rest)["k_hat"])
    restored = np.array(d.step(0.0, rest)["k_hat"])
    moved = np.abs(learned - fresh) / np.maximum(np.abs(fresh), 1e-12)
    assert moved.max() > 1e-2, (learned, fresh)
    # the record keeps the state in f32
    assert_allclose(restored, learned, rtol=1e-6)
    with pytest.raises(hafc.HafcError, match="another identity"):
        d.restore(rec, identity=8)
    bad = bytearray(rec)
    bad[100] ^= 4
    with pytest.raises(hafc.HafcError, match="checksum"):
        d.restore(bytes(bad), identity=7)
    with pytest.raises(hafc.HafcError, match="another scheme"):
        hafc.Compensator(tb, "FF-A").restore(rec, identity=7)
    d.begin_task(5)
    assert d.task == 5


def test_a_streamed_program_runs_from_simulate() -> None:
    tb = hafc.Testbed.from_toml(
        '[program]\nsequence = ["A", "B"]\nsends = "position"\n'
        '[[program.tasks]]\nname = "A"\n'
        '[[program.tasks]]\nname = "B"\ndistance = 0.2\nvelocity = 0.5\n'
    )
    r = hafc.simulate(tb, "Hybrid", executions=4, signals=["compensator.u"])
    e = r["executions"]
    assert list(e["task"]) == [0, 1, 0, 1] and e["changed"] == [False] * 4
    assert e["load_2norm"].shape == (4,) and r["non_finite_torque"] == 0


def test_the_payload_estimate_follows_an_unknown_payload() -> None:
    """With ``[payload]`` on and the load inertia doubled from the second
    execution (the compensator not told), ``Jlhat`` rises towards it; off,
    it stays at the configured inertia."""
    tb = hafc.Testbed.from_toml(
        "[payload]\ngamma = 30.0\n[[events]]\nexecution = 1\ndrive.j_l = 2.5388\n"
    )
    r = hafc.simulate(tb, scheme="FF-A", executions=4, seed=1)
    j = r["executions"]["j_l_hat"]
    j_l = hafc.Testbed().get("drive.j_l")
    assert j.shape == (4,) and abs(j[0] / j_l - 1.0) < 0.1
    assert j[-1] > 1.5 * j_l and j[-1] <= 4.0 * j_l
    assert r["signals"]["compensator.j_l_hat"].shape == r["signals"]["t"].shape
    off = hafc.simulate(scheme="FF-A", executions=2, seed=1)["executions"]["j_l_hat"]
    assert_array_equal(off, [j_l, j_l])


def test_the_gravity_torque_is_learned() -> None:
    """An unbalanced payload (10 N m at the joint, its centre of mass on the
    payload's axis): with ``gravity_gamma`` on, ``Ghat``'s cosine part rises
    towards it, one row of two per execution; off, it stays at zero."""
    tb = hafc.Testbed.from_toml(
        "[drive]\ngravity_torque = 10.0\n[payload]\ngravity_gamma = 100.0\n"
    )
    g = hafc.simulate(tb, scheme="FF-A", executions=4, seed=1)["executions"]["g_hat"]
    assert g.shape == (4, 2)
    assert 0.0 < g[0, 1] < g[-1, 1] < 12.0
    off = hafc.simulate(scheme="FF-A", executions=2, seed=1)["executions"]["g_hat"]
    assert_array_equal(off, np.zeros((2, 2)))


def test_a_gravity_log_from_arrays_is_fitted_with_its_gravity() -> None:
    """A joint swept through +-0.8 rad at constant speeds with an unmeasured
    gravity torque (m g l = 20 N m, hanging 0.3 rad off zero) and a torque
    sensor of the other sign: refused as it is, fitted with
    ``torque_sign=-1`` and the windows' gravity regressors."""
    dt, t, theta = 0.005, [], []
    th, now = -0.8, 0.0
    for s in [0.1, 0.2, 0.3, 0.5, 0.8, 1.0]:
        for d in (1.0, -1.0):
            while (d > 0 and th < 0.8) or (d < 0 and th > -0.8):
                t.append(now)
                theta.append(th)
                th += s * d * dt
                now += dt
    t_a, th_a = np.array(t), np.array(theta)
    v = np.gradient(th_a, t_a)
    rng = np.random.default_rng(1)
    torque = (1.1 * np.sign(v) + 2.0 * v + 20.0 * np.sin(th_a - 0.3)
              + 0.02 * rng.standard_normal(th_a.size))
    pts = hafc.points_from_log(t_a, th_a, -torque, side="joint", torque_sign=-1.0)
    assert pts["restarts"] == 0 and pts["duplicates"] == 0
    with pytest.raises(hafc.HafcError, match="explains no more than a constant"):
        hafc.identify_static_map(pts["velocity"], pts["torque"])
    f = hafc.identify_static_map(pts["velocity"], pts["torque"],
                                 gravity=(pts["gravity_sin"], pts["gravity_cos"]))
    assert f["gravity"]["amplitude"] == pytest.approx(20.0, rel=0.02)
    assert f["gravity"]["angle_down"] == pytest.approx(0.3, abs=0.02)
    assert f["fc"] == pytest.approx(1.1, rel=0.02)


def test_points_from_log_fits_the_moving_samples() -> None:
    """An excitation trajectory (two sines, irregular stamps): ``fit="samples"``
    bins its moving samples by speed and counts those left out, and the map
    fitted to the bins is the log's; ``"auto"`` keeps the windows where
    they suffice (here the velocity's slow peaks give some in each
    direction)."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.002, 0.013, 12000))
    th = 0.4 * np.sin(0.9 * t) + 0.2 * np.sin(2.3 * t + 1.0)
    v = 0.36 * np.cos(0.9 * t) + 0.46 * np.cos(2.3 * t + 1.0)
    u = 1.1 * np.sign(v) + 2.0 * v + 0.02 * rng.standard_normal(t.size)
    w = hafc.points_from_log(t, th, u, side="joint", fit="auto")
    assert "selection" not in w and w["velocity"].size >= 8
    pts = hafc.points_from_log(t, th, u, side="joint", fit="samples")
    sel = pts["selection"]
    assert sel["used"] + sel["slow"] + sel["after_reversal"] == sel["samples"]
    assert pts["velocity"].size == 48
    f = hafc.identify_static_map(pts["velocity"], pts["torque"])
    assert f["fc"] == pytest.approx(1.1, abs=3 * f["std_err"][0])
    with pytest.raises(hafc.HafcError, match="fit: "):
        hafc.points_from_log(t, th, u, side="joint", fit="every")


def test_the_module_functions_carry_numpydoc_docstrings() -> None:
    names = ["simulate", "reproduce", "stress", "sweep_plan", "sweep_task",
             "identify_static_map", "points_from_log", "replay_log", "follow"]
    for name in names:
        doc = getattr(hafc._hafc, name).__doc__ or ""
        for section in ("Parameters\n----------", "Returns\n-------"):
            assert section in doc, f"{name}: no {section.splitlines()[0]} section"
        # every parameter of the signature is described
        for p in inspect.signature(getattr(hafc._hafc, name)).parameters:
            assert re.search(rf"^{p}\b|, {p}\b|^{p},", doc, re.M), f"{name}: {p} undocumented"


def test_the_classes_carry_numpydoc_docstrings() -> None:
    """Every class of the compiled module documents its constructor: a
    Parameters section naming each of the constructor's parameters."""
    classes = [c for c in vars(hafc._hafc).values()
               if isinstance(c, type) and not issubclass(c, BaseException)]
    assert len(classes) >= 12
    for cls in classes:
        doc = cls.__doc__ or ""
        assert "Parameters\n----------" in doc, f"{cls.__name__}: no Parameters section"
        try:
            params = inspect.signature(cls).parameters
        except (TypeError, ValueError):  # no constructor (built by static methods)
            params = {}
        for p in params:
            assert re.search(rf"^{p}\b|, {p}\b|^{p},", doc, re.M), f"{cls.__name__}: {p} undocumented"
