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
plan=$(python3 - "$HOSTS" "$(pwd)" << 'PY'
import ipaddress, json, re, shlex, sys
path, here = sys.argv[1], sys.argv[2]
def fail(msg):
    print("run-hosts: %s: %s" % (path, msg), file=sys.stderr)
    sys.exit(2)
# Every value is checked for its type and range here, and every value that reaches a shell (this
# one's or a remote host's) is quoted there: a hosts file cannot run code.
def integer(where, v, lo, hi):
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        fail("%s must be an integer in [%d, %d], not %s" % (where, lo, hi, json.dumps(v)))
    return v
def flag(where, v):
    if not isinstance(v, bool):
        fail("%s must be true or false, not %s" % (where, json.dumps(v)))
    return v
def text(where, v):  # a path or a free value: any characters but NUL and line breaks (it is quoted)
    if not isinstance(v, str) or not v or re.search(r"[\x00\n\r]", v):
        fail("%s must be a non-empty string on one line, not %s" % (where, json.dumps(v)))
    return v
def address(where, v):  # an IP address or a host name, nothing a shell or ssh could read as more
    if isinstance(v, str):
        try:
            return str(ipaddress.ip_address(v))
        except ValueError:
            if re.fullmatch(r"[A-Za-z0-9](?:[A-Za-z0-9.-]{0,252})", v):
                return v
    fail("%s must be an IP address or a host name, not %s" % (where, json.dumps(v)))
try:
    h = json.load(open(path))
except OSError as e:
    fail("cannot read it (%s)" % e.strerror)
except ValueError as e:
    fail("not JSON (%s)" % e)
if not isinstance(h, dict):
    fail("must be a JSON object")
top = {"config", "transport", "root", "build", "domain", "security", "discovery", "discovery_port", "netns_prefix", "env",
       "hosts"}
host_keys = {"name", "address", "ssh", "learner", "discovery", "actors", "monitor", "prometheus_port", "http_port", "shm"}
for k in h:
    if k not in top:
        fail("unknown key '%s' (allowed: %s)" % (k, ", ".join(sorted(top))))
transport = h.get("transport", "ssh")
if transport not in ("ssh", "netns"):
    fail("transport must be ssh or netns, not %r" % transport)
if "config" not in h or not isinstance(h["config"], str):
    fail("'config' (the fleet config, a path relative to root) is required")
hosts = h.get("hosts")
if not isinstance(hosts, list) or not hosts:
    fail("'hosts' must be a non-empty list")
names, learners, actors, servers, monitors = set(), [], 0, [], []
out = []
for i, e in enumerate(hosts):
    if not isinstance(e, dict):
        fail("hosts[%d] must be an object" % i)
    for k in e:
        if k not in host_keys:
            fail("hosts[%d]: unknown key '%s' (allowed: %s)" % (i, k, ", ".join(sorted(host_keys))))
    n = e.get("name")
    if not isinstance(n, str) or not n.replace("-", "").replace("_", "").isalnum() or n in names:
        fail("hosts[%d]: 'name' must be a unique word of letters, digits, - and _" % i)
    names.add(n)
    if "address" not in e:
        fail("host %s: 'address' (the IP the others reach it at) is required" % n)
    e["address"] = address("host %s: 'address'" % n, e["address"])
    a = integer("host %s: 'actors'" % n, e.get("actors", 0), 0, 256)
    for k in ("learner", "discovery", "monitor"):
        flag("host %s: '%s'" % (n, k), e.get(k, False))
    if "ssh" in e and (not isinstance(e["ssh"], str) or not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9._-]*(@[A-Za-z0-9._-]+)?", e["ssh"])):
        fail("host %s: 'ssh' must be a host name or user@host (letters, digits, . _ -), not %s" % (n, json.dumps(e["ssh"])))
    integer("host %s: 'prometheus_port'" % n, e.get("prometheus_port", 9464), 1, 65535)
    if "http_port" in e:
        integer("host %s: 'http_port'" % n, e["http_port"], 1, 65535)
    if transport == "netns" and "shm" not in e:
        fail("host %s: transport netns needs 'shm' (the host's own /dev/shm folder)" % n)
    if "shm" in e:
        text("host %s: 'shm'" % n, e["shm"])
    if e.get("learner"):
        learners.append(n)
    if e.get("discovery"):
        servers.append(n)
    if e.get("monitor"):
        monitors.append(n)
    actors += a
    out.append("host_names+=(%s)" % shlex.quote(n))
    for k, v in (("addr", e["address"]), ("ssh", e.get("ssh", n)), ("actors", a), ("shm", e.get("shm", "")),
                 ("prom", e.get("prometheus_port", 9464)), ("http", e.get("http_port", ""))):
        out.append("host_%s[%s]=%s" % (k, shlex.quote(n), shlex.quote(str(v))))
if len(learners) != 1:
    fail("exactly one host must have \"learner\": true (found %d)" % len(learners))
if actors == 0:
    fail("no host runs actors")
port = integer("'discovery_port'", h.get("discovery_port", 11811), 1, 65535)
integer("'domain'", h.get("domain", 0), 0, 232)  # the DDS port mapping's last domain
text("'config'", h["config"])
for k in ("root", "build", "security"):
    if k in h and not (k == "security" and h[k] == ""):
        text("'%s'" % k, h[k])
if "netns_prefix" in h and (not isinstance(h["netns_prefix"], str) or not re.fullmatch(r"[A-Za-z0-9_-]*", h["netns_prefix"])):
    fail("'netns_prefix' must be letters, digits, - and _, not %s" % json.dumps(h["netns_prefix"]))
mode = h.get("discovery", "peers" if h.get("security") else "server")
if mode not in ("server", "peers"):
    fail("discovery must be server or peers, not %r" % mode)
if mode == "server" and h.get("security"):
    fail("a secured fleet cannot use the discovery server with Fast DDS 2.9 (secure discovery servers came in "
         "2.10): use \"discovery\": \"peers\" (unicast announcements to every host's address)")
if mode == "server" and not servers:
    fail("discovery server: at least one host needs \"discovery\": true (the first is server 0, the next the backup)")
if mode == "peers":
    servers = []
env = h.get("env", {})
if not isinstance(env, dict):
    fail("'env' must map variable names to values")
for k, v in env.items():
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k):
        fail("'env': %s is not a variable name (letters, digits and _)" % json.dumps(k))
    if isinstance(v, bool) or not isinstance(v, (str, int, float)) or re.search(r"[\x00\n\r]", str(v)):
        fail("'env': %s must be a string or a number on one line, not %s" % (k, json.dumps(v)))
val = dict(TRANSPORT=transport, CONFIG=h["config"], ROOT=h.get("root", here), BUILD=h.get("build", "build"),
           DOMAIN=h.get("domain", 0), SECURITY=h.get("security", ""), NETNS_PREFIX=h.get("netns_prefix", ""),
           LEARNER_HOST=learners[0], DISCOVERY_PORT=port,
           ROS_DS=";".join("%s:%d" % (dict((x["name"], x["address"]) for x in hosts)[s], port) for s in servers),
           PEERS=",".join(x["address"] for x in hosts) if mode == "peers" else "")
for k, v in val.items():
    out.append("%s=%s" % (k, shlex.quote(str(v))))
out.append("server_hosts=(%s)" % " ".join(shlex.quote(s) for s in servers))
out.append("monitor_hosts=(%s)" % " ".join(shlex.quote(s) for s in monitors))
out.append("extra_env=(%s)" % " ".join(shlex.quote("%s=%s" % (k, v)) for k, v in env.items()))
print("\n".join(out))
PY
) || exit 2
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
read -r DURATION RUN_DIR < <(python3 -c 'import json,sys; c=json.loads(sys.argv[1]); print(c["duration_s"], c["run_dir"])' "$launch")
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
