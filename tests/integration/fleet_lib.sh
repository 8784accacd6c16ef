# Shared by the fleet integration tests (source it): a scratch folder `work`, a random DDS
# domain, the processes a test starts in `pids` (killed, their /dev/shm files and the folder
# removed at exit, also when the test fails), and the helpers check, json and wait_for. With BUILD
# set before it is sourced: LEARNER, ACTOR, EVAL, MON and INJECT, the build tree's programs.
CLEAN_SHM=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)/deploy/clean-shm.sh
if [ -n "${BUILD:-}" ]; then  # the programs of the build tree the test was given
  LEARNER=$BUILD/learner/foresight-learner ACTOR=$BUILD/actors/foresight-actor EVAL=$BUILD/actors/foresight-eval
  MON=$BUILD/actors/foresight-monitor INJECT=$BUILD/tests/foresight-inject
fi
work=$(mktemp -d)
export FORESIGHT_DOMAIN=$(( (RANDOM % 200) + 20 )) OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FORESIGHT_LOG=info
export FORESIGHT_LEARNER_THREADS=1  # tests: one thread per process (the launchers would give the learner every core)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done
  if declare -F netns_cleanup > /dev/null; then netns_cleanup; fi  # netns_lib.sh: namespaces, links, mounts
  wait 2>/dev/null
  bash "$CLEAN_SHM" --domain "$FORESIGHT_DOMAIN"  # only this test's domain: other fleets on the host keep theirs
  if [ -n "${FORESIGHT_KEEP_WORK:-}" ]; then echo "kept $work (FORESIGHT_KEEP_WORK)"; else rm -rf "$work"; fi
}
trap cleanup EXIT
passed=0
failed=0
check() {  # check NAME CONDITION-COMMAND...
  local name=$1
  shift
  if "$@"; then
    echo "PASS: $name"
    passed=$((passed + 1))
  else
    echo "FAIL: $name"
    failed=$((failed + 1))
  fi
}
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$1" "$2"; }
wait_for() {  # wait_for SECONDS COMMAND...: polls until the command succeeds
  local until=$(( $(date +%s) + $1 ))
  shift
  while [ "$(date +%s)" -lt "$until" ]; do
    "$@" && return 0
    sleep 0.2
  done
  return 1
}
binds_loopback_only() {  # binds_loopback_only PORT: waits (5 s) for a listener on PORT, true if it is 127.0.0.1 only
  local port=$1
  wait_for 5 sh -c "ss -Hltn 'sport = :$port' | grep -q ."
  [ "$(ss -Hltn "sport = :$port" | awk '{print $4}')" = "127.0.0.1:$port" ]
}
free_port() {  # a TCP port free on 127.0.0.1 now
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
stops_on_term() {  # stops_on_term PID: SIGTERM, then true if the process (a child of this shell) exits 0
  kill -TERM "$1"
  wait "$1"
}
