#!/usr/bin/env bash
# Greedy learning curves side by side: each approach trained on each scenario with several seeds
# (fleet.seed) to the same budget in environment steps (rate-limited, so every run makes the same
# updates per step on any machine), its checkpoints kept every EVERY AV steps and evaluated greedily
# on the same held-out seeds with its prioritizer (deploy/curve.sh); one figure per scenario with
# every run's curve, and a table of the last points. Resumable: a run whose greedy_curve.csv reached
# the budget is skipped, a run cut short is trained again from its checkpoint.
# Usage: bash deploy/learning-curves.sh [--approaches vfn,vfn-p] [--scenarios highway,merge]
#          [--seeds 0,1,2] [--steps 15000] [--every 5000] [--episodes 20] [--out runs/curves] [--build build]
set -euo pipefail
cd "$(dirname "$0")/.."
APPROACHES=vfn,vfn-p SCENARIOS=highway,merge SEEDS=0,1,2 STEPS=15000 EVERY=5000 EPISODES=20 OUT=runs/curves BUILD=build
while [ $# -gt 0 ]; do
  case $1 in
    --approaches) APPROACHES=$2; shift 2 ;;
    --scenarios) SCENARIOS=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --every) EVERY=$2; shift 2 ;;
    --episodes) EPISODES=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    -h|--help) sed -n 2,10p "$0"; exit 0 ;;
    *) echo "learning-curves: unknown argument $1" >&2; exit 2 ;;
  esac
done
for n in "$STEPS" "$EVERY" "$EPISODES"; do
  [[ $n =~ ^[1-9][0-9]*$ ]] || { echo "learning-curves: --steps, --every and --episodes take positive numbers" >&2; exit 2; }
done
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
      python3 - "$run" "$ap" "$sc" "$seed" "$STEPS" "$EVERY" "$EPISODES" <<'PY'
import json, sys
run, ap, sc, seed, steps, every, episodes = sys.argv[1:]
c = json.load(open("deploy/config/local.json"))
c["approach"], c["scenario"] = ap, sc
if sc != "highway":
    c.pop("highway", None)
c["learner"].update({"checkpoint_dir": run + "/checkpoints", "curve_every_env_steps": int(every), "checkpoint_every_s": 60})
c["fleet"].update({"max_env_steps": int(steps), "duration_s": 7200, "seed": int(seed)})
c["eval"] = {"episodes": int(episodes)}
json.dump(c, open(run + "/fleet.json", "w"), indent=1)
PY
      last=$({ tail -n +2 "$run/greedy_curve.csv" 2>/dev/null || true; } | cut -d, -f1 | sort -n | tail -1)
      if [ -n "$last" ] && [ "$last" -ge "$STEPS" ]; then
        echo "learning-curves: $sc $ap seed $seed: done"
      else
        echo "learning-curves: $sc $ap seed $seed: training to $STEPS AV steps"
        bash deploy/run-fleet.sh "$run/fleet.json" "$BUILD" --train-only > "$run/fleet.log" 2>&1 ||
          { echo "learning-curves: $sc $ap seed $seed failed:" >&2; tail -5 "$run/fleet.log" >&2; exit 1; }
        bash deploy/curve.sh "$run/fleet.json" --run-dir "$run" --build "$BUILD" --episodes "$EPISODES" > "$run/curve.log" 2>&1 ||
          { echo "learning-curves: the curve of $sc $ap seed $seed failed:" >&2; tail -5 "$run/curve.log" >&2; exit 1; }
      fi
      csvs+=("$run/greedy_curve.csv")
      labels+=("$ap seed $seed")
    done
  done
  (IFS=,; "$BUILD/actors/foresight-curve" --greedy "${csvs[*]}" "$OUT/greedy_$sc.png" --labels "${labels[*]}")
done
python3 - "$OUT" "$STEPS" "${scenarios[@]}" <<'PY'
import csv, glob, os, statistics, sys
out, steps, scenarios = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
print("\n| scenario | approach | seed | C at 0 (%%) | C at %d (%%) [95 %% CI] | DT at 0 (m) | DT at %d (m) |" % (steps, steps))
print("|---|---|---|---|---|---|---|")
for sc in scenarios:
    for path in sorted(glob.glob(os.path.join(out, sc, "*", "greedy_curve.csv"))):
        rows = list(csv.DictReader(open(path)))
        first, last = rows[0], rows[-1]
        name = os.path.basename(os.path.dirname(path))
        ap, seed = name.rsplit("-s", 1)
        print("| %s | %s | %s | %.1f | %.1f [%.1f, %.1f] | %.0f | %.0f |" % (sc, ap, seed, float(first["crash_percent"]),
              float(last["crash_percent"]), float(last["crash_lo"]), float(last["crash_hi"]), float(first["dt_mean"]),
              float(last["dt_mean"])))
PY
