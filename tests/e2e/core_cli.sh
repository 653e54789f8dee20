#!/usr/bin/env bash
# End-to-end: motionc info / convert on real capture and on bad input.
set -euo pipefail
: "${MOTIONC:?}" "${MOCAP_DIR:?}" "${WORK:?}"
fail() { echo "FAIL: $*"; exit 1; }
field() { sed -n "s/^$1: *//p" "$2" | head -1; }

bandai="$MOCAP_DIR/bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh"
amc="$MOCAP_DIR/hdm05/grabHighR/HDM_bd_grabHighR_001_120.amc"
asf="$MOCAP_DIR/hdm05/asf/HDM_bd.asf"

# info on a Bandai-Namco BVH
"$MOTIONC" info "$bandai" > "$WORK/info.txt"
cat "$WORK/info.txt"
[ "$(field fps "$WORK/info.txt")" = 30 ] || fail "fps"
frames=$(grep -c . <(sed -n '/^MOTION/,$p' "$bandai" | tail -n +4))
[ "$(field frames "$WORK/info.txt")" = "$frames" ] || fail "frames: want $frames"
height=$(field height "$WORK/info.txt" | cut -d' ' -f1)
awk -v h="$height" 'BEGIN { exit !(h > 120 && h < 200) }' || fail "implausible height $height"

# AMC -> BVH at 30 fps; figure height survives the conversion
"$MOTIONC" info "$amc" --asf "$asf" > "$WORK/amc.txt"
"$MOTIONC" convert "$amc" --asf "$asf" --fps 30 -o "$WORK/grab.bvh"
"$MOTIONC" info "$WORK/grab.bvh" > "$WORK/grab.txt"
cat "$WORK/amc.txt" "$WORK/grab.txt"
[ "$(field fps "$WORK/grab.txt")" = 30 ] || fail "resampled fps"
h1=$(field height "$WORK/amc.txt" | cut -d' ' -f1); h2=$(field height "$WORK/grab.txt" | cut -d' ' -f1)
awk -v a="$h1" -v b="$h2" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d < 1.0 && a > 150) }' \
  || fail "height $h1 vs $h2"
d1=$(field duration "$WORK/amc.txt" | cut -d' ' -f1); d2=$(field duration "$WORK/grab.txt" | cut -d' ' -f1)
awk -v a="$d1" -v b="$d2" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d < 0.05) }' || fail "duration $d1 vs $d2"

# converting twice gives the same bytes
"$MOTIONC" convert "$amc" --asf "$asf" --fps 30 -o "$WORK/grab2.bvh"
cmp "$WORK/grab.bvh" "$WORK/grab2.bvh" || fail "convert is not deterministic"

# retarget the HDM05 reach onto the Bandai-Namco skeleton: 22 joints, feet on the floor
"$MOTIONC" convert "$amc" --asf "$asf" --fps 30 --retarget "$bandai" --map examples/models/hdm05_to_bandai.map \
  -o "$WORK/grab_bandai.bvh"
"$MOTIONC" info "$WORK/grab_bandai.bvh" > "$WORK/rt.txt"
cat "$WORK/rt.txt"
[ "$(field joints "$WORK/rt.txt" | cut -d' ' -f1)" = 22 ] || fail "retargeted joint count"
[ "$(field frames "$WORK/rt.txt")" = "$(field frames "$WORK/grab.txt")" ] || fail "retargeted frame count"
lowest=$(field bbox "$WORK/rt.txt" | awk '{print $3}')
awk -v y="$lowest" 'BEGIN { exit !(y > -1 && y < 8) }' || fail "retargeted feet not on the floor (lowest $lowest)"

# malformed input: one located error, exit 1, no output file left behind
head -c 3000 "$bandai" > "$WORK/truncated.bvh"
set +e
"$MOTIONC" convert "$WORK/truncated.bvh" -o "$WORK/out.bvh" 2> "$WORK/err.txt"; rc=$?
set -e
cat "$WORK/err.txt"
[ "$rc" = 1 ] || fail "exit $rc for malformed input"
grep -Eq "^$WORK/truncated.bvh:[0-9]+:[0-9]+: error: " "$WORK/err.txt" || fail "diagnostic format"
[ "$(grep -c "error:" "$WORK/err.txt")" -eq 1 ] || fail "more than one message"
[ ! -e "$WORK/out.bvh" ] || fail "output written despite error"
ls "$WORK" | grep -q tmp && fail "temporary file left behind"

# usage errors exit 2
set +e
"$MOTIONC" convert "$bandai" 2>/dev/null; rc1=$?
"$MOTIONC" frobnicate 2>/dev/null; rc2=$?
"$MOTIONC" info 2>/dev/null; rc3=$?
set -e
[ "$rc1$rc2$rc3" = 222 ] || fail "usage exit codes $rc1 $rc2 $rc3"
"$MOTIONC" convert --help | grep -q retarget || fail "convert --help"
echo "core_cli ok"
