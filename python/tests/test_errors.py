"""Every bad input raises a Python exception that says what is wrong — never a crash — including errors raised
inside OMPL's callbacks."""

import json

import numpy as np
import ompl.base as ob
import pytest

import rmplan
import rmplan.ompl as rom
from conftest import PAPER_GOAL, PAPER_START, ROOT, UR5
from ompl_helpers import paper_problem, solve

X = [1.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "q, message",
    [
        (np.zeros(5), r"shape \(6,\) or \(N, 6\)"),
        (np.zeros((3, 7)), r"shape \(6,\) or \(N, 6\)"),
        (np.zeros((2, 3, 6)), r"shape \(6,\) or \(N, 6\)"),
        (np.zeros(6, dtype=complex), "real numbers, got dtype"),
        (np.array(["a"] * 6), "real numbers, got dtype"),
        (np.zeros(6, dtype=bool), "real numbers, got dtype"),
        (["a", 1, 2, 3, 4, 5], "real numbers, got dtype"),
        ([True, False, True, False, True, False], "real numbers, got dtype"),
        ("1,2,3,4,5,6", "array of numbers"),
        (None, "array of numbers"),
        (np.array([0, np.nan, 0, 0, 0, 0]), "not finite at joint 1"),
        (np.array([[0, 0, 0, 0, 0, 0], [0, 0, np.inf, 0, 0, 0]]), "not finite at row 1, joint 2"),
    ],
)
def test_bad_configurations(ur5, q, message):
    for call in (
        lambda: ur5.reflected_mass(q, X),
        lambda: ur5.reflected_mass(q, X, grad=True),
        lambda: ur5.worst_case(q),
        lambda: ur5.forward_kinematics(q),
    ):
        with pytest.raises(ValueError, match=message):
            call()


@pytest.mark.parametrize("u", [[0, 0, 0], [np.nan, 0, 0], [1, 0], [np.inf, 0, 0], "x"])
def test_bad_directions(ur5, u):
    with pytest.raises(ValueError, match="direction must be a finite, non-zero 3-vector"):
        ur5.reflected_mass(PAPER_START, u)
    with pytest.raises(ValueError, match="direction"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, u)


def test_unknown_link_and_bad_points(ur5):
    with pytest.raises(ValueError, match="unknown link 'elbow'.*forearm_link"):
        ur5.reflected_mass(PAPER_START, X, link="elbow")
    with pytest.raises(ValueError, match="part of the fixed base"):
        ur5.reflected_mass(PAPER_START, X, link="base_link")
    with pytest.raises(ValueError, match="point must have shape"):
        ur5.reflected_mass(PAPER_START, X, link="forearm_link", point=[0, 0])
    with pytest.raises(ValueError, match="RM cap"):
        ur5.reflected_mass(PAPER_START, X, cap=0.0)
    with pytest.raises(ValueError, match="unknown link 'nowhere'"):
        rmplan.Robot.from_urdf(UR5, tip="nowhere")


def test_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.urdf"):
        rmplan.Robot.from_urdf(tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ValueError, match="malformed URDF"):
        rmplan.Robot.from_urdf(broken)
    with pytest.raises(ValueError):
        rmplan.Robot.from_urdf(tmp_path)  # a directory


def test_bad_scene_and_model_files(ur5, tmp_path):
    not_json = tmp_path / "scene.json"
    not_json.write_text("{ this is not a scene")
    with pytest.raises(ValueError, match="scene.json"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, scene=not_json)
    with pytest.raises(ValueError, match="scene.json"):
        rom.SceneValidityChecker(rom_space_information(ur5), ur5, not_json)
    not_a_model = tmp_path / "model.dm"
    not_a_model.write_bytes(b"not a diffusion model")
    with pytest.raises(ValueError, match="model.dm"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, planner="dm", model=not_a_model)
    # A real model whose header is corrupt (issue 19 class 1): zero groups would divide by zero, a dimension of
    # 2^40 overflow burn's shapes.
    data = (ROOT / "robots" / "ur5_diffusion.dm").read_bytes()
    magic = len(b"RMPLAN-DM1\n")
    length = int.from_bytes(data[magic : magic + 8], "little")
    header = json.loads(data[magic + 8 : magic + 8 + length])
    for field, value, message in [("groups", 0, "0 groups"), ("dim", 1 << 40, "dim")]:
        edited = json.loads(json.dumps(header))
        edited["network"][field] = value
        text = json.dumps(edited).encode()
        corrupt = tmp_path / f"{field}.dm"
        corrupt.write_bytes(data[:magic] + len(text).to_bytes(8, "little") + text + data[magic + 8 + length :])
        with pytest.raises(ValueError, match=message):
            rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, planner="dm", model=corrupt)
    not_a_trajectory = tmp_path / "seed.json"
    not_a_trajectory.write_text("[1, 2, 3]")
    with pytest.raises(ValueError, match="not a trajectory"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, seed_paths=[not_a_trajectory])


