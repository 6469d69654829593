"""hafc: hybrid adaptive friction compensation of indirect drive trains.

The compiled module ``hafc._hafc`` does the work; this package re-exports it
and adds :func:`sweep` (families of plants on any executor, :mod:`hafc.sweep`),
:func:`read_mcap` and the plot helpers in :mod:`hafc.plot`
(``pip install hafc[plot]``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, Optional, Union

import numpy as np

from ._hafc import (
    AdaptiveObserver,
    Arm,
    Axis,
    Compensator,
    Controller,
    FrictionModel,
    HafcError,
    LoadEstimator,
    Plant,
    ReferenceGenerator,
    SetpointStream,
    Supervisor,
    Testbed,
    Trajectory,
    VirtualDrive,
    __version__,
)
from . import _hafc
from .result import (
    ArmResult,
    ControllerOutput,
    Following,
    FrictionMap,
    LogPoints,
    MotorReference,
    PlantState,
    Reference,
    Replay,
    Result,
    SimulationResult,
    Transition,
    returning,
)
from .sweep import SweepResult, sweep

# the module functions that return a dict return a Result (attribute access)
simulate = returning(SimulationResult)(_hafc.simulate)
follow = returning(Following)(_hafc.follow)
simulate_arm = returning(ArmResult)(_hafc.simulate_arm)
identify_static_map = returning(FrictionMap)(_hafc.identify_static_map)
points_from_log = returning(LogPoints)(_hafc.points_from_log)
replay_log = returning(Replay)(_hafc.replay_log)
from .tables import SchemeTable, StressResult, reproduce, stress

__all__ = [
    "AdaptiveObserver",
    "Arm",
    "ArmResult",
    "Axis",
    "Compensator",
    "Controller",
    "FrictionModel",
    "HafcError",
    "LoadEstimator",
    "McapLog",
    "Plant",
    "ReferenceGenerator",
    "Result",
    "SimulationResult",
    "FrictionMap",
    "LogPoints",
    "Replay",
    "Reference",
    "MotorReference",
    "Transition",
    "PlantState",
    "ControllerOutput",
    "SchemeTable",
    "SetpointStream",
    "StressResult",
    "Supervisor",
    "SweepResult",
    "Testbed",
    "Trajectory",
    "VirtualDrive",
    "follow",
    "Following",
    "identify_static_map",
    "points_from_log",
    "read_mcap",
    "replay_log",
    "reproduce",
    "simulate",
    "simulate_arm",
    "stress",
    "sweep",
]


def _flatten(prefix: str, value: object, out: Dict[str, list]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    elif isinstance(value, list):
        out.setdefault(prefix, []).append([float(x) for x in value])
    else:
        out.setdefault(prefix, []).append(float(value))  # type: ignore[arg-type]


class McapLog(Result):
    """The signals of a log as numpy arrays, one per signal (a dict), and in
    :attr:`run` what produced it: ``version``, ``scheme``, ``testbed`` (the
    complete testbed with its events, as TOML), ``identified_map`` (the
    friction map the observers started from), ``seed`` and ``executions``
    (``None`` for a log written before logs described their run).
    ``hafc reproduce --from-log FILE`` runs it again."""

    run: Optional[Dict[str, Any]]


def read_mcap(path: Union[str, Path]) -> McapLog:
    """A log written by ``hafc reproduce`` as numpy arrays, one per signal,
    with the names :func:`simulate` uses for its ``signals``, and the run
    that wrote it (:class:`McapLog`)."""
    from mcap.reader import make_reader

    columns: Dict[str, list] = {}
    run: Optional[Dict[str, Any]] = None
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(topics=["/hafc"]):
            _flatten("", json.loads(message.data), columns)
        for record in reader.iter_metadata():
            if record.name == "hafc.run":
                m = dict(record.metadata)
                run = {
                    "version": m["version"],
                    "scheme": m["scheme"],
                    "testbed": m["testbed"],
                    "identified_map": json.loads(m["identified_map"]),
                    "seed": int(m["seed"]),
                    "executions": int(m["executions"]),
                }
    log = McapLog({k: np.asarray(v, dtype=np.float64) for k, v in columns.items()})
    log.run = run
    return log
