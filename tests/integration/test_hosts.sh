#!/usr/bin/env bash
# A fleet across hosts that are really apart (network namespaces with their own addresses and
# /dev/shm, tests/integration/netns_lib.sh): learner host lh, actor hosts a1 and a2, monitor and
# evaluator host mon. Root only (skipped, code 77, otherwise).
#   1. a secured fleet (DDS-Security: PKI-DH, permissions, AES-GCM) started by deploy/run-hosts.sh:
#      a1's link cut for 10 s, 50 ms delay and 1 % loss on a2's link; every transition arrives,
#      weights reach both hosts, the veth counters show the traffic crossed the links;
#      participants without certificates or with the wrong role get and inject nothing (an
#      impostor, a reader in the learner's partition: issue 23's peers); the
#      monitor's Prometheus endpoint passes promtool; an evaluator pulls a checkpoint over DDS.
#   2. the discovery server and its backup, without security: the server killed (running processes
#      keep talking, a new actor joins through the backup), the learner killed -9 while a1's link
#      is cut and restarted, the actors' held and unacknowledged batches reach the new learner.
# Usage: test_hosts.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
# shellcheck source=fleet_lib.sh
source "$SRC/tests/integration/fleet_lib.sh"
# shellcheck source=netns_lib.sh
source "$SRC/tests/integration/netns_lib.sh"
netns_init
netns_add_host lh 10.77.0.1
netns_add_host a1 10.77.0.2
netns_add_host a2 10.77.0.3
netns_add_host mon 10.77.0.4
cd "$work"
python3 - "$SRC/tests/data/fleet_test.json" "$work" << 'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["learner"]["checkpoint_dir"] = sys.argv[2] + "/ckpt"
c["learner"]["checkpoint_every_s"] = 5
json.dump(c, open(sys.argv[2] + "/fleet.json", "w"))
PY
bash "$SRC/deploy/security/make-security.sh" "$work/sec" > /dev/null || { echo "FAIL: make-security.sh"; exit 1; }
frame_bytes() {  # C*H*W of the frames an actor log names ("frames 4x32x128")
  grep -m1 -oE 'frames [0-9]+x[0-9]+x[0-9]+' "$1" | awk '{split($2, d, "x"); print d[1] * d[2] * d[3]}'
}
in_host() {  # in_host NAME CMD...: a short command on a host, in the foreground
  local name=$1
  shift
  ( netns_run "$name" "$@" )
}

echo "== 1. a secured fleet over 4 hosts (run-hosts.sh): link cut, netem, intruders, metrics, checkpoint pull"
cat > hosts.json << EOF
{
  "transport": "netns", "netns_prefix": "$NETNS_PREFIX", "root": "$work", "build": "$BUILD",
  "config": "fleet.json", "domain": $FORESIGHT_DOMAIN, "security": "$work/sec",
  "hosts": [
    {"name": "lh", "address": "10.77.0.1", "learner": true, "shm": "$work/netns-shm/lh"},
    {"name": "a1", "address": "10.77.0.2", "actors": 1, "shm": "$work/netns-shm/a1"},
    {"name": "a2", "address": "10.77.0.3", "actors": 1, "shm": "$work/netns-shm/a2"},
    {"name": "mon", "address": "10.77.0.4", "monitor": true, "prometheus_port": 9464, "http_port": 8765, "shm": "$work/netns-shm/mon"}
  ]
}
EOF
netns_impair a2 50 1
a1_tx0=$(netns_bytes a1 tx); a1_rx0=$(netns_bytes a1 rx); a2_tx0=$(netns_bytes a2 tx); a2_rx0=$(netns_bytes a2 rx)
bash "$SRC/deploy/run-hosts.sh" hosts.json --duration 75 --run-dir "$work/run1" > run1.log 2>&1 &
launcher=$!; pids+=("$launcher")
H=$work/run1/hosts
wait_for 40 grep -q "following" "$H/a1/actor_0.log"
check "secured: the actor on a1 found the learner on lh" grep -q "following" "$H/a1/actor_0.log"
check "secured: the actor on a2 (${netns_impaired:-no impairment}) found the learner" wait_for 30 grep -q "following" "$H/a2/actor_1.log"
sleep 8
echo "   cutting a1's link for 10 s"
netns_link a1 down
sleep 10
netns_link a1 up
# Intruders on a2: no certificates at all, then valid certificates of the wrong role.
peers=10.77.0.1,10.77.0.2,10.77.0.3,10.77.0.4
intrude() {  # intrude ROLE LOG INJECT-ARGS...: foresight-inject on a2 with ROLE's certificate ("": none)
  local role=$1 log=$2
  shift 2
  if [ -z "$role" ]; then
    in_host a2 env -u FORESIGHT_SECURITY FORESIGHT_PEERS=$peers FORESIGHT_DOMAIN=$FORESIGHT_DOMAIN "$INJECT" "$@" > "$log" 2>&1
  else
    in_host a2 env FORESIGHT_SECURITY="$work/sec" FORESIGHT_SECURITY_ROLE="$role" FORESIGHT_PEERS=$peers \
      FORESIGHT_DOMAIN=$FORESIGHT_DOMAIN "$INJECT" "$@" > "$log" 2>&1
  fi
}
intrude "" intruder_plain.log --kind wrong-size --count 50 --wait 6
rc_plain=$?
check "without certificates: no learner to send to (exit $rc_plain: $(tail -1 intruder_plain.log))" \
  test "$rc_plain" != 0 -a "$(grep -c 'injected' intruder_plain.log)" = 0
