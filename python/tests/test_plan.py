"""rmplan.plan: the command line's JSON (keys and values), the C++ objective's path cost, seed paths, and
Ctrl-C."""

import json
import signal
import subprocess
import sys
import textwrap

import numpy as np
import ompl.base as ob
import pytest

import rmplan
import rmplan.ompl as rom
from conftest import PAPER_GOAL, PAPER_SCENE, PAPER_START, ROOT, UR5, cli, numbers

# The iteration budget binds (not the clock), so the command line and Python plan the same path.
BUDGET = dict(iterations=120, time=60.0, seed=3)
TIMING_KEYS = {"planning_time_s", "first_solution_time_s", "time_s"}  # wall times


def cli_plan(tmp_path, *extra):
    out = tmp_path / "plan.json"
    cli("plan", "--robot", str(UR5), f"--start={numbers(PAPER_START)}", f"--goal-position={numbers(PAPER_GOAL)}",
        "--direction=1,0,0", "--scene", str(PAPER_SCENE), f"--iterations={BUDGET['iterations']}",
        f"--time={BUDGET['time']}", f"--seed={BUDGET['seed']}", "--out", str(out), *extra)
    return json.loads(out.read_text())


def assert_same(ours, theirs, path=""):
    if isinstance(theirs, dict):
        assert set(ours) == set(theirs), path
        for key in theirs:
            if key not in TIMING_KEYS:
                assert_same(ours[key], theirs[key], f"{path}.{key}")
    elif isinstance(theirs, list) and theirs and all(isinstance(v, (int, float)) or isinstance(v, list) for v in theirs):
        assert isinstance(ours, np.ndarray), path
        np.testing.assert_array_equal(ours, np.array(theirs, dtype=float), err_msg=path)
    else:
        assert ours == theirs, path


@pytest.fixture(scope="module")
def planned(ur5):
    return rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, **BUDGET)


def test_plan_equals_the_command_line(planned, tmp_path):
    theirs = cli_plan(tmp_path)
    assert_same(planned, theirs)
    assert planned["positions"].shape == (48, 6) and planned["tip_positions"].shape == (48, 3)
    assert planned["planner"] == "rrtstar-rm" and planned["goal_error_m"] < 0.005


def test_path_cost_equals_the_objective_of_rmplan_ompl(ur5, planned):
    # The command line plans with the C++ rmplan::ReflectedMassObjective; its path cost is the sum of the
    # motion costs over the planner's own path, which rmplan.ompl's objective must reproduce.
    space = rom.joint_space(ur5)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda state: True)
    si.setup()
    objective = rom.ReflectedMassObjective(si, ur5, [1, 0, 0], beta=planned["beta"])
    states = []
    for node in planned["path_nodes"]:
        state = si.allocState()
        for k, v in enumerate(node):
            state[k] = float(v)
        states.append(state)
    total = 0.0
    for a, b in zip(states, states[1:]):
        total += objective.motionCost(a, b).value()
    assert objective.direct_state_access
    assert total == pytest.approx(planned["path_cost"], rel=1e-12)
    # Arrays give the same costs as OMPL states.
    assert objective.motionCost(planned["path_nodes"][0], planned["path_nodes"][1]).value() == \
        objective.motionCost(states[0], states[1]).value()
    # stateCost is beta + (1 - beta) r(q) with the resolved normalisation, r from the core's RM.
    offset, scale = objective.normalization
    rm = ur5.reflected_mass(planned["path_nodes"][1], [1, 0, 0])
    expected = planned["beta"] + (1 - planned["beta"]) * max(0.0, rm - offset) / scale
    assert objective.stateCost(states[1]).value() == pytest.approx(expected, rel=1e-14)
    assert objective.reflected_mass(states[1]) == rm


