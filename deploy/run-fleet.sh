#!/usr/bin/env bash
# Launches a local fleet from a config: the learner, fleet.actors actor processes and the monitor,
# trains for fleet.duration_s seconds (or until Ctrl-C), stops everything cleanly (the learner
# writes a final checkpoint), then evaluates the checkpoint beside an untrained network and
# always-IDLE on the same seeds, and draws the learning curve.
# Usage: bash deploy/run-fleet.sh [CONFIG.json] [BUILD_DIR] [--train-only] [--http-port P]
#   --train-only: no evaluation and no learning curve after training (deploy/experiment.sh evaluates
#   its cells itself and foresight-report draws the curves);
#   the exit code is then the training's (0 after the learner's final checkpoint).
#   --http-port P: the fleet's page on http://127.0.0.1:P/ while it trains and evaluates
#   (foresight-monitor --http-port, docs/distributed.md "The fleet in a browser"); a port in use
#   is a warning, not a failure. deploy/train.sh passes $FORESIGHT_HTTP_PORT, default 8765.
set -euo pipefail
cd "$(dirname "$0")/.."
TRAIN_ONLY=0
HTTP_PORT=""
positional=()
while [ $# -gt 0 ]; do
  case $1 in
    --train-only) TRAIN_ONLY=1 ;;
    --http-port) [ $# -ge 2 ] || { echo "run-fleet: --http-port needs a port number" >&2; exit 2; }; HTTP_PORT=$2; shift ;;
    --http-port=*) HTTP_PORT=${1#--http-port=} ;;
    -h|--help) sed -n 2,13p "$0"; exit 0 ;;
    -*) echo "run-fleet: unknown option $1" >&2; exit 2 ;;
    *) positional+=("$1") ;;
  esac
  shift
done
case $HTTP_PORT in
  '') ;;
  *[!0-9]*|0) echo "run-fleet: --http-port needs a port number (1-65535), not '$HTTP_PORT'" >&2; exit 2 ;;
esac
CONFIG=${positional[0]:-deploy/config/local.json}
BUILD=${positional[1]:-build}
BIN=$BUILD
[ -f "$CONFIG" ] || { echo "run-fleet: no config '$CONFIG'" >&2; exit 1; }
[ -x "$BIN/learner/foresight-learner" ] || { echo "run-fleet: no $BIN/learner/foresight-learner (build first)" >&2; exit 1; }
# The whole file is validated by the one fleet config reader before any process starts: a typo in
# any section is one error naming the file, the key and what is allowed.
launch=$("$BIN/learner/foresight-learner" --config "$CONFIG" --check-config) ||
  { echo "run-fleet: $CONFIG is not a valid fleet config; nothing started" >&2; exit 2; }
read -r ACTORS DURATION RUN_DIR APPROACH SAFETY STEPS THREADS < <(python3 deploy/lib/run_fleet.py plan "$launch")
mkdir -p "$RUN_DIR"
export FORESIGHT_DOMAIN=${FORESIGHT_DOMAIN:-$(( (RANDOM % 200) + 10 ))}
# Actors: one thread each (their networks are small, their batches of one). The learner: the
# config's learner.threads, or (0) FORESIGHT_LEARNER_THREADS, or the cores the actors leave,
# at least one (tests/bench/learner_threads.sh: with 2 actors on 2 cores, 2 learner threads made
# fewer updates/s than 1; docs/learner.md).
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
LEARNER_THREADS=$THREADS
cores=$(getconf _NPROCESSORS_ONLN)  # not nproc: it reads OMP_NUM_THREADS
[ "$LEARNER_THREADS" != 0 ] || LEARNER_THREADS=${FORESIGHT_LEARNER_THREADS:-$(( cores > ACTORS + 1 ? cores - ACTORS : 1 ))}
budget="${DURATION}s"
[ "$STEPS" = 0 ] || budget="$STEPS AV steps (at most ${DURATION}s)"
echo "fleet: approach $APPROACH (safety prioritizer: $SAFETY), $ACTORS actor(s), $budget, learner $LEARNER_THREADS thread(s), DDS domain $FORESIGHT_DOMAIN, logs in $RUN_DIR/"

pids=()
stop_all() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    while kill -0 "$p" 2>/dev/null; do wait "$p" 2>/dev/null || true; done
  done
  pids=()
}
# Whatever ends this script (an error, a signal), no process it started is left behind.
monitor=""
page=""
trap 'for p in "${pids[@]}" $monitor $page; do kill -9 "$p" 2>/dev/null || true; done; bash deploy/clean-shm.sh --domain "$FORESIGHT_DOMAIN" > /dev/null 2>&1 || true' EXIT
# Ctrl-C: stop the processes (the learner writes its final checkpoint), then evaluate as usual
trap 'echo; echo "fleet: stopping early (Ctrl-C)"; for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done' INT TERM

