"""The one result type of hafc's Python functions."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any, Callable, Dict, List, NamedTuple, Type, TypeVar

__all__ = [
    "ArmResult",
    "ControllerOutput",
    "Following",
    "FrictionMap",
    "LogPoints",
    "MotorReference",
    "PlantState",
    "Reference",
    "Replay",
    "Result",
    "SimulationResult",
    "Transition",
]


class Result(Dict[str, Any]):
    """A result: a dict whose keys also read as attributes (``r.executions``
    is ``r["executions"]``), as scipy's ``OptimizeResult``. The dicts inside
    it are :class:`Result` too, so ``r.executions.load_2norm`` reads a
    column; numpy arrays and lists are left as they are. It pickles, copies
    and serialises as the dict it is."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            keys = ", ".join(str(k) for k in self)
            raise AttributeError(
                f"{type(self).__name__} has no key {name!r} (its keys: {keys})"
            ) from None

    def __dir__(self) -> List[str]:
        return sorted(set(super().__dir__()) | {k for k in self if isinstance(k, str) and k.isidentifier()})

    def __repr__(self) -> str:
        if not self:
            return f"{type(self).__name__}()"
        width = max(len(str(k)) for k in self)
        lines = []
        for k, v in self.items():
            text = repr(v) if not isinstance(v, dict) else f"<{len(v)} keys: {', '.join(map(str, list(v)[:6]))}{', ...' if len(v) > 6 else ''}>"
            if len(text) > 76:
                text = text[:72] + " ..."
            lines.append(f"{str(k).rjust(width)}: {text}")
        return "\n".join(lines)


def as_result(value: Any) -> Any:
    """``value`` with every plain dict in it (in dicts and lists) a
    :class:`Result`."""
    if isinstance(value, dict) and not isinstance(value, Result):
        return Result({k: as_result(v) for k, v in value.items()})
    if isinstance(value, Result):
        for k, v in value.items():
            value[k] = as_result(v)
        return value
    if isinstance(value, list):
        return [as_result(v) for v in value]
    return value


R = TypeVar("R", bound=Result)

if TYPE_CHECKING:
    from typing import ParamSpec

    P = ParamSpec("P")


def returning(kind: Type[R]) -> Callable[[Callable[P, Any]], Callable[P, R]]:
    """A decorator: the function returning its dict as a ``kind`` (a
    :class:`Result`, every dict inside it one too), its name, docstring and
    signature kept."""

    def decorate(f: Callable[P, Any]) -> Callable[P, R]:
        @functools.wraps(f)
        def wrapper(*args: Any, **kwargs: Any) -> R:
            return kind(as_result(f(*args, **kwargs)))

        return wrapper

    return decorate


class SimulationResult(Result):
    """:func:`hafc.simulate`'s result."""

    scheme: str
    seed: int
    signals: Result
    """numpy arrays by the MCAP log's names (empty with ``signals=None``)."""
    executions: Result
    """numpy arrays with one value per execution (``load_2norm``,
    ``load_infnorm``, ``motor_2norm``, ``motor_infnorm``, ``k_hat``, ...)."""
    supervisor_states: List[Any]
    non_finite_torque: int
    torque_limit_violations: int


class ArmResult(Result):
    """:func:`hafc.simulate_arm`'s result: per execution ``tool_rms`` and
    ``tool_max`` (m); per execution and joint (2-D arrays, a row per
    execution) ``load_2norm``, ``load_infnorm`` (rad) and ``mode``."""

    scheme: str
    tool_rms: Any
    tool_max: Any
    load_2norm: Any
    load_infnorm: Any
    mode: Any


class Following(Result):
    """:func:`hafc.follow`'s result: per sample ``time``, ``reference``,
    ``theta_l``, ``theta_l_hat``, ``theta_m``, ``u``, ``f_hat``, ``mode``;
    the tracking error's ``error_rms`` and ``error_max``, rad; and per
    execution ``executions`` (``start``, ``load_2norm``, ``load_infnorm``,
    ``mode``)."""

    time: Any
    reference: Any
    theta_l: Any
    theta_l_hat: Any
    theta_m: Any
    u: Any
    f_hat: Any
    mode: Any
    error_rms: float
    error_max: float
    executions: Dict[str, Any]


class FrictionMap(Result):
    """A fitted static map (31): :func:`hafc.identify_static_map`'s result,
    ``fit`` in ``identification.json``."""

    fc: float
    fs: float
    vs: float
    sigma2: float
    model: str
    reason: str
    std_err: List[float]
    correlation: List[List[float]]
    rms: float
    r2: float
    points: int
    active_bounds: List[str]
    speed_range: Result
    aicc: List[Any]
    stage: str
    outliers: List[int]
    offset: Result


class LogPoints(Result):
    """:func:`hafc.points_from_log`'s result: the friction points of a
    recorded log and, with the samples, the samples used."""

    velocity: Any
    torque: Any
    torque_std: Any
    t_start: Any
    t_end: Any
    load: Any
    gravity_sin: Any
    gravity_cos: Any
    restarts: int
    gaps: int
    duplicates: int


class Replay(Result):
    """:func:`hafc.replay_log`'s result."""

    summary: Result
    """``replay.json``'s content: RMS errors over the log, its second half
    and per speed band, ``Khat``, ``compared``, ``dynamic``."""
    time: Any
    friction: Any
    f_hat: Result
    k_hat: Result


class Reference(NamedTuple):
    """A point of a load reference: the angle and its four derivatives
    (``Trajectory.sample``; what ``ReferenceGenerator.step`` and
    ``Compensator.step`` take)."""

    theta: float
    velocity: float
    acceleration: float
    jerk: float
    snap: float


class MotorReference(NamedTuple):
    """F1's motor reference (``ReferenceGenerator.step``)."""

    theta: float
    velocity: float
    acceleration: float


class Transition(NamedTuple):
    """The supervisor at the end of an execution (``end_execution``): the
    execution's ``Theta_m`` of (30) and the modes before and after."""

    theta_m: float
    before: str
    after: str


class PlantState(NamedTuple):
    """The plant's true state (``Plant.state``), rad and rad/s."""

    theta_m: float
    omega_m: float
    theta_l: float
    omega_l: float


class ControllerOutput(NamedTuple):
    """``Controller.step``: the torque, its feedback part and whether it
    saturated."""

    u: float
    u_fb: float
    saturated: bool