def test_options_reach_the_planner(ur5, planned, tmp_path):
    seeded = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, seed_paths=[planned],
                         waypoints=20, beta=0.5, rm_normalization="paper", **BUDGET)
    path_file = tmp_path / "seed.json"
    path_file.write_text(json.dumps({"joint_names": planned["joint_names"],
                                     "positions": planned["positions"].tolist()}))
    theirs = cli_plan(tmp_path, f"--seed-path={path_file}", "--waypoints=20", "--beta=0.5",
                      "--rm-normalization=paper")
    assert_same(seeded, theirs)
    assert seeded["positions"].shape == (20, 6) and seeded["beta"] == 0.5
    maximized = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="rrtstar", maximize=True, beta=0.5,
                            iterations=400, time=60.0, seed=2)
    assert maximized["maximize"] and maximized["planner"] == "rrtstar"


def test_other_planners(ur5):
    line = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", scene=PAPER_SCENE)
    assert line["planner"] == "clik-rm" and line["goal_error_m"] < 0.005
    diffusion = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="dm-rm", scene=PAPER_SCENE, batch=8)
    assert diffusion["planner"] == "dm-rm" and diffusion["diffusion"]["batch"] == 8
    # Issue 21: obstacle guidance is on by default in a scene with obstacles, off with 0, refused below 0.
    assert diffusion["diffusion"]["collision_guidance"] == 4.0
    off = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="dm-rm", scene=PAPER_SCENE, batch=8,
                      collision_guidance=0.0)
    assert "collision_guidance" not in off["diffusion"]
    with pytest.raises(ValueError, match="collision_guidance must be a number >= 0"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="dm-rm", collision_guidance=-1.0)
    assert set(rmplan.planner_names()) >= {"rrtstar", "rrtstar-rm", "dm", "dm-rm", "clik-rm"}
    # The refinement's allowance of extra time: with none, the clik-rm line (the fastest near it) is kept.
    kept = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", scene=PAPER_SCENE, refine=True,
                       refine_slowdown=0.0)
    assert kept["duration_s"] <= line["duration_s"] * (1 + 1e-9)
    with pytest.raises(ValueError, match="refine_slowdown is a setting of"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", refine_slowdown=0.1)


def test_cycle_time_objective(ur5):
    # Issue 20: the objective keyword reaches the planner; its plan is timed within the region's limit.
    fast = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, objective="cycle-time",
                       region="face", payload=3.0, iterations=300, time=30.0)
    assert 0.0 < fast["iso15066"]["binding_share"] <= 1.0
    assert fast["duration_s"] >= fast["iso15066"]["duration_without_limit_s"] - 1e-9
    assert "refinement" not in fast and "line_seed" not in fast
    # refine=True refines the duration, not RM: never slower than the same plan unrefined.
    shorter = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, objective="cycle-time",
                          region="face", payload=3.0, iterations=300, time=30.0, refine=True)
    report = shorter["time_refinement"]
    assert report["duration_after_s"] <= report["duration_before_s"]
    assert shorter["duration_s"] <= fast["duration_s"] and "refinement" not in shorter
    with pytest.raises(ValueError, match="needs region"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], objective="cycle-time")
    with pytest.raises(ValueError, match="unknown objective"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], objective="speed")


def test_line_seed_is_rrtstar_rms_default(ur5):
    seeded = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, iterations=1, time=30.0)
    assert seeded["line_seed"]["used"] is True
    assert seeded["path_cost"] <= seeded["line_seed"]["path_cost"] + 1e-9
    paper = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, iterations=300, time=30.0,
                        line_seed=False)
    assert "line_seed" not in paper
    with pytest.raises(ValueError, match="line_seed=False"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", line_seed=False)


def test_numpy_is_loaded_with_the_module():
    # Loaded lazily inside plan(), numpy's import could be cut by Ctrl-C, which made rust-numpy panic.
    code = "import sys, rmplan; print('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True).stdout
    assert out.strip() == "True"


def test_ctrl_c_interrupts_planning():
    # A long plan in a child process: SIGINT must end it with KeyboardInterrupt long before its budget.
    code = textwrap.dedent(f"""
        import signal, sys, rmplan
        # A shell without job control starts background jobs with SIGINT ignored, and Python keeps that: restore
        # the terminal's default, which is what a user's Ctrl-C meets.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        robot = rmplan.Robot.from_urdf({str(UR5)!r})
        print("planning", flush=True)
        try:
            rmplan.plan(robot, {PAPER_START.tolist()}, {PAPER_GOAL.tolist()}, [1, 0, 0], time=300.0, runs=1)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(3)
    """)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert child.stdout.readline().strip() == "planning"
    try:
        import time
        time.sleep(1.0)  # inside plan()
        child.send_signal(signal.SIGINT)
        out, _ = child.communicate(timeout=120)  # far below the 300 s budget
    finally:
        child.kill()
    assert child.returncode == 3 and "interrupted" in out


def test_planning_releases_the_gil(ur5):
    import threading

    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)
            done.wait(0.01)

    counter = threading.Thread(target=count)
    counter.start()
    rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], time=0.5, runs=1)
    done.set()
    counter.join()
    # The counter ticks every 10 ms while the plan holds no GIL; with the GIL held it could tick once or twice.
    assert len(ticks) > 10


