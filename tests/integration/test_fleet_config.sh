#!/usr/bin/env bash
# deploy/run-fleet.sh validates the whole fleet config before it starts anything: a misspelt key
# in any section is one error naming the file and the key, a non-zero exit within seconds, and no
# process and no run directory left behind.
# Usage: test_fleet_config.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

check_typo() {  # SECTION-JSON KEY
  local cfg="$work/cfg_${2//./_}.json" run="$work/run_${2//./_}"
  printf '{"learner": {"checkpoint_dir": "%s/checkpoints"}, %s}\n' "$run" "$1" > "$cfg"
  local t0=$SECONDS
  (cd "$SRC" && bash deploy/run-fleet.sh "$cfg" "$BUILD") > "$work/out" 2>&1
  local rc=$?
  [ "$rc" -ne 0 ] || fail "$2: run-fleet exited 0"
  [ $((SECONDS - t0)) -le 20 ] || fail "$2: took $((SECONDS - t0)) s to refuse"
  grep -q "'$2'" "$work/out" || { cat "$work/out"; fail "$2: the message does not name the key"; }
  grep -q "$cfg" "$work/out" || { cat "$work/out"; fail "$2: the message does not name the file"; }
  grep -q "known keys" "$work/out" || { cat "$work/out"; fail "$2: the message does not say what is allowed"; }
  [ ! -e "$run" ] || fail "$2: a run directory was made"
  ! pgrep -f -- "--config $cfg" > /dev/null || fail "$2: a process was started"
  echo "ok: $2 refused (exit $rc): $(grep -m1 "'$2'" "$work/out")"
}

check_typo '"fleet": {"actorz": 2}' fleet.actorz
check_typo '"learner2": {}' learner2
check_typo '"actor": {"envz": 1}' actor.envz
check_typo '"eval": {"episode": 3}' eval.episode
check_typo '"observation": {"presett": "fast"}' observation.presett
# a key nested in the learner section (the learner's own section is rewritten by check_typo)
cfg="$work/nested.json"
printf '{"learner": {"checkpoint_dir": "%s/nested/checkpoints", "prefil": 10}}\n' "$work" > "$cfg"
(cd "$SRC" && bash deploy/run-fleet.sh "$cfg" "$BUILD") > "$work/out" 2>&1 && fail "learner.prefil: exit 0"
grep -q "'learner.prefil'" "$work/out" || { cat "$work/out"; fail "learner.prefil not named"; }
[ ! -e "$work/nested" ] || fail "learner.prefil: a run directory was made"
echo "ok: learner.prefil refused"
# a replay beyond this machine's memory (it passed --check-config and died of out-of-memory later)
cfg="$work/huge.json"
printf '{"learner": {"checkpoint_dir": "%s/huge/checkpoints", "replay_capacity": 10000000}}\n' "$work" > "$cfg"
(cd "$SRC" && bash deploy/run-fleet.sh "$cfg" "$BUILD") > "$work/out" 2>&1 && fail "replay_capacity 1e7: exit 0"
grep -q "'learner.replay_capacity': 10000000 transitions need [0-9]* bytes of replay memory, beyond 90 % of this machine's" "$work/out" ||
  { cat "$work/out"; fail "replay_capacity 1e7: the message does not name the key and the bytes"; }
[ ! -e "$work/huge" ] || fail "replay_capacity 1e7: a run directory was made"
echo "ok: learner.replay_capacity 1e7 refused: $(grep -m1 -o "'learner.replay_capacity'.*" "$work/out")"
# the shipped configs pass the same check
for c in deploy/config/local.json tests/data/fleet_test.json; do
  "$BUILD/learner/foresight-learner" --config "$SRC/$c" --check-config > "$work/out" || fail "$c rejected"
  python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["actors"] >= 1 and d["duration_s"] > 0' "$work/out" ||
    fail "$c: launcher values"
