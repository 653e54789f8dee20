#!/usr/bin/env bash
# End-to-end: motionc diff / eval / render on real capture and on BVH files
# derived here (converted, then perturbed by editing frame values).
set -euo pipefail
: "${MOTIONC:?}" "${MOCAP_DIR:?}" "${WORK:?}"
fail() { echo "FAIL: $*"; exit 1; }
# fontconfig keeps its parsed configuration for the life of the process; not ours to free
printf 'leak:libfontconfig\n' > "$WORK/lsan.supp"
export LSAN_OPTIONS="suppressions=$WORK/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"

bandai="$MOCAP_DIR/bandai-namco-research-motiondataset/dataset-2"
walk="$bandai/dataset-2_walk_normal_001.bvh"
turn="$bandai/dataset-2_walk-turn-left_normal_001.bvh"

run() { set +e; "$@" > "$WORK/out.txt" 2> "$WORK/err.txt"; rc=$?; set -e; }

# Adds DELTA to the channel CHAN (0-based within the joint) of JOINT from frame FROM on.
perturb() { # in out joint chan from delta
  awk -v joint="$3" -v chan="$4" -v from="$5" -v delta="$6" '
    !motion && ($1 == "ROOT" || $1 == "JOINT") { if ($2 == joint) col = ncol + chan + 1 }
    !motion && $1 == "CHANNELS" { ncol += $2 }
    motion && frames_seen { if (f >= from) { $col = sprintf("%.6f", $col + delta) } f++; print; next }
    /^Frame Time/ { frames_seen = 1 }
    /^MOTION/ { motion = 1 }
    { print }' "$1" > "$2"
}

# ---------------------------------------------------------------- diff
"$MOTIONC" convert "$walk" -o "$WORK/a.bvh"
run "$MOTIONC" diff "$walk" "$WORK/a.bvh"
cat "$WORK/out.txt" | head -8
[ "$rc" = 0 ] || fail "diff of a file with its conversion: exit $rc"
run "$MOTIONC" diff "$WORK/a.bvh" "$WORK/a.bvh"
[ "$rc" = 0 ] || fail "diff with itself: exit $rc"
grep -q "^max error: 0.000 cm" "$WORK/out.txt" || fail "self diff not zero"

# LowerArm_L's Xposition +2 cm from frame 10 on (Bandai joints all have 6 channels, positions first)
perturb "$WORK/a.bvh" "$WORK/b.bvh" LowerArm_L 0 10 2
run "$MOTIONC" diff "$WORK/a.bvh" "$WORK/b.bvh"
cat "$WORK/out.txt" | head -8
[ "$rc" = 1 ] || fail "perturbed copy: exit $rc"
grep -q "^first over tolerance: frame 10, joint LowerArm_L$" "$WORK/out.txt" || fail "first frame/joint"
grep -Eq "^max error: 2\.000 cm" "$WORK/out.txt" || fail "max error"
run "$MOTIONC" diff "$WORK/a.bvh" "$WORK/b.bvh" --tol 25mm
[ "$rc" = 0 ] || fail "2 cm shift within 25 mm: exit $rc"
run "$MOTIONC" diff "$WORK/a.bvh" "$WORK/b.bvh" --tol 0.01m --json
[ "$rc" = 1 ] || fail "json exit $rc"
grep -q '"first_over": {"frame": 10, "joint": "LowerArm_L"}' "$WORK/out.txt" || fail "json first_over"
grep -q '"same": false' "$WORK/out.txt" || fail "json same"

# fewer frames: reported and a difference even though the common frames agree
frames=$(sed -n 's/^Frames: *//p' "$WORK/a.bvh")
awk -v n=$((frames - 5)) '/^Frames:/ { print "Frames: " n; next } { print }' "$WORK/a.bvh" | head -n -5 > "$WORK/short.bvh"
run "$MOTIONC" diff "$WORK/a.bvh" "$WORK/short.bvh"
[ "$rc" = 1 ] || fail "frame count: exit $rc"
grep -q "DIFFERENT frame counts" "$WORK/out.txt" || fail "frame count not reported"
grep -q "first over tolerance: none" "$WORK/out.txt" || fail "common range should agree"

# different skeletons: one error naming the joint
sed 's/JOINT Head$/JOINT Skull/; s/JOINT Head\r$/JOINT Skull/' "$WORK/a.bvh" > "$WORK/skull.bvh"
run "$MOTIONC" diff "$WORK/a.bvh" "$WORK/skull.bvh"
cat "$WORK/err.txt"
[ "$rc" = 1 ] || fail "skeleton mismatch: exit $rc"
grep -q "error: skeletons differ: joint 'Head'" "$WORK/err.txt" || fail "mismatch message"
[ ! -s "$WORK/out.txt" ] || fail "report printed despite error"

# usage
for args in "" "$WORK/a.bvh" "$WORK/a.bvh $WORK/b.bvh --tol 1km" "$WORK/a.bvh $WORK/b.bvh --frob"; do
  run "$MOTIONC" diff $args
  [ "$rc" = 2 ] || fail "diff $args: exit $rc, want 2"
