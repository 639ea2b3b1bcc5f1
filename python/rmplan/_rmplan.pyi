"""Type stubs of the compiled module ``rmplan._rmplan`` (pyo3). The public names are re-exported by ``rmplan``,
``rmplan.iso15066`` and ``rmplan.ompl``."""

import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
#: Default RM cap (kg): near singularities RM saturates smoothly at this value (at most twice it).
DEFAULT_RM_CAP_KG: float
#: Joint travel (rad) between two motion checks in every planner and checker of the core.
MOTION_RESOLUTION: float

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
PathLike = str | os.PathLike[str]

class Robot:
    """A serial chain loaded from a URDF. Methods take one configuration ``(dof,)`` or a batch ``(N, dof)``
    (evaluated in parallel with the GIL released)."""

    @staticmethod
    def from_urdf(path: PathLike, base: str | None = None, tip: str | None = None) -> Robot:
        """Load the chain from ``base`` (default: the URDF root) to ``tip`` (default: ``tool0``, else the single
        deepest link). ``FileNotFoundError`` for a missing file, ``ValueError`` for a bad URDF or link."""
    @property
    def joint_names(self) -> list[str]:
        """Names of the movable joints, base to tip."""
    @property
    def dof(self) -> int:
        """Number of movable joints."""
    @property
    def limits(self) -> tuple[FloatArray, FloatArray]:
        """``(lower, upper)`` position limits (rad or m), each ``(dof,)``; ±inf for continuous joints."""
    @property
    def velocity_limits(self) -> FloatArray:
        """Velocity limits from the URDF (0 where it gives none), ``(dof,)``."""
    @property
    def name(self) -> str: ...
    @property
    def base_link(self) -> str: ...
    @property
    def tip_link(self) -> str: ...
    @property
    def urdf(self) -> os.PathLike[str]:
        """The URDF file the robot was loaded from."""
    @property
    def moving_mass(self) -> float:
        """Total mass moved by the joints (kg)."""
    def reflected_mass(
        self,
        q: ArrayLike,
        u: ArrayLike,
        grad: bool = False,
        link: str | None = None,
        point: ArrayLike | None = None,
        cap: float = ...,
    ) -> Any:
        """Reflected mass (kg) along direction ``u``: a float for ``(dof,)``, ``(N,)`` for ``(N, dof)``; with
        ``grad``, ``(rm, dm/dq)``. ``link``/``point`` move the evaluation point off the tip (``point`` in the
        frame of ``link``, or of the tip link when ``link`` is None)."""
    def worst_case(
        self, q: ArrayLike, link: str | None = None, point: ArrayLike | None = None, cap: float = ...
    ) -> tuple[Any, FloatArray]:
        """``(rm, direction)``: the largest RM over all directions and its unit direction (largest component
        positive); ``(N,)`` and ``(N, 3)`` for a batch."""
    def forward_kinematics(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tip link frame in the world: ``(position (3,), rotation (3, 3))``, or ``(N, 3)`` and ``(N, 3, 3)``."""

def plan(
    robot: Robot,
    start: ArrayLike | str,
    goal_position: ArrayLike | str | None,
    direction: ArrayLike,
    planner: str = "rrtstar-rm",
    *,
    goal_q: ArrayLike | None = None,
    goal_orientation: str | ArrayLike | None = None,
    orientation_tolerance: float | None = None,
    goal_tolerance: float | None = None,
    maximize: bool = False,
    beta: float | None = None,
    rm_normalization: str | tuple[float, float] | None = None,
    rm_resolution: float | None = None,
    sampler: str | None = None,
    time: float | None = None,
    runs: int | None = None,
    iterations: int | None = None,
    waypoints: int | None = None,
    scene: PathLike | None = None,
    collision: PathLike | None = None,
    self_collision: bool = False,
    seed: int | None = None,
    range: float | None = None,
    seed_paths: Sequence[PathLike | dict[str, Any] | ArrayLike] | None = None,
    model: PathLike | None = None,
    batch: int | None = None,
    rm_guidance: float | None = None,
    goal_guidance: float | None = None,
    collision_guidance: float | None = None,
    refine: bool = False,
    refine_slowdown: float | None = None,
    hybrid_seeds: int | None = None,
    line_seed: bool = True,
    payload: float | None = None,
    payload_com: ArrayLike | None = None,
    payload_inertia: Sequence[float] | None = None,
    region: str | None = None,
    contact_direction: str | None = None,
    timing: str | None = None,
    max_acceleration: float | Sequence[float] | None = None,
    max_jerk: float | Sequence[float] | None = None,
    velocity_scaling: float | None = None,
    acceleration_scaling: float | None = None,
    objective: str | None = None,
) -> dict[str, Any]:
    """Plan like ``rmplan plan`` (the keyword arguments are its flags) and return its JSON as a dict, number
    arrays as numpy arrays. ``time``: RRT*'s budget (default 0.9 s; 0.3 s for ``hybrid``). ``refine``: the RM-aware
    refinement (with ``objective="cycle-time"``: the refinement of the duration within ``region``'s limit); ``payload`` (kg, with ``payload_com`` and ``payload_inertia`` in the tip link's frame) on the tip;
    ``region`` (an ISO/TS 15066 body region) times the path to its permissible contact speed along
    ``contact_direction`` (``"motion"`` or ``"x,y,z"``). ``timing``: ``"time-optimal"`` (default) or
    ``"trapezoid"``, within ``max_acceleration`` (rad/s², one value or one per joint) and the URDF's speed limits,
    each scaled by ``velocity_scaling`` / ``acceleration_scaling`` in (0, 1]; ``max_jerk`` (rad/s³) makes the
    timing jerk-limited too. ``refine_slowdown``: the refinement's allowance of extra time (default 0.25).
    ``objective``: ``"rm"`` (default), ``"cycle-time"`` (needs ``region``) or ``"path-length"``. ``start``: a configuration, or a tip position as a string (``"C3"``, ``"x,y,z"``).
    ``goal_q``: a goal configuration (the plan ends exactly there; ``goal_position`` may then be None);
    ``goal_orientation``: the tip frame's goal orientation, ``"start"``, roll-pitch-yaw (3 numbers) or a quaternion
    x, y, z, w (4), within ``orientation_tolerance`` rad (default 0.01).
    Runs with the GIL released; Ctrl-C raises ``KeyboardInterrupt``. ``RuntimeError`` when no solution was
    found, ``ValueError``/``FileNotFoundError`` for bad input."""

def planner_names() -> list[str]:
    """The planners the core knows (``rmplan plan --planner``)."""

def iso15066_body_regions() -> list[dict[str, Any]]: ...
def iso15066_speed_limits(rm: float) -> list[dict[str, Any]]: ...
def iso15066_max_transient_speed(region_name: str, rm: float) -> float: ...
def iso15066_reduced_mass(human_kg: float, robot_kg: float) -> float: ...

class ObjectiveCore:
    """The C++ rmplan::ReflectedMassObjective's costs (rmplan.ompl.ReflectedMassObjective's engine)."""

    def __init__(
        self,
        robot: Robot,
        si: Any,
        direction: ArrayLike,
        beta: float,
        maximize: bool,
        joint_weight: float,
        normalization: tuple[float, float] | None,
        link: str | None = None,
        point: ArrayLike | None = None,
        rm_resolution: float = 0.2,
    ) -> None: ...
    def state_cost(self, state: Any) -> float: ...
    def motion_cost(self, a: Any, b: Any) -> float: ...
    def motion_cost_heuristic(self, a: Any, b: Any) -> float: ...
    def tip_cost_to_go(self, state: Any, goal: ArrayLike, tolerance: float) -> float: ...
    def reflected_mass(self, state: Any) -> float: ...
    @property
    def normalization(self) -> tuple[float, float]: ...
    @property
    def beta(self) -> float: ...
    @property
    def cache_statistics(self) -> tuple[int, int]: ...
    @property
    def direct_state_access(self) -> bool: ...

class ClikCore:
    """The core's CLIK sampler (rmplan.ompl.ClikSolver's engine)."""

    def __init__(
        self,
        robot: Robot,
        direction: ArrayLike | None = None,
        maximize: bool = False,
        step: float = 0.5,
        max_travel: float = 0.5,
        tolerance: float = 1e-4,
        max_iterations: int = 200,
        orientation: Sequence[float] | None = None,
    ) -> None: ...
    def add_seed(self, q: ArrayLike) -> None: ...
    def solve(
        self, target: ArrayLike, near: ArrayLike | None = None, descend: bool = True, remember: bool = True
    ) -> FloatArray | None: ...
    @property
    def statistics(self) -> tuple[int, int]: ...

class ClikSamplerCore:
    """rmplan.ompl.ClikStateSampler's engine."""

    def __init__(
        self,
        clik: ClikCore,
        space: Any,
        lower: Sequence[float],
        upper: Sequence[float],
        box_min: ArrayLike,
        box_max: ArrayLike,
        attempts: int = 10,
        seed: int | None = None,
        memory_filter: Callable[[Any], bool] | None = None,
    ) -> None: ...
    def sample_uniform(self, state: Any) -> None: ...
    def sample_uniform_near(self, state: Any, near: Any, distance: float) -> None: ...
    def sample_gaussian(self, state: Any, mean: Any, std_dev: float) -> None: ...
    @property
    def fallbacks(self) -> int: ...
    @property
    def drawn(self) -> int: ...

