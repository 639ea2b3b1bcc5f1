"""A joint-space goal with PyPI ompl's own RRT*, OMPL's uniform sampler and OMPL's default range: does the
reflected-mass (RM) objective see what lies between two states?

The UR5 swings from one configuration to another, both with low RM along the base x axis, while the straight
joint motion between them sweeps through high RM (about 1.3 kg on average against 0.5 kg at its ends). OMPL's
RRT* with its default range (a fifth of the space's extent) connects the two states in one edge at once; an
objective that looks only at the ends of a motion ranks that edge as cheap as any, and the plan keeps it.
rmplan.ompl.ReflectedMassObjective integrates RM along every motion (every ``rm_resolution`` = 0.2 rad of joint
travel), so RRT* keeps looking for a path around the high RM.

* ``path-length``: OMPL's PathLengthOptimizationObjective.
* ``rm``: ReflectedMassObjective (RM integrated along each motion).
* ``rm-ends``: ReflectedMassObjective(rm_resolution=inf): RM at the two ends of each motion only.

Each run has an iteration budget, so with OMPL's seed set the result is repeatable.
Run: ``python python/examples/joint_goal_rrtstar.py [--iterations N] [--seed N]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

import rmplan
import rmplan.ompl as rom

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "robots" / "ur5.urdf"
START = np.array([2.32, 2.06, 1.76, -1.0, 0.38, 2.58])
GOAL = np.array([0.27, -2.81, 2.9, -0.3, 0.38, 2.58])
DIRECTION = np.array([1.0, 0.0, 0.0])
WAYPOINTS = 48


def plan_joint_goal(robot: rmplan.Robot, objective: str, iterations: int) -> dict:
    """OMPL's RRT* with every default (range, uniform sampler, goal bias) from START to the joint goal GOAL in an
    empty cell for ``iterations``; the path interpolated to 48 states and its RM along x."""
    space = rom.joint_space(robot)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda state: True)
    si.setup()
    if objective == "path-length":
        cost = ob.PathLengthOptimizationObjective(si)
    elif objective == "rm":
        cost = rom.ReflectedMassObjective(si, robot, DIRECTION)
    elif objective == "rm-ends":
        cost = rom.ReflectedMassObjective(si, robot, DIRECTION, rm_resolution=float("inf"))
    else:
        raise ValueError(f"unknown objective {objective!r}")
    start, goal = si.allocState(), si.allocState()
    for k in range(robot.dof):
        start[k], goal[k] = float(START[k]), float(GOAL[k])
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal)
    pdef.setOptimizationObjective(cost)
    planner = og.RRTstar(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    planner.solve(ob.PlannerTerminationCondition(lambda: planner.numIterations() >= iterations))
    if not pdef.hasExactSolution():
        raise RuntimeError(f"{objective}: no exact solution in {iterations} iterations")
    path = pdef.getSolutionPath()
    nodes = path.getStateCount()
    path.interpolate(WAYPOINTS)
    states = np.array([path.getState(i)[0 : robot.dof] for i in range(path.getStateCount())])
    rm = robot.reflected_mass(states, DIRECTION)
    return {
        "objective": objective,
        "states": states,
        "cumulative_rm": float(rm.sum()),
        "max_rm": float(rm.max()),
        "path_nodes": nodes,
        "range": planner.getRange(),
        "joint_path_length": float(np.linalg.norm(np.diff(states, axis=0), axis=1).sum()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=1500, help="RRT* iterations per objective")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    ou.RNG.setSeed(args.seed)
    robot = rmplan.Robot.from_urdf(URDF)
    results = [plan_joint_goal(robot, name, args.iterations) for name in ("path-length", "rm", "rm-ends")]
    print(f"joint goal, OMPL RRT* defaults (range {results[0]['range']:.2f} rad), {args.iterations} iterations each")
    print(f"{'objective':<12} {'cumulative RM':>14} {'max RM':>8} {'joint length':>13} {'nodes':>6}")
    for r in results:
        print(f"{r['objective']:<12} {r['cumulative_rm']:>11.2f} kg {r['max_rm']:>5.2f} kg "
              f"{r['joint_path_length']:>9.2f} rad {r['path_nodes']:>6}")
    change = results[1]["cumulative_rm"] / results[0]["cumulative_rm"] - 1.0
    print(f"RM integrated along each motion changes cumulative RM by {100 * change:+.1f}% against path length")


if __name__ == "__main__":
    main()
