#!/usr/bin/env bash
# The main job: a full collaborative run on the built-in rendered dataset.
# Installs what is missing, builds, renders two overlapping sequences (S01-A-P20, S01-B-0),
# starts one mnode and two enodes as separate processes on 127.0.0.1 (each placing a cube),
# prints when the merge happened, the merged maps' relative-transform error and each node's
# ATE, and leaves everything (trajectories, maps, AR frames, plots, map snapshots before and
# after the merge, inspect images of the merge pair, logs) in OUT
# (default: out/main-job). DSLAM_MAIN_SECONDS sets the sequence length (default 10).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
out=${1:-out/main-job}
seconds=${DSLAM_MAIN_SECONDS:-10}

bash scripts/install-deps.sh
[ -f build/CMakeCache.txt ] || cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target enode mnode dslam-render dslam-eval dslam-inspect dslam-experiment
bin=$root/build/bin

rm -rf "$out"
exec "$bin/dslam-experiment" demo --out "$out" --seconds "$seconds" --ar-scripts "$root/scripts/ar"
