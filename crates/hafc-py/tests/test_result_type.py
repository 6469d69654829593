"""One result type: every function that returns a dict returns a
``hafc.Result`` (attribute access, nested results, pickling)."""

import copy
import inspect
import pickle

import numpy as np
import pytest

import hafc


def test_simulate_returns_a_result_with_attribute_access() -> None:
    r = hafc.simulate(hafc.Testbed(), executions=2, signals=None)
    assert isinstance(r, hafc.SimulationResult) and isinstance(r, dict)
    assert r.scheme == r["scheme"] == "Hybrid"
    # the dicts inside are results too
    assert isinstance(r.executions, hafc.Result)
    np.testing.assert_array_equal(r.executions.load_2norm, r["executions"]["load_2norm"])
    assert len(r.executions.load_2norm) == 2
    assert "executions" in dir(r)
    with pytest.raises(AttributeError, match="no key 'norm'.*executions"):
        r.norm  # noqa: B018


def test_a_result_pickles_and_copies_as_its_type() -> None:
    r = hafc.simulate(hafc.Testbed(), executions=2, signals=None)
    for back in (pickle.loads(pickle.dumps(r)), copy.deepcopy(r)):
        assert type(back) is hafc.SimulationResult
        assert type(back.executions) is hafc.Result
        np.testing.assert_array_equal(back.executions.load_2norm, r.executions.load_2norm)
    assert "scheme: 'Hybrid'" in repr(r)


def test_the_wrappers_keep_their_signatures_and_docstrings() -> None:
    for f in (hafc.simulate, hafc.identify_static_map, hafc.points_from_log, hafc.replay_log,
              hafc.follow):
        compiled = getattr(hafc._hafc, f.__name__)
        assert inspect.signature(f) == inspect.signature(compiled)
        assert f.__doc__ == compiled.__doc__


def test_identify_static_map_returns_a_friction_map() -> None:
    v = np.array([-4.0, -2.0, -1.0, -0.5, -0.2, 0.2, 0.5, 1.0, 2.0, 4.0])
    f = np.sign(v) * (0.1 + 0.03 * np.exp(-(v / 0.8) ** 2)) + 0.01 * v
    m = hafc.identify_static_map(v, f)
    assert isinstance(m, hafc.FrictionMap)
    assert m.fc == m["fc"] and 0.09 < m.fc < 0.11
    assert isinstance(m.speed_range, hafc.Result)


def test_the_tables_and_sweeps_are_results() -> None:
    assert issubclass(hafc.SchemeTable, hafc.Result)
    assert issubclass(hafc.StressResult, hafc.Result)
    assert issubclass(hafc.SweepResult, hafc.Result)
    assert issubclass(hafc.McapLog, hafc.Result)


def test_references_transitions_and_states_are_named_tuples() -> None:
    tb = hafc.Testbed()
    traj = hafc.Trajectory(0.0, 0.5, velocity=0.8, acceleration=8.0, jerk=150.0, snap=5000.0)
    r = traj.sample(0.1)
    assert isinstance(r, hafc.Reference) and isinstance(r, tuple)
    assert r.velocity == r[1] and r.snap == r[4]
    # a named tuple goes where a plain one did
    gen = hafc.ReferenceGenerator(n=80.0, k_j=6000.0, j_m=1e-4, j_l=1.27, filter_hz=3.0, dt=1e-3)
    m = gen.step(r)
    assert isinstance(m, hafc.MotorReference) and m.theta == m[0]
    sup = hafc.Supervisor()
    sup.accumulate(1e-3)
    t = sup.end_execution()
    assert isinstance(t, hafc.Transition)
    assert (t.before, t.after) == (t[1], t[2]) and t.before in ("q0", "q1")
    plant = hafc.Plant(tb)
    s = plant.state
    assert isinstance(s, hafc.PlantState) and s.theta_l == s[2]
    ctl = hafc.Controller(k_p=40.0, k_v=0.05, k_i=1.0, u_max=2.0, dt=1e-3, j_m=1e-4)
    c = ctl.step(1e-3, 0.0, 0.0)
    assert isinstance(c, hafc.ControllerOutput) and isinstance(c.saturated, bool)
