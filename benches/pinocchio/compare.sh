#!/usr/bin/env bash
# Side-by-side: Pinocchio's C++ (J + M + Cholesky solve → RM) against rmplan's RM value and RM + gradient, on the
# same configurations (the Pinocchio fixture ones) in the same run. Prints a table of ns per configuration and
# the ratios that BENCHMARKS.md records.
#
#   benches/pinocchio/compare.sh
#
# Needs what benches/pinocchio/build.sh needs (python3 with `pin`, Eigen, urdf headers).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
[ -x target/pinocchio_rm ] || benches/pinocchio/build.sh >/dev/null 2>&1
mkdir -p target/compare

for robot in ur5 panda; do
  python3 - "$robot" <<'PY'
import json, sys
robot = sys.argv[1]
fixture = json.load(open(f"tests/fixtures/pinocchio_{robot}.json"))
with open(f"target/compare/configs_{robot}.txt", "w") as out:
    for s in fixture["samples"]:
        out.write(" ".join(repr(v) for v in s["q"]) + "\n")
PY
done
target/pinocchio_rm robots/ur5.urdf tool0 target/compare/configs_ur5.txt > target/compare/pinocchio_ur5.json
target/pinocchio_rm robots/panda.urdf panda_hand_tcp target/compare/configs_panda.txt \
  panda_finger_joint1 panda_finger_joint2 > target/compare/pinocchio_panda.json
cargo bench --bench rm_core -- --warm-up-time 2 --measurement-time 8 "rm_core/" >/dev/null 2>&1

python3 - <<'PY'
import json
print(f"{'robot':<6} {'pinocchio J+M+chol ns':>22} {'rmplan rm ns':>13} {'ratio':>6} {'rmplan rm+grad ns':>18} {'ratio':>6}")
for robot in ["ur5", "panda"]:
    pin = json.load(open(f"target/compare/pinocchio_{robot}.json"))
    configs = pin["n_configs"]
    def ns(name):
        est = json.load(open(f"target/criterion/rm_core_{robot}/{name}/new/estimates.json"))
        return est["median"]["point_estimate"] / configs
    value, grad = ns("value"), ns("value_and_gradient")
    base = pin["ns_jm_chol"]
    print(f"{robot:<6} {base:>22.1f} {value:>13.1f} {value / base:>6.2f} {grad:>18.1f} {grad / base:>6.2f}")
PY
