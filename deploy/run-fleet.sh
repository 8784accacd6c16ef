#!/usr/bin/env bash
# Launches a local fleet from a config: the learner, fleet.actors actor processes and the monitor,
# trains for fleet.duration_s seconds (or until Ctrl-C), stops everything cleanly (the learner
# writes a final checkpoint), then evaluates the checkpoint beside an untrained network and
# always-IDLE on the same seeds, and draws the learning curve.
# Usage: bash deploy/run-fleet.sh [CONFIG.json] [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
CONFIG=${1:-deploy/config/local.json}
BUILD=${2:-build}
BIN=$BUILD
[ -f "$CONFIG" ] || { echo "run-fleet: no config '$CONFIG'" >&2; exit 1; }
read -r ACTORS DURATION RUN_DIR < <(python3 -c '
import json, os, sys
c = json.load(open(sys.argv[1]))
f = c.get("fleet", {})
ckpt = c.get("learner", {}).get("checkpoint_dir", "runs/local/checkpoints")
print(int(f.get("actors", 2)), float(f.get("duration_s", 600)), os.path.dirname(ckpt.rstrip("/")) or ".")
' "$CONFIG")
mkdir -p "$RUN_DIR"
export FORESIGHT_DOMAIN=${FORESIGHT_DOMAIN:-$(( (RANDOM % 200) + 10 ))}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
echo "fleet: $ACTORS actor(s), ${DURATION}s, DDS domain $FORESIGHT_DOMAIN, logs in $RUN_DIR/"

pids=()
stop_all() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    while kill -0 "$p" 2>/dev/null; do wait "$p" 2>/dev/null || true; done
  done
  pids=()
}
# Ctrl-C: stop the processes (the learner writes its final checkpoint), then evaluate as usual
trap 'echo; echo "fleet: stopping early (Ctrl-C)"; for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done' INT TERM

"$BIN/learner/foresight-learner" --config "$CONFIG" --duration "$DURATION" --stats "$RUN_DIR/learner_stats.json" \
  --episodes-log "$RUN_DIR/episodes.csv" > "$RUN_DIR/learner.log" 2>&1 &
learner=$!
pids+=("$learner")
for i in $(seq 0 $((ACTORS - 1))); do
  "$BIN/actors/foresight-actor" --config "$CONFIG" --actor-id "$i" --duration "$DURATION" \
    --stats "$RUN_DIR/actor_$i.json" > "$RUN_DIR/actor_$i.log" 2>&1 &
  pids+=("$!")
done
# progress: one line every 10 s from the monitor's JSON
"$BIN/actors/foresight-monitor" --json --period 10 --duration "$DURATION" 2>/dev/null | python3 -u -c '
import json, sys
for line in sys.stdin:
    try:
        snap = json.loads(line)
    except ValueError:
        continue
    ps = snap["processes"]
    l = [p for p in ps if p["role"] == "learner" and p["age_s"] < 5]
    a = [p for p in ps if p["role"] == "actor" and p["age_s"] < 5]
    if not l:
        print("t=%4.0fs  waiting for the learner (%d actor(s) up)" % (snap["time"], len(a)), flush=True)
        continue
    l = l[0]
    lag = [p.get("policy_lag", 0) for p in a]
    print("t=%4.0fs  actors %d: %6.0f env steps/s  learner: %5.1f updates/s  replay %5d/%d  loss %.4f  eps %.2f  v%d  lag %s  C %.0f%%  DT %.0f m"
          % (snap["time"], len(a), sum(p["env_steps_per_s"] for p in a), l["updates_per_s"], l["replay_size"],
             l["replay_capacity"], l["loss"], l["epsilon"], l["version"], max(lag) if lag else "-",
             l["recent_crash_percent"], l["recent_dt"]), flush=True)
' &
monitor=$!
learner_rc=0
while kill -0 "$learner" 2>/dev/null; do wait "$learner"; learner_rc=$?; done
stop_all
if [ "$learner_rc" != 0 ] && [ "$learner_rc" != 130 ]; then
  grep -q "checkpoint v.*(final)" "$RUN_DIR/learner.log" || { echo "fleet: the learner failed, see $RUN_DIR/learner.log" >&2; exit 1; }
fi
kill "$monitor" 2>/dev/null || true
wait "$monitor" 2>/dev/null || true
bash deploy/clean-shm.sh
trap - INT TERM

echo "fleet: training done; evaluating on the same seeds"
for policy in checkpoint untrained idle; do
  "$BIN/actors/foresight-eval" --config "$CONFIG" --policy "$policy" --json "$RUN_DIR/eval_$policy.json"
done
if [ -s "$RUN_DIR/episodes.csv" ]; then
  "$BIN/actors/foresight-curve" "$RUN_DIR/episodes.csv" "$RUN_DIR/learning_curve.png"
fi
