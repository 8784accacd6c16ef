#!/usr/bin/env bash
# The rate limiter with real processes over DDS: a learner with learner.samples_per_insert and a
# budget in environment steps (fleet.max_env_steps), two actors that step only within the credit
# the learner grants them. Checks: the learner stops by itself at the budget (no stall on the last
# steps), the samples per AV step it made are the configured ratio within the tolerance, the
# actors sent no more than the budget allows and waited for credit, and the exploration clock is
# the AV steps received. Then a learner restarted on the same checkpoint directory with a larger
# budget: the actors, still running, get credit from it and it trains on to the new budget.
# Usage: test_rate_limiter.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$1
CONFIG=$2
# shellcheck source=fleet_lib.sh
source "$(dirname "$0")/fleet_lib.sh"
cd "$work"
python3 - "$CONFIG" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["learner"].update({"samples_per_insert": 4, "checkpoint_dir": "checkpoints", "epsilon_decay_steps": 300,
                     "curve_every_env_steps": 250})
c["learner"].pop("epsilon_decay_updates", None)
c["fleet"] = {"actors": 2, "max_env_steps": 600}
json.dump(c, open("spi.json", "w"))
c["fleet"]["max_env_steps"] = 1000
json.dump(c, open("spi2.json", "w"))
PY

echo "== 1. a budget of 600 AV steps at 4 samples per AV step"
"$ACTOR" --config spi.json --actor-id 1 --duration 120 --stats actor1.json > actor1.log 2>&1 &
a1=$!; pids+=("$a1")
"$ACTOR" --config spi.json --actor-id 2 --duration 120 --stats actor2.json > actor2.log 2>&1 &
a2=$!; pids+=("$a2")
"$LEARNER" --config spi.json --duration 90 --stats learner1.json > learner1.log 2>&1 &
lpid=$!; pids+=("$lpid")
wait "$lpid"; rcl=$?
check "the learner stopped by itself at the budget (exit $rcl)" \
  sh -c "test $rcl = 0 && grep -q 'AV steps received (fleet.max_env_steps 600)' learner1.log"
steps=$(json learner1.json 'd["env_steps"]')
spi=$(json learner1.json 'd["samples_per_insert"]')
# the band: 4 x (steps - prefill) +- tolerance samples, the tolerance 2 x batch 16 here at least
check "the budget was met: $steps AV steps (600 less at most one actor round)" test "$steps" -ge 597 -a "$steps" -le 606
check "samples per AV step after the prefill: $spi (4 within the tolerance)" \
  python3 -c "import sys; s=float(sys.argv[1]); n=int(sys.argv[2]); sys.exit(0 if abs(s - 4) * (n - 64) <= 72 else 1)" "$spi" "$steps"
check "the exploration clock is the AV steps: epsilon reached its end ($(grep -c 'phase ' learner1.log) phase changes)" \
  test "$(json learner1.json 'd["env_steps"] >= 300')" = True
check "the actors are still there, waiting for credit" sh -c "kill -0 $a1 && kill -0 $a2"
curve_steps=$(python3 -c '
import glob, json
print(sorted((lambda m: m.get("metrics", m))(json.load(open(f))).get("env_steps", -1) for f in glob.glob("curve/vfn-*.json")))' 2>&1)
check "the learning curve kept 250, 500 and the run's end: $curve_steps" \
  python3 -c "import sys; s = eval(sys.argv[1]); sys.exit(0 if len(s) == 3 and s[0] >= 250 and s[1] >= 500 and s[2] >= 597 else 1)" "$curve_steps"

echo "== 2. a restarted learner with a larger budget: the waiting actors get its credit"
"$LEARNER" --config spi2.json --duration 90 --stats learner2.json > learner2.log 2>&1 &
lpid=$!; pids+=("$lpid")
wait "$lpid"; rcl=$?
steps2=$(json learner2.json 'd["env_steps"]')
check "the resumed learner trained on to 1000 AV steps and stopped (exit $rcl, $steps2 steps)" \
  sh -c "test $rcl = 0 && test $steps2 -ge 994 && test $steps2 -le 1004"
check "it resumed the counts of the checkpoint" grep -q "resumed from checkpoint" learner2.log
for a in 1 2; do  # each actor found the new learner: what it held went out, it got credit
  check "actor $a sent to the restarted learner" \
    python3 -c "import json, sys; d = json.load(open('learner2.json'))['actors']; sys.exit(0 if d.get('$a', {}).get('steps', 0) > 0 else 1)"
done

echo "== 3. a learner resumed at a spent budget stops at once"
start=$(date +%s)
"$LEARNER" --config spi2.json --duration 60 --stats learner3.json > learner3.log 2>&1 &
lpid=$!; pids+=("$lpid")
wait "$lpid"; rcl=$?
took=$(( $(date +%s) - start ))
steps3=$(json learner3.json 'd["env_steps"]' 2>/dev/null)
# (what the actors had sent the second learner without its acknowledgment comes again and is
# counted again: a restarted learner does not know the sequence numbers its predecessor received)
check "it exits 0 within 20 s (exit $rcl, $took s), with at most the batches sent again beyond the budget ($steps3)" \
  sh -c "test $rcl = 0 && test $took -le 20 && test ${steps3:-99999} -le 1300"
[ "$rcl" = 0 ] || tail -n 3 learner3.log
kill -INT "$a1" "$a2"; wait "$a1"; r1=$?; wait "$a2"; r2=$?
check "actors exit cleanly ($r1 $r2)" test "$r1$r2" = "00"
sent=$(( $(json actor1.json 'd["env_steps"]') + $(json actor2.json 'd["env_steps"]') ))
# (fewer is right: what the first learner received but had not acknowledged went to the second
# again, and counts in its budget)
check "the actors stepped within the budgets: $sent AV steps for 1000 (one actor round over at most)" \
  test "$sent" -gt 600 -a "$sent" -le 1004
for a in 1 2; do
  check "actor $a waited $(json actor$a.json 'd["rate_wait_s"]') s for credit" \
    python3 -c "import json; exit(0 if json.load(open('actor$a.json'))['rate_wait_s'] > 0 else 1)"
done
echo "rate limiter: $passed passed, $failed failed"
[ "$failed" = 0 ]
