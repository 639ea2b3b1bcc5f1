#!/usr/bin/env bash
# Build the Pinocchio baseline timing program against the PyPI `pin` wheel (cmeel prefix).
#
#   benches/pinocchio/build.sh          -> target/pinocchio_rm   (relative to the repo root)
#
# Needs: python3 with `pin` installed (provides Pinocchio, Boost and urdfdom in the cmeel
# prefix), Eigen 3 headers (Debian libeigen3-dev) and the urdf_model headers that the prefix
# lacks (Debian liburdfdom-headers-dev). Override the compiler with CXX=...
# Deliberately no -march=native, so the numbers compare with a portable rmplan build.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
CXX="${CXX:-g++}"

# `python3 -m cmeel cmake` prints the prefix(es) cmeel adds to CMAKE_PREFIX_PATH.
PREFIX="$(python3 -m cmeel cmake 2>/dev/null | tr ':' '\n' | head -n1 || true)"
if [ ! -d "${PREFIX}/include/pinocchio" ]; then
  PREFIX="$(python3 -c 'import site; print(site.getsitepackages()[0])')/cmeel.prefix"
fi
if [ ! -d "${PREFIX}/include/pinocchio" ]; then
  echo "build.sh: cannot find the cmeel prefix with Pinocchio headers (pip install pin)" >&2
  exit 1
fi
for lib in pinocchio_default pinocchio_parsers; do
  [ -e "${PREFIX}/lib/lib${lib}.so" ] || { echo "build.sh: missing lib${lib}.so in ${PREFIX}/lib" >&2; exit 1; }
done

EIGEN_INC="${EIGEN_INC:-/usr/include/eigen3}"
[ -e "${EIGEN_INC}/Eigen/Core" ] || { echo "build.sh: Eigen headers not found at ${EIGEN_INC}" >&2; exit 1; }

mkdir -p "${ROOT}/target"
set -x
# The cmeel include dir comes first so its Boost (the one the libraries were built with)
# wins over any system Boost; Eigen and urdf_model come from the system.
"${CXX}" -O3 -DNDEBUG -std=c++17 \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION -DPINOCCHIO_WITH_URDFDOM \
  -I"${PREFIX}/include" -isystem "${EIGEN_INC}" \
  "${ROOT}/benches/pinocchio/pinocchio_rm.cpp" \
  -o "${ROOT}/target/pinocchio_rm" \
  -L"${PREFIX}/lib" -Wl,-rpath,"${PREFIX}/lib" \
  -lpinocchio_parsers -lpinocchio_default
