#!/usr/bin/env bash
# Build and run the C++ integration tests (tests/cpp/): standalone programs that include only
# include/rmplan/*.hpp and OMPL, built with CMake against rmplan's CMake package (cmake/) and run by ctest;
# then one of them again, built from the pkg-config file (pkgconfig/rmplan.pc).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
root="$(pwd)"
# The archive without the command line's crates (clap, indicatif, plotters), as the Python module builds the core.
cargo build --release --locked --lib --no-default-features
cmake -S tests/cpp -B target/cpp -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$root" >/dev/null
cmake --build target/cpp -j "$(nproc)"
ctest --test-dir target/cpp --output-on-failure

export PKG_CONFIG_PATH="$root/pkgconfig"
# shellcheck disable=SC2046  # pkg-config's flags are meant to be split
g++ $(pkg-config --cflags rmplan) -O2 -DRMPLAN_ROOT="\"$root\"" tests/cpp/plugin_checks.cpp \
  $(pkg-config --libs rmplan) -o target/cpp/plugin_checks_pkg_config
target/cpp/plugin_checks_pkg_config >/dev/null
echo "cpp: plugin_checks built with pkg-config ... ok"
