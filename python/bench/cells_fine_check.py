"""Issue 18's output check on the cluttered cells, independent of the planner's own 0.02 rad check: every problem of
robots/cells/tasks.json planned by rrtstar and rrtstar-rm (seed 1, default budget) with `--sample-rate 1000`, and
the continuous trajectory checked at 0.005 rad — every 1 ms sample, and straight joint motions between samples
cut into pieces of at most 0.005 rad — for contacts in the cell's scene (the task's collision model) and for the
joint limits; also the goal errors. Through the command line (`cargo build --release` first) and the Python module
(`target/pyenv`, as scripts/test.sh builds it). ~13 minutes on 2 cores.

    target/pyenv/bin/python python/bench/cells_fine_check.py [--cell TEXT] [--seed S]
"""

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from ompl import base as ob

import rmplan
from rmplan.ompl import SceneValidityChecker, joint_space

ROOT = Path(__file__).resolve().parents[2]
RMPLAN = ROOT / "target" / "release" / "rmplan"
RESOLUTION = 0.005


def plan(task, planner, seed, out):
    join = lambda v: ",".join(str(x) for x in v)  # noqa: E731
    args = [str(RMPLAN), "plan", "--robot", str(ROOT / task["urdf"]), f"--start={join(task['start'])}",
            f"--goal-position={join(task['goal_position'])}", f"--goal-orientation={join(task['goal_orientation'])}",
            f"--direction={join(task['direction'])}", "--scene", str(ROOT / task["scene"]), "--planner", planner,
            "--seed", str(seed), "--sample-rate", "1000", "--out", str(out)]
    if task.get("tip"):
        args += ["--tip", task["tip"]]
    if task.get("collision"):
        args += ["--collision", str(ROOT / task["collision"])]
    run = subprocess.run(args, capture_output=True, text=True)
    if run.returncode != 0:
        return None, run.stderr.strip()
    return json.loads(Path(out).read_text()), ""


def fine_check(checker, lower, upper, samples):
    """The first contact or limit violation along the samples at RESOLUTION, and how many states were checked."""
    checked = 0
    for a, b in zip(samples[:-1], samples[1:]):
        pieces = max(1, int(np.ceil(np.max(np.abs(b - a)) / RESOLUTION)))
        for k in range(pieces + 1):
            q = a + (b - a) * (k / pieces)
            checked += 1
            if np.any(q < lower - 1e-9) or np.any(q > upper + 1e-9):
                return f"outside the joint limits at {q.round(4).tolist()}", checked
            contact = checker.contact(q)
            if contact is not None:
                return f"touches {contact}", checked
    return None, checked


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--cell", default="", help="only the problems whose name contains this")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    tasks = [t for t in json.loads((ROOT / "robots/cells/tasks.json").read_text())["tasks"] if args.cell in t["name"]]
    checkers = {}
    worst = {"goal_m": 0.0, "orientation_rad": 0.0}
    failures, unsolved, states, plans = [], [], 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        for task in tasks:
            key = (task["urdf"], task.get("tip"), task["scene"], task.get("collision"))
            if key not in checkers:
                robot = rmplan.Robot.from_urdf(ROOT / task["urdf"], tip=task.get("tip"))
                space = joint_space(robot)
                si = ob.SpaceInformation(space)
                collision = ROOT / task["collision"] if task.get("collision") else None
                checker = SceneValidityChecker(si, robot, scene=ROOT / task["scene"], collision=collision)
                lower, upper = (np.array(b) for b in rmplan._rmplan.joint_space_bounds(robot))
                # The space and its information live as long as the checker that reads states through them.
                checkers[key] = (checker, space, si, lower, upper)
            checker, _, _, lower, upper = checkers[key]
            for planner in ["rrtstar", "rrtstar-rm"]:
                result, error = plan(task, planner, args.seed, Path(tmp) / "plan.json")
                if result is None:
                    unsolved.append((task["name"], planner, error))
                    continue
                plans += 1
                samples = np.array(result["controller"]["positions"])
                problem, checked = fine_check(checker, lower, upper, samples)
                states += checked
                if problem:
                    failures.append((task["name"], planner, problem))
                worst["goal_m"] = max(worst["goal_m"], result["goal_error_m"])
                worst["orientation_rad"] = max(worst["orientation_rad"], result.get("goal_orientation_error_rad") or 0)
                print(f"{task['name']:22s} {planner:10s} {checked:7d} states  {problem or 'clear'}", flush=True)
    print(f"\n{plans} plans, {states} states checked at {RESOLUTION} rad; {len(failures)} with a contact or a limit "
          f"violation, {len(unsolved)} unsolved; worst goal error {worst['goal_m'] * 1000:.3f} mm, "
          f"{worst['orientation_rad']:.4f} rad")
    for f in failures + unsolved:
        print(" ", *f)


if __name__ == "__main__":
    main()
