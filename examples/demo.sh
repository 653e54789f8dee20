#!/usr/bin/env bash
# make demo: the whole pipeline on real capture.
#   1. motion core: an HDM05 reach (ASF/AMC, 120 fps) described and converted to 30 fps BVH;
#   2. scene knowledge base: both example workplaces loaded from SQL;
#   3. compiler + synthesis: each workplace's plan.wi (every elementary action, the
#      composed ones included) compiled with the default model to build/demo/WORKPLACE.bvh
#      + .json, then measured (eval, seams against the model's own) and drawn (render).
set -euo pipefail
motionc=$1 mocap=$2 model=$3
out=build/demo
mkdir -p "$out"
amc="$mocap/hdm05/grabHighR/HDM_bd_grabHighR_001_120.amc"
asf="$mocap/hdm05/asf/HDM_bd.asf"
echo "== motion core: $amc"
"$motionc" info "$amc" --asf "$asf"
"$motionc" convert "$amc" --asf "$asf" --fps 30 -o "$out/grabHighR_bd_001.bvh"

for ex in pick-place-cell screw-station; do
  echo "== scene: examples/$ex/scene.sql"
  "$motionc" kb load "examples/$ex/scene.sql" -o "$out/$ex.db"
  echo "== compile: examples/$ex/plan.wi"
  cat "examples/$ex/plan.wi"
  "$motionc" compile "examples/$ex/plan.wi" --scene "$out/$ex.db" --model "$model" -o "$out/$ex.bvh"
  "$motionc" eval "$out/$ex.bvh" --sidecar "$out/$ex.json" --model "$model" | sed -n '1p;/^action/,$p'
  "$motionc" render "$out/$ex.bvh" --sidecar "$out/$ex.json" -o "$out/$ex.png"
  echo "== wrote $out/$ex.bvh, $out/$ex.json (actions, keyframes, constraint errors, what was composed) and $out/$ex.png"
done
