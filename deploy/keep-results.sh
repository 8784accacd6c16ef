#!/usr/bin/env bash
# Keeps the records behind a report in the repository: from an experiment directory
# (deploy/experiment.sh --out) the files foresight-report reads — the plan, the approach table,
# every finished cell's record, evaluation, config, training-episode log and greedy curve, the
# baselines and the references — are copied into DEST (default docs/results; its earlier cells,
# baselines and references are replaced), without checkpoints. Then the report is regenerated from
# DEST: bash deploy/keep-results.sh runs/standard && build/actors/foresight-report docs/results
#   --out docs/results.md --img-dir docs/img
# Usage: bash deploy/keep-results.sh OUT [DEST]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: bash deploy/keep-results.sh OUT [DEST]}
DEST=${2:-docs/results}
[ -f "$OUT/experiment.json" ] || { echo "keep-results: $OUT/experiment.json does not exist (not an experiment directory)" >&2; exit 2; }
mkdir -p "$DEST"
rm -rf "$DEST/cells" "$DEST/baselines" "$DEST/references"
for f in experiment.json approaches.json command.txt; do
  [ -f "$OUT/$f" ] && cp "$OUT/$f" "$DEST/$f"
done
cells=0
for d in "$OUT"/cells/*/; do
  [ -f "$d/record.json" ] || continue  # unfinished: the report lists it as such
  c=$DEST/cells/$(basename "$d")
  mkdir -p "$c"
  for f in record.json eval.json cell.json cell_hash episodes.csv greedy_curve.csv segments.jsonl trained.json; do
    [ -f "$d/$f" ] && cp "$d/$f" "$c/$f"
  done
  cells=$((cells + 1))
done
refs=0
for e in "$OUT"/baselines/*/eval.json "$OUT"/references/*/*/eval.json; do
  [ -f "$e" ] || continue
  rel=${e#"$OUT"/}
  mkdir -p "$DEST/$(dirname "$rel")"
  cp "$e" "$DEST/$rel"
  # the first worker's file names the prioritizer's look-ahead (an eval.json merged before it did not)
  [ -f "$(dirname "$e")/eval_w0.json" ] && cp "$(dirname "$e")/eval_w0.json" "$DEST/$(dirname "$rel")/eval_w0.json"
  refs=$((refs + 1))
done
echo "keep-results: $cells finished cells and $refs references from $OUT in $DEST ($(du -sh "$DEST" | cut -f1))"
