"""The default joint as a MuJoCo model, and the testbed's closed loop around
it: a benchmark peer for hafc's plant, not a part of hafc.

The model (MJCF, built from an ``hafc.Testbed``):

- two hinge joints, the motor (inertia ``J_m``) and the load (``J_l``), on
  two bodies without gravity or contact;
- the compliant reducer as a fixed tendon of length ``theta_m / N - theta_l``
  with stiffness ``k_j`` and damping ``d_j``: its force ``tau_j`` reaches the
  motor through the coefficient ``1/N`` and the load through ``-1``, which is
  the coupling of the spec's (1)-(2);
- the three LuGre frictions (motor bearing and gear on the motor joint, load
  bearing on the load joint) as passive ``dcmotor`` actuators with their
  ``lugre`` attribute (MuJoCo 3.7 and later), ``sigma2`` as joint damping;
- the drive torque as a ``motor`` actuator clamped to ``u_max``.

What MuJoCo cannot express is refused rather than approximated: asymmetric
friction (``friction.asymmetry``), the transmission error, and non-ideal
sensors (the loop reads the exact motor angle).

The controller is hafc's own ``Compensator`` (the step-level class), called
once per control period with the exact motor angle, so that the plant is the
only thing that differs between the two loops.
"""

from __future__ import annotations

import time
from typing import Dict, List, Tuple

import numpy as np

import hafc
from accuracy import Loop, deviation, hafc_loop, refined  # noqa: F401 (re-exported)

try:
    import mujoco
except ImportError as e:  # pragma: no cover - exercised by hand
    raise SystemExit(
        "the MuJoCo peer needs the benchmark extra: pip install 'mujoco>=3.7'"
    ) from e


def _lugre(e: Dict[str, float]) -> str:
    return f'{e["sigma0"]!r} {e["sigma1"]!r} {e["fc"]!r} {e["fs"]!r} {e["vs"]!r}'


def _refuse_what_mujoco_cannot_model(d: Dict) -> None:
    if d["friction"]["asymmetry"] != 1.0:
        raise ValueError("friction.asymmetry: MuJoCo's LuGre friction is symmetric; set it to 1")
    if d["transmission_error"]["amplitude"] != 0.0:
        raise ValueError("transmission_error.amplitude: the MuJoCo model has none; set it to 0")
    if not d["sensors"]["ideal"]:
        raise ValueError("sensors.ideal: the loop reads the exact motor angle; set it to true")


def model_xml(tb: hafc.Testbed, timestep: float, integrator: str = "Euler", friction: bool = True) -> str:
    """The MJCF text of ``tb``'s joint; ``friction=False`` leaves the LuGre
    elements and the viscous terms out (for the linear checks)."""
    d = tb.to_dict()
    _refuse_what_mujoco_cannot_model(d)
    dr, fr = d["drive"], d["friction"]
    fm, fg, fl = fr["motor"], fr["gear"], fr["load"]
    damping_m = fm["sigma2"] + fg["sigma2"] if friction else 0.0
    damping_l = fl["sigma2"] if friction else 0.0
    passive = ""
    if friction:
        passive = "".join(
            f'\n    <dcmotor name="{name}" joint="{joint}" input="none" motorconst="0" '
            f'resistance="1" lugre="{_lugre(e)}"/>'
            for name, joint, e in [("motor_bearing", "motor", fm), ("gear", "motor", fg), ("load_bearing", "load", fl)]
        )
    return f"""<mujoco model="hafc two-mass joint">
  <option timestep="{timestep!r}" integrator="{integrator}" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="rotor">
      <joint name="motor" type="hinge" axis="0 0 1" damping="{damping_m!r}"/>
      <inertial pos="0 0 0" mass="1" diaginertia="{dr["j_m"]!r} {dr["j_m"]!r} {dr["j_m"]!r}"/>
    </body>
    <body name="link" pos="1 0 0">
      <joint name="load" type="hinge" axis="0 0 1" damping="{damping_l!r}"/>
      <inertial pos="0 0 0" mass="1" diaginertia="{dr["j_l"]!r} {dr["j_l"]!r} {dr["j_l"]!r}"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="reducer" stiffness="{dr["k_j"]!r}" damping="{dr["d_j"]!r}" springlength="0">
      <joint joint="motor" coef="{1.0 / dr["n"]!r}"/>
      <joint joint="load" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="torque" joint="motor" ctrlrange="{-dr["u_max"]!r} {dr["u_max"]!r}"/>{passive}
  </actuator>
</mujoco>
"""


