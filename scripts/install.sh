#!/usr/bin/env bash
# Install what rmplan needs on Debian 12 (as root): the C/C++ toolchain, OMPL 1.5 and FCL from Debian, three.js for
# the animated view and Chromium for its test.
# Rust (>= 1.95, with cargo) must already be on PATH: Debian's rustc is too old and rustup's servers may not be
# reachable, so this script checks for it rather than installing it.
set -euo pipefail

# python3-venv: the Python package's tests run in a virtual environment (scripts/python_tests.sh).
# libjs-three: three.js, which the build bundles into `rmplan view`'s HTML; chromium: its test renders that headless.
packages=(build-essential pkg-config cmake libompl-dev libfcl-dev libeigen3-dev fonts-dejavu-core python3 python3-venv
          libjs-three chromium)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "install.sh: cargo not found: install Rust >= 1.95 (rustup) and re-run" >&2
  exit 1
fi
cargo build --release --locked --quiet
