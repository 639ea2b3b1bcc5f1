"""Diffusion planners in scenes they were not trained for (issue 21): the paper scene plus one unseen post (a
cylinder, r = 4 cm, 30 cm tall, upright) standing on the straight tip path of a cube task, at 5 places along it,
for 6 cube tasks (RM along x, seed 1, defaults). Plans each with rrtstar-rm, dm-rm without and with the obstacle
guidance, and hybrid, through the command line (`cargo build --release` first), and prints a Markdown table and
the counts the issue's targets ask for.

    python python/bench/obstacle_guidance.py [--out DIR] [--collision-guidance L3]
"""

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RMPLAN = ROOT / "target" / "release" / "rmplan"
CUBE_CENTRE = (0.40, 0.10, 0.30)
HALF = 0.15
OFFSETS = {
    "C1": (-1, -1, -1), "C2": (1, -1, -1), "C3": (1, 1, -1), "C4": (-1, 1, -1), "C5": (-1, -1, 1),
    "C6": (1, -1, 1), "C7": (1, 1, 1), "C8": (-1, 1, 1), "C9": (0, 0, -1), "C10": (-1, 0, 0),
    "C11": (0, -1, 0), "C12": (0, 1, 0), "C13": (0, 0, 1), "C14": (1, 0, 0),
}
TASKS = [("C10", "C14"), ("C11", "C12"), ("C1", "C7"), ("C4", "C6"), ("C2", "C8"), ("C5", "C3")]
FRACTIONS = [0.3, 0.4, 0.5, 0.6, 0.7]


def point(name):
    return [c + HALF * o for c, o in zip(CUBE_CENTRE, OFFSETS[name])]


def plan(scene, start, goal, planner, extra, out):
    args = [str(RMPLAN), "plan", "--robot", str(ROOT / "robots" / "ur5.urdf"), "--from", start, "--to", goal,
            "--direction", "1,0,0", "--scene", str(scene), "--planner", planner, "--out", str(out), *extra]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        return None, done.stderr.strip().splitlines()[-1] if done.stderr else "failed"
    return json.loads(Path(out).read_text()), ""


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    parser.add_argument("--collision-guidance", default=None, help="λ3 for the guided runs (default: rmplan's)")
    parser.add_argument("--only", default=None, help="plan only this variant (e.g. dm-rm)")
    args = parser.parse_args()
    paper = json.loads((ROOT / "robots" / "ur5_paper_scene.json").read_text())
    guided = [] if args.collision_guidance is None else ["--collision-guidance", args.collision_guidance]
    variants = [("rrtstar-rm", "rrtstar-rm", []), ("dm-rm unguided", "dm-rm", ["--collision-guidance", "0"]),
                ("dm-rm", "dm-rm", guided), ("hybrid", "hybrid", guided)]
    if args.only:
        variants = [v for v in variants if v[0] == args.only]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for start, goal in TASKS:
            a, b = point(start), point(goal)
            for f in FRACTIONS:
                centre = [a[k] + f * (b[k] - a[k]) for k in range(3)]
                scene = dict(paper)
                scene["objects"] = paper["objects"] + [
                    {"name": "post", "shape": "cylinder", "radius": 0.04, "length": 0.3, "position": centre}]
                scene_file = Path(tmp) / "scene.json"
                scene_file.write_text(json.dumps(scene))
                row = {"task": f"{start} → {goal}", "fraction": f}
                for label, planner, extra in variants:
                    result, error = plan(scene_file, start, goal, planner, extra, Path(tmp) / "plan.json")
                    row[label] = None if result is None else result["cumulative_rm"]
                    if result is None:
                        row[label + " error"] = error
                rows.append(row)
                print(row, flush=True)
    names = [v[0] for v in variants]
    print("| task | post at | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for r in rows:
        cells = ["–" if r[n] is None else f"{r[n]:.2f}" for n in names]
        print(f"| {r['task']} | {r['fraction']:.1f} | " + " | ".join(cells) + " |")
    if args.only:
        print(f"{args.only}: valid on {sum(r[args.only] is not None for r in rows)} of {len(rows)}")
        return
    solved = [r for r in rows if r["rrtstar-rm"] is not None]
    count = lambda name: sum(r[name] is not None for r in solved)  # noqa: E731
    print(f"\nrrtstar-rm solved {len(solved)} of {len(rows)}; of those: "
          + ", ".join(f"{n} valid on {count(n)}" for n in names[1:]))
    both = [r for r in solved if r["hybrid"] is not None]
    print(f"hybrid's cumulative RM <= rrtstar-rm's on {sum(r['hybrid'] <= r['rrtstar-rm'] for r in both)} of {len(both)}")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
