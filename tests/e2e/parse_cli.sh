#!/usr/bin/env bash
# End-to-end: motionc compile --emit=tokens|ast — the front end alone: syntax
# tree and tokens of a plan, every error of a broken plan with source line and
# caret, exit codes; example plans parse.
set -euo pipefail
: "${MOTIONC:?}" "${WORK:?}"
fail() { echo "FAIL: $*"; exit 1; }

cat > "$WORK/cell.wi" <<'PLAN'
# pick-and-place
scene "Cell".
walk to the shelf facing 90 deg.
pick up the red box with both hands.
carry it to the table via the door.
put it on the table.
PLAN
"$MOTIONC" compile "$WORK/cell.wi" --emit=ast > "$WORK/ast.txt"
cat "$WORK/ast.txt"
[ "$(head -1 "$WORK/ast.txt")" = "(plan \"$WORK/cell.wi\"" ] || fail "ast header"
grep -qF '(scene 2:1 "Cell")' "$WORK/ast.txt" || fail "scene"
grep -qF '(pick 4:1 (verb "pick up") (object (np 4:9 "the red box" the (adj "red") (noun "box"))) (hand both))' \
  "$WORK/ast.txt" || fail "pick line"
[ "$(grep -c '^  (' "$WORK/ast.txt")" = 5 ] || fail "want scene + 4 instructions"
"$MOTIONC" compile "$WORK/cell.wi" --emit=ast | cmp - "$WORK/ast.txt" || fail "ast dump not deterministic"

"$MOTIONC" compile "$WORK/cell.wi" --emit=tokens > "$WORK/tokens.txt"
grep -qx "3:26 NUMBER '90'" "$WORK/tokens.txt" || fail "token line"
[ "$(tail -1 "$WORK/tokens.txt")" = "7:1 EOF" ] || fail "token EOF line"

# a plan with three errors: all reported, in order, with source and caret; exit 1
printf 'walk to .\nwait 3 kg.\npick the box\nwalk to the bin.\n' > "$WORK/bad.wi"
set +e
"$MOTIONC" compile "$WORK/bad.wi" --emit=ast > "$WORK/bad.out" 2> "$WORK/bad.err"; rc=$?
set -e
cat "$WORK/bad.err"
[ "$rc" = 1 ] || fail "exit $rc for a plan with errors"
[ ! -s "$WORK/bad.out" ] || fail "ast printed despite errors"
[ "$(grep -c ': error: ' "$WORK/bad.err")" = 3 ] || fail "want 3 errors"
grep -qx "$WORK/bad.wi:1:9: error: expected a place after 'to'" "$WORK/bad.err" || fail "error 1"
grep -qx "$WORK/bad.wi:2:8: error: unknown unit 'kg' (m, cm, mm, deg, °, s)" "$WORK/bad.err" || fail "error 2"
grep -qx "$WORK/bad.wi:3:13: error: missing '.' at end of instruction" "$WORK/bad.err" || fail "error 3"
grep -qx '  wait 3 kg.' "$WORK/bad.err" || fail "source line"
grep -qx '         ^~' "$WORK/bad.err" || fail "caret"

# usage errors exit 2; a missing file is an input error
set +e
"$MOTIONC" compile --emit=ast 2>/dev/null; rc1=$?
"$MOTIONC" compile "$WORK/cell.wi" --emit=ir 2>/dev/null; rc2=$?      # ir needs --scene
"$MOTIONC" compile "$WORK/cell.wi" --emit=ast --frob 2>/dev/null; rc3=$?
"$MOTIONC" compile "$WORK/none.wi" --emit=ast 2>/dev/null; rc4=$?
set -e
[ "$rc1$rc2$rc3$rc4" = 2221 ] || fail "exit codes $rc1 $rc2 $rc3 $rc4"
"$MOTIONC" compile --help | grep -q -- '--emit=MODE' || fail "compile --help"

# every example plan parses
for plan in examples/*/*.wi; do
  [ -e "$plan" ] || continue
  "$MOTIONC" compile "$plan" --emit=ast > /dev/null || fail "example $plan does not parse"
done
echo "parse_cli ok"