def rom_space_information(robot):
    si = ob.SpaceInformation(rom.joint_space(robot))
    si.setStateValidityChecker(lambda state: True)
    return si


def test_bad_plan_inputs(ur5, tmp_path):
    with pytest.raises(ValueError, match="unknown planner 'rrt'"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, planner="rrt")
    with pytest.raises(ValueError, match="beta must be in"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, beta=1.5)
    with pytest.raises(FileNotFoundError, match="nowhere.json"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, scene=tmp_path / "nowhere.json")
    with pytest.raises(FileNotFoundError, match="nowhere.json"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, seed_paths=[tmp_path / "nowhere.json"])
    with pytest.raises(ValueError, match="shape"):
        rmplan.plan(ur5, PAPER_START[:5], PAPER_GOAL, X)
    with pytest.raises(ValueError, match="outside the joint limits"):
        rmplan.plan(ur5, [0, 0, 4.0, 0, 0, 0], PAPER_GOAL, X)
    with pytest.raises(ValueError, match="goal_position must have shape"):
        rmplan.plan(ur5, PAPER_START, [0.5, 0.0], X)
    with pytest.raises(ValueError, match="planning time"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, time=-1.0)
    with pytest.raises(ValueError, match="rm_normalization"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, rm_normalization="kg")
    with pytest.raises(ValueError, match="setting of the RRT"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, planner="clik-rm", iterations=10)
    # Given is refused, whatever the value (these are the defaults): the options type knows what was given.
    with pytest.raises(ValueError, match="runs is a setting of the RRT"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, planner="clik-rm", runs=2)
    with pytest.raises(ValueError, match="time is a setting of the RRT.*not of dm"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, planner="dm", time=0.9)
    with pytest.raises(ValueError, match="hybrid_seeds is a setting of hybrid"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, hybrid_seeds=3)
    with pytest.raises(ValueError, match="unknown sampler"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, sampler="gauss")
    with pytest.raises(ValueError, match="not a number|ISO 9283|point"):
        rmplan.plan(ur5, "C99", PAPER_GOAL, X)
    with pytest.raises(TypeError):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, X, no_such_option=1)


def test_planning_failures(ur5):
    with pytest.raises(ValueError, match="unreachable"):
        rmplan.plan(ur5, PAPER_START, [3.0, 0.0, 0.2], X, iterations=20, seed=1)
    # Reachable, but not in one iteration: the planner found nothing, a RuntimeError. The UR5's narrow passage
    # (robots/cells/), which the RRT-Connect first-solution search does not solve in one sample either, where it
    # solves the paper task.
    with pytest.raises(RuntimeError, match="no solution within 1 iterations"):
        rmplan.plan(
            ur5,
            [2.278513, -1.725258, 1.675869, 0.119059, -0.621347, 1.477860],
            [0.319858, 0.430744, 0.268349],
            [0.0, 1.0, 0.0],
            goal_orientation=[-0.626116, 0.379052, 0.376287, 0.568072],
            scene=ROOT / "robots" / "cells" / "ur5_passage.json",
            collision=ROOT / "robots" / "ur5_gripper.collision.json",
            iterations=1,
            runs=1,
            seed=1,
        )


def test_wrong_state_space_dimension(ur5):
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    bounds.setLow(-1.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda state: True)
    message = "state space has dimension 3, but the robot has 6 joints"
    with pytest.raises(ValueError, match=message):
        rom.ReflectedMassObjective(si, ur5, X)
    with pytest.raises(ValueError, match=message):
        rom.TipPositionGoal(si, rom.ClikSolver(ur5), PAPER_GOAL)
    with pytest.raises(ValueError, match=message):
        rom.SceneValidityChecker(si, ur5)
    with pytest.raises(ValueError, match=message):
        rom.ClikStateSampler(space, rom.ClikSolver(ur5), ([0, 0, 0], [1, 1, 1]))


