"""rmplan's OMPL plugin pieces for scripts that plan with PyPI ``ompl`` 2.0.1 (its own OMPL 2.0, nanobind).

* :class:`ReflectedMassObjective` — the RM cost of the C++ ``rmplan::ReflectedMassObjective`` (same formula,
  same per-state cache, evaluated in Rust) as an ``ompl.base.OptimizationObjective``.
* :func:`joint_space` — a ``RealVectorStateSpace`` over the robot's joints, with the joint limits, a motion
  checking resolution of about 0.02 rad and a working ``setStateSamplerAllocator``.
* :class:`ClikSolver`, :class:`ClikStateSampler`, :func:`clik_state_sampler_allocator` — the paper's RRT*-RM
  sampler (tip targets solved by CLIK with the nullspace RM descent) for OMPL's own planners.
* :class:`TipPositionGoal` — "tip within a tolerance of a position", sampled by CLIK; :class:`TipPoseGoal` —
  a position and an orientation, sampled by 6-D CLIK.
* :class:`SceneValidityChecker` — the core's FCL scene (obstacles, robot shapes) as a state validity checker.

Everything here calls the compiled module; nothing is computed in Python but the bookkeeping of goal sampling.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

try:
    import ompl as _ompl_package
    import ompl.base as ob
except ImportError as error:  # pragma: no cover - depends on the environment
    raise ImportError("rmplan.ompl needs PyPI ompl 2.0.1: pip install 'ompl==2.0.1'") from error

from . import _rmplan
from ._rmplan import Robot

__all__ = [
    "ClikSolver",
    "ClikStateSampler",
    "JointSpace",
    "ReflectedMassObjective",
    "SceneValidityChecker",
    "TipPositionGoal",
    "clik_state_sampler_allocator",
    "joint_space",
    "set_state_sampler_allocator",
    "state_values",
    "workspace_box",
]

# PyPI ompl's own library, where StateSpace::setStateSamplerAllocator lives (its Python bindings lack it).
_LIBOMPL = os.path.join(os.path.dirname(_ompl_package.__file__), "libompl.so")
_Cost = ob.Cost

#: Default distance weight of :class:`ReflectedMassObjective`: the C++ objective's and the command line's
#: rrtstar-rm's (0.2, with RM normalised from the robot); the paper's is ``beta=0.5, rm_normalization="paper"``.
DEFAULT_BETA = 0.2
#: Joint-space weight of the travelled distance (m/rad), as in the C++ objective.
DEFAULT_JOINT_WEIGHT = 0.05
#: Joint travel (rad) between two motion checks of :func:`joint_space`: the core's, as in ``rmplan plan``.
MOTION_CHECK_RESOLUTION = _rmplan.MOTION_RESOLUTION


#: Joint travel (rad) between RM evaluations along a motion of :class:`ReflectedMassObjective`: the C++
#: objective's and the command line's.
DEFAULT_RM_RESOLUTION = 0.2


def _rotation(value) -> np.ndarray:
    """A 3x3 rotation from a rotation matrix or a quaternion (x, y, z, w)."""
    value = np.asarray(value, dtype=float)
    if value.shape == (4,):
        return np.array(_rmplan.rotation_from_quaternion(value.tolist()))
    if value.shape != (3, 3) or not np.all(np.isfinite(value)):
        raise ValueError("orientation must be a 3x3 rotation matrix or a quaternion x, y, z, w")
    if np.abs(value @ value.T - np.eye(3)).max() > 1e-6 or np.linalg.det(value) < 0:
        raise ValueError("orientation must be a rotation matrix (orthonormal, determinant 1)")
    return value


def _normalization(value) -> tuple[float, float] | None:
    if isinstance(value, str):
        if value == "auto":
            return None
        if value == "paper":
            return (0.0, 1.0)
        raise ValueError(f"rm_normalization takes 'auto', 'paper' or (offset, scale), got '{value}'")
    offset, scale = (float(v) for v in value)
    return (offset, scale)


class ReflectedMassObjective(ob.OptimizationObjective):
    """The RM objective: the cost of the straight joint motion a -> b no longer than ``rm_resolution`` is
    ``d(a, b) * (beta + (1 - beta) * (r(a) + r(b)) / 2)``, ``d = |x_b - x_a| + joint_weight * |q_b - q_a|``
    (tip travel plus a small joint term), ``r`` the normalised RM along ``direction`` (the directional mobility
    1/RM when maximising); a longer motion is cut into equal pieces of at most ``rm_resolution`` rad and costs
    the sum over them, so RM is integrated along it and a long edge between two low-RM states is not cheap when
    it sweeps through high RM (``float("inf")``: the two ends only). ``stateCost`` is the cost density
    ``beta + (1 - beta) r(q)`` per metre travelled.

    Both ``stateCost`` and ``motionCost`` are overridden (in ompl 2.0.1 an override of ``stateCost`` on
    ``StateCostIntegralObjective`` is ignored) and evaluated in Rust with the C++ objective's per-state cache.
    States the model cannot evaluate cost infinity. (ompl 2.0.1 cannot take a cost-to-go heuristic from Python,
    so unlike the C++ objective this one has none: the informed planners fall back to OMPL's trivial bound.)

    ``rm_normalization``: ``"auto"`` (from the robot's RM range along ``direction``), ``"paper"`` (RM / 1 kg) or
    ``(offset, scale)``. ``link`` and ``point`` move the evaluation point off the tip.
    """

    def __init__(
        self,
        si: ob.SpaceInformation,
        robot: Robot,
        direction: Sequence[float],
        beta: float = DEFAULT_BETA,
        maximize: bool = False,
        *,
        joint_weight: float = DEFAULT_JOINT_WEIGHT,
        rm_normalization="auto",
        link: str | None = None,
        point: Sequence[float] | None = None,
        rm_resolution: float = DEFAULT_RM_RESOLUTION,
    ) -> None:
        core = _rmplan.ObjectiveCore(
            robot,
            si,
            direction,
            beta,
            maximize,
            joint_weight,
            _normalization(rm_normalization),
            link,
            point,
            float(rm_resolution),
        )
        super().__init__(si)
        self._core = core
        self.robot = robot
        self.direction = np.array(direction, dtype=float) / np.linalg.norm(direction)
        self.maximize = bool(maximize)
        self.at_tip = link is None and (point is None or not np.any(point))

    def stateCost(self, s):  # noqa: N802 - OMPL's name
        """Cost density ``beta + (1 - beta) r(q)`` at state ``s``."""
        return _Cost(self._core.state_cost(s))

    def motionCost(self, s1, s2):  # noqa: N802
        """Additive cost of the straight motion ``s1 -> s2``."""
        return _Cost(self._core.motion_cost(s1, s2))

    def motionCostHeuristic(self, s1, s2):  # noqa: N802
        """``beta * d(s1, s2)``: a lower bound on the cost of any path between the states."""
        return _Cost(self._core.motion_cost_heuristic(s1, s2))

    def reflected_mass(self, state) -> float:
        """RM (kg) along the objective's direction at a state (or ``(dof,)`` array), from the cache."""
        return self._core.reflected_mass(state)

    @property
    def beta(self) -> float:
        """Weight of the travelled distance."""
        return self._core.beta

    @property
    def normalization(self) -> tuple[float, float]:
        """``(offset, scale)`` of ``r = max(0, x - offset) / scale``, resolved."""
        return self._core.normalization

    @property
    def cache_statistics(self) -> tuple[int, int]:
        """``(hits, misses)`` of the per-state cache."""
        return self._core.cache_statistics

    @property
    def direct_state_access(self) -> bool:
        """Whether states are read through their C++ pointer (False: through ``state[0:n]``, slower)."""
        return self._core.direct_state_access


def set_state_sampler_allocator(space: ob.StateSpace, allocator: Callable[[ob.StateSpace], ob.StateSampler]) -> None:
    """OMPL's ``StateSpace::setStateSamplerAllocator`` for a PyPI ompl space (its bindings lack it): planners
    that call ``allocStateSampler`` (RRT*, RRT, PRM, ...) then get ``allocator(space)``, an
    ``ompl.base.StateSampler`` (e.g. a :class:`ClikStateSampler`)."""
    _rmplan.set_state_sampler_allocator(space, allocator, _LIBOMPL)


class JointSpace(ob.RealVectorStateSpace):
    """A ``RealVectorStateSpace`` over the robot's joints: bounds from the joint limits (continuous joints within
    [-pi, pi], not wrapped), dimension names from the joint names, motions checked every ~0.02 rad."""

    def __init__(self, robot: Robot) -> None:
        super().__init__(robot.dof)
        self.robot = robot
        lower, upper = _rmplan.joint_space_bounds(robot)
        bounds = ob.RealVectorBounds(robot.dof)
        for k in range(robot.dof):
            bounds.setLow(k, lower[k])
            bounds.setHigh(k, upper[k])
        self.setBounds(bounds)
        for k, name in enumerate(robot.joint_names):
            self.setDimensionName(k, name)
        self.setLongestValidSegmentFraction(MOTION_CHECK_RESOLUTION / self.getMaximumExtent())

    def setStateSamplerAllocator(self, allocator: Callable[[ob.StateSpace], ob.StateSampler]) -> None:  # noqa: N802
        """Planners draw their samples from ``allocator(space)`` (see :func:`set_state_sampler_allocator`)."""
        set_state_sampler_allocator(self, allocator)


def joint_space(robot: Robot) -> JointSpace:
    """The joint state space of ``robot`` (see :class:`JointSpace`)."""
    return JointSpace(robot)


def _bounds(space: ob.StateSpace) -> tuple[list[float], list[float]]:
    bounds = space.getBounds()
    return list(bounds.low), list(bounds.high)


def workspace_box(
    robot: Robot, start: Sequence[float], goal_position: Sequence[float], margin: float = 0.15
) -> tuple[np.ndarray, np.ndarray]:
    """The tip-sampling box of ``rmplan plan``: around the start's tip and the goal position, grown by
    ``margin`` (m)."""
    tip, _ = robot.forward_kinematics(np.asarray(start, dtype=float))
    goal = np.asarray(goal_position, dtype=float)
    return np.minimum(tip, goal) - margin, np.maximum(tip, goal) + margin


class ClikSolver:
    """The CLIK solver of the C++ ``rmplan::ClikSolver``: it solves each tip target from the known configuration
    whose tip is nearest (solutions stay on one IK branch); with ``direction`` it descends RM along it in the
    nullspace of J_v (``maximize``: ascends), at most ``max_travel`` rad per solve. Without ``direction``: plain
    CLIK (the paper's RRT* baseline). With ``orientation`` (a 3x3 rotation, or a quaternion x, y, z, w) every
    solve also turns the tip frame to it: a 6-D task, whose nullspace is left only on a redundant arm."""

    def __init__(
        self,
        robot: Robot,
        direction: Sequence[float] | None = None,
        maximize: bool = False,
        *,
        step: float = 0.5,
        max_travel: float = 0.5,
        tolerance: float = 1e-4,
        max_iterations: int = 200,
        orientation=None,
    ) -> None:
        for name, value, least in (("step", step, 0.0), ("max_travel", max_travel, None), ("tolerance", tolerance, None)):
            if not (np.isfinite(value) and (value >= least if least is not None else value > 0)):
                bound = ">= 0" if least is not None else "> 0"
                raise ValueError(f"ClikSolver: {name} must be a finite number {bound}, got {value}")
        self.robot = robot
        self.orientation = None if orientation is None else _rotation(orientation)
        rows = None if self.orientation is None else self.orientation.ravel().tolist()
        self._core = _rmplan.ClikCore(robot, direction, maximize, step, max_travel, tolerance, max_iterations, rows)

    @classmethod
    def following(cls, objective: ReflectedMassObjective, **options) -> ClikSolver:
        """A solver whose nullspace term descends (or when maximising, ascends) the RM of ``objective``, which
        must evaluate RM at the tip (the nullspace term moves the tip's RM)."""
        if not objective.at_tip:
            raise ValueError("the objective evaluates RM away from the tip; give the solver a direction instead")
        return cls(objective.robot, objective.direction, objective.maximize, **options)

    def add_seed(self, q: Sequence[float]) -> None:
        """Remember a configuration to solve from (the start state, a known goal configuration)."""
        self._core.add_seed(q)

    def solve(self, target: Sequence[float], near=None, descend: bool = True, remember: bool = True):
        """The configuration that puts the tip at ``target``, solved from ``near`` (default: the known
        configuration whose tip is nearest); None when CLIK does not converge."""
        return self._core.solve(target, near, descend, remember)

    @property
    def statistics(self) -> tuple[int, int]:
        """``(attempts, successes)`` so far."""
        return self._core.statistics


class ClikStateSampler(ob.StateSampler):
    """The sampler of the C++ ``rmplan::ClikStateSampler``: ``sampleUniform`` draws a tip target uniformly in
    ``box`` (``(min, max)``, metres) and solves it with ``solver``; of the first 600 solves only one in three uses
    the nullspace RM descent, every later one does; after ``attempts`` failed solves it draws uniform joint values.
    ``sampleUniformNear`` and ``sampleGaussian`` perturb the joints within the bounds.

    ``memory_filter`` (e.g. ``si.isValid``): only solutions it accepts become starting points of later solves.
    ``seed``: this sampler's own random numbers (repeatable runs)."""

    def __init__(
        self,
        space: ob.StateSpace,
        solver: ClikSolver,
        box,
        attempts: int = 10,
        seed: int | None = None,
        memory_filter: Callable[[ob.State], bool] | None = None,
    ) -> None:
        super().__init__(space)
        lower, upper = _bounds(space)
        box_min, box_max = box
        self._core = _rmplan.ClikSamplerCore(
            solver._core, space, lower, upper, box_min, box_max, attempts, seed, memory_filter
        )

    def sampleUniform(self, state) -> None:  # noqa: N802
        self._core.sample_uniform(state)

    def sampleUniformNear(self, state, near, distance) -> None:  # noqa: N802
        self._core.sample_uniform_near(state, near, distance)

    def sampleGaussian(self, state, mean, stdDev) -> None:  # noqa: N802, N803
        self._core.sample_gaussian(state, mean, stdDev)

    @property
    def fallbacks(self) -> int:
        """Samples that fell back to uniform joint values."""
        return self._core.fallbacks


def clik_state_sampler_allocator(
    solver: ClikSolver,
    box,
    seed: int | None = None,
    memory_filter: Callable[[ob.State], bool] | None = None,
) -> Callable[[ob.StateSpace], ClikStateSampler]:
    """An allocator for ``space.setStateSamplerAllocator``: every sampler it makes shares ``solver`` (and so its
    known configurations); with ``seed`` each draws the same numbers."""

    def allocate(space):
        return ClikStateSampler(space, solver, box, seed=seed, memory_filter=memory_filter)

    return allocate


class TipPositionGoal(ob.GoalSampleableRegion):
    """The goal region "tip within ``tolerance`` of ``position``", sampled by CLIK like the C++
    ``rmplan::TipPositionGoal``: the first goal sample from the known configuration whose tip is nearest, later
    ones from random perturbations of earlier samples (other states on the same IK branch), then from random
    configurations; every other sample uses the solver's nullspace RM descent. A sample counts when, within the
    bounds, it satisfies the goal, is valid and differs from earlier samples; a failed sample lies outside the
    bounds (planners reject it). ``seed``: the random restarts' own numbers."""

    #: Goal samples planners may take (OMPL's planners loop over ``maxSampleCount`` of them).
    DEFAULT_MAX_SAMPLE_COUNT = 10
    #: Half-width (rad or m) of the perturbation that restarts CLIK near an earlier goal sample (the core's).
    RESTART_SPREAD = _rmplan.GoalMemoryCore.RESTART_SPREAD
    #: Earlier samples kept for restarts and the distinctness check (the core's).
    KEPT_SAMPLES = _rmplan.GoalMemoryCore.KEPT_SAMPLES

    def __init__(
        self,
        si: ob.SpaceInformation,
        solver: ClikSolver,
        position: Sequence[float],
        tolerance: float = 0.005,
        *,
        attempts: int = 10,
        seed: int | None = None,
    ) -> None:
        if not (np.isfinite(tolerance) and tolerance > 0):
            raise ValueError(f"goal tolerance must be a positive number of metres, got {tolerance}")
        distance = _rmplan.TipDistanceCore(solver.robot, si, position)
        super().__init__(si)
        self.setThreshold(tolerance)
        self.robot = solver.robot
        self.solver = solver
        self.position = np.array(position, dtype=float)
        self._si = si
        self._distance = distance
        self._attempts = attempts
        self._rng = np.random.default_rng(seed)
        # Restarts, the descent schedule, distinctness and the kept samples: the core's, as for the C++ goal.
        self._memory = _rmplan.GoalMemoryCore()
        self._max_sample_count = self.DEFAULT_MAX_SAMPLE_COUNT
        self._lower, self._upper = (np.array(b) for b in _bounds(si.getStateSpace()))

    def distanceGoal(self, state) -> float:  # noqa: N802
        """Distance (m) of the tip at ``state`` from the goal position."""
        return self._distance.distance(state)

    def maxSampleCount(self) -> int:  # noqa: N802
        return self._max_sample_count

    def setMaxSampleCount(self, count: int) -> None:  # noqa: N802
        self._max_sample_count = int(count)

    def sampleGoal(self, state) -> None:  # noqa: N802
        self.try_sample_goal(state)

    def try_sample_goal(self, state) -> bool:
        """Write a new goal state into ``state``; False (and a state outside the bounds) when none was found."""
        found = None
        memory = self._memory
        for attempt in range(self._attempts):
            near = None
            restart = memory.restart(attempt, self._attempts)
            if restart == "near_sample":
                index = int(self._rng.integers(memory.sample_count()))
                spread = self._rng.uniform(-self.RESTART_SPREAD, self.RESTART_SPREAD, self._lower.shape)
                near = np.array(memory.perturbed(index, spread.tolist(), self._lower.tolist(), self._upper.tolist()))
            elif restart == "uniform":
                near = self._rng.uniform(self._lower, self._upper)
            q = self.solver.solve(self.position, near, descend=memory.descends())
            if q is None:
                continue
            q = np.clip(q, self._lower, self._upper)
            self._distance.write(state, q)
            if self.distanceGoal(state) < self.getThreshold() and memory.is_new(q.tolist()) and self._si.isValid(state):
                found = q
                break
        memory.record(None if found is None else found.tolist())
        if found is None:
            self._distance.write(state, self._upper + 1.0)
            return False
        return True

    @property
    def sample_statistics(self) -> tuple[int, int]:
        """Goal samples drawn so far and how many of them failed."""
        return self._memory.statistics()


class TipPoseGoal(TipPositionGoal):
    """The goal region "tip within ``tolerance`` (m) of ``position`` and its frame within ``orientation_tolerance``
    (rad) of ``orientation``" (a 3x3 rotation or a quaternion x, y, z, w), like the C++ ``rmplan::TipPoseGoal``:
    sampled as :class:`TipPositionGoal` by ``solver``, which must target that orientation
    (``ClikSolver(..., orientation=...)``: 6-D CLIK, with the nullspace RM descent where the arm is redundant).
    ``distanceGoal`` is ``max(position error, tolerance / orientation_tolerance x angle)``: below the tolerance
    exactly when both errors are within theirs."""

    def __init__(
        self,
        si: ob.SpaceInformation,
        solver: ClikSolver,
        position: Sequence[float],
        orientation,
        tolerance: float = 0.005,
        orientation_tolerance: float = 0.01,
        *,
        attempts: int = 10,
        seed: int | None = None,
    ) -> None:
        rotation = _rotation(orientation)
        if not (np.isfinite(orientation_tolerance) and 0 < orientation_tolerance <= np.pi):
            raise ValueError(f"orientation tolerance must be in (0, pi] rad, got {orientation_tolerance}")
        if solver.orientation is None or np.abs(solver.orientation - rotation).max() > 1e-9:
            raise ValueError("the solver must target the goal orientation: ClikSolver(..., orientation=...)")
        super().__init__(si, solver, position, tolerance, attempts=attempts, seed=seed)
        self.orientation = rotation
        self.orientation_tolerance = float(orientation_tolerance)
        self._distance = _rmplan.TipDistanceCore(
            solver.robot, si, position, rotation.ravel().tolist(), tolerance / orientation_tolerance
        )

    def errors(self, state) -> tuple[float, float]:
        """The position error (m) and the angle to the goal orientation (rad) of ``state``."""
        return self._distance.errors(state)


class SceneValidityChecker(ob.StateValidityChecker):
    """Valid states are within the joint limits and collision-free in the core's FCL scene: the obstacles of
    ``scene`` (a scene JSON such as ``robots/ur5_paper_scene.json``), the robot's shapes from ``collision``
    (default: ``NAME.collision.json`` beside the URDF, else its primitive collision elements), and with
    ``self_collision`` the robot against itself."""

    def __init__(
        self,
        si: ob.SpaceInformation,
        robot: Robot,
        scene: str | os.PathLike | None = None,
        collision: str | os.PathLike | None = None,
        self_collision: bool = False,
    ) -> None:
        core = _rmplan.SceneCore(robot, si, scene, collision, self_collision)
        super().__init__(si)
        self._core = core

    def isValid(self, state) -> bool:  # noqa: N802
        return self._core.is_valid(state)

    def contact(self, state) -> str | None:
        """The first obstacle touched at ``state`` (or a ``(dof,)`` array), None when free."""
        return self._core.contact(state)

    @property
    def obstacle_count(self) -> int:
        return self._core.obstacle_count


def state_values(space: ob.StateSpace, state) -> np.ndarray:
    """The joint values of a state of a ``RealVectorStateSpace`` as a numpy array."""
    return np.array(state[0 : space.getDimension()], dtype=float)
