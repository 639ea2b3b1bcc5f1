#!/usr/bin/env python3
"""Reference fixtures for rmplan, computed with Pinocchio.

Writes ``tests/fixtures/pinocchio_ur5.json`` and ``tests/fixtures/pinocchio_panda.json``
(paths relative to the repository root, independent of the working directory).

Every quantity is computed by Pinocchio (``pip install pin``, checked with 4.1.0); the
script is deterministic (fixed numpy seed per robot), so re-running it reproduces the
files bit for bit on the same Pinocchio / numpy build.

Definitions (all in the base frame of the robot, i.e. Pinocchio's world frame):

* ``M(q)``          joint-space mass matrix, ``pin.crba``, symmetrised.
* ``J(q)``          6 x n frame Jacobian, ``pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)``;
                    rows 0-2 are linear, rows 3-5 angular velocity.
* ``Lv_inv(q)``     ``Jv M^-1 Jv^T`` with ``Jv`` the linear rows of ``J`` at the point.
* ``rm(q, u)``      reflected mass along the unit direction ``u``: ``1 / (u^T Lv_inv u)``.
* ``grad_fd``       central finite difference of ``rm`` with respect to each ``q_k``, step
                    ``FD_STEP``; everything (kinematics, M, J) is recomputed at ``q +- h e_k``.
* ``rm_worst``      ``max_{|u|=1} rm(q, u) = 1 / lambda_min(Lv_inv)`` and the corresponding unit
                    eigenvector, sign-normalised so its largest-magnitude component is positive.
* ``link_points``   ``rm`` at a point fixed to a link (coordinates in the URDF link's own frame),
                    evaluated along the sample's random direction. The point is added to the
                    model as an OP_FRAME on the link's parent joint.

Sampling: the first sample of each file is a fixed, hand-checkable configuration; the rest
are random (UR5: uniform in [-pi, pi] per joint; Panda: uniform within its joint limits).
A random configuration is rejected when ``lambda_min(Lv_inv)`` < ``MIN_EIG`` at the tip or at
either link point (close to a singularity) or when ``cond(M)`` > ``MAX_COND``.

The Panda's two finger joints are locked at 0 with ``pin.buildReducedModel``, so the model
has 7 DoF and the finger masses are lumped into the hand.

Usage (from anywhere)::

    python3 tests/reference/pinocchio_reference.py
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

REPO_ROOT = Path(__file__).resolve().parents[2]
GENERATOR = "tests/reference/pinocchio_reference.py"

FD_STEP = 1e-6
N_RANDOM = 64          # random samples per robot (plus one hand-checkable sample)
MIN_EIG = 1e-3         # reject if lambda_min(Lv_inv) is below this (near singular)
MAX_COND = 1e8         # reject if cond(M) is above this


@dataclass(frozen=True)
class LinkPoint:
    link: str
    point: tuple[float, float, float]


@dataclass(frozen=True)
class RobotSpec:
    key: str                      # output file is pinocchio_<key>.json
    urdf: str                     # relative to the repository root
    base: str
    tip: str
    locked_joints: tuple[str, ...]
    q_hand: tuple[float, ...]     # hand-checkable first sample
    sampling: str                 # "pi" -> uniform [-pi, pi]; "limits" -> uniform in limits
    link_points: tuple[LinkPoint, LinkPoint]   # (mid-chain link, tip-body link)
    seed: int


ROBOTS = (
    RobotSpec(
        key="ur5",
        urdf="robots/ur5.urdf",
        base="base_link",
        tip="tool0",
        locked_joints=(),
        q_hand=(1.383, -0.933, -1.989, -1.790, 1.571, -0.188),
        sampling="pi",
        link_points=(
            LinkPoint("forearm_link", (-0.2, 0.0, 0.02)),
            LinkPoint("wrist_3_link", (0.0, 0.0, 0.05)),
        ),
        seed=5,
    ),
    RobotSpec(
        key="panda",
        urdf="robots/panda.urdf",
        base="panda_link0",
        tip="panda_hand_tcp",
        locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
        q_hand=(0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
        sampling="limits",
        link_points=(
            LinkPoint("panda_link4", (0.0, 0.05, 0.0)),
            LinkPoint("panda_link7", (0.0, 0.0, 0.1)),
        ),
        seed=7,
    ),
)


# --------------------------------------------------------------------------- model


def point_frame_name(lp: LinkPoint) -> str:
    return f"rmplan_point_{lp.link}"


def load_model(spec: RobotSpec) -> pin.Model:
    """Build the Pinocchio model, lock joints at 0, add one OP_FRAME per link point."""
    full = pin.buildModelFromUrdf(str(REPO_ROOT / spec.urdf))
    if spec.locked_joints:
        lock_ids = [full.getJointId(name) for name in spec.locked_joints]
        assert all(i < full.njoints for i in lock_ids), "unknown joint to lock"
        q_ref = np.zeros(full.nq)   # locked joints at 0 (the other entries are irrelevant)
        model = pin.buildReducedModel(full, lock_ids, q_ref)
    else:
        model = full
    assert model.nq == model.nv, "only 1-DoF revolute/prismatic joints expected"
    for name in (spec.base, spec.tip):
        assert model.existFrame(name), f"frame {name} not in model"
    # The base link is the URDF root, rigidly attached to Pinocchio's world at identity.
    base = model.frames[model.getFrameId(spec.base)]
    assert base.parentJoint == 0 and np.allclose(base.placement.homogeneous, np.eye(4))

    for lp in spec.link_points:
        link = model.frames[model.getFrameId(lp.link, pin.BODY)]
        placement = link.placement * pin.SE3(np.eye(3), np.array(lp.point))
        model.addFrame(
            pin.Frame(point_frame_name(lp), link.parentJoint, model.getFrameId(lp.link),
                      placement, pin.OP_FRAME)
        )
    return model


class Evaluator:
    """All quantities at one configuration, straight from Pinocchio."""

    def __init__(self, model: pin.Model):
        self.model = model
        self.data = model.createData()

    def compute(self, q: np.ndarray) -> None:
        pin.framesForwardKinematics(self.model, self.data, q)
        M = pin.crba(self.model, self.data, q).copy()
        self.M = np.triu(M) + np.triu(M, 1).T   # crba fills the upper triangle only

    def jacobian(self, q: np.ndarray, frame: str) -> np.ndarray:
        fid = self.model.getFrameId(frame)
        return pin.computeFrameJacobian(self.model, self.data, q, fid,
                                        pin.LOCAL_WORLD_ALIGNED).copy()

    def lv_inv(self, q: np.ndarray, frame: str) -> np.ndarray:
        jv = self.jacobian(q, frame)[:3, :]
        a = jv @ np.linalg.solve(self.M, jv.T)
        return 0.5 * (a + a.T)

    def position(self, frame: str) -> np.ndarray:
        return self.data.oMf[self.model.getFrameId(frame)].translation.copy()


def rm_of(lv_inv: np.ndarray, u: np.ndarray) -> float:
    return float(1.0 / (u @ lv_inv @ u))


def rm_at(ev: Evaluator, q: np.ndarray, frame: str, u: np.ndarray) -> float:
    ev.compute(q)
    return rm_of(ev.lv_inv(q, frame), u)


def grad_fd(ev: Evaluator, q: np.ndarray, frame: str, u: np.ndarray) -> list[float]:
    g = []
    for k in range(len(q)):
        dq = np.zeros_like(q)
        dq[k] = FD_STEP
        g.append((rm_at(ev, q + dq, frame, u) - rm_at(ev, q - dq, frame, u)) / (2.0 * FD_STEP))
    return g


def worst_direction(lv_inv: np.ndarray) -> tuple[float, np.ndarray]:
    w, v = np.linalg.eigh(lv_inv)      # ascending eigenvalues
    d = v[:, 0].copy()
    if d[np.argmax(np.abs(d))] < 0.0:
        d = -d
    return float(1.0 / w[0]), d


def to_list(a: np.ndarray) -> list:
    return np.asarray(a, dtype=float).tolist()


# --------------------------------------------------------------------------- sampling


def acceptable(ev: Evaluator, q: np.ndarray, spec: RobotSpec) -> bool:
    ev.compute(q)
    if np.linalg.cond(ev.M) > MAX_COND:
        return False
    frames = [spec.tip] + [point_frame_name(lp) for lp in spec.link_points]
    return all(np.linalg.eigvalsh(ev.lv_inv(q, f))[0] >= MIN_EIG for f in frames)


def random_q(rng: np.random.Generator, model: pin.Model, spec: RobotSpec) -> np.ndarray:
    if spec.sampling == "pi":
        lo = np.maximum(np.full(model.nq, -math.pi), model.lowerPositionLimit)
        hi = np.minimum(np.full(model.nq, math.pi), model.upperPositionLimit)
    else:
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    return rng.uniform(lo, hi)


def random_unit(rng: np.random.Generator) -> np.ndarray:
    while True:
        v = rng.standard_normal(3)
        n = np.linalg.norm(v)
        if n > 1e-3:
            return v / n


def make_sample(ev: Evaluator, spec: RobotSpec, q: np.ndarray, u_rand: np.ndarray) -> dict:
    ev.compute(q)
    M = ev.M.copy()
    J = ev.jacobian(q, spec.tip)
    tip = ev.position(spec.tip)
    lvi = ev.lv_inv(q, spec.tip)
    point_lvi = [ev.lv_inv(q, point_frame_name(lp)) for lp in spec.link_points]

    rm_entries = []
    for u in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]),
              np.array([0.0, 0.0, 1.0]), u_rand):
        rm_entries.append({"u": to_list(u), "rm": rm_of(lvi, u),
                           "grad_fd": grad_fd(ev, q, spec.tip, u)})
    worst_rm, worst_dir = worst_direction(lvi)
    link_points = [
        {"link": lp.link, "point": list(lp.point), "u": to_list(u_rand), "rm": rm_of(a, u_rand)}
        for lp, a in zip(spec.link_points, point_lvi)
    ]
    return {
        "q": to_list(q),
        "mass_matrix": to_list(M),
        "jacobian": to_list(J),
        "tip_position": to_list(tip),
        "rm": rm_entries,
        "rm_worst": {"rm": worst_rm, "direction": to_list(worst_dir)},
        "link_points": link_points,
    }


def generate(spec: RobotSpec) -> dict:
    model = load_model(spec)
    ev = Evaluator(model)
    rng = np.random.default_rng(spec.seed)

    q_hand = np.array(spec.q_hand, dtype=float)
    assert q_hand.shape == (model.nq,)
    assert acceptable(ev, q_hand, spec), "hand-checkable configuration is ill conditioned"
    samples = [make_sample(ev, spec, q_hand, random_unit(rng))]

    rejected = 0
    while len(samples) < N_RANDOM + 1:
        q = random_q(rng, model, spec)
        u = random_unit(rng)           # drawn for every candidate: keeps the stream simple
        if not acceptable(ev, q, spec):
            rejected += 1
            continue
        samples.append(make_sample(ev, spec, q, u))
    print(f"{spec.key}: {len(samples)} samples, {rejected} random configurations rejected")

    return {
        "generator": GENERATOR,
        "pinocchio_version": pin.__version__,
        "urdf": spec.urdf,
        "base": spec.base,
        "tip": spec.tip,
        "joint_names": list(model.names)[1:],   # model joints are in chain order base -> tip
        "fd_step": FD_STEP,
        "samples": samples,
    }


# --------------------------------------------------------------------------- checks


def self_check(spec: RobotSpec, fixture: dict) -> None:
    """Consistency checks on the written numbers (independent of the generation path)."""
    n = len(fixture["joint_names"])
    for s in fixture["samples"]:
        M = np.array(s["mass_matrix"])
        J = np.array(s["jacobian"])
        assert M.shape == (n, n) and J.shape == (6, n)
        assert np.array_equal(M, M.T), "M not symmetric"
        assert np.linalg.eigvalsh(M)[0] > 0.0, "M not positive definite"
        lvi = J[:3] @ np.linalg.solve(M, J[:3].T)
        for e in s["rm"]:
            u = np.array(e["u"])
            assert abs(np.linalg.norm(u) - 1.0) < 1e-12
            assert math.isclose(rm_of(lvi, u), e["rm"], rel_tol=1e-9)
            assert math.isclose(rm_of(lvi, -u), e["rm"], rel_tol=1e-12), "rm(u) != rm(-u)"
        # 1/rm_worst is the minimum of u^T Lv_inv u over unit u: no sampled direction beats it.
        w = s["rm_worst"]
        assert all(e["rm"] <= w["rm"] * (1 + 1e-9) for e in s["rm"])
        d = np.array(w["direction"])
        assert math.isclose(rm_of(lvi, d), w["rm"], rel_tol=1e-9)
    if spec.key == "ur5":
        tip = np.array(fixture["samples"][0]["tip_position"])
        assert np.allclose(tip, [0.149, 0.200, 0.434], atol=1.5e-3), tip
    print(f"{spec.key}: self-check passed")


def main() -> None:
    out_dir = REPO_ROOT / "tests" / "fixtures"
    out_dir.mkdir(parents=True, exist_ok=True)
    for spec in ROBOTS:
        fixture = generate(spec)
        self_check(spec, fixture)
        path = out_dir / f"pinocchio_{spec.key}.json"
        with open(path, "w") as f:
            json.dump(fixture, f, indent=1)
            f.write("\n")
        print(f"wrote {path.relative_to(REPO_ROOT)}")


if __name__ == "__main__":
    main()
