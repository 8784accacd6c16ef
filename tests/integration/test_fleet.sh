#!/usr/bin/env bash
# Integration and fault tests of the actor-learner service with real processes over DDS on this
# host: counts, weights, kill -9 of an actor, kill -9 and restart of the learner, malformed
# samples, forged weights and schedules, a second learner, a shared checkpoint directory, an actor
# that does not fit, and /dev/shm left clean. Usage: test_fleet.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$1
CONFIG=$2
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
"$ACTOR" --config "$CONFIG" --actor-id 1 --duration 60 --stats actor1c.json > actor1c.log 2>&1 &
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

echo "== 5. forged messages, a second learner, a shared checkpoint directory, an actor that does not fit"
rm -rf checkpoints
"$LEARNER" --config "$CONFIG" --duration 120 --stats learner5.json > learner5.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$ACTOR" --config "$CONFIG" --actor-id 1 --duration 30 --stats actor5.json > actor5.log 2>&1 &
a1=$!; pids+=("$a1")
wait_for 60 grep -q "checkpoint v[1-9]" learner5.log
# posing as the learner: one blob of version 2^60 (it froze every actor's policy), a NaN-epsilon
# schedule and one with slot 999; episode summaries with a NaN DT
"$INJECT" --kind forged-weights > inject5.log 2>&1
"$INJECT" --kind bad-schedule >> inject5.log 2>&1
"$INJECT" --kind nan-summary --count 3 >> inject5.log 2>&1
# announcements of an "older" learner (one stopped a running learner with exit 3 within 2 s)
"$INJECT" --kind older-learner --count 5 >> inject5.log 2>&1
check "the injector reached the actor and the learner ($(grep -c injected inject5.log) of 4)" test "$(grep -c injected inject5.log)" = 4
sleep 3
check "forged announcements of an older learner do not stop the running learner" kill -0 "$lpid"
check "... which names it, escaped" grep -q 'claims an older learner (the learner on host forged\\x1b\[31m host' learner5.log
# a second learner on the domain refuses to start (exit 3) and names the first; the first trains on
rm -rf checkpoints2
"$LEARNER" --config "$CONFIG" --checkpoint-dir checkpoints2 --duration 30 > learner5b.log 2>&1; rc2=$?
check "a second learner on the domain exits 3 ($rc2)" test "$rc2" = 3
check "it names the learner already there" grep -q "another learner is on DDS domain .*checkpoints in checkpoints" learner5b.log
check "it published nothing: no checkpoint of its own" test ! -e checkpoints2/latest.json -a -z "$(ls checkpoints2 2>/dev/null | grep -v '^.lock$')"
# one checkpoint directory has one writer, also across domains
FORESIGHT_DOMAIN=$((FORESIGHT_DOMAIN + 1)) "$LEARNER" --config "$CONFIG" --duration 30 > learner5c.log 2>&1; rc3=$?
check "a learner on the same checkpoint directory exits 3 ($rc3)" test "$rc3" = 3
check "it names the holder of the directory" grep -q "checkpoints is in use by foresight-learner on host .* pid $lpid" learner5c.log
# an actor with another history length (4 frames, the learner 3) says so and sends nothing
python3 -c "import json,sys; c=json.load(open(sys.argv[1])); c['observation']['history_seconds']=3; json.dump(c, open('other.json','w'))" "$CONFIG"
"$ACTOR" --config other.json --actor-id 7 --duration 30 --stats actor7.json > actor7.log 2>&1; rc7=$?
check "an actor that does not fit the learner exits 3 ($rc7)" test "$rc7" = 3
check "it says what differs" grep -q "does not fit the learner on host .*frames per network input (history + predicted): actor 4, learner 3" actor7.log
check "it sent nothing ($(json actor7.json 'd["steps"]') steps)" test "$(json actor7.json 'd["steps"]')" = 0
wait "$a1"; rc1=$?
check "the first learner is still training" kill -0 "$lpid"
kill -INT "$lpid"; wait "$lpid"; rcl=$?
check "actor and learner exit cleanly ($rc1 $rcl)" test "$rc1$rcl" = "00"
check "... and counts them ($(json learner5.json 'd["older_learner_announcements_ignored"]'))" \
  test "$(json learner5.json 'd["older_learner_announcements_ignored"]')" -ge 1
check "the forged version was refused ($(json actor5.json 'd["rejections"]'))" \
  test "$(json actor5.json 'd["rejections"].get("weights_version", 0)')" -ge 1
check "the actor still took the learner's real versions (v$(json actor5.json 'd["online_version"]'))" \
  test "$(json actor5.json 'd["online_version"]')" -gt 0 -a "$(json actor5.json 'd["online_version"]')" -lt 1000000
check "the poisoned schedules were refused" \
  test "$(json actor5.json 'd["rejections"].get("schedule_epsilon", 0) >= 1 and d["rejections"].get("schedule_slot", 0) >= 1')" = True
check "the NaN summaries were refused at the learner ($(json learner5.json 'd["rejections"]'))" \
  test "$(json learner5.json 'd["rejections"].get("summary_values", 0)')" = 3
check "the actor's steps all arrived ($(json actor5.json 'd["steps"]'))" \
  test "$(json actor5.json 'd["steps"]')" = "$(json learner5.json "d['actors'].get('1', {}).get('steps', -1)")"
grep -h "refused" actor5.log learner5.log | head -5

echo "== 6. /dev/shm is left clean"
pids=()
# every process has ended, two of them by kill -9: deploy/clean-shm.sh must reclaim all they left
wait 2>/dev/null
# another fleet's port file (a domain of its own, not in use this instant): a launcher's cleanup of
# its own domain leaves it (the exit handlers once deleted every domain's unused port files)
other=$(( (FORESIGHT_DOMAIN + 100) % 200 + 20 ))
other_file=/dev/shm/fastrtps_port$((7400 + 250 * other + 10))
[ -e "$other_file" ] || { : > "$other_file"; made_other=1; }
bash "$CLEAN_SHM" --domain "$FORESIGHT_DOMAIN"
bash "$CLEAN_SHM" --domain "$((FORESIGHT_DOMAIN + 1))"  # section 5's learner on the next domain
check "clean-shm.sh --domain leaves another domain's port file" test -e "$other_file"
if [ -n "${made_other:-}" ]; then
  bash "$CLEAN_SHM" --domain "$other"
  check "... which its own domain's cleanup removes" test ! -e "$other_file"
fi
left=$(comm -13 <(echo "$shm_before") <(ls /dev/shm | sort))
check "nothing of this test left in /dev/shm after deploy/clean-shm.sh (${left:-none})" test -z "$left"
[ -z "$left" ] || { ps aux | grep -E "foresight|fastdds" | grep -v grep; fuser -v /dev/shm/* 2>&1 | grep -v "Cannot stat"; }

echo "fleet: $passed passed, $failed failed"
[ "$failed" = 0 ]
