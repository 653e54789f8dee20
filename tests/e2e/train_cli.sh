#!/usr/bin/env bash
# End-to-end: motionc train / model-info / sample on a few real clips, and bad input.
set -euo pipefail
: "${MOTIONC:?}" "${MOCAP_DIR:?}" "${WORK:?}"
source "$(dirname "${BASH_SOURCE[0]}")/../support/e2e_lib.sh"
{
  manifest_head
  cat <<MANIFEST
min_samples 3
gmm_kmax 3
action walk walk
action pick reach
source walks
  format bvh
  files $BANDAI/dataset-2_walk_normal_00[1-2].bvh
  action walk
MANIFEST
  hdm05_source grabs "hdm05/grabHighR/HDM_bd_grabHighR_00[1-4]_120.amc" pick
} > "$WORK/small.train"

# training reports every primitive and writes a model
"$MOTIONC" train "$WORK/small.train" -o "$WORK/small.model" > "$WORK/report.txt"
cat "$WORK/report.txt"
grep -q '^walk_leftStance ' "$WORK/report.txt" || fail "report lacks walk_leftStance"
grep -q '^primitives without data:' "$WORK/report.txt" || fail "report lacks the no-data line"
[ -s "$WORK/small.model" ] || fail "no model written"

# Table 1: samples, latent dimension, AIC, K and log-likelihood per primitive
"$MOTIONC" model-info "$WORK/small.model" --graph > "$WORK/info.txt"
cat "$WORK/info.txt"
grep -q '^pickRight_reach .* start ' "$WORK/info.txt" || fail "model-info lacks pickRight_reach"
grep -q '^edge walk_leftStance -> walk_rightStance$' "$WORK/info.txt" || fail "no leftStance -> rightStance edge"

# sampling is deterministic per seed and writes a BVH on the model skeleton
"$MOTIONC" sample "$WORK/small.model" walk_leftStance -n 3 --seed 4 -o "$WORK/a.bvh"
"$MOTIONC" sample "$WORK/small.model" walk_leftStance -n 3 --seed 4 -o "$WORK/b.bvh"
"$MOTIONC" sample "$WORK/small.model" walk_leftStance -n 3 --seed 5 -o "$WORK/c.bvh"
cmp -s "$WORK/a.bvh" "$WORK/b.bvh" || fail "same seed, different motion"
! cmp -s "$WORK/a.bvh" "$WORK/c.bvh" || fail "different seeds, same motion"
"$MOTIONC" info "$WORK/a.bvh" | grep -q '^joints: *22 ' || fail "sample is not on the 22-joint skeleton"

# errors: unknown primitive, corrupt model, bad data -> message naming the file, exit 1, no output
set +e
"$MOTIONC" sample "$WORK/small.model" walk_flying -n 1 --seed 1 -o "$WORK/x.bvh" 2> "$WORK/err1.txt"; rc1=$?
head -c 20000 "$WORK/small.model" > "$WORK/cut.model"
"$MOTIONC" model-info "$WORK/cut.model" 2> "$WORK/err2.txt"; rc2=$?
printf 'HIERARCHY\nROOT' > "$WORK/broken.bvh"
sed "s|^source walks|source broken\n  format bvh\n  files $WORK/broken.bvh\n  action walk\nsource walks|" \
  "$WORK/small.train" > "$WORK/broken.train"
"$MOTIONC" train "$WORK/broken.train" -o "$WORK/broken.model" > /dev/null 2> "$WORK/err3.txt"; rc3=$?
set -e
cat "$WORK/err1.txt" "$WORK/err2.txt" "$WORK/err3.txt"
[ "$rc1" = 1 ] && grep -q "walk_flying" "$WORK/err1.txt" && [ ! -e "$WORK/x.bvh" ] || fail "unknown primitive"
[ "$rc2" = 1 ] && grep -q "cut.model" "$WORK/err2.txt" || fail "corrupt model"
[ "$rc3" = 1 ] && grep -q "broken.bvh" "$WORK/err3.txt" && [ ! -e "$WORK/broken.model" ] || fail "broken data"
echo "train_cli: ok"
