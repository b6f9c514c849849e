#!/bin/bash
# ORB or SIFT on the keyframes, by measurement (docs/descriptors.md, issue 22):
#   bash scripts/descriptor-report.sh OUT
# runs every measurement of the report for each feature configuration, on the same runs
# where a figure is shared, and writes OUT/descriptors.md (every table names its command).
# Configurations (enode flags):
#   sift       (none: the default, 600 SIFT features, the wire's 300 strongest on 3 bits)
#   orb        --descriptor orb
#   orb200     --descriptor orb --wire-features 200 (ORB, fewer on the wire)
#   sift2b200  --wire-features 200 --wire-descriptor-bits 2 (SIFT, coarser and fewer on the wire)
# The bytes, detection time and recall stages measure all four; the others those of
# DESC_CONFIGS.
# Stages (DESC_STAGES, in this order): features recall reloc merge ate fleet report. A stage
# whose output exists is not run again (delete its folder to redo it); Experiment I resumes
# (dslam-experiment merge --resume) and alternates between the configurations every
# DESC_CHUNK trials, so each sees the same machine load.
# Environment (defaults in brackets):
#   DSLAM_BUILD          build folder with bin/ [ROOT/build]; missing binaries are built
#   DESC_CONFIGS         configurations of Experiment I [sift orb orb200 sift2b200]
#   DESC_TRIALS          Experiment I trials of sift and orb [100]
#   DESC_VARIANT_TRIALS  Experiment I trials of the other configurations [DESC_TRIALS]
#   DESC_CHUNK           trials per configuration before switching [5]
#   DESC_ATE_RUNS        Experiment II runs per pair [5]
#   DESC_ATE_CONFIGS     configurations in Experiment II [sift orb]
#   DESC_FLEET_AGENTS    fleet sizes replayed [2 8 16]; DESC_FLEET_KEYFRAMES per agent [150]
#   DESC_FLEET_CONFIGS   configurations replayed [sift orb]
#   DESC_NICE            niceness of every run [19]
set -euo pipefail
OUT=${1:?usage: descriptor-report.sh OUT}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${DSLAM_BUILD:-$ROOT/build}
BIN=$BUILD/bin
STAGES=${DESC_STAGES:-features recall reloc merge ate fleet report}
TRIALS=${DESC_TRIALS:-100}
VARIANT_TRIALS=${DESC_VARIANT_TRIALS:-$TRIALS}
CHUNK=${DESC_CHUNK:-5}
ATE_RUNS=${DESC_ATE_RUNS:-5}
ATE_CONFIGS=${DESC_ATE_CONFIGS:-sift orb}
FLEET_AGENTS=${DESC_FLEET_AGENTS:-2 8 16}
FLEET_KEYFRAMES=${DESC_FLEET_KEYFRAMES:-150}
FLEET_CONFIGS=${DESC_FLEET_CONFIGS:-sift orb}
NICE="nice -n ${DESC_NICE:-19}"
CONFIGS=${DESC_CONFIGS:-sift orb orb200 sift2b200}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
log() { echo "[descriptor-report $(date +%H:%M:%S)] $*"; }
has_stage() { [[ " $STAGES " == *" $1 "* ]]; }

args_of() {
  case $1 in
    sift) echo "" ;;
    orb) echo "--descriptor orb" ;;
    orb200) echo "--descriptor orb --wire-features 200" ;;
    sift2b200) echo "--wire-features 200 --wire-descriptor-bits 2" ;;
    *) echo "unknown configuration $1" >&2; exit 1 ;;
  esac
}
trials_of() { case $1 in sift | orb) echo "$TRIALS" ;; *) echo "$VARIANT_TRIALS" ;; esac; }