done

# ---------------------------------------------------------------- eval
# the Bandai-Namco straight walks: per clip the ankles' and toes' slide; the medians are the dataset's own figure
: > "$WORK/slides.txt"
for f in "$bandai"/dataset-2_walk_*_[0-9]*.bvh; do
  "$MOTIONC" eval --json "$f" > "$WORK/e.json"
  ankle=$(sed -n 's/^  "slide_cm_s": \([^,]*\),$/\1/p' "$WORK/e.json")
  toes=$(grep '"toe": true' "$WORK/e.json" | sed 's/.*"slide_cm_s": \([^,]*\),.*/\1/' | awk '{ s += $1 } END { print s / NR }')
  pen=$(sed -n 's/.*"max_penetration_cm": \([^,]*\),.*/\1/p' "$WORK/e.json")
  spikes=$(sed -n 's/^    "spike_count": \([0-9]*\),$/\1/p' "$WORK/e.json")
  echo "$ankle $toes $pen $spikes" >> "$WORK/slides.txt"
done
median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2) }'; }
n=$(wc -l < "$WORK/slides.txt")
ankle_med=$(cut -d' ' -f1 "$WORK/slides.txt" | median)
toes_med=$(cut -d' ' -f2 "$WORK/slides.txt" | median)
echo "Bandai-Namco straight walks ($n clips): median planted-foot slide: ankles $ankle_med cm/s, toes $toes_med cm/s"
[ "$n" -ge 100 ] || fail "walk clips found: $n"
awk -v a="$ankle_med" -v t="$toes_med" 'BEGIN { exit !(a > 10 && a < 40 && t > 0.5 && t < 10 && t < a) }' \
  || fail "implausible slide medians $ankle_med $toes_med"
awk '$3 > 0.5 || $4 > 0 { bad++ } END { exit bad > 0 }' "$WORK/slides.txt" || fail "penetration or spikes in captured walks"

# a seam: the whole body jumps 10 cm from frame 100 on -> spike at frame 99/100
perturb "$WORK/a.bvh" "$WORK/seam.bvh" joint_Root 2 100 10
"$MOTIONC" eval "$WORK/seam.bvh" > "$WORK/seam.txt"
grep -Eq "[12] spike frame\(s\): (99|100)( 100)?$" "$WORK/seam.txt" || { cat "$WORK/seam.txt"; fail "seam spike"; }

# joint limits against a standing pose; a forearm turned 120 degrees more (Xrotation channel) from frame 50 on
stand="$bandai/dataset-2_raise-up-right-hand_normal_001.bvh"
"$MOTIONC" eval "$WORK/a.bvh" --limits-ref "$stand" > "$WORK/lim0.txt"
perturb "$WORK/a.bvh" "$WORK/twist.bvh" LowerArm_L 4 50 120
"$MOTIONC" eval "$WORK/twist.bvh" --limits-ref "$stand" > "$WORK/lim1.txt"
grep -A30 "^joint limits" "$WORK/lim1.txt" | grep -v "^action"
read -r nlim flim < <(sed -n 's/^  LowerArm_L  *\([0-9]*\) frames, worst [0-9.]* deg [a-z]* at frame \([0-9]*\)$/\1 \2/p' "$WORK/lim1.txt")
[ "${nlim:-0}" -ge $((frames - 50)) ] && [ "${flim:-0}" -ge 50 ] || fail "turned forearm: '${nlim:-} ${flim:-}'"
grep -q '"limits": {"frames": ' <("$MOTIONC" eval --json "$WORK/twist.bvh" --limits-ref "$stand") || fail "limits json"
run "$MOTIONC" eval "$WORK/a.bvh" --limits-ref "$WORK/skull.bvh"
[ "$rc" = 1 ] && grep -q "skull.bvh: error: reference pose lacks joint 'Head'" "$WORK/err.txt" || fail "bad limits ref"

# a sidecar derived for the turn clip: two actions, a hips and a hand constraint
tframes=$(sed -n 's/^Frames:[[:space:]]*//p' "$turn" | tr -d '\r')
cat > "$WORK/turn.json" <<JSON
{
  "format": "motionc-sidecar", "version": 1, "ir": "", "model": {"file": "", "fps": 30, "joints": 22},
  "seed": 1, "frames": $tframes,
  "actions": [
    {"index": 0, "action": "walk", "hand": "none", "frames": [0, 59], "primitives": [], "labels": [], "events": [],
     "constraints": [{"index": 0, "type": "trajectory", "joint": "Hips", "frame": 59, "target": [60, null, 110],
                      "achieved": [0, 0, 0], "error_cm": 0}]},
    {"index": 1, "action": "pick", "hand": "right", "frames": [60, $((tframes - 1))], "primitives": [],
     "labels": [{"label": "contact", "frame": 80}], "events": [],
     "constraints": [{"index": 0, "type": "keyframe", "joint": "Hand_R", "label": "contact", "frame": 80,
                      "target": [90, 100, 120], "achieved": [0, 0, 0], "error_cm": 0}]}
  ]
}
JSON
"$MOTIONC" eval "$turn" --sidecar "$WORK/turn.json" > "$WORK/turn.txt"
cat "$WORK/turn.txt" | tail -5
grep -q "^action 0 walk (none): frames 0-59, 2.000 s" "$WORK/turn.txt" || fail "action duration"
grep -q "^  constraint 0 keyframe Hand_R contact at frame 80: error [0-9.]* cm" "$WORK/turn.txt" || fail "constraint"
sed 's/"frames": [0-9]*,/"frames": 5,/' "$WORK/turn.json" > "$WORK/bad.json"
run "$MOTIONC" eval "$turn" --sidecar "$WORK/bad.json"
[ "$rc" = 1 ] || fail "sidecar for other frames: exit $rc"
grep -q "bad.json: error: sidecar is for 5 frames" "$WORK/err.txt" || fail "sidecar mismatch message"

