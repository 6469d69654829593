"""The MuJoCo model is the testbed's joint: same resonances, same closed
loop. Skipped where the benchmark extra (mujoco) is not installed (the
test command installs it and fails on any skip)."""

import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco", reason="needs mujoco: pip install 'hafc[bench]'")
sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_joint as mj  # noqa: E402


@pytest.mark.parametrize("changes", [{}, {"drive.n": 120.0}, {"drive.j_l": 2.5, "drive.k_j": 9000.0}])
def test_the_model_has_the_testbeds_resonance_and_anti_resonance(changes) -> None:
    tb = mj.scenario(changes)
    anti, res = mj.resonances(tb)
    want_anti, want_res = tb.resonances()
    assert abs(anti - want_anti) <= 1e-3 * want_anti
    assert abs(res - want_res) <= 1e-3 * want_res


def test_the_mujoco_loop_agrees_with_hafc_within_a_tenth_of_a_percent() -> None:
    tb = mj.scenario()
    theirs = mj.closed_loop(tb, "FF-A", 1, mj.MujocoPlant(tb, 64, "Euler"))
    ours = mj.hafc_loop(tb, "FF-A", 1)
    assert mj.deviation(theirs, ours) <= 1e-3, (theirs, ours)
    # and MuJoCo's error shrinks with its step (first order): a coarser step is further off
    coarse = mj.closed_loop(tb, "FF-A", 1, mj.MujocoPlant(tb, 16, "Euler"))
    assert mj.deviation(coarse, ours) > 2.0 * mj.deviation(theirs, ours)


def test_the_harness_reproduces_hafc_simulate_around_hafcs_plant() -> None:
    tb = mj.scenario()
    a = mj.closed_loop(tb, "FF-C", 1, mj.HafcPlant(tb))
    b = mj.hafc_loop(tb, "FF-C", 1)
    assert mj.deviation(a, b) <= 1e-12


def test_the_model_refuses_what_mujoco_cannot_express() -> None:
    tb = mj.scenario({"friction.asymmetry": 0.8})
    with pytest.raises(ValueError, match="friction.asymmetry: MuJoCo's LuGre friction is symmetric"):
        mj.model_xml(tb, 1e-4)
    tb = mj.scenario({"sensors.ideal": False})
    with pytest.raises(ValueError, match="sensors.ideal"):
        mj.model_xml(tb, 1e-4)
