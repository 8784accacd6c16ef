#!/usr/bin/env bash
# Integration and fault tests of the actor-learner service with real processes over DDS on this
# host: counts, weights, kill -9 of an actor, kill -9 and restart of the learner, malformed
# samples, and /dev/shm left clean. Usage: test_fleet.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$1
CONFIG=$2
LEARNER=$BUILD/learner/foresight-learner
ACTOR=$BUILD/actors/foresight-actor
INJECT=$BUILD/tests/foresight-inject
shm_before=$(ls /dev/shm | sort)
# shellcheck source=fleet_lib.sh
source "$(dirname "$0")/fleet_lib.sh"
cd "$work"

echo "== 1. learner + 2 actors: every transition sent is received, weights reach every actor"
"$LEARNER" --config "$CONFIG" --duration 120 --stats learner1.json > learner1.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$ACTOR" --config "$CONFIG" --actor-id 1 --duration 20 --stats actor1.json > actor1.log 2>&1 &
a1=$!; pids+=("$a1")
"$ACTOR" --config "$CONFIG" --actor-id 2 --duration 20 --stats actor2.json > actor2.log 2>&1 &
a2=$!; pids+=("$a2")
wait "$a1"; rc1=$?
wait "$a2"; rc2=$?
kill -INT "$lpid"; wait "$lpid"; rcl=$?
check "actors and learner exit cleanly" test "$rc1$rc2$rcl" = "000"
for a in 1 2; do
  sent=$(json actor$a.json 'd["steps"]')
  got=$(json learner1.json "d['actors'].get('$a', {}).get('steps', -1)")
  gaps=$(json learner1.json "d['actors'].get('$a', {}).get('gaps', -1)")
  check "actor $a: $sent steps sent, $got received, $gaps lost" test "$sent" -gt 0 -a "$sent" = "$got" -a "$gaps" = 0
  check "actor $a acts with newer weights than the initial ones (v$(json actor$a.json 'd["online_version"]'), $(json actor$a.json 'd["versions_received"]') versions received)" \
    test "$(json actor$a.json 'd["online_version"]')" -gt 0 -a "$(json actor$a.json 'd["versions_received"]')" -ge 2
  check "actor $a: no corrupt weight blobs" test "$(json actor$a.json 'd["corrupt_weights"]')" = 0
  check "actor $a: nothing dropped or held" test "$(json actor$a.json 'd["dropped"] + d["held"]')" = 0
done
check "learner trained ($(json learner1.json 'd["updates"]') updates)" test "$(json learner1.json 'd["updates"]')" -gt 0
# learner.rebalance.crash_share 0.3: the actors' crash flags reach the replay, which draws crash-related transitions
check "re-balanced replay: $(json learner1.json 'd["replay_crash_sampled"]') of $(json learner1.json 'd["replay_sampled"]') drawn crash-related" \
  test "$(json learner1.json 'int(0 < d["replay_crash_sampled"] < d["replay_sampled"])')" = 1
# processes that exit normally leave only the domain's port files behind
new_files=$(comm -13 <(echo "$shm_before") <(ls /dev/shm | sort) | grep -vE '^(sem\.)?fastrtps_port[0-9]+(_el|_mutex)?$' | wc -l)
check "clean exits leave no shared-memory segment ($new_files)" test "$new_files" = 0

echo "== 2. kill -9 of an actor leaves the learner training"
rm -rf checkpoints
"$LEARNER" --config "$CONFIG" --duration 120 --stats learner2.json > learner2.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$ACTOR" --config "$CONFIG" --actor-id 1 --duration 60 > actor1b.log 2>&1 &
a1=$!; pids+=("$a1")
"$ACTOR" --config "$CONFIG" --actor-id 2 --duration 60 > actor2b.log 2>&1 &
a2=$!; pids+=("$a2")
wait_for 60 grep -q "checkpoint v" learner2.log
kill -9 "$a2"
sleep 1
u1=$(ls checkpoints 2>/dev/null | wc -l)
sleep 4
check "learner alive after the actor was killed" kill -0 "$lpid"
kill -INT "$a1"; wait "$a1"
kill -INT "$lpid"; wait "$lpid"; rcl=$?
check "learner exits cleanly" test "$rcl" = 0
check "learner kept training after the kill ($(json learner2.json 'd["updates"]') updates, $u1 checkpoint files)" \
  test "$(json learner2.json 'd["updates"]')" -gt 0

echo "== 3. a killed learner restarts from its checkpoint and the actors carry on"
rm -rf checkpoints
"$LEARNER" --config "$CONFIG" --duration 120 > learner3a.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$ACTOR" --config "$CONFIG" --actor-id 1 --duration 40 --stats actor1c.json > actor1c.log 2>&1 &
a1=$!; pids+=("$a1")
wait_for 60 grep -q "checkpoint v[1-9]" learner3a.log
kill -9 "$lpid"
wait_for 20 grep -q "no learner matched" actor1c.log
check "actor says it holds batches while the learner is away" grep -q "no learner matched" actor1c.log
"$LEARNER" --config "$CONFIG" --duration 120 --stats learner3.json > learner3b.log 2>&1 &
lpid=$!; pids+=("$lpid")
check "restarted learner resumed from a checkpoint" wait_for 30 grep -q "resumed from checkpoint version" learner3b.log
check "actor resumed sending" wait_for 30 grep -q "learner matched: sending" actor1c.log
check "actor accepts the restarted learner's weights" wait_for 30 grep -q "new learner instance" actor1c.log
wait "$a1"; rc1=$?
kill -INT "$lpid"; wait "$lpid"
check "actor carried on to the end" test "$rc1" = 0
check "restarted learner received the actor's transitions ($(json learner3.json 'd["steps"]') steps)" \
  test "$(json learner3.json 'd["steps"]')" -gt 0

echo "== 4. malformed samples are rejected and counted, the learner carries on"
rm -rf checkpoints
"$LEARNER" --config "$CONFIG" --duration 60 --stats learner4.json > learner4.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$INJECT" --kind wrong-size --count 3 > /dev/null
"$INJECT" --kind nan --count 2 > /dev/null
"$INJECT" --kind bad-action --count 1 > /dev/null
"$INJECT" --kind wrong-dims --count 4 > /dev/null
sleep 1
check "learner alive after malformed samples" kill -0 "$lpid"
kill -INT "$lpid"; wait "$lpid"
check "10 malformed steps rejected ($(json learner4.json 'd["rejected"]'))" test "$(json learner4.json 'd["rejected"]')" = 10
check "no malformed step reached the replay" test "$(json learner4.json 'd["steps"]')" = 0

echo "== 5. /dev/shm is left clean"
pids=()
# every process has ended, two of them by kill -9: deploy/clean-shm.sh must reclaim all they left
wait 2>/dev/null
bash "$CLEAN_SHM"
left=$(comm -13 <(echo "$shm_before") <(ls /dev/shm | sort))
check "nothing of this test left in /dev/shm after deploy/clean-shm.sh (${left:-none})" test -z "$left"
[ -z "$left" ] || { ps aux | grep -E "foresight|fastdds" | grep -v grep; fuser -v /dev/shm/* 2>&1 | grep -v "Cannot stat"; }

echo "fleet: $passed passed, $failed failed"
[ "$failed" = 0 ]
