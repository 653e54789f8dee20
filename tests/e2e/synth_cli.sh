#!/usr/bin/env bash
# End-to-end: motionc synth on a small model trained here from real capture —
# BVH + sidecar written, constraints met, same bytes twice, bad plans refused
# with exit 1 and no output.
set -euo pipefail
: "${MOTIONC:?}" "${MOCAP_DIR:?}" "${WORK:?}"
source "$(dirname "${BASH_SOURCE[0]}")/../support/e2e_lib.sh"
{
  small_manifest_head
  cat <<EOF
source walks
  format bvh
  files $BANDAI/dataset-2_walk_normal_00[1-3].bvh
  action walk
EOF
  hdm05_source grabs "hdm05/grabHighR/HDM_bd_grabHighR_00[1-4]_120.amc" pick
} > "$WORK/small.train"
"$MOTIONC" train "$WORK/small.train" -o "$WORK/small.model" --quiet

cat > "$WORK/plan.json" <<'EOF'
{"format": "motionc-ir", "version": 1, "units": "cm", "up": "y",
 "actions": [
  {"action": "walk", "source": {"file": "cell.wi", "line": 1, "column": 1, "text": "walk to the rack."},
   "constraints": [{"type": "trajectory", "joint": "Hips", "points": [[0, null, 0], [0, null, 150], [5, null, 250]]}]},
  {"action": "wait", "params": {"duration_s": 0.5}}
 ]}
EOF
"$MOTIONC" synth "$WORK/plan.json" --model "$WORK/small.model" -o "$WORK/out/a.bvh" 2>/dev/null \
  && fail "writing into a missing directory succeeded"
[ ! -e "$WORK/out" ] || fail "output left behind"
mkdir -p "$WORK/out"
"$MOTIONC" synth "$WORK/plan.json" --model "$WORK/small.model" -o "$WORK/out/a.bvh" --seed 4 -v
"$MOTIONC" synth "$WORK/plan.json" --model "$WORK/small.model" -o "$WORK/out/b.bvh" --seed 4
[ -s "$WORK/out/a.bvh" ] && [ -s "$WORK/out/a.json" ] || fail "no BVH or sidecar"
# the sidecar beside OUT.bvh must not overwrite the plan itself
set +e
"$MOTIONC" synth "$WORK/plan.json" --model "$WORK/small.model" -o "$WORK/plan.bvh" 2> "$WORK/err.txt"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "overwrite" "$WORK/err.txt" && [ ! -e "$WORK/plan.bvh" ] || fail "sidecar over the plan"
grep -q '"format": "motionc-ir"' "$WORK/plan.json" || fail "plan overwritten"
cmp "$WORK/out/a.bvh" "$WORK/out/b.bvh" || fail "BVH differs between two runs"
cmp "$WORK/out/a.json" "$WORK/out/b.json" || fail "sidecar differs between two runs"
grep -q '"format": "motionc-sidecar"' "$WORK/out/a.json" || fail "sidecar format"
grep -q '"text": "walk to the rack."' "$WORK/out/a.json" || fail "sidecar source text"
grep -q '"name": "hold"' "$WORK/out/a.json" || fail "wait is not a hold"
# the hips end within 5 cm of the path's end (sidecar figure)
err=$(grep -m1 '"error_cm"' "$WORK/out/a.json" | sed 's/[^0-9.]//g')
awk -v e="$err" 'BEGIN { exit !(e <= 5.0) }' || fail "hips end $err cm from the target"
# the BVH reads back
"$MOTIONC" info "$WORK/out/a.bvh" > "$WORK/info.txt" || fail "BVH does not read back"
[ "$(sed -n 's/^fps: *//p' "$WORK/info.txt" | head -1)" = 30 ] || fail "fps"

# bad plans: exit 1, a clear message, no output
expect_refused() { # file fragment
  rm -f "$WORK/bad.bvh" "$WORK/bad.json"
  set +e
  "$MOTIONC" synth "$1" --model "$WORK/small.model" -o "$WORK/bad.bvh" 2> "$WORK/err.txt"
  rc=$?
  set -e
  cat "$WORK/err.txt"
  [ "$rc" = 1 ] || fail "$1: exit $rc"
  grep -q "$2" "$WORK/err.txt" || fail "$1: message lacks '$2'"
  [ ! -e "$WORK/bad.bvh" ] && [ ! -e "$WORK/bad.json" ] || fail "$1: output written"
}
head='{"format": "motionc-ir", "version": 1, "units": "cm", "up": "y", "actions": ['
echo "$head"'{"action": "dance"}]}' > "$WORK/unknown.json"
expect_refused "$WORK/unknown.json" "unknown.json:1:"
echo "$head"'{"action": "pick", "hand": "right", "constraints": [{"type": "keyframe", "joint": "Tail", "label": "contact", "position": [0, 140, 60]}]}]}' > "$WORK/joint.json"
expect_refused "$WORK/joint.json" 'joint "Tail" is not in the skeleton'
echo "$head"'{"action": "walk", "constraints": [{"type": "trajectory", "joint": "Hips", "points": []}]}]}' > "$WORK/empty.json"
expect_refused "$WORK/empty.json" "empty trajectory"
echo "$head"'{"action": "screw", "hand": "right", "params": {"turns": 2}, "constraints": [{"type": "keyframe", "joint": "Head", "label": "contact", "position": [0, 100, 50]}]}]}' > "$WORK/screw.json"
expect_refused "$WORK/screw.json" "screw takes keyframes on the hands only, not on Head"
# composed actions synthesise: the sidecar says what was composed
echo "$head"'{"action": "screw", "hand": "right", "params": {"turns": 2}, "constraints": [{"type": "keyframe", "joint": "Hand_R", "label": "contact", "position": [-15, 100, 45]}]}]}' > "$WORK/screw_in.json"
"$MOTIONC" synth "$WORK/screw_in.json" --model "$WORK/small.model" -o "$WORK/screw_ok.bvh"
grep -q '"composition": "reach and retrieve: captured pickRight primitives; screw: composed' "$WORK/screw_ok.json" \
  || fail "screw: no composition in the sidecar"
echo "ok"
