#!/bin/bash
# Issue 13, item 7: `make test` N times in a row on a clean clone of this repository's HEAD while
# another process (`yes > /dev/null`) keeps one core busy. Stops at the first failing run.
#
#   scripts/soak_make_test.sh [RUNS] [WORKDIR]      (defaults: 5, /tmp/roadest-soak)
#
# Writes one line per run (exit status, seconds, load average) to WORKDIR/summary.txt and each run's
# output to WORKDIR/run-N.log; exits with the first failing run's status.
set -u
runs=${1:-5}
workdir=${2:-/tmp/roadest-soak}
repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
# WORKDIR is removed first: only when it is a previous soak's (it holds summary.txt) or empty
if [ -e "$workdir" ] && [ ! -f "$workdir/summary.txt" ] && [ -n "$(ls -A "$workdir")" ]; then
  echo "error: $workdir: not empty and not a previous soak's directory (no summary.txt); not removed" >&2
  exit 2
fi
rm -rf "$workdir" && mkdir -p "$workdir"
git clone -q "$repo" "$workdir/clone" || exit 2
summary="$workdir/summary.txt"
echo "commit $(git -C "$workdir/clone" rev-parse --short HEAD), $runs runs, one core kept busy by yes" > "$summary"
yes > /dev/null &
busy=$!
trap 'kill $busy 2>/dev/null' EXIT
status=0
for i in $(seq 1 "$runs"); do
  start=$(date +%s)
  (cd "$workdir/clone" && make test) > "$workdir/run-$i.log" 2>&1
  status=$?
  tail_line=$(grep -E "passed|failed" "$workdir/run-$i.log" | tail -n 3 | tr '\n' ' ')
  echo "run $i exit=$status $(( $(date +%s) - start )) s load=$(cut -d' ' -f1-3 /proc/loadavg) :: $tail_line" >> "$summary"
  [ "$status" -ne 0 ] && break
done
echo "done" >> "$summary"
exit "$status"