def resonances(tb: hafc.Testbed) -> Tuple[float, float]:
    """Anti-resonance and resonance (Hz) of the MuJoCo model as MuJoCo
    linearises it (``mjd_transitionFD``, friction left out: LuGre bristles
    at rest would add their stiffness).

    The resonance is the natural frequency of the oscillatory poles; the
    anti-resonance that of the oscillatory zeros of the transfer from the
    drive torque to the motor angle (relative degree one in MuJoCo's
    discretisation, so the zeros are the eigenvalues of
    ``A - B C A / (C B)``)."""
    h = 1e-5
    m = mujoco.MjModel.from_xml_string(model_xml(tb, h, "Euler", friction=False))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    nx = 2 * m.nv + m.na
    a = np.zeros((nx, nx))
    b = np.zeros((nx, m.nu))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, a, b, None, None)
    bu = b[:, 0]
    c = np.zeros(nx)
    c[0] = 1.0  # the motor angle

    def oscillatory(eig: np.ndarray) -> float:
        s = np.log(eig[np.abs(eig.imag) > 1e-9].astype(complex)) / h
        return float(np.max(np.abs(s)) / (2.0 * np.pi))

    poles = np.linalg.eigvals(a)
    zeros = np.linalg.eigvals(a - np.outer(bu, c @ a) / (c @ bu))
    return oscillatory(zeros), oscillatory(poles)


def _reference(tb: hafc.Testbed) -> np.ndarray:
    task = hafc.Trajectory.task(tb)
    dt = tb.get("timing.dt")
    per = int(round(task.duration() / dt))
    return task.sample_many(np.arange(per) * dt)


class MujocoPlant:
    """The joint in MuJoCo, advanced over one control period at a time."""

    def __init__(self, tb: hafc.Testbed, steps_per_period: int, integrator: str) -> None:
        dt = tb.get("timing.dt")
        self.model = mujoco.MjModel.from_xml_string(model_xml(tb, dt / steps_per_period, integrator))
        self.data = mujoco.MjData(self.model)
        self.steps = steps_per_period

    def theta_m(self) -> float:
        return float(self.data.qpos[0])

    def theta_l(self) -> float:
        return float(self.data.qpos[1])

    def advance(self, u: float) -> None:
        self.data.ctrl[0] = u
        mujoco.mj_step(self.model, self.data, nstep=self.steps)


class HafcPlant:
    """hafc's plant behind the same interface (ideal sensors): the check
    that the loop below reproduces ``hafc.simulate``."""

    def __init__(self, tb: hafc.Testbed) -> None:
        self.plant = hafc.Plant(tb)

    def theta_m(self) -> float:
        return self.plant.state[0]

    def theta_l(self) -> float:
        return self.plant.state[2]

    def advance(self, u: float) -> None:
        self.plant.advance(u)


def closed_loop(tb: hafc.Testbed, scheme: str, executions: int, plant) -> Loop:
    """``scheme``'s compensator around ``plant``, sample by sample, with the
    ordering of ``hafc.simulate``: the torque computed from this sample's
    motor angle is held over the next period (one more period when
    ``drive.delay`` is set)."""
    ref = _reference(tb)
    rows = [tuple(r) for r in ref]
    comp = hafc.Compensator(tb, scheme)
    delay = bool(tb.get("drive.delay"))
    load, motor = [], []
    torques = np.empty(executions * len(rows))
    k = 0
    u_prev = 0.0
    t0 = time.perf_counter()
    for _ in range(executions):
        e_l = np.empty(len(rows))
        e_m = np.empty(len(rows))
        for i, r in enumerate(rows):
            o = comp.step(plant.theta_m(), r)
            e_l[i] = plant.theta_l() - r[0]
            e_m[i] = o["e"]
            u = o["u"]
            torques[k] = u_prev if delay else u
            plant.advance(torques[k])
            u_prev = u
            k += 1
        comp.end_execution()
        load.append(float(np.sqrt(e_l @ e_l)))
        motor.append(float(np.sqrt(e_m @ e_m)))
    return Loop(np.array(load), np.array(motor), time.perf_counter() - t0, torques)


def replay(tb: hafc.Testbed, torques: np.ndarray, plant) -> float:
    """Wall time of ``plant`` advanced through ``torques`` in open loop: the
    plant's own cost, without the controller and its Python calls."""
    t0 = time.perf_counter()
    for u in torques:
        plant.advance(float(u))
    return time.perf_counter() - t0


def scenario(changes: Dict[str, object] | None = None) -> hafc.Testbed:
    """The default testbed with ideal sensors, and ``changes`` (testbed keys)."""
    tb = hafc.Testbed()
    tb.set("sensors.ideal", True)
    for k, v in (changes or {}).items():
        tb.set(k, v)
    return tb


def steps_list(lo: int, hi: int) -> List[int]:
    out, n = [], lo
    while n <= hi:
        out.append(n)
        n *= 2
    return out
