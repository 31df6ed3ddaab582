#!/bin/bash
# Proves that the suppressions of element-memcheck hide no leak of ours: runs
# leak_canary (which loses one output frame and one g_malloc block on purpose)
# under valgrind with the same arguments, and passes only when valgrind fails
# and reports both planted leaks as definitely lost.
# Usage: memcheck_canary.sh VALGRIND CANARY SUPPRESSIONS...
set -uo pipefail
valgrind=$1; canary=$2; shift 2
supp=(); for s in "$@"; do supp+=("--suppressions=$s"); done
log=$(mktemp); trap 'rm -f "$log"' EXIT
"$valgrind" --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=1 --num-callers=30 \
  "${supp[@]}" --log-file="$log" "$canary"
rc=$?
pass=0; fail=0
check() { if "$@"; then pass=$((pass+1)); else fail=$((fail+1)); echo "FAIL: $*"; fi; }
check [ "$rc" = 1 ]
lost=$(grep -A40 "definitely lost in" "$log")
# the lost frame is reported where the element allocated it
check grep -q gst_speechface_chain <<<"$lost"
check grep -q plant_leaked_block <<<"$lost"
grep -E "definitely lost:|suppressed:" "$log"
[ "$fail" = 0 ] || cat "$log"
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
