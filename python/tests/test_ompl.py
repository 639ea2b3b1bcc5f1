"""rmplan.ompl with PyPI ompl's own RRT*: the example lowers RM against path length; the CLIK sampler, its
allocator and the tip goal do what they say."""

import importlib.util

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import pytest

import rmplan.ompl as rom
from conftest import PAPER_GOAL, PAPER_START, ROOT
from ompl_helpers import paper_problem


def load_example(name="paper_task_rrtstar"):
    path = ROOT / "python" / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_lowers_rm_against_path_length(ur5):
    example = load_example()
    length = example.plan_paper_task(ur5, "path-length", seconds=1.0, seed=1)
    rm = example.plan_paper_task(ur5, "rm", seconds=1.0, seed=1)
    for result in (length, rm):
        assert result["goal_error_m"] < 0.005
        assert result["states"].shape == (48, 6)
        np.testing.assert_allclose(result["states"][0], PAPER_START, atol=1e-12)
    assert rm["cumulative_rm"] < 0.9 * length["cumulative_rm"], (rm["cumulative_rm"], length["cumulative_rm"])
    assert rm["max_rm"] < length["max_rm"]


def test_a_joint_goal_at_ompl_defaults_is_planned_around_high_rm(ur5):
    """OMPL's RRT* with its default range and uniform sampler joins start and goal in one edge; RM is low at both
    ends and high in between. Integrated along each motion, the RM objective finds a path around it (issue 18:
    at least 10% lower cumulative RM than path length); at the two ends only, it keeps the blind edge."""
    example = load_example("joint_goal_rrtstar")
    length = example.plan_joint_goal(ur5, "path-length", 1500)
    rm = example.plan_joint_goal(ur5, "rm", 1500)
    ends = example.plan_joint_goal(ur5, "rm-ends", 1500)
    assert length["range"] > 3.0 and length["path_nodes"] == 2
    for result in (length, rm, ends):
        np.testing.assert_allclose(result["states"][0], example.START, atol=1e-12)
        np.testing.assert_allclose(result["states"][-1], example.GOAL, atol=1e-12)
    assert rm["cumulative_rm"] <= 0.9 * length["cumulative_rm"], (rm["cumulative_rm"], length["cumulative_rm"])
    assert ends["cumulative_rm"] > 0.95 * length["cumulative_rm"]


def test_the_allocator_gives_rrtstar_the_clik_sampler(ur5):
    si, _, objective, _ = paper_problem(ur5, scene=False)
    sampler = si.allocStateSampler()
    assert isinstance(sampler, rom.ClikStateSampler)
    lower, upper = (np.array(b) for b in rom._rmplan.joint_space_bounds(ur5))
    box_min, box_max = rom.workspace_box(ur5, PAPER_START, PAPER_GOAL)
    state = si.allocState()
    for _ in range(50):
        sampler.sampleUniform(state)
        q = rom.state_values(si.getStateSpace(), state)
        assert np.all(q >= lower) and np.all(q <= upper)
        tip, _ = ur5.forward_kinematics(q)
        assert np.all(tip >= box_min - 1e-3) and np.all(tip <= box_max + 1e-3)
    assert sampler.fallbacks == 0
    near = si.allocState()
    sampler.sampleUniformNear(near, state, 0.1)
    assert np.max(np.abs(rom.state_values(si.getStateSpace(), near) - q)) <= 0.1 + 1e-12
    # The solver of the RM objective descends RM in the nullspace: lower RM than plain CLIK at the same target.
    plain = rom.ClikSolver(ur5).solve(PAPER_GOAL, PAPER_START)
    descended = rom.ClikSolver.following(objective).solve(PAPER_GOAL, PAPER_START)
    assert ur5.reflected_mass(descended, [1, 0, 0]) < ur5.reflected_mass(plain, [1, 0, 0])


def test_the_tip_goal_samples_goal_states(ur5):
    si, _, _, goal = paper_problem(ur5)
    state = si.allocState()
    seen = []
    for _ in range(4):
        assert goal.try_sample_goal(state)
        assert goal.distanceGoal(state) < goal.getThreshold()
        assert goal.isSatisfied(state) and si.isValid(state)
        seen.append(rom.state_values(si.getStateSpace(), state))
    assert len({tuple(np.round(q, 9)) for q in seen}) == 4  # distinct states
    assert goal.sample_statistics == (4, 0)
    assert goal.maxSampleCount() == rom.TipPositionGoal.DEFAULT_MAX_SAMPLE_COUNT


def test_scene_checker_sees_the_obstacles(ur5):
    si, _, _, _ = paper_problem(ur5)
    checker = rom.SceneValidityChecker(si, ur5, ROOT / "robots" / "ur5_paper_scene.json")
    assert checker.obstacle_count == 3
    assert checker.isValid(si.allocState()) in (True, False)
    assert checker.contact(PAPER_START) is None
    # Tip pushed down through the table.
    down = rom.ClikSolver(ur5).solve([0.4, 0.0, -0.2], PAPER_START)
    assert down is not None and checker.contact(down) is not None
    outside = PAPER_START.copy()
    outside[2] = 4.0  # beyond the elbow's limit
    assert not checker._core.is_valid(outside)


