#!/usr/bin/env bash
# End-to-end: motionc compile PLAN.wi -o OUT.bvh and the batch form
# (plans... --out-dir DIR -j N) on the example scenes with a small model
# trained here from real capture.  Proves: a failed plan does not stop the
# others and is reported at its line; the summary; byte-identical BVH and
# sidecar whatever -j and however often; single and batch compile agree;
# diagnostics in plan order; nothing half-written after SIGTERM.
# The small model has no sidesteps: a plan with one fails at its line.
set -euo pipefail
: "${MOTIONC:?}" "${MOCAP_DIR:?}" "${WORK:?}"
source "$(dirname "${BASH_SOURCE[0]}")/../support/e2e_lib.sh"
{
  small_manifest_head
  cat <<EOF
action place reach
# straight and turning steps, and begin/end steps from the half circle
source walks
  format bvh
  files $BANDAI/dataset-2_walk_normal_00[1-3].bvh
  files $BANDAI/dataset-2_walk-turn-left_normal_00[1-3].bvh
  files $BANDAI/dataset-2_walk-turn-right_normal_00[1-3].bvh
  action walk
source circle
  format amc
  files hdm05/bonn-course-walkRightCircle/HDM_bk_walk.amc
  asf hdm05/bonn-course-walkRightCircle/HDM_bk.asf
  unit_cm 12.542
  fps 120
  map $E2E_REPO/examples/models/hdm05_to_bandai.map
  action walk
EOF
  hdm05_source grabs "hdm05/grabHighR/HDM_bd_grabHighR_00[1-4]_120.amc" pick
  hdm05_source deposits "hdm05/depositFloorR/HDM_bd_depositFloorR_00[1-4]_120.amc" place
} > "$WORK/small.train"
model=$WORK/small.model
"$MOTIONC" train "$WORK/small.train" -o "$model" --quiet
for ex in pick-place-cell screw-station; do
  "$MOTIONC" kb load "examples/$ex/scene.sql" -o "$WORK/$ex.db"
done

# plans against the pick-and-place cell: three that synthesise, one the model
# cannot (a sidestep: the small model has none) and one with a semantic error
cell=$WORK/cell
mkdir -p "$cell"
write_cell_plans "$cell"
cat > "$cell/pallet.wi" <<'EOF'
walk to the aisle.
walk to the conveyor.
EOF
cat > "$cell/step.wi" <<'EOF'
walk to the rack via the aisle.
pick the bolt M8 from the middle shelf.
sidestep left 30 cm.
EOF
cat > "$cell/moon.wi" <<'EOF'
walk to the moon.
EOF
station=$WORK/station
mkdir -p "$station"
write_station_plan "$station"

