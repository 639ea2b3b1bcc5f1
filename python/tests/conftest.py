"""Shared fixtures: the repository's robots and the command line built by `cargo build --release`."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import rmplan

ROOT = Path(__file__).resolve().parents[2]
UR5 = ROOT / "robots" / "ur5.urdf"
PAPER_SCENE = ROOT / "robots" / "ur5_paper_scene.json"
PAPER_START = np.array([1.383, -0.933, -1.989, -1.790, 1.571, -0.188])
PAPER_GOAL = np.array([0.55, 0.0, 0.234])
CLI = Path(os.environ.get("RMPLAN_CLI", ROOT / "target" / "release" / "rmplan"))


@pytest.fixture(scope="session")
def ur5() -> rmplan.Robot:
    return rmplan.Robot.from_urdf(UR5)


@pytest.fixture(scope="session")
def pinocchio_ur5() -> dict:
    return json.loads((ROOT / "tests" / "fixtures" / "pinocchio_ur5.json").read_text())


def cli(*args: str) -> str:
    """Run the command line (`cargo build --release` makes it) and return its stdout."""
    assert CLI.exists(), f"{CLI} is missing: run `cargo build --release` first (scripts/test.sh does)"
    done = subprocess.run([str(CLI), *args], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout


def numbers(q) -> str:
    return ",".join(repr(float(v)) for v in q)
