#!/usr/bin/env python3
"""Time-optimal reference durations for rmplan's timing, computed with TOPP-RA.

Writes ``tests/fixtures/toppra_timing.json``: joint paths taken from rmplan plans, each with its
joint limits and the duration TOPP-RA (PyPI ``toppra``, checked with 0.6.10) finds for the same
curve under the same limits, rest to rest. The Rust test
``planning::post::time_optimal::tests::durations_match_toppra`` reads it, so the tests need no Python.

The curve is the one rmplan times: the path's nodes with consecutive duplicates (closer than 1e-9)
dropped, a natural cubic spline through them in the chord-length parameter (``scipy``'s
``CubicSpline(..., bc_type="natural")``, which ``toppra.SplineInterpolator`` wraps). Two curves
per plan: the planner's path (``path_nodes``) and the 48 output waypoints (``positions``; the
speed-limited timing and the refinement re-time a spline through those).

Limits: the URDF's joint speed limits and accelerations of twice that per second (rmplan's rule
when none are given). TOPP-RA runs on 4001 grid points with its default (interpolation)
discretisation; the 1 ms check of its own trajectory is recorded too (it keeps the constraints at
the grid points only, so it may exceed them slightly between them).

Usage::

    python3 tests/reference/toppra_reference.py PLAN.json [PLAN.json ...]

The committed fixture was made from plans written by (rmplan at the commit that added this file,
``--out DIR/NAME.json``; ``S`` the paper's start ``1.383,-0.933,-1.989,-1.790,1.571,-0.188``)::

    paper_*     plan --robot robots/ur5.urdf --start S --goal-position 0.55,0.0,0.234 --direction 1,0,0
                     --scene robots/ur5_paper_scene.json with each planner (rrtstar and rrtstar-rm
                     --iterations 1500, hybrid --iterations 400, seeds 1-3; --refine, --maximize)
    c11c12_*    plan --robot robots/ur5.urdf --scene robots/ur5_paper_scene.json --from C11 --to C12
                     --direction 1,0,0 --planner P (the same budgets)
    c2c8_*      the same --from C2 --to C8 --direction 0,0,1
    c6c13_*     the same --from C6 --to C13 --direction 1,0,0
    panda_*     plan --robot robots/panda_collision.urdf --scene robots/panda_scene.json
                     --tip panda_hand_tcp --from C10 --to C14 --direction 0,1,0 --iterations 1000
    set_ur5_*, panda_set_*
                the held-out task set of ``rmplan bench --tasks set`` (src/planning/task.rs), rrtstar-rm
                     --iterations 600 --seed 1, with and without --refine
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
OUT = os.path.join(ROOT, "tests", "fixtures", "toppra_timing.json")
GRIDPOINTS = 4001
DUPLICATE_TOL = 1e-9
CHECK_STEP = 1e-3


def velocity_limits(urdf: str, joints: list[str]) -> list[float]:
    tree = ET.parse(urdf)
    found = {}
    for joint in tree.getroot().iter("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("velocity") is not None:
            found[joint.get("name")] = float(limit.get("velocity"))
    return [found.get(name, 1.0) if found.get(name, 0.0) > 0.0 else 1.0 for name in joints]


def dedup(nodes: np.ndarray) -> np.ndarray:
    kept = [nodes[0]]
    for q in nodes[1:]:
        if np.linalg.norm(q - kept[-1]) > DUPLICATE_TOL:
            kept.append(q)
    if len(kept) > 1 and not np.array_equal(kept[-1], nodes[-1]):
        kept[-1] = nodes[-1]
    return np.array(kept)


def reference(nodes: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> dict:
    nodes = dedup(nodes)
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(nodes, axis=0), axis=1))])
    path = ta.SplineInterpolator(ss, nodes, bc_type="natural")
    vel = constraint.JointVelocityConstraint(np.stack([-vmax, vmax], axis=1))
    acc = constraint.JointAccelerationConstraint(np.stack([-amax, amax], axis=1))
    instance = algo.TOPPRA([vel, acc], path, gridpoints=np.linspace(0.0, ss[-1], GRIDPOINTS),
                           parametrizer="ParametrizeConstAccel")
    trajectory = instance.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise RuntimeError("TOPP-RA found no parameterisation")
    t = np.arange(0.0, trajectory.duration, CHECK_STEP)
    v_ratio = np.max(np.abs(trajectory(t, 1)) / vmax)
    a_ratio = np.max(np.abs(trajectory(t, 2)) / amax)
    return {
        "nodes": nodes.tolist(),
        "max_velocity": vmax.tolist(),
        "max_acceleration": amax.tolist(),
        "toppra_duration_s": float(trajectory.duration),
        "toppra_max_velocity_ratio": float(v_ratio),
        "toppra_max_acceleration_ratio": float(a_ratio),
    }


def main(plans: list[str]) -> None:
    cases = []
    for name in plans:
        with open(name) as f:
            plan = json.load(f)
        label = os.path.splitext(os.path.basename(name))[0]
        urdf = "robots/panda_collision.urdf" if label.startswith("panda") else "robots/ur5.urdf"
        vmax = np.array(velocity_limits(os.path.join(ROOT, urdf), plan["joint_names"]))
        amax = 2.0 * vmax
        for key, curve in (("path_nodes", "path"), ("positions", "waypoints")):
            case = reference(np.array(plan[key], dtype=float), vmax, amax)
            case["name"] = f"{label}/{curve}"
            cases.append(case)
            print(f"{case['name']}: {len(case['nodes'])} nodes, {case['toppra_duration_s']:.4f} s "
                  f"(its own 1 ms check: v {case['toppra_max_velocity_ratio']:.4f}, "
                  f"a {case['toppra_max_acceleration_ratio']:.4f})")
    # One case a line: small, and diffs stay readable.
    with open(OUT, "w") as f:
        f.write('{"toppra_version": %s, "gridpoints": %d, "cases": [\n'
                % (json.dumps(importlib.metadata.version("toppra")), GRIDPOINTS))
        f.write(",\n".join(json.dumps(case) for case in cases))
        f.write("\n]}\n")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: toppra_reference.py PLAN.json [PLAN.json ...]")
    main(sys.argv[1:])
