"""How well RM integrated on pieces of a motion matches the exact integral (the objective's `rm_resolution`).

For 200 random straight UR5 motions of each length (0.5, 1, 2, 4 rad, random directions from random
configurations within +-pi), the trapezoidal integral of the normalised RM term on pieces of 0.1-0.5 rad and on the
two ends alone, against 800 pieces; errors relative to the exact integral plus the distance weight 0.2 (the cost
density). Prints the median and 95th percentile per length and piece size.

Run: ``python python/bench/rm_integral_accuracy.py`` (needs the rmplan package and numpy).
"""

from pathlib import Path

import numpy as np

import rmplan

ROOT = Path(__file__).resolve().parents[2]
robot = rmplan.Robot.from_urdf(ROOT / "robots" / "ur5.urdf")
rng = np.random.default_rng(1)
lo, hi = np.full(6, -np.pi), np.full(6, np.pi)
OFFSET, SCALE = 0.44, 0.58  # the UR5's RM normalisation along x (1st percentile, median - 1st percentile)
PIECES = [0.1, 0.2, 0.3, 0.5]


def r(q):
    return np.maximum(robot.reflected_mass(q, [1, 0, 0]) - OFFSET, 0) / SCALE


for length in [0.5, 1.0, 2.0, 4.0]:
    errors = {h: [] for h in PIECES + ["ends"]}
    for _ in range(200):
        a = rng.uniform(lo, hi)
        d = rng.normal(size=6)
        b = a + length * d / np.linalg.norm(d)
        s = np.linspace(0, 1, 801)
        exact = np.trapezoid(r(a + s[:, None] * (b - a)), s)
        for h in PIECES:
            n = max(1, int(np.ceil(length / h)))
            s2 = np.linspace(0, 1, n + 1)
            errors[h].append(abs(np.trapezoid(r(a + s2[:, None] * (b - a)), s2) - exact) / (exact + 0.2))
        ends = 0.5 * (r(a[None])[0] + r(b[None])[0])
        errors["ends"].append(abs(ends - exact) / (exact + 0.2))
    summary = {h: (round(float(np.median(v)), 4), round(float(np.percentile(v, 95)), 4)) for h, v in errors.items()}
    print(f"{length} rad: (median, 95th percentile) by piece size {summary}")
