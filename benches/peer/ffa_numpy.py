"""The FF-A closed loop of the default testbed, written in NumPy the way a
researcher would write it: a benchmark peer and cross-check for hafc, not a
part of it.

Same model and the same numerics as hafc-sim and hafc-core, so that the two
agree to rounding:

- plant: the two-mass joint (1)-(2) with three LuGre frictions (motor
  bearing, gear, load bearing), the torque held over the control period,
  split into RK4 substeps; a bristle state whose rate exceeds 1/h is frozen
  in the RK4 step and advanced by two exact half steps around it (hafc's
  integration without slaving: ``timing.slaved_rate`` at 1e300 and
  ``timing.slow_substeps`` and ``timing.sliding_substeps`` equal to
  ``timing.substeps``);
- compensator: F1 (10) and F2 (9), the FF-A observer (27) with the exact
  one-sample solution of its internal state, the adaptation of Khat, and
  the feedback law (11) with clamping and conditional integration;
- sensors ideal (exact motor angle), the reference taken from hafc's task
  trajectory as numbers.

The parameters come from an ``hafc.Testbed`` (its TOML values and its
friction identification), so the scenario is the one ``hafc.simulate`` runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict

import numpy as np

import hafc


@dataclass
class Params:
    """Everything the loop needs, in SI units."""

    dt: float
    substeps: int
    n: float
    j_m: float
    j_l: float
    k_j: float
    d_j: float
    u_max: float
    delay: bool
    asymmetry: float
    # friction elements: motor bearing, gear (motor side), load bearing
    fc: np.ndarray
    fs: np.ndarray
    vs: np.ndarray
    sigma0: np.ndarray
    sigma1: np.ndarray
    sigma2: np.ndarray
    # compensator
    k_p: float
    k_v: float
    k_i: float
    beta: float
    gamma: np.ndarray
    k_s: float
    fc_hat: float
    fs_hat: float
    vs_hat: float
    k0: np.ndarray

    @staticmethod
    def from_testbed(tb: hafc.Testbed) -> "Params":
        d: Dict[str, Any] = tb.to_dict()
        if d["transmission_error"]["amplitude"] != 0.0:
            raise ValueError("transmission_error.amplitude: the peer models none")
        t = d["timing"]
        if t["slaved_rate"] < 1e300 or min(t["slow_substeps"], t["sliding_substeps"]) < t["substeps"]:
            raise ValueError(
                "timing.slaved_rate: the peer integrates without slaving; set it to 1e300, "
                "and timing.slow_substeps and timing.sliding_substeps to timing.substeps"
            )
        drive, fr, obs, ctl = d["drive"], d["friction"], d["observer"], d["controller"]
        el = [fr["motor"], fr["gear"], fr["load"]]
        ident = tb.identified()
        beta = obs["beta"]
        # observers start at half of the identified values (sigma1 = 0)
        sigma0_hat, sigma1_hat, sigma2_hat = beta / 2.0, 0.0, ident["sigma2"] / 2.0
        return Params(
            dt=d["timing"]["dt"],
            substeps=d["timing"]["substeps"],
            n=drive["n"],
            j_m=drive["j_m"],
            j_l=drive["j_l"],
            k_j=drive["k_j"],
            d_j=drive["d_j"],
            u_max=drive["u_max"],
            delay=drive["delay"],
            asymmetry=fr["asymmetry"],
            fc=np.array([e["fc"] for e in el]),
            fs=np.array([e["fs"] for e in el]),
            vs=np.array([e["vs"] for e in el]),
            sigma0=np.array([e["sigma0"] for e in el]),
            sigma1=np.array([e["sigma1"] for e in el]),
            sigma2=np.array([e["sigma2"] for e in el]),
            k_p=ctl["k_p"],
            k_v=ctl["k_v"],
            k_i=ctl["k_i"],
            beta=beta,
            gamma=np.array(obs["gamma"], dtype=float),
            k_s=obs["k_s"],
            fc_hat=ident["fc"],
            fs_hat=max(ident["fs"], ident["fc"]),
            vs_hat=ident["vs"],
            k0=np.array([sigma1_hat + sigma2_hat, sigma0_hat, beta * sigma1_hat]),
        )


class Plant:
    """The two-mass joint, state ``[th_m, w_m, th_l, w_l, z_m, z_h, z_l]``."""

    def __init__(self, p: Params) -> None:
        self.p = p
        self.dfs = p.fs - p.fc
        self.inv_vs = 1.0 / p.vs
        self.bristles = p.fs > 0.0
        self.y = np.zeros(7)

    def g(self, v: np.ndarray) -> np.ndarray:
        s = np.where(v < 0.0, self.p.asymmetry, 1.0)
        r = v * self.inv_vs
        r2 = r * r
        return np.where(r2 > 50.0, s * self.p.fc, s * (self.p.fc + self.dfs * np.exp(-r2)))

    def speeds(self, y: np.ndarray) -> np.ndarray:
        return np.array([y[1], y[1], y[3]])

    def deriv(self, y: np.ndarray, u: float, frozen: np.ndarray) -> np.ndarray:
        p = self.p
        v = self.speeds(y)
        z = y[4:]
        zd = v - p.sigma0 * np.abs(v) * z / self.g(v)
        f = np.where(self.bristles, p.sigma0 * z + p.sigma1 * zd + p.sigma2 * v, p.sigma2 * v)
        zd = np.where(self.bristles & ~frozen, zd, 0.0)
        ratio = 1.0 / p.n
        tau_j = p.k_j * (y[0] * ratio - y[2]) + p.d_j * (ratio * y[1] - y[3])
        alpha_m = (u - f[0] - f[1] - ratio * tau_j) * (1.0 / p.j_m)
        alpha_l = (tau_j - f[2]) * (1.0 / p.j_l)
        return np.concatenate(([y[1], alpha_m, y[3], alpha_l], zd))

    def half_steps(self, y: np.ndarray, h: float, frozen: np.ndarray) -> None:
        v = self.speeds(y)
        g = self.g(v)
        a = self.p.sigma0 * np.abs(v) / g
        z_ss = np.sign(v) * g / self.p.sigma0
        x = a * h
        z = np.where(x > 50.0, z_ss, z_ss + (y[4:] - z_ss) * np.exp(-x))
        moving = frozen & (v != 0.0) & self.bristles
        y[4:] = np.where(moving, z, y[4:])

    def advance(self, u: float) -> None:
        p = self.p
        u = min(max(u, -p.u_max), p.u_max)
        h = p.dt / p.substeps
        y = self.y
        for _ in range(p.substeps):
            v = self.speeds(y)
            frozen = self.bristles & (p.sigma0 * np.abs(v) * h > self.g(v))
            self.half_steps(y, 0.5 * h, frozen)
            k1 = self.deriv(y, u, frozen)
            k2 = self.deriv(y + 0.5 * h * k1, u, frozen)
            k3 = self.deriv(y + 0.5 * h * k2, u, frozen)
            k4 = self.deriv(y + h * k3, u, frozen)
            y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            self.half_steps(y, 0.5 * h, frozen)
        self.y = y


class FfaCompensator:
    """F1/F2, the FF-A observer (27) and the feedback law (11)."""

    def __init__(self, p: Params) -> None:
        self.p = p
        self.k_hat = p.k0.copy()
        self.gamma_dt = p.gamma * p.dt
        self.inv_vs2 = 1.0 / (p.vs_hat * p.vs_hat)
        self.z_d = 0.0
        self.integral = 0.0
        self.last_e: float | None = None

    def g(self, v: float) -> float:
        return self.p.fc_hat + (self.p.fs_hat - self.p.fc_hat) * np.exp(-(v * v) * self.inv_vs2)

    def step(self, theta_m: float, r: np.ndarray) -> tuple[float, float]:
        """Torque and motor error for the measured angle and the load
        reference ``r = [th, th', th'', th''', th'''']``."""
        p = self.p
        n_over_kj = p.n / p.k_j
        th_md = n_over_kj * (p.j_l * r[2]) + p.n * r[0]
        w_md = n_over_kj * (p.j_l * r[3]) + p.n * r[1]
        a_md = n_over_kj * (p.j_l * r[4]) + p.n * r[2]
        e = theta_m - th_md
        e_dot = 0.0 if self.last_e is None else (e - self.last_e) / p.dt
        self.last_e = e
        sliding = e_dot + p.k_s * e

        # FF-A (27) on the desired motor speed
        g = self.g(w_md)
        a = p.beta * abs(w_md) / g
        gain = -np.expm1(-a * p.dt)
        phi = np.array([w_md, self.z_d, -abs(w_md) * self.z_d / g])
        f_hat = float(self.k_hat @ phi)
        k_before = self.k_hat
        self.k_hat = self.k_hat - self.gamma_dt * phi * sliding
        self.z_d = (1.0 - gain) * self.z_d + gain * (np.sign(w_md) * g * (1.0 / p.beta))

        # F2 (9) and (11)
        u_ff = p.j_m * a_md + p.j_l / p.n * r[2] + f_hat
        s = e_dot + p.k_p * e
        raw = u_ff - (p.k_v * s + p.k_i * self.integral)
        saturated = abs(raw) > p.u_max
        if not (saturated and s * raw < 0.0):
            self.integral += p.dt * s
        if saturated:
            self.k_hat = k_before
        return min(max(raw, -p.u_max), p.u_max), e


def run(tb: hafc.Testbed, executions: int) -> Dict[str, np.ndarray]:
    """FF-A on ``tb`` (its sensors must be ideal): torque, motor error and
    load angle of every sample, and the per-execution load and motor
    2-norms."""
    if not tb.get("sensors.ideal"):
        raise ValueError("sensors.ideal: the peer reads the exact motor angle; set it to true")
    p = Params.from_testbed(tb)
    task = hafc.Trajectory.task(tb)
    per = int(round(task.duration() / p.dt))
    ref = task.sample_many(np.arange(per) * p.dt)
    plant = Plant(p)
    comp = FfaCompensator(p)
    total = executions * per
    u_log, e_log, thl_log = np.empty(total), np.empty(total), np.empty(total)
    u_applied = u_prev = 0.0
    k = 0
    for _ in range(executions):
        for i in range(per):
            u, e = comp.step(float(plant.y[0]), ref[i])
            u_applied = u_prev if p.delay else u
            u_prev = u
            u_log[k], e_log[k], thl_log[k] = u, e, plant.y[2]
            plant.advance(u_applied)
            k += 1
    e_l = thl_log.reshape(executions, per) - ref[:, 0]
    return {
        "u": u_log,
        "e_m": e_log,
        "theta_l": thl_log,
        "load_2norm": np.sqrt((e_l * e_l).sum(axis=1)),
        "motor_2norm": np.sqrt((e_log.reshape(executions, per) ** 2).sum(axis=1)),
    }
