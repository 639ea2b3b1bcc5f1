#!/usr/bin/env bash
# The whole test suite: Rust unit and integration tests (fixtures are committed, so no Python is needed), then
# the C++ integration tests against the built static library, then the Python package's tests (pytest, in a
# virtual environment that scripts/python_tests.sh makes).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo build --release --locked
cargo test --release --locked --all-targets  # --all-targets: the benchmarks run once, in test mode
bash scripts/cpp_tests.sh
bash scripts/python_tests.sh
