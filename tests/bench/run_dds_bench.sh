#!/usr/bin/env bash
# Actor -> learner throughput (100 KB transition batches, reliable, zero loss required) and 10 MB
# weight broadcast latency between two processes on this host, then /dev/shm cleanup.
# Usage: tests/bench/run_dds_bench.sh [BUILD_DIR] [SAMPLES] [BROADCASTS]
set -euo pipefail
BUILD=${1:-build}
N=${2:-20000}
K=${3:-30}
B=$BUILD/tests/foresight_bench_dds
export FORESIGHT_DOMAIN=${FORESIGHT_DOMAIN:-$(( (RANDOM % 200) + 10 ))}
here=$(cd "$(dirname "$0")/../.." && pwd)
for bytes in 100000; do
  "$B" throughput-sub --samples "$N" --timeout 300 > /tmp/foresight_dds_sub.$$ &
  sub=$!
  sleep 0.5
  "$B" throughput-pub --samples "$N" --bytes "$bytes" --timeout 300
  wait "$sub" || true
  cat /tmp/foresight_dds_sub.$$
done
for chunk in 1048576; do
  "$B" weights-sub --count "$K" --timeout 300 > /tmp/foresight_dds_sub.$$ &
  sub=$!
  sleep 0.5
  "$B" weights-pub --mb 10 --count "$K" --chunk-bytes "$chunk" > /dev/null
  wait "$sub" || true
  echo "10 MB weights in ${chunk}-byte chunks: $(cat /tmp/foresight_dds_sub.$$)"
done
rm -f /tmp/foresight_dds_sub.$$
bash "$here/deploy/clean-shm.sh"
