#!/usr/bin/env bash
# The greedy learning curve of a run: every checkpoint the learner kept in RUN_DIR/curve (one every
# learner.curve_every_env_steps AV steps) and the untrained network at 0 steps, evaluated greedily
# (epsilon 0) with the prioritizer the run trained with, on the same held-out seeds, with the
# evaluator on the checkpoint files (training is not stopped: run it during or after a run).
# Writes RUN_DIR/greedy_curve.csv (env_steps, updates, crash_percent, crash_lo, crash_hi, dt_mean,
# dt_lo, dt_hi, episodes) and RUN_DIR/greedy_curve.png (C and DT against environment steps).
# Usage: bash deploy/curve.sh CONFIG [--run-dir DIR] [--build DIR] [--episodes N] [--seed S] [--safety on|off]
#   --run-dir: default the config's run directory; --episodes: default the config's eval.episodes;
#   --seed: first evaluation seed (default 990000000, foresight-eval's: held out of every fleet of under 64
#   actors x 16 envs and 8,800 episodes per env, learner/fleet/include/foresight/fleet/seeds.hpp);
#   --safety: default the prioritizer the run trained with (on when its config has one);
#   a point already in the CSV (same updates, episodes, seed and safety) is not evaluated again.
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG="" RUN_DIR="" BUILD=build EPISODES="" SEED=990000000 SAFETY=""
while [ $# -gt 0 ]; do
  case $1 in
    --run-dir) RUN_DIR=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    --episodes) EPISODES=$2; shift 2 ;;
    --seed) SEED=$2; shift 2 ;;
    --safety) SAFETY=$2; shift 2 ;;
    -h|--help) sed -n 2,13p "$0"; exit 0 ;;
    -*) echo "curve: unknown option $1" >&2; exit 2 ;;
    *) [ -z "$CONFIG" ] || { echo "curve: one config only" >&2; exit 2; }; CONFIG=$1; shift ;;
  esac
done
[ -n "$CONFIG" ] && [ -f "$CONFIG" ] || { echo "curve: usage: bash deploy/curve.sh CONFIG [--run-dir DIR] ..." >&2; exit 2; }
case $SAFETY in ""|on|off) ;; *) echo "curve: --safety on|off" >&2; exit 2 ;; esac
[[ $SEED =~ ^[0-9]+$ ]] || { echo "curve: --seed takes a number" >&2; exit 2; }
[ -z "$EPISODES" ] || [[ $EPISODES =~ ^[1-9][0-9]*$ ]] || { echo "curve: --episodes takes a positive number" >&2; exit 2; }
launch=$("$BUILD/learner/foresight-learner" --config "$CONFIG" --check-config) ||
  { echo "curve: $CONFIG is not a valid fleet config" >&2; exit 2; }
[ -n "$RUN_DIR" ] || RUN_DIR=$(python3 deploy/lib/curve.py run-dir "$launch")
# the prioritizer the run trained with, for every point (the untrained network's too: foresight-eval
# runs a baseline policy without one unless told)
if [ -z "$SAFETY" ]; then
  SAFETY=$(python3 deploy/lib/curve.py safety "$launch")
fi
[ -d "$RUN_DIR/curve" ] || { echo "curve: no $RUN_DIR/curve (set learner.curve_every_env_steps and train)" >&2; exit 1; }
flags=(--config "$CONFIG" --seed "$SEED" --safety "$SAFETY")
[ -z "$EPISODES" ] || flags+=(--episodes "$EPISODES")
out=$RUN_DIR/greedy_curve.csv
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# the points: (env_steps, updates) of each kept checkpoint, oldest first
mapfile -t points < <(python3 deploy/lib/curve.py points "$RUN_DIR/curve")
[ "${#points[@]}" -gt 0 ] || { echo "curve: no checkpoint records in $RUN_DIR/curve" >&2; exit 1; }
key="${EPISODES:-cfg}:$SEED:$SAFETY"
[ -f "$out" ] || echo "env_steps,updates,crash_percent,crash_lo,crash_hi,dt_mean,dt_lo,dt_hi,episodes,key" > "$out"
row() {  # env_steps updates eval.json -> one CSV line
  python3 deploy/lib/curve.py row "$1" "$2" "$3" "$key"
}
done_before() { grep -q "^$1,$2,.*,$key\$" "$out"; }
n=0
if ! done_before 0 0; then
  echo "curve: the untrained network (0 AV steps)"
  "$BUILD/actors/foresight-eval" "${flags[@]}" --policy untrained --json "$tmp/e.json" > "$tmp/log" 2>&1 ||
    { cat "$tmp/log" >&2; exit 1; }
  row 0 0 "$tmp/e.json" >> "$out"
fi
for p in "${points[@]}"; do
  read -r steps updates <<< "$p"
  n=$((n + 1))
  if done_before "$steps" "$updates"; then continue; fi
  echo "curve: point $n/${#points[@]}: $steps AV steps, $updates updates"
  "$BUILD/actors/foresight-eval" "${flags[@]}" --policy checkpoint --checkpoint-dir "$RUN_DIR/curve" --updates "$updates" \
    --json "$tmp/e.json" > "$tmp/log" 2>&1 || { cat "$tmp/log" >&2; exit 1; }
  row "$steps" "$updates" "$tmp/e.json" >> "$out"
done
{ head -1 "$out"; tail -n +2 "$out" | sort -t, -k1,1n -k2,2n; } > "$tmp/sorted" && cat "$tmp/sorted" > "$out"
"$BUILD/actors/foresight-curve" --greedy "$out" "$RUN_DIR/greedy_curve.png"
echo "curve: $out"
