#!/usr/bin/env bash
# foresight-monitor --prometheus-port with real processes: a learner and an actor train for some
# seconds on a random DDS domain while `foresight-monitor --prometheus-port P --quiet` serves
# /metrics (and prints nothing); curl scrapes it; the actor's and the learner's series must be there
# with sensible values, counters must not go backwards between scrapes, and `promtool check
# metrics` (Debian prometheus) must accept the text. Skipped (exit 77) without promtool or curl.
# Usage: test_monitor_prometheus.sh BUILD_DIR CONFIG.json
set -uo pipefail
BUILD=$(cd "$1" && pwd)
CONFIG=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")
command -v promtool > /dev/null || { echo "SKIP: no promtool (Debian package prometheus)"; exit 77; }
command -v curl > /dev/null || { echo "SKIP: no curl"; exit 77; }
# shellcheck source=fleet_lib.sh
source "$(dirname "$0")/fleet_lib.sh"
export FORESIGHT_LOG=warn
cd "$work"
# paced actor: the test is about the endpoint, not throughput (and the actor then stops at once)
python3 -c "import json,sys; c=json.load(open(sys.argv[1])); c['actor']['max_steps_per_s']=40; json.dump(c, open('fleet.json','w'))" "$CONFIG"
CONFIG=$work/fleet.json
port=$(free_port)
url=http://127.0.0.1:$port/metrics

"$MON" --prometheus-port "$port" --prometheus-address 127.0.0.1 --quiet > monitor.out 2> monitor.err &
mpid=$!; pids+=("$mpid")
"$LEARNER" --config "$CONFIG" --duration 60 > learner.log 2>&1 &
lpid=$!; pids+=("$lpid")
"$ACTOR" --config "$CONFIG" --actor-id 3 --duration 60 > actor.log 2>&1 &
apid=$!; pids+=("$apid")

# metric NAME ROLE FILE: the value of NAME for the process of ROLE (the actor is actor 3; no ROLE:
# the unlabelled series), or nothing (awk, not python: the machine is busy with the fleet)
metric() {
  awk -v name="$1" -v role="$2" '
    /^#/ { next }
    {
      key = $0; sub(/ [^ ]*$/, "", key); base = key; sub(/\{.*/, "", base)
      if (base != name) next
      if (role != "" && index(key, "role=\"" role "\"") == 0) next
      if (role == "actor" && index(key, "actor=\"3\"") == 0) next
      print $NF; exit
    }' "$3"
}
# gt VALUE OP NUMBER: VALUE is a number and VALUE OP NUMBER holds (OP: > >= <=)
gt() {
  awk -v a="$1" -v op="$2" -v b="$3" 'BEGIN {
    if (a !~ /^[-+]?[0-9.]+([eE][-+]?[0-9]+)?$/) exit 1
    a += 0; b += 0
    exit !(op == ">" ? a > b : op == ">=" ? a >= b : op == "<=" ? a <= b : 0)
  }'
}
# the actor has sent, knows a learner version (its lag is a series) and the learner has trained and published
ready() {
  curl -sf -D headers.txt -o metrics.txt "$url" || return 1
  [ -n "$(metric foresight_policy_lag_versions actor metrics.txt)" ] && gt "$(metric foresight_weights_version learner metrics.txt)" ">=" 1
}
t0=$(date +%s)
check "the actor and the learner appear on /metrics with a policy lag and published weights" wait_for 40 ready
echo "   ready after $(( $(date +%s) - t0 )) s"
check "Content-Type is the text exposition format 0.0.4" \
  grep -qi "^Content-Type: text/plain; version=0.0.4; charset=utf-8" headers.txt
check "two processes seen" test "$(metric foresight_monitor_processes "" metrics.txt)" = 2
for r in actor learner; do check "$r up" test "$(metric foresight_up $r metrics.txt)" = 1; done
sent=$(metric foresight_transitions_sent_total actor metrics.txt)
got=$(metric foresight_transitions_received_total learner metrics.txt)
lag=$(metric foresight_policy_lag_versions actor metrics.txt)
check "actor: $sent transitions sent" gt "$sent" ">" 0
check "learner: $got transitions received" gt "$got" ">" 0
check "actor: $(metric foresight_env_steps_per_second actor metrics.txt) env steps/s" \
  gt "$(metric foresight_env_steps_per_second actor metrics.txt)" ">" 0