def test_refine_payload_and_region_match_the_command_line(ur5, tmp_path):
    # clik-rm is deterministic: Python and the command line plan the same trajectory, refined and ISO-timed.
    out = tmp_path / "iso.json"
    cli("plan", "--robot", str(UR5), f"--start={numbers(PAPER_START)}", f"--goal-position={numbers(PAPER_GOAL)}",
        "--direction=1,0,0", "--scene", str(PAPER_SCENE), "--planner=clik-rm", "--refine", "--payload=1",
        "--payload-com=0,0,0.05", "--region=face", "--out", str(out))
    theirs = json.loads(out.read_text())
    ours = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", scene=str(PAPER_SCENE),
                       refine=True, payload=1.0, payload_com=[0, 0, 0.05], region="face")
    np.testing.assert_array_equal(ours["positions"], np.array(theirs["positions"]))
    assert ours["iso15066"]["worst_ratio"] <= 1.0
    assert ours["refinement"]["cumulative_rm_after"] <= ours["refinement"]["cumulative_rm_before"]
    with pytest.raises(ValueError, match="payload mass"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", payload=-1.0)
    with pytest.raises(ValueError, match="need payload"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", payload_com=[0, 0, 1])
    with pytest.raises(ValueError, match="unknown body region"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", region="elbow")


def test_timing_and_joint_limits_map_onto_the_command_line(ur5, tmp_path):
    # The same keywords as the flags: one acceleration or one per joint, MoveIt's scaling factors, the method.
    out = tmp_path / "slow.json"
    cli("plan", "--robot", str(UR5), f"--start={numbers(PAPER_START)}", f"--goal-position={numbers(PAPER_GOAL)}",
        "--direction=1,0,0", "--scene", str(PAPER_SCENE), "--planner=clik-rm", "--max-acceleration=1,1,1,2,2,2",
        "--velocity-scaling=0.5", "--out", str(out))
    theirs = json.loads(out.read_text())
    ours = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", scene=str(PAPER_SCENE),
                       max_acceleration=[1, 1, 1, 2, 2, 2], velocity_scaling=0.5)
    np.testing.assert_array_equal(ours["positions"], np.array(theirs["positions"]))
    assert ours["timing"]["method"] == "time-optimal"
    assert ours["timing"]["max_velocity_ratio"] <= 1.0 and ours["timing"]["max_acceleration_ratio"] <= 1.0
    fast = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", scene=str(PAPER_SCENE))
    assert ours["duration_s"] > fast["duration_s"]
    one = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", scene=str(PAPER_SCENE),
                      max_acceleration=2.0, timing="trapezoid")
    assert one["timing"]["method"] == "trapezoid"
    assert one["duration_s"] >= one["timing"]["time_optimal_duration_s"]
    with pytest.raises(ValueError, match=r"scaling must be in \(0, 1\]"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", velocity_scaling=1.5)
    with pytest.raises(ValueError, match="one value or one per joint"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", max_acceleration=[1, 2])
    with pytest.raises(ValueError, match="unknown timing"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", timing="fast")


def test_a_jerk_limit_smooths_the_timing_as_on_the_command_line(ur5, tmp_path):
    out = tmp_path / "jerk.json"
    cli("plan", "--robot", str(UR5), f"--start={numbers(PAPER_START)}", f"--goal-position={numbers(PAPER_GOAL)}",
        "--direction=1,0,0", "--scene", str(PAPER_SCENE), "--planner=clik-rm", "--max-jerk=400", "--out", str(out))
    theirs = json.loads(out.read_text())
    ours = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", scene=str(PAPER_SCENE),
                       max_jerk=400)
    np.testing.assert_array_equal(ours["positions"], np.array(theirs["positions"]))
    timing = ours["timing"]
    assert timing["method"] == "jerk-limited"
    assert max(timing["max_velocity_ratio"], timing["max_acceleration_ratio"], timing["max_jerk_ratio"]) <= 1.0
    assert timing["duration_s"] > timing["time_optimal_duration_s"]
    with pytest.raises(ValueError, match="max_jerk must be positive"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", max_jerk=[1, 1, 1, 1, 1, 0])


def test_hybrid_plans_from_python(ur5):
    planned = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="hybrid", scene=str(PAPER_SCENE))
    assert planned["planner"] == "hybrid"
    assert planned["hybrid"]["chosen"] in ("rrt", "seed")
    assert planned["cumulative_rm"] <= planned["hybrid"]["best_seed_cumulative_rm"] + 1e-9
    assert planned["goal_error_m"] <= 0.005


def test_infinite_time_is_no_time_limit_and_nan_is_refused(ur5):
    # As `--time inf` on the command line: the iteration budget alone ends planning.
    plan = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, time=float("inf"), iterations=300,
                       runs=1, line_seed=False)
    assert plan["iterations"] == 300
    with pytest.raises(ValueError, match="beta must be a number, got nan"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], beta=float("nan"))


GOAL_Q = [0.26418064, -1.83799344, -1.72675625, -1.51924458, 1.13870488, -0.188]


def test_joint_and_pose_goals_match_the_command_line(ur5, tmp_path):
    joint = rmplan.plan(ur5, PAPER_START, None, [1, 0, 0], goal_q=GOAL_Q, scene=PAPER_SCENE, **BUDGET)
    np.testing.assert_allclose(joint["positions"][-1], GOAL_Q, atol=1e-6)
    assert joint["goal_joint_error"] <= 1e-6
    out = tmp_path / "joint.json"
    cli("plan", "--robot", str(UR5), f"--start={numbers(PAPER_START)}", f"--goal-q={numbers(GOAL_Q)}",
        "--direction=1,0,0", "--scene", str(PAPER_SCENE), f"--iterations={BUDGET['iterations']}",
        f"--time={BUDGET['time']}", f"--seed={BUDGET['seed']}", "--out", str(out))
    assert_same(joint, json.loads(out.read_text()))
    pose = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], goal_orientation="start", orientation_tolerance=0.02,
                       scene=PAPER_SCENE, **BUDGET)
    assert pose["goal_error_m"] <= 1e-3 and pose["goal_orientation_error_rad"] <= 0.02
    assert_same(pose, cli_plan(tmp_path, "--goal-orientation", "start", "--orientation-tolerance", "0.02"))
    # A quaternion (x, y, z, w) and roll-pitch-yaw are the same orientation.
    by_rpy = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm", goal_orientation=[np.pi, 0, 0],
                         scene=PAPER_SCENE)
    by_quaternion = rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], planner="clik-rm",
                                goal_orientation=[1, 0, 0, 0], scene=PAPER_SCENE)
    np.testing.assert_allclose(by_rpy["positions"], by_quaternion["positions"], atol=1e-9)


def test_bad_goals_are_value_errors(ur5):
    with pytest.raises(ValueError, match="not both"):
        rmplan.plan(ur5, PAPER_START, None, [1, 0, 0], goal_q=GOAL_Q, goal_orientation="start")
    with pytest.raises(ValueError, match="outside the joint limits"):
        rmplan.plan(ur5, PAPER_START, None, [1, 0, 0], goal_q=[0, -1, 4, 0, 0, 0])
    with pytest.raises(ValueError, match="goal orientation"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], goal_orientation=[1, 2])
    with pytest.raises(ValueError, match="goal_position=None"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], goal_q=GOAL_Q)
    with pytest.raises(ValueError, match="needs goal_orientation"):
        rmplan.plan(ur5, PAPER_START, PAPER_GOAL, [1, 0, 0], orientation_tolerance=0.1)
