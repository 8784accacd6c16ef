#!/usr/bin/env bash
# Launches a fleet on many hosts from a hosts file (docs/distributed.md "A fleet on several
# machines"): the discovery server(s), the learner, the actors of every host and, where a host
# asks for it, the monitor with its Prometheus endpoint; watches them and stops them all.
# Hosts are reached over ssh ("transport": "ssh", real machines: every host has this checkout,
# built, at "root"; FORESIGHT_SSH_CONFIG=FILE is passed to ssh as -F FILE) or with `ip netns exec` ("transport": "netns", the test network of
# tests/integration/netns_lib.sh); both go through on_host below, the same code path.
#
#   bash deploy/run-hosts.sh HOSTS.json [--duration S] [--run-dir DIR]
#
# The learner ends the run (fleet.duration_s of the config, or --duration); an actor that fails
# stops the fleet with its exit code; a discovery server that dies is restarted (running
# processes keep talking meanwhile; new ones join once it is back); Ctrl-C or SIGTERM stops
# everything (the learner writes its final checkpoint). Whatever ends this script, every process
# it started is stopped. Exit codes: 0 done, 1 a process failed, 2 a bad hosts file or config,
# 3 the learner refused to start or an actor does not fit it, 130 interrupted.
set -uo pipefail
HOSTS=${1:?usage: run-hosts.sh HOSTS.json [--duration S] [--run-dir DIR]}
shift
absolute() { case $1 in /*) echo "$1" ;; *) echo "$(pwd)/$1" ;; esac; }
HOSTS=$(absolute "$HOSTS")
DURATION_OVERRIDE=""
RUN_DIR_OVERRIDE=""
while [ $# -gt 0 ]; do
  case $1 in
    --duration) DURATION_OVERRIDE=${2:?--duration needs seconds}; shift 2 ;;
    --run-dir) RUN_DIR_OVERRIDE=$(absolute "${2:?--run-dir needs a directory}"); shift 2 ;;
    *) echo "run-hosts: unknown argument '$1'" >&2; exit 2 ;;
  esac
done

cd "$(dirname "$0")/.."
# The hosts file is read and checked in one place; it prints shell assignments.
plan=$(python3 deploy/lib/hosts.py plan "$HOSTS" "$(pwd)") || exit 2
declare -A host_addr host_ssh host_actors host_shm host_prom host_http
host_names=()
eval "$plan"

ssh_cmd=(ssh)
[ -z "${FORESIGHT_SSH_CONFIG:-}" ] || ssh_cmd+=(-F "$FORESIGHT_SSH_CONFIG")
# quote WORD...: each word in single quotes for any POSIX shell (the remote login shell, dash),
# a ' inside as '\'' ; printf %q would write bash-only $'...' for some characters
quote() {
  local w
  for w in "$@"; do printf "'%s' " "${w//\'/\'\\\'\'}"; done
}
# on_host HOST LOG COMMAND...: starts COMMAND on HOST in the background with the fleet's
# environment, its output in LOG; sets `started` to the local pid that stands for it.
fleet_env() {
  quote "FORESIGHT_DOMAIN=$DOMAIN" OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 "FORESIGHT_LOG=${FORESIGHT_LOG:-info}"
  [ -n "$ROS_DS" ] && quote "ROS_DISCOVERY_SERVER=$ROS_DS"
  [ -n "$PEERS" ] && quote "FORESIGHT_PEERS=$PEERS"
  [ -n "$SECURITY" ] && quote "FORESIGHT_SECURITY=$SECURITY"
  [ ${#extra_env[@]} -gt 0 ] && quote "${extra_env[@]}"
}
on_host() {
  local host=$1 log=$2
  shift 2
  local cmd
  cmd="cd $(quote "$ROOT")&& exec env $(fleet_env)$(quote "$@")"
  if [ "$TRANSPORT" = netns ]; then
    ip netns exec "$NETNS_PREFIX$host" unshare --mount --uts sh -c \
      'mount --bind "$1" /dev/shm && hostname "$2" && exec sh -c "$3"' sh "${host_shm[$host]}" "$host" "$cmd" > "$log" 2>&1 &
  else
    # -tt: the remote process gets a hang-up when this script's ssh ends; stop_proc sends SIGINT first
    "${ssh_cmd[@]}" -tt -o BatchMode=yes "${host_ssh[$host]}" "echo foresight-remote-pid \$\$; $cmd" > "$log" 2>&1 < /dev/null &
  fi
  started=$!
}
# stop_proc PID HOST LOG SIGNAL: the signal to the process itself (over ssh: to the remote pid)
stop_proc() {
  if [ "$TRANSPORT" = netns ]; then
    kill "-$4" "$1" 2> /dev/null
  else
    local rpid
    rpid=$(awk '/^foresight-remote-pid/ {print $2; exit}' "$3" 2> /dev/null | tr -d '\r')
    [[ $rpid =~ ^[1-9][0-9]*$ ]] && "${ssh_cmd[@]}" -o BatchMode=yes "${host_ssh[$2]}" "kill -$4 $rpid" 2> /dev/null
    [ "$4" = 9 ] && kill -9 "$1" 2> /dev/null
  fi
}

BIN="$BUILD"
# The whole config is checked here before anything starts: at root when this machine has it (the
# test network, or a launcher host with the same layout), else in this checkout.
check_dir=$ROOT
[ -d "$check_dir" ] || check_dir=$(pwd)
check_bin=$BIN
( cd "$check_dir" && [ -x "$check_bin/learner/foresight-learner" ] ) || check_bin=$(pwd)/build
launch=$(cd "$check_dir" && "$check_bin/learner/foresight-learner" --config "$CONFIG" --check-config) ||
  { echo "run-hosts: $CONFIG is not a valid fleet config; nothing started" >&2; exit 2; }
read -r DURATION RUN_DIR < <(python3 deploy/lib/hosts.py launch "$launch")
case $RUN_DIR in /*) ;; *) RUN_DIR=$check_dir/$RUN_DIR ;; esac
[ -n "$DURATION_OVERRIDE" ] && DURATION=$DURATION_OVERRIDE
[ -n "$RUN_DIR_OVERRIDE" ] && RUN_DIR=$RUN_DIR_OVERRIDE
mkdir -p "$RUN_DIR/hosts"
for h in "${host_names[@]}"; do mkdir -p "$RUN_DIR/hosts/$h"; done

procs=()  # "pid|host|log|role|id"
stopping=0
stop_all() {  # SIGINT to everything, learner last; then SIGKILL what is left after 30 s
  local e pid host log role
  stopping=1
  for pass in actor monitor learner discovery; do
    for e in "${procs[@]}"; do
      IFS='|' read -r pid host log role _ <<< "$e"
      [ "$role" = "$pass" ] && kill -0 "$pid" 2> /dev/null && stop_proc "$pid" "$host" "$log" INT
    done
    for e in "${procs[@]}"; do
      IFS='|' read -r pid host log role _ <<< "$e"
      [ "$role" = "$pass" ] || continue
      for _ in $(seq 300); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
      kill -0 "$pid" 2> /dev/null && stop_proc "$pid" "$host" "$log" 9
      wait "$pid" 2> /dev/null
    done
  done
}
trap 'for e in "${procs[@]}"; do IFS="|" read -r pid host log _ <<< "$e"; kill -0 "$pid" 2>/dev/null && stop_proc "$pid" "$host" "$log" 9; done' EXIT
interrupted=0
trap 'interrupted=1; echo "run-hosts: stopping (signal)"' INT TERM

start_server() {  # start_server INDEX
  local i=$1 h=${server_hosts[$1]}
  on_host "$h" "$RUN_DIR/hosts/$h/discovery.log" fast-discovery-server -i "$i" -l "${host_addr[$h]}" -p "$DISCOVERY_PORT"
  server_pid[i]=$started
  procs+=("$started|$h|$RUN_DIR/hosts/$h/discovery.log|discovery|$i")
}
declare -a server_pid
echo "run-hosts: ${#host_names[@]} host(s) over $TRANSPORT, domain $DOMAIN, ${DURATION}s, discovery ${ROS_DS:-peers $PEERS}, security ${SECURITY:-off}, logs in $RUN_DIR/hosts/"
for i in "${!server_hosts[@]}"; do start_server "$i"; done
[ ${#server_hosts[@]} -gt 0 ] && sleep 1

L=$LEARNER_HOST
# the learner takes its host's cores (learner.threads 0: every core, or FORESIGHT_LEARNER_THREADS),
# the actors one thread each
if [[ ${FORESIGHT_LEARNER_THREADS:-} =~ ^[1-9][0-9]*$ ]]; then
  learner_threads=(env "OMP_NUM_THREADS=$FORESIGHT_LEARNER_THREADS" "OPENBLAS_NUM_THREADS=$FORESIGHT_LEARNER_THREADS")
else
  learner_threads=(env -u OMP_NUM_THREADS -u OPENBLAS_NUM_THREADS)
fi
on_host "$L" "$RUN_DIR/hosts/$L/learner.log" "${learner_threads[@]}" "$BIN/learner/foresight-learner" --config "$CONFIG" --duration "$DURATION" \
  --stats "$RUN_DIR/hosts/$L/learner_stats.json"
learner=$started
procs+=("$learner|$L|$RUN_DIR/hosts/$L/learner.log|learner|0")
next_id=0
actor_entries=()
for h in "${host_names[@]}"; do
  for _ in $(seq 1 "${host_actors[$h]}"); do
    log="$RUN_DIR/hosts/$h/actor_$next_id.log"
    on_host "$h" "$log" "$BIN/actors/foresight-actor" --config "$CONFIG" --actor-id "$next_id" --duration "$DURATION" \
      --stats "$RUN_DIR/hosts/$h/actor_$next_id.json"
    procs+=("$started|$h|$log|actor|$next_id")
    actor_entries+=("$started|$h|$log|actor|$next_id")
    next_id=$((next_id + 1))
  done
  echo "run-hosts: $h (${host_addr[$h]}): ${host_actors[$h]} actor(s)$([ "$h" = "$L" ] && echo ', learner')"
done
for h in "${monitor_hosts[@]}"; do
  # bound to the host's fleet address (the monitor binds 127.0.0.1 unless told): Prometheus elsewhere scrapes it
  # the page (http_port) binds that host's 127.0.0.1 only: it has no authentication (ssh -L to open it)
  page=()
  [ -z "${host_http[$h]}" ] || page=(--http-port "${host_http[$h]}")
  on_host "$h" "$RUN_DIR/hosts/$h/monitor.log" "$BIN/actors/foresight-monitor" --quiet --prometheus-port "${host_prom[$h]}" \
    --prometheus-address "${host_addr[$h]}" "${page[@]}"
  procs+=("$started|$h|$RUN_DIR/hosts/$h/monitor.log|monitor|0")
  echo "run-hosts: $h: monitor, Prometheus endpoint http://${host_addr[$h]}:${host_prom[$h]}/metrics$([ -z "${host_http[$h]}" ] || echo ", the page on its http://127.0.0.1:${host_http[$h]}/ (ssh -L ${host_http[$h]}:127.0.0.1:${host_http[$h]} ${host_ssh[$h]})")"
done

rc=0
declare -A actor_done
while [ "$interrupted" = 0 ]; do
  if ! kill -0 "$learner" 2> /dev/null; then
    wait "$learner"; lrc=$?
    if [ "$lrc" = 3 ]; then
      echo "run-hosts: the learner refused to start: $(grep -m1 error "$RUN_DIR/hosts/$L/learner.log")" >&2; rc=3
    elif [ "$lrc" != 0 ] && [ "$lrc" != 130 ]; then
      echo "run-hosts: the learner exited $lrc, see $RUN_DIR/hosts/$L/learner.log" >&2; rc=1
    fi
    break
  fi
  failed=""
  for e in "${actor_entries[@]}"; do
    IFS='|' read -r pid h log _ id <<< "$e"
    [ -n "${actor_done[$pid]:-}" ] && continue
    kill -0 "$pid" 2> /dev/null && continue
    wait "$pid"; arc=$?
    actor_done[$pid]=$arc  # reaped: a second wait would say 127
    if [ "$arc" != 0 ] && [ "$arc" != 130 ]; then failed="$id $h $arc $log"; break; fi
  done
  if [ -n "$failed" ]; then
    read -r id h arc log <<< "$failed"
    echo "run-hosts: actor $id on $h exited $arc: $(grep -m1 error "$log" || tail -1 "$log"); stopping the fleet" >&2
    rc=$arc
    [ "$arc" = 3 ] || rc=1
    break
  fi
  for i in "${!server_hosts[@]}"; do
    if ! kill -0 "${server_pid[$i]}" 2> /dev/null; then
      echo "run-hosts: discovery server $i on ${server_hosts[$i]} is gone; restarting it (running processes keep talking)"
      start_server "$i"
    fi
  done
  sleep 1
done
[ "$interrupted" = 1 ] && rc=130
stop_all
echo "run-hosts: fleet stopped (exit $rc); learner stats $RUN_DIR/hosts/$L/learner_stats.json"
exit "$rc"
