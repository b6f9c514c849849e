#!/bin/bash
# The mnode at fleet scale (docs/backend.md, "Fleet scale"):
#   bash scripts/bench-fleet.sh N OUT
# records a few keyframe streams from real enode runs once (rendered sequences, a recording
# mnode's --state-dir; cached), then replays N agents to a fresh mnode with dslam-replay
# and writes OUT/fleet.json (plus timeline.csv, agents.csv, merges.csv, logs).
# Environment (defaults in brackets):
#   DSLAM_BUILD     build folder with bin/ [ROOT/build]; missing binaries are built
#   FLEET_CACHE     recorded streams [DSLAM_BUILD/fleet-streams/<recording parameters>]
#   FLEET_RATE      keyframes per second per agent [1]
#   FLEET_KEYFRAMES keyframes per agent [300]
#   FLEET_SECONDS, FLEET_FPS, FLEET_WIDTH, FLEET_HEIGHT, FLEET_KF_INTERVAL: the recording
#                   [100 s, 5 fps, 320x240, a keyframe at least every 0.5 s]
#   FLEET_THREADS   the mnode's matching threads [2]; FLEET_PENDING its per-node queue [8]
#   FLEET_MAX_WAIT  the mnode's --max-query-wait-ms [80]; FLEET_CANDIDATES its
#                   --candidates-per-database [1]
#   FLEET_MNODE_ARGS extra mnode flags
#   FLEET_ENODE_ARGS extra flags for the recording enodes (e.g. "--descriptor orb"; part of
#                   the cache's name)
set -euo pipefail
N=${1:?usage: bench-fleet.sh N OUT}
OUT=${2:?usage: bench-fleet.sh N OUT}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${DSLAM_BUILD:-$ROOT/build}
BIN=$BUILD/bin
RATE=${FLEET_RATE:-1}
KEYFRAMES=${FLEET_KEYFRAMES:-300}
SECONDS_REC=${FLEET_SECONDS:-100}
FPS=${FLEET_FPS:-5}
W=${FLEET_WIDTH:-320}
H=${FLEET_HEIGHT:-240}
KF_INTERVAL=${FLEET_KF_INTERVAL:-0.5}
THREADS=${FLEET_THREADS:-2}
PENDING=${FLEET_PENDING:-8}
MAX_WAIT=${FLEET_MAX_WAIT:-80}
CANDIDATES=${FLEET_CANDIDATES:-1}
ENODE_ARGS=${FLEET_ENODE_ARGS:-}
ENODE_TAG=$(echo -n "$ENODE_ARGS" | tr -c 'A-Za-z0-9.' '_')
CACHE=${FLEET_CACHE:-$BUILD/fleet-streams/s${SECONDS_REC}-f${FPS}-${W}x${H}-k${KF_INTERVAL}${ENODE_TAG:+-$ENODE_TAG}}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
log() { echo "[bench-fleet $(date +%H:%M:%S)] $*"; }

