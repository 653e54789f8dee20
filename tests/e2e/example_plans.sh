#!/usr/bin/env bash
# End-to-end: both example workplaces' plans, which use every elementary
# action, compile to motion with the default model trained here from the
# capture (examples/models/default.train): exit 0, no warning, every keyframe
# within 2 cm of its target and every hips path end within 5 cm (the
# sidecar's errors, checked again by forward kinematics in motionc eval), and
# a note on each instruction whose motion was composed.
set -euo pipefail
: "${MOTIONC:?}" "${MOCAP_DIR:?}" "${WORK:?}"
source "$(dirname "${BASH_SOURCE[0]}")/../support/e2e_lib.sh"
model=${BUILD:-build}/models/default.model
if [ ! -s "$model" ]; then
  model=$WORK/default.model
  "$MOTIONC" train examples/models/default.train -o "$model" --mocap "$MOCAP_DIR" --quiet
fi
for ex in pick-place-cell screw-station; do
  "$MOTIONC" kb load "examples/$ex/scene.sql" -o "$WORK/$ex.db"
  "$MOTIONC" compile "examples/$ex/plan.wi" --scene "$WORK/$ex.db" --model "$model" -o "$WORK/$ex.bvh" \
    2> "$WORK/$ex.err" || { cat "$WORK/$ex.err"; fail "$ex: compile"; }
  cat "$WORK/$ex.err"
  ! grep -q "warning:" "$WORK/$ex.err" || fail "$ex: warnings"
  for action in walk carry pick place insert screw transfer look_at sidestep turn wait; do
    grep -q "\"action\": \"$action\"" "$WORK/$ex.json" || fail "$ex: no $action in the sidecar"
  done
  grep -q "note: screw: reach and retrieve: captured" "$WORK/$ex.err" || fail "$ex: no composition note for screw"
  grep -q "note: turn: composed: " "$WORK/$ex.err" || fail "$ex: no composition note for turn"
  "$MOTIONC" eval "$WORK/$ex.bvh" --sidecar "$WORK/$ex.json" > "$WORK/$ex.eval"
  # eval recomputes each constraint by forward kinematics of the written BVH
  awk -v ex="$ex" '/^action [0-9]+ / { act = $3 }
                   / keyframe .* error / { e = $(NF - 4) + 0; if (e > 2.0) { print ex ": " $0; bad = 1 } }
                   / trajectory .* error / && (act == "walk" || act == "carry") {
                     e = $(NF - 4) + 0; if (e > 5.0) { print ex ": " act " " $0; bad = 1 } }
                   END { exit bad }' "$WORK/$ex.eval" || fail "$ex: a constraint missed"
done
echo "example plans: ok"
