#!/usr/bin/env bash
# No result lost (issue 12, item 8): result files are written whole or not at all, and a failed
# write is a non-zero exit naming the file — on a full disk (a 256 KiB tmpfs, so this needs root)
# and to a folder that does not exist: foresight-sim run --video, foresight-eval --json, the
# learner's --episodes-log (it still writes its final checkpoint elsewhere).
# Usage: test_no_result_lost.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$(cd "$1" && pwd)
CONFIG=$2
if [ "$(id -u)" != 0 ]; then echo "SKIP: needs root to mount a small tmpfs"; exit 77; fi
# shellcheck source=fleet_lib.sh
source "$(dirname "$0")/fleet_lib.sh"
full=$work/full
mkdir -p "$full"
mount -t tmpfs -o size=256k tmpfs "$full" || { echo "SKIP: cannot mount a tmpfs"; exit 77; }
trap 'umount "$full" 2>/dev/null; cleanup' EXIT
cd "$work"
fill() { rm -f "$full"/*; dd if=/dev/zero of="$full/filler" bs=1k count=$(( 256 - $1 )) 2>/dev/null; }

echo "== foresight-sim run --video on a full disk"
fill 16
"$BUILD/actors/foresight-sim" run --scenario highway --episodes 2 --video "$full/v.avi" > sim.out 2> sim.err; rc=$?
check "exit code non-zero ($rc)" test "$rc" != 0
check "the message names the video ($(tail -1 sim.err))" grep -q "$full/v.avi" sim.err
check "no partial video and no temporary left ($(ls "$full" | grep -v filler | tr '\n' ' '))" test -z "$(ls "$full" | grep -v filler)"

echo "== foresight-eval --json to a missing folder and to a full disk"
"$BUILD/actors/foresight-eval" --config "$CONFIG" --policy idle --episodes 1 --json "$work/no/such/dir/e.json" > ev.out 2> ev.err; rc=$?
check "missing folder: exit code non-zero ($rc)" test "$rc" != 0
check "missing folder: the message names the file" grep -q "no/such/dir/e.json" ev.err
fill 0
"$BUILD/actors/foresight-eval" --config "$CONFIG" --policy idle --episodes 1 --json "$full/e.json" > ev2.out 2> ev2.err; rc=$?
check "full disk: exit code non-zero ($rc)" test "$rc" != 0
check "full disk: the message names the file ($(tail -1 ev2.err))" grep -q "$full/e.json.*No space left" ev2.err
check "full disk: no partial JSON" test ! -e "$full/e.json"

echo "== the learner's --episodes-log on a full disk"
fill 4
"$BUILD/learner/foresight-learner" --config "$CONFIG" --duration 25 --episodes-log "$full/episodes.csv" > learner.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$BUILD/actors/foresight-actor" --config "$CONFIG" --actor-id 1 --duration 20 > actor.log 2>&1 &
apid=$!; pids+=("$apid")
wait "$apid"
wait "$lpid"; rc=$?
check "learner exit code non-zero ($rc)" test "$rc" != 0
check "the message names the episode log" grep -q "cannot write an episode to the episode log '$full/episodes.csv': No space left" learner.log
check "it trained on and wrote its final checkpoint" grep -q "checkpoint v.*(final)" learner.log
echo "no-result-lost: $passed passed, $failed failed"
[ "$failed" = 0 ]