def test_a_state_of_a_smaller_space_is_refused_after_a_good_one(ur5):
    """Issue 19 class 7: after one call with a 6-D state (which lets the objective read states directly), a state
    from a 3-D space is refused by the objective, the goal and the validity checker — before anything is read
    or written past its three values."""
    si, _, objective, goal = paper_problem(ur5)
    checker = rom.SceneValidityChecker(si, ur5)
    good = si.allocState()
    for k, v in enumerate(PAPER_START):
        good[k] = float(v)
    assert np.isfinite(objective.stateCost(good).value()) and checker.isValid(good)
    assert goal.try_sample_goal(good)
    small_space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    bounds.setLow(-1.0)
    bounds.setHigh(1.0)
    small_space.setBounds(bounds)
    small = ob.SpaceInformation(small_space).allocState()
    message = "robot has 6 joints"
    with pytest.raises(ValueError, match=message):
        objective.stateCost(small)
    with pytest.raises(ValueError, match=message):
        objective.motionCost(good, small)
    with pytest.raises(ValueError, match=message):
        goal.try_sample_goal(small)
    with pytest.raises(ValueError, match=message):
        goal.distanceGoal(small)
    with pytest.raises(ValueError, match=message):
        checker.isValid(small)


def test_booleans_and_bad_solver_numbers_are_refused(ur5):
    with pytest.raises(ValueError, match="real numbers, got dtype"):
        ur5.reflected_mass([True, False, True, False, True, False], X)
    for options, name in [({"step": float("nan")}, "step"), ({"max_travel": -1.0}, "max_travel"),
                          ({"tolerance": 0.0}, "tolerance")]:
        with pytest.raises(ValueError, match=name):
            rom.ClikSolver(ur5, X, **options)


def test_bad_ompl_piece_settings(ur5):
    space = rom.joint_space(ur5)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda state: True)
    with pytest.raises(ValueError, match="beta must be in"):
        rom.ReflectedMassObjective(si, ur5, X, beta=2.0)
    with pytest.raises(ValueError, match="direction"):
        rom.ReflectedMassObjective(si, ur5, [0, 0, 0])
    with pytest.raises(ValueError, match="direction"):
        rom.ClikSolver(ur5, [0, 0, 0])
    with pytest.raises(ValueError, match="tolerance"):
        rom.TipPositionGoal(si, rom.ClikSolver(ur5), PAPER_GOAL, tolerance=0.0)
    with pytest.raises(ValueError, match="box_min <= box_max"):
        rom.ClikStateSampler(space, rom.ClikSolver(ur5), ([1, 1, 1], [0, 0, 0]))
    with pytest.raises(FileNotFoundError, match="nowhere.json"):
        rom.SceneValidityChecker(si, ur5, ROOT / "nowhere.json")
    objective = rom.ReflectedMassObjective(si, ur5, X)
    with pytest.raises(TypeError, match="RealVectorStateSpace state"):
        objective.motionCost(None, None)
    with pytest.raises(ValueError, match="shape"):
        objective.stateCost(np.zeros(4))
    with pytest.raises(TypeError, match="callable"):
        space.setStateSamplerAllocator(42)
    with pytest.raises(TypeError, match="StateSpace"):
        rom.set_state_sampler_allocator("space", lambda s: None)


def test_errors_inside_ompl_callbacks_reach_python(ur5):
    class Broken(ob.OptimizationObjective):
        def stateCost(self, s):  # noqa: N802
            return ob.Cost(1.0)

        def motionCost(self, a, b):  # noqa: N802
            raise ZeroDivisionError("motionCost failed")

    si, pdef, _, _ = paper_problem(ur5, scene=False)
    pdef.setOptimizationObjective(Broken(si))
    with pytest.raises(ZeroDivisionError, match="motionCost failed"):
        solve(si, pdef, 0.5)

    for allocator, message in [
        (lambda space: 1 / 0, "state sampler allocator: division by zero"),
        (lambda space: "not a sampler", "must return an ompl.base.StateSampler, got str"),
    ]:
        si, pdef, _, _ = paper_problem(ur5, scene=False, sampler=False)
        si.getStateSpace().setStateSamplerAllocator(allocator)
        with pytest.raises(RuntimeError, match=message):
            solve(si, pdef, 0.5)

    # A memory filter that raises inside the CLIK sampler, inside RRT*.
    si, pdef, objective, _ = paper_problem(ur5, scene=False, sampler=False)
    solver = rom.ClikSolver.following(objective)

    def failing_filter(state):
        raise KeyError("filter failed")

    box = rom.workspace_box(ur5, PAPER_START, PAPER_GOAL)
    si.getStateSpace().setStateSamplerAllocator(rom.clik_state_sampler_allocator(solver, box, memory_filter=failing_filter))
    with pytest.raises(KeyError, match="filter failed"):
        solve(si, pdef, 0.5)
