"""Plan the source paper's task with PyPI ompl's own RRT* and rmplan's pieces, and compare the reflected mass
(RM) of the path with that of OMPL's PathLengthOptimizationObjective.

The UR5 starts at (1.383, -0.933, -1.989, -1.790, 1.571, -0.188) rad and moves its tip to (0.55, 0, 0.234) m in
the paper's scene (table, cup, hand); RM is measured along the base x axis.

* ``rm``: rmplan.ompl.ReflectedMassObjective, with the CLIK sampler's nullspace RM descent (the paper's RRT*-RM).
* ``path-length``: OMPL's PathLengthOptimizationObjective, with plain CLIK samples (the paper's baseline).

Run: ``python python/examples/paper_task_rrtstar.py [--time S] [--seed N] [--beta B]``.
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
SCENE = ROOT / "robots" / "ur5_paper_scene.json"
START = np.array([1.383, -0.933, -1.989, -1.790, 1.571, -0.188])
GOAL = np.array([0.55, 0.0, 0.234])
DIRECTION = np.array([1.0, 0.0, 0.0])
WAYPOINTS = 48


def plan_paper_task(robot: rmplan.Robot, objective: str, seconds: float, seed: int = 1, beta: float = 0.5) -> dict:
    """Plan with OMPL's RRT* for ``seconds`` (``objective``: "rm" or "path-length"); the path interpolated to 48
    states, its RM along x, and planner statistics. ``seed`` seeds rmplan's sampler and goal."""
    space = rom.joint_space(robot)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(rom.SceneValidityChecker(si, robot, SCENE))
    if objective == "rm":
        cost = rom.ReflectedMassObjective(si, robot, DIRECTION, beta=beta)
        solver = rom.ClikSolver.following(cost)  # nullspace RM descent
    elif objective == "path-length":
        cost = ob.PathLengthOptimizationObjective(si)
        solver = rom.ClikSolver(robot)  # plain CLIK
    else:
        raise ValueError(f"unknown objective {objective!r}")
    solver.add_seed(START)
    box = rom.workspace_box(robot, START, GOAL)
    space.setStateSamplerAllocator(rom.clik_state_sampler_allocator(solver, box, seed=seed, memory_filter=si.isValid))
    si.setup()

    start = si.allocState()
    for k, value in enumerate(START):
        start[k] = float(value)
    goal = rom.TipPositionGoal(si, solver, GOAL, 0.005, seed=seed)
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(start)
    pdef.setGoal(goal)
    pdef.setOptimizationObjective(cost)

    planner = og.RRTstar(si)
    planner.setRange(0.5)
    planner.setProblemDefinition(pdef)
    planner.setup()
    planner.solve(seconds)
    if not pdef.hasExactSolution():
        raise RuntimeError(f"{objective}: no exact solution within {seconds} s")
    path = pdef.getSolutionPath()
    nodes = path.getStateCount()
    path.interpolate(WAYPOINTS)
    states = np.array([path.getState(i)[0 : robot.dof] for i in range(path.getStateCount())])
    rm = robot.reflected_mass(states, DIRECTION)
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    return {
        "objective": objective,
        "states": states,
        "rm": rm,
        "cumulative_rm": float(rm.sum()),
        "mean_rm": float(rm.mean()),
        "max_rm": float(rm.max()),
        "goal_error_m": float(np.linalg.norm(robot.forward_kinematics(states[-1])[0] - GOAL)),
        "path_nodes": nodes,
        "tree_states": data.numVertices(),
        "joint_path_length": float(np.linalg.norm(np.diff(states, axis=0), axis=1).sum()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--time", type=float, default=2.0, help="planning time per objective (s)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--beta", type=float, default=0.5, help="distance weight of the RM objective")
    args = parser.parse_args()
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    ou.RNG.setSeed(args.seed)  # OMPL's own random numbers (RRT*'s goal bias); once, before any are drawn
    robot = rmplan.Robot.from_urdf(URDF)
    print(f"paper task, RRT* for {args.time} s per objective, RM along x ({WAYPOINTS} waypoints)")
    print(f"{'objective':<12} {'cumulative RM':>14} {'mean RM':>9} {'max RM':>8} {'joint length':>13} {'tree':>6}")
    results = [plan_paper_task(robot, name, args.time, args.seed, args.beta) for name in ("path-length", "rm")]
    for r in results:
        print(f"{r['objective']:<12} {r['cumulative_rm']:>11.3f} kg {r['mean_rm']:>6.3f} kg {r['max_rm']:>5.3f} kg "
              f"{r['joint_path_length']:>9.3f} rad {r['tree_states']:>6}")
    change = results[1]["cumulative_rm"] / results[0]["cumulative_rm"] - 1.0
    print(f"the RM objective changes cumulative RM by {100 * change:+.1f}% against path length")


if __name__ == "__main__":
    main()
