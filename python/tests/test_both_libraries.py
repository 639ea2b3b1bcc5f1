"""rmplan links Debian's OMPL 1.5 (through the C++ shim) while PyPI ompl brings its own OMPL 2.0 build: both in
one process, imported in either order, each planning, with a clean exit."""

import subprocess
import sys
import textwrap

import pytest

from conftest import ROOT

IMPORTS = {
    "rmplan first": "import rmplan, rmplan.ompl as rom\nimport ompl.base as ob, ompl.geometric as og",
    "ompl first": "import ompl.base as ob, ompl.geometric as og\nimport rmplan, rmplan.ompl as rom",
}

PROGRAM = """
import sys
sys.path.insert(0, {tests!r})
{imports}
import numpy as np
from ompl_helpers import paper_problem, solve, path_states
from conftest import PAPER_GOAL, PAPER_SCENE, PAPER_START, UR5

robot = rmplan.Robot.from_urdf(UR5)
# Debian's OMPL 1.5: rmplan's own RRT*-RM through the C++ shim.
first = rmplan.plan(robot, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, iterations=100, time=60.0, seed=1)
# PyPI's OMPL 2.0: OMPL's RRT* with rmplan's objective, sampler, goal and scene.
si, pdef, objective, goal = paper_problem(robot)
planner, status = solve(si, pdef, 0.5)
assert pdef.hasExactSolution(), status
states = path_states(si, pdef)
# And plain PyPI ompl with nothing of rmplan in its callbacks.
space = ob.RealVectorStateSpace(2)
bounds = ob.RealVectorBounds(2)
bounds.setLow(0.0)
bounds.setHigh(1.0)
space.setBounds(bounds)
plain_si = ob.SpaceInformation(space)
plain_si.setStateValidityChecker(lambda state: True)
plain_si.setup()
a, b = plain_si.allocState(), plain_si.allocState()
a[0], a[1], b[0], b[1] = 0.1, 0.1, 0.9, 0.9
plain = ob.ProblemDefinition(plain_si)
plain.setStartAndGoalStates(a, b, 0.05)
rrt = og.RRTstar(plain_si)
rrt.setProblemDefinition(plain)
rrt.setup()
rrt.solve(0.2)
assert plain.hasExactSolution()
# Debian's OMPL again, after PyPI's has planned.
second = rmplan.plan(robot, PAPER_START, PAPER_GOAL, [1, 0, 0], scene=PAPER_SCENE, iterations=100, time=60.0, seed=1)
np.testing.assert_array_equal(first["positions"], second["positions"])
maps = open("/proc/self/maps").read()
assert "libompl.so.1.5" in maps, "Debian's OMPL 1.5 is not loaded"
assert "site-packages/ompl/libompl.so" in maps, "PyPI ompl's OMPL 2.0 is not loaded"
print("both planned", len(first["positions"]), len(states), flush=True)
"""


@pytest.mark.parametrize("order", sorted(IMPORTS))
def test_both_ompl_builds_plan_in_one_process(order):
    code = PROGRAM.format(tests=str(ROOT / "python" / "tests"), imports=IMPORTS[order])
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, f"exit status {done.returncode}\n{done.stdout}\n{done.stderr[-3000:]}"
    assert "both planned 48" in done.stdout
    assert "Segmentation fault" not in done.stderr and "Fatal Python error" not in done.stderr
