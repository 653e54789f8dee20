#!/usr/bin/env bash
# Runs the cmocka unit-test binaries given as arguments, then every end-to-end
# script in tests/e2e/, and ends with one line "N passed, N failed".
# Environment: MOCAP_DIR (real capture), MOTIONC (binary under test), BUILD.
set -u
cd "$(dirname "$0")/.."
passed=0 failed=0 failures=()
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
log_dir="${BUILD:-build}/test-logs"
mkdir -p "$log_dir"

for bin in "$@"; do
  name=$(basename "$bin")
  log="$log_dir/$name.log"
  "$bin" >"$log" 2>&1
  rc=$?
  # cmocka's summary lines may share a line with other output: match anywhere.
  p=$(grep -ao '\[  PASSED  \] [0-9]* test' "$log" | awk '{s+=$4} END {print s+0}')
  f=$(grep -ao '\[  FAILED  \] [0-9]* test' "$log" | awk '{s+=$4} END {print s+0}')
  if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then f=1; fi   # crashed or sanitizer stop
  passed=$((passed + p)); failed=$((failed + f))
  if [ "$f" -ne 0 ]; then failures+=("$name"); echo "FAIL $name (log: $log)"; tail -40 "$log"; else echo "ok   $name ($p tests)"; fi
done

tmp_root=$(mktemp -d)
trap 'rm -rf "$tmp_root"' EXIT
for script in tests/e2e/*.sh; do
  [ -e "$script" ] || continue
  name=$(basename "$script" .sh)
  log="$log_dir/e2e-$name.log"
  work="$tmp_root/$name"; mkdir -p "$work"
  if WORK="$work" bash "$script" >"$log" 2>&1; then
    passed=$((passed + 1)); echo "ok   e2e/$name"
  else
    failed=$((failed + 1)); failures+=("e2e/$name"); echo "FAIL e2e/$name (log: $log)"; tail -40 "$log"
  fi
done

[ ${#failures[@]} -gt 0 ] && echo "failed: ${failures[*]}"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
