"""Robot, RM, gradient, worst case, forward kinematics and ISO/TS 15066: the command line's numbers, the
Pinocchio fixtures, and batches equal to loops."""

import json

import numpy as np
import pytest

import rmplan
from conftest import PAPER_START, UR5, cli, numbers


def random_configurations(count, seed=0):
    return np.random.default_rng(seed).uniform(-3.0, 3.0, (count, 6))


def test_robot_describes_the_chain(ur5, pinocchio_ur5):
    assert ur5.dof == 6
    assert ur5.joint_names == pinocchio_ur5["joint_names"]
    assert (ur5.base_link, ur5.tip_link) == ("base_link", "tool0")
    lower, upper = ur5.limits
    assert lower.shape == upper.shape == (6,)
    assert np.all(lower < upper)
    assert lower[2] == pytest.approx(-np.pi) and upper[2] == pytest.approx(np.pi)
    assert ur5.moving_mass > 10.0


def test_base_and_tip_choose_the_chain():
    short = rmplan.Robot.from_urdf(str(UR5), base="base_link", tip="wrist_1_link")
    assert short.dof == 4 and short.tip_link == "wrist_1_link"


@pytest.mark.parametrize("u", [(1.0, 0.0, 0.0), (0.3, -0.5, 0.8)])
def test_values_equal_the_command_line(ur5, u):
    for q in [PAPER_START, *random_configurations(3, seed=7)]:
        out = json.loads(
            cli("rm", "--robot", str(UR5), f"--q={numbers(q)}", f"--direction={numbers(u)}", "--grad",
                "--worst-case", "--json")
        )
        rm, grad = ur5.reflected_mass(q, u, grad=True)
        assert rm == out["rm"]
        assert ur5.reflected_mass(q, u) == out["rm"]
        np.testing.assert_array_equal(grad, out["grad"])
        worst, direction = ur5.worst_case(q)
        assert worst == out["worst_case"]["rm"]
        np.testing.assert_array_equal(direction, out["worst_case"]["direction"])
        position, rotation = ur5.forward_kinematics(q)
        np.testing.assert_array_equal(position, out["tip_position"])
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)


def test_link_points_equal_the_command_line(ur5):
    out = json.loads(
        cli("rm", "--robot", str(UR5), f"--q={numbers(PAPER_START)}", "--direction=0,1,0", "--link", "forearm_link",
            "--point=0.1,0,0.02", "--json")
    )
    assert ur5.reflected_mass(PAPER_START, [0, 1, 0], link="forearm_link", point=[0.1, 0, 0.02]) == out["rm"]


def test_values_match_pinocchio(ur5, pinocchio_ur5):
    for sample in pinocchio_ur5["samples"]:
        q = np.array(sample["q"])
        np.testing.assert_allclose(ur5.forward_kinematics(q)[0], sample["tip_position"], atol=1e-12)
        for reference in sample["rm"]:
            assert ur5.reflected_mass(q, reference["u"]) == pytest.approx(reference["rm"], rel=1e-9)
        assert ur5.worst_case(q)[0] == pytest.approx(sample["rm_worst"]["rm"], rel=1e-9)
        for reference in sample["link_points"]:
            value = ur5.reflected_mass(q, reference["u"], link=reference["link"], point=reference["point"])
            assert value == pytest.approx(reference["rm"], rel=1e-9)


def test_batches_equal_loops(ur5):
    qs = random_configurations(257)
    u = [0.2, 0.9, -0.3]
    values = ur5.reflected_mass(qs, u)
    values_with_grad, grads = ur5.reflected_mass(qs, u, grad=True)
    worst, directions = ur5.worst_case(qs)
    positions, rotations = ur5.forward_kinematics(qs)
    assert values.shape == (257,) and grads.shape == (257, 6) and directions.shape == (257, 3)
    assert positions.shape == (257, 3) and rotations.shape == (257, 3, 3)
    for i, q in enumerate(qs):
        rm, grad = ur5.reflected_mass(q, u, grad=True)
        assert values[i] == rm == values_with_grad[i]
        np.testing.assert_array_equal(grads[i], grad)
        w, d = ur5.worst_case(q)
        assert worst[i] == w
        np.testing.assert_array_equal(directions[i], d)
        p, r = ur5.forward_kinematics(q)
        np.testing.assert_array_equal(positions[i], p)
        np.testing.assert_array_equal(rotations[i], r)


def test_inputs_other_than_float64_arrays_are_converted(ur5):
    expected = ur5.reflected_mass(PAPER_START, [1.0, 0.0, 0.0])
    assert ur5.reflected_mass(list(PAPER_START), (1, 0, 0)) == expected
    single = PAPER_START.astype(np.float32)
    assert ur5.reflected_mass(single, [2, 0, 0]) == ur5.reflected_mass(single.astype(np.float64), [1, 0, 0])
    every_other_row = np.repeat(PAPER_START[None], 4, axis=0)[::2]  # a non-contiguous view
    np.testing.assert_array_equal(ur5.reflected_mass(every_other_row, [1, 0, 0]), [expected, expected])
    assert ur5.reflected_mass(np.zeros((0, 6)), [1, 0, 0]).shape == (0,)


def test_gradient_is_the_derivative(ur5):
    rm, grad = ur5.reflected_mass(PAPER_START, [1, 0, 0], grad=True)
    h = 1e-6
    for k in range(6):
        step = np.zeros(6)
        step[k] = h
        fd = (ur5.reflected_mass(PAPER_START + step, [1, 0, 0]) - ur5.reflected_mass(PAPER_START - step, [1, 0, 0]))
        assert fd / (2 * h) == pytest.approx(grad[k], abs=1e-6)


def test_iso15066_equals_the_command_line(ur5):
    out = json.loads(
        cli("iso15066", "--robot", str(UR5), f"--q={numbers(PAPER_START)}", "--direction=1,0,0", "--json")
    )
    rm = ur5.reflected_mass(PAPER_START, [1, 0, 0])
    assert rm == out["rm"]
    limits = rmplan.iso15066.speed_limits(rm)
    assert len(limits) == len(out["regions"]) == len(rmplan.iso15066.body_regions()) == 12
    for ours, theirs in zip(limits, out["regions"]):
        for key, value in theirs.items():
            assert ours[key] == value, key
    hand = rmplan.iso15066.max_transient_speed("hands and fingers", 2.0)
    assert hand == pytest.approx(280.0 / np.sqrt(rmplan.iso15066.reduced_mass(0.6, 2.0) * 75_000.0), rel=1e-15)
    assert rmplan.iso15066.max_transient_speed("chest", 10.0) < rmplan.iso15066.max_transient_speed("chest", 1.0)


def test_importing_rmplan_does_not_import_ompl():
    import subprocess
    import sys

    code = "import sys, rmplan; rmplan.Robot; assert 'ompl' not in sys.modules, 'ompl was imported'"
    subprocess.run([sys.executable, "-c", code], check=True)
