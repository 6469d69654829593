"""What numpy users pass: array-likes converted to contiguous float64,
refusals that name the argument or the key, and step-level classes that
refuse non-finite input instead of returning garbage."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import hafc

NAN, INF = float("nan"), float("inf")


def static_map_points():
    v = np.concatenate([np.geomspace(0.2, 80, 16), -np.geomspace(0.2, 80, 16)])
    p = (0.08, 0.12, 3.0, 2e-4)
    u = (p[0] + (p[1] - p[0]) * np.exp(-((v / p[2]) ** 2))) * np.sign(v) + p[3] * v
    return v, u


def fitted(f):
    return [f["fc"], f["fs"], f["vs"], f["sigma2"]]


def test_identify_static_map_takes_any_array_like_of_real_numbers() -> None:
    v, u = static_map_points()
    want = fitted(hafc.identify_static_map(v, u))
    assert fitted(hafc.identify_static_map(list(v), tuple(u))) == want
    # a strided slice (not contiguous)
    vv, uu = np.repeat(v, 2), np.repeat(u, 2)
    assert not vv[::2].flags["C_CONTIGUOUS"]
    assert fitted(hafc.identify_static_map(vv[::2], uu[::2])) == want
    # float32 and integer arrays are converted (float32 rounds the data)
    assert_allclose(fitted(hafc.identify_static_map(v.astype(np.float32), u.astype(np.float32))),
                    want, rtol=1e-4)
    vi = np.array([1, 2, 3, 5, 8, 13, 21, 34, 55, 80, -1, -2, -3, -5, -8, -13, -21, -34, -55, -80])
    ui = np.interp(vi, v[np.argsort(v)], u[np.argsort(v)])
    assert fitted(hafc.identify_static_map(vi, ui)) == fitted(
        hafc.identify_static_map(vi.astype(np.float64), ui))
    assert vi.dtype == np.int64


def test_identify_static_map_takes_pandas_series() -> None:
    pd = pytest.importorskip("pandas", reason="needs pandas: pip install 'hafc[sweep]'")
    v, u = static_map_points()
    got = hafc.identify_static_map(pd.Series(v), pd.Series(u))
    assert fitted(got) == fitted(hafc.identify_static_map(v, u))


@pytest.mark.parametrize(
    "velocity, message",
    [
        (np.zeros((4, 8)), r"velocity: expected a 1-D array of numbers, got shape \(4, 8\)"),
        (["a", "b"], r"velocity: expected real numbers, got an array of <U1"),
        (np.ones(32, dtype=complex), r"velocity: expected real numbers, got an array of complex128"),
        (np.ones(32, dtype=bool), r"velocity: expected real numbers, got an array of bool"),
        ([1.0, None, 2.0], r"velocity\[1\]: must be finite, got NaN"),  # None converts to NaN
        ([[1.0], [2.0, 3.0]], r"velocity: expected an array-like of real numbers"),
    ],
)
def test_identify_static_map_refuses_what_is_not_a_vector_of_reals(velocity, message) -> None:
    _, u = static_map_points()
    with pytest.raises(hafc.HafcError, match=message):
        hafc.identify_static_map(velocity, u)


def test_non_finite_data_is_refused_naming_the_element() -> None:
    v, u = static_map_points()
    u = u.copy()
    u[3] = NAN
    with pytest.raises(hafc.HafcError, match=r"torque\[3\]: must be finite, got NaN"):
        hafc.identify_static_map(v, u)


def test_trajectory_samples_any_array_like_of_times() -> None:
    traj = hafc.Trajectory(0.0, 1.0, velocity=1.0, acceleration=10.0, jerk=200.0, snap=1e4)
    want = traj.sample_many(np.array([0.0, 1.0, 2.0]))
    assert np.array_equal(traj.sample_many([0, 1, 2]), want)
    assert np.array_equal(traj.sample_many(np.arange(3)), want)
    with pytest.raises(hafc.HafcError, match=r"t: expected a 1-D array"):
        traj.sample_many(np.zeros((2, 2)))
    with pytest.raises(hafc.HafcError, match=r"t\[1\]: must be finite"):
        traj.sample_many([0.0, INF])
    with pytest.raises(hafc.HafcError, match=r"^t: must be finite"):
        traj.sample(NAN)


@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_non_finite_configuration_values_name_the_key(bad) -> None:
    tb = hafc.Testbed()
    with pytest.raises(hafc.HafcError, match=r"drive\.k_j: must be finite"):
        tb.set("drive.k_j", bad)
    assert tb == hafc.Testbed()  # unchanged
    with pytest.raises(hafc.HafcError, match=r"friction\.load\.fc: must be finite"):
        hafc.Testbed.from_dict({"friction": {"load": {"fc": bad}}})
    with pytest.raises(hafc.HafcError, match=r'vary\."?drive\.j_l"?\[1\]: must be finite'):
        hafc.sweep(vary={"drive.j_l": [1.0, bad]}, schemes=["FF-A"], executions=1)


def test_numpy_scalars_are_configuration_values() -> None:
    tb = hafc.Testbed()
    tb.set("drive.k_j", np.float32(6000.0))
    tb.set("sensors.ideal", np.bool_(True))
    tb.set("timing.substeps", np.int64(16))
    assert (tb.get("drive.k_j"), tb.get("sensors.ideal"), tb.get("timing.substeps")) == (6000.0, True, 16)


def observer() -> hafc.AdaptiveObserver:
    return hafc.AdaptiveObserver(
        form="feedforward", beta=1e3, fc=1.0, fs=1.5, vs=0.1, gamma=(1.0, 1.0, 1.0),
        gamma3=1.0, gamma4=1.0, k_s=1.0, sigma0=1.0, sigma1=0.0, sigma2=0.0, dt=1e-3)


def test_step_level_classes_refuse_non_finite_input_and_keep_their_state() -> None:
    f = hafc.FrictionModel(beta=1e3, fc=1.0, fs=1.5, vs=0.1)
    with pytest.raises(hafc.HafcError, match=r"^dt: must be positive and finite, got -0.001"):
        f.step_z(0.0, 1.0, -1e-3)
    with pytest.raises(hafc.HafcError, match=r"^v: must be finite"):
        f.step_z(0.0, NAN, 1e-3)
    for call in (lambda: f.g(NAN), lambda: f.z_dot(INF, 0.0), lambda: f.regressor(NAN, 0.0)):
        with pytest.raises(hafc.HafcError, match=r"^v: must be finite"):
            call()
    assert math.isfinite(f.step_z(0.0, 1.0, 1e-3))

    o, fresh = observer(), observer()
    with pytest.raises(hafc.HafcError, match=r"^v: must be finite"):
        o.step(NAN, 0.0)
    with pytest.raises(hafc.HafcError, match=r"^p: must be finite"):
        o.step(1.0, INF)
    assert o.k_hat == fresh.k_hat
    assert o.step(1.0, 0.1) == fresh.step(1.0, 0.1)

    def controller() -> hafc.Controller:
        return hafc.Controller(k_p=100.0, k_v=0.01, k_i=1.0, u_max=2.0, dt=1e-3, j_m=1e-4)

    c, c0 = controller(), controller()
    for args, name in [((NAN, 0.0, 0.0), "e"), ((0.0, INF, 0.0), "e_dot"), ((0.0, 0.0, NAN), "u_ff")]:
        with pytest.raises(hafc.HafcError, match=rf"^{name}: must be finite"):
            c.step(*args)
    assert c.step(0.1, 0.0, 0.0) == c0.step(0.1, 0.0, 0.0)

    r = hafc.ReferenceGenerator(n=80.0, k_j=6000.0, j_m=1e-4, j_l=1.2, filter_hz=100.0, dt=1e-3)
    with pytest.raises(hafc.HafcError, match=r"^reference\[2\]: must be finite"):
        r.step((0.0, 0.0, NAN, 0.0, 0.0))
    with pytest.raises(hafc.HafcError, match=r"^f_hat: must be finite"):
        r.torque_feedforward(0.0, 0.0, NAN)

    s = hafc.Supervisor()
    with pytest.raises(hafc.HafcError, match=r"^e_m: must be finite"):
        s.accumulate(INF)
    s.accumulate(0.01)
    assert s.end_execution()[0] == pytest.approx(0.01)

    p = hafc.Plant(hafc.Testbed())
    with pytest.raises(hafc.HafcError, match=r"^u: must be finite"):
        p.advance(NAN)
    assert p.state == (0.0, 0.0, 0.0, 0.0)


def test_whole_blocks_reject_a_non_finite_sample_with_their_flag() -> None:
    # the compensator and the estimator take sensor readings, which can be
    # anything: they reject the sample (the core's flag) and keep their state
    tb = hafc.Testbed()
    comp = hafc.Compensator(tb, "Hybrid")
    out = comp.step(NAN, (0.0, 0.0, 0.0, 0.0, 0.0))
    assert out["rejected"] and math.isfinite(out["u"])
    assert not comp.step(0.0, (0.0, 0.0, 0.0, 0.0, 0.0))["rejected"]
    est = hafc.LoadEstimator(tb)
    assert est.step(0.0, NAN, 0.0, 1.0)["skipped"][1]