done
# the multi-host launcher refuses a bad hosts file before it starts anything (exit 2, the reason)
hosts_refused() {  # hosts_refused WHAT EXPECTED-MESSAGE JSON
  printf '%s' "$3" > "$work/hosts.json"
  (cd "$SRC" && bash deploy/run-hosts.sh "$work/hosts.json") > "$work/out" 2>&1
  rc=$?
  [ "$rc" = 2 ] || { cat "$work/out"; fail "hosts file with $1: run-hosts exited $rc, not 2"; }
  grep -q "$2" "$work/out" || { cat "$work/out"; fail "hosts file with $1: no '$2' in the message"; }
  echo "ok: run-hosts.sh refused a hosts file with $1 (exit 2): $(head -1 "$work/out")"
}
H='"config": "tests/data/fleet_test.json", "transport": "ssh"'
hosts_refused "a misspelt key" "unknown key 'actros'" \
  "{$H, \"hosts\": [{\"name\": \"a\", \"address\": \"10.0.0.1\", \"learner\": true, \"actros\": 2}]}"
hosts_refused "no learner" "exactly one host" "{$H, \"hosts\": [{\"name\": \"a\", \"address\": \"10.0.0.1\", \"actors\": 2}]}"
hosts_refused "security through the discovery server" "no secure discovery server\|cannot use the discovery server" \
  "{$H, \"security\": \"/x\", \"discovery\": \"server\", \"hosts\": [{\"name\": \"a\", \"address\": \"10.0.0.1\", \"learner\": true, \"actors\": 1, \"discovery\": true}]}"
hosts_refused "no JSON" "not JSON" "{hosts: "
(cd "$SRC" && bash deploy/run-fleet.sh tests/data/fleet_test.json "$BUILD" --http-port 0) > "$work/out" 2>&1
[ $? = 2 ] && grep -q -- "--http-port needs a port number" "$work/out" || { cat "$work/out"; fail "run-fleet --http-port 0: not a usage error"; }
echo "ok: run-fleet.sh --http-port 0 is a usage error (exit 2)"
# a fleet launched where a learner already trains: the launcher's learner refuses (exit 3), the
# launcher says so, exits 3 and leaves none of its processes behind
export FORESIGHT_DOMAIN=$(( (RANDOM % 200) + 20 )) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FORESIGHT_LEARNER_THREADS=1
"$BUILD/learner/foresight-learner" --config "$SRC/tests/data/fleet_test.json" --checkpoint-dir "$work/first" --duration 60 \
  > "$work/first.log" 2>&1 &
first=$!
trap 'kill -9 $first 2>/dev/null; bash "$SRC/deploy/clean-shm.sh" --domain "$FORESIGHT_DOMAIN"; rm -rf "$work"' EXIT
sleep 3
cfg="$work/second.json"
python3 -c 'import json,sys; c=json.load(open(sys.argv[1])); c["learner"]["checkpoint_dir"]=sys.argv[2]; c["fleet"]={"duration_s": 30, "actors": 2}; json.dump(c, open(sys.argv[3], "w"))' \
  "$SRC/tests/data/fleet_test.json" "$work/second/checkpoints" "$cfg"
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
(cd "$SRC" && bash deploy/run-fleet.sh "$cfg" "$BUILD" --http-port "$port") > "$work/out" 2>&1
rc=$?
[ "$rc" = 3 ] || { cat "$work/out"; fail "a fleet beside another learner: run-fleet exited $rc, not 3"; }
grep -q "the learner refused to start: .*another learner is on DDS domain" "$work/out" || { cat "$work/out"; fail "no reason given"; }
grep -q "watch it on http://127.0.0.1:$port/" "$work/out" || { cat "$work/out"; fail "--http-port: no page announced"; }
! pgrep -f -- "--config $cfg" > /dev/null || fail "the launcher left a process of its fleet behind"
! pgrep -f -- "--http-port $port" > /dev/null || fail "the launcher left its page's monitor behind"
kill -0 "$first" || fail "the first learner did not survive"
kill -INT "$first"; wait "$first"
echo "ok: a second fleet's learner refused, the launcher exited 3 with nothing left behind"
echo "PASS"
