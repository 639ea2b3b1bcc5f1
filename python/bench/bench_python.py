"""Timings of the Python package against the targets of issue 9 (BENCHMARKS.md, "Python (issue 9)").

1. One ``motionCost`` call from OMPL's C++ through Python into Rust on cached states: ``PathGeometric.cost``
   (a C++ loop over the path's segments) on a path that alternates between two states, per segment; beside it
   the same loop with OMPL's PathLengthOptimizationObjective (all C++) and with a Python objective that returns
   a constant (Python's own floor).
2. RRT* iterations per second with rmplan.ompl.ReflectedMassObjective against the same RRT* with OMPL's
   PathLengthOptimizationObjective (and with path length returned through a Python override, Python's floor):
   the paper task with rmplan's CLIK sampler, goal and scene, and a bare problem (uniform sampler, no obstacles)
   where the objective is all there is.
3. Batch RM, gradient, worst case and forward kinematics of 10^5 UR5 configurations from numpy.

Run: ``python python/bench/bench_python.py [--seconds S] [--repeats N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

import rmplan
import rmplan.ompl as rom

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "tests"))
from ompl_helpers import paper_problem  # noqa: E402

START = np.array([1.383, -0.933, -1.989, -1.790, 1.571, -0.188])
X = [1.0, 0.0, 0.0]


class ConstantObjective(ob.OptimizationObjective):
    """Python's floor: an override that does nothing but return a cost."""

    def stateCost(self, s):  # noqa: N802
        return ob.Cost(1.0)

    def motionCost(self, a, b):  # noqa: N802
        return ob.Cost(1.0)


class PythonPathLength(ob.OptimizationObjective):
    """Python's floor for RRT*: joint-space path length, computed by OMPL but returned through a Python override."""

    def __init__(self, si):
        super().__init__(si)
        self._distance = si.distance

    def stateCost(self, s):  # noqa: N802
        return ob.Cost(1.0)

    def motionCost(self, a, b):  # noqa: N802
        return ob.Cost(self._distance(a, b))


def best_of(repeats, run):
    return min(run() for _ in range(repeats))


def motion_cost_call(robot, repeats):
    space = rom.joint_space(robot)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda state: True)
    si.setup()
    a, b = si.allocState(), si.allocState()
    for k in range(6):
        a[k] = float(START[k])
        b[k] = float(START[k]) + 0.01
    path = og.PathGeometric(si)
    segments = 100_000
    for i in range(segments + 1):
        path.append(a if i % 2 == 0 else b)
    objectives = {
        "ReflectedMassObjective": rom.ReflectedMassObjective(si, robot, X),
        "PathLengthOptimizationObjective (C++)": ob.PathLengthOptimizationObjective(si),
        "Python objective returning a constant": ConstantObjective(si),
    }
    print(f"1. motionCost from OMPL's C++ (PathGeometric.cost over {segments} segments, cached states), best of {repeats}")
    for name, objective in objectives.items():
        path.cost(objective)  # warm the cache

        def run(objective=objective):
            t = time.perf_counter()
            path.cost(objective)
            return time.perf_counter() - t

        print(f"   {name:<40} {best_of(repeats, run) / segments * 1e6:6.2f} us per call")


def iterations_per_second(robot, seconds):
    print(f"2. RRT* iterations per second ({seconds} s each)")
    for label, kwargs in [("paper task: CLIK sampler, goal, scene", {}), ("bare: uniform sampler, no obstacles",
                                                                           {"sampler": False, "scene": False})]:
        rates = {}
        for objective in ("path-length", "python-path-length", "rm"):
            si, pdef, _, _ = paper_problem(robot, objective="rm" if objective == "rm" else "path-length", **kwargs)
            if objective == "python-path-length":
                pdef.setOptimizationObjective(PythonPathLength(si))
            planner = og.RRTstar(si)
            planner.setRange(0.5)
            planner.setProblemDefinition(pdef)
            planner.setup()
            t = time.perf_counter()
            planner.solve(seconds)
            elapsed = time.perf_counter() - t
            rates[objective] = planner.numIterations() / elapsed
        ratio = rates["path-length"] / rates["rm"]
        print(f"   {label:<40} path length {rates['path-length']:6.0f}/s, path length in Python "
              f"{rates['python-path-length']:6.0f}/s, RM {rates['rm']:6.0f}/s: {ratio:.2f}x fewer with RM")


def batches(robot, repeats):
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (100_000, 6))
    print(f"3. 10^5 UR5 configurations from numpy, best of {repeats}")
    for name, run in [
        ("reflected_mass", lambda: robot.reflected_mass(q, X)),
        ("reflected_mass(grad=True)", lambda: robot.reflected_mass(q, X, grad=True)),
        ("worst_case", lambda: robot.worst_case(q)),
        ("forward_kinematics", lambda: robot.forward_kinematics(q)),
    ]:
        def timed(run=run):
            t = time.perf_counter()
            run()
            return time.perf_counter() - t

        print(f"   {name:<40} {best_of(repeats, timed) * 1e3:7.1f} ms")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="planning time per RRT* run")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    robot = rmplan.Robot.from_urdf(ROOT / "robots" / "ur5.urdf")
    motion_cost_call(robot, args.repeats)
    iterations_per_second(robot, args.seconds)
    batches(robot, args.repeats)


if __name__ == "__main__":
    main()