intrude "" intruder_plain_w.log --kind forged-weights --wait 6
check "without certificates: the learner's announcement is not seen ($(tail -1 intruder_plain_w.log))" \
  grep -q "no learner announcement" intruder_plain_w.log
intrude actor intruder_actor.log --kind forged-weights --wait 10
rc_actor=$?
check "an actor certificate cannot publish weights (exit $rc_actor: $(grep -m1 -o 'cannot create DDS writer on [a-z/]*' intruder_actor.log))" \
  grep -q "cannot create DDS writer on foresight/weights" intruder_actor.log
intrude monitor intruder_monitor.log --kind wrong-size --wait 10
check "a monitor certificate cannot publish transitions ($(grep -m1 -o 'cannot create DDS writer on [a-z/]*' intruder_monitor.log))" \
  grep -q "cannot create DDS writer on foresight/transitions" intruder_monitor.log
# issue 23 with security on: the hostile peers of test_hostile_peers.sh get nothing
intrude "" intruder_impostor.log --kind impostor --count 10 --wait 6
check "without certificates: no learner to pose as ($(tail -1 intruder_impostor.log))" \
  grep -q "no learner announcement" intruder_impostor.log
intrude monitor intruder_slow_partition.log --kind slow-reader --in-learner-partition --seconds 3 --wait 10
check "a monitor certificate cannot read transitions in the learner's partition ($(grep -m1 -o 'cannot create DDS reader on [a-z/]*' intruder_slow_partition.log))" \
  grep -q "cannot create DDS reader on foresight/transitions" intruder_slow_partition.log
intrude monitor intruder_slow.log --kind slow-reader --seconds 4
check "a monitor certificate's reader outside the partition matches no actor ($(tail -1 intruder_slow.log))" \
  grep -q "matched 0 transitions writer(s) and 0 episodes writer(s)" intruder_slow.log
# The monitor's endpoint, scraped from its own host
scrape() {
  in_host mon curl -sf -o "$work/metrics.txt" http://10.77.0.4:9464/metrics &&
    grep -q 'role="actor"' "$work/metrics.txt" && grep -q 'role="learner"' "$work/metrics.txt"
}
check "the Prometheus endpoint (served on mon) shows the learner and the actors" wait_for 20 scrape
# The page (http_port) on mon's 127.0.0.1: the fleet, and an AV's view through the secured fleet
# (the actor's av_view and the monitor's watch_request grants)
page_fleet() {
  in_host mon curl -sf -o "$work/page_fleet.json" http://127.0.0.1:8765/api/fleet &&
    grep -q '"role":"learner"' "$work/page_fleet.json" && grep -q '"role":"actor"' "$work/page_fleet.json"
}
check "the page (served on mon's 127.0.0.1) lists the learner and the actors" wait_for 20 page_fleet
page_view() {
  in_host mon curl -sf -o "$work/page_av.json" "http://127.0.0.1:8765/api/av?actor=0&slot=0" &&
    ! grep -q '"waiting"' "$work/page_av.json"
}
check "an AV's view crosses the secured fleet to the page" wait_for 20 page_view
if command -v promtool > /dev/null; then
  check "promtool check metrics accepts the endpoint ($(promtool check metrics < metrics.txt 2>&1 | head -1))" \
    sh -c "promtool check metrics < '$work/metrics.txt'"