def test_objective_evaluates_both_costs_in_rust(ur5):
    si, _, objective, _ = paper_problem(ur5, scene=False)
    a, b = si.allocState(), si.allocState()
    for k in range(6):
        a[k] = float(PAPER_START[k])
        b[k] = float(PAPER_START[k]) + 0.05
    # Both are overridden: OMPL's C++ sees the Python methods (combineCosts is OMPL's own).
    ab = objective.motionCost(a, b).value()
    assert ab > 0 and ab == objective.motionCost(b, a).value()
    assert objective.motionCost(a, a).value() == 0.0
    assert objective.motionCostHeuristic(a, b).value() <= ab
    hits, misses = objective.cache_statistics
    objective.motionCost(a, b)
    assert objective.cache_statistics == (hits + 2, misses)
    with pytest.raises(ValueError, match="beta"):
        rom.ReflectedMassObjective(si, ur5, [1, 0, 0], beta=-0.1)
    assert isinstance(objective, ob.OptimizationObjective)


def test_gaussian_samples_stay_within_the_bounds(ur5):
    si, _, _, _ = paper_problem(ur5, scene=False)
    sampler = si.allocStateSampler()
    mean, state = si.allocState(), si.allocState()
    for k in range(6):
        mean[k] = float(PAPER_START[k])
    lower, upper = (np.array(b) for b in rom._rmplan.joint_space_bounds(ur5))
    moved = []
    for _ in range(20):
        sampler.sampleGaussian(state, mean, 0.5)
        q = rom.state_values(si.getStateSpace(), state)
        assert np.all(q >= lower) and np.all(q <= upper)
        moved.append(np.linalg.norm(q - PAPER_START))
    assert 0.0 < np.mean(moved) < 5.0


def test_maximizing_prefers_the_higher_rm(ur5):
    space = rom.joint_space(ur5)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda state: True)
    low = rom.ReflectedMassObjective(si, ur5, [1, 0, 0], beta=0.0)
    high = rom.ReflectedMassObjective(si, ur5, [1, 0, 0], beta=0.0, maximize=True)
    a = PAPER_START
    b = np.array([0.0, -1.2, 1.6, -0.4, 1.571, 0.0])
    heavier, lighter = (a, b) if ur5.reflected_mass(a, [1, 0, 0]) > ur5.reflected_mass(b, [1, 0, 0]) else (b, a)
    assert low.stateCost(heavier).value() > low.stateCost(lighter).value()
    assert high.stateCost(heavier).value() < high.stateCost(lighter).value()
    assert high.maximize and not low.maximize


def test_the_pose_goal_samples_poses_and_rrtstar_reaches_one(ur5):
    """rmplan.ompl.TipPoseGoal (position and orientation, 6-D CLIK) with PyPI ompl's RRT*: the paper task with the
    start's orientation at the goal."""
    _, rotation = ur5.forward_kinematics(np.array(PAPER_START))
    space = rom.joint_space(ur5)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(rom.SceneValidityChecker(si, ur5, ROOT / "robots" / "ur5_paper_scene.json"))
    si.setup()
    cost = rom.ReflectedMassObjective(si, ur5, [1.0, 0.0, 0.0])
    solver = rom.ClikSolver(ur5, orientation=rotation)
    solver.add_seed(PAPER_START)
    with pytest.raises(ValueError, match="must target the goal orientation"):
        rom.TipPoseGoal(si, rom.ClikSolver(ur5), PAPER_GOAL, rotation)
    with pytest.raises(ValueError, match="rotation matrix"):
        rom.ClikSolver(ur5, orientation=np.ones((3, 3)))
    goal = rom.TipPoseGoal(si, solver, PAPER_GOAL, rotation, tolerance=0.005, orientation_tolerance=0.01, seed=2)
    state = si.allocState()
    for _ in range(5):
        assert goal.try_sample_goal(state)
        position_error, angle = goal.errors(state)
        assert position_error < 0.005 and angle < 0.01 and goal.isSatisfied(state)
    start = si.allocState()
    for k, v in enumerate(PAPER_START):
        start[k] = float(v)
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(start)
    pdef.setGoal(goal)
    pdef.setOptimizationObjective(cost)
    planner = og.RRTstar(si)
    planner.setRange(0.5)
    planner.setProblemDefinition(pdef)
    planner.setup()
    planner.solve(ob.PlannerTerminationCondition(lambda: planner.numIterations() >= 300))
    assert pdef.hasExactSolution()
    path = pdef.getSolutionPath()
    end = path.getState(path.getStateCount() - 1)
    position_error, angle = goal.errors(end)
    assert position_error < 0.005 and angle < 0.01
