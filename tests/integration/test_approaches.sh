#!/usr/bin/env bash
# Each approach preset trains from its config and is evaluated, with real processes over DDS: a
# learner and one actor for a few seconds per approach, then foresight-eval on the checkpoint.
# Checks: the learner trained, the checkpoint records the approach and its safety section, the
# evaluator reads the approach from the checkpoint and runs it with the prioritizer it was trained
# with, the prioritizer masked actions in training (safe approaches) and none without it, and
# `--safety on|off` overrides it. The baselines without a prioritizer: conv2d-dqn trains the 2D CNN
# on the current frame (a one-frame checkpoint), conv3d-a2c the on-policy actor-critic (each
# fresh sample used once, stale data dropped and counted).
# Usage: test_approaches.sh BUILD_DIR BASE_CONFIG.json
set -uo pipefail
BUILD=$1
BASE=$2
# shellcheck source=fleet_lib.sh
source "$(dirname "$0")/fleet_lib.sh"
cd "$work"

for approach in conv2d-dqn conv3d-a2c conv3d-dqn safe-dqn vfn vfn-p; do
  echo "== $approach"
  python3 -c '
import json, sys
c = json.load(open(sys.argv[1]))
c["approach"] = sys.argv[2]
c["learner"]["checkpoint_dir"] = sys.argv[2] + "/checkpoints"
if sys.argv[2] == "conv3d-a2c":
    # the preset publishes after every update, each one a phase; small batches for a short run
    for k in ("publish_every", "phase_updates"):
        c["learner"].pop(k, None)
    c["learner"]["a2c"] = {"batch_size": 16}
if sys.argv[2] == "vfn-p":
    c["prediction"] = {"warmup_updates": 20}  # seconds of training: a short HPN warm-up before the VFN
json.dump(c, open(sys.argv[2] + ".json", "w"))
' "$BASE" "$approach"
  "$LEARNER" --config "$approach.json" --duration 60 --stats "$approach-learner.json" > "$approach-learner.log" 2>&1 &
  lpid=$!; pids+=("$lpid")
  secs=12; case $approach in conv2d-dqn|conv3d-a2c) secs=8 ;; esac  # the suite's time: the baselines train less
  "$ACTOR" --config "$approach.json" --actor-id 1 --duration "$secs" --stats "$approach-actor.json" > "$approach-actor.log" 2>&1 &
  apid=$!; pids+=("$apid")
  wait "$apid"; arc=$?
  kill -INT "$lpid"; wait "$lpid"; lrc=$?
  check "$approach: actor and learner exit cleanly ($arc, $lrc)" test "$arc$lrc" = "00"
  updates=$(json "$approach-learner.json" 'd["updates"]')
  check "$approach: the learner trained ($updates updates)" test "$updates" -gt 0
  masked=$(json "$approach-actor.json" 'd["masked"]')
  meta=$(ls "$approach"/checkpoints/vfn-*.json | sort -V | tail -1)
  check "$approach: the checkpoint records the approach" test "$(json "$meta" 'd["metrics"]["approach"]')" = "$approach"
  "$EVAL" --config "$approach.json" --episodes 2 --json "$approach-eval.json" > "$approach-eval.log" 2>&1
  check "$approach: foresight-eval runs the checkpoint (rc $?)" test -s "$approach-eval.json"
  check "$approach: foresight-eval reads the approach from the checkpoint" \
    test "$(json "$approach-eval.json" 'd["rows"][0]["approach"]')" = "$approach"
  for key in av_crash_percent hv_only_crash_percent dt_all masked_per_episode; do
    check "$approach: eval row has $key" test "$(json "$approach-eval.json" "'$key' in d['rows'][0]")" = True
  done
  if [ "$approach" = conv2d-dqn ]; then
    check "$approach: no prioritizer in training (masked $masked) or evaluation" \
      test "$masked" = 0 -a "$(json "$approach-eval.json" 'd["rows"][0]["safety"]')" = False
    check "$approach: a conv2d network over one frame in the checkpoint" \
      test "$(json "$meta" 'd["shape"]["network"], d["shape"]["frames"], d["config"]["double_dqn"]')" = "('conv2d-q', 1, False)"
  elif [ "$approach" = conv3d-a2c ]; then
    check "$approach: no prioritizer in training (masked $masked) or evaluation" \
      test "$masked" = 0 -a "$(json "$approach-eval.json" 'd["rows"][0]["safety"]')" = False
    check "$approach: an actor-critic checkpoint of the A2C trainer" \
      test "$(json "$meta" 'd["model"], d["shape"]["network"], d["shape"]["frames"]')" = "('a2c', 'conv3d-actor-critic', 3)"
    used=$(json "$approach-learner.json" 'd["a2c_used"]')
    check "$approach: each fresh sample trained on once ($used used = 16 x $updates updates)" test "$used" = $((16 * updates))
    check "$approach: stale data is counted" test "$(json "$approach-learner.json" '"a2c_stale_dropped" in d')" = True
    check "$approach: the exit line has the A2C counters" grep -q "a2c: .* samples used $used, stale dropped" "$approach-learner.log"
    "$EVAL" --config "$approach.json" --episodes 1 --safety on --json "$approach-eval-on.json" > /dev/null 2>&1
    check "$approach: --safety on wraps the actor-critic's greedy policy" \
      test "$(json "$approach-eval-on.json" 'd["rows"][0]["safety"]')" = True
  elif [ "$approach" = conv3d-dqn ]; then
    check "$approach: no prioritizer in training (masked $masked) or evaluation" \
      test "$masked" = 0 -a "$(json "$approach-eval.json" 'd["rows"][0]["safety"]')" = False
    check "$approach: double_dqn off in the checkpoint" test "$(json "$meta" 'd["config"]["double_dqn"]')" = False
    "$EVAL" --config "$approach.json" --episodes 2 --safety on --json "$approach-eval-on.json" > /dev/null 2>&1
    check "$approach: --safety on wraps it" test "$(json "$approach-eval-on.json" 'd["rows"][0]["safety"]')" = True
  else
    check "$approach: the prioritizer masked actions in training ($masked)" test "$masked" -gt 0
    check "$approach: evaluated with its prioritizer" test "$(json "$approach-eval.json" 'd["rows"][0]["safety"]')" = True
    want=cs; [ "$approach" = vfn ] && want=gp-indirect; [ "$approach" = vfn-p ] && want=hpn-gp
    check "$approach: look-ahead $want" test "$(json "$approach-eval.json" 'd["safety_config"]["look_ahead"]')" = "$want"
    "$EVAL" --config "$approach.json" --episodes 2 --safety off --json "$approach-eval-off.json" > /dev/null 2>&1
    check "$approach: --safety off unwraps it" test "$(json "$approach-eval-off.json" 'd["rows"][0]["safety"]')" = False
  fi