# timing from sidecars beside the BVH files (X.json next to X.bvh), or given with --sidecar-a/--sidecar-b
cp "$turn" "$WORK/t1.bvh"; cp "$turn" "$WORK/t2.bvh"; cp "$WORK/turn.json" "$WORK/t1.json"
sed 's/"frames": \[0, 59\]/"frames": [0, 61]/; s/"frames": \[60,/"frames": [62,/; s/"frame": 80}/"frame": 83}/' \
  "$WORK/turn.json" > "$WORK/t2.json"
run "$MOTIONC" diff "$WORK/t1.bvh" "$WORK/t2.bvh"
tail -5 "$WORK/out.txt"
[ "$rc" = 1 ] || fail "timing difference: exit $rc"
grep -q "^  #1 pick right  *frames 60-101 vs 62-101 (start +2, end +0)$" "$WORK/out.txt" || fail "action timing"
grep -q "^  #1 pick: contact  *frame 80 vs 83 (+3)$" "$WORK/out.txt" || fail "label timing"
run "$MOTIONC" diff "$WORK/t1.bvh" "$WORK/t2.bvh" --frame-tol 3
[ "$rc" = 0 ] || fail "timing within 3 frames: exit $rc"
run "$MOTIONC" diff "$WORK/t1.bvh" "$WORK/t2.bvh" --sidecar-a "$WORK/t1.json" --sidecar-b "$WORK/t1.json" --json
[ "$rc" = 0 ] && grep -q '"timing": {"same": true' "$WORK/out.txt" || fail "--sidecar-a/-b: exit $rc"
rm "$WORK/t2.json"
run "$MOTIONC" diff "$WORK/t1.bvh" "$WORK/t2.bvh"
[ "$rc" = 0 ] && grep -q "only .*t1.json has a sidecar" "$WORK/err.txt" || fail "one sidecar: exit $rc"

# ---------------------------------------------------------------- render
"$MOTIONC" render "$turn" -o "$WORK/turn.png" --sidecar "$WORK/turn.json"
"$MOTIONC" render "$turn" -o "$WORK/turn2.png" --sidecar "$WORK/turn.json"
"$MOTIONC" render "$walk" -o "$WORK/walk.png" --every 10
[ "$(head -c 8 "$WORK/turn.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "PNG magic"
size=$(wc -c < "$WORK/turn.png")
[ "$size" -gt 50000 ] && [ "$size" -lt 5000000 ] || fail "PNG size $size"
cmp "$WORK/turn.png" "$WORK/turn2.png" || fail "render is not deterministic"
cmp -s "$WORK/turn.png" "$WORK/walk.png" && fail "different motions, same picture"
# PNG header: width 1630, height grows with the rows of panels (28 panels in 3 rows vs 7 in 1)
dims() { od -An -tu1 -j16 -N8 "$1" | awk '{ print $1*16777216 + $2*65536 + $3*256 + $4, $5*16777216 + $6*65536 + $7*256 + $8 }'; }
read -r w1 h1 < <(dims "$WORK/walk.png")
read -r w2 h2 < <(dims "$WORK/turn.png")
[ "$w1" = 1630 ] && [ "$w2" = 1630 ] && [ "$h1" -gt "$h2" ] || fail "PNG dimensions ${w1}x${h1} ${w2}x${h2}"
run "$MOTIONC" render "$turn" -o "$WORK/bad.png" --sidecar "$WORK/bad.json"
[ "$rc" = 1 ] && [ ! -e "$WORK/bad.png" ] || fail "render with a bad sidecar: exit $rc or output left"
run "$MOTIONC" render "$walk" -o "$WORK/few.png" --every 1
[ "$rc" = 1 ] && [ ! -e "$WORK/few.png" ] || fail "too many panels: exit $rc"
for args in "$walk" "$walk -o $WORK/x.png --every 0" "-o $WORK/x.png"; do
  run "$MOTIONC" render $args
  [ "$rc" = 2 ] || fail "render $args: exit $rc, want 2"
done
ls "$WORK" | grep -q tmp && fail "temporary file left behind"
echo "review_tools ok"
