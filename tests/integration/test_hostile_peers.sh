#!/usr/bin/env bash
# Hostile peers on a fleet's domain without DDS-Security (issue 23, items 4 and 6; the threat model
# in docs/reliability.md), with real processes on this host and foresight-inject as the peer:
#   1. a fitting impostor of the learner, heard first by an actor and re-announcing itself for the
#      whole run, does not keep the actor: it follows the learner that owns the domain (the older)
#      and acts with its weights; the learner receives its transitions
#   2. a reliable reader of transitions and episodes that never takes a sample is never matched
#      with the actors' writers (they write only into their learner's partition): the actor keeps
#      stepping and the learner receives every batch
# Usage: test_hostile_peers.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$1
CONFIG=$2
# shellcheck source=fleet_lib.sh
source "$(dirname "$0")/fleet_lib.sh"
cd "$work"

echo "== 1. an impostor heard first: the actor leaves it for the learner that owns the domain"
"$LEARNER" --config "$CONFIG" --duration 60 > learner1a.log 2>&1 &
lpid=$!; pids+=("$lpid")
wait_for 60 grep -q "checkpoint v" learner1a.log
# a copy of this learner's announcement (its contract: the actor fits it), another instance, a
# start an hour later, every 0.5 s for 60 s
"$INJECT" --kind impostor --count 120 > impostor.log 2>&1 &
ipid=$!; pids+=("$ipid")
# (it copies the learner's announcement first: on a slow machine that takes more than a second)
check "the impostor copied the learner's announcement" wait_for 30 grep -q "copied the announcement" impostor.log
sleep 1
kill -INT "$lpid"; wait "$lpid"
# only the impostor announces itself now: the actor follows it
"$ACTOR" --config "$CONFIG" --actor-id 1 --duration 25 --stats actor1.json > actor1.log 2>&1 &
apid=$!; pids+=("$apid")
wait_for 20 grep -q "actor: following the learner on host .*(impostor)" actor1.log
check "the actor follows the impostor while it is alone" grep -q "following the learner on host .*(impostor)" actor1.log
# the learner comes back (resumed: it started before the impostor's forged start, so it owns the domain)
"$LEARNER" --config "$CONFIG" --duration 60 --stats learner1.json > learner1b.log 2>&1 &
lpid=$!; pids+=("$lpid")
check "the learner claims the domain beside the impostor" wait_for 40 grep -q "resumed from checkpoint version" learner1b.log
wait "$apid"; rca=$?
kill -INT "$lpid"; wait "$lpid"; rcl=$?
kill "$ipid" 2> /dev/null; wait "$ipid" 2> /dev/null
check "actor and learner exit cleanly ($rca $rcl)" test "$rca$rcl" = 00
check "the actor left the impostor for the learner ($(json actor1.json 'd["learner_switches"]') switch)" \
  test "$(json actor1.json 'd["learner_switches"]')" = 1
grep -h "leaving the learner" actor1.log | head -1
check "it acts with the learner's weights (v$(json actor1.json 'd["online_version"]'))" \
  test "$(json actor1.json 'd["online_version"]')" -gt 0
got=$(json learner1.json "d['actors'].get('1', {}).get('steps', 0)")
check "the learner received the actor's transitions ($got steps)" test "$got" -gt 0
check "the impostor's later announcements were refused ($(json actor1.json 'd["rejections"].get("second_learner", 0)'))" \
  test "$(json actor1.json 'd["rejections"].get("second_learner", 0)')" -gt 0

echo "== 2. a reader that never takes its samples holds no actor"
rm -rf checkpoints
# the actor paced at 300 steps/s (600 AV steps/s): a learner on a loaded machine keeps up, so a
# held or dropped batch would be the reader's doing
python3 - "$CONFIG" << 'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["actor"]["max_steps_per_s"] = 300
json.dump(c, open("paced.json", "w"))
PY
"$LEARNER" --config paced.json --duration 60 --stats learner2.json > learner2.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$INJECT" --kind slow-reader --seconds 22 > slow.log 2>&1 &
spid=$!; pids+=("$spid")
"$ACTOR" --config paced.json --actor-id 1 --duration 20 --stats actor2.json > actor2.log 2>&1 &
apid=$!; pids+=("$apid")
wait "$apid"; rca=$?
wait "$spid"; rcs=$?
kill -INT "$lpid"; wait "$lpid"; rcl=$?
check "actor, reader and learner exit cleanly ($rca $rcs $rcl)" test "$rca$rcs$rcl" = 000
cat slow.log
check "the reader was never matched with an actor's writer" grep -q "matched 0 transitions writer(s) and 0 episodes writer(s)" slow.log
sent=$(json actor2.json 'd["steps"]')
got=$(json learner2.json "d['actors'].get('1', {}).get('steps', -1)")
gaps=$(json learner2.json "d['actors'].get('1', {}).get('gaps', -1)")
# (a reader that holds the writer leaves ~1,000 steps in 20 s: docs/reliability.md row 16l)
check "the actor kept sending: $sent steps sent (paced at 300 env steps/s), $got received, $gaps lost" \
  test "$sent" -gt 6000 -a "$sent" = "$got" -a "$gaps" = 0
check "nothing held or dropped ($(json actor2.json "d['dropped'], d['held']"))" test "$(json actor2.json 'd["dropped"] + d["held"]')" = 0

echo "hostile peers: $passed passed, $failed failed"
[ "$failed" = 0 ]
