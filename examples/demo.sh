#!/usr/bin/env bash
# make demo: runs the motion core on real capture — converts an HDM05 reach
# (ASF/AMC, 120 fps) to a 30 fps BVH in build/demo/ and describes both.
set -euo pipefail
motionc=$1 mocap=$2
out=build/demo
mkdir -p "$out"
amc="$mocap/hdm05/grabHighR/HDM_bd_grabHighR_001_120.amc"
asf="$mocap/hdm05/asf/HDM_bd.asf"
echo "== $amc"
"$motionc" info "$amc" --asf "$asf"
"$motionc" convert "$amc" --asf "$asf" --fps 30 -o "$out/grabHighR_bd_001.bvh"
echo "== $out/grabHighR_bd_001.bvh"
"$motionc" info "$out/grabHighR_bd_001.bvh"