else
  echo "SKIP: promtool (Debian prometheus) is not installed"
fi
# The evaluator host has no file of the learner's: it pulls the newest checkpoint over DDS.
wait_for 30 sh -c "ls '$work/ckpt' | grep -q '\.json$'"
in_host mon env FORESIGHT_SECURITY="$work/sec" FORESIGHT_PEERS=$peers FORESIGHT_DOMAIN=$FORESIGHT_DOMAIN \
  OMP_NUM_THREADS=1 "$BUILD/actors/foresight-eval" --config fleet.json --from-fleet --checkpoint-dir "$work/pulled" \
  --json "$work/eval_pulled.json" > eval_pulled.log 2>&1
rc_eval=$?
check "foresight-eval --from-fleet on the evaluator host pulled and evaluated a checkpoint (exit $rc_eval)" \
  test "$rc_eval" = 0 -a -s "$work/eval_pulled.json"
wait "$launcher"; rc_launch=$?
check "run-hosts.sh ran the secured fleet and stopped it (exit $rc_launch)" test "$rc_launch" = 0
L=$H/lh/learner_stats.json
for pair in a1:0 a2:1; do
  host=${pair%:*}; id=${pair#*:}
  A=$H/$host/actor_$id.json
  if [ ! -f "$A" ] || [ ! -f "$L" ]; then check "$host: stats written" false; continue; fi
  sent=$(json "$A" 'd["steps"]')
  got=$(json "$L" "d['actors'].get('$id', {}).get('steps', -1)")
  gaps=$(json "$L" "d['actors'].get('$id', {}).get('gaps', -1)")
  check "$host: $sent steps sent, $got received, $gaps gaps, $(json "$L" "d['actors'].get('$id', {}).get('duplicates', -1)") duplicates dropped, $(json "$A" 'd["resent_batches"]') batches resent ($(json "$A" 'd["dropped"]') dropped, $(json "$A" 'd["held"]') held at the end)" \
    test "$sent" -gt 0 -a "$sent" = "$got" -a "$gaps" = 0
  check "$host: weights arrived ($(json "$A" 'd["versions_received"]') versions, acting with v$(json "$A" 'd["online_version"]'))" \
    test "$(json "$A" 'd["versions_received"]')" -ge 2
  check "$host: no intruder's message reached the actor ($(json "$A" 'd["rejections"]'), $(json "$A" 'd["learner_switches"]') learner switches)" \
    test "$(json "$A" 'len(d["rejections"]) + d["learner_switches"]')" = 0
done
check "a1 held its batches while its link was cut" grep -qE "no learner matched|sending them again" "$H/a1/actor_0.log"
fb=$(frame_bytes "$H/a1/actor_0.log")
a1_tx=$(( $(netns_bytes a1 tx) - a1_tx0 )); a1_rx=$(( $(netns_bytes a1 rx) - a1_rx0 ))
a2_tx=$(( $(netns_bytes a2 tx) - a2_tx0 )); a2_rx=$(( $(netns_bytes a2 rx) - a2_rx0 ))
a1_frames=$(( $(json "$H/a1/actor_0.json" 'd["steps"]') * fb ))
a2_frames=$(( $(json "$H/a2/actor_1.json" 'd["steps"]') * fb ))
check "veth a1: sent $a1_tx bytes >= its $a1_frames bytes of frames; received $a1_rx bytes (weights)" \
  test "$a1_tx" -ge "$a1_frames" -a "$a1_rx" -gt 1000000
check "veth a2: sent $a2_tx bytes >= its $a2_frames bytes of frames; received $a2_rx bytes (weights)" \
  test "$a2_tx" -ge "$a2_frames" -a "$a2_rx" -gt 1000000
check "the learner refused nothing: no intruder's sample reached it ($(json "$L" 'd["rejections"]'))" \
  test "$(json "$L" 'd.get("rejected", 0) + len(d.get("rejections", {}))')" = 0 -a "$(json "$L" "'4000' in d['actors']")" = False
netns_impair a2 0 0

echo "== 2. discovery server + backup (no security): server killed, learner killed -9 during a link cut"
export ROS_DISCOVERY_SERVER="10.77.0.1:11811;10.77.0.4:11811"
rm -rf "$work/ckpt"
( netns_run lh fast-discovery-server -i 0 -l 10.77.0.1 -p 11811 > ds0.log 2>&1 ) &
ds0=$!; pids+=("$ds0")
( netns_run mon fast-discovery-server -i 1 -l 10.77.0.4 -p 11811 > ds1.log 2>&1 ) &
pids+=("$!")
sleep 1
( netns_run lh "$LEARNER" --config fleet.json --duration 200 --stats learner2a.json > learner2a.log 2>&1 ) &
l1=$!; pids+=("$l1")
( netns_run a1 "$ACTOR" --config fleet.json --actor-id 1 --duration 60 --stats actor2_1.json > actor2_1.log 2>&1 ) &
b1=$!; pids+=("$b1")
( netns_run a2 "$ACTOR" --config fleet.json --actor-id 2 --duration 60 --stats actor2_2.json > actor2_2.log 2>&1 ) &
b2=$!; pids+=("$b2")
check "through the discovery server: both actors found the learner" \
  wait_for 40 sh -c "grep -q following actor2_1.log && grep -q following actor2_2.log"
wait_for 30 grep -q "checkpoint v" learner2a.log
kill -9 "$ds0"; wait "$ds0" 2> /dev/null
echo "   discovery server 0 killed"
( netns_run a2 "$ACTOR" --config fleet.json --actor-id 3 --duration 15 --stats actor2_3.json > actor2_3.log 2>&1 ) &
b3=$!; pids+=("$b3")
wait "$b3"
check "with server 0 dead, a new actor joined through the backup and sent $(json actor2_3.json 'd["steps"]') steps with weights v$(json actor2_3.json 'd["online_version"]')" \
  test "$(json actor2_3.json 'd["steps"]')" -gt 0 -a "$(json actor2_3.json 'd["online_version"]')" -gt 0
( netns_run lh fast-discovery-server -i 0 -l 10.77.0.1 -p 11811 > ds0b.log 2>&1 ) &
pids+=("$!")
echo "   discovery server 0 restarted; cutting a1's link, killing the learner during the cut"
netns_link a1 down
sleep 3
kill -9 "$l1"; wait "$l1" 2> /dev/null
( netns_run lh "$LEARNER" --config fleet.json --duration 200 --stats learner2b.json > learner2b.log 2>&1 ) &
l2=$!; pids+=("$l2")
sleep 7
netns_link a1 up
check "the restarted learner resumed from its checkpoint" wait_for 30 grep -q "resumed from checkpoint" learner2b.log
check "a1 follows the restarted learner after its link is back" wait_for 40 grep -q "new learner instance" actor2_1.log
wait "$b1"; wait "$b2"
kill -INT "$l2"; wait "$l2"
for id in 1 2; do
  check "actor $id: the restarted learner got $(json learner2b.json "d['actors'].get('$id', {}).get('steps', -1)") steps with $(json learner2b.json "d['actors'].get('$id', {}).get('gaps', -1)") gaps" \
    test "$(json learner2b.json "d['actors'].get('$id', {}).get('steps', 0)")" -gt 0 -a "$(json learner2b.json "d['actors'].get('$id', {}).get('gaps', -1)")" = 0
done
for id in 1 2; do
  check "actor $id ended with everything confirmed by a learner (held $(json actor2_$id.json 'd["held"]'), unacknowledged $(json actor2_$id.json 'd["unacknowledged"]'), resent $(json actor2_$id.json 'd["resent_batches"]'))" \
    test "$(json actor2_$id.json 'd["held"] + d["unacknowledged"] + d["dropped"]')" = 0
done
check "a1 resent what the killed learner had not acknowledged, or held it ($(json actor2_1.json 'd["resent_batches"]') resent)" \
  grep -qE "sending them again|no learner matched" actor2_1.log
unset ROS_DISCOVERY_SERVER

netns_cleanup
left=$(ip netns list | grep -c "^$NETNS_PREFIX" || true)
check "no namespace left ($left)" test "$left" = 0
echo "passed $passed, failed $failed"
[ "$failed" = 0 ]
