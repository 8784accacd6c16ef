#!/usr/bin/env bash
# deploy/run-hosts.sh and a hostile hosts file: no value of it reaches a shell as code.
#   1. (any user) values of the wrong type or range, or that a shell or ssh could read as more than
#      a value (`$(...)` in the domain or an address, `true` actors, a "no" learner, domain 999,
#      port 99999, an env name with `;`, an ssh target that is an option), are refused with exit 2
#      and a message naming the key, before anything starts;
#   2. (root: network namespaces, tests/integration/netns_lib.sh) a fleet whose root, build, config,
#      shm and run-directory paths and env values hold `$(...)`, backquotes, `;`, quotes and spaces
#      runs to its end: nothing those values spell is executed, and the env value reaches the
#      remote actor byte for byte.
# Usage: test_hosts_hostile.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
# shellcheck source=fleet_lib.sh
source "$SRC/tests/integration/fleet_lib.sh"
cd "$work"
HOSTS_SH=$SRC/deploy/run-hosts.sh
pwned() { find "$work" "$SRC" -maxdepth 3 -name 'PWNED*' 2> /dev/null | grep -q .; }

echo "== 1. bad values are refused before anything starts"
refused() {  # refused NAME KEY-IN-MESSAGE JSON
  local name=$1 key=$2
  printf '%s\n' "$3" > bad.json
  rc=0
  bash "$HOSTS_SH" bad.json > bad.log 2>&1 || rc=$?
  check "$name: exit $rc (2), names $key, nothing ran" \
    sh -c "test $rc = 2 && grep -qF -- \"$key\" bad.log && ! ls '$work'/PWNED* > /dev/null 2>&1"
}
base='"transport": "netns", "config": "fleet.json", "netns_prefix": "x"'
host='"name": "h", "address": "10.77.0.1", "learner": true, "discovery": true, "actors": 1, "shm": "/tmp"'
refused "domain \$(touch PWNED)215" "'domain'" "{$base, \"domain\": \"\$(touch $work/PWNED)215\", \"hosts\": [{$host}]}"
refused "domain 999" "'domain'" "{$base, \"domain\": 999, \"hosts\": [{$host}]}"
refused "address with \$(...)" "'address'" \
  "{$base, \"hosts\": [{\"name\": \"h\", \"address\": \"10.77.0.1\$(touch $work/PWNED)\", \"learner\": true, \"actors\": 1, \"shm\": \"/tmp\"}]}"
refused "address with ;" "'address'" \
  "{$base, \"hosts\": [{\"name\": \"h\", \"address\": \"10.77.0.1; touch $work/PWNED\", \"learner\": true, \"actors\": 1, \"shm\": \"/tmp\"}]}"
refused "actors true" "'actors'" \
  "{$base, \"hosts\": [{\"name\": \"h\", \"address\": \"10.77.0.1\", \"learner\": true, \"actors\": true, \"shm\": \"/tmp\"}]}"
refused "learner \"no\"" "'learner'" \
  "{$base, \"hosts\": [{\"name\": \"h\", \"address\": \"10.77.0.1\", \"learner\": \"no\", \"actors\": 1, \"shm\": \"/tmp\"}]}"
refused "prometheus_port 99999" "'prometheus_port'" \
  "{$base, \"hosts\": [{$host, \"monitor\": true, \"prometheus_port\": 99999}]}"
refused "discovery_port a string" "'discovery_port'" "{$base, \"discovery_port\": \"11811; touch $work/PWNED\", \"hosts\": [{$host}]}"
refused "env name with ;" "'env'" "{$base, \"env\": {\"A;touch $work/PWNED\": \"1\"}, \"hosts\": [{$host}]}"
refused "env value true" "'env'" "{$base, \"env\": {\"A\": true}, \"hosts\": [{$host}]}"
refused "ssh target that is an option" "'ssh'" \
  "{\"config\": \"fleet.json\", \"hosts\": [{$host, \"ssh\": \"-oProxyCommand=touch $work/PWNED\"}]}"
refused "netns_prefix with \$(...)" "'netns_prefix'" \
  "{\"transport\": \"netns\", \"config\": \"fleet.json\", \"netns_prefix\": \"\$(touch $work/PWNED)\", \"hosts\": [{$host}]}"
refused "a path with a line break" "'root'" "{$base, \"root\": \"/tmp\\n touch $work/PWNED\", \"hosts\": [{$host}]}"
check "nothing any value spelled was executed" sh -c "! ls '$work'/PWNED* > /dev/null 2>&1"

if [ "$(id -u)" -ne 0 ] || ! command -v ip > /dev/null || ! command -v unshare > /dev/null; then
  echo "(part 2 needs root for network namespaces: not run)"
  echo "hosts hostile: $passed passed, $failed failed"
  [ "$failed" = 0 ]
  exit
fi

echo "== 2. a fleet whose every free value is hostile, over network namespaces"
# shellcheck source=netns_lib.sh
source "$SRC/tests/integration/netns_lib.sh"
# shellcheck source=hostile_lib.sh
source "$SRC/tests/integration/hostile_lib.sh"
netns_init
netns_add_host lh 10.77.0.1
netns_add_host a1 10.77.0.2
hostile_root "$BUILD" "$SRC"
for h in lh a1; do ln -s "$work/netns-shm/$h" "$work/shm-$h $evil"; done
run_dir="$work/run $evil"
python3 - "$work/hosts.json" "$NETNS_PREFIX" "$root" "$cfg" "$evil" "$work" "$FORESIGHT_DOMAIN" << 'PY'
import json, sys
out, prefix, root, cfg, evil, work, domain = sys.argv[1:]
json.dump({"transport": "netns", "netns_prefix": prefix, "root": root, "build": "build " + evil, "config": cfg,
           "domain": int(domain), "env": {"FORESIGHT_HOSTILE": evil},
           "hosts": [{"name": "lh", "address": "10.77.0.1", "learner": True, "discovery": True, "shm": work + "/shm-lh " + evil},
                     {"name": "a1", "address": "10.77.0.2", "actors": 1, "shm": work + "/shm-a1 " + evil}]},
          open(out, "w"), indent=1)
PY
bash "$HOSTS_SH" "$work/hosts.json" --duration 8 --run-dir "$run_dir" > hosts.log 2>&1 &
launcher=$!
pids+=("$launcher")
wait_for 30 find_actor
got=$(actor_env)
check "the env value reached the remote actor byte for byte" test "$got" = "$evil"
wait "$launcher"; rc=$?
check "the fleet ran to its end (run-hosts exit $rc)" test "$rc" = 0
check "the learner trained from the remote actor's steps" learner_trained
check "nothing the values spelled was executed" sh -c "! find '$work' '$SRC' -maxdepth 3 -name 'PWNED*' | grep -q ."
[ "$failed" = 0 ] || tail -20 hosts.log
echo "hosts hostile: $passed passed, $failed failed"
[ "$failed" = 0 ]
