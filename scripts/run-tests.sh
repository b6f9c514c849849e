#!/usr/bin/env bash
# Installs what is missing, builds (Release) and runs the whole test suite.
# Extra arguments go to ctest, e.g. scripts/run-tests.sh -L unit
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
# The suite writes about 2 GB under build/test_out (rendered sequences, the runs' maps,
# AR frames and logs). A fuller disk makes tests fail on write errors ("libpng error: Write
# Error", "No space left on device") that say nothing about the code: say so first.
free_kb=$(df -Pk build | awk 'NR == 2 { print $4 }')
if [ -n "$free_kb" ] && [ "$free_kb" -lt 3000000 ]; then
  echo "warning: only $((free_kb / 1024)) MB free on the disk of $(pwd)/build; the tests write" \
       "about 2 GB and fail with write errors when it runs out" >&2
fi
cd build
ctest --output-on-failure -j"$(nproc)" "$@"
