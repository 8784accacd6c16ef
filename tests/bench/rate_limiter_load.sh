#!/usr/bin/env bash
# The rate limiter holds under load: two runs of one config and seed with a budget in environment
# steps (fleet.max_env_steps STEPS, samples_per_insert 8), the second with a busy loop pinned to
# core 0 for its whole length; prints for each the AV steps, updates, updates per AV step, samples
# per AV step and wall time, and the difference of updates per AV step (the claim: within 2 %).
# Usage: bash tests/bench/rate_limiter_load.sh [BUILD] [APPROACH] [STEPS]
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${1:-build} APPROACH=${2:-vfn} STEPS=${3:-4000}
work=$(mktemp -d)
busy=""
trap '[ -z "$busy" ] || kill "$busy" 2>/dev/null || true; rm -rf "$work"' EXIT
for load in none busy; do
  run=$work/$load
  python3 - "$run" "$APPROACH" "$STEPS" <<'PY'
import json, sys
run, approach, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
c = json.load(open("deploy/config/local.json"))
c["approach"] = approach
c["learner"].update({"checkpoint_dir": run + "/checkpoints", "curve_every_env_steps": 0, "checkpoint_every_s": 1e6})
c["fleet"].update({"max_env_steps": steps, "duration_s": 3600, "seed": 1})
json.dump(c, open(run + ".json", "w"))
PY
  if [ "$load" = busy ]; then
    taskset -c 0 sh -c 'while :; do :; done' &
    busy=$!
  fi
  bash deploy/run-fleet.sh "$run.json" "$BUILD" --train-only > "$run.log" 2>&1 || { tail -5 "$run.log" >&2; exit 1; }
  if [ -n "$busy" ]; then kill "$busy"; wait "$busy" 2>/dev/null || true; busy=""; fi
  python3 - "$run/learner_stats.json" "$load" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print("%-5s %6d AV steps %5d updates  %.4f updates/AV step  %.3f samples/AV step after the prefill  %.0f s"
      % (sys.argv[2], s["env_steps"], s["updates"], s["updates_per_env_step"], s["samples_per_insert"], s["train_s"]))
PY
done | tee "$work/table"
python3 - "$work/table" <<'PY'
import sys
rows = [l.split() for l in open(sys.argv[1])]
a, b = float(rows[0][6]), float(rows[1][6])
print("updates per AV step: %.4f without load, %.4f with a busy core: %+.2f %%" % (a, b, 100 * (b - a) / a))
PY