need=()
for b in enode mnode dslam-render dslam-experiment dslam-replay; do [ -x "$BIN/$b" ] || need+=("$b"); done
if [ ${#need[@]} -gt 0 ]; then
  log "building ${need[*]} in $BUILD"
  [ -f "$BUILD/CMakeCache.txt" ] || cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD" -j2 --target "${need[@]}" >"$OUT/build.log" 2>&1 || { tail -20 "$OUT/build.log"; exit 1; }
fi

# The rendered sequences are shared by every configuration (Experiment I/II's cache).
DATA=$OUT/data
mkdir -p "$DATA"
render() {  # SEQUENCE SEED -> the folder dslam-experiment's runs use (collab_run.cc naming)
  local dir=$DATA/$1-seed$2-10s
  [ -f "$dir/groundtruth.txt" ] ||
    $NICE "$BIN/dslam-render" --sequence "$1" --seed "$2" --seconds 10 --out "$dir" --quiet >"$dir.log" 2>&1
  echo "$dir"
}
share_data() { mkdir -p "$1"; [ -e "$1/data" ] || ln -s "$DATA" "$1/data"; }

# 1. Detection + description times and wire sizes on the keyframes of Experiment I's pair.
if has_stage features && [ ! -f "$OUT/features/features.md" ]; then
  log "features: keyframes of S01-A-P20 and S01-B-0 (seed 1), SIFT and ORB timed alternately"
  mkdir -p "$OUT/features"
  node=1
  for seq in S01-A-P20 S01-B-0; do
    d=$(render $seq 1)
    rm -rf "$OUT/features/dkf$node"
    $NICE "$BIN/enode" --dataset "$d" --format tum --calib "$d/camera.yaml" --out "$OUT/features/enode$node" \
      --node-id $node --keyframe-interval 1 --dump-keyframes "$OUT/features/dkf$node" \
      >"$OUT/features/enode$node.log" 2>&1
    node=$((node + 1))
  done
  $NICE "$BIN/dslam-experiment" features --keyframes "$OUT/features/dkf1,$OUT/features/dkf2" --repeats 5 \
    --out "$OUT/features.tmp" >"$OUT/features.log" 2>&1
  mv "$OUT/features.tmp/features.md" "$OUT/features/features.md" && rm -rf "$OUT/features.tmp"
fi

# 2. Overlap recall and false positives (the recall benchmark, default set).
recall_args() {
  case $1 in
    orb-sift-settings) echo "--descriptor orb --orb-ratio 0.9 --orb-min-inliers 10" ;;
    sift2b200) echo "--wire-features 200 --descriptor-bits 2" ;;
    *) args_of "$1" ;;
  esac
}
RECALL_RUNS="sift orb sift2b200 orb200 orb-sift-settings"
if has_stage recall; then
  for c in $RECALL_RUNS; do
    [ -f "$OUT/recall-$c/recall.md" ] && continue
    log "recall: $c ($(recall_args "$c"))"
    # shellcheck disable=SC2046
    $NICE "$BIN/dslam-experiment" recall --out "$OUT/recall-$c" $(recall_args "$c") >"$OUT/recall-$c.log" 2>&1
  done
fi

# 3. Relocalisation after a jump and a covered lens (the enode's own features: the wire
# variant changes nothing here).
if has_stage reloc; then
  for c in sift orb; do
    [ -f "$OUT/reloc-$c/reloc.md" ] && continue
    log "reloc: $c"
    $NICE "$BIN/dslam-experiment" reloc --out "$OUT/reloc-$c" --enode-args "$(args_of "$c")" >"$OUT/reloc-$c.log" 2>&1
  done
fi

# 4. Experiment I, the configurations alternating every CHUNK trials.
if has_stage merge; then
  for c in $CONFIGS; do share_data "$OUT/exp1-$c"; done
  max=$TRIALS; [ "$VARIANT_TRIALS" -gt "$max" ] && max=$VARIANT_TRIALS
  for ((k = CHUNK; k < max + CHUNK; k += CHUNK)); do
    for c in $CONFIGS; do
      n=$(trials_of "$c"); [ $k -lt "$n" ] && n=$k
      [ -f "$OUT/exp1-$c/merge_trials.csv" ] && [ "$(($(wc -l <"$OUT/exp1-$c/merge_trials.csv") - 1))" -ge "$n" ] && continue
      log "Experiment I: $c, trials up to $n"
      $NICE "$BIN/dslam-experiment" merge --trials "$n" --resume --out "$OUT/exp1-$c" \
        --enode-args "$(args_of "$c")" >>"$OUT/exp1-$c.log" 2>&1
    done
  done
fi

# 5. Experiment II.
if has_stage ate; then
  for c in $ATE_CONFIGS; do
    [ -f "$OUT/exp2-$c/experiment2.md" ] && continue
    share_data "$OUT/exp2-$c"
    log "Experiment II: $c, $ATE_RUNS runs per pair"
    $NICE "$BIN/dslam-experiment" ate --runs "$ATE_RUNS" --out "$OUT/exp2-$c" --enode-args "$(args_of "$c")" \
      >"$OUT/exp2-$c.log" 2>&1
  done
fi

