#!/usr/bin/env python3
"""Reference fixture for rmplan's payloads, computed with Pinocchio.

Writes ``tests/fixtures/pinocchio_ur5_payload.json``: for each payload (mass, centre of mass and rotational
inertia about it, all in the tip link ``tool0``'s frame), Pinocchio's model of the shipped UR5 with the payload
appended to the tip's joint as a body placed at the tip frame (``Model.appendBodyToJoint``), and per random
configuration the mass matrix, and the RM at the tip along x, y, z and a random direction with its
finite-difference gradient (definitions as in ``pinocchio_reference.py``, whose helpers this script uses).

Deterministic (fixed numpy seed). Usage (from anywhere, with ``pip install pin``)::

    python3 tests/reference/pinocchio_payload.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pinocchio_reference as ref  # noqa: E402

PAYLOADS = [
    {"mass": 1.0, "com": [0.0, 0.0, 0.05], "inertia": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]},
    {"mass": 3.0, "com": [0.01, -0.02, 0.08], "inertia": [0.012, 0.010, 0.006, 0.001, -0.0005, 0.0008]},
]
SAMPLES = 12


def with_payload(model: pin.Model, tip: str, payload: dict) -> pin.Model:
    model = pin.Model(model)
    frame = model.frames[model.getFrameId(tip)]
    xx, yy, zz, xy, xz, yz = payload["inertia"]
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    body = pin.Inertia(payload["mass"], np.array(payload["com"]), inertia)
    model.appendBodyToJoint(frame.parentJoint, body, frame.placement)
    return model


def main() -> None:
    spec = ref.ROBOTS[0]
    assert spec.key == "ur5"
    base_model = ref.load_model(spec)
    rng = np.random.default_rng(20261214)
    out = {"generator": "tests/reference/pinocchio_payload.py", "pinocchio_version": pin.__version__,
           "urdf": spec.urdf, "base": spec.base, "tip": spec.tip, "cases": []}
    for payload in PAYLOADS:
        model = with_payload(base_model, spec.tip, payload)
        ev = ref.Evaluator(model)
        samples = []
        while len(samples) < SAMPLES:
            q = ref.random_q(rng, model, spec)
            if not ref.acceptable(ev, q, spec):
                continue
            ev.compute(q)
            lvi = ev.lv_inv(q, spec.tip)
            rms = []
            for u in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                      ref.random_unit(rng)):
                rms.append({"u": ref.to_list(u), "rm": ref.rm_of(lvi, u),
                            "grad_fd": ref.grad_fd(ev, q, spec.tip, u)})
            ev.compute(q)
            samples.append({"q": ref.to_list(q), "M": ref.to_list(ev.M), "rm": rms})
        out["cases"].append({"payload": payload, "samples": samples})
    path = ref.REPO_ROOT / "tests" / "fixtures" / "pinocchio_ur5_payload.json"
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
