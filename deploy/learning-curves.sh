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
      # done: trained to the budget (it ends a few AV steps short: the actors step all their AVs at
      # once) and its last checkpoint evaluated
      if python3 - "$run" "$STEPS" <<'PY'
import csv, json, sys
run, steps = sys.argv[1], int(sys.argv[2])
try:
    trained = json.load(open(run + "/learner_stats.json"))["env_steps"]
    last = max(int(r["env_steps"]) for r in csv.DictReader(open(run + "/greedy_curve.csv")))
except (OSError, ValueError, KeyError):
    sys.exit(1)
sys.exit(0 if trained >= steps - 64 and last >= trained - 64 else 1)
PY
      then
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
python3 - "$OUT" "$STEPS" "${scenarios[@]}" <<'PY'
import csv, glob, os, statistics, sys
out, steps, scenarios = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
print("\n| scenario | approach | seed | C at 0 (%) | C at the end (%) [95 % CI] | DT at 0 (m) | DT at the end (m) | AV steps at the end |")
print("|---|---|---|---|---|---|---|---|")
for sc in scenarios:
    for path in sorted(glob.glob(os.path.join(out, sc, "*", "greedy_curve.csv"))):
        rows = list(csv.DictReader(open(path)))
        first, last = rows[0], rows[-1]
        name = os.path.basename(os.path.dirname(path))
        ap, seed = name.rsplit("-s", 1)
        print("| %s | %s | %s | %.1f | %.1f [%.1f, %.1f] | %.0f | %.0f | %s |" % (sc, ap, seed, float(first["crash_percent"]),
              float(last["crash_percent"]), float(last["crash_lo"]), float(last["crash_hi"]), float(first["dt_mean"]),
              float(last["dt_mean"]), last["env_steps"]))
PY
[ "$FINAL" -gt 0 ] || exit 0
python3 - "$OUT" "$FINAL" "$APPROACHES" "${scenarios[@]}" <<'PY'
import glob, json, os, statistics, sys
out, n, approaches, scenarios = sys.argv[1], sys.argv[2], sys.argv[3].split(","), sys.argv[4:]
def row(path):
    r = json.load(open(path))["rows"][0]
    return r["crash_percent"], r["dt_mean"], r.get("crash_ci95", [r["crash_percent"]] * 2)
print("\nThe last checkpoints and the references, %s held-out episodes each (seeds 2500000...), prioritizer on"
      " unless said\n" % n)
print("| scenario | policy | seeds | C (%) mean [min, max] | DT (m) mean [min, max] |")
print("|---|---|---|---|---|")
for sc in scenarios:
    for name, f in (("always-IDLE, no prioritizer", "ref_idle_off.json"), ("always-IDLE + prioritizer", "ref_idle_on.json")):
        p = os.path.join(out, sc, f)
        if os.path.exists(p):
            c, d, ci = row(p)
            print("| %s | %s | - | %.1f [%.1f, %.1f] (95 %% CI) | %.1f |" % (sc, name, c, ci[0], ci[1], d))
    for ap in approaches:
        p = os.path.join(out, sc, "ref_untrained_%s.json" % ap)
        if os.path.exists(p):
            c, d, ci = row(p)
            print("| %s | untrained %s + prioritizer | - | %.1f [%.1f, %.1f] (95 %% CI) | %.1f |" % (sc, ap, c, ci[0], ci[1], d))
        rows = [row(f) for f in sorted(glob.glob(os.path.join(out, sc, ap + "-s*", "final_eval.json")))]
        if rows:
            cs, ds = [r[0] for r in rows], [r[1] for r in rows]
            print("| %s | trained %s + prioritizer | %d | %.1f [%.1f, %.1f] | %.1f [%.1f, %.1f] |" % (sc, ap, len(rows),
                  statistics.mean(cs), min(cs), max(cs), statistics.mean(ds), min(ds), max(ds)))
PY

