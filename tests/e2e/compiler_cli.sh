#!/usr/bin/env bash
# End-to-end: motionc kb load / check / compile --emit=ir on the example
# workplaces, located errors with exit code 1, usage errors with 2, and no
# output file left behind by a failed run.
set -euo pipefail
: "${MOTIONC:?}" "${WORK:?}"
fail() { echo "FAIL: $*"; exit 1; }
expect_rc() { # expect_rc WANT CMD... : runs CMD, stderr to $WORK/err.txt
  local want=$1; shift
  set +e; "$@" 2> "$WORK/err.txt"; local rc=$?; set -e
  cat "$WORK/err.txt"
  [ "$rc" = "$want" ] || fail "'$*' exited $rc, want $want"
}

for ex in pick-place-cell screw-station; do
  dir=examples/$ex
  "$MOTIONC" kb load "$dir/scene.sql" -o "$WORK/$ex.db" || fail "$ex: kb load"
  [ -s "$WORK/$ex.db" ] || fail "$ex: no database"
  "$MOTIONC" check "$dir/plan.wi" --scene "$WORK/$ex.db" 2> "$WORK/check.txt" || fail "$ex: check"
  cat "$WORK/check.txt"
  ! grep -q 'error\|warning' "$WORK/check.txt" || fail "$ex: check reported problems"
  "$MOTIONC" compile "$dir/plan.wi" --scene "$WORK/$ex.db" --emit=ir -o "$WORK/$ex.json" || fail "$ex: compile"
  grep -q '"format": "motionc-ir"' "$WORK/$ex.json" || fail "$ex: not IR"
  for action in walk carry pick place insert screw transfer look_at sidestep turn wait; do
    grep -q "\"action\": \"$action\"" "$WORK/$ex.json" || fail "$ex: no $action action"
  done
  "$MOTIONC" compile "$dir/plan.wi" --scene "$WORK/$ex.db" --emit=ir | cmp - "$WORK/$ex.json" \
    || fail "$ex: compile is not deterministic (or stdout differs from -o)"
done
# the instruction's line travels with its action
grep -q '"line": 27, "column": 1, "text": "carry it to the conveyor."' "$WORK/pick-place-cell.json" \
  || fail "carry action lost its source line"

# compile stops early at the stage --emit names
"$MOTIONC" compile examples/screw-station/plan.wi --emit=ast > "$WORK/ast.txt" || fail "emit ast"
grep -q '^  (screw ' "$WORK/ast.txt" || fail "ast lacks the screw instruction"
"$MOTIONC" compile examples/screw-station/plan.wi --emit=tokens > "$WORK/tokens.txt" || fail "emit tokens"
grep -q " EOF$" "$WORK/tokens.txt" || fail "tokens end without EOF"

# a semantic error: located message, exit 1, no output
cat > "$WORK/bad.wi" <<'PLAN'
scene "screw station".
walk to the assembly tabel.
pick the housing with the left hand.
screw bolt 1 into the housing using the bearing.
PLAN
expect_rc 1 "$MOTIONC" compile "$WORK/bad.wi" --scene "$WORK/screw-station.db" --emit=ir -o "$WORK/bad.json"
grep -qF "bad.wi:2:9: error: unknown object or place 'the assembly tabel'; did you mean 'assembly table'?" \
  "$WORK/err.txt" || fail "did-you-mean"
grep -qF "  walk to the assembly tabel." "$WORK/err.txt" || fail "source line"
grep -qF "bad.wi:4:37: error: 'bearing' is not a tool" "$WORK/err.txt" || fail "not a tool"
[ ! -e "$WORK/bad.json" ] || fail "output written despite errors"
expect_rc 1 "$MOTIONC" check "$WORK/bad.wi" --scene "$WORK/screw-station.db"

# the scene header must name the database's scene
printf 'scene "pick-place cell".\nwalk to the door.\n' > "$WORK/other.wi"
expect_rc 1 "$MOTIONC" check "$WORK/other.wi" --scene "$WORK/screw-station.db"
grep -qF "holds scene 'screw station'" "$WORK/err.txt" || fail "scene mismatch"

# a broken scene: located SQL error, exit 1, the old database untouched
cp "$WORK/screw-station.db" "$WORK/keep.db"
printf "INSERT INTO scene VALUES (1, 'x', 0, 0, 0);\nINSERT INTO object VALUES (1, 'a', 'b', NULL, 1, 1);\n" \
  > "$WORK/bad.sql"
expect_rc 1 "$MOTIONC" kb load "$WORK/bad.sql" -o "$WORK/keep.db"
grep -qF "bad.sql:2:1: error: table object has 8 columns but 6 values were supplied" "$WORK/err.txt" \
  || fail "SQL error line"
cmp "$WORK/keep.db" "$WORK/screw-station.db" || fail "failed load changed the database"
expect_rc 1 "$MOTIONC" check examples/screw-station/plan.wi --scene examples/screw-station/scene.sql
grep -qF "not a scene database" "$WORK/err.txt" || fail "SQL text accepted as a database"

# usage errors exit 2
expect_rc 2 "$MOTIONC" check examples/screw-station/plan.wi
expect_rc 2 "$MOTIONC" compile examples/screw-station/plan.wi --scene "$WORK/screw-station.db"
expect_rc 2 "$MOTIONC" compile examples/screw-station/plan.wi --scene "$WORK/screw-station.db" --emit=bvh
expect_rc 2 "$MOTIONC" kb load examples/screw-station/scene.sql
expect_rc 2 "$MOTIONC" kb frobnicate
"$MOTIONC" kb schema | grep -q "CREATE TABLE grasp" || fail "kb schema"
echo "compiler_cli: ok"
