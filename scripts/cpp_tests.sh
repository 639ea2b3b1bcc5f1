#!/usr/bin/env bash
# Build and run the C++ integration tests (tests/cpp/*.cpp): standalone programs that include only
# include/rmplan/*.hpp and OMPL and link the built library target/release/librmplan.a.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
root="$(pwd)"
[ -f target/release/librmplan.a ] || cargo build --release --locked --lib
mkdir -p target/cpp
passed=0
failed=0
for src in tests/cpp/*.cpp; do
  name="$(basename "$src" .cpp)"
  g++ -std=c++17 -O2 -Iinclude -I/usr/include/ompl-1.5 -I/usr/include/eigen3 -DRMPLAN_ROOT="\"$root\"" \
    "$src" target/release/librmplan.a -lompl -lfcl -lpthread -ldl -lm -o "target/cpp/$name"
  if "target/cpp/$name"; then
    echo "cpp test $name ... ok"
    passed=$((passed + 1))
  else
    echo "cpp test $name ... FAILED"
    failed=$((failed + 1))
  fi
done
echo "cpp: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