class TipDistanceCore:
    """rmplan.ompl.TipPositionGoal's and TipPoseGoal's engine."""

    def __init__(
        self,
        robot: Robot,
        space: Any,
        goal: ArrayLike,
        orientation: Sequence[float] | None = None,
        metres_per_radian: float = 0.0,
    ) -> None: ...
    def distance(self, state: Any) -> float: ...
    def errors(self, state: Any) -> tuple[float, float]: ...
    def read(self, state: Any) -> FloatArray: ...
    def write(self, state: Any, values: Sequence[float]) -> None: ...

class GoalMemoryCore:
    """rmplan.ompl.TipPositionGoal's memory (the core's, shared with the C++ rmplan::TipPositionGoal)."""

    RESTART_SPREAD: float
    KEPT_SAMPLES: int

    def __init__(self) -> None: ...
    def restart(self, attempt: int, attempts: int) -> str:
        """Where the attempt restarts CLIK: "nearest", "near_sample" or "uniform"."""
    def sample_count(self) -> int: ...
    def perturbed(
        self, index: int, offsets: Sequence[float], lower: Sequence[float], upper: Sequence[float]
    ) -> list[float]: ...
    def descends(self) -> bool: ...
    def is_new(self, q: Sequence[float]) -> bool: ...
    def record(self, found: Sequence[float] | None = None) -> None: ...
    def statistics(self) -> tuple[int, int]: ...

class SceneCore:
    """rmplan.ompl.SceneValidityChecker's engine: the core's FCL scene."""

    def __init__(
        self,
        robot: Robot,
        space: Any,
        scene: PathLike | None = None,
        collision: PathLike | None = None,
        self_collision: bool = False,
    ) -> None: ...
    def is_valid(self, state: Any) -> bool: ...
    def contact(self, state: Any) -> str | None: ...
    @property
    def obstacle_count(self) -> int: ...

def set_state_sampler_allocator(space: Any, allocator: Callable[[Any], Any], libompl: str) -> None: ...
def joint_space_bounds(robot: Robot) -> tuple[list[float], list[float]]: ...
