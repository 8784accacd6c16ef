#!/usr/bin/env bash
# DDS transport across hosts beside one host, security off and on (root: network namespaces of
# tests/integration/netns_lib.sh): transitions/s of 100 KB batches (reliable, none lost), the
# latency of a 10 MB weight broadcast, and the time to broadcast a paper-scale VFN (186 MB) to
# 4 actor hosts. Prints one line per measurement (docs/distributed.md "Transport across hosts").
# Usage: tests/bench/run_dds_bench_hosts.sh [BUILD_DIR] [SAMPLES] [BROADCASTS] [BIG_MB]
set -uo pipefail
BUILD=$(cd "${1:-build}" && pwd)
N=${2:-20000}
K=${3:-20}
BIG=${4:-186}
here=$(cd "$(dirname "$0")/../.." && pwd)
B=$BUILD/tests/foresight_bench_dds
source "$here/tests/integration/fleet_lib.sh"
source "$here/tests/integration/netns_lib.sh"
netns_init
for i in 1 2 3 4 5; do netns_add_host "h$i" "10.77.0.$i"; done
bash "$here/deploy/security/make-security.sh" "$work/sec" > /dev/null
export FORESIGHT_PEERS=10.77.0.1,10.77.0.2,10.77.0.3,10.77.0.4,10.77.0.5

on() {  # on HOST|local ROLE SECURITY(off|on) ARGS...: the bench as that role
  local host=$1 role=$2 sec=$3
  shift 3
  local env=(FORESIGHT_SECURITY_ROLE="$role")
  [ "$sec" = on ] && env+=(FORESIGHT_SECURITY="$work/sec")
  if [ "$host" = local ]; then
    env -u FORESIGHT_PEERS "${env[@]}" "$B" "$@"
  else
    ( netns_run "$host" env "${env[@]}" "$B" "$@" )
  fi
}
throughput() {  # throughput WHERE(local|veth) SECURITY
  local a=local b=local
  [ "$1" = veth ] && a=h1 && b=h2
  on "$b" learner "$2" throughput-sub --samples "$N" --timeout 300 > "$work/sub.txt" 2>&1 &
  local sub=$!
  sleep 1
  on "$a" actor "$2" throughput-pub --samples "$N" --bytes 100000 --timeout 300 > "$work/pub.txt" 2>&1
  wait "$sub"
  echo "transitions, 100 KB batches, $1, security $2: $(grep -h reader: "$work/sub.txt")"
}
broadcast() {  # broadcast WHERE SECURITY MB COUNT SUBS
  local where=$1 sec=$2 mb=$3 count=$4 subs=$5 i sp=()
  for i in $(seq 1 "$subs"); do
    local host=local
    [ "$where" = veth ] && host=h$((i + 1))
    on "$host" actor "$sec" weights-sub --count "$count" --timeout 600 > "$work/wsub$i.txt" 2>&1 &
    sp+=($!)
  done
  sleep 2
  local pub=local
  [ "$where" = veth ] && pub=h1
  on "$pub" learner "$sec" weights-pub --mb "$mb" --count "$count" --chunk-bytes 1048576 > "$work/wpub.txt" 2>&1
  for p in "${sp[@]}"; do wait "$p"; done
  for i in $(seq 1 "$subs"); do
    echo "weights, $mb MB to $subs reader(s), $where, security $sec, reader $i: $(grep -h 'reader:\|error' "$work/wsub$i.txt" | head -1)"
  done
}
for sec in off on; do
  throughput local "$sec"
  throughput veth "$sec"
done
for sec in off on; do
  broadcast local "$sec" 10 "$K" 1
  broadcast veth "$sec" 10 "$K" 1
done
broadcast veth off "$BIG" 3 4
