"""hafc.simulate_arm: the arm in closed loop from Python (docs/arm.md)."""

import numpy as np
import pytest


def test_the_joint_torque_keeps_the_manutec_tool_on_its_path() -> None:
    import hafc

    arm = hafc.Arm.shipped("manutec_r3")
    told = hafc.simulate_arm(arm, scheme="No-Comp", executions=1)
    blind = hafc.simulate_arm(arm, scheme="No-Comp", executions=1, joint_torque=False)
    assert isinstance(told, hafc.ArmResult)
    assert told.load_2norm.shape == (1, arm.dof) and told.mode.shape == (1, arm.dof)
    assert np.all(np.isfinite(told.load_2norm))
    # the same run as the Rust test's: 5.6 mm against 49.0 mm RMS
    assert told.tool_rms[0] < 0.2 * blind.tool_rms[0], (told.tool_rms, blind.tool_rms)
    assert told.tool_max[0] >= told.tool_rms[0]


def test_an_arm_without_drives_or_a_bad_scheme_is_refused() -> None:
    import hafc

    with pytest.raises(hafc.HafcError, match="no drives"):
        hafc.simulate_arm(hafc.Arm.shipped("iiwa14"))
    with pytest.raises(hafc.HafcError, match="scheme"):
        hafc.simulate_arm(hafc.Arm.shipped("manutec_r3"), scheme="PID")