# runs a batch of the cell plans: batch OUT_DIR [OPTION...]  (stdout/stderr to OUT_DIR.out/.err)
batch() {
  local out=$1; shift
  set +e
  "$MOTIONC" compile "$cell"/*.wi --scene "$WORK/pick-place-cell.db" --model "$model" --out-dir "$out" "$@" \
    > "$out.out" 2> "$out.err"
  local rc=$?
  set -e
  cat "$out.out" "$out.err"
  [ "$rc" = 1 ] || fail "batch $* exited $rc, want 1 (two plans fail)"
}
batch "$WORK/j1a" -j 1
batch "$WORK/j2a" -j 2
batch "$WORK/j2b" -j=2
batch "$WORK/j1b"

# the failures were reported at their lines and did not stop the others
grep -q "^$cell/step.wi:3:1: error: the model has no primitive for sidestep" "$WORK/j1a.err" || fail "sidestep not reported at line 3"
grep -q "^$cell/moon.wi:1:9: error: unknown object or place" "$WORK/j1a.err" || fail "moon not reported"
for name in aisle shelf pallet; do
  grep -q "^$cell/$name.wi  *ok  *[0-9][0-9]*  *[0-9.]* s  *[0-9.]* s$" "$WORK/j1a.out" || fail "summary: $name not ok"
  [ -s "$WORK/j1a/$name.bvh" ] && [ -s "$WORK/j1a/$name.json" ] || fail "$name: outputs missing"
done
for name in step moon; do
  grep -q "^$cell/$name.wi  *failed  *-  *-  *[0-9.]* s$" "$WORK/j1a.out" || fail "summary: $name not failed"
  [ ! -e "$WORK/j1a/$name.bvh" ] && [ ! -e "$WORK/j1a/$name.json" ] || fail "$name: failed plan left output"
done
grep -q "^5 plans: 3 ok, 2 failed in [0-9.]* s with -j1$" "$WORK/j1a.out" || fail "summary total"
grep -q "with -j2$" "$WORK/j2a.out" || fail "summary of -j 2 (printed -j2)"
# frames and duration agree with the sidecar and the BVH
frames=$(sed -n 's/^  "frames": \([0-9]*\),$/\1/p' "$WORK/j1a/shelf.json")
grep -q "^Frames: $frames$" "$WORK/j1a/shelf.bvh" || fail "sidecar frames $frames do not match the BVH"
grep -q "^$cell/shelf.wi  *ok  *$frames " "$WORK/j1a.out" || fail "summary frames differ from the sidecar's $frames"
# the sidecar's actions carry their instruction's line
grep -A4 '"source": {' "$WORK/j1a/shelf.json" | tr -d ' \n' | grep -q '"line":3,"column":1,"text":"picktheboltM8fromthemiddleshelf."' \
  || fail "the pick action lost its source line"

# determinism: same bytes whatever -j and however often; diagnostics in plan order
for run in j2a j2b j1b; do
  for f in "$WORK"/j1a/*; do
    cmp "$f" "$WORK/$run/$(basename "$f")" || fail "$run: $(basename "$f") differs from the -j1 run"
  done
  [ "$(ls "$WORK/$run")" = "$(ls "$WORK/j1a")" ] || fail "$run: other files than the -j1 run"
  cmp "$WORK/j1a.err" "$WORK/$run.err" || fail "$run: diagnostics in another order"
done
[ -z "$(ls -A "$WORK"/j1a | grep -v '\.bvh$\|\.json$' || true)" ] || fail "staging files left behind"

# a single compile gives the batch's bytes; MOTIONC_MODEL stands in for --model
MOTIONC_MODEL=$model "$MOTIONC" compile "$cell/shelf.wi" --scene "$WORK/pick-place-cell.db" -o "$WORK/single.bvh"
cmp "$WORK/single.bvh" "$WORK/j1a/shelf.bvh" || fail "single compile BVH differs from the batch's"
cmp "$WORK/single.json" "$WORK/j1a/shelf.json" || fail "single compile sidecar differs from the batch's"
# the seed reaches the synthesis (whether it changes the motion depends on the model)
"$MOTIONC" compile "$cell/shelf.wi" --scene "$WORK/pick-place-cell.db" --model "$model" --seed 7 -o "$WORK/seed7.bvh" \
  2> /dev/null
grep -q '^  "seed": 7,$' "$WORK/seed7.json" || fail "--seed not recorded in the sidecar"
grep -q '^  "seed": 1,$' "$WORK/single.json" || fail "default seed is not 1"

# the screwing station, twice
for run in a b; do
  "$MOTIONC" compile "$station"/*.wi --scene "$WORK/screw-station.db" --model "$model" --out-dir "$WORK/st$run" -j 2 \
    > "$WORK/st$run.out"
done
cat "$WORK/sta.out"
grep -q "^1 plan: 1 ok, 0 failed" "$WORK/sta.out" || fail "station batch"
cmp "$WORK/sta/bearing.bvh" "$WORK/stb/bearing.bvh" && cmp "$WORK/sta/bearing.json" "$WORK/stb/bearing.json" \
  || fail "station outputs differ between runs"

# usage errors: exit 2, nothing written
expect_usage() {
  set +e; "$@" > /dev/null 2> "$WORK/err.txt"; local rc=$?; set -e
  [ "$rc" = 2 ] || { cat "$WORK/err.txt"; fail "'$*' exited $rc, want 2"; }
}
scene=(--scene "$WORK/pick-place-cell.db")
expect_usage env -u MOTIONC_MODEL "$MOTIONC" compile "$cell/aisle.wi" "${scene[@]}" -o "$WORK/u.bvh"
grep -q "no model (--model MODEL, or set MOTIONC_MODEL)" "$WORK/err.txt" || fail "missing model message"
expect_usage "$MOTIONC" compile "$cell/aisle.wi" "$cell/shelf.wi" "${scene[@]}" --model "$model" -o "$WORK/u.bvh"
expect_usage "$MOTIONC" compile "$cell/aisle.wi" "${scene[@]}" --model "$model" -j 2 -o "$WORK/u.bvh"
expect_usage "$MOTIONC" compile "$cell/aisle.wi" "${scene[@]}" --model "$model" --out-dir "$WORK/u" -j 0
expect_usage "$MOTIONC" compile "$cell/aisle.wi" "${scene[@]}" --model "$model"
mkdir -p "$WORK/other"
cp "$cell/aisle.wi" "$WORK/other/aisle.wi"
expect_usage "$MOTIONC" compile "$cell/aisle.wi" "$WORK/other/aisle.wi" "${scene[@]}" --model "$model" --out-dir "$WORK/u"
grep -q "would both write $WORK/u/aisle.bvh" "$WORK/err.txt" || fail "name clash not explained"
[ ! -e "$WORK/u.bvh" ] && [ ! -e "$WORK/u" ] || fail "a usage error wrote output"

# SIGTERM in the middle of a batch: workers stopped, staging removed, and
# every published motion is whole (its bytes are the reference's) with its sidecar
many=$WORK/many
mkdir -p "$many"
for i in $(seq 1 30); do cp "$cell/shelf.wi" "$many/p$i.wi"; done
"$MOTIONC" compile "$many"/*.wi "${scene[@]}" --model "$model" --out-dir "$WORK/int" -j 2 > /dev/null 2> "$WORK/int.err" &
pid=$!
for _ in $(seq 1 600); do  # until the first plan is published: mid-batch
  ls "$WORK"/int/*.json > /dev/null 2>&1 && break
  sleep 0.1
done
kill -TERM "$pid"
set +e; wait "$pid"; rc=$?; set -e
tail -1 "$WORK/int.err"
[ "$rc" = 143 ] || fail "interrupted batch exited $rc, want 143 (SIGTERM)"
grep -q "^motionc: interrupted; [0-9]* of 30 jobs unfinished" "$WORK/int.err" || fail "no interruption message"
for f in "$WORK"/int/* "$WORK"/int/.[!.]*; do
  [ -e "$f" ] || continue
  case $f in
    *.bvh) cmp "$f" "$WORK/j1a/shelf.bvh" || fail "$f is not whole"; [ -s "${f%.bvh}.json" ] || fail "$f without sidecar" ;;
    *.json) [ -s "${f%.json}.bvh" ] || fail "$f without BVH" ;;
    *) fail "left behind after SIGTERM: $f" ;;
  esac
done
echo "batch_compile: ok"
