#!/usr/bin/env bash
# The command-line conventions of the small programs (foresight-monitor, -eval, -curve, -inject,
# foresight_bench_dds): --help exits 0 and names the options, an unknown option or an out-of-range
# value exits 2 with the range in plain numbers, a bad input file exits 1. Nothing here touches DDS.
set -uo pipefail
BUILD=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
# expect CODE PATTERN CMD...: CMD exits with CODE and its stdout+stderr match PATTERN.
expect() {
  local want=$1 pattern=$2 rc=0
  shift 2
  "$@" > "$work/out" 2>&1 || rc=$?
  [ "$rc" -eq "$want" ] || fail "exit $rc, not $want: $* ($(cat "$work/out"))"
  grep -q -- "$pattern" "$work/out" || fail "'$*': '$(cat "$work/out")' does not match '$pattern'"
}
MON=$BUILD/actors/foresight-monitor
EVAL=$BUILD/actors/foresight-eval
CURVE=$BUILD/actors/foresight-curve
INJECT=$BUILD/tests/foresight-inject
BENCH=$BUILD/tests/foresight_bench_dds

expect 0 "--json" "$MON" --help
expect 0 "--period NUM .*a number in \[0.05, 3600\]; default 1" "$MON" --help
expect 2 "not expected: 1" "$MON" --json 1  # a flag takes no value
expect 2 "^foresight-monitor: error: --period: must be a number in \[0.05, 3600\], got '0'" "$MON" --period 0
expect 2 "Run with --help for more information." "$MON" --bogus
expect 0 "--prometheus-port INT .*\[1, 65535\]" "$MON" --help
expect 2 "^foresight-monitor: error: --prometheus-port: must be an integer in \[1, 65535\], got '0'" "$MON" --prometheus-port 0
expect 2 "needs --prometheus-port or --http-port" "$MON" --quiet  # printing nothing and serving nothing is no use
expect 2 "give it one address" "$MON" --http-port 9 --prometheus-port 9 --prometheus-address 0.0.0.0  # one server, one address
expect 2 "excludes --quiet" "$MON" --prometheus-port 9464 --quiet --json

for o in --config --checkpoint-dir --updates --episodes --scenarios --policy --seed --json --from-fleet --version --pull-timeout; do
  expect 0 "$o" "$EVAL" --help
done
expect 2 "--config is required" "$EVAL"
expect 2 "--policy: must be checkpoint, untrained, idle or random, got 'best'" "$EVAL" --config x.json --policy best
expect 2 "--seed: must be an integer in \[0, 1000000000\], got '-1'" "$EVAL" --config x.json --seed -1
expect 1 "^foresight-eval: error: .*nope.json" "$EVAL" --config "$work/nope.json"
expect 2 "^foresight-eval: error: --updates excludes --from-fleet" "$EVAL" --config x.json --from-fleet --updates 3
expect 2 "^foresight-eval: error: --version requires --from-fleet" "$EVAL" --config x.json --version 3
expect 2 "--pull-timeout: must be a number in \[1, 86400\], got '0'" "$EVAL" --config x.json --from-fleet --pull-timeout 0
echo '{"scenario": ' > "$work/bad.json"
expect 1 "malformed JSON" "$EVAL" --config "$work/bad.json"

expect 0 "EPISODES.csv" "$CURVE" --help
expect 2 "out is required" "$CURVE" "$work/e.csv"
expect 2 "block: must be an integer in \[1, 100000\], got '0'" "$CURVE" "$work/e.csv" "$work/c.png" 0
expect 1 "^foresight-curve: error: cannot open" "$CURVE" "$work/e.csv" "$work/c.png"
printf "a,b\n1,2\n" > "$work/short.csv"
expect 1 "expected at least 9 columns" "$CURVE" "$work/short.csv" "$work/c.png"

expect 0 "--kind" "$INJECT" --help
expect 2 "--kind: must be wrong-size, nan, bad-action, wrong-dims, forged-weights, bad-schedule, nan-summary, corrupt-checkpoint-chunk, older-learner, bad-status, impostor, announce-churn, slow-reader or forged-checkpoint, got 'huge'" "$INJECT" --kind huge
expect 2 "--channels: must be an integer in \[1, 64\], got '65'" "$INJECT" --channels 65

if [ -x "$BENCH" ]; then
  expect 0 "--bytes" "$BENCH" throughput-pub --help
  expect 0 "--chunk-bytes" "$BENCH" weights-pub --help
  expect 2 "unknown command 'latency'" "$BENCH" latency
  expect 2 "--bytes: must be an integer in \[1, 64000000\]" "$BENCH" throughput-pub --bytes 0
fi
# issue 12, item 12: an untrained network is the same for a fixed seed, so is its table
SRC=$(cd "$(dirname "$0")/../.." && pwd)
for k in 1 2; do
  OMP_NUM_THREADS=1 FORESIGHT_LOG=error "$EVAL" --config "$SRC/tests/data/fleet_test.json" --policy untrained --episodes 4 \
    --seed 3 --json "$work/untrained$k.json" > /dev/null 2>&1 || fail "eval --policy untrained"
done
python3 -c "import json,sys; a,b=(json.load(open(f))['rows'] for f in sys.argv[1:]); assert a == b, (a, b)" \
  "$work/untrained1.json" "$work/untrained2.json" || fail "eval --policy untrained differs between two runs of one seed"
echo "cli_tools: all checks passed"
