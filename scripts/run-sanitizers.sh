#!/usr/bin/env bash
# Builds the project with AddressSanitizer + UndefinedBehaviorSanitizer (build-asan,
# -DDSLAM_SANITIZE=ON) and with ThreadSanitizer (build-tsan, -DDSLAM_TSAN=ON) and runs the
# tests labelled e2e or fault in each; prints one summary line per build at the end.
# A sanitizer report fails the test: ASan/UBSan halt on the first error, TSan exits with
# code 66 at process end (the enodes and mnodes the tests start inherit the options).
#
#   scripts/run-sanitizers.sh                   both builds, ctest -L 'e2e|fault'
#   scripts/run-sanitizers.sh asan              only one build (asan | tsan)
#   LABELS=fault scripts/run-sanitizers.sh asan  another ctest label regex
#   TARGETS="fault_delivery_test" ...            build only these targets
#   JOBS=2 ...                                   parallel build jobs (default: nproc)
# Exit status: 0 when every selected test passed in every build.
set -uo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
labels=${LABELS:-'e2e|fault'}
jobs=${JOBS:-$(nproc)}
# The test executables behind the e2e and fault labels, and the daemons they start.
targets=${TARGETS:-"enode mnode dslam-render collab_e2e_test three_node_e2e_test loop_closure_e2e_test submap_e2e_test fault_e2e_test fault_delivery_test fault_process_test enode_map_store_test"}
builds=("$@")
[ ${#builds[@]} -eq 0 ] && builds=(asan tsan)
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# Suppressions: only Debian's uninstrumented libraries (scripts/tsan.supp says why).
export TSAN_OPTIONS=${TSAN_OPTIONS:-second_deadlock_stack=1:history_size=4:suppressions=$root/scripts/tsan.supp}

declare -A summary
status=0
for b in "${builds[@]}"; do
  case "$b" in
    # Timeouts scaled: the e2e runs take about 3x (ASan) and 15x (TSan) as long.
    asan) flags=(-DDSLAM_SANITIZE=ON -DDSLAM_TSAN=OFF -DDSLAM_TEST_TIMEOUT_SCALE=4) ;;
    tsan) flags=(-DDSLAM_TSAN=ON -DDSLAM_SANITIZE=OFF -DDSLAM_TEST_TIMEOUT_SCALE=8) ;;
    *) echo "unknown build '$b' (asan | tsan)" >&2; exit 2 ;;
  esac
  dir="$root/build-$b"
  log="$dir/sanitizer-ctest.log"
  echo "=== $b: configure and build ($targets) in $dir"
  if ! cmake -S "$root" -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo "${flags[@]}" "${launcher[@]}" >/dev/null ||
     ! cmake --build "$dir" -j"$jobs" --target $targets; then
    summary[$b]="BUILD FAILED"
    status=1
    continue
  fi
  echo "=== $b: ctest -L '$labels'"
  (cd "$dir" && ctest -L "$labels" --output-on-failure 2>&1 | tee "$log")
  rc=${PIPESTATUS[0]}
  line=$(grep -E "tests passed|No tests were found" "$log" | tail -1)
  failed=$(sed -n '/The following tests FAILED/,$p' "$log" | grep -E '^\s+[0-9]+ - ' | sed 's/^ *//' | tr '\n' ';')
  reports=$(grep -cE "ERROR: AddressSanitizer|runtime error:|WARNING: ThreadSanitizer" "$log")
  summary[$b]="${line:-no result} | sanitizer reports in the log: $reports${failed:+ | failed: $failed}"
  [ "$rc" -ne 0 ] && status=1
done

echo
echo "=== sanitizer summary (labels '$labels')"
for b in "${builds[@]}"; do echo "$b: ${summary[$b]}"; done
exit $status
