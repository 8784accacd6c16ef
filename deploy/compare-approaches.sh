#!/usr/bin/env bash
# Trains each approach preset for a few minutes from the same base config and evaluates every one
# on the same seeds (docs/approaches.md "Measured"). For each NAME it writes the config with
# "approach": NAME (for NAME=vfn-norebalance: vfn with learner.rebalance.crash_share 0; for
# conv3d-a2c: without the base's learner.publish_every and phase_updates, so that the preset's
# hold), runs deploy/run-fleet.sh on it (runs/approaches/NAME/), and then prints one table of the
# trained agents, with and without their prioritizer, beside always-IDLE.
# Usage: bash deploy/compare-approaches.sh [--duration S] [--episodes E] [--base CONFIG] [NAME ...]
# Default: 240 s each, 50 episodes, deploy/config/local.json, conv3d-dqn safe-dqn vfn vfn-p. Names:
# conv2d-dqn conv3d-a2c conv3d-dqn safe-dqn vfn vfn-p vfn-norebalance. For conv3d-a2c the table also
# gives the learner's A2C counters (samples used, stale dropped).
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=240 EPISODES=50 BASE=deploy/config/local.json BIN=build
names=()
while [ $# -gt 0 ]; do
  case $1 in
    --duration) DURATION=$2; shift 2 ;;
    --episodes) EPISODES=$2; shift 2 ;;
    --base) BASE=$2; shift 2 ;;
    -h|--help) sed -n 2,11p "$0"; exit 0 ;;
    -*) echo "compare-approaches: unknown option $1" >&2; exit 2 ;;
    *) names+=("$1"); shift ;;
  esac
done
[ ${#names[@]} -gt 0 ] || names=(conv3d-dqn safe-dqn vfn vfn-p)
for n in "${names[@]}"; do
  case $n in conv2d-dqn|conv3d-a2c|conv3d-dqn|safe-dqn|vfn|vfn-p|vfn-norebalance) ;; *) echo "compare-approaches: unknown approach '$n'" >&2; exit 2 ;; esac
done
mkdir -p runs/approaches
for n in "${names[@]}"; do
  cfg=runs/approaches/$n.json
  python3 deploy/lib/compare_approaches.py config "$BASE" "$n" "$DURATION" "$EPISODES" "$cfg"
  rm -rf "runs/approaches/$n/checkpoints" "runs/approaches/$n/episodes.csv"  # a fresh learning curve
  echo "== $n: training ${DURATION}s"
  bash deploy/run-fleet.sh "$cfg" "$BIN" | tee "runs/approaches/$n.log" | grep -E "^fleet|^t=" | tail -4
done
python3 deploy/lib/compare_approaches.py summary "${names[@]}"
