#!/usr/bin/env bash
# A short libFuzzer run of the lexer + parser over the seed corpus (the long
# run is `make fuzz`).  Builds the clang harness into $BUILD/fuzz, where a
# crashing input is kept.
set -euo pipefail
: "${WORK:?}"
build=${BUILD:-build/san}
build=$(realpath --relative-to=. "$build")
make --no-print-directory B="$build" fuzz-build
mkdir -p "$WORK/corpus"
"$build/fuzz/fuzz_parser" -runs=20000 -max_total_time=10 -max_len=4096 -timeout=5 \
  -dict=tests/fuzz/wi.dict -artifact_prefix="$build/fuzz/" "$WORK/corpus" tests/fuzz/corpus
echo "fuzz_parser ok"
