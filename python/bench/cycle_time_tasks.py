"""The cycle-time objective on the two other cube tasks of issue 20 (C11 -> C12 and C2 -> C8, paper scene, 3 kg
payload, RM along x): rrtstar, rrtstar-rm with --objective cycle-time without and with --refine, and clik-rm with
the objective and --refine, for the face, the lower legs and the hands, seeds 1-5 (clik-rm has no seed: once).
Through the command line (`cargo build --release` first); prints the mean ISO-limited durations as a Markdown
table, with rrtstar's binding share. ~4 minutes on 2 cores.

    python python/bench/cycle_time_tasks.py [--seeds N]
"""

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RMPLAN = ROOT / "target" / "release" / "rmplan"
TASKS = [("C11", "C12"), ("C2", "C8")]
REGIONS = ["face", "lower legs", "hands"]
VARIANTS = {
    "rrtstar": ["--planner", "rrtstar"],
    "cycle-time": ["--objective", "cycle-time"],
    "cycle-time + refine": ["--objective", "cycle-time", "--refine"],
    "clik-rm cycle-time + refine": ["--planner", "clik-rm", "--objective", "cycle-time", "--refine"],
}


def plan(start, goal, region, extra, seed, out):
    args = [str(RMPLAN), "plan", "--robot", str(ROOT / "robots/ur5.urdf"), "--from", start, "--to", goal,
            "--direction", "1,0,0", "--scene", str(ROOT / "robots/ur5_paper_scene.json"), "--payload", "3",
            "--region", region, *extra, "--out", str(out)]
    if "clik-rm" not in extra:
        args += ["--seed", str(seed)]
    subprocess.run(args, check=True, capture_output=True)
    p = json.loads(out.read_text())
    return p["duration_s"], p["iso15066"]["binding_share"]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=5)
    seeds = parser.parse_args().seeds
    mean = lambda v: sum(v) / len(v)
    print("| task, region | binds (rrtstar) | " + " | ".join(VARIANTS) + " |")
    print("|---|---|" + "---|" * len(VARIANTS))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "plan.json"
        for start, goal in TASKS:
            for region in REGIONS:
                cells, base, binds = [], None, None
                for name, extra in VARIANTS.items():
                    runs = [plan(start, goal, region, extra, s, out) for s in
                            (range(1, seeds + 1) if "clik-rm" not in extra else [0])]
                    duration = mean([d for d, _ in runs])
                    if base is None:
                        base, binds = duration, mean([b for _, b in runs])
                        cells.append(f"{duration:.3f} s")
                    else:
                        cells.append(f"{duration:.3f} s ({100 * (duration / base - 1):+.1f}%)")
                print(f"| {start} -> {goal}, {region} | {100 * binds:.0f}% | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
