"""The arm's rigid-body dynamics against Pinocchio (an independent
implementation, the ``pin`` package), read from the same URDF: ``M(q)``,
``C(q, q') q'``, ``g(q)``, the inverse dynamics and the tool point on 1,000
random configurations of each shipped arm."""

import numpy as np
import pytest

import hafc

pin = pytest.importorskip("pinocchio")

GRAVITY = 9.80665


def pinocchio_model(text: str):
    model = pin.buildModelFromXML(text)
    model.gravity.linear = np.array([0.0, 0.0, -GRAVITY])
    return model, model.createData()


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def report():
    """scripts/arm_report.py, whose comparison writes docs/results/arm.md."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "scripts" / "arm_report.py"
    spec = importlib.util.spec_from_file_location("arm_report", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name, tool", [("iiwa14", "iiwa_link_ee"), ("manutec_r3", "r3_flange")])
def test_the_dynamics_agree_with_pinocchio(name: str, tool: str) -> None:
    arm = hafc.Arm.shipped(name)
    model, _ = pinocchio_model(arm.source_urdf)
    assert model.nq == model.nv == arm.dof
    # Pinocchio's joints in the same order as hafc's
    assert [model.names[i] for i in range(1, model.njoints)] == arm.joint_names
    worst = report().worst(name, tool)
    print(name, {k: f"{v:.2e}" for k, v in worst.items()})
    assert all(v < 1e-10 for v in worst.values()), worst


def test_the_arm_refuses_bad_input_naming_it() -> None:
    arm = hafc.Arm.shipped("iiwa14")
    with pytest.raises(hafc.HafcError, match="q: expected 7 values, one per joint, got 3"):
        arm.mass_matrix([0.0, 0.0, 0.0])
    with pytest.raises(hafc.HafcError, match=r"qd\[2\]: must be finite"):
        arm.coriolis(np.zeros(7), [0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(hafc.HafcError, match="no shipped arm 'ur5'"):
        hafc.Arm.shipped("ur5")
    text = arm.source_urdf.replace('type="revolute"', 'type="prismatic"', 1)
    with pytest.raises(hafc.HafcError, match="urdf: joint 'iiwa_joint_1': type Prismatic is not supported"):
        hafc.Arm.from_urdf(text)


@pytest.mark.parametrize("name, tool", [("iiwa14", "iiwa_link_ee"), ("manutec_r3", "r3_flange")])
def test_a_payload_and_the_written_urdf_agree_with_pinocchio(name: str, tool: str) -> None:
    """The payload merged into the last body against Pinocchio's own
    ``appendBodyToJoint`` at the tool frame; the written URDF read by
    Pinocchio as the same arm."""
    mass, com = 7.5, np.array([0.02, -0.01, 0.09])
    inertia = np.array([[0.03, 0.001, 0.0], [0.001, 0.02, 0.002], [0.0, 0.002, 0.01]])
    arm = hafc.Arm.shipped(name).with_payload(mass, com, inertia)
    model, data = pinocchio_model(hafc.Arm.shipped(name).source_urdf)
    frame = model.frames[model.getFrameId(tool)]
    model.appendBodyToJoint(frame.parentJoint, pin.Inertia(mass, com, inertia), frame.placement)
    data = model.createData()
    written, wdata = pinocchio_model(arm.to_urdf(name))
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, arm.dof)
        qd = rng.uniform(-2.0, 2.0, arm.dof)
        m_pin = pin.crba(model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert relative(arm.mass_matrix(q), m_pin) < 1e-10
        assert relative(arm.gravity(q), pin.computeGeneralizedGravity(model, data, q)) < 1e-10
        nle = pin.nonLinearEffects(model, data, q, qd)
        assert relative(arm.coriolis(q, qd) + arm.gravity(q), nle) < 1e-10
        assert relative(arm.gravity(q), pin.computeGeneralizedGravity(written, wdata, q)) < 1e-10
    with pytest.raises(hafc.HafcError, match="payload.mass: must be finite and not negative"):
        arm.with_payload(-1.0, [0, 0, 0])
    with pytest.raises(hafc.HafcError, match="payload.inertia: must be finite and symmetric"):
        arm.with_payload(1.0, [0, 0, 0], [[1, 2, 0], [0, 1, 0], [0, 0, 1]])


def test_the_manutec_r3_ships_with_its_drives(tmp_path) -> None:
    arm = hafc.Arm.shipped("manutec_r3")
    drives = arm.joint_testbeds
    assert [d.get("drive.n") for d in drives] == [105.0, 210.0, 60.0, 99.0, 79.2, 99.0]
    m = arm.mass_matrix(np.zeros(6))
    assert [d.get("drive.j_l") for d in drives] == pytest.approx(list(np.diag(m)), rel=0, abs=0)
    assert hafc.Arm.shipped("iiwa14").joint_testbeds == []
    # an arm file of one's own: a URDF beside it, errors named as written
    (tmp_path / "arm.urdf").write_text(arm.source_urdf)
    joints = "".join("[[arm.joints]]\ndrive = { n = 105.0, j_m = 0.0013, k_j = 474075.0, d_j = 55.0, u_max = 10.0 }\n"
                     for _ in range(6))
    (tmp_path / "arm.toml").write_text(f'[arm]\nurdf = "arm.urdf"\n{joints}')
    own = hafc.Arm.from_file(tmp_path / "arm.toml")
    assert own.dof == 6 and len(own.joint_testbeds) == 6
    (tmp_path / "bad.toml").write_text(f'[arm]\nurdf = "arm.urdf"\n{joints}'.replace("k_j = 474075.0", "k_j = 0.0", 1))
    with pytest.raises(hafc.HafcError, match=r"bad.toml: arm.joints\[0\].drive.k_j"):
        hafc.Arm.from_file(tmp_path / "bad.toml")
