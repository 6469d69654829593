"""Type stubs of the compiled module ``hafc._hafc``."""

from os import PathLike
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

from hafc.result import ControllerOutput, MotorReference, PlantState, Reference, Transition

_Reference = Union[Reference, Tuple[float, float, float, float, float]]
_Scheme = Literal["No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"]
_Side = Literal["motor", "joint"]

__version__: str

class HafcError(ValueError): ...

@final
class Testbed:
    def __new__(cls) -> Testbed: ...
    @staticmethod
    def from_toml(text: str) -> Testbed: ...
    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> Testbed: ...
    @staticmethod
    def from_dict(d: Dict[str, Any]) -> Testbed: ...
    def to_toml(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def updated(self, d: Dict[str, Any]) -> Testbed: ...
    def get(self, key: str) -> Any: ...
    def set(self, key: str, value: Any) -> None: ...
    def resonances(self) -> Tuple[float, float]: ...
    def lumped_static_map(self) -> Dict[str, float]: ...
    def identified(self) -> Dict[str, float]: ...
    def clear_identified(self) -> None: ...
    def identifications(self) -> int: ...
    def __eq__(self, other: object, /) -> bool: ...

def simulate(
    testbed: Optional[Testbed] = None,
    scheme: _Scheme = "Hybrid",
    executions: int = 40,
    seed: int = 1,
    events: Optional[List[Dict[str, Any]]] = None,
    signals: Optional[Union[str, List[str]]] = "all",
    every: int = 1,
    setpoints: Optional[Any] = None,
) -> Dict[str, Any]: ...
def follow(
    positions: npt.ArrayLike,
    *,
    testbed: Optional[Testbed] = None,
    scheme: _Scheme = "Hybrid",
    velocities: Optional[npt.ArrayLike] = None,
    torques: Optional[npt.ArrayLike] = None,
    tasks: Optional[npt.ArrayLike] = None,
    starts: Optional[npt.ArrayLike] = None,
    seed: int = 1,
) -> Dict[str, Any]: ...
def simulate_arm(
    arm: Arm,
    *,
    scheme: _Scheme = "Hybrid",
    executions: int = 2,
    joint_torque: bool = True,
    seed: int = 1,
    substeps: int = 8,
) -> Dict[str, Any]: ...
def sweep_plan(spec: Dict[str, Any]) -> Tuple[str, List[str], Any, List[Tuple[int, int]]]: ...
def sweep_task(spec: str, plant: int, seed: int) -> Dict[str, List[Any]]: ...
def reproduce(
    testbed: Optional[Testbed] = None,
    executions: int = 40,
    seed: int = 1,
    out: Optional[Union[str, PathLike[str]]] = None,
) -> Tuple[Dict[str, Any], str]: ...
def stress(
    testbed: Optional[Testbed] = None,
    executions: int = 40,
    seed: int = 1,
    out: Optional[Union[str, PathLike[str]]] = None,
) -> Tuple[Dict[str, Any], str]: ...

def identify_static_map(
    velocity: npt.ArrayLike,
    torque: npt.ArrayLike,
    asymmetric: bool = False,
    *,
    load: Optional[npt.ArrayLike] = None,
    gravity: Optional[Tuple[npt.ArrayLike, npt.ArrayLike]] = None,
) -> Dict[str, Any]: ...
def points_from_log(
    time: npt.ArrayLike,
    position: npt.ArrayLike,
    torque: npt.ArrayLike,
    *,
    gravity: float = 0.0,
    angle_down: float = 0.0,
    inertia: float = 0.0,
    side: Optional[_Side] = None,
    ratio: Optional[float] = None,
    window: float = 0.05,
    min_duration: float = 0.3,
    tolerance: float = 0.05,
    torque_sign: float = 1.0,
    max_angle: float = 0.2,
    fit: Literal["windows", "samples", "auto"] = "windows",
) -> Dict[str, Any]: ...
def replay_log(
    time: npt.ArrayLike,
    position: npt.ArrayLike,
    torque: npt.ArrayLike,
    *,
    side: _Side,
    testbed: Optional[Testbed] = None,
    friction_map: Optional[Dict[str, Any]] = None,
    inertia: Optional[float] = None,
    gravity: float = 0.0,
    angle_down: float = 0.0,
    ratio: Optional[float] = None,
    window: float = 0.05,
    min_duration: float = 0.3,
    tolerance: float = 0.05,
    compare: Optional[Dict[str, npt.ArrayLike]] = None,
    dynamic: bool = False,
) -> Dict[str, Any]: ...

@final
class FrictionModel:
    def __new__(cls, *, beta: float, fc: float, fs: float, vs: float) -> FrictionModel: ...
    def g(self, v: float) -> float: ...
    def z_dot(self, v: float, z: float) -> float: ...
    def regressor(self, v: float, z: float) -> Tuple[float, float, float]: ...
    def step_z(self, z: float, v: float, dt: float) -> float: ...
    def z_bound(self) -> float: ...

@final
class AdaptiveObserver:
    def __new__(
        cls,
        *,
        form: Literal["feedback", "feedforward"],
        beta: float,
        fc: float,
        fs: float,
        vs: float,
        gamma: Tuple[float, float, float],
        gamma3: float,
        gamma4: float,
        k_s: float,
        sigma0: float,
        sigma1: float,
        sigma2: float,
        dt: float,
        load_torque: Tuple[float, float, float] = ...,
    ) -> AdaptiveObserver: ...
    def step(self, v: float, p: float, adapt: bool = True, tau: float = 0.0) -> float: ...
    @property
    def k_hat(self) -> Tuple[float, float, float]: ...
    @property
    def mu_hat(self) -> float: ...

@final
class Controller:
    def __new__(
        cls, *, k_p: float, k_v: float, k_i: float, u_max: float, dt: float, j_m: float
    ) -> Controller: ...
    def step(self, e: float, e_dot: float, u_ff: float) -> ControllerOutput: ...

@final
class ReferenceGenerator:
    def __new__(
        cls,
        *,
        n: float,
        k_j: float,
        j_m: float,
        j_l: float,
        filter_hz: float,
        dt: float,
        d_j: float = 0.0,
    ) -> ReferenceGenerator: ...
    def step(self, reference: _Reference, f_hat_l: float = 0.0) -> MotorReference: ...
    def torque_feedforward(self, motor_accel: float, load_accel: float, f_hat: float) -> float: ...

@final
class Supervisor:
    def __new__(
        cls, *, rule: Literal["settling", "literal"] = "settling", enter: float = 0.05, leave: float = 0.25, delta: float = 0.03
    ) -> Supervisor: ...
    def accumulate(self, e_m: float) -> None: ...
    def end_execution(self) -> Transition: ...

@final
class Trajectory:
    def __new__(
        cls,
        start: float,
        target: float,
        *,
        velocity: float,
        acceleration: float,
        jerk: float,
        snap: float,
    ) -> Trajectory: ...
    @staticmethod
    def task(testbed: Testbed) -> Trajectory: ...
    def duration(self) -> float: ...
    def sample(self, t: float) -> Reference: ...
    def sample_many(self, t: npt.ArrayLike) -> npt.NDArray[np.float64]: ...

@final
class LoadEstimator:
    def __new__(cls, testbed: Testbed) -> LoadEstimator: ...
    def step(
        self,
        theta_m: float,
        gyro: float,
        angular_acceleration: float,
        friction_direction: float,
        gravity: Optional[Sequence[float]] = None,
    ) -> Dict[str, Any]: ...

@final
class Compensator:
    def __new__(cls, testbed: Testbed, scheme: _Scheme = "Hybrid") -> Compensator: ...
    def step(
        self,
        theta_m: float,
        reference: _Reference,
        *,
        omega_m: Optional[float] = None,
        load_acceleration: Optional[float] = None,
        theta_l_hat: Optional[float] = None,
        load_velocity_ahead: Optional[float] = None,
        torque_feedforward: float = 0.0,
    ) -> Dict[str, Any]: ...
    def end_execution(self) -> Transition: ...
    def begin_task(self, task: Optional[int]) -> None: ...
    @property
    def task(self) -> Optional[int]: ...
    def snapshot(self, identity: int = 1) -> bytes: ...
    def restore(self, record: bytes, identity: int = 1) -> None: ...

@final
class SetpointStream:
    def __new__(
        cls,
        testbed: Testbed,
        scheme: _Scheme = "Hybrid",
        *,
        depth: Optional[int] = None,
        derivative_step: Optional[int] = None,
        position: float = 0.0,
    ) -> SetpointStream: ...
    @property
    def depth(self) -> int: ...
    @property
    def lead(self) -> int: ...
    @property
    def waiting(self) -> int: ...
    def compensator(self) -> Compensator: ...
    def push(
        self,
        position: float,
        *,
        velocity: Optional[float] = None,
        acceleration: Optional[float] = None,
        jerk: Optional[float] = None,
        snap: Optional[float] = None,
        torque: float = 0.0,
        task: Optional[int] = None,
        starts: bool = False,
    ) -> None: ...
    def missed(self) -> None: ...
    def next(self) -> Dict[str, Any]: ...
    def run(self, positions: Any, velocities: Any = None) -> Dict[str, Any]: ...

@final
class Axis:
    def __new__(
        cls,
        testbed: Testbed,
        scheme: _Scheme = "Hybrid",
        *,
        streamed: bool = False,
        theta_m: float = 0.0,
        position: float = 0.0,
    ) -> Axis: ...
    @property
    def depth(self) -> int: ...
    def push(self, position: float, *, velocity: Optional[float] = None, torque: float = 0.0) -> None: ...
    def missed(self) -> None: ...
    def step(
        self,
        theta_m: float,
        gyro: float,
        accel_plus: Tuple[float, float],
        accel_minus: Tuple[float, float],
    ) -> Dict[str, Any]: ...

@final
class Plant:
    def __new__(cls, testbed: Testbed, seed: int = 1) -> Plant: ...
    def read(self) -> Dict[str, Any]: ...
    def advance(self, u: float) -> None: ...
    @property
    def state(self) -> PlantState: ...

@final
class Arm:
    @staticmethod
    def from_urdf(
        text: str,
        tool_link: Optional[str] = None,
        gravity: Tuple[float, float, float] = ...,
    ) -> Arm: ...
    @staticmethod
    def shipped(name: Literal["iiwa14", "manutec_r3"]) -> Arm: ...
    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> Arm: ...
    @property
    def joint_testbeds(self) -> List[Testbed]: ...
    @property
    def source_urdf(self) -> str: ...
    def to_urdf(self, name: str = "arm") -> str: ...
    def with_payload(
        self, mass: float, com: npt.ArrayLike, inertia: Optional[npt.ArrayLike] = None
    ) -> Arm: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> List[str]: ...
    def mass_matrix(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def gravity(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def coriolis(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def inverse_dynamics(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, qdd: npt.ArrayLike
    ) -> npt.NDArray[np.float64]: ...
    def forward_dynamics(
        self, q: npt.ArrayLike, qd: npt.ArrayLike, tau: npt.ArrayLike
    ) -> npt.NDArray[np.float64]: ...
    def tool_position(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def energy(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> Tuple[float, float]: ...

@final
class VirtualDrive:
    def __new__(cls, testbed: Optional[Testbed] = None, node_id: int = 5, seed: int = 1) -> VirtualDrive: ...
    @staticmethod
    def eds() -> str: ...
    def boot(self) -> List[Tuple[int, bytes]]: ...
    def receive(self, cob_id: int, data: bytes) -> List[Tuple[int, bytes]]: ...
    def tick(self, ms: int) -> List[Tuple[int, bytes]]: ...
    def fail_encoder(self, dead: bool) -> None: ...
    def trace(self) -> Dict[str, Any]: ...
    @property
    def depth(self) -> int: ...
    @property
    def rated_torque(self) -> float: ...
    @property
    def state(self) -> str: ...
    @property
    def nmt(self) -> str: ...
    @property
    def friction_map(self) -> Dict[str, float]: ...
    @property
    def load_angle(self) -> float: ...
    @property
    def increments_per_rad(self) -> float: ...
