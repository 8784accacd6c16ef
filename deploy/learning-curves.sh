#!/usr/bin/env bash
# Greedy learning curves side by side: each approach trained on each scenario with several seeds
# (fleet.seed) to the same budget in environment steps (rate-limited, so every run makes the same
# updates per step on any machine), its checkpoints kept every EVERY AV steps and evaluated greedily
# on the same held-out seeds with its prioritizer (deploy/curve.sh); one figure per scenario with
# every run's curve, and a table of the last points. With --final-episodes N, each run's last
# checkpoint is also evaluated on N held-out episodes (seeds 2500000..., its prioritizer on) beside
# the references on the same seeds: always-IDLE with and without the prioritizer and the untrained
# network under it; a second table gives the means over the seeds with their range. Resumable: a
# run trained to the budget with its curve evaluated is skipped, a run cut short is trained again
# from its checkpoint, evaluations already written are kept.
# Usage: bash deploy/learning-curves.sh [--approaches vfn,vfn-p] [--scenarios highway,merge]
#          [--seeds 0,1,2] [--steps 15000] [--every 5000] [--episodes 20] [--final-episodes 0]
#          [--out runs/curves] [--build build]
set -euo pipefail
cd "$(dirname "$0")/.."
APPROACHES=vfn,vfn-p SCENARIOS=highway,merge SEEDS=0,1,2 STEPS=15000 EVERY=5000 EPISODES=20 FINAL=0 OUT=runs/curves BUILD=build
while [ $# -gt 0 ]; do
  case $1 in
    --approaches) APPROACHES=$2; shift 2 ;;
    --scenarios) SCENARIOS=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --every) EVERY=$2; shift 2 ;;
    --episodes) EPISODES=$2; shift 2 ;;
    --final-episodes) FINAL=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    -h|--help) sed -n 2,15p "$0"; exit 0 ;;
    *) echo "learning-curves: unknown argument $1" >&2; exit 2 ;;
  esac
done
for n in "$STEPS" "$EVERY" "$EPISODES"; do
  [[ $n =~ ^[1-9][0-9]*$ ]] || { echo "learning-curves: --steps, --every and --episodes take positive numbers" >&2; exit 2; }
done
[[ $FINAL =~ ^[0-9]+$ ]] || { echo "learning-curves: --final-episodes takes a number" >&2; exit 2; }
# evaluate OUT.json CONFIG ARGS...: foresight-eval on the final evaluation's seeds, unless OUT.json is there
evaluate() {
  local out=$1 cfg=$2
  shift 2
  [ -s "$out" ] && return 0
  "$BUILD/actors/foresight-eval" --config "$cfg" --episodes "$FINAL" --seed 2500000 "$@" --json "$out.tmp" > "$out.log" 2>&1 ||
    { echo "learning-curves: the evaluation $out failed:" >&2; tail -5 "$out.log" >&2; exit 1; }
  mv "$out.tmp" "$out"
}
IFS=, read -r -a approaches <<< "$APPROACHES"
IFS=, read -r -a scenarios <<< "$SCENARIOS"
IFS=, read -r -a seeds <<< "$SEEDS"
mkdir -p "$OUT"
for sc in "${scenarios[@]}"; do
  csvs=() labels=()
  for ap in "${approaches[@]}"; do
    for seed in "${seeds[@]}"; do
      run=$OUT/$sc/$ap-s$seed
      mkdir -p "$run"
      python3 deploy/lib/learning_curves.py config "$run" "$ap" "$sc" "$seed" "$STEPS" "$EVERY" "$EPISODES"
      # done: trained to the budget (it ends a few AV steps short: the actors step all their AVs at
      # once) and its last checkpoint evaluated
      if python3 deploy/lib/learning_curves.py done "$run" "$STEPS"; then
        echo "learning-curves: $sc $ap seed $seed: done"
      else
        echo "learning-curves: $sc $ap seed $seed: training to $STEPS AV steps"
        bash deploy/run-fleet.sh "$run/fleet.json" "$BUILD" --train-only > "$run/fleet.log" 2>&1 ||
          { echo "learning-curves: $sc $ap seed $seed failed:" >&2; tail -5 "$run/fleet.log" >&2; exit 1; }
        bash deploy/curve.sh "$run/fleet.json" --run-dir "$run" --build "$BUILD" --episodes "$EPISODES" > "$run/curve.log" 2>&1 ||
          { echo "learning-curves: the curve of $sc $ap seed $seed failed:" >&2; tail -5 "$run/curve.log" >&2; exit 1; }
      fi
      if [ "$FINAL" -gt 0 ]; then
        echo "learning-curves: $sc $ap seed $seed: its last checkpoint on $FINAL episodes"
        evaluate "$run/final_eval.json" "$run/fleet.json" --policy checkpoint --checkpoint-dir "$run/checkpoints" --safety on
      fi
      csvs+=("$run/greedy_curve.csv")
      labels+=("$ap seed $seed")
    done
  done
  (IFS=,; "$BUILD/actors/foresight-curve" --greedy "${csvs[*]}" "$OUT/greedy_$sc.png" --labels "${labels[*]}")
  if [ "$FINAL" -gt 0 ]; then  # the references, on the same seeds, with the first run's config
    ref_cfg=$OUT/$sc/${approaches[0]}-s${seeds[0]}/fleet.json
    echo "learning-curves: $sc: the references on $FINAL episodes"
    evaluate "$OUT/$sc/ref_idle_off.json" "$ref_cfg" --policy idle --safety off
    evaluate "$OUT/$sc/ref_idle_on.json" "$ref_cfg" --policy idle --safety on
    for ap in "${approaches[@]}"; do
      evaluate "$OUT/$sc/ref_untrained_$ap.json" "$OUT/$sc/$ap-s${seeds[0]}/fleet.json" --policy untrained --safety on
    done
  fi
done
python3 deploy/lib/learning_curves.py table "$OUT" "$STEPS" "${scenarios[@]}"
[ "$FINAL" -gt 0 ] || exit 0
python3 deploy/lib/learning_curves.py final "$OUT" "$FINAL" "$APPROACHES" "${scenarios[@]}"

