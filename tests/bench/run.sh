#!/usr/bin/env bash
# Runs every benchmark binary in the directory given as $1, then every
# tests/bench/bench_*.sh script (CLI-level benchmarks), and prints their
# figures.  Environment: MOCAP_DIR (real capture), MOTIONC (binary under test).
# Nothing timing-dependent is asserted; the exit status is non-zero only when
# a benchmark fails to run.
set -u
dir=${1:?usage: run.sh BENCH_DIR}
dir=$(cd "$dir" && pwd) || exit 1
cd "$(dirname "$0")/../.."
export MOCAP_DIR=${MOCAP_DIR:-$(cd ../shared/mocap 2>/dev/null && pwd)}
status=0
for bin in "$dir"/*; do
  [ -f "$bin" ] && [ -x "$bin" ] || continue
  name=$(basename "$bin")
  echo "== $name"
  if ! "$bin"; then
    echo "$name: failed" >&2
    status=1
  fi
done
for script in tests/bench/bench_*.sh; do
  [ -f "$script" ] || continue
  name=$(basename "$script" .sh)
  echo "== $name"
  if ! bash "$script"; then
    echo "$name: failed" >&2
    status=1
  fi
done
exit $status
