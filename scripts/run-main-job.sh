#!/usr/bin/env bash
# The main job: a full collaborative run on the built-in rendered dataset.
# Installs what is missing, builds, renders two overlapping sequences (S01-A-P20, S01-B-0),
# starts one mnode and two enodes as separate processes on 127.0.0.1, and leaves everything
# (trajectories, maps, AR frames, plots, logs) in OUT (default: out/main-job).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
out=${1:-out/main-job}
seconds=${DSLAM_MAIN_SECONDS:-10}

bash scripts/install-deps.sh
[ -f build/CMakeCache.txt ] || cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
bin=$root/build/bin

rm -rf "$out"
mkdir -p "$out"
echo "== rendering S01-A-P20 and S01-B-0 ($seconds s each) into $out/data"
for s in S01-A-P20 S01-B-0; do
  "$bin/dslam-render" --sequence "$s" --out "$out/data/$s" --seconds "$seconds" --depth \
    > "$out/render-$s.log" 2>&1 || { echo "rendering $s failed:"; tail -5 "$out/render-$s.log"; exit 1; }
done

port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])' 2>/dev/null || echo $((20000 + RANDOM % 20000)))
echo "== starting mnode on 127.0.0.1:$port"
"$bin/mnode" --listen "127.0.0.1:$port" --out "$out/mnode" > "$out/mnode.log" 2>&1 &
mnode_pid=$!
trap 'kill $mnode_pid 2>/dev/null || true' EXIT
sleep 1

pids=()
node=1
for s in S01-A-P20 S01-B-0; do
  echo "== enode $node replaying $s"
  "$bin/enode" --node-id "$node" --mnode "127.0.0.1:$port" --dataset "$out/data/$s" --format tum \
    --calib "$out/data/$s/camera.yaml" --out "$out/enode$node" --ar-out "$out/enode$node/ar" \
    > "$out/enode$node.log" 2>&1 &
  pids+=($!)
  node=$((node + 1))
done
status=0
for p in "${pids[@]}"; do wait "$p" || status=1; done
sleep 2
kill "$mnode_pid" 2>/dev/null || true
wait "$mnode_pid" 2>/dev/null || true
trap - EXIT
[ $status = 0 ] || { echo "an enode failed; see $out/enode*.log"; tail -3 "$out"/enode*.log; exit 1; }

echo "== results"
node=1
for s in S01-A-P20 S01-B-0; do
  gt=$out/data/$s/groundtruth.txt
  if [ -s "$out/enode$node/keyframes.tum" ]; then
    echo "enode $node ($s):"
    "$bin/dslam-eval" ate --gt "$gt" --est "$out/enode$node/frames.tum" --align sim3 \
      --plot "$out/enode$node/trajectory.png" | sed 's/^/  /'
  fi
  node=$((node + 1))
done
if [ -f "$out/mnode/events.jsonl" ]; then
  echo "mnode events: $(wc -l < "$out/mnode/events.jsonl") (see $out/mnode/events.jsonl)"
  grep -i merge "$out/mnode/events.jsonl" | head -3 || echo "no merge happened"
fi
echo "== output in $out"
