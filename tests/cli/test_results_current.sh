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
echo "PASS: docs/results.md is what '$cmd' writes from docs/results/ ($(ls "$SRC/docs/results/cells" | wc -l) cells)"