# 6. The mnode's query time at 2, 8, 16 databases: fleet replays (scripts/bench-fleet.sh) of
# streams recorded with each configuration, alternating.
if has_stage fleet; then
  for n in $FLEET_AGENTS; do
    for c in $FLEET_CONFIGS; do
      [ -f "$OUT/fleet-$c-$n/fleet.json" ] && continue
      log "fleet: $c, $n agents"
      DSLAM_BUILD=$BUILD FLEET_ENODE_ARGS="$(args_of "$c")" FLEET_KEYFRAMES=$FLEET_KEYFRAMES \
        $NICE bash "$ROOT/scripts/bench-fleet.sh" "$n" "$OUT/fleet-$c-$n" >"$OUT/fleet-$c-$n.log" 2>&1 ||
        { log "fleet $c $n failed (see $OUT/fleet-$c-$n.log)"; }
    done
  done
fi

has_stage report || exit 0

# 7. The report. Percentiles as common::Percentile: nearest rank q * (n - 1), rounded.
pct() { sort -g | awk -v q="$1" '{v[NR] = $1} END {if (NR == 0) {print "-"; exit} k = int(q * (NR - 1) + 0.5) + 1; print v[k]}'; }
json() { grep -o "\"$2\": [-0-9.e+]*" "$1" 2>/dev/null | head -1 | awk '{print $2}'; }
kb() { awk '{ if ($1 == "-") print "-"; else printf "%.1f", $1 / 1000 }'; }
fmt() { awk '{ if ($1 == "-") print "-"; else printf "%.1f", $1 }'; }
R=$OUT/descriptors.md
{
  echo "# ORB or SIFT on the keyframes: measured"
  echo
  echo "Generated by \`bash scripts/descriptor-report.sh $OUT\` on $(date -u +%Y-%m-%d), $(nproc) cores,"
  echo "load average at the end $(cut -d' ' -f1-3 /proc/loadavg) (the machine was shared with other sessions)."
  echo "Configurations (enode flags): sift = defaults; orb = \`--descriptor orb\`; orb200 ="
  echo "\`--descriptor orb --wire-features 200\`; sift2b200 = \`--wire-features 200 --wire-descriptor-bits 2\`"
  echo "(the recall benchmark's flags for the wire: \`--wire-features\`, \`--descriptor-bits\`)."
  echo
  echo "## Keyframes on the wire and the mnode's query, Experiment I's runs"
  echo
  echo "\`dslam-experiment merge --trials N --resume --out $OUT/exp1-CONFIG --enode-args FLAGS\`: per node"
  echo "and trial, stats.json's keyframe_bytes_median / _p95 (to the mnode: features only, no image or"
  echo "depth), peer_keyframe_bytes_median (to the peer, with image and depth) and bytes_to_mnode / bytes_to_peers over"
  echo "the 10 s of camera time; medians over nodes and trials. Query = the mnode's match time per"
  echo "keyframe (events.jsonl mnode_stopped: 2 databases), median over trials of the runs' median / p95."
  echo
  echo "| config | trials | keyframe KB median | keyframe KB p95 | peer keyframe KB median | to mnode KB/s | to peer KB/s | keyframes per node | mnode query ms median | mnode query ms p95 |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  for c in $CONFIGS; do
    d=$OUT/exp1-$c/merge
    [ -d "$d" ] || continue
    stats=$(ls "$d"/trial*/enode[12]/stats.json 2>/dev/null || true)
    [ -n "$stats" ] || continue
    trials=$(ls -d "$d"/trial* | wc -l)
    med=$(for s in $stats; do json "$s" keyframe_bytes_median; done | pct 0.5 | kb)
    p95=$(for s in $stats; do json "$s" keyframe_bytes_p95; done | pct 0.5 | kb)
    peer=$(for s in $stats; do json "$s" peer_keyframe_bytes_median; done | awk '$1 > 0' | pct 0.5 | kb)
    to_m=$(for s in $stats; do json "$s" bytes_to_mnode | awk '{print $1 / 10}'; done | pct 0.5 | kb)
    to_p=$(for s in $stats; do json "$s" bytes_to_peers | awk '{print $1 / 10}'; done | pct 0.5 | kb)
    kfs=$(for s in $stats; do json "$s" keyframes; done | pct 0.5)
    ev=$(ls "$d"/trial*/mnode/events.jsonl)
    qm=$(for e in $ev; do json "$e" match_ms_median; done | pct 0.5 | fmt)
    qp=$(for e in $ev; do json "$e" match_ms_p95; done | pct 0.5 | fmt)
    echo "| $c | $trials | $med | $p95 | ${peer:-n/a} | $to_m | $to_p | $kfs | $qm | $qp |"
  done
  echo
  if [ -f "$OUT/features/features.md" ]; then
    echo "## Detection and description in the enode; bytes per feature setting"
    echo
    echo "\`dslam-experiment features --keyframes $OUT/features/dkf1,$OUT/features/dkf2 --repeats 5\`"
    echo "(keyframes dumped by \`enode --keyframe-interval 1 --dump-keyframes\` on S01-A-P20 and S01-B-0, seed 1):"
    echo
    cat "$OUT/features/features.md"
    echo
  fi
  echo "## Experiment I (S01-A-P20 + S01-B-0, scene seeds 1..N)"
  echo
  echo "| config | command | trials | merges | correct (<= 5 cm, 5 deg) | within 1.5 cm and 1.5 deg | translation cm | rotation deg | worst cm / deg |"
  echo "|---|---|---|---|---|---|---|---|---|"
  for c in $CONFIGS; do
    f=$OUT/exp1-$c/experiment1.md
    [ -f "$f" ] || continue
    row=$(grep -A2 '^| trials' "$f" | tail -1)
    echo "| $c | \`dslam-experiment merge --enode-args \"$(args_of "$c")\"\` $row"
  done
  echo
  echo "## Experiment II (median of the runs, ATE of each node's merged keyframes, % of the combined path)"
  echo
  for c in $ATE_CONFIGS; do
    f=$OUT/exp2-$c/experiment2.md
    [ -f "$f" ] || continue
    echo "$c: \`dslam-experiment ate --runs $ATE_RUNS --out $OUT/exp2-$c --enode-args \"$(args_of "$c")\"\`"
    echo
    grep '^|' "$f"
    echo
  done
  echo "## Overlap recall and false positives (the recall benchmark, 600 shared / 2 x 1000 disjoint pairs)"
  echo
  echo "| run | command | recall <= 30 deg | recall 30-60 deg | 60-90 deg | false positives (other scene / same scene) | wrong Sim(3) | KB on the wire |"
  echo "|---|---|---|---|---|---|---|---|"
  for c in $RECALL_RUNS; do
    f=$OUT/recall-$c/recall.md
    [ -f "$f" ] || continue
    r30=$(grep '^| recall, <= 30 deg' "$f" | cut -d'|' -f3 | xargs)
    r60=$(grep '^| recall, 30-60 deg' "$f" | cut -d'|' -f3 | xargs)
    r90=$(grep '^| 60-90 deg' "$f" | head -1 | awk -F'|' '{print $(NF-1)}' | xargs)
    fo=$(grep '^| false positives, disjoint pairs across' "$f" | cut -d'|' -f3 | xargs)
    fs=$(grep '^| false positives, disjoint pairs within' "$f" | cut -d'|' -f3 | xargs)
    wr=$(grep '^| detected shared pairs with a wrong' "$f" | cut -d'|' -f3 | xargs)
    wk=$(grep -o 'on the wire: median [0-9.]* KB' "$f" | awk '{printf "%.1f", $5}')
    echo "| $c | \`dslam-experiment recall $(recall_args "$c")\` | $r30 | $r60 | $r90 | $fo / $fs | $wr | $wk |"
  done
  echo
  echo "## Relocalisation after the jump and covered-lens tests"
  echo
  for c in sift orb; do
    f=$OUT/reloc-$c/reloc.md
    [ -f "$f" ] || continue
    echo "$c: \`dslam-experiment reloc --enode-args \"$(args_of "$c")\"\`"
    echo
    grep '^|' "$f"
    echo
  done
  echo "## The mnode's query time at 2, 8 and 16 databases (fleet replay)"
  echo
  echo "\`DSLAM_BUILD=$BUILD FLEET_ENODE_ARGS=FLAGS FLEET_KEYFRAMES=$FLEET_KEYFRAMES bash scripts/bench-fleet.sh N OUT\`"
  echo "(streams recorded with each configuration; 1 keyframe/s per agent; query = match time per keyframe,"
  echo "events.jsonl mnode_stopped; decision = arrival to decision, fleet.json)."
  echo
  echo "| config | agents (databases) | keyframes decided | query ms median | query ms p95 | decision ms p50 | decision ms p95 | shed | merged / expected pairs | wrong merges |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
  for n in $FLEET_AGENTS; do
    for c in $FLEET_CONFIGS; do
      f=$OUT/fleet-$c-$n/fleet.json
      [ -f "$f" ] || continue
      e=$OUT/fleet-$c-$n/mnode/events.jsonl
      echo "| $c | $n | $(json "$f" keyframes_decided) | $(json "$e" match_ms_median | fmt) | $(json "$e" match_ms_p95 | fmt) |" \
        "$(json "$f" decision_latency_p50_ms) | $(json "$f" decision_latency_p95_ms) | $(json "$f" shed_queries) |" \
        "$(json "$f" merged_pairs) / $(json "$f" expected_pairs) | $(json "$f" wrong_merges) |"
    done
  done
} >"$R"
log "report: $R"
cat "$R"
