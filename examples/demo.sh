#!/usr/bin/env bash
# make demo: the whole pipeline on real capture.
#   1. motion core: an HDM05 reach (ASF/AMC, 120 fps) described and converted to 30 fps BVH;
#   2. scene knowledge base: the pick-and-place cell loaded from SQL;
#   3. compiler + synthesis: examples/pick-place-cell/sort.wi compiled with the default
#      model to build/demo/sort.bvh + sort.json, then measured (eval) and drawn (render).
set -euo pipefail
motionc=$1 mocap=$2 model=$3
out=build/demo
mkdir -p "$out"
amc="$mocap/hdm05/grabHighR/HDM_bd_grabHighR_001_120.amc"
asf="$mocap/hdm05/asf/HDM_bd.asf"
echo "== motion core: $amc"
"$motionc" info "$amc" --asf "$asf"
"$motionc" convert "$amc" --asf "$asf" --fps 30 -o "$out/grabHighR_bd_001.bvh"

echo "== scene: examples/pick-place-cell/scene.sql"
"$motionc" kb load examples/pick-place-cell/scene.sql -o "$out/cell.db"

echo "== compile: examples/pick-place-cell/sort.wi"
cat examples/pick-place-cell/sort.wi
"$motionc" compile examples/pick-place-cell/sort.wi --scene "$out/cell.db" --model "$model" -o "$out/sort.bvh"
"$motionc" eval "$out/sort.bvh" --sidecar "$out/sort.json" | sed -n '1p;/^action/,$p'
"$motionc" render "$out/sort.bvh" --sidecar "$out/sort.json" -o "$out/sort.png"
echo "== wrote $out/sort.bvh, $out/sort.json (actions, keyframes, constraint errors) and $out/sort.png"
