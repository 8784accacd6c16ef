#!/usr/bin/env bash
# The DQN options measured at a fixed budget in environment steps: the VFN (deploy/config/local.json
# with approach vfn) trained on each scenario with each variant and seed to STEPS AV steps
# (rate-limited: samples_per_insert 8, so every run makes the same updates per AV step for its batch
# size), then its final network evaluated greedily without the prioritizer (what the DQN learned,
# not what the prioritizer masks) on EPISODES held-out seeds (3000000...). Variants, one option
# changed at a time from the base (Huber loss, target copied every 300 updates, batch 64: the
# defaults before this ablation; the squared error is the default since):
#   base | mse (the paper's squared error) | target50 (copied every 50 updates) | batch32
# (n-step returns are not implemented). Prints one line per run and a table of the means over the
# seeds with their spread (min-max) and the seeds' 95 % intervals; resumable (a run with its
# eval.json is not run again). Usage:
#   bash tests/bench/dqn_ablation.sh [--scenarios highway,merge] [--variants base,mse,target50,batch32]
#        [--seeds 0,1,2] [--steps 12000] [--episodes 50] [--out runs/ablation] [--build build]
set -euo pipefail
cd "$(dirname "$0")/../.."
SCENARIOS=highway,merge VARIANTS=base,mse,target50,batch32 SEEDS=0,1,2 STEPS=12000 EPISODES=50 OUT=runs/ablation BUILD=build
while [ $# -gt 0 ]; do
  case $1 in
    --scenarios) SCENARIOS=$2; shift 2 ;;
    --variants) VARIANTS=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --episodes) EPISODES=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    -h|--help) sed -n 2,13p "$0"; exit 0 ;;
    *) echo "dqn_ablation: unknown argument $1" >&2; exit 2 ;;
  esac
done
for n in "$STEPS" "$EPISODES"; do
  [[ $n =~ ^[1-9][0-9]*$ ]] || { echo "dqn_ablation: --steps and --episodes take positive numbers" >&2; exit 2; }
done
IFS=, read -r -a scenarios <<< "$SCENARIOS"
IFS=, read -r -a variants <<< "$VARIANTS"
IFS=, read -r -a seeds <<< "$SEEDS"
for v in "${variants[@]}"; do
  case $v in base|mse|target50|batch32) ;; *) echo "dqn_ablation: unknown variant '$v'" >&2; exit 2 ;; esac
done
mkdir -p "$OUT"
for sc in "${scenarios[@]}"; do
  for v in "${variants[@]}"; do
    for seed in "${seeds[@]}"; do
      run=$OUT/$sc/$v-s$seed
      if [ -s "$run/eval.json" ]; then
        echo "dqn_ablation: $sc $v seed $seed: done before"
        continue
      fi
      mkdir -p "$run"
      python3 - "$run" "$sc" "$v" "$seed" "$STEPS" <<'PY'
import json, sys
run, sc, v, seed, steps = sys.argv[1:]
c = json.load(open("deploy/config/local.json"))
c["approach"], c["scenario"] = "vfn", sc
c.pop("prediction", None)
if sc != "highway":
    c.pop("highway", None)
# each variant spelled out (the base is what the default was when the ablation was first run)
base = {"loss": "huber", "target_update": 300, "batch_size": 64}
dqn = dict(base, **{"base": {}, "mse": {"loss": "mse"}, "target50": {"target_update": 50}, "batch32": {"batch_size": 32}}[v])
c["learner"].update({"checkpoint_dir": run + "/checkpoints", "curve_every_env_steps": 0, "checkpoint_every_s": 60, "dqn": dqn})
c["fleet"].update({"max_env_steps": int(steps), "duration_s": 7200, "seed": int(seed)})
json.dump(c, open(run + "/fleet.json", "w"), indent=1)
PY
      bash deploy/run-fleet.sh "$run/fleet.json" "$BUILD" --train-only > "$run/fleet.log" 2>&1 ||
        { echo "dqn_ablation: $sc $v seed $seed failed:" >&2; tail -5 "$run/fleet.log" >&2; exit 1; }
      "$BUILD/actors/foresight-eval" --config "$run/fleet.json" --policy checkpoint --checkpoint-dir "$run/checkpoints" \
        --safety off --episodes "$EPISODES" --seed 3000000 --json "$run/eval.tmp.json" > "$run/eval.log" 2>&1 ||
        { echo "dqn_ablation: the evaluation of $sc $v seed $seed failed:" >&2; tail -5 "$run/eval.log" >&2; exit 1; }
      mv "$run/eval.tmp.json" "$run/eval.json"
      python3 - "$run" "$sc" "$v" "$seed" <<'PY'
import json, sys
run, sc, v, seed = sys.argv[1:]
r = json.load(open(run + "/eval.json"))["rows"][0]
s = json.load(open(run + "/learner_stats.json"))
print("dqn_ablation: %s %s seed %s: C %.1f %% DT %.1f m (%d episodes), %d updates, %d AV steps, %.0f s"
      % (sc, v, seed, r["crash_percent"], r["dt_mean"], r["episodes"], s["updates"], s["env_steps"], s["train_s"]))
PY
    done
  done
done
python3 - "$OUT" "$STEPS" "$EPISODES" "${scenarios[*]}" "${variants[*]}" <<'PY'
import glob, json, os, statistics, sys
out, steps, episodes, scenarios, variants = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split(), sys.argv[5].split()
print("\nVFN, %s AV steps, greedy without the prioritizer, %s episodes per seed (seeds 3000000...)\n" % (steps, episodes))
print("| scenario | variant | seeds | C (%) mean [min, max] | DT (m) mean [min, max] | updates |")
print("|---|---|---|---|---|---|")
for sc in scenarios:
    for v in variants:
        rows = []
        for f in sorted(glob.glob(os.path.join(out, sc, v + "-s*", "eval.json"))):
            r = json.load(open(f))["rows"][0]
            s = json.load(open(os.path.join(os.path.dirname(f), "learner_stats.json")))
            rows.append((r["crash_percent"], r["dt_mean"], s["updates"]))
        if not rows:
            continue
        c, d, u = zip(*rows)
        print("| %s | %s | %d | %.1f [%.1f, %.1f] | %.1f [%.1f, %.1f] | %d |" % (sc, v, len(rows), statistics.mean(c), min(c), max(c),
              statistics.mean(d), min(d), max(d), statistics.mean(u)))
PY
