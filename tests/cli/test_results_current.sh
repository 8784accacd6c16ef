#!/usr/bin/env bash
# docs/results.md is what foresight-report writes from the records it names (docs/results/, the
# discussion and the predictor's evaluation), with the command its header gives: a change to the
# report's code or to a record that is not followed by regenerating the report fails here, so the
# committed report cannot keep a stale computed verdict. Usage: test_results_current.sh BUILD_DIR
set -uo pipefail
BUILD=$(realpath "$1")
SRC=$(realpath "$(dirname "$0")/../..")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/docs" "$work/build/actors"
cp -r "$SRC/docs/results" "$SRC/docs/results-discussion.md" "$work/docs/"
ln -s "$BUILD/actors/foresight-report" "$work/build/actors/foresight-report"
cmd=$(sed -n 's/^    \(build\/actors\/foresight-report .*\)$/\1/p' "$SRC/docs/results.md" | head -1)
case $cmd in
  "build/actors/foresight-report docs/results --out docs/results.md "*) ;;
  *) echo "FAIL: docs/results.md does not name its foresight-report command (got '$cmd')"; exit 1 ;;
esac
(cd "$work" && eval "$cmd") > "$work/report.log" 2>&1 || { echo "FAIL: $cmd"; cat "$work/report.log"; exit 1; }
if ! diff -u "$SRC/docs/results.md" "$work/docs/results.md" > "$work/diff"; then
  echo "FAIL: docs/results.md is not what '$cmd' writes from the committed records; regenerate it:"
  head -40 "$work/diff"
  exit 1
fi
# Where every seed's own prioritizer decided alike (the same outcomes in every episode), always-IDLE
# under it is one measurement: its row must be the block's hpn-gp reference, not a narrower
# interval from the same episodes counted once per seed.
bad=$(awk -F'|' '/^### /{hpn=""} /^\| always-IDLE \+ prioritizer \(hpn-gp/{hpn=$6}
  /trained prioritizer .*counted once/{n++; if ($6 != hpn) print $0}
  END{if (n == 0) print "none"}' "$SRC/docs/results.md")
case $bad in
  none) echo "SKIP: no block with alike own prioritizers in docs/results.md" ;;
  "") echo "PASS: an own-prioritizer reference whose seeds decided alike equals the block's hpn-gp reference" ;;
  *) echo "FAIL: own-prioritizer rows counted once differ from their block's hpn-gp reference:"; echo "$bad"; exit 1 ;;
esac
echo "PASS: docs/results.md is what '$cmd' writes from docs/results/ ($(ls "$SRC/docs/results/cells" | wc -l) cells)"
