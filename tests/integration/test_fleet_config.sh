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
# the shipped configs pass the same check
for c in deploy/config/local.json tests/data/fleet_test.json; do
  "$BUILD/learner/foresight-learner" --config "$SRC/$c" --check-config > "$work/out" || fail "$c rejected"
  python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["actors"] >= 1 and d["duration_s"] > 0' "$work/out" ||
    fail "$c: launcher values"
done
echo "PASS"