done

echo "== vfn-p: the HPN trained by the learner reached the actor, and the checkpoint holds it"
check "vfn-p: the learner trained the HPN ($(json vfn-p-learner.json 'd["hpn_updates"]') updates)" \
  test "$(json vfn-p-learner.json 'd["hpn_updates"]')" -gt 0
check "vfn-p: the actor received HPN weights ($(json vfn-p-actor.json 'd["hpn_versions_received"]'))" \
  test "$(json vfn-p-actor.json 'd["hpn_versions_received"]')" -gt 0
meta=$(ls vfn-p/checkpoints/vfn-*.json | sort -V | tail -1)
check "vfn-p: the checkpoint records the HPN's updates" test "$(json "$meta" '"hpn_updates" in d["metrics"]')" = True
check "vfn-p: the VFN sees 3 history + 4 predicted frames" test "$(json "$meta" 'd["shape"]["frames"]')" = 7
check "vfn-p: the learner exported the HPN for foresight-predict" test -s vfn-p/checkpoints/hpn-final.pt.json
# always-IDLE under the trained VFN+P's own prioritizer: its checkpoint's HPN for the hpn-gp look-ahead
"$EVAL" --config vfn-p.json --policy idle --safety on --hpn-from-checkpoint --episodes 2 --json idle-hpn.json > idle-hpn.log 2>&1
check "vfn-p: always-IDLE with the checkpoint's HPN (--hpn-from-checkpoint) under hpn-gp (rc $?)" \
  test "$(json idle-hpn.json 'd["hpn_from_checkpoint"] and d["safety_config"]["look_ahead"]')" = hpn-gp
"$EVAL" --config vfn-p.json --policy checkpoint --hpn-from-checkpoint --episodes 1 > idle-hpn-bad.log 2>&1
check "vfn-p: --hpn-from-checkpoint with --policy checkpoint is a usage error naming the option (rc $?)" \
  grep -q -- "--hpn-from-checkpoint: for --policy idle or untrained" idle-hpn-bad.log

echo "passed $passed, failed $failed"
[ "$failed" = 0 ]
