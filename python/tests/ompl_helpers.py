"""A paper-task OMPL problem built from rmplan.ompl pieces, shared by the tests and mirroring the example."""

import numpy as np
import ompl.base as ob
import ompl.geometric as og

import rmplan.ompl as rom
from conftest import PAPER_GOAL, PAPER_SCENE, PAPER_START


def paper_problem(robot, objective="rm", beta=0.5, seed=1, sampler=True, scene=True):
    """(si, problem definition, objective, goal) for the paper task in the paper scene."""
    space = rom.joint_space(robot)
    si = ob.SpaceInformation(space)
    if scene:
        si.setStateValidityChecker(rom.SceneValidityChecker(si, robot, PAPER_SCENE))
    else:
        si.setStateValidityChecker(lambda state: True)
    if objective == "rm":
        cost = rom.ReflectedMassObjective(si, robot, [1.0, 0.0, 0.0], beta=beta)
        solver = rom.ClikSolver.following(cost)
    else:
        cost = ob.PathLengthOptimizationObjective(si)
        solver = rom.ClikSolver(robot)
    solver.add_seed(PAPER_START)
    if sampler:
        box = rom.workspace_box(robot, PAPER_START, PAPER_GOAL)
        space.setStateSamplerAllocator(rom.clik_state_sampler_allocator(solver, box, seed=seed, memory_filter=si.isValid))
    si.setup()
    start = si.allocState()
    for k, v in enumerate(PAPER_START):
        start[k] = float(v)
    goal = rom.TipPositionGoal(si, solver, PAPER_GOAL, 0.005, seed=seed)
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(start)
    pdef.setGoal(goal)
    pdef.setOptimizationObjective(cost)
    return si, pdef, cost, goal


def solve(si, pdef, seconds):
    planner = og.RRTstar(si)
    planner.setRange(0.5)
    planner.setProblemDefinition(pdef)
    planner.setup()
    status = planner.solve(seconds)
    return planner, status


def path_states(si, pdef):
    path = pdef.getSolutionPath()
    dof = si.getStateDimension()
    return np.array([path.getState(i)[0:dof] for i in range(path.getStateCount())])