check "actor: policy lag $lag versions, not negative" gt "$lag" ">=" 0
check "learner: replay $(metric foresight_replay_size_transitions learner metrics.txt) of 2000" \
  test "$(metric foresight_replay_capacity_transitions learner metrics.txt)" = 2000
check "learner: weights version $(metric foresight_weights_version learner metrics.txt), epsilon $(metric foresight_epsilon learner metrics.txt)" \
  gt "$(metric foresight_epsilon learner metrics.txt)" "<=" 1
check "the actor's series carry role, host, pid and actor id" \
  grep -q "^foresight_up{role=\"actor\",host=\"[^\"]*\",pid=\"$apid\",actor=\"3\"} 1$" metrics.txt
promtool check metrics < metrics.txt > promtool.out 2>&1
rc=$?
check "promtool check metrics accepts the endpoint's output (rc $rc$(head -c 300 promtool.out | tr '\n' ' '))" test "$rc" = 0
sleep 1.5
curl -sf -o metrics2.txt "$url"
check "counters go forward between scrapes ($sent -> $(metric foresight_transitions_sent_total actor metrics2.txt))" \
  gt "$(metric foresight_transitions_sent_total actor metrics2.txt)" ">=" "$sent"
check "--quiet printed nothing" test ! -s monitor.out

# the actor stops, then the learner is killed: their series stay, foresight_up falls to 0 after 5 s
t1=$(date +%s)
kill -INT "$apid"
wait "$apid"
check "the actor exits cleanly (in $(( $(date +%s) - t1 )) s)" test $? = 0
kill -9 "$lpid"
wait "$lpid" 2> /dev/null
silent() { curl -sf -o metrics3.txt "$url" && [ "$(metric foresight_up learner metrics3.txt)" = 0 ]; }
check "a killed learner is foresight_up 0 after 5 s" wait_for 15 silent
check "its counter keeps its last value ($(metric foresight_transitions_received_total learner metrics3.txt))" \
  gt "$(metric foresight_transitions_received_total learner metrics3.txt)" ">=" "$got"
check "without its gauges" test -z "$(metric foresight_updates_per_second learner metrics3.txt)"
promtool check metrics < metrics3.txt > /dev/null 2>&1
check "promtool accepts it then too" test $? = 0

# hostile input: statuses whose host is not UTF-8 and holds terminal escapes (one made --json exit);
# idle connections that never send a request (two blinded the endpoint)
"$MON" --json --period 0.5 --duration 20 > json.out 2> json.err &
jpid=$!; pids+=("$jpid")
# the injector waits for a monitor's reader, not for this one's (best effort: statuses sent before
# it matched are lost on a busy machine): again until this monitor has printed one
injected() { "$INJECT" --kind bad-status --count 3 > inject.log 2>&1; sleep 0.5; grep -q evil json.out; }
check "the injector reached the monitors" wait_for 15 injected
sleep 1.5
check "monitor --json lives on" kill -0 "$jpid"
check "... every line of it is JSON, the host escaped" python3 -c '
import json, sys
lines = [json.loads(l) for l in open("json.out")]
hosts = [p["host"] for l in lines for p in l["processes"]]
sys.exit(0 if any(h.startswith("\\xff\\xfe\\x1b[2Jevil") for h in hosts) else 1)'
curl -sf -o metrics4.txt "$url"
promtool check metrics < metrics4.txt > promtool4.out 2>&1
rc=$?
check "/metrics with the hostile rows passes promtool (rc $rc $(head -c 200 promtool4.out | tr '\n' ' '))" test "$rc" = 0
python3 -c '
import socket, sys, time
ss = [socket.create_connection(("127.0.0.1", int(sys.argv[1]))) for _ in range(6)]
time.sleep(8)' "$port" &
idle=$!
sleep 0.5
t2=$(date +%s%N)
curl -sf --max-time 5 -o metrics5.txt "$url"
rc=$?
check "with 6 idle connections open, /metrics answers (curl $rc, $(( ($(date +%s%N) - t2) / 1000000 )) ms)" test "$rc" = 0
kill "$idle" 2> /dev/null
port2=$(free_port)
"$MON" --prometheus-port "$port2" --quiet --duration 10 > /dev/null 2>&1 &
m2=$!; pids+=("$m2")
check "without --prometheus-address the endpoint binds 127.0.0.1 only" binds_loopback_only "$port2"
kill "$m2" 2> /dev/null

check "the monitor stops cleanly on SIGTERM" stops_on_term "$mpid"
echo "passed $passed, failed $failed ($(( $(date +%s) - t0 )) s)"
[ "$failed" = 0 ]
