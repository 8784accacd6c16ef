#!/usr/bin/env bash
# Builds the project with AddressSanitizer + UndefinedBehaviorSanitizer (gcc, -O1 with debug info)
# in build-asan and runs the unit and integration tests under it (docs/fuzzing.md).
# Usage: bash deploy/sanitize.sh [build-dir] [extra ctest args...]
# Environment: JOBS (default: the cores), CTEST_EXCLUDE (a ctest -E regex; default: the exclusions of
# docs/fuzzing.md "Sanitized test run").
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build-asan}
shift || true
JOBS=${JOBS:-$(getconf _NPROCESSORS_ONLN)}  # not nproc: it reads OMP_NUM_THREADS
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
      -DFORESIGHT_WERROR=ON -DFORESIGHT_BUILD_BENCHMARKS=OFF "-DFORESIGHT_SANITIZE=address;undefined" "${launcher[@]}"
cmake --build "$BUILD" -j"$JOBS"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 FORESIGHT_LOG=warn
# libtorch and Fast DDS keep process-lifetime allocations: leak reports are off. ODR checks are off
# (a precaution for the prebuilt libtorch/protobuf shared libraries). new-delete-type-mismatch is
# off: Debian's libfastrtps 2.9.1 deletes its StatisticsWriterImpl through a base without a virtual
# destructor in ~RTPSWriter (every process that deletes a DataWriter; not our code).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:detect_odr_violation=0:new_delete_type_mismatch=0:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# predictor.Hpn.OverfitsTinyBatch asserts a 10 s wall-clock bound that ASan -O1 exceeds (23 s).
EXCLUDE=${CTEST_EXCLUDE-^predictor\.Hpn\.OverfitsTinyBatch$}
args=(--test-dir "$BUILD" --output-on-failure -j"$JOBS" --timeout 1500)
if [[ -n "$EXCLUDE" ]]; then args+=(-E "$EXCLUDE"); fi
ctest "${args[@]}" "$@"
