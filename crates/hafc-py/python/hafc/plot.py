"""Paper-style figures from a :func:`hafc.simulate` result, a
:func:`hafc.read_mcap` log or a :func:`hafc.reproduce` summary
(needs matplotlib: ``pip install hafc[plot]``)."""

from __future__ import annotations

from typing import Any, Dict, Mapping, Optional

import numpy as np


def _plt() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - exercised without matplotlib
        raise ImportError("hafc.plot needs matplotlib: pip install hafc[plot]") from e
    return plt


def _signals(result: Mapping[str, Any]) -> Mapping[str, np.ndarray]:
    return result["signals"] if "signals" in result else result


def _one_execution(s: Mapping[str, np.ndarray], execution: Optional[int]) -> Any:
    """The samples of one execution (default: the last) and their time in it."""
    ex = s["execution"]
    sel = ex == (int(ex.max()) if execution is None else execution)
    return sel, s["t"][sel] - s["t"][sel][0]


def errors(result: Mapping[str, Any], execution: Optional[int] = None, ax: Any = None) -> Any:
    """Load and motor position errors of one execution (default: the last)."""
    plt = _plt()
    s = _signals(result)
    sel, t = _one_execution(s, execution)
    if ax is None:
        _, ax = plt.subplots(2, 1, sharex=True)
    ax[0].plot(t, s["sensors.encoder_l"][sel] - s["reference.th_ld"][sel, 0])
    ax[0].set_ylabel("load error (rad)")
    ax[1].plot(t, s["compensator.e"][sel])
    ax[1].set_ylabel("motor error (rad)")
    ax[1].set_xlabel("time in execution (s)")
    return ax


def friction(result: Mapping[str, Any], execution: Optional[int] = None, ax: Any = None) -> Any:
    """True motor-referred friction and its estimate over one execution."""
    plt = _plt()
    s = _signals(result)
    sel, t = _one_execution(s, execution)
    if ax is None:
        _, ax = plt.subplots()
    ax.plot(t, s["plant.friction_total"][sel], label="F (true)")
    ax.plot(t, s["compensator.f_hat"][sel], label="Fhat")
    ax.set_xlabel("time in execution (s)")
    ax.set_ylabel("N m")
    ax.legend()
    return ax


def convergence(result: Mapping[str, Any], ax: Any = None) -> Any:
    """Per-execution motor 2-norm (30) and, for Hybrid, rhat_l and the
    supervisor state, from a :func:`hafc.simulate` result."""
    plt = _plt()
    ex: Dict[str, np.ndarray] = result["executions"]
    n = np.arange(1, len(ex["theta_m"]) + 1)
    if ax is None:
        _, ax = plt.subplots(2, 1, sharex=True)
    ax[0].plot(n, ex["theta_m"], "o-", label="Theta_m,k")
    q1 = np.array([s == "q1" for s in result["supervisor_states"]])
    if q1.any():
        ax[0].plot(n[q1], ex["theta_m"][q1], "s", label="in q1")
    ax[0].set_ylabel("rad")
    ax[0].legend()
    ax[1].plot(n, ex["r_hat_l"], "o-")
    ax[1].set_ylabel("rhat_l")
    ax[1].set_xlabel("execution")
    return ax


def improvements(summary: Mapping[str, Any], ax: Any = None) -> Any:
    """Bar chart of each scheme's improvement over No-Comp from
    :func:`hafc.reproduce`."""
    plt = _plt()
    table = summary["table"]
    schemes = [s for s in table if s != "No-Comp"]
    metrics = ["load_2norm", "load_infnorm", "motor_2norm", "motor_infnorm"]
    if ax is None:
        _, ax = plt.subplots()
    w = 0.8 / len(metrics)
    for i, m in enumerate(metrics):
        ax.bar(
            np.arange(len(schemes)) + i * w,
            [table[s][f"{m}_improvement_percent"] for s in schemes],
            w,
            label=m,
        )
    ax.set_xticks(np.arange(len(schemes)) + 0.4 - w / 2)
    ax.set_xticklabels(schemes)
    ax.set_ylabel("improvement over No-Comp (%)")
    ax.legend()
    return ax
