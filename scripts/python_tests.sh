#!/usr/bin/env bash
# The Python package's tests (python/tests/, pytest) in a virtual environment of their own (target/pyenv, made
# here): maturin, pytest, numpy and PyPI ompl 2.0.1, then the package built from source with `pip install
# ./python`. The package is a member of the core's workspace and shares its target directory; the core names the
# features pyo3 and numpy turn on, so this build compiles only the core crate (without its `cli` feature, as the
# C++ archive of scripts/cpp_tests.sh), pyo3 and the package, and reuses every other compiled crate.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
root="$(pwd)"
venv="$root/target/pyenv"
[ -x "$venv/bin/python" ] || "${PYTHON:-python3}" -m venv "$venv"
export PATH="$venv/bin:$PATH"  # maturin, for the build without isolation
"$venv/bin/pip" install --quiet --disable-pip-version-check "maturin>=1.16,<2" pytest numpy "ompl==2.0.1"
CARGO_TARGET_DIR="$root/target" "$venv/bin/pip" install --quiet --disable-pip-version-check \
  --no-build-isolation --force-reinstall --no-deps ./python
[ -x target/release/rmplan ] || cargo build --release --locked  # the tests compare with the command line
"$venv/bin/python" -m pytest -q python/tests