if [ -n "$HTTP_PORT" ]; then  # the page: until this script ends (it lists the evaluations as they come)
  "$BIN/actors/foresight-monitor" --http-port "$HTTP_PORT" --eval-dir "$RUN_DIR" --quiet > "$RUN_DIR/page_monitor.log" 2>&1 &
  page=$!
  sleep 0.5
  if kill -0 "$page" 2> /dev/null; then
    echo "fleet: watch it on http://127.0.0.1:$HTTP_PORT/ (from another machine: ssh -L $HTTP_PORT:127.0.0.1:$HTTP_PORT this-host)"
  else
    echo "fleet: warning: no page on port $HTTP_PORT: $(tail -1 "$RUN_DIR/page_monitor.log")" >&2
    page=""
  fi
fi
OMP_NUM_THREADS=$LEARNER_THREADS OPENBLAS_NUM_THREADS=$LEARNER_THREADS \
"$BIN/learner/foresight-learner" --config "$CONFIG" --duration "$DURATION" --stats "$RUN_DIR/learner_stats.json" \
  --episodes-log "$RUN_DIR/episodes.csv" > "$RUN_DIR/learner.log" 2>&1 &
learner=$!
pids+=("$learner")
actor_pids=()
for i in $(seq 0 $((ACTORS - 1))); do
  "$BIN/actors/foresight-actor" --config "$CONFIG" --actor-id "$i" --duration "$DURATION" \
    --stats "$RUN_DIR/actor_$i.json" > "$RUN_DIR/actor_$i.log" 2>&1 &
  pids+=("$!")
  actor_pids+=("$!")
done
# progress: one line every 10 s from the monitor's JSON (the printer reads it through a process
# substitution, so $! is the monitor itself and the printer ends when the monitor does)
"$BIN/actors/foresight-monitor" --json --period 10 --duration "$DURATION" 2>/dev/null > >(python3 -u deploy/lib/run_fleet.py progress) &
monitor=$!
# Watch: the learner ends the run; an actor that fails (exit 3: it does not fit the learner; any
# other non-zero code) stops the whole fleet with its exit code.
learner_rc=0
while :; do
  if ! kill -0 "$learner" 2>/dev/null; then
    wait "$learner" || learner_rc=$?
    break
  fi
  for i in "${!actor_pids[@]}"; do
    p=${actor_pids[$i]}
    [ -n "$p" ] && ! kill -0 "$p" 2>/dev/null || continue
    rc=0
    wait "$p" || rc=$?
    actor_pids[i]=""
    if [ "$rc" != 0 ] && [ "$rc" != 130 ]; then
      echo "fleet: actor $i exited $rc: $(grep -m1 'error' "$RUN_DIR/actor_$i.log" || tail -1 "$RUN_DIR/actor_$i.log"); stopping the fleet" >&2
      stop_all
      kill "$monitor" 2>/dev/null || true
      exit "$rc"
    fi
  done
  sleep 1
done
stop_all
if [ "$learner_rc" = 3 ]; then
  echo "fleet: the learner refused to start: $(grep -m1 'error' "$RUN_DIR/learner.log")" >&2
  kill "$monitor" 2>/dev/null || true
  exit 3
fi
if [ "$learner_rc" != 0 ] && [ "$learner_rc" != 130 ]; then
  grep -q "checkpoint v.*(final)" "$RUN_DIR/learner.log" || { echo "fleet: the learner failed (exit $learner_rc), see $RUN_DIR/learner.log" >&2; exit 1; }
fi
kill "$monitor" 2>/dev/null || true
wait "$monitor" 2>/dev/null || true
bash deploy/clean-shm.sh --domain "$FORESIGHT_DOMAIN"
trap - INT TERM
if [ "$TRAIN_ONLY" = 1 ]; then
  echo "fleet: training done (--train-only: no evaluation)"
  exit 0
fi

echo "fleet: training done; evaluating on the same seeds"
# the trained agent as it was trained and (when it has a prioritizer) the network alone; the
# untrained network under the same prioritizer; always-IDLE without and with the prioritizer
guard=off
[ "$SAFETY" != off ] && guard=on
evals=("checkpoint:checkpoint:" "untrained:untrained:--safety $guard" "idle_safety_off:idle:--safety off")
[ "$guard" = on ] && evals+=("checkpoint_safety_off:checkpoint:--safety off" "idle_safety_on:idle:--safety on")
names=()
for e in "${evals[@]}"; do
  IFS=: read -r name policy flags <<< "$e"
  # shellcheck disable=SC2086
  "$BIN/actors/foresight-eval" --config "$CONFIG" --policy "$policy" $flags --json "$RUN_DIR/eval_$name.json"
  names+=("$name")
done
python3 deploy/lib/run_fleet.py summary "$RUN_DIR" "${names[@]}"
if [ -s "$RUN_DIR/episodes.csv" ]; then
  "$BIN/actors/foresight-curve" "$RUN_DIR/episodes.csv" "$RUN_DIR/learning_curve.png"
fi
# the greedy learning curve, where the learner kept checkpoints for it (learner.curve_every_env_steps)
if [ -d "$RUN_DIR/curve" ]; then
  bash deploy/curve.sh "$CONFIG" --run-dir "$RUN_DIR" --build "$BUILD" --episodes "${FORESIGHT_CURVE_EPISODES:-30}"
fi
if [ -n "$page" ]; then
  kill -TERM "$page" 2> /dev/null || true
  wait "$page" 2> /dev/null || true
fi
