#!/usr/bin/env bash
# Checkpoints pulled over DDS (foresight-eval --from-fleet; docs/distributed.md "Pulling
# checkpoints over DDS") with real processes on this host, the evaluator writing into directories
# of its own that share no file with the learner's: the newest checkpoint while the learner
# trains, byte for byte; one of a version; an unknown version; the learner killed and restarted
# during a pull; killed for good during a pull (the timeout); an impostor whose chunks do not add
# up to their checksum; new learner instances announced every 0.3 s during a pull; a forged checkpoint
# whose checksum fits its garbage, pulled over a good one. No pull that fails leaves a file. Usage: test_checkpoint_pull.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$1
CONFIG=$2
# shellcheck source=fleet_lib.sh
source "$(dirname "$0")/fleet_lib.sh"
cd "$work"
# every checkpoint kept (a by-version pull asks for an older one); pulls of the restarted
# learners paced at 2 MB/s, so that a ~8 MB pull lasts seconds and can be interrupted
python3 - "$CONFIG" <<'EOF'
import json, sys
c = json.load(open(sys.argv[1]))
c["learner"].setdefault("dqn", {})["keep_checkpoints"] = 1000
json.dump(c, open("pull.json", "w"))
c["learner"]["checkpoint_serve_bytes_per_s"] = 2e6
json.dump(c, open("paced.json", "w"))
EOF
no_files() { [ -z "$(ls -A "$1" 2>/dev/null)" ]; }  # absent or empty
same_files() {  # same_files PULLED_DIR LEARNER_DIR: each pulled file is byte-identical to the learner's
  local f n=0
  for f in "$1"/*; do
    cmp -s "$f" "$2/$(basename "$f")" || return 1
    n=$((n + 1))
  done
  [ "$n" = 2 ]
}
eval_pull() {  # eval_pull NAME ARGS...: foresight-eval --from-fleet into NAME/, output in NAME.out/NAME.err
  local name=$1
  shift
  "$EVAL" --from-fleet --checkpoint-dir "$name" --episodes 1 "$@" > "$name.out" 2> "$name.err"
}

echo "== 1. the newest checkpoint, pulled while the learner trains, evaluated"
"$LEARNER" --config pull.json --duration 300 > learner1.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$ACTOR" --config pull.json --actor-id 1 --duration 300 > actor1.log 2>&1 &
apid=$!; pids+=("$apid")
wait_for 90 grep -q "checkpoint v[1-9]" learner1.log
eval_pull pulled1 --config pull.json; rc=$?
check "eval --from-fleet exits 0 ($rc)" test "$rc" = 0
check "it evaluated the pulled checkpoint" grep -q "^policy: checkpoint ([0-9]* updates)" pulled1.out
check "it printed its progress" grep -q "pulling checkpoint v[0-9]* (.* MB) from the learner on host .* pid $lpid: 100%" pulled1.err
ckpt=$(ls pulled1/*.ckpt 2>/dev/null | head -1)
check "the pulled data file is the learner's, byte for byte ($(basename "$ckpt"))" cmp -s "$ckpt" "checkpoints/$(basename "$ckpt")"
check "a .ckpt and its .json, nothing else" test "$(ls -A pulled1 | wc -l)" = 2
grep -h "pulled checkpoint" pulled1.err
kill -INT "$apid"; wait "$apid"
kill -INT "$lpid"; wait "$lpid"; rcl=$?
check "learner exits cleanly ($rcl)" test "$rcl" = 0

echo "== 2. from a restarted learner (idle: its directory stays as it is): newest, a version, an unknown version"
"$LEARNER" --config paced.json --duration 300 > learner2.log 2>&1 &
lpid=$!; pids+=("$lpid")
wait_for 30 grep -q "resumed from checkpoint version" learner2.log
eval_pull pulled2 --config paced.json; rc=$?
check "newest: exits 0 ($rc) and evaluates" test "$rc" = 0 -a -n "$(grep '^policy: checkpoint' pulled2.out)"
check "newest: both files byte-identical to the learner's" same_files pulled2 checkpoints
newest=$(python3 -c "import json,glob; print(json.load(open(sorted(glob.glob('pulled2/*.json'))[-1]))['metrics']['version'])")
older=$(python3 -c "
import json, glob
vs = sorted({json.load(open(p))['metrics']['version'] for p in glob.glob('checkpoints/vfn-*.json')})
print(vs[len(vs) // 2])")
eval_pull pulled3 --config paced.json --version "$older"; rc=$?
check "version $older (newest $newest): exits 0 ($rc)" test "$rc" = 0
check "version $older: the record says so" test "$(python3 -c "import json,glob; print(json.load(open(glob.glob('pulled3/*.json')[0]))['metrics']['version'])")" = "$older"
check "version $older: byte-identical to the learner's" same_files pulled3 checkpoints
# issue 23, item 11: new learner instances announced every 0.3 s made every pull fail ("restarted again")
"$INJECT" --kind announce-churn --count 60 > churn.log 2>&1 &
cpid=$!; pids+=("$cpid")
wait_for 30 grep -q "copied the announcement" churn.log
sleep 1
eval_pull pulled2c --config paced.json; rc=$?
check "new learner instances every 0.3 s: the pull completes ($rc)" test "$rc" = 0
check "... from the learner, byte for byte" same_files pulled2c checkpoints
check "... and it named the other learner once" test "$(grep -c 'another learner announces itself' pulled2c.err)" = 1
kill "$cpid" 2> /dev/null; wait "$cpid" 2> /dev/null
eval_pull pulled4 --config paced.json --version 999999; rc=$?
check "an unknown version exits 1 ($rc)" test "$rc" = 1
check "it names the version and the newest" grep -q "no checkpoint of version 999999 in this learner; newest is $newest" pulled4.err
check "it wrote nothing" no_files pulled4
tail -1 pulled4.err

echo "== 3. the learner killed and restarted during a pull: the pull starts again from the new one"
eval_pull pulled5 --config paced.json --pull-timeout 45 &
epid=$!; pids+=("$epid")
wait_for 30 grep -q "pulling checkpoint" pulled5.err
{ kill -9 "$lpid"; wait "$lpid"; } 2> /dev/null
check "killed during the pull (the pull was not complete)" test -z "$(grep -h '100%' pulled5.err)"
"$LEARNER" --config paced.json --duration 300 > learner3.log 2>&1 &
lpid=$!; pids+=("$lpid")
wait "$epid"; rc=$?
check "the pull completed from the restarted learner ($rc)" test "$rc" = 0
check "it said the learner restarted" grep -q "the learner restarted during the pull .*: pulling again from the learner on host .* pid $lpid" pulled5.err
check "the pulled files are the learner's" same_files pulled5 checkpoints
grep -h "restarted\|pulled checkpoint" pulled5.err

echo "== 4. the learner killed for good during a pull: the timeout names what arrived, nothing written"
eval_pull pulled6 --config paced.json --pull-timeout 8 &
epid=$!; pids+=("$epid")
wait_for 30 grep -q "pulling checkpoint" pulled6.err
{ kill -9 "$lpid"; wait "$lpid"; } 2> /dev/null
wait "$epid"; rc=$?
check "exits 1 ($rc)" test "$rc" = 1
check "it names what was received and that the learner went away" \
  grep -q "the pull timed out after 8.0 s (--pull-timeout): received [0-9]* of [0-9]* chunks of checkpoint v.*which went away" pulled6.err
check "it wrote nothing, no temporary either" no_files pulled6
tail -1 pulled6.err

echo "== 5. chunks that do not add up to their checksum: asked again once, then an error, nothing written"
"$INJECT" --kind corrupt-checkpoint-chunk --count 2 --wait 40 > inject.log 2>&1 &
ipid=$!; pids+=("$ipid")
eval_pull pulled7 --config paced.json --pull-timeout 30; rc=$?
wait "$ipid"; rci=$?
check "exits 1 ($rc); the impostor answered twice ($rci)" test "$rc$rci" = 10
check "it asked again once" grep -q "does not match the one its chunks carry; asking again" pulled7.err
check "then named the mismatch" grep -q "error: checkpoint v3 (.*) from the learner on host .*(forged).*does not match.*again after asking a second time" pulled7.err
check "it wrote nothing" no_files pulled7
tail -1 pulled7.err

echo "== 5b. a forged checkpoint whose checksum fits its garbage: refused before it replaces a good one"
cp -r pulled2 pulled8
"$INJECT" --kind forged-checkpoint --from checkpoints --count 1 --wait 40 > inject8.log 2>&1 &
ipid=$!; pids+=("$ipid")
eval_pull pulled8 --config paced.json --pull-timeout 30; rc=$?
wait "$ipid"; rci=$?
check "exits 1 ($rc); the impostor served it ($rci: $(cat inject8.log))" test "$rc$rci" = 10
check "it says the file matches its checksum but does not load" grep -q "arrived whole and matches its checksum, but does not load: .*nothing written" pulled8.err
check "the good checkpoint of that name is as it was" same_files pulled8 checkpoints
tail -1 pulled8.err

echo "== 6. options"
"$EVAL" --config paced.json --from-fleet --updates 3 > /dev/null 2> usage.err; rc=$?
check "--from-fleet with --updates is a usage error ($rc)" test "$rc" = 2
"$EVAL" --config paced.json --version 3 > /dev/null 2>> usage.err; rc=$?
check "--version without --from-fleet is a usage error ($rc)" test "$rc" = 2
"$EVAL" --config paced.json --from-fleet --policy idle > /dev/null 2>> usage.err; rc=$?
check "--from-fleet with another policy is a usage error ($rc)" test "$rc" = 2
cat usage.err

echo "checkpoint pull: $passed passed, $failed failed"
[ "$failed" = 0 ]
