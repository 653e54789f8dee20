#!/usr/bin/env bash
# bench_batch — `motionc compile PLANS --out-dir DIR -j N` on the two example
# workplaces: every example plan (every elementary action, composed ones
# included) and shorter plans (three copies of each).  Figures per batch, -j1
# against -j2: time per plan, frames/s; and the example plan's own.  The
# default model is trained first into a scratch directory (about 10 s).
# Environment: MOTIONC, MOCAP_DIR.  Figures only; fails only when a run breaks.
set -euo pipefail
: "${MOTIONC:?}" "${MOCAP_DIR:?}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/../support/e2e_lib.sh"

"$MOTIONC" train examples/models/default.train -o "$work/default.model" --mocap "$MOCAP_DIR" --quiet

cell=$work/pick-place-cell station=$work/screw-station
mkdir -p "$cell" "$station"
cp examples/pick-place-cell/plan.wi "$cell/example.wi"
cp examples/screw-station/plan.wi "$station/example.wi"
write_cell_plans "$cell"
cat > "$cell/bins.wi" <<'EOF'
walk to bin 1 via the aisle.
pick up the bolt M6 from bin 1 with the right hand.
put it on the middle shelf.
wait 1 s.
walk to the aisle.
EOF
cat > "$cell/top.wi" <<'EOF'
walk to the rack via the aisle facing the top shelf.
pick the small box from the top shelf.
put it on the bottom shelf.
walk to the entrance via the aisle facing 0°.
EOF
write_station_plan "$station"
cat > "$station/tool.wi" <<'EOF'
walk to the tool holder.
pick the screwdriver with the right hand.
put it on the tool holder.
wait 1 s.
EOF
cat > "$station/trolley.wi" <<'EOF'
walk to the trolley via the aisle.
walk to the tool holder.
pick the screwdriver with the right hand.
put it on the tool holder.
walk to the door via the aisle facing 180°.
EOF

# three copies of each plan that synthesises: enough plans for -j2 to use both cores
for f in "$cell"/*.wi "$station"/*.wi; do
  case $f in */example.wi) continue ;; esac
  for k in 2 3; do cp "$f" "${f%.wi}-$k.wi"; done
done
for ex in pick-place-cell screw-station; do
  "$MOTIONC" kb load "examples/$ex/scene.sql" -o "$work/$ex.db"
done

cd "$work" # plans by their short names in the summaries
for ex in pick-place-cell screw-station; do
  dir=$ex
  for j in 1 2; do
    out=out-$ex-$j
    set +e
    "$MOTIONC" compile "$dir"/*.wi --scene "$work/$ex.db" --model "$work/default.model" --out-dir "$out" -j "$j" \
      > "$out.txt" 2> "$out.err"
    rc=$?
    set -e
    [ "$rc" -le 1 ] || { cat "$out.err"; exit 1; }
    if [ "$j" = 1 ]; then
      echo "-- $ex (-j1)"
      cat "$out.txt"
      grep -m1 "^$dir/example.wi:[0-9]*:[0-9]*: error:" "$out.err" | sed "s|^$dir/|example plan failed: |" || true
      grep "^$dir/example.wi " "$out.txt" | awk '{ printf "example plan: %d frames in %s s: %.0f frames/s\n", $3, $6, $3 / $6 }' || true
    fi
    # the summary's ok rows: frames and time taken; its last line: the wall time
    awk -v ex="$ex" -v j="$j" '
      $2 == "ok" { n++; frames += $3; motion += $4; t += $6 }
      $2 == "failed" { failed++ }
      / plans?: / { wall = $(NF - 3) }
      END {
        printf "%s -j%d: %d ok, %d failed; %d frames (%.1f s of motion) in %.2f s wall: %.3f s per ok plan, %.0f frames/s\n",
               ex, j, n, failed, frames, motion, wall, (n ? t / n : 0), (wall > 0 ? frames / wall : 0)
      }' "$out.txt"
  done
done