# 1. Binaries.
need=()
for b in mnode enode dslam-render dslam-replay; do [ -x "$BIN/$b" ] || need+=("$b"); done
if [ ${#need[@]} -gt 0 ]; then
  log "building ${need[*]} in $BUILD"
  [ -f "$BUILD/CMakeCache.txt" ] || cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD" -j2 --target "${need[@]}" >"$OUT/build.log" 2>&1 || { tail -20 "$OUT/build.log"; exit 1; }
fi

# Waits for an mnode's events.jsonl to name its port; prints it.
mnode_port() {
  for _ in $(seq 100); do
    if [ -f "$1" ]; then
      local p
      p=$(grep -o '"listen": "[^"]*"' "$1" | tail -1 | sed 's/.*:\([0-9]*\)"$/\1/')
      [ -n "$p" ] && { echo "$p"; return 0; }
    fi
    sleep 0.1
  done
  return 1
}
stop_pid() { kill -TERM "$1" 2>/dev/null || true; wait "$1" 2>/dev/null || true; }

# 2. Streams: node place sequence scene-seed. Two places (scene seeds); in each, two paths
# that overlap partly (dslam-render --overlap-table: A/B about 35 %).
STREAMS="1 seed1 S01-A-0 1
2 seed1 S01-B-0 1
3 seed2 S01-A-P20 2
4 seed2 S01-B-N20 2"
if [ ! -f "$CACHE/state/streams.txt" ]; then
  log "recording $(echo "$STREAMS" | wc -l) streams into $CACHE (${SECONDS_REC} s at ${FPS} fps, ${W}x${H})"
  rm -rf "$CACHE"; mkdir -p "$CACHE"
  t0=$(date +%s)
  # Rendering: two at a time.
  echo "$STREAMS" | while read -r node place seq seed; do
    echo "$BIN/dslam-render --sequence $seq --seed $seed --seconds $SECONDS_REC --fps $FPS --width $W --height $H --out $CACHE/$seq-seed$seed --quiet"
  done | xargs -P 2 -I{} bash -c "{} >>'$CACHE/render.log' 2>&1"
  # One recording mnode that never merges (a merge would make the enodes exchange maps and
  # send joined pose graphs); its --state-dir is the recording.
  "$BIN/mnode" --listen 127.0.0.1:0 --out "$CACHE/mnode" --state-dir "$CACHE/state.tmp" \
    --merge-threshold 1000000000 --no-status >"$CACHE/mnode.log" 2>&1 &
  rec_pid=$!
  trap 'stop_pid $rec_pid' EXIT; trap 'exit 1' INT TERM
  port=$(mnode_port "$CACHE/mnode/events.jsonl") || { log "recording mnode did not start"; exit 1; }
  echo "$STREAMS" | while read -r node place seq seed; do
    d=$CACHE/$seq-seed$seed
    echo "$BIN/enode --dataset $d --format tum --calib $d/camera.yaml --out $CACHE/enode$node --node-id $node --mnode 127.0.0.1:$port --keyframe-interval $KF_INTERVAL --linger 2 $ENODE_ARGS >$CACHE/enode$node.log 2>&1"
  done | xargs -P 2 -I{} bash -c "{}"
  sleep 2  # the last acknowledgements
  stop_pid "$rec_pid"
  trap - EXIT
  echo "# node place groundtruth (recorded by scripts/bench-fleet.sh)" >"$CACHE/state.tmp/streams.txt"
  echo "$STREAMS" | while read -r node place seq seed; do
    echo "$node $place ../$seq-seed$seed/groundtruth.txt" >>"$CACHE/state.tmp/streams.txt"
  done
  mv "$CACHE/state.tmp" "$CACHE/state"
  log "recorded in $(( $(date +%s) - t0 )) s: $(for d in "$CACHE"/state/keyframes/*/; do echo -n "node $(basename "$d") $(ls "$d" | wc -l) keyframes; "; done)"
else
  log "reusing recorded streams in $CACHE"
fi

# 3. The measured mnode, and N agents replayed to it.
rm -rf "$OUT/mnode"
"$BIN/mnode" --listen 127.0.0.1:0 --out "$OUT/mnode" --status-file "$OUT/status.json" \
  --threads "$THREADS" --pending-queries "$PENDING" --max-query-wait-ms "$MAX_WAIT" \
  --candidates-per-database "$CANDIDATES" --no-status ${FLEET_MNODE_ARGS:-} >"$OUT/mnode.log" 2>&1 &
mnode_pid=$!
trap 'stop_pid $mnode_pid' EXIT; trap 'exit 1' INT TERM
port=$(mnode_port "$OUT/mnode/events.jsonl") || { log "mnode did not start (see $OUT/mnode.log)"; exit 1; }
log "replaying $N agents x $KEYFRAMES keyframes at $RATE keyframe/s to the mnode on port $port"
"$BIN/dslam-replay" --streams "$CACHE/state" --mnode "127.0.0.1:$port" --agents "$N" \
  --rate "$RATE" --max-keyframes "$KEYFRAMES" --mnode-status "$OUT/status.json" \
  --mnode-pid "$mnode_pid" --mnode-events "$OUT/mnode/events.jsonl" --out "$OUT" \
  >"$OUT/replay.log" 2>&1 || { tail -5 "$OUT/replay.log"; exit 1; }
stop_pid "$mnode_pid"
trap - EXIT
log "done: $(tr -d '\n' <"$OUT/fleet.json" | grep -o '"decision_latency_p95_ms": [0-9.]*\|"shed_queries": [0-9]*\|"merged_pairs": [0-9]*\|"expected_pairs": [0-9]*\|"wrong_merges": [0-9]*' | tr '\n' ' ')"
cat "$OUT/fleet.json"
