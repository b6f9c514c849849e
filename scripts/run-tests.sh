#!/usr/bin/env bash
# Installs what is missing, builds (Release) and runs the whole test suite.
# Extra arguments go to ctest, e.g. scripts/run-tests.sh -L unit
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
cd build
ctest --output-on-failure -j"$(nproc)" "$@"
