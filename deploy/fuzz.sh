#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz, clang++ with -fsanitize=fuzzer,address,undefined) in
# build-fuzz and runs each for a bounded time from its seed corpus (docs/fuzzing.md).
# Usage: bash deploy/fuzz.sh [seconds-per-target] [target...]
#   default 60 s and every target. New interesting inputs go to a temporary directory (printed;
#   kept with FUZZ_KEEP=1), never into tests/fuzz/corpus; a crash leaves its input under
#   $FUZZ_OUT (default: that temporary directory) as crash-*/oom-*/timeout-*, and the script exits 1.
# Environment: BUILD (default build-fuzz), JOBS (build jobs, default the cores), FUZZ_PARALLEL (targets
#   run at once, default 1), FUZZ_MAX_LEN (default 65536), FUZZ_SEEDS=1 (regenerate the seeds that
#   the targets write themselves: DDS samples, checkpoint files), FUZZ_NO_BUILD=1 (run what is built).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
shift || true
BUILD=${BUILD:-build-fuzz}
JOBS=${JOBS:-$(getconf _NPROCESSORS_ONLN)}  # not nproc: it reads OMP_NUM_THREADS
ALL=(fuzz_fixture fuzz_config fuzz_track_csv fuzz_checkpoint fuzz_weights fuzz_npy fuzz_chunks fuzz_ingest fuzz_weights_inbox)
TARGETS=("$@")
[[ ${#TARGETS[@]} -gt 0 ]] || TARGETS=("${ALL[@]}")

if [[ ${FUZZ_NO_BUILD:-0} != 1 ]]; then
  work_log=$(mktemp "${TMPDIR:-/tmp}/foresight-fuzz-configure.XXXXXX")
  launcher=()
  if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  cmake -S . -B "$BUILD" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DFORESIGHT_FUZZ=ON -DFORESIGHT_BUILD_TESTS=OFF \
        -DFORESIGHT_BUILD_BENCHMARKS=OFF "${launcher[@]}" > "$work_log" || { cat "$work_log"; exit 1; }
  rm -f "$work_log"
  cmake --build "$BUILD" --target foresight_fuzz -j"$JOBS"
fi

python3 tests/fuzz/make_seeds.py .
if [[ ${FUZZ_SEEDS:-0} == 1 ]]; then
  for t in fuzz_checkpoint fuzz_ingest fuzz_weights_inbox; do
    FORESIGHT_FUZZ_WRITE_SEEDS=tests/fuzz/corpus/$t "$BUILD/tests/fuzz/$t"
  done
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/foresight-fuzz.XXXXXX")
OUT=${FUZZ_OUT:-$work}
mkdir -p "$OUT"
if [[ ${FUZZ_KEEP:-0} != 1 && -z ${FUZZ_OUT:-} ]]; then
  trap 'if [ "$status" = 0 ]; then rm -rf "$work"; else echo "kept $work"; fi' EXIT
fi
status=0
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FORESIGHT_LOG=error
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

run_one() {
  local t=$1 extra=() rc=0
  mkdir -p "$work/corpus/$t"
  [[ $t == fuzz_weights_inbox ]] && extra+=(-rss_limit_mb=4096)
  local seeds
  seeds=$(find "tests/fuzz/corpus/$t" -type f | wc -l)
  "$BUILD/tests/fuzz/$t" "$work/corpus/$t" "tests/fuzz/corpus/$t" -max_total_time="$SECONDS_PER_TARGET" \
      -max_len="${FUZZ_MAX_LEN:-65536}" -timeout=25 -print_final_stats=1 -artifact_prefix="$OUT/$t-" "${extra[@]}" \
      > "$work/$t.log" 2>&1 || rc=$?
  local runs secs new
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$t.log" | grep -o '[0-9]*$' || echo 0)
  secs=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$work/$t.log" | grep -o 'in [0-9]*' | grep -o '[0-9]*' || echo "$SECONDS_PER_TARGET")
  new=$(find "$work/corpus/$t" -type f | wc -l)
  local cov
  cov=$(grep -o 'cov: [0-9]*' "$work/$t.log" | tail -1 | grep -o '[0-9]*' || echo 0)
  printf '%-20s rc=%-3s %6ss %10s execs %8s execs/s  cov %6s  seeds %3s  new inputs %5s\n' "$t" "$rc" "$secs" "$runs" \
      "$(( runs / (secs > 0 ? secs : 1) ))" "$cov" "$seeds" "$new" | tee -a "$work/summary.txt"
  if [[ $rc != 0 ]]; then
    echo "---- $t failed; the end of its log ($work/$t.log):"
    tail -40 "$work/$t.log"
    return 1
  fi
}

PAR=${FUZZ_PARALLEL:-1}
pids=()
for t in "${TARGETS[@]}"; do
  run_one "$t" &
  pids+=($!)
  if (( ${#pids[@]} >= PAR )); then
    wait "${pids[0]}" || status=1
    pids=("${pids[@]:1}")
  fi
done
for p in "${pids[@]}"; do wait "$p" || status=1; done
echo "logs and new inputs: $work (artifacts: $OUT)"
exit $status
