#!/usr/bin/env bash
# The whole test suite: Rust unit and integration tests (fixtures are committed, so no Python is needed).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo test --release --locked
